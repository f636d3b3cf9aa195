//! The dense SIFT kernel: one scale, one image, VLFeat 0.9.21 `vl_dsift_process` semantics.
//!
//! VLFeat convolves all eight orientation planes over the whole image (twice per spatial bin in
//! the Gaussian mode) and then samples the result at the bin centres. Only the samples are
//! needed, so this implementation evaluates each convolution at the sampled rows and columns
//! only, with every output accumulated in exactly VLFeat's order of float32 operations; the
//! results are bit-identical to VLFeat's (Rust, like VLFeat's C build, neither reassociates nor
//! contracts float operations).
//!
//! Speed comes from doing less work, not different arithmetic:
//! * Gaussian mode: column pass only at the rows a bin samples, row pass only at the sampled
//!   columns (VLFeat: 2 × 128 full-image convolutions).
//! * Fast mode: the triangular filter needs full integrals along each column (the rounding of
//!   VLFeat's integral-image algorithm is reproduced), but the row pass runs only on sampled
//!   rows and all outputs are formed only where sampled.
//! * The gradient is kept quantised (bin, two weights per pixel) and expanded to the eight
//!   planes on the fly, lanes interleaved `[x][θ]` so the passes vectorise across x and θ.

use crate::vlmath::{EPSILON_F, fast_atan2, fast_sqrt, floor_i, mod_2pi};

/// Orientation bins.
pub const NUM_BIN_T: usize = 8;
/// Spatial bins along x and along y.
pub const NUM_BIN_XY: usize = 4;
/// Descriptor dimension (4 × 4 × 8).
pub const DESCRIPTOR_SIZE: usize = NUM_BIN_T * NUM_BIN_XY * NUM_BIN_XY;

/// Lanes per strip of the column pass in flat mode: 32 columns × 8 orientations, so that the
/// integral buffer (height × lanes) stays in L2.
const STRIP_LANES: usize = 256;

/// Geometry of one single-scale run. Bounds are inclusive, already clipped to the image.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Geometry {
    pub width: usize,
    pub height: usize,
    pub bin_size: usize,
    pub step: usize,
    pub bounds: [usize; 4],
    pub fast: bool,
    pub window_size: f32,
}

impl Geometry {
    /// Side of the square spanned by the bin centres plus one (`frameSizeX` in VLFeat).
    pub fn frame_size(&self) -> usize {
        self.bin_size * (NUM_BIN_XY - 1) + 1
    }

    /// Upper-left bin centres of the frames along one axis: from `min` by `step` while the
    /// frame fits before `max` (`framex <= boundMaxX - frameSizeX + 1`).
    fn frame_origins(&self, min: usize, max: usize) -> Vec<usize> {
        let fs = self.frame_size();
        if max + 1 < min + fs {
            return Vec::new();
        }
        (min..=max + 1 - fs).step_by(self.step).collect()
    }

    pub fn origins_x(&self) -> Vec<usize> {
        self.frame_origins(self.bounds[0], self.bounds[2])
    }

    pub fn origins_y(&self) -> Vec<usize> {
        self.frame_origins(self.bounds[1], self.bounds[3])
    }
}

/// The gradient field quantised as VLFeat does: pixel `p` puts `w0[p]` into orientation bin
/// `bin[p]` and `w1[p]` into bin `bin[p] + 1 (mod 8)`; the other six planes are zero there.
/// 9 bytes per pixel instead of the 32 of eight dense planes.
pub(crate) struct QuantizedGradient<'a> {
    pub width: usize,
    pub bin: &'a [u8],
    pub w0: &'a [f32],
    pub w1: &'a [f32],
}

