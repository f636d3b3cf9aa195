//! One depth view → one image feature vector (paper §IV-A, §IV-B): crop to the garment, resize
//! the crop to a fixed size, dense SIFT on the on-object frames, Lasso codes over the codebook,
//! spatial-pyramid max pooling.
//!
//! **Crop and resize.** The crop is the garment mask's bounding box plus `crop_margin_px`
//! ([`depth_render::crop_to_mask`]), then resized so that its longer side is
//! `crop_size_px` pixels, by a box filter that averages only valid on-object depths (a resized
//! pixel is on the object when at least half of its source box is). Fixing the crop size makes
//! the descriptors independent of the camera distance, resolution and focal length: a frame
//! from a sensor with other intrinsics is handled by this same resize, and the grid of SIFT
//! frames (hence the cost of a view) is bounded whatever the input.

use crate::error::Result;
use classifier::{CodesView, PyramidConfig, spatial_pyramid_pool};
use depth_render::{DepthFrame, crop_to_mask};
use features::{DenseSift, Descriptors};
use sparse_code::{Codes, Encoder};

/// A depth crop resized for dense SIFT: depth in metres (NaN = no return), mask 255 on the garment.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewCrop {
    pub width: usize,
    pub height: usize,
    pub depth: Vec<f32>,
    pub mask: Vec<u8>,
    /// The garment's mask height, width and √area in the full frame, pixels, times its median
    /// valid depth, metres (so metres × focal length); zeros where no depth is valid.
    pub extent: [f32; 3],
    /// The object's outline and surface in the full frame (for telling a garment from other
    /// objects, [`super::range`]).
    pub shape: Shape,
}

/// How the segmented object looks, beyond its size: a box or a wall has a full, compact outline
/// and a planar surface; a hanging garment has a ragged outline and folds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shape {
    /// Mask pixels over bounding-box pixels, (0, 1].
    pub fill: f32,
    /// Perimeter² / (4π · area) of the mask, counting pixel edges (≥ 1; 4/π for a square).
    pub compactness: f32,
    /// Mask pixels over the area of the mask's convex hull (solidity), (0, 1]: 1 for a convex
    /// object such as a box, less for sleeves, legs and folds.
    pub solidity: f32,
    /// RMS depth residual (metres) of the object's points about their least-squares plane in
    /// camera space, over [`ViewCrop::extent`]`[2]` (pixels × metres): times the focal length
    /// (pixels) it is the residual over the object's √area in metres, 0 for a flat face.
    pub relief: f32,
}

impl ViewCrop {
    /// The garment's height, width and √area in metres, for a focal length in pixels.
    pub fn metric_extent(&self, focal_px: f64) -> [f32; 3] {
        let f = focal_px as f32;
        self.extent.map(|e| e / f)
    }

    /// Brings [`Self::extent`] to one focal length for a camera whose `fx` and `fy` may differ,
    /// and returns that focal length (their geometric mean): the height in rows is then as if
    /// over `fy`, the width in columns as if over `fx`, the √area over `√(fx·fy)`.
    pub fn to_one_focal(&mut self, cam: &super::camera::Pinhole) -> f64 {
        let focal = (cam.fx * cam.fy).sqrt();
        self.extent[0] *= (focal / cam.fy) as f32;
        self.extent[1] *= (focal / cam.fx) as f32;
        focal
    }
}

/// Crops a frame to its mask and resizes the crop (longer side = `size`); `None` when the mask
/// is empty.
pub fn crop_and_resize(
    width: usize,
    height: usize,
    depth: &[f32],
    mask: &[u8],
    margin: usize,
    size: usize,
) -> Option<ViewCrop> {
    if depth.len() != width * height || mask.len() != width * height || size == 0 {
        return None;
    }
    let frame = DepthFrame {
        width,
        height,
        depth: depth.to_vec(),
        mask: mask.to_vec(),
    };
    let c = crop_to_mask(&frame, margin)?;
    let mut r = resize(c.width, c.height, &c.depth, &c.mask, size);
    r.extent = extent(c.width, c.height, &c.depth, &c.mask);
    r.shape = shape(
        &c,
        (width as f64 / 2.0, height as f64 / 2.0),
        r.extent[2] as f64,
    );
    Some(r)
}

