//! The drape on the paper's garments (garment templates from the garment helper): at rest the
//! centre of mass is below the hold, strain is bounded and no layer passes through another.
//! Coarse meshes (3 cm edges) keep the suite fast; the bench drapes the default 1.5 cm sweater.
//! The last label of each garment is held in the middle of a panel, so that much of the
//! garment starts above the hold, up through the gripper (the pick-up phase, `sim` module
//! docs): before the pick-up, sweater 12 ended with its centre of mass 35 mm off the hold and
//! 14 % strain, jeans 21 with 28 % strain, shorts 13 with its centre of mass 26 mm off.

use cloth_sim::Size;
use cloth_sim::garment;
use cloth_sim::gripper::Gripper;
use cloth_sim::sim::{self, DrapeConfig, metrics};

/// At rest within the material's locking strain, the centre of mass within 1 cm of straight
/// below the hold, and no layer through another.
fn assert_at_rest_apart(name: &str, label: u32, g: &garment::Garment, d: &sim::Drape) {
    assert_at_rest(name, label, g, d);
    let bad = metrics::nonlocal_self_intersections(&d.vertices, &d.faces);
    assert!(
        bad.is_empty(),
        "{name} label {label}: {} layers through layers, e.g. {:?}",
        bad.len(),
        &bad[..bad.len().min(4)]
    );
}

/// At rest within the material's locking strain, the centre of mass within 1 cm of straight
/// below the hold.
fn assert_at_rest(name: &str, label: u32, g: &garment::Garment, d: &sim::Drape) {
    let s = &d.stats;
    assert!(s.rest_reached, "{name} label {label}: {s:?}");
    // The strain limit holds: no edge ends past the material's locking strain.
    assert!(
        s.max_strain <= g.material.strain_limit + 0.002,
        "{name} label {label}: max strain {} over the locking strain {}",
        s.max_strain,
        g.material.strain_limit
    );
    let com = metrics::center_of_mass(&d.vertices, &d.faces, &g.vertices);
    let off = (com[0] * com[0] + com[1] * com[1]).sqrt();
    assert!(off < 0.01, "{name} label {label}: centre of mass {com:?}");
}

/// The default drape at `labels`; those in `folds` are known to end with layers crossing in a
/// fold (which only every-edge pairs prevent) and are checked for all but that.
fn check(name: &str, labels: &[u32], folds: &[u32]) {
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
        assert!(
            s.mean_strain < 0.03 && s.max_strain < 0.10,
            "{name} label {label}: {s:?}"
        );
        if folds.contains(label) {
            assert_at_rest(name, *label, &g, &d);
        } else {
            assert_at_rest_apart(name, *label, &g, &d);
        }
        // The held layers are centred between the jaws: the grasp vertex is on the jaw axis,
        // within half a layer gap (2.5 mm) of the pinch point.
        let v = d.vertices[g.labels[*label as usize - 1].vertex as usize];
        assert!(
            v[0].abs() <= 0.0026 && v[1] == 0.0 && v[2] == 0.0,
            "{name} label {label}: grasp vertex at {v:?}"
        );
        // Nothing hangs on the gripper: no cloth above the fingers' tops (80 mm), where the
        // base and the wrist are.
        let top = d.vertices.iter().map(|v| v[2]).fold(f32::MIN, f32::max);
        assert!(top < 0.08, "{name} label {label}: cloth up to z = {top} m");
        assert!(
            s.gripper_joined_step.is_some(),
            "{name} label {label}: {s:?}"
        );
    }
}

#[test]
fn sim_sweater_hangs_physically() {
    check("sweater", &[1, 12], &[]);
}

/// Jeans 21 ends with 8 crossing pairs in two folds, 1 and 10 cm from the fingers, since the
/// gripper is projected before the layers (none before; at 3 cm 62 of the 115 default holds
/// end with some, 59 before): with every edge in pairs it ends with none
/// (`sim_all_edge_pairs_keep_the_layers_apart`).
#[test]
fn sim_jeans_hang_physically() {
    check("jeans", &[1, 20, 21], &[21]);
}

#[test]
fn sim_shorts_hang_physically() {
    check("shorts", &[1, 10, 13], &[]);
}

/// Where cloth bunches against a finger, the gripper and the layers' thickness cannot both be
/// met. Projected after the layers, the gripper pushed cloth through the next layer: at the
/// default 1.5 cm, shorts 12 ended with 10 crossing pairs and jeans 12 with 12, all within
/// 6 cm of the hold. Projected before them, both end with none, and no cloth lies more than
/// 5 mm inside a finger (10 mm thick; both sink 0.6–0.7 mm, as before the change).
#[test]
fn sim_the_gripper_pushes_no_layer_through_another() {
    let grip = Gripper::default_two_finger();
    for (name, label) in [("shorts", 12), ("jeans", 12)] {
        let g = garment::template(name, Size::M, 0.015).unwrap();
        let d = sim::drape(&g, label, &grip, &DrapeConfig::default()).unwrap();
        assert_at_rest_apart(name, label, &g, &d);
        let sunk = grip.penetration(&d.vertices, d.tool_pose());
        assert!(sunk < 0.005, "{name} label {label}: {sunk} m into a finger");
    }
}

/// Vertex–triangle contacts cannot stop two layers passing through each other edge across
/// edge inside a fold: at 3 cm, sweater 28 ends with 30 crossing triangle pairs by default and
/// jeans 21 with 8. With edge–edge proximities between every two edges both end with none.
#[test]
fn sim_all_edge_pairs_keep_the_layers_apart() {
    let cfg = DrapeConfig {
        all_edge_pairs: true,
        ..DrapeConfig::default()
    };
    for (name, label) in [("sweater", 28), ("jeans", 21)] {
        let g = garment::template(name, Size::M, 0.03).unwrap();
        let d = sim::drape(&g, label, &Gripper::default_two_finger(), &cfg).unwrap();
        assert_at_rest_apart(name, label, &g, &d);
    }
}