impl QuantizedGradient<'_> {
    /// Dense planes of pixels `p0 ..`, layout `[p][θ]`, exactly the contents VLFeat's `grads`
    /// buffers hold there (zeros where nothing was written).
    fn expand_range(&self, p0: usize, planes: &mut [f32]) {
        for (g, px) in planes.chunks_exact_mut(NUM_BIN_T).enumerate() {
            // Zero the lanes, then two direct stores (building the lanes in a temporary and
            // copying it out stalls on store-to-load forwarding).
            let p = p0 + g;
            px.fill(0.0);
            let b = self.bin[p] as usize;
            px[b] = self.w0[p];
            px[(b + 1) % NUM_BIN_T] = self.w1[p];
        }
    }

    /// All dense planes, layout `[y][x][θ]` (for the Gaussian mode's repeated row reads).
    fn expand(&self, planes: &mut [f32]) {
        self.expand_range(0, planes);
    }
}

/// Gradient modulus split linearly between the two nearest of 8 orientation bins,
/// `vl_dsift_process`'s first loop: central differences inside, one-sided at the border,
/// VLFeat's fast `atan2`/`sqrt`. Fills `bin`, `w0`, `w1` (one entry per pixel).
///
/// The per-pixel arithmetic is split into branch-free row loops (differences, polar
/// quantisation) so that they vectorise; the values are those of VLFeat's scalar loop.
pub(crate) fn quantize_gradients(
    image: &[f32],
    width: usize,
    height: usize,
    bin: &mut [u8],
    w0: &mut [f32],
    w1: &mut [f32],
) {
    let mut gx = vec![0.0f32; width];
    let mut gy = vec![0.0f32; width];
    for y in 0..height {
        let row = &image[y * width..(y + 1) * width];
        let up = if y == 0 {
            row
        } else {
            &image[(y - 1) * width..y * width]
        };
        let down = if y + 1 == height {
            row
        } else {
            &image[(y + 1) * width..(y + 2) * width]
        };
        if y == 0 || y + 1 == height {
            for ((g, &d), &u) in gy.iter_mut().zip(down).zip(up) {
                *g = d - u;
            }
        } else {
            for ((g, &d), &u) in gy.iter_mut().zip(down).zip(up) {
                *g = 0.5f32 * (d - u);
            }
        }
        gx[0] = row[1] - row[0];
        gx[width - 1] = row[width - 1] - row[width - 2];
        for (g, w) in gx[1..width - 1].iter_mut().zip(row.windows(3)) {
            *g = 0.5f32 * (w[2] - w[0]);
        }
        let range = y * width..(y + 1) * width;
        for (((b, a), c), (&gx, &gy)) in bin[range.clone()]
            .iter_mut()
            .zip(&mut w0[range.clone()])
            .zip(&mut w1[range])
            .zip(gx.iter().zip(&gy))
        {
            let (qb, qa, qc) = quantize_gradient(gx, gy);
            *b = (qb % NUM_BIN_T as u32) as u8;
            *a = qa;
            *c = qc;
        }
    }
}

/// One pixel of VLFeat's gradient quantisation: `(bin, (1 − r)·|g|, r·|g|)` with
/// `t = mod2π(atan2(gy, gx)) · 8/(2π)`, `bin = ⌊t⌋`, `r = t − bin`.
#[inline(always)]
fn quantize_gradient(gx: f32, gy: f32) -> (u32, f32, f32) {
    let angle = fast_atan2(gy, gx);
    let modulus = fast_sqrt(gx * gx + gy * gy);
    // `numBinT / (2*VL_PI)` is an int/double division in C, and the product is taken in double.
    let bins_per_radian = NUM_BIN_T as f64 / (2.0 * std::f64::consts::PI);
    let nt = (mod_2pi(angle) as f64 * bins_per_radian) as f32;
    // nt ≥ 0 (mod_2pi's range; also −0.0), where vl_floor_f is plain truncation.
    debug_assert!(nt.is_nan() || (nt >= 0.0 && floor_i(nt) == nt as i64));
    let bint = nt as u32;
    let rbint = nt - bint as f32;
    (bint, (1.0f32 - rbint) * modulus, rbint * modulus)
}

