//! The reference z-buffer rasterizer: pure Rust, rayon over views.
//!
//! Same conventions as the wgpu pipeline: a pixel is covered when its centre (integer `(u, v)`)
//! lies inside the projected triangle, the depth test keeps the largest `1/z` (nearest surface),
//! `1/z` is interpolated with screen-space barycentrics (exact for planar facets), and triangles
//! are clipped against the near plane `z = near` in camera space before projection.

use rayon::prelude::*;

use crate::camera::{Intrinsics, View};
use crate::frame::DepthFrame;
use crate::mesh::Mesh;

/// Renders every view; views are independent, so the work splits over rayon's pool.
pub(crate) fn render(
    meshes: &[Mesh],
    views: &[View],
    intr: &Intrinsics,
    near: f64,
) -> Vec<DepthFrame> {
    views
        .par_iter()
        .map(|v| render_view(meshes, v, intr, near))
        .collect()
}

struct Target<'a> {
    w: usize,
    h: usize,
    /// 1/z of the nearest surface so far; 0 = no surface (1/z > 0 for every visible point).
    inv_depth: &'a mut [f32],
    mask: &'a mut [u8],
}

/// A vertex after projection: pixel coordinates and inverse depth.
#[derive(Clone, Copy)]
struct Screen {
    x: f64,
    y: f64,
    iz: f64,
}

pub(crate) fn render_view(
    meshes: &[Mesh],
    view: &View,
    intr: &Intrinsics,
    near: f64,
) -> DepthFrame {
    let (w, h) = (intr.width as usize, intr.height as usize);
    // The z-buffer holds 1/z and becomes the depth image in place (saves a frame-sized buffer).
    let mut depth = vec![0.0f32; w * h];
    let mut mask = vec![0u8; w * h];
    let mut target = Target {
        w,
        h,
        inv_depth: &mut depth,
        mask: &mut mask,
    };
    let m = view.camera_from_world();
    let mut cam: Vec<[f64; 3]> = Vec::new();
    let mut screen: Vec<Screen> = Vec::new();
    for mesh in meshes {
        cam.clear();
        cam.extend(mesh.vertices.iter().map(|p| {
            let p = [p[0] as f64, p[1] as f64, p[2] as f64];
            let row = |r: &[f64; 4]| r[0] * p[0] + r[1] * p[1] + r[2] * p[2] + r[3];
            [row(&m[0]), row(&m[1]), row(&m[2])]
        }));
        // Vertices are shared by ~6 triangles: project each once.
        screen.clear();
        screen.extend(cam.iter().map(|&p| project(p, intr)));
        let flag = if mesh.is_object { 255 } else { 0 };
        for f in mesh.faces {
            let [a, b, c] = f.map(|i| i as usize);
            if cam[a][2] >= near && cam[b][2] >= near && cam[c][2] >= near {
                draw_triangle(screen[a], screen[b], screen[c], flag, &mut target);
            } else {
                draw_clipped(&[cam[a], cam[b], cam[c]], intr, near, flag, &mut target);
            }
        }
    }
    for d in depth.iter_mut() {
        *d = if *d > 0.0 {
            (1.0 / *d as f64) as f32
        } else {
            f32::NAN
        };
    }
    DepthFrame {
        width: w,
        height: h,
        depth,
        mask,
    }
}

fn project(p: [f64; 3], intr: &Intrinsics) -> Screen {
    let iz = 1.0 / p[2];
    Screen {
        x: intr.fx * p[0] * iz + intr.cx,
        y: intr.fy * p[1] * iz + intr.cy,
        iz,
    }
}

/// Clips a camera-space triangle against `z ≥ near` (Sutherland–Hodgman, at most a quad) and
/// rasterizes the result as a fan.
fn draw_clipped(tri: &[[f64; 3]; 3], intr: &Intrinsics, near: f64, flag: u8, t: &mut Target) {
    let inside = tri.map(|p| p[2] >= near);
    if !inside.iter().any(|&i| i) {
        return;
    }
    let mut poly: [[f64; 3]; 4] = [[0.0; 3]; 4];
    let mut n = 0;
    for i in 0..3 {
        let (a, b) = (tri[i], tri[(i + 1) % 3]);
        let (ina, inb) = (inside[i], inside[(i + 1) % 3]);
        if ina {
            poly[n] = a;
            n += 1;
        }
        if ina != inb {
            let s = (near - a[2]) / (b[2] - a[2]);
            poly[n] = [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), near];
            n += 1;
        }
    }
    let s: Vec<Screen> = poly[..n].iter().map(|&p| project(p, intr)).collect();
    for k in 1..n - 1 {
        draw_triangle(s[0], s[k], s[k + 1], flag, t);
    }
}

