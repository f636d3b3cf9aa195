//! The drape on the paper's garments (garment templates from the garment helper): at rest the
//! centre of mass is below the hold, strain is bounded and no layer passes through another.
//! Coarse meshes (3 cm edges) keep the suite fast; the bench drapes the default 1.5 cm sweater.

use cloth_sim::Size;
use cloth_sim::garment;
use cloth_sim::gripper::Gripper;
use cloth_sim::sim::{self, DrapeConfig, metrics};

fn check(name: &str, labels: &[u32]) {
    let g = garment::template(name, Size::M, 0.03).unwrap();
    assert_eq!(
        metrics::count_self_intersections(&g.vertices, &g.faces),
        0,
        "{name} rest mesh"
    );
    let grip = Gripper::default_two_finger();
    for (label, d) in labels.iter().zip(sim::drape_labels(
        &g,
        labels,
        &grip,
        &DrapeConfig::default(),
    )) {
        let d = d.unwrap();
        let s = &d.stats;
        assert!(s.rest_reached, "{name} label {label}: {s:?}");
        assert!(
            s.mean_strain < 0.03 && s.max_strain < 0.10,
            "{name} label {label}: {s:?}"
        );
        let com = metrics::center_of_mass(&d.vertices, &d.faces, &g.vertices);
        let off = (com[0] * com[0] + com[1] * com[1]).sqrt();
        assert!(off < 0.01, "{name} label {label}: centre of mass {com:?}");
        let bad = metrics::nonlocal_self_intersections(&d.vertices, &d.faces);
        assert!(
            bad.is_empty(),
            "{name} label {label}: {} layers through layers, e.g. {:?}",
            bad.len(),
            &bad[..bad.len().min(4)]
        );
        assert_eq!(
            d.vertices[g.labels[*label as usize - 1].vertex as usize],
            [0.0, 0.0, 0.0]
        );
    }
}

#[test]
fn sim_sweater_hangs_physically() {
    check("sweater", &[1]);
}

#[test]
fn sim_jeans_hang_physically() {
    check("jeans", &[1, 20]);
}

#[test]
fn sim_shorts_hang_physically() {
    check("shorts", &[1, 10]);
}