/// `_vl_dsift_new_kernel`: triangular (bilinear) bin weight times the Gaussian window centred on
/// the descriptor, sampled at offsets −(bin_size−1) … bin_size−1 from the bin centre.
fn gaussian_bin_kernel(bin_size: usize, bin_index: usize, window_size: f32) -> Vec<f32> {
    let bs = bin_size as f32;
    let delta = bs * (bin_index as f32 - 0.5f32 * (NUM_BIN_XY - 1) as f32);
    let sigma = bs * window_size;
    let w = bin_size as i64 - 1;
    (-w..=w)
        .map(|x| {
            let z = (x as f32 - delta) / sigma;
            (1.0f32 - (x as f32).abs() / bs) * (-0.5f32 * z * z).exp()
        })
        .collect()
}

/// `_vl_dsift_get_bin_window_mean`: mean of the Gaussian window over a bin's support, the
/// weight the fast mode applies to the flat-window histogram of that bin.
fn bin_window_mean(bin_size: usize, bin_index: usize, window_size: f32) -> f32 {
    let bs = bin_size as f32;
    let delta = bs * (bin_index as f32 - 0.5f32 * (NUM_BIN_XY - 1) as f32);
    let sigma = bs * window_size;
    let w = bin_size as i64 - 1;
    let mut acc = 0.0f32;
    for x in -w..=w {
        let z = (x as f32 - delta) / sigma;
        acc += (-0.5f32 * z * z).exp();
    }
    acc / (2 * bin_size - 1) as f32
}

