//! The reference z-buffer rasterizer: pure Rust, rayon over views.
//!
//! Same conventions as the wgpu pipeline: a pixel is covered when its centre (integer `(u, v)`)
//! lies inside the projected triangle, the depth test keeps the largest `1/z` (nearest surface),
//! `1/z` is interpolated with screen-space barycentrics (exact for planar facets), and triangles
//! are clipped against the near plane `z = near` in camera space before projection.
//!
//! Where the time goes, and the shape that follows (dome views of a garment: ~10,000 triangles
//! whose pixel boxes are ~3 × 4 pixels, see `BENCHMARKS.md`):
//! * per triangle, the setup (in f64) and a few short rows: each row is taken 4 pixels at a
//!   time as f32 SIMD vectors, with no per-pixel branch (covered or not is unpredictable on
//!   triangles this small), and the box comes from integer bounds computed once per vertex;
//!   the per-view function is compiled for AVX2 / AVX-512 too and picked at run time;
//! * per view, writing the frame (1.5 MB at 640 × 480, more than the caches hold when many
//!   views are made): the z-buffer is a per-thread scratch buffer where only the region the
//!   vertices project into is cleared and drawn; the frame is then written once, front to
//!   back — no return outside the region, the converted z-buffer inside it.

use std::cell::RefCell;

use rayon::prelude::*;
use wide::f32x4;

use crate::camera::{Intrinsics, View};
use crate::frame::DepthFrame;
use crate::mesh::Mesh;

/// Renders `views[i]` into `frames[i]` (already `width × height`; their previous content is
/// ignored). Views are independent, so the work splits over rayon's pool.
pub(crate) fn render_into(
    meshes: &[Mesh],
    views: &[View],
    intr: &Intrinsics,
    near: f64,
    frames: &mut [DepthFrame],
) {
    views
        .par_iter()
        .zip(frames.par_iter_mut())
        .for_each(|(v, f)| SCRATCH.with_borrow_mut(|s| render_view(meshes, v, intr, near, s, f)));
}

thread_local! {
    /// Per-thread working memory, kept across views and calls (allocated per view, the
    /// image buffers would be page-faulted in anew every time): ~1.2 MB per rayon thread at
    /// 640 × 480, held while the thread lives.
    static SCRATCH: RefCell<Scratch> = RefCell::default();
}

#[derive(Default)]
struct Scratch {
    /// The scene's vertices in camera coordinates, all meshes back to back (for the near-plane
    /// test and clipping).
    cam: Vec<[f64; 3]>,
    /// Projections of `cam` (garbage where `z < near`; such triangles are clipped first).
    screen: Vec<Screen>,
    /// The z-buffer, `w × h` and `LANES − 1` entries of padding; inside the region of the view
    /// being drawn: `±1/z` of the nearest surface so far (1/z > 0 for every visible point; the
    /// sign bit carries the mask: − for occluders), 0 for none. Outside it: stale.
    depth: Vec<f32>,
}

/// The z-buffer being drawn into: `w × h` pixels, row-major.
struct Target<'a> {
    w: usize,
    h: usize,
    depth: &'a mut [f32],
}

/// A vertex after projection: pixel coordinates and 1/z, and the pixel centres next to it.
/// Ceiling and floor are monotonic, so a triangle's box of pixel centres is the integer min /
/// max of its vertices' `ceil` and `floor` (saturated to i32; clamped to the image later).
#[derive(Clone, Copy)]
struct Screen {
    x: f64,
    y: f64,
    iz: f64,
    /// `[⌈x⌉, ⌈y⌉]`.
    ceil: [i32; 2],
    /// `[⌊x⌋, ⌊y⌋]`.
    floor: [i32; 2],
}

