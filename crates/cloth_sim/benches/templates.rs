//! Timings and mesh-quality figures of the built-in templates, for BENCHMARKS.md: a bench that
//! prints its tables (it asserts nothing, so it is not a test).
//! Run: `cargo bench -p cloth_sim --bench templates`.

use cloth_sim::garment::{self, GeometryTable, Size};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    geodesic_overestimate_on_the_flat_towel();
    template_build_times_and_mesh_quality();
}

fn geodesic_overestimate_on_the_flat_towel() {
    // Exact geodesic on the flat convex towel = the straight line.
    for h in [0.015f32, 0.0075] {
        let g = garment::template("towel", Size::M, h).unwrap();
        let n = g.labels.len();
        let ratios: Vec<f64> = (0..n * n)
            .filter(|&i| g.geometry.euclidean_cm[i] > 10.0)
            .map(|i| g.geometry.geodesic_cm[i] / g.geometry.euclidean_cm[i])
            .collect();
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        let max = ratios.iter().copied().fold(0.0, f64::max);
        println!(
            "towel h = {h}: geodesic / straight over {} pairs > 10 cm: mean {mean:.4}, max {max:.4}",
            ratios.len()
        );
    }
}

fn template_build_times_and_mesh_quality() {
    println!(
        "| template | h (m) | vertices | faces | min angle (°) | angles < 25° | build (ms, median of 5) | geometry table (ms) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (name, h) in [
        ("sweater", 0.015f32),
        ("jeans", 0.015),
        ("shorts", 0.015),
        ("tshirt", 0.015),
        ("towel", 0.015),
        ("sweater", 0.0075),
    ] {
        let times: Vec<f64> = (0..5)
            .map(|_| {
                let t = Instant::now();
                let g = garment::template(name, Size::M, h).unwrap();
                std::hint::black_box(&g);
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        let g = garment::template(name, Size::M, h).unwrap();
        let lv: Vec<u32> = g.labels.iter().map(|l| l.vertex).collect();
        let tg = median(
            (0..5)
                .map(|_| {
                    let t = Instant::now();
                    std::hint::black_box(GeometryTable::compute(&g.vertices, &g.faces, &lv));
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect(),
        );
        let (mut min_angle, mut small, mut total) = (180.0f64, 0usize, 0usize);
        for f in &g.faces {
            let p = f.map(|i| g.vertices[i as usize].map(|c| c as f64));
            for k in 0..3 {
                let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                let dot = u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
                let nu = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                let nw = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
                let ang = (dot / (nu * nw)).clamp(-1.0, 1.0).acos().to_degrees();
                min_angle = min_angle.min(ang);
                small += usize::from(ang < 25.0);
                total += 1;
            }
        }
        println!(
            "| {name} | {h} | {} | {} | {min_angle:.1} | {:.2} % | {:.0} | {tg:.0} |",
            g.vertices.len(),
            g.faces.len(),
            100.0 * small as f64 / total as f64,
            median(times)
        );
    }
}