/// [`ViewCrop::extent`] of a crop.
fn extent(w: usize, h: usize, depth: &[f32], mask: &[u8]) -> [f32; 3] {
    let (mut x0, mut x1, mut y0, mut y1, mut n) = (usize::MAX, 0, usize::MAX, 0, 0usize);
    let mut z = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if mask[i] != 0 {
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
                n += 1;
                if depth[i].is_finite() && depth[i] > 0.0 {
                    z.push(depth[i]);
                }
            }
        }
    }
    if z.is_empty() {
        return [0.0; 3];
    }
    let mid = z.len() / 2;
    let (_, &mut med, _) = z.select_nth_unstable_by(mid, f32::total_cmp);
    [
        (y1 + 1 - y0) as f32 * med,
        (x1 + 1 - x0) as f32 * med,
        (n as f32).sqrt() * med,
    ]
}

/// [`Shape`] of a crop whose full frame has its principal point near `centre` (pixels);
/// `sqrt_area` is [`ViewCrop::extent`]`[2]` (pixels × metres).
///
/// The plane is fitted as `z = a·u·z + b·v·z + c`, `(u, v)` the pixel offsets from the centre:
/// that is `z·(1 − a·u − b·v) = c`, every plane of camera space not through the camera, and it is
/// linear in `(a, b, c)` without the focal length.
fn shape(c: &depth_render::Crop, centre: (f64, f64), sqrt_area: f64) -> Shape {
    let (w, h) = (c.width, c.height);
    // The outline is that of the mask with its holes filled: a sensor's dropouts inside an
    // object (a box's face as much as a garment) are not part of its outline.
    let filled = fill_holes(w, h, &c.mask);
    let on = |x: isize, y: isize| {
        x >= 0
            && y >= 0
            && (x as usize) < w
            && (y as usize) < h
            && filled[y as usize * w + x as usize] != 0
    };
    let (mut n, mut edges) = (0usize, 0usize);
    let (mut x0, mut x1, mut y0, mut y1) = (usize::MAX, 0, usize::MAX, 0);
    // Normal equations of the plane fit (Σ rᵢ rᵢᵀ, Σ rᵢ zᵢ with r = (u z, v z, 1)).
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    let mut pts = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if filled[y * w + x] == 0 {
                continue;
            }
            n += 1;
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            let (xi, yi) = (x as isize, y as isize);
            edges += [(1, 0), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .filter(|(dx, dy)| !on(xi + dx, yi + dy))
                .count();
            let z = c.depth[y * w + x] as f64;
            if c.mask[y * w + x] != 0 && z.is_finite() && z > 0.0 {
                let u = (c.x0 + x) as f64 + 0.5 - centre.0;
                let v = (c.y0 + y) as f64 + 0.5 - centre.1;
                let r = nalgebra::Vector3::new(u * z, v * z, 1.0);
                ata += r * r.transpose();
                atb += r * z;
                pts.push((r, z));
            }
        }
    }
    if n == 0 {
        return Shape::default();
    }
    let bbox = ((x1 + 1 - x0) * (y1 + 1 - y0)) as f64;
    let solidity = (n as f64 / hull_area(w, h, &filled).max(n as f64)) as f32;
    let relief = match ata.try_inverse() {
        Some(inv) if pts.len() >= 3 && sqrt_area > 0.0 => {
            let p = inv * atb;
            let ss: f64 = pts.iter().map(|(r, z)| (z - p.dot(r)).powi(2)).sum();
            // rms in metres over √area in pixel-metres: the caller multiplies by the focal
            // length to make it dimensionless.
            (ss / pts.len() as f64).sqrt() / sqrt_area
        }
        _ => 0.0,
    };
    Shape {
        fill: (n as f64 / bbox) as f32,
        compactness: ((edges * edges) as f64 / (4.0 * std::f64::consts::PI * n as f64)) as f32,
        solidity,
        relief: relief as f32,
    }
}

