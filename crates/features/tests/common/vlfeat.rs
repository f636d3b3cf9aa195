//! Test/bench-only FFI to VLFeat 0.9.21 (`libvl`, Debian `libvlfeat-dev`). The library crate
//! never links VLFeat; only the integration tests and the `vlfeat-bench` bench include this.
//!
//! `vl_dsift_set_*` / `vl_dsift_get_*` are `VL_INLINE` in `vl/dsift.h`, so they are not exported
//! by `libvl.so`: they are reproduced here by reading and writing the `VlDsiftFilter` fields
//! exactly as those inline functions do (layout copied from the installed header).
#![allow(dead_code)]

use std::os::raw::{c_double, c_float, c_int};

#[repr(C)]
#[derive(Clone, Copy)]
pub struct VlDsiftKeypoint {
    pub x: c_double,
    pub y: c_double,
    pub s: c_double,
    pub norm: c_double,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub struct VlDsiftDescriptorGeometry {
    pub num_bin_t: c_int,
    pub num_bin_x: c_int,
    pub num_bin_y: c_int,
    pub bin_size_x: c_int,
    pub bin_size_y: c_int,
}

#[repr(C)]
pub struct VlDsiftFilter {
    pub im_width: c_int,
    pub im_height: c_int,
    pub step_x: c_int,
    pub step_y: c_int,
    pub bound_min_x: c_int,
    pub bound_min_y: c_int,
    pub bound_max_x: c_int,
    pub bound_max_y: c_int,
    pub geom: VlDsiftDescriptorGeometry,
    pub use_flat_window: c_int,
    pub window_size: c_double,
    pub num_frames: c_int,
    pub descr_size: c_int,
    pub frames: *mut VlDsiftKeypoint,
    pub descrs: *mut c_float,
    pub num_bin_alloc: c_int,
    pub num_frame_alloc: c_int,
    pub num_grad_alloc: c_int,
    pub grads: *mut *mut c_float,
    pub conv_tmp1: *mut c_float,
    pub conv_tmp2: *mut c_float,
}

#[link(name = "vl")]
unsafe extern "C" {
    fn vl_dsift_new(width: c_int, height: c_int) -> *mut VlDsiftFilter;
    fn vl_dsift_new_basic(
        width: c_int,
        height: c_int,
        step: c_int,
        bin_size: c_int,
    ) -> *mut VlDsiftFilter;
    fn vl_dsift_delete(f: *mut VlDsiftFilter);
    fn vl_dsift_process(f: *mut VlDsiftFilter, im: *const c_float);
    fn _vl_dsift_update_buffers(f: *mut VlDsiftFilter);
    fn vl_imsmooth_f(
        smoothed: *mut c_float,
        smoothed_stride: usize,
        image: *const c_float,
        width: usize,
        height: usize,
        stride: usize,
        sigmax: c_double,
        sigmay: c_double,
    );
}

/// Owned `VlDsiftFilter` with the inline setters/getters of `vl/dsift.h`.
pub struct VlDsift {
    raw: *mut VlDsiftFilter,
}

unsafe impl Send for VlDsift {}

/// Parameters of one `vl_dsift` call, like the MATLAB options.
#[derive(Clone, Copy, Debug)]
pub struct VlParams {
    pub step: usize,
    pub bin_size: usize,
    pub fast: bool,
    pub window_size: f64,
    /// Inclusive `[min_x, min_y, max_x, max_y]`, already clipped to the image.
    pub bounds: Option<[usize; 4]>,
}

impl VlDsift {
    pub fn new(width: usize, height: usize, p: &VlParams) -> Self {
        let raw = unsafe {
            vl_dsift_new_basic(
                width as c_int,
                height as c_int,
                p.step as c_int,
                p.bin_size as c_int,
            )
        };
        assert!(!raw.is_null(), "vl_dsift_new_basic returned NULL");
        let mut f = Self { raw };
        // vl_dsift_set_flat_window / vl_dsift_set_window_size: plain field writes.
        unsafe {
            (*f.raw).use_flat_window = p.fast as c_int;
            (*f.raw).window_size = p.window_size;
        }
        if let Some(b) = p.bounds {
            f.set_bounds(b);
        }
        f
    }

    /// `vl_dsift_set_bounds`: write the four fields, then `_vl_dsift_update_buffers`.
    pub fn set_bounds(&mut self, b: [usize; 4]) {
        unsafe {
            (*self.raw).bound_min_x = b[0] as c_int;
            (*self.raw).bound_min_y = b[1] as c_int;
            (*self.raw).bound_max_x = b[2] as c_int;
            (*self.raw).bound_max_y = b[3] as c_int;
            _vl_dsift_update_buffers(self.raw);
        }
    }

    /// `vl_dsift_process`, returning frames `(x, y, norm)` and descriptors (C bin order).
    pub fn process(&mut self, image: &[f32]) -> (Vec<[f64; 3]>, Vec<f32>) {
        unsafe {
            assert_eq!(
                image.len(),
                ((*self.raw).im_width * (*self.raw).im_height) as usize
            );
            vl_dsift_process(self.raw, image.as_ptr());
            let n = (*self.raw).num_frames as usize;
            let ds = (*self.raw).descr_size as usize;
            let frames = std::slice::from_raw_parts((*self.raw).frames, n)
                .iter()
                .map(|k| [k.x, k.y, k.norm])
                .collect();
            let descrs = std::slice::from_raw_parts((*self.raw).descrs, n * ds).to_vec();
            (frames, descrs)
        }
    }
}

impl Drop for VlDsift {
    fn drop(&mut self) {
        unsafe { vl_dsift_delete(self.raw) }
    }
}

/// One-shot `vl_dsift` on a row-major image.
pub fn vl_dsift(
    image: &[f32],
    width: usize,
    height: usize,
    p: &VlParams,
) -> (Vec<[f64; 3]>, Vec<f32>) {
    VlDsift::new(width, height, p).process(image)
}

/// `vl_imsmooth_f` with σx = σy.
pub fn vl_imsmooth(image: &[f32], width: usize, height: usize, sigma: f64) -> Vec<f32> {
    let mut out = vec![0.0f32; width * height];
    unsafe {
        vl_imsmooth_f(
            out.as_mut_ptr(),
            width,
            image.as_ptr(),
            width,
            height,
            width,
            sigma,
            sigma,
        )
    };
    out
}