/// [`render_view_generic`] compiled for the best instruction set this CPU has. The same IEEE
/// operations in the same order at every level (Rust does not fuse multiply-adds), so the
/// frames are identical; the wider sets' three-operand forms (and AVX-512's 32 registers) just
/// need fewer register copies and spills: ~8 % per level on the benchmark scene.
fn render_view(
    meshes: &[Mesh],
    view: &View,
    intr: &Intrinsics,
    near: f64,
    s: &mut Scratch,
    frame: &mut DepthFrame,
) {
    match level() {
        // SAFETY: the features were detected at runtime.
        #[cfg(target_arch = "x86_64")]
        Level::Avx512 => unsafe { x86::render_view_avx512(meshes, view, intr, near, s, frame) },
        #[cfg(target_arch = "x86_64")]
        Level::Avx2 => unsafe { x86::render_view_avx2(meshes, view, intr, near, s, frame) },
        _ => render_view_generic(meshes, view, intr, near, s, frame),
    }
}

// The workspace's one runtime SIMD detection ([`matrix::simd::level`], asked once and
// cached): [`render_view`] is the one place here that dispatches on it.
use matrix::simd::{Level, level};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;

    #[target_feature(enable = "avx512f,avx512vl")]
    pub(super) unsafe fn render_view_avx512(
        meshes: &[Mesh],
        view: &View,
        intr: &Intrinsics,
        near: f64,
        s: &mut Scratch,
        frame: &mut DepthFrame,
    ) {
        render_view_generic(meshes, view, intr, near, s, frame)
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn render_view_avx2(
        meshes: &[Mesh],
        view: &View,
        intr: &Intrinsics,
        near: f64,
        s: &mut Scratch,
        frame: &mut DepthFrame,
    ) {
        render_view_generic(meshes, view, intr, near, s, frame)
    }
}

#[inline(always)]
fn render_view_generic(
    meshes: &[Mesh],
    view: &View,
    intr: &Intrinsics,
    near: f64,
    s: &mut Scratch,
    frame: &mut DepthFrame,
) {
    let (w, h) = (intr.width as usize, intr.height as usize);
    debug_assert!(frame.width == w && frame.height == h);
    debug_assert!(frame.depth.len() == w * h && frame.mask.len() == w * h);
    // Only the region is ever read back, and it is cleared first: what the buffer holds
    // elsewhere (earlier views) does not matter.
    s.depth.resize(w * h + LANES - 1, 0.0);

    // Vertices are shared by ~6 triangles: transform and project each once. (Plain loops:
    // `extend` with a closure is not inlined here, and would miss the instruction set.)
    let m = view.camera_from_world();
    s.cam.clear();
    s.screen.clear();
    for mesh in meshes {
        for p in mesh.vertices {
            let p = [p[0] as f64, p[1] as f64, p[2] as f64];
            let row = |r: &[f64; 4]| r[0] * p[0] + r[1] * p[1] + r[2] * p[2] + r[3];
            let c = [row(&m[0]), row(&m[1]), row(&m[2])];
            s.cam.push(c);
            s.screen.push(project(c, intr));
        }
    }

    // Every drawn pixel centre lies in the box of the projected vertices, unless a triangle
    // crosses the near plane (its clipped corners project anywhere): then the whole image.
    let crosses_near = s.cam.iter().any(|c| !(c[2] >= near));
    let region = if crosses_near {
        PixelBox::clamped([0, 0], [i32::MAX, i32::MAX], w, h)
    } else {
        let (mut lo, mut hi) = ([i32::MAX; 2], [i32::MIN; 2]);
        for p in &s.screen {
            lo = [lo[0].min(p.ceil[0]), lo[1].min(p.ceil[1])];
            hi = [hi[0].max(p.floor[0]), hi[1].max(p.floor[1])];
        }
        PixelBox::clamped(lo, hi, w, h)
    };
    if let Some(r) = &region {
        for y in r.y_lo..r.y_hi + 1 {
            s.depth[y * w + r.x_lo..y * w + r.x_hi + 1].fill(0.0); // an empty z-buffer
        }
        let mut target = Target {
            w,
            h,
            depth: &mut s.depth,
        };
        let mut base = 0;
        for mesh in meshes {
            let (cam, screen) = (&s.cam[base..], &s.screen[base..]);
            base += mesh.vertices.len();
            // The sign bit to set on this mesh's z-buffer entries.
            let sign = if mesh.is_object { 0.0 } else { -0.0 };
            for f in mesh.faces {
                let [a, b, c] = f.map(|i| i as usize);
                if !crosses_near || (cam[a][2] >= near && cam[b][2] >= near && cam[c][2] >= near) {
                    draw_triangle(&screen[a], &screen[b], &screen[c], sign, &mut target);
                } else {
                    draw_clipped(&[cam[a], cam[b], cam[c]], intr, near, sign, &mut target);
                }
            }
        }
    }
    // The frame is written once, front to back: no return outside the region, the z-buffer
    // converted inside it. (Plain stores of the whole 1.5 MB, no read of the scratch outside
    // the region: writing the frame is what remains of the time outside the rasterizer.)
    let (rows, cols) = match &region {
        Some(r) => (r.y_lo..r.y_hi + 1, r.x_lo..r.x_hi + 1),
        None => (0..0, 0..0),
    };
    for (y, (depth, mask)) in frame
        .depth
        .chunks_exact_mut(w)
        .zip(frame.mask.chunks_exact_mut(w))
        .enumerate()
    {
        let (a, b) = if rows.contains(&y) {
            (cols.start, cols.end)
        } else {
            (w, w)
        };
        depth[..a].fill(f32::NAN);
        mask[..a].fill(0);
        // In f32 (the division is correctly rounded, so this equals converting through f64)
        // and branch-free, so it vectorises.
        let zs = &s.depth[y * w + a..y * w + b];
        for (d, &v) in depth[a..b].iter_mut().zip(zs) {
            *d = if v != 0.0 { 1.0 / v.abs() } else { f32::NAN };
        }
        for (m, &v) in mask[a..b].iter_mut().zip(zs) {
            *m = if v > 0.0 { 255 } else { 0 };
        }
        depth[b..].fill(f32::NAN);
        mask[b..].fill(0);
    }
}

