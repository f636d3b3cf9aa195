use cloth_sim::garment::{self, Size};
#[test]
fn probe() {
    for info in garment::catalogue() {
        for size in [Size::S, Size::M, Size::L] {
            let t = std::time::Instant::now();
            match garment::template(info.name, size, 0.015) {
                Ok(g) => {
                    let (mean, max) = g.edge_lengths();
                    println!("{} {:?}: V={} F={} loops={} euler={} area={:.4} maxd={:.2} edge mean {:.4} max {:.4} t={:?}",
                        info.name, size, g.vertices.len(), g.faces.len(), g.boundary_loops().len(), g.euler_characteristic(),
                        g.surface_area(), g.max_label_distance_cm(), mean, max, t.elapsed());
                }
                Err(e) => println!("{} {:?}: ERROR {e}", info.name, size),
            }
        }
    }
}