fn draw_triangle(p0: Screen, mut p1: Screen, mut p2: Screen, flag: u8, t: &mut Target) {
    let mut area = (p1.x - p0.x) * (p2.y - p0.y) - (p1.y - p0.y) * (p2.x - p0.x);
    if !(area.abs() > 1e-12) {
        return; // degenerate (or non-finite) in screen space: covers no pixel centre
    }
    if area < 0.0 {
        std::mem::swap(&mut p1, &mut p2);
        area = -area;
    }
    // Integer bounding box of the pixel centres, clamped to the image (casts instead of
    // ceil/floor: those are libm calls on baseline x86-64).
    let x_lo = ceil_clamped(p0.x.min(p1.x).min(p2.x), t.w);
    let y_lo = ceil_clamped(p0.y.min(p1.y).min(p2.y), t.h);
    let x_hi = floor_clamped(p0.x.max(p1.x).max(p2.x), t.w);
    let y_hi = floor_clamped(p0.y.max(p1.y).max(p2.y), t.h);
    let (Some(x_hi), Some(y_hi)) = (x_hi, y_hi) else {
        return;
    };
    if x_lo > x_hi || y_lo > y_hi {
        return;
    }
    let (xf, yf) = (x_lo as f64, y_lo as f64);
    // Edge functions E_ab(p) = (b − a) × (p − a), all ≥ 0 inside once area > 0; each weighs the
    // vertex opposite its edge, and they sum to `area`.
    let edge = |a: Screen, b: Screen| {
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        (dx * (yf - a.y) - dy * (xf - a.x), -dy, dx)
    };
    let (e0_start, e0_dx, e0_dy) = edge(p1, p2);
    let (e1_start, e1_dx, e1_dy) = edge(p2, p0);
    let (e2_start, e2_dx, e2_dy) = edge(p0, p1);
    let inv_area = 1.0 / area;
    let iz_of = |e0: f64, e1: f64, e2: f64| (e0 * p0.iz + e1 * p1.iz + e2 * p2.iz) * inv_area;
    let iz_start = iz_of(e0_start, e1_start, e2_start);
    let iz_dx = iz_of(e0_dx, e1_dx, e2_dx);
    let iz_dy = iz_of(e0_dy, e1_dy, e2_dy);
    for (row_k, y) in (y_lo..=y_hi).enumerate() {
        let k = row_k as f64;
        let mut e0 = e0_start + k * e0_dy;
        let mut e1 = e1_start + k * e1_dy;
        let mut e2 = e2_start + k * e2_dy;
        let mut iz = iz_start + k * iz_dy;
        let row = y * t.w;
        let depth_row = &mut t.inv_depth[row + x_lo..=row + x_hi];
        let mask_row = &mut t.mask[row + x_lo..=row + x_hi];
        for (d, m) in depth_row.iter_mut().zip(mask_row.iter_mut()) {
            if e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0 {
                let izf = iz as f32;
                if izf > *d {
                    *d = izf;
                    *m = flag;
                }
            }
            e0 += e0_dx;
            e1 += e1_dx;
            e2 += e2_dx;
            iz += iz_dx;
        }
    }
}

/// Smallest integer ≥ `v`, clamped to `[0, n)`; `n` when `v` is past the end (or NaN).
fn ceil_clamped(v: f64, n: usize) -> usize {
    if !(v > 0.0) {
        return if v.is_nan() { n } else { 0 };
    }
    if v >= n as f64 {
        return n;
    }
    let i = v as usize; // truncation = floor for v > 0
    if (i as f64) < v { i + 1 } else { i }
}

/// Largest integer ≤ `v`, clamped to `[0, n)`; `None` when `v` < 0 (or NaN).
fn floor_clamped(v: f64, n: usize) -> Option<usize> {
    if !(v >= 0.0) {
        return None;
    }
    Some(if v >= (n - 1) as f64 {
        n - 1
    } else {
        v as usize
    })
}