/// `mask` with every background region that does not reach the border set (4-connected).
fn fill_holes(w: usize, h: usize, mask: &[u8]) -> Vec<u8> {
    let mut outside = vec![false; w * h];
    let mut stack: Vec<usize> = (0..w * h)
        .filter(|&i| {
            let (x, y) = (i % w, i / w);
            (x == 0 || y == 0 || x + 1 == w || y + 1 == h) && mask[i] == 0
        })
        .collect();
    for &i in &stack {
        outside[i] = true;
    }
    while let Some(i) = stack.pop() {
        for j in ::features::neighbours4(i, w, h) {
            if !outside[j] && mask[j] == 0 {
                outside[j] = true;
                stack.push(j);
            }
        }
    }
    outside.iter().map(|&o| if o { 0 } else { 255 }).collect()
}

/// Area (pixels) of the convex hull of a crop's mask pixels, taken as unit squares: the hull
/// of each row's outermost pixel corners (Andrew's monotone chain), by the shoelace formula.
fn hull_area(w: usize, h: usize, mask: &[u8]) -> f64 {
    let mut pts: Vec<(i64, i64)> = Vec::new();
    for y in 0..h {
        let row = &mask[y * w..(y + 1) * w];
        if let (Some(l), Some(r)) = (
            row.iter().position(|&m| m != 0),
            row.iter().rposition(|&m| m != 0),
        ) {
            let (y, l, r) = (y as i64, l as i64, r as i64 + 1);
            pts.extend([(l, y), (l, y + 1), (r, y), (r, y + 1)]);
        }
    }
    pts.sort_unstable();
    pts.dedup();
    if pts.len() < 3 {
        return 0.0;
    }
    let cross = |o: (i64, i64), a: (i64, i64), b: (i64, i64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(i64, i64)> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let it: Box<dyn Iterator<Item = &(i64, i64)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in it {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    let twice: i64 = (0..hull.len())
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum();
    twice.abs() as f64 / 2.0
}

/// Box-filter resize to longer side `size` (averaging only valid on-object depths).
pub fn resize(w: usize, h: usize, depth: &[f32], mask: &[u8], size: usize) -> ViewCrop {
    let scale = size as f64 / w.max(h) as f64;
    let ow = ((w as f64 * scale).round() as usize).clamp(1, size);
    let oh = ((h as f64 * scale).round() as usize).clamp(1, size);
    let (sx, sy) = (w as f64 / ow as f64, h as f64 / oh as f64);
    let mut od = vec![f32::NAN; ow * oh];
    let mut om = vec![0u8; ow * oh];
    for oy in 0..oh {
        let y0 = (oy as f64 * sy).floor() as usize;
        let y1 = (((oy + 1) as f64 * sy).floor() as usize).max(y0 + 1).min(h);
        for ox in 0..ow {
            let x0 = (ox as f64 * sx).floor() as usize;
            let x1 = (((ox + 1) as f64 * sx).floor() as usize).max(x0 + 1).min(w);
            let (mut sum, mut valid, mut on) = (0.0f64, 0usize, 0usize);
            for y in y0..y1 {
                for x in x0..x1 {
                    let i = y * w + x;
                    if mask[i] != 0 {
                        on += 1;
                        let d = depth[i];
                        if d.is_finite() && d > 0.0 {
                            sum += d as f64;
                            valid += 1;
                        }
                    }
                }
            }
            let area = (y1 - y0) * (x1 - x0);
            if 2 * on >= area && on > 0 {
                om[oy * ow + ox] = 255;
                if valid > 0 {
                    od[oy * ow + ox] = (sum / valid as f64) as f32;
                }
            }
        }
    }
    ViewCrop {
        width: ow,
        height: oh,
        depth: od,
        mask: om,
        extent: [0.0; 3],
        shape: Shape::default(),
    }
}

/// Dense SIFT on a resized crop (depth mapped to intensity, off-object frames dropped).
pub fn sift(dsift: &DenseSift, crop: &ViewCrop) -> Result<Descriptors> {
    Ok(dsift.extract_depth(&crop.depth, &crop.mask, crop.width, crop.height)?)
}

/// Frame centres normalised to the crop, in [0, 1]², for pyramid pooling.
pub fn positions(d: &Descriptors, crop: &ViewCrop) -> Vec<[f32; 2]> {
    let (w, h) = (
        (crop.width.max(2) - 1) as f32,
        (crop.height.max(2) - 1) as f32,
    );
    d.frames
        .iter()
        .map(|f| [(f[0] / w).clamp(0.0, 1.0), (f[1] / h).clamp(0.0, 1.0)])
        .collect()
}

/// Max-pools codes over the pyramid.
pub fn pool(codes: &Codes, positions: &[[f32; 2]], pyramid: &PyramidConfig) -> Result<Vec<f32>> {
    let view = CodesView::Csr {
        indptr: &codes.indptr,
        indices: &codes.indices,
        values: &codes.values,
        k: codes.k,
    };
    Ok(spatial_pyramid_pool(view, positions, pyramid)?)
}

/// The whole path for one masked frame; `None` when the frame has no garment or no descriptor
/// on it.
// One argument per stage of the path, each the stage's own configuration or input.
#[allow(clippy::too_many_arguments)]
pub fn view_feature(
    width: usize,
    height: usize,
    depth: &[f32],
    mask: &[u8],
    margin: usize,
    size: usize,
    dsift: &DenseSift,
    encoder: &Encoder<'_>,
    pyramid: &PyramidConfig,
) -> Result<Option<Vec<f32>>> {
    let Some(crop) = crop_and_resize(width, height, depth, mask, margin, size) else {
        return Ok(None);
    };
    let d = match sift(dsift, &crop) {
        Ok(d) => d,
        // A sliver of garment too small for one descriptor, or a mask without valid depth.
        Err(crate::Error::Features(
            ::features::Error::TooSmall { .. } | ::features::Error::EmptyObject { .. },
        )) => return Ok(None),
        Err(e) => return Err(e),
    };
    if d.is_empty() {
        return Ok(None);
    }
    let codes = encoder.encode(&d.descriptors)?;
    Ok(Some(pool(&codes, &positions(&d, &crop), pyramid)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resize_averages_valid_object_depths_only() {
        // 4 × 2 crop → longer side 2: each output pixel averages a 2 × 2 box.
        let depth = [1.0, 3.0, 2.0, f32::NAN, 1.0, 1.0, 5.0, 5.0];
        let mask = [255, 255, 255, 255, 0, 255, 0, 0];
        let r = resize(4, 2, &depth, &mask, 2);
        assert_eq!((r.width, r.height), (2, 1));
        // Left box: on-object depths 1, 3, 1 → mean 5/3; 3 of 4 on the object.
        assert!((r.depth[0] - 5.0 / 3.0).abs() < 1e-6);
        assert_eq!(r.mask[0], 255);
        // Right box: on-object 2 and NaN → 2; exactly half on the object counts as on.
        assert_eq!(r.depth[1], 2.0);
        assert_eq!(r.mask[1], 255);
        let r = resize(4, 2, &depth, &[0, 0, 0, 255, 0, 0, 0, 0], 2);
        assert_eq!(r.mask, vec![0, 0]);
        assert!(r.depth.iter().all(|d| d.is_nan()));
    }

    #[test]
    fn crop_then_resize_keeps_aspect_and_bounds_the_size() {
        let (w, h) = (64, 48);
        let mut mask = vec![0u8; w * h];
        let mut depth = vec![f32::NAN; w * h];
        for y in 10..40 {
            for x in 20..35 {
                mask[y * w + x] = 255;
                depth[y * w + x] = 1.0 + 0.01 * x as f32;
            }
        }
        let c = crop_and_resize(w, h, &depth, &mask, 0, 12).unwrap();
        // 15 × 30 crop → 6 × 12.
        assert_eq!((c.width, c.height), (6, 12));
        assert!(c.mask.iter().all(|&m| m == 255));
        assert!(crop_and_resize(w, h, &depth, &vec![0; w * h], 0, 12).is_none());
    }
}
