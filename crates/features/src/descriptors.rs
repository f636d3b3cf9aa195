//! Output containers: frames and descriptors as contiguous arrays, the uint8 quantisation and
//! the conversion to the bin order MATLAB's `vl_dsift`/`vl_sift` report.

use serde::{Deserialize, Serialize};

use crate::dsift::{DESCRIPTOR_SIZE, NUM_BIN_T, NUM_BIN_XY};

/// Float descriptors of one image.
///
/// * `frames[i] = [x, y, norm]`: descriptor centre in 0-based pixel coordinates (VLFeat's C
///   convention; MATLAB's `vl_dsift` reports `x + 1, y + 1`) and the descriptor mass before
///   normalisation (VLFeat's "norm", used for contrast thresholding).
/// * `descriptors[128·i ..][..128]`: L2 → clamp 0.2 → L2 normalised histogram in VLFeat's C bin
///   order, index `θ + 8·x_bin + 32·y_bin` (θ counter-clockwise in image coordinates with y
///   pointing down, i.e. from `atan2(gy, gx)`).
/// * `sizes[i]`: the bin size (pixels) of frame `i` (all equal for single-scale extraction).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Descriptors {
    pub frames: Vec<[f32; 3]>,
    pub descriptors: Vec<f32>,
    pub sizes: Vec<f32>,
}

/// `uint8` descriptors: `min(512 · d, 255)` truncated, as `vl_dsift` returns by default.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DescriptorsU8 {
    pub frames: Vec<[f32; 3]>,
    pub descriptors: Vec<u8>,
    pub sizes: Vec<f32>,
}

/// `vl_dsift`'s float → uint8 conversion of one component.
#[inline]
pub fn quantize(d: f32) -> u8 {
    let x = 512.0f32 * d;
    let x = if x < 255.0f32 { x } else { 255.0f32 };
    x as u8
}

impl Descriptors {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when no frame was kept.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Descriptor `i` (128 values).
    pub fn descriptor(&self, i: usize) -> &[f32] {
        &self.descriptors[i * DESCRIPTOR_SIZE..(i + 1) * DESCRIPTOR_SIZE]
    }

    /// The uint8 variant.
    pub fn to_u8(&self) -> DescriptorsU8 {
        DescriptorsU8 {
            frames: self.frames.clone(),
            descriptors: self.descriptors.iter().map(|&d| quantize(d)).collect(),
            sizes: self.sizes.clone(),
        }
    }

    /// Keeps the frames for which `keep(i)` holds, preserving order.
    pub fn retain(&mut self, mut keep: impl FnMut(usize) -> bool) {
        let mut w = 0;
        for i in 0..self.len() {
            if keep(i) {
                if w != i {
                    self.frames[w] = self.frames[i];
                    self.sizes[w] = self.sizes[i];
                    self.descriptors.copy_within(
                        i * DESCRIPTOR_SIZE..(i + 1) * DESCRIPTOR_SIZE,
                        w * DESCRIPTOR_SIZE,
                    );
                }
                w += 1;
            }
        }
        self.frames.truncate(w);
        self.sizes.truncate(w);
        self.descriptors.truncate(w * DESCRIPTOR_SIZE);
    }

    /// Descriptors converted to the order of MATLAB's `vl_dsift` / `vl_sift` (see
    /// [`transpose_descriptor`]); frames are unchanged.
    pub fn to_matlab_order(&self) -> Vec<f32> {
        let mut out = vec![0.0; self.descriptors.len()];
        for (src, dst) in self
            .descriptors
            .chunks_exact(DESCRIPTOR_SIZE)
            .zip(out.chunks_exact_mut(DESCRIPTOR_SIZE))
        {
            let src: &[f32; DESCRIPTOR_SIZE] = src
                .try_into()
                .expect("chunks_exact yields full descriptors");
            dst.copy_from_slice(&transpose_descriptor(src));
        }
        out
    }
}

/// Concatenation of many images' descriptors: `image[i]` says which input frame `i` came from.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DescriptorSet {
    pub frames: Vec<[f32; 3]>,
    pub descriptors: Vec<f32>,
    pub sizes: Vec<f32>,
    pub image: Vec<u32>,
}

impl DescriptorSet {
    /// Concatenates per-image results in order.
    pub fn concat(parts: &[Descriptors]) -> Self {
        let n: usize = parts.iter().map(Descriptors::len).sum();
        let mut set = DescriptorSet {
            frames: Vec::with_capacity(n),
            descriptors: Vec::with_capacity(n * DESCRIPTOR_SIZE),
            sizes: Vec::with_capacity(n),
            image: Vec::with_capacity(n),
        };
        for (i, p) in parts.iter().enumerate() {
            set.frames.extend_from_slice(&p.frames);
            set.descriptors.extend_from_slice(&p.descriptors);
            set.sizes.extend_from_slice(&p.sizes);
            set.image.extend(std::iter::repeat_n(i as u32, p.len()));
        }
        set
    }
}

/// `vl_dsift_transpose_descriptor`: the descriptor of the transposed image, i.e. spatial bins
/// `(x, y) → (y, x)` and orientation `θ → 2 − θ (mod 8)` (angles mirrored about the diagonal).
///
/// Bin orders: VLFeat's C `vl_sift_calc_keypoint_descriptor` uses the same layout as C
/// `vl_dsift` (`θ + 8·x_bin + 32·y_bin`, strides `binto = 1, binxo = 8, binyo = 32`), so C-API
/// descriptors need no conversion. MATLAB stores images column-major, so MATLAB's `vl_sift` and
/// `vl_dsift` run the C code on the transposed image and transpose each descriptor back with this
/// function: apply it to compare with descriptors computed in MATLAB (or with the paper's
/// MATLAB-era features) on the same image.
pub fn transpose_descriptor(src: &[f32; DESCRIPTOR_SIZE]) -> [f32; DESCRIPTOR_SIZE] {
    let mut dst = [0.0f32; DESCRIPTOR_SIZE];
    for y in 0..NUM_BIN_XY {
        for x in 0..NUM_BIN_XY {
            let offset = NUM_BIN_T * (x + y * NUM_BIN_XY);
            let offset_t = NUM_BIN_T * (y + x * NUM_BIN_XY);
            for t in 0..NUM_BIN_T {
                let tt = (NUM_BIN_T / 4) as isize - t as isize;
                let tt = (tt + NUM_BIN_T as isize) as usize % NUM_BIN_T;
                dst[offset_t + tt] = src[offset + t];
            }
        }
    }
    dst
}
