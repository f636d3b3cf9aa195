//! Fig. 7 as a PNG (plotters) with a CSV of the same numbers beside it.
//!
//! Text needs a font: DejaVu Sans is registered from the system's font directory when present;
//! without it the plot is drawn without captions, tick labels or legend (the CSV carries the
//! numbers), never an error.

use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/Library/Fonts/Arial.ttf",
];

/// Registers a font once; `true` if one is available.
fn font_available() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        for p in FONT_PATHS {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// One panel of Fig. 7: a garment, its curves (name, y per x) over common x values.
pub struct Panel {
    pub title: String,
    pub x: Vec<f64>,
    pub curves: Vec<(String, Vec<f64>)>,
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(220, 50, 47),
    RGBColor(38, 139, 210),
    RGBColor(0, 153, 0),
    RGBColor(181, 137, 0),
    RGBColor(108, 113, 196),
    RGBColor(0, 0, 0),
];

/// Writes the panels side by side as a PNG, and `csv` with columns `panel,curve,x,y`.
pub fn cumulative_plot(
    panels: &[Panel],
    x_label: &str,
    y_label: &str,
    png: &Path,
    csv: &Path,
) -> Result<()> {
    let mut text = String::from("panel,curve,x,y\n");
    for p in panels {
        for (name, ys) in &p.curves {
            for (x, y) in p.x.iter().zip(ys) {
                text.push_str(&format!("\"{}\",\"{}\",{x:.3},{y:.6}\n", p.title, name));
            }
        }
    }
    crate::dataset::write_atomic(csv, text.as_bytes())?;
    let fonts = font_available();
    let err = |e: String| Error::Plot {
        path: png.into(),
        reason: e,
    };
    let w = 420 * panels.len().max(1) as u32;
    // Drawn into memory and written atomically, as every output is.
    let mut rgb = vec![0u8; w as usize * 380 * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, 380)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (p, area) in panels.iter().zip(areas) {
            let xmax = p.x.last().copied().unwrap_or(1.0).max(1e-6);
            let mut b = ChartBuilder::on(&area);
            b.margin(12);
            if fonts {
                b.caption(&p.title, ("sans-serif", 18))
                    .x_label_area_size(36)
                    .y_label_area_size(44);
            } else {
                b.x_label_area_size(4).y_label_area_size(4);
            }
            let mut chart = b
                .build_cartesian_2d(0.0..xmax, 0.0..1.0)
                .map_err(|e| err(e.to_string()))?;
            if fonts {
                chart
                    .configure_mesh()
                    .x_desc(x_label)
                    .y_desc(y_label)
                    .draw()
                    .map_err(|e| err(e.to_string()))?;
            } else {
                chart
                    .configure_mesh()
                    .disable_x_mesh()
                    .disable_y_mesh()
                    .x_labels(0)
                    .y_labels(0)
                    .draw()
                    .map_err(|e| err(e.to_string()))?;
            }
            for (i, (name, ys)) in p.curves.iter().enumerate() {
                let c = COLOURS[i % COLOURS.len()];
                let s = chart
                    .draw_series(LineSeries::new(
                        p.x.iter().copied().zip(ys.iter().copied()),
                        c.stroke_width(2),
                    ))
                    .map_err(|e| err(e.to_string()))?;
                if fonts {
                    s.label(name.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                }
            }
            if fonts && !p.curves.is_empty() {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::LowerRight)
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(|e| err(e.to_string()))?;
            }
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let img = image::RgbImage::from_raw(w, 380, rgb).ok_or_else(|| err("buffer size".into()))?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| err(e.to_string()))?;
    crate::dataset::write_atomic(png, &bytes)
}
