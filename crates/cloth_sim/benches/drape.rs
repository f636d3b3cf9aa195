//! Criterion bench: the drape of the default sweater (garment::template("sweater", M, 0.015),
//! ≈ 5,000 vertices) to rest, held at grasp point label 1, one thread.
//!
//! `CARGO_TARGET_DIR=… cargo bench -p cloth_sim --bench drape`
use cloth_sim::Size;
use cloth_sim::garment;
use cloth_sim::gripper::Gripper;
use cloth_sim::sim::{self, DrapeConfig};
use criterion::{Criterion, criterion_group, criterion_main};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let g = garment::template("sweater", Size::M, 0.015).expect("default sweater");
    let grip = Gripper::default_two_finger();
    let cfg = DrapeConfig::default();
    let d = sim::drape(&g, 1, &grip, &cfg).expect("drape");
    eprintln!(
        "sweater: {} vertices, {} steps ({:.2} s simulated), rest reached {}, max strain {:.4}, mean {:.4}, {:.2} s wall",
        g.vertices.len(),
        d.stats.steps,
        d.stats.simulated_seconds,
        d.stats.rest_reached,
        d.stats.max_strain,
        d.stats.mean_strain,
        d.stats.wall_seconds
    );
    let mut group = c.benchmark_group("drape");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5))
        .warm_up_time(Duration::from_secs(1));
    group.bench_function("sweater_label1_to_rest", |b| {
        b.iter(|| sim::drape(&g, 1, &grip, &cfg).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