#[inline(always)]
fn project(p: [f64; 3], intr: &Intrinsics) -> Screen {
    let iz = 1.0 / p[2];
    let (x, y) = (intr.fx * p[0] * iz + intr.cx, intr.fy * p[1] * iz + intr.cy);
    // Casts rather than f64::floor / ceil, which are libm calls on baseline x86-64.
    let floor = |v: f64| {
        let t = v as i32; // rounds towards 0, saturates
        t.saturating_sub(((t as f64) > v) as i32)
    };
    let ceil = |v: f64| {
        let f = floor(v);
        f.saturating_add(((f as f64) < v) as i32)
    };
    Screen {
        x,
        y,
        iz,
        ceil: [ceil(x), ceil(y)],
        floor: [floor(x), floor(y)],
    }
}

/// Clips a camera-space triangle against `z ≥ near` (Sutherland–Hodgman, at most a quad) and
/// rasterizes the result as a fan.
fn draw_clipped(tri: &[[f64; 3]; 3], intr: &Intrinsics, near: f64, sign: f32, t: &mut Target) {
    let inside = tri.map(|p| p[2] >= near);
    if !inside.iter().any(|&i| i) {
        return;
    }
    let mut poly = [project([0.0, 0.0, 1.0], intr); 4];
    let mut n = 0;
    for i in 0..3 {
        let (a, b) = (tri[i], tri[(i + 1) % 3]);
        let (ina, inb) = (inside[i], inside[(i + 1) % 3]);
        if ina {
            poly[n] = project(a, intr);
            n += 1;
        }
        if ina != inb {
            let s = (near - a[2]) / (b[2] - a[2]);
            let p = [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), near];
            poly[n] = project(p, intr);
            n += 1;
        }
    }
    for k in 1..n - 1 {
        draw_triangle(&poly[0], &poly[k], &poly[k + 1], sign, t);
    }
}

