//! `drape preview`: a PNG contact sheet of a shard's views — what a person looks at first.
//!
//! Each view is downsampled to a tile, its depth colour-mapped (near = warm, far = cool, no
//! return = black, the gripper grey) over the garment's own depth range in that view, and stamped with its height group
//! (`G1`–`G5`, `R` for the rotating capture) in a tiny built-in bitmap font, so the sheet needs
//! no font files.

use crate::dataset::Shard;
use crate::error::{Error, Result};
use image::{Rgb, RgbImage};
use std::path::Path;

/// 3 × 5 glyphs, one row per u8 (low 3 bits, left = bit 2).
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        'G' => [7, 4, 5, 5, 7],
        'R' => [6, 5, 6, 5, 5],
        _ => [0; 5],
    }
}

fn draw_text(img: &mut RgbImage, x0: u32, y0: u32, text: &str, scale: u32, colour: Rgb<u8>) {
    for (k, c) in text.chars().enumerate() {
        let g = glyph(c);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits >> (2 - col) & 1 == 1 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            let x = x0 + (k as u32 * 4 + col) * scale + dx;
                            let y = y0 + row as u32 * scale + dy;
                            if x < img.width() && y < img.height() {
                                img.put_pixel(x, y, colour);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Turbo-like colour map on t ∈ [0, 1] (a polynomial fit, Mikhailov 2019).
fn turbo(t: f32) -> Rgb<u8> {
    let t = t.clamp(0.0, 1.0) as f64;
    let r = 0.13572138
        + t * (4.61539260
            + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
    let g = 0.09140261
        + t * (2.19418839
            + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
    let b = 0.10667330
        + t * (12.64194608
            + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
    let c = |v: f64| (v.clamp(0.0, 1.0) * 255.0) as u8;
    Rgb([c(r), c(g), c(b)])
}

fn object_range(v: &crate::dataset::ViewRecord) -> (f32, f32) {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for (&d, &m) in v.depth.iter().zip(&v.mask) {
        if m > 0 && d.is_finite() {
            lo = lo.min(d);
            hi = hi.max(d);
        }
    }
    if !(hi > lo) { (lo, lo + 1.0) } else { (lo, hi) }
}

/// The default tile width of a contact sheet, pixels.
pub const DEFAULT_TILE_PX: u32 = 160;

/// Renders the contact sheet of `shard` with tiles `tile_width` pixels wide.
pub fn contact_sheet(shard: &Shard, tile_width: u32) -> Result<RgbImage> {
    let first = shard.views.first().ok_or_else(|| {
        Error::invalid(
            "shard",
            shard.meta.garment.clone(),
            "the shard has no views",
        )
    })?;
    let (w, h) = (first.intrinsics.width, first.intrinsics.height);
    let min = crate::limits::MIN_TILE_PX;
    // A tile downsamples its view: wider than the view would only repeat pixels.
    if !(min..=w.max(min)).contains(&tile_width) {
        return Err(Error::invalid(
            "tile",
            tile_width,
            format!(
                "tile width must be {min}..={} pixels (the views are {w} pixels wide)",
                w.max(min)
            ),
        ));
    }
    let tw = tile_width;
    let th = (h as u64 * tw as u64 / w.max(1) as u64).max(1) as u32;
    let cols = (shard.views.len() as f64).sqrt().ceil().max(1.0) as u32;
    let rows = (shard.views.len() as u32).div_ceil(cols);
    let pad = 2;
    let (sheet_w, sheet_h) = (cols * (tw + pad) + pad, rows * (th + pad) + pad);
    crate::config_check::pixels(sheet_w as usize, sheet_h as usize).map_err(|m| {
        Error::invalid(
            "tile",
            tile_width,
            format!("the contact sheet would be too large: {m}"),
        )
    })?;
    let mut img = RgbImage::from_pixel(sheet_w, sheet_h, Rgb([40, 40, 40]));
    for (i, v) in shard.views.iter().enumerate() {
        let (vw, vh) = (v.intrinsics.width, v.intrinsics.height);
        let (ox, oy) = (
            pad + (i as u32 % cols) * (tw + pad),
            pad + (i as u32 / cols) * (th + pad),
        );
        // Each tile spans its own depth range: the garment's relief matters, not its distance.
        let (lo, hi) = object_range(v);
        for ty in 0..th {
            for tx in 0..tw {
                let (x, y) = ((tx * vw / tw) as usize, (ty * vh / th) as usize);
                let d = v.depth[y * vw as usize + x];
                let c = if !d.is_finite() {
                    Rgb([0, 0, 0])
                } else if v.mask[y * vw as usize + x] > 0 {
                    turbo(1.0 - (d - lo) / (hi - lo))
                } else {
                    Rgb([110, 110, 110]) // the gripper and anything else that is not the garment
                };
                img.put_pixel(ox + tx, oy + ty, c);
            }
        }
        let tag = if v.height_group == 0 {
            "R".to_string()
        } else {
            format!("G{}", v.height_group)
        };
        draw_text(
            &mut img,
            ox + 2,
            oy + 2,
            &tag,
            (tw / 60).max(1),
            Rgb([255, 255, 255]),
        );
    }
    Ok(img)
}

/// Writes the contact sheet of `shard` to `out` (PNG), atomically.
pub fn write_preview(shard: &Shard, out: &Path, tile_width: u32) -> Result<()> {
    let img = contact_sheet(shard, tile_width)?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::invalid("preview", out.display().to_string(), e.to_string()))?;
    crate::dataset::write_atomic(out, &bytes)
}
