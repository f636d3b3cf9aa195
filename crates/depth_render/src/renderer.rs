//! The stage's configuration and the backend-agnostic renderer.

use serde::{Deserialize, Serialize};

use crate::camera::{DomeConfig, Intrinsics, RotationConfig, View};
use crate::error::{Error, Result};
use crate::frame::DepthFrame;
use crate::gpu::GpuRenderer;
use crate::mesh::{Mesh, validate_all};
use crate::reference;
use crate::sensor::SensorModel;

/// Which rasterizer produces the images.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Backend {
    /// wgpu on a hardware GPU; otherwise the reference rasterizer, which was measured faster
    /// than wgpu's software adapters (lavapipe, llvmpipe) on the 2-core CPU machine
    /// (`BENCHMARKS.md`). With no adapter at all, the reference rasterizer with one warning.
    #[default]
    Auto,
    /// The wgpu pipeline on whatever adapter the chosen wgpu backends offer (GPU or software);
    /// an error when there is none.
    Wgpu,
    /// The pure-Rust z-buffer rasterizer.
    Reference,
}

/// Which wgpu API backends may provide the adapter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum WgpuBackends {
    /// Any (Vulkan, GL, Metal, DX12), best adapter first.
    #[default]
    All,
    /// Vulkan only (lavapipe on machines without a GPU).
    Vulkan,
    /// OpenGL ES through EGL only (llvmpipe on machines without a GPU).
    Gl,
}

impl WgpuBackends {
    fn to_wgpu(self) -> wgpu::Backends {
        match self {
            WgpuBackends::All => wgpu::Backends::all(),
            WgpuBackends::Vulkan => wgpu::Backends::VULKAN,
            WgpuBackends::Gl => wgpu::Backends::GL,
        }
    }
}

/// Configuration of the depth-rendering stage. `Default` = the paper's setting: Kinect v1
/// intrinsics, the 90-camera dome, one turn of 90 views for the rotation capture, ideal sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenderConfig {
    /// Rasterizer choice.
    pub backend: Backend,
    /// wgpu API backends allowed for [`Backend::Wgpu`] / [`Backend::Auto`].
    pub wgpu_backends: WgpuBackends,
    /// Near clipping distance, metres (surfaces closer to the camera are not seen).
    pub near_m: f64,
    /// Views rendered per GPU submission (layers of one array texture).
    pub views_per_submission: u32,
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// The training dome.
    pub dome: DomeConfig,
    /// The rotating-garment capture.
    pub rotation: RotationConfig,
    /// Sensor model applied to rendered frames.
    pub sensor: SensorModel,
}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {
            backend: Backend::Auto,
            wgpu_backends: WgpuBackends::All,
            near_m: 0.05,
            views_per_submission: 16,
            intrinsics: Intrinsics::default(),
            dome: DomeConfig::default(),
            rotation: RotationConfig::default(),
            sensor: SensorModel::Ideal,
        }
    }
}

impl RenderConfig {
    /// Checks the renderer's own fields (camera layouts are checked when views are made).
    pub fn validate(&self) -> Result<()> {
        if !(self.near_m.is_finite() && self.near_m > 0.0) {
            return Err(Error::invalid(
                "near_m",
                self.near_m,
                "must be finite and > 0",
            ));
        }
        if self.views_per_submission == 0 {
            return Err(Error::invalid(
                "views_per_submission",
                self.views_per_submission,
                "must be ≥ 1",
            ));
        }
        self.intrinsics.validate()?;
        if let SensorModel::Kinect(k) = &self.sensor {
            k.validate()?;
        }
        Ok(())
    }
}

enum Engine {
    Gpu(Box<GpuRenderer>),
    Reference,
}

/// Renders depth frames of meshes from many views. Holds the GPU pipeline and buffers (when the
/// wgpu backend is in use) so that repeated calls reuse them.
pub struct Renderer {
    engine: Engine,
    near: f64,
}