/// Per-thread scratch buffers, reused across calls: the orientation planes of a 640 × 480
/// image alone are 9.8 MB, and fresh allocations of that size cost page faults every call.
#[derive(Default)]
struct Scratch {
    bin: Vec<u8>,
    w0: Vec<f32>,
    w1: Vec<f32>,
    planes: Vec<f32>,
    pass1: Vec<f32>,
    pass2: Vec<f32>,
    buffer: Vec<f32>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// `v[..n]`, growing `v` if needed. Contents are unspecified: callers overwrite every element.
fn scratch<T: Copy + Default>(v: &mut Vec<T>, n: usize) -> &mut [T] {
    if v.len() < n {
        v.resize(n, T::default());
    }
    &mut v[..n]
}

/// Runs dense SIFT on one image at one scale, appending frames `(x, y, norm)` and normalised
/// descriptors (VLFeat bin order `θ + 8·x_bin + 32·y_bin`). Returns the number of frames added.
/// The caller has validated sizes, finiteness and bounds.
pub(crate) fn dsift_into(
    image: &[f32],
    geom: &Geometry,
    frames: &mut Vec<[f32; 3]>,
    descriptors: &mut Vec<f32>,
) -> usize {
    let xs = geom.origins_x();
    let ys = geom.origins_y();
    let n = xs.len() * ys.len();
    if n == 0 {
        return 0;
    }
    let start = descriptors.len();
    descriptors.resize(start + n * DESCRIPTOR_SIZE, 0.0);
    let descr = &mut descriptors[start..];
    SCRATCH.with(|s| {
        let s = &mut *s.borrow_mut();
        let np = geom.width * geom.height;
        let (bin, w0, w1) = (
            scratch(&mut s.bin, np),
            scratch(&mut s.w0, np),
            scratch(&mut s.w1, np),
        );
        quantize_gradients(image, geom.width, geom.height, bin, w0, w1);
        let grad = QuantizedGradient {
            width: geom.width,
            bin,
            w0,
            w1,
        };
        if geom.fast {
            flat_window(
                &grad,
                geom,
                &xs,
                &ys,
                descr,
                &mut s.pass1,
                &mut s.pass2,
                &mut s.buffer,
            );
        } else {
            let planes = scratch(&mut s.planes, np * NUM_BIN_T);
            grad.expand(planes);
            gaussian_window(planes, geom, &xs, &ys, descr, &mut s.pass1);
        }
    });

    let fs = geom.frame_size();
    let norm_constant = (fs * fs) as f32;
    let delta_center = 0.5f32 * geom.bin_size as f32 * (NUM_BIN_XY - 1) as f32;
    frames.reserve(n);
    let mut k = 0;
    for group in descr.chunks_mut(GROUP * DESCRIPTOR_SIZE) {
        for mass in finalize_descriptors(group, norm_constant) {
            let (fy, fx) = (ys[k / xs.len()], xs[k % xs.len()]);
            frames.push([fx as f32 + delta_center, fy as f32 + delta_center, mass]);
            k += 1;
        }
    }
    n
}

/// Descriptors finalised together: their reductions are independent dependency chains, so
/// interleaving them hides the float-add latency without changing any summation order.
const GROUP: usize = 8;

/// For each descriptor of `group` (up to [`GROUP`]): mass `Σh / normConstant` (VLFeat's
/// "norm"), then `_vl_dsift_normalize_histogram`, clamp at 0.2, normalise again. Sums run in
/// index order as in VLFeat.
fn finalize_descriptors(group: &mut [f32], norm_constant: f32) -> impl Iterator<Item = f32> {
    let m = group.len() / DESCRIPTOR_SIZE;
    let mass = interleaved_sums(group, m, |v| v);
    let mass = mass.map(|v| v / norm_constant);
    normalize_histograms(group, m);
    for v in group.iter_mut() {
        if *v > 0.2f32 {
            *v = 0.2f32;
        }
    }
    normalize_histograms(group, m);
    mass.into_iter().take(m)
}

/// `Σ_i f(d_j[i])` for the `m` descriptors `d_j` of `group`, each summed in index order.
#[inline(always)]
fn interleaved_sums(group: &[f32], m: usize, f: impl Fn(f32) -> f32) -> [f32; GROUP] {
    let mut acc = [0.0f32; GROUP];
    if m == GROUP {
        // Full group: fixed trip counts, so the eight chains are unrolled side by side.
        for i in 0..DESCRIPTOR_SIZE {
            for j in 0..GROUP {
                acc[j] += f(group[j * DESCRIPTOR_SIZE + i]);
            }
        }
    } else {
        for (a, d) in acc.iter_mut().zip(group.chunks_exact(DESCRIPTOR_SIZE)) {
            for &v in d {
                *a += f(v);
            }
        }
    }
    acc
}

/// `_vl_dsift_normalize_histogram` on `m` descriptors: divide by the fast L2 norm plus
/// `VL_EPSILON_F`.
fn normalize_histograms(group: &mut [f32], m: usize) {
    let norm = interleaved_sums(group, m, |v| v * v);
    for (d, &norm) in group.chunks_exact_mut(DESCRIPTOR_SIZE).zip(&norm) {
        let norm = fast_sqrt(norm) + EPSILON_F;
        for v in d.iter_mut() {
            *v /= norm;
        }
    }
}

/// Gaussian-windowed mode (`_vl_dsift_with_gaussian_window`): for each spatial bin, separable
/// convolution of every orientation plane by the bin's kernel (column pass, then row pass),
/// replicate padding, sampled at the bin centres. Each sample is accumulated tap by tap in
/// `vl_imconvcol_vf`'s order: `Σ_j src[clamp(c − W + j)] · k[2W − j]`.
fn gaussian_window(
    grads: &[f32],
    geom: &Geometry,
    xs: &[usize],
    ys: &[usize],
    descr: &mut [f32],
    pass1: &mut Vec<f32>,
) {
    let (width, height, bs) = (geom.width, geom.height, geom.bin_size);
    let lanes = width * NUM_BIN_T;
    let wr = bs - 1;
    let taps = 2 * wr + 1;
    let column_pass = scratch(pass1, ys.len() * lanes);
    let kernels: Vec<Vec<f32>> = (0..NUM_BIN_XY)
        .map(|b| gaussian_bin_kernel(bs, b, geom.window_size))
        .collect();
    for (biny, yker) in kernels.iter().enumerate() {
        // Column pass at the rows this bin samples, all columns and orientations at once.
        for (k, &fy) in ys.iter().enumerate() {
            let r = (fy + biny * bs) as isize;
            let acc = &mut column_pass[k * lanes..(k + 1) * lanes];
            acc.fill(0.0);
            for j in 0..taps {
                let src_row = (r - wr as isize + j as isize).clamp(0, height as isize - 1) as usize;
                let src = &grads[src_row * lanes..(src_row + 1) * lanes];
                let c = yker[taps - 1 - j];
                for (a, &v) in acc.iter_mut().zip(src) {
                    *a += v * c;
                }
            }
        }
        // Row pass at the sampled columns, 8 orientations per sample.
        for (binx, xker) in kernels.iter().enumerate() {
            let offset = biny * NUM_BIN_XY * NUM_BIN_T + binx * NUM_BIN_T;
            for (ky, row) in column_pass.chunks_exact(lanes).enumerate() {
                for (kx, &fx) in xs.iter().enumerate() {
                    let c0 = (fx + binx * bs) as isize - wr as isize;
                    let mut acc = [0.0f32; NUM_BIN_T];
                    if c0 >= 0 && c0 as usize + taps <= width {
                        // Interior: the taps are one contiguous window, no clamping.
                        let window =
                            &row[c0 as usize * NUM_BIN_T..(c0 as usize + taps) * NUM_BIN_T];
                        for (src, &c) in window.chunks_exact(NUM_BIN_T).zip(xker.iter().rev()) {
                            for t in 0..NUM_BIN_T {
                                acc[t] += src[t] * c;
                            }
                        }
                    } else {
                        for j in 0..taps {
                            let col = (c0 + j as isize).clamp(0, width as isize - 1) as usize;
                            let src = &row[col * NUM_BIN_T..(col + 1) * NUM_BIN_T];
                            let c = xker[taps - 1 - j];
                            for t in 0..NUM_BIN_T {
                                acc[t] += src[t] * c;
                            }
                        }
                    }
                    let f = ky * xs.len() + kx;
                    descr[f * DESCRIPTOR_SIZE + offset..][..NUM_BIN_T].copy_from_slice(&acc);
                }
            }
        }
    }
}

/// Sorted distinct positions `origin + b · bin_size` sampled by some bin, and the inverse map.
fn sampled_positions(origins: &[usize], bin_size: usize, len: usize) -> (Vec<usize>, Vec<usize>) {
    let mut pos: Vec<usize> = (0..NUM_BIN_XY)
        .flat_map(|b| origins.iter().map(move |&o| o + b * bin_size))
        .collect();
    pos.sort_unstable();
    pos.dedup();
    let mut index = vec![usize::MAX; len];
    for (i, &p) in pos.iter().enumerate() {
        index[p] = i;
    }
    (pos, index)
}

/// Flat-window mode (`_vl_dsift_with_flat_window`): convolution by the unit-integral triangular
/// kernel of half-width `bin_size` (`vl_imconvcoltri_f`, column pass then row pass), then each
/// bin is weighted by `bin_size² · mean(Gaussian window over the bin)`.
#[allow(clippy::too_many_arguments)]
fn flat_window(
    grad: &QuantizedGradient,
    geom: &Geometry,
    xs: &[usize],
    ys: &[usize],
    descr: &mut [f32],
    pass1: &mut Vec<f32>,
    pass2: &mut Vec<f32>,
    buffer: &mut Vec<f32>,
) {
    let (width, height, bs) = (geom.width, geom.height, geom.bin_size);
    let lanes = width * NUM_BIN_T;
    let (rows, row_index) = sampled_positions(ys, bs, height);
    let (cols, col_index) = sampled_positions(xs, bs, width);
    let nr = rows.len();
    let buffer = scratch(buffer, (height.max(width) + bs + 1) * STRIP_LANES);

    // Column pass: full integrals along y (as VLFeat, so the rounding matches), kept only at the
    // sampled rows, stored as `[x][row][θ]` so that the row pass runs over contiguous lanes.
    let column_pass = scratch(pass1, width * nr * NUM_BIN_T);
    let mut l0 = 0;
    while l0 < lanes {
        let l = STRIP_LANES.min(lanes - l0);
        tri_conv_lanes(
            &PlaneStrip { grad, l0 },
            l,
            height,
            bs,
            &rows,
            buffer,
            |k, v| {
                for (g, group) in v.chunks_exact(NUM_BIN_T).enumerate() {
                    let x = l0 / NUM_BIN_T + g;
                    column_pass[(x * nr + k) * NUM_BIN_T..][..NUM_BIN_T].copy_from_slice(group);
                }
            },
        );
        l0 += l;
    }

    // Row pass over x for all sampled rows at once (lanes = row × θ), kept at sampled columns,
    // stored as `[row][col][θ]`.
    let row_lanes = nr * NUM_BIN_T;
    let row_pass = scratch(pass2, nr * cols.len() * NUM_BIN_T);
    let mut l0 = 0;
    while l0 < row_lanes {
        let l = STRIP_LANES.min(row_lanes - l0);
        let signal = DenseStrip {
            data: column_pass,
            stride: row_lanes,
            l0,
        };
        tri_conv_lanes(&signal, l, width, bs, &cols, buffer, |ci, v| {
            for (g, group) in v.chunks_exact(NUM_BIN_T).enumerate() {
                let ri = l0 / NUM_BIN_T + g;
                row_pass[(ri * cols.len() + ci) * NUM_BIN_T..][..NUM_BIN_T].copy_from_slice(group);
            }
        });
        l0 += l;
    }

    // Bin weights: `wy *= binSizeY; wx *= binSizeX; w = wx * wy` in VLFeat's order.
    let means: Vec<f32> = (0..NUM_BIN_XY)
        .map(|b| bin_window_mean(bs, b, geom.window_size) * bs as f32)
        .collect();
    for (ky, &fy) in ys.iter().enumerate() {
        for (kx, &fx) in xs.iter().enumerate() {
            let d = &mut descr[(ky * xs.len() + kx) * DESCRIPTOR_SIZE..][..DESCRIPTOR_SIZE];
            for (biny, &wy) in means.iter().enumerate() {
                let ri = row_index[fy + biny * bs];
                for (binx, &wx) in means.iter().enumerate() {
                    let w = wx * wy;
                    let ci = col_index[fx + binx * bs];
                    let src = &row_pass[(ri * cols.len() + ci) * NUM_BIN_T..][..NUM_BIN_T];
                    let dst =
                        &mut d[biny * NUM_BIN_XY * NUM_BIN_T + binx * NUM_BIN_T..][..NUM_BIN_T];
                    for t in 0..NUM_BIN_T {
                        dst[t] = w * src[t];
                    }
                }
            }
        }
    }
}

/// A multi-lane signal for [`tri_conv_lanes`]: sample `i` is a group of lanes.
trait LaneSignal {
    /// `dst = sample(i)`.
    fn load(&self, i: usize, dst: &mut [f32]);
    /// `dst = next + sample(i)`, lane by lane.
    fn add(&self, i: usize, next: &[f32], dst: &mut [f32]);
}

/// Lanes `[l0, l0 + l)` of a dense `[i][lane]` array with row stride `stride`.
struct DenseStrip<'a> {
    data: &'a [f32],
    stride: usize,
    l0: usize,
}