/// Pixels per SIMD group: lanes are neighbouring pixels of a row.
const LANES: usize = 4;
const LANE_X: f32x4 = f32x4::new([0.0, 1.0, 2.0, 3.0]);

/// Rasterizes one triangle into the z-buffer; `sign` (±0.0) is or-ed into what it writes.
#[inline(always)] // into `render_view_generic`, to be compiled for its instruction set
fn draw_triangle(p0: &Screen, p1: &Screen, p2: &Screen, sign: f32, t: &mut Target) {
    let area = (p1.x - p0.x) * (p2.y - p0.y) - (p1.y - p0.y) * (p2.x - p0.x);
    if !(area.abs() > 1e-12) {
        return; // degenerate (or non-finite) in screen space: covers no pixel centre
    }
    let lo = [0, 1].map(|k| p0.ceil[k].min(p1.ceil[k]).min(p2.ceil[k]));
    let hi = [0, 1].map(|k| p0.floor[k].max(p1.floor[k]).max(p2.floor[k]));
    let Some(PixelBox {
        x_lo,
        x_hi,
        y_lo,
        y_hi,
    }) = PixelBox::clamped(lo, hi, t.w, t.h)
    else {
        return;
    };
    // Edge functions E_ab(p) = (b − a) × (p − a); each weighs the vertex opposite its edge, and
    // they sum to `area`. Set up in f64 as planes over pixel offsets (i, j) from the box
    // origin: value at the origin, step along x, step along y.
    let (xf, yf) = (x_lo as u32 as f64, y_lo as u32 as f64);
    let edge = |a: &Screen, b: &Screen| {
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        [dx * (yf - a.y) - dy * (xf - a.x), -dy, dx]
    };
    let (e0, e1, e2) = (edge(p1, p2), edge(p2, p0), edge(p0, p1));
    let inv_area = 1.0 / area;
    let iz = |k: usize| (e0[k] * p0.iz + e1[k] * p1.iz + e2[k] * p2.iz) * inv_area;
    // The four planes side by side (the edges, then 1/z), in f32 from here on: values relative
    // to the box origin keep f32 errors at ~1e-7 of (triangle size × box size), far below a
    // pixel even for the largest triangles. Inside, the edge functions are all ≥ 0 when
    // area > 0 and all ≤ 0 when area < 0 (cloth is double-sided, so half the triangles face
    // away): their signs are flipped (exact) rather than branched on.
    let s = if area < 0.0 { -1.0 } else { 1.0 };
    let plane = |k: usize| {
        let e = [s * e0[k], s * e1[k], s * e2[k], iz(k)];
        f32x4::new(e.map(|v| v as f32))
    };
    let (at_origin, step_x, step_y) = (plane(0), plane(1), plane(2));
    let step_x = step_x.to_array().map(f32x4::splat);
    let width = x_hi + 1 - x_lo;
    let width_f = f32x4::splat(width as u32 as f32);
    let sign = f32x4::splat(sign);
    // Whole groups: a row's last group may reach up to 3 pixels past the box (into the next row
    // or the z-buffer's padding); those lanes are masked off and write back what they read.
    let span = width.div_ceil(LANES) * LANES;
    let mut j = 0.0;
    for y in y_lo..y_hi + 1 {
        let start = (at_origin + step_y * f32x4::splat(j))
            .to_array()
            .map(f32x4::splat);
        j += 1.0;
        let row = y * t.w + x_lo;
        let (groups, _) = t.depth[row..row + span].as_chunks_mut::<LANES>();
        let mut x = LANE_X; // the lanes' columns in the box
        for zs in groups {
            // Each plane evaluated afresh (no running sums, whose error would grow along wide
            // rows), and the lanes inside the triangle and the box.
            let v: [f32x4; 4] = std::array::from_fn(|p| start[p] + x * step_x[p]);
            let inside = v[0].fast_min(v[1]).fast_min(v[2]).simd_ge(f32x4::ZERO);
            let old = f32x4::new(*zs);
            let take = inside & x.simd_lt(width_f) & v[3].simd_gt(old.abs()); // nearest wins
            *zs = take.bitselect(v[3] | sign, old).to_array();
            x += f32x4::splat(LANES as f32);
        }
    }
}

