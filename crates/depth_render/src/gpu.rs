//! The headless wgpu depth pipeline.
//!
//! Why this shape:
//! * GL/llvmpipe cannot render to `R32Float` nor copy depth textures to buffers, so the
//!   fragment shader writes linear camera depth as `bitcast<u32>` into an `R32Uint` target; the
//!   lowest mantissa bit carries the object flag (relative depth error < 1.2 × 10⁻⁷), so one
//!   4-byte texel per pixel is read back. 0 (no fragment) decodes to no return.
//! * The depth test uses reversed Z with an infinite far plane (`z_ndc = near / z`, compare
//!   `Greater`, clear 0): `near / z` is affine in screen space, so the test is exact for planar
//!   facets, and float precision is best where it is needed.
//! * One array texture holds `views_per_submission` views; each view is a render pass on its
//!   layer (camera uniforms at dynamic offsets), and one copy moves all layers into a read-back
//!   buffer whose rows are padded to 256 bytes. Two such slots alternate, so the GPU renders one
//!   batch while the CPU decodes the previous one. Pipeline, buffers and targets persist
//!   across calls and only grow.

use std::borrow::Cow;
use std::sync::Mutex;
use std::sync::mpsc;

use rayon::prelude::*;

use crate::camera::{Intrinsics, View};
use crate::error::{Error, Result};
use crate::frame::DepthFrame;
use crate::mesh::Mesh;

const SHADER: &str = r#"
struct Camera {
    // Rows of [Rᵀ | −Rᵀ t]: world → camera (optical frame).
    r0: vec4<f32>,
    r1: vec4<f32>,
    r2: vec4<f32>,
    // (2 fx / W, 2 fy / H, 2 (cx + ½) / W − 1, 2 (cy + ½) / H − 1): pixel centres at integers.
    proj: vec4<f32>,
    // (near, 0, 0, 0)
    params: vec4<f32>,
};
@group(0) @binding(0) var<uniform> cam: Camera;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) z: f32,
    @location(1) @interpolate(flat) object: u32,
};

@vertex
fn vs_main(@location(0) p: vec4<f32>) -> VsOut {
    let w = vec4<f32>(p.xyz, 1.0);
    let x = dot(cam.r0, w);
    let y = dot(cam.r1, w);
    let z = dot(cam.r2, w);
    var out: VsOut;
    // NDC y points up, image rows down.
    out.clip = vec4<f32>(cam.proj.x * x + cam.proj.z * z,
                         -(cam.proj.y * y + cam.proj.w * z),
                         cam.params.x,
                         z);
    out.z = z;
    out.object = u32(p.w);
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) u32 {
    return (bitcast<u32>(in.z) & 0xfffffffeu) | in.object;
}
"#;

const CAMERA_BYTES: u64 = 80;
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

pub(crate) struct GpuRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    info: wgpu::AdapterInfo,
    limits: wgpu::Limits,
    views_per_submission: u32,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    vertices: Option<(wgpu::Buffer, u64)>,
    indices: Option<(wgpu::Buffer, u64)>,
    uniforms: Option<(wgpu::Buffer, u64, wgpu::BindGroup)>,
    slots: Vec<Slot>,
}

/// Hears when a read-back buffer is mapped (or that mapping failed).
type MapReceiver = mpsc::Receiver<std::result::Result<(), wgpu::BufferAsyncError>>;

/// What every view's render pass binds: the scene's buffers and the cameras' uniforms.
struct Scene<'a> {
    vertices: &'a wgpu::Buffer,
    indices: &'a wgpu::Buffer,
    n_indices: u32,
    cameras: &'a wgpu::BindGroup,
    /// Bytes between two views' camera uniforms (their dynamic offsets).
    stride: u64,
}

/// Render targets and read-back buffer for one batch of views.
struct Slot {
    width: u32,
    height: u32,
    layers: u32,
    color: wgpu::Texture,
    color_layers: Vec<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
}