impl LaneSignal for DenseStrip<'_> {
    fn load(&self, i: usize, dst: &mut [f32]) {
        let o = i * self.stride + self.l0;
        dst.copy_from_slice(&self.data[o..o + dst.len()]);
    }
    fn add(&self, i: usize, next: &[f32], dst: &mut [f32]) {
        let o = i * self.stride + self.l0;
        for ((d, &n), &x) in dst.iter_mut().zip(next).zip(&self.data[o..o + next.len()]) {
            *d = n + x;
        }
    }
}

/// Image row `i` of the orientation planes, lanes `x·8 + θ` from `l0`, expanded on the fly from
/// the quantised gradient (so the 8 dense planes are never written to memory).
struct PlaneStrip<'a, 'g> {
    grad: &'a QuantizedGradient<'g>,
    l0: usize,
}

impl LaneSignal for PlaneStrip<'_, '_> {
    fn load(&self, i: usize, dst: &mut [f32]) {
        let p0 = i * self.grad.width + self.l0 / NUM_BIN_T;
        self.grad.expand_range(p0, dst);
    }
    fn add(&self, i: usize, next: &[f32], dst: &mut [f32]) {
        let p0 = i * self.grad.width + self.l0 / NUM_BIN_T;
        // `next + 0.0` on the six empty planes (not a copy: it turns −0.0 into +0.0 exactly as
        // adding VLFeat's zero-filled plane does), then the two occupied planes.
        for (d, &n) in dst.iter_mut().zip(next) {
            *d = n + 0.0;
        }
        for (g, (d, n)) in dst
            .chunks_exact_mut(NUM_BIN_T)
            .zip(next.chunks_exact(NUM_BIN_T))
            .enumerate()
        {
            let p = p0 + g;
            let b0 = self.grad.bin[p] as usize;
            let b1 = (b0 + 1) % NUM_BIN_T;
            d[b0] = n[b0] + self.grad.w0[p];
            d[b1] = n[b1] + self.grad.w1[p];
        }
    }
}