/// An inclusive box of pixel centres inside the image.
struct PixelBox {
    x_lo: usize,
    x_hi: usize,
    y_lo: usize,
    y_hi: usize,
}

impl PixelBox {
    /// The centres `lo ≤ (u, v) ≤ hi` that lie in a `w × h` image; `None` when there are none.
    fn clamped(lo: [i32; 2], hi: [i32; 2], w: usize, h: usize) -> Option<PixelBox> {
        let (x_lo, y_lo) = (lo[0].max(0), lo[1].max(0));
        let (x_hi, y_hi) = (hi[0].min(w as i32 - 1), hi[1].min(h as i32 - 1));
        if x_hi < x_lo || y_hi < y_lo {
            return None;
        }
        Some(PixelBox {
            x_lo: x_lo as usize,
            x_hi: x_hi as usize,
            y_lo: y_lo as usize,
            y_hi: y_hi as usize,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{DomeConfig, dome, look_at};
    use crate::synthetic::{cuboid, folded_cloth};

    /// The dispatched build (AVX2 where the CPU has it) and the baseline build of the same
    /// code give identical frames, including clipped triangles and an occluder.
    #[test]
    fn every_instruction_set_gives_the_same_frames() {
        let cloth = folded_cloth(41, 0.8, 0.9);
        let gripper = cuboid([0.0, 0.0, 0.04], [0.03, 0.06, 0.04]);
        let meshes = [cloth.as_mesh(true), gripper.as_mesh(false)];
        let intr = Intrinsics::default();
        let mut views: Vec<View> = dome(&DomeConfig::default(), [0.0, 0.0, -0.45])
            .unwrap()
            .into_iter()
            .step_by(9)
            .collect();
        // From inside the cloth: triangles cross the near plane.
        views.push(View {
            world_from_camera: look_at([0.0, 0.0, -0.45], [0.0, 1.0, -0.45]).unwrap(),
            height_group: 0,
            azimuth_deg: 90.0,
            elevation_deg: 0.0,
        });
        type RenderView = fn(&[Mesh], &View, &Intrinsics, f64, &mut Scratch, &mut DepthFrame);
        let mut builds: Vec<(&str, RenderView)> = vec![("base", render_view_generic)];
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY (of the calls below): each is listed only when its features were detected.
            if level() == Level::Avx512 {
                builds.push(("avx512", |m, v, i, n, s, f| unsafe {
                    x86::render_view_avx512(m, v, i, n, s, f)
                }));
            }
            if level() != Level::Base {
                builds.push(("avx2", |m, v, i, n, s, f| unsafe {
                    x86::render_view_avx2(m, v, i, n, s, f)
                }));
            }
        }
        eprintln!(
            "instruction sets compared: {:?}",
            builds.iter().map(|b| b.0).collect::<Vec<_>>()
        );
        let mut scratch: Vec<Scratch> = builds.iter().map(|_| Scratch::default()).collect();
        for v in &views {
            let frames: Vec<DepthFrame> = builds
                .iter()
                .zip(&mut scratch)
                .map(|((_, render), s)| {
                    let mut f = DepthFrame::zeroed(640, 480);
                    render(&meshes, v, &intr, 0.05, s, &mut f);
                    f
                })
                .collect();
            assert!(frames[0].valid_count() > 1000);
            let bits = |f: &DepthFrame| f.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
            for (f, (name, _)) in frames.iter().zip(&builds).skip(1) {
                assert_eq!(f.mask, frames[0].mask, "{name}");
                assert!(bits(f) == bits(&frames[0]), "{name}");
            }
        }
    }
}