impl Renderer {
    /// Resolves the backend: for [`Backend::Auto`] an adapter is probed and kept only when it is
    /// a hardware GPU.
    pub fn new(cfg: &RenderConfig) -> Result<Renderer> {
        cfg.validate()?;
        let engine = match cfg.backend {
            Backend::Reference => Engine::Reference,
            Backend::Wgpu => {
                let adapter = GpuRenderer::adapter(cfg.wgpu_backends.to_wgpu())?;
                Engine::Gpu(Box::new(GpuRenderer::new(
                    adapter,
                    cfg.views_per_submission,
                )?))
            }
            Backend::Auto => match GpuRenderer::adapter(cfg.wgpu_backends.to_wgpu()) {
                Ok(adapter) if adapter.get_info().device_type != wgpu::DeviceType::Cpu => {
                    let info = adapter.get_info();
                    log::info!("depth_render: wgpu on {} ({:?})", info.name, info.backend);
                    Engine::Gpu(Box::new(GpuRenderer::new(
                        adapter,
                        cfg.views_per_submission,
                    )?))
                }
                Ok(adapter) => {
                    log::info!(
                        "depth_render: only a software adapter ({}); using the faster \
                         reference rasterizer",
                        adapter.get_info().name
                    );
                    Engine::Reference
                }
                Err(e) => {
                    // Once per process, on stderr as well as the log: a caller without a logger
                    // still learns why rendering runs on the CPU.
                    static WARNED: std::sync::Once = std::sync::Once::new();
                    WARNED.call_once(|| {
                        let msg = format!(
                            "depth_render: no wgpu adapter ({e}); falling back to the reference \
                             rasterizer"
                        );
                        log::warn!("{msg}");
                        eprintln!("warning: {msg}");
                    });
                    Engine::Reference
                }
            },
        };
        Ok(Renderer {
            engine,
            near: cfg.near_m,
        })
    }

    /// The backend in use: `"reference"` or `"wgpu <backend> <adapter name> (<device type>)"`.
    pub fn description(&self) -> String {
        match &self.engine {
            Engine::Reference => "reference".to_string(),
            Engine::Gpu(g) => {
                let i = g.info();
                format!("wgpu {:?} {} ({:?})", i.backend, i.name, i.device_type)
            }
        }
    }

    /// `true` when frames come from the wgpu pipeline.
    pub fn is_wgpu(&self) -> bool {
        matches!(self.engine, Engine::Gpu(_))
    }

    /// Renders one depth frame per view of the scene made of `meshes` (garment with
    /// `is_object = true`, occluders such as the gripper with `false`). Allocates fresh frames;
    /// [`Renderer::render_into`] reuses them.
    pub fn render(
        &self,
        meshes: &[Mesh],
        views: &[View],
        intr: &Intrinsics,
    ) -> Result<Vec<DepthFrame>> {
        let mut frames = Vec::new();
        self.render_into(meshes, views, intr, &mut frames)?;
        Ok(frames)
    }

    /// [`Renderer::render`] into the buffers of `frames`: the Vec is resized to `views.len()`
    /// and a frame is reallocated only when its size differs from `intr`'s; every pixel is then
    /// overwritten, so what the frames held before (say, the previous shard with the sensor
    /// model applied) does not matter. The frames equal those [`Renderer::render`] returns, bit
    /// for bit.
    ///
    /// Why: a 640 × 480 frame is 1.5 MB, and freshly allocated memory is handed out by the
    /// kernel a page at a time, zeroed on first touch and unmapped again on free. On the CPU
    /// rasterizer that page-fault work cost about as much as the rasterizing itself
    /// (`BENCHMARKS.md`), so a caller rendering batch after batch (dataset generation) should
    /// keep one `Vec<DepthFrame>` and render into it.
    ///
    /// When the input is rejected (the errors [`Renderer::render`] gives), `frames` is
    /// untouched; after an error of the wgpu engine (adapter limits, GPU failures) it may be
    /// resized and hold a mix of new and old content.
    pub fn render_into(
        &self,
        meshes: &[Mesh],
        views: &[View],
        intr: &Intrinsics,
        frames: &mut Vec<DepthFrame>,
    ) -> Result<()> {
        intr.validate()?;
        validate_all(meshes)?;
        for (i, v) in views.iter().enumerate() {
            v.validate(i)?;
        }
        let (w, h) = (intr.width as usize, intr.height as usize);
        frames.truncate(views.len());
        for f in frames.iter_mut() {
            f.reshape(w, h);
        }
        frames.resize_with(views.len(), || DepthFrame::zeroed(w, h));
        match &self.engine {
            Engine::Reference => reference::render_into(meshes, views, intr, self.near, frames),
            Engine::Gpu(g) => g.render_into(meshes, views, intr, self.near, frames)?,
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renderer_can_be_shared_across_threads() {
        fn shareable<T: Send + Sync>() {}
        shareable::<Renderer>();
    }
}