/// `vl_imconvcoltri_f` with continuity padding along a signal of length `n` with `l`
/// independent lanes, evaluated for all lanes at once. For each `outputs[k]` it calls
/// `emit(k, values)` with the `l` filtered values.
///
/// VLFeat's four steps — integrate backward, box difference forward (with the continuity
/// correction at the far end), integrate forward, box difference backward — are kept with their
/// float32 operations and order; the middle two are fused into one sweep (each row's difference
/// only reads rows the sweep has not yet overwritten), and only the requested outputs are formed.
fn tri_conv_lanes<S: LaneSignal>(
    signal: &S,
    l: usize,
    n: usize,
    filter_size: usize,
    outputs: &[usize],
    buffer: &mut [f32],
    mut emit: impl FnMut(usize, &[f32]),
) {
    let fsz = filter_size;
    let scale = (1.0f64 / (fsz as f64 * fsz as f64)) as f32;
    // Buffer row b holds signal index b − fsz, rows 0 ..= n − 1 + fsz; one spare row at the end
    // keeps the original last integral and then serves as the output scratch row.
    let rows = n + fsz;
    let (buf, spare) = buffer[..(rows + 1) * l].split_at_mut(rows * l);

    // Integrate backward: B[b] = B[b+1] + x[b − fsz]; the padding rows keep adding x[0].
    signal.load(n - 1, &mut buf[(rows - 1) * l..]);
    for b in (0..rows - 1).rev() {
        let (lo, hi) = buf.split_at_mut((b + 1) * l);
        signal.add(b.saturating_sub(fsz), &hi[..l], &mut lo[b * l..]);
    }

    let last = &mut spare[..l];
    last.copy_from_slice(&buf[(rows - 1) * l..]);

    // Fused: D[b] = B[b] − B[b + fsz]   (b < n), or B[b] − B_last · (n − fsz − y) (b ≥ n);
    // then F[b] = D[b] + F[b − 1] (F[0] = D[0]).
    for b in 0..rows {
        let (lo, hi) = buf.split_at_mut(b * l);
        let (cur, ahead) = hi.split_at_mut(l);
        if b < n {
            let ahead = &ahead[(fsz - 1) * l..fsz * l];
            for (d, &a) in cur.iter_mut().zip(ahead) {
                *d -= a;
            }
        } else {
            let factor = (n as i64 - fsz as i64 - (b as i64 - fsz as i64)) as f32;
            for (d, &v) in cur.iter_mut().zip(last.iter()) {
                *d -= v * factor;
            }
        }
        if b > 0 {
            let prev = &lo[(b - 1) * l..];
            for (d, &p) in cur.iter_mut().zip(prev) {
                *d += p;
            }
        }
    }

    // Box difference backward at the requested outputs.
    let out = last;
    for (k, &y) in outputs.iter().enumerate() {
        let cur = &buf[(y + fsz) * l..(y + fsz + 1) * l];
        let back = &buf[y * l..(y + 1) * l];
        for ((o, &c), &b) in out.iter_mut().zip(cur).zip(back) {
            *o = scale * (c - b);
        }
        emit(k, out);
    }
}