impl GpuRenderer {
    /// The best adapter the given API backends offer (hardware before software). A hardware
    /// adapter of the primary APIs (Vulkan, Metal, DX12) is taken without probing GL, whose
    /// EGL probe is slow and noisy on headless machines.
    pub(crate) fn adapter(backends: wgpu::Backends) -> Result<wgpu::Adapter> {
        let primary = backends & wgpu::Backends::PRIMARY;
        if !primary.is_empty() && primary != backends {
            match Self::adapter(primary) {
                Ok(a) if a.get_info().device_type != wgpu::DeviceType::Cpu => return Ok(a),
                _ => {}
            }
        }
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| Error::NoAdapter {
            backends: format!("{backends:?}"),
            reason: e.to_string(),
        })
    }

    pub(crate) fn new(adapter: wgpu::Adapter, views_per_submission: u32) -> Result<Self> {
        let info = adapter.get_info();
        let adapter_limits = adapter.limits();
        let limits = wgpu::Limits {
            max_texture_dimension_2d: adapter_limits.max_texture_dimension_2d,
            max_texture_array_layers: adapter_limits.max_texture_array_layers,
            max_buffer_size: adapter_limits.max_buffer_size,
            ..wgpu::Limits::downlevel_defaults()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("depth_render"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| Error::Gpu(format!("request_device on {}: {e}", info.name)))?;
        let limits = device.limits();

        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("depth_render shader"),
            source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(SHADER)),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("camera"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(CAMERA_BYTES),
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("depth_render"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("depth_render"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 16,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &[wgpu::VertexAttribute {
                        format: wgpu::VertexFormat::Float32x4,
                        offset: 0,
                        shader_location: 0,
                    }],
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None, // cloth is double-sided
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Greater),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: COLOR_FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "pipeline creation on {}: {e}",
                info.name
            )));
        }
        let views_per_submission = views_per_submission
            .min(limits.max_texture_array_layers)
            .max(1);
        Ok(GpuRenderer {
            device,
            queue,
            pipeline,
            layout,
            info,
            limits,
            views_per_submission,
            state: Mutex::new(State::default()),
        })
    }

    pub(crate) fn info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// Renders `views[i]` into `frames[i]` (already `width × height`): the read-back is
    /// decoded straight into the caller's buffers.
    ///
    /// Phases: check the size against the adapter, pack the scene, upload it and the cameras,
    /// make sure the batch slots fit, then the pipelined loop — encode and submit batch `k` on
    /// slot `k mod 2` (a single slot when one batch holds every view), and while the GPU
    /// renders it, wait for batch `k − 1` and decode it. Validation errors of the whole call
    /// are gathered in one error scope.
    pub(crate) fn render_into(
        &self,
        meshes: &[Mesh],
        views: &[View],
        intr: &Intrinsics,
        near: f64,
        frames: &mut [DepthFrame],
    ) -> Result<()> {
        let (w, h) = (intr.width, intr.height);
        self.check_image_size(w, h)?;
        let (vertices, indices) = pack_scene(meshes);
        if views.is_empty() || indices.is_empty() {
            for f in frames.iter_mut() {
                f.depth.fill(f32::NAN);
                f.mask.fill(0);
            }
            return Ok(());
        }
        let n_indices = u32::try_from(indices.len()).map_err(|_| {
            Error::invalid("total face count", indices.len() / 3, "must be < 2³²/3")
        })?;

        let mut guard = self
            .state
            .lock()
            .map_err(|_| Error::Gpu("renderer state poisoned by an earlier panic".into()))?;
        let state = &mut *guard;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);

        let vbuf = self.upload(
            &mut state.vertices,
            bytemuck::cast_slice(&vertices),
            wgpu::BufferUsages::VERTEX,
        )?;
        let ibuf = self.upload(
            &mut state.indices,
            bytemuck::cast_slice(&indices),
            wgpu::BufferUsages::INDEX,
        )?;
        let stride = self.upload_cameras(&mut state.uniforms, views, intr, near);
        let (_, _, cameras) = state.uniforms.as_ref().expect("uniforms allocated above");
        let scene = Scene {
            vertices: &vbuf,
            indices: &ibuf,
            n_indices,
            cameras,
            stride,
        };

        let batch = self.views_per_submission.min(views.len() as u32);
        let slots_needed = if views.len() as u32 > batch { 2 } else { 1 };
        self.fit_slots(&mut state.slots, slots_needed, w, h, batch);
        let slots = &state.slots;

        // (slot, first view, view count, submission, map-complete receiver)
        let mut pending: Option<(usize, usize, u32, wgpu::SubmissionIndex, MapReceiver)> = None;
        let mut first = 0usize;
        let mut k = 0usize;
        while first < views.len() || pending.is_some() {
            let mut next = None;
            if first < views.len() {
                let slot_i = k % slots.len();
                let count = (views.len() - first).min(batch as usize) as u32;
                let (submission, rx) =
                    self.submit_batch(&slots[slot_i], &scene, first, count, w, h);
                next = Some((slot_i, first, count, submission, rx));
                first += count as usize;
                k += 1;
            }
            if let Some((slot_i, done, count, submission, rx)) = pending.take() {
                let out = &mut frames[done..done + count as usize];
                self.read_batch(&slots[slot_i], submission, &rx, h, out)?;
            }
            pending = next;
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("rendering on {}: {e}", self.info.name)));
        }
        Ok(())
    }

    /// Refuses images larger than the adapter's 2-D textures.
    fn check_image_size(&self, w: u32, h: u32) -> Result<()> {
        let max_dim = self.limits.max_texture_dimension_2d;
        if w > max_dim || h > max_dim {
            return Err(Error::AdapterLimit {
                adapter: self.info.name.clone(),
                problem: format!("renders at most {max_dim} × {max_dim} pixels, asked {w} × {h}"),
            });
        }
        Ok(())
    }

    /// Writes every view's camera uniforms at its dynamic offset into the persistent uniform
    /// buffer (growing it, and its bind group, when too small); returns the offset stride,
    /// [`CAMERA_BYTES`] rounded up to the adapter's uniform offset alignment.
    fn upload_cameras(
        &self,
        uniforms: &mut Option<(wgpu::Buffer, u64, wgpu::BindGroup)>,
        views: &[View],
        intr: &Intrinsics,
        near: f64,
    ) -> u64 {
        let stride = (CAMERA_BYTES)
            .div_ceil(self.limits.min_uniform_buffer_offset_alignment as u64)
            * self.limits.min_uniform_buffer_offset_alignment as u64;
        let mut uniform_bytes = vec![0u8; stride as usize * views.len()];
        for (i, v) in views.iter().enumerate() {
            let cam = camera_uniform(v, intr, near);
            uniform_bytes[i * stride as usize..i * stride as usize + CAMERA_BYTES as usize]
                .copy_from_slice(bytemuck::cast_slice(&cam));
        }
        let need = uniform_bytes.len() as u64;
        if uniforms.as_ref().is_none_or(|(_, cap, _)| *cap < need) {
            let cap = need.next_power_of_two().max(stride);
            let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("cameras"),
                size: cap,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cameras"),
                layout: &self.layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &buffer,
                        offset: 0,
                        size: wgpu::BufferSize::new(CAMERA_BYTES),
                    }),
                }],
            });
            *uniforms = Some((buffer, cap, bind));
        }
        let (ubuf, _, _) = uniforms.as_ref().expect("uniforms allocated above");
        self.queue.write_buffer(ubuf, 0, &uniform_bytes);
        stride
    }

    /// Keeps the batch slots when there are enough of them and every one is `w × h` with room
    /// for `batch` layers; makes new ones otherwise.
    fn fit_slots(&self, slots: &mut Vec<Slot>, needed: usize, w: u32, h: u32, batch: u32) {
        if slots.len() < needed
            || slots
                .iter()
                .any(|s| s.width != w || s.height != h || s.layers < batch)
        {
            *slots = (0..needed).map(|_| self.make_slot(w, h, batch)).collect();
        }
    }

    /// Encodes one render pass per view of the batch `first..first + count` (view `i` on
    /// layer `i − first`), the copy of all layers into the slot's read-back buffer, submits
    /// them and asks for the buffer's mapping; the receiver hears when it is mapped.
    fn submit_batch(
        &self,
        slot: &Slot,
        scene: &Scene,
        first: usize,
        count: u32,
        w: u32,
        h: u32,
    ) -> (wgpu::SubmissionIndex, MapReceiver) {
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("depth views"),
            });
        for layer in 0..count {
            let view_i = first + layer as usize;
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("depth view"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &slot.color_layers[layer as usize],
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &slot.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, scene.cameras, &[(view_i as u64 * scene.stride) as u32]);
            pass.set_vertex_buffer(0, scene.vertices.slice(..));
            pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..scene.n_indices, 0, 0..1);
        }
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &slot.color,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &slot.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(slot.padded_row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: count,
            },
        );
        let submission = self.queue.submit([enc.finish()]);
        let (tx, rx) = mpsc::channel();
        let bytes = slot.padded_row as u64 * h as u64 * count as u64;
        slot.readback
            .slice(..bytes)
            .map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
        (submission, rx)
    }

    /// Waits for a submitted batch's read-back, decodes its `out.len()` layers into `out`
    /// and unmaps the buffer for the slot's next batch.
    fn read_batch(
        &self,
        slot: &Slot,
        submission: wgpu::SubmissionIndex,
        rx: &MapReceiver,
        h: u32,
        out: &mut [DepthFrame],
    ) -> Result<()> {
        self.wait_map(submission, rx)?;
        let bytes = slot.padded_row as u64 * h as u64 * out.len() as u64;
        {
            let data = slot
                .readback
                .slice(..bytes)
                .get_mapped_range()
                .map_err(|e| Error::Gpu(format!("read-back mapping: {e}")))?;
            decode(&data, slot.width, h, slot.padded_row, out);
        }
        slot.readback.unmap();
        Ok(())
    }

    fn wait_map(&self, submission: wgpu::SubmissionIndex, rx: &MapReceiver) -> Result<()> {
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: None,
            })
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        loop {
            match rx.try_recv() {
                Ok(r) => return r.map_err(|e| Error::Gpu(format!("read-back map failed: {e}"))),
                Err(mpsc::TryRecvError::Empty) => {
                    self.device
                        .poll(wgpu::PollType::wait_indefinitely())
                        .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
                }
                Err(mpsc::TryRecvError::Disconnected) => {
                    return Err(Error::Gpu("read-back map callback dropped".into()));
                }
            }
        }
    }

    /// Writes `data` into the persistent buffer in `slot`, growing it when too small.
    fn upload(
        &self,
        slot: &mut Option<(wgpu::Buffer, u64)>,
        data: &[u8],
        usage: wgpu::BufferUsages,
    ) -> Result<wgpu::Buffer> {
        let need =
            (data.len() as u64).div_ceil(wgpu::COPY_BUFFER_ALIGNMENT) * wgpu::COPY_BUFFER_ALIGNMENT;
        if need > self.limits.max_buffer_size {
            return Err(Error::AdapterLimit {
                adapter: self.info.name.clone(),
                problem: format!(
                    "holds buffers of at most {} bytes, the scene needs {need}",
                    self.limits.max_buffer_size
                ),
            });
        }
        if slot.as_ref().is_none_or(|(_, cap)| *cap < need) {
            let cap = need
                .next_power_of_two()
                .min(self.limits.max_buffer_size)
                .max(need);
            let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("scene"),
                size: cap,
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            *slot = Some((buffer, cap));
        }
        let (buffer, _) = slot.as_ref().expect("allocated above");
        if data.len().is_multiple_of(4) {
            self.queue.write_buffer(buffer, 0, data);
        } else {
            let mut padded = data.to_vec();
            padded.resize(need as usize, 0);
            self.queue.write_buffer(buffer, 0, &padded);
        }
        Ok(buffer.clone())
    }

    fn make_slot(&self, width: u32, height: u32, layers: u32) -> Slot {
        let color = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth bits"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: layers,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let color_layers = (0..layers)
            .map(|l| {
                color.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("depth bits layer"),
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: l,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let depth = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("z test"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let depth_view = depth.create_view(&Default::default());
        let padded_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("depth read-back"),
            size: padded_row as u64 * height as u64 * layers as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Slot {
            width,
            height,
            layers,
            color,
            color_layers,
            depth_view,
            readback,
            padded_row,
        }
    }
}

/// All meshes in one vertex and one index buffer; vertex w carries the object flag
/// (flat-interpolated into the fragment's low bit).
fn pack_scene(meshes: &[Mesh]) -> (Vec<[f32; 4]>, Vec<u32>) {
    let mut vertices: Vec<[f32; 4]> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    for m in meshes {
        let base = vertices.len() as u32;
        let flag = if m.is_object { 1.0 } else { 0.0 };
        vertices.extend(m.vertices.iter().map(|p| [p[0], p[1], p[2], flag]));
        indices.extend(m.faces.iter().flatten().map(|&i| base + i));
    }
    (vertices, indices)
}

fn camera_uniform(v: &View, intr: &Intrinsics, near: f64) -> [f32; 20] {
    let m = v.camera_from_world();
    let (w, h) = (intr.width as f64, intr.height as f64);
    let mut u = [0.0f32; 20];
    for i in 0..3 {
        for j in 0..4 {
            u[i * 4 + j] = m[i][j] as f32;
        }
    }
    u[12] = (2.0 * intr.fx / w) as f32;
    u[13] = (2.0 * intr.fy / h) as f32;
    u[14] = (2.0 * (intr.cx + 0.5) / w - 1.0) as f32;
    u[15] = (2.0 * (intr.cy + 0.5) / h - 1.0) as f32;
    u[16] = near as f32;
    u
}

/// Unpacks padded layers of depth bits into `frames` (one layer each, `w × h`).
fn decode(data: &[u8], w: u32, h: u32, padded_row: u32, frames: &mut [DepthFrame]) {
    let (w, padded_row) = (w as usize, padded_row as usize);
    let layer_bytes = padded_row * h as usize;
    frames.par_iter_mut().enumerate().for_each(|(l, frame)| {
        let layer = &data[l * layer_bytes..(l + 1) * layer_bytes];
        let rows = layer.chunks_exact(padded_row);
        let out = frame
            .depth
            .chunks_exact_mut(w)
            .zip(frame.mask.chunks_exact_mut(w));
        for (row, (depth, mask)) in rows.zip(out) {
            for (px, (d, m)) in row[..w * 4].chunks_exact(4).zip(depth.iter_mut().zip(mask)) {
                let bits = u32::from_le_bytes([px[0], px[1], px[2], px[3]]);
                if bits == 0 {
                    *d = f32::NAN;
                    *m = 0;
                } else {
                    *d = f32::from_bits(bits & !1);
                    *m = if bits & 1 == 1 { 255 } else { 0 };
                }
            }
        }
    });
}
