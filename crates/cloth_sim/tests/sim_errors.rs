//! Bad input gives clear typed errors, never panics or NaN output; writers and URDF loading.

use cloth_sim::gripper::Gripper;
use cloth_sim::material::Material;
use cloth_sim::sim::{self, DrapeConfig};
use cloth_sim::testing as fixtures;
use cloth_sim::{Category, Error};
use std::path::Path;
mod common;
use common::Scratch;

fn small() -> cloth_sim::Garment {
    let (v, f) = fixtures::grid(0.1, 0.1, 6, 6);
    fixtures::garment("small", Category::Towel, v, f, &[35, 0], Material::knit())
}

fn tmpdir(name: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("cloth_sim_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

#[test]
fn sim_label_out_of_range_is_reported() {
    let g = small();
    let grip = Gripper::default_two_finger();
    for bad in [0, 3, 99] {
        let e = sim::drape(&g, bad, &grip, &DrapeConfig::default()).unwrap_err();
        assert!(
            matches!(e, Error::LabelOutOfRange { label, count: 2, .. } if label == bad),
            "{e}"
        );
        assert!(e.to_string().contains(&format!("label {bad}")), "{e}");
    }
}

#[test]
fn sim_invalid_material_and_config_name_the_field() {
    let grip = Gripper::default_two_finger();
    let mut g = small();
    g.material.stretch_compliance = -1e-3; // negative compliance: XPBD would blow up
    let e = sim::drape(&g, 1, &grip, &DrapeConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Material {
                field: "stretch_compliance",
                ..
            }
        ),
        "{e}"
    );
    let mut g = small();
    g.material.damping = f64::NAN;
    assert!(matches!(
        sim::drape(&g, 1, &grip, &DrapeConfig::default()),
        Err(Error::Material {
            field: "damping",
            ..
        })
    ));
    let cfg = DrapeConfig {
        dt: 0.0,
        ..DrapeConfig::default()
    };
    let e = sim::drape(&small(), 1, &grip, &cfg).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidParameter { field, .. } if field == "dt"),
        "{e}"
    );
    assert!(e.to_string().contains("dt = 0"), "{e}");
    let cfg = DrapeConfig {
        substeps: 0,
        ..DrapeConfig::default()
    };
    assert!(matches!(
        sim::drape(&small(), 1, &grip, &cfg),
        Err(Error::InvalidParameter { field, .. }) if field == "substeps"
    ));
}

#[test]
fn sim_explosion_is_detected_not_returned() {
    // A gravity of 1e300 m/s² overflows the velocities in the first substep.
    let cfg = DrapeConfig {
        gravity: 1e300,
        ..DrapeConfig::default()
    };
    let e = sim::drape(&small(), 1, &Gripper::default_two_finger(), &cfg).unwrap_err();
    assert!(
        matches!(e, Error::Diverged { step, .. } if step <= 3),
        "{e}"
    );
    assert!(
        e.to_string().contains("diverged") && e.to_string().contains("gravity 1e300"),
        "{e}"
    );
}

#[test]
fn sim_bad_meshes_are_rejected() {
    let grip = Gripper::default_two_finger();
    let mut g = small();
    g.faces.push([0, 1, 999]);
    assert!(
        matches!(sim::drape(&g, 1, &grip, &DrapeConfig::default()), Err(Error::Mesh(m)) if m.contains("999"))
    );
    let mut g = small();
    g.vertices[3][1] = f32::NAN;
    assert!(
        matches!(sim::drape(&g, 1, &grip, &DrapeConfig::default()), Err(Error::Mesh(m)) if m.contains("vertex 3"))
    );
    let mut g = small();
    g.labels[0].vertex = 10_000;
    assert!(
        matches!(sim::drape(&g, 1, &grip, &DrapeConfig::default()), Err(Error::Mesh(m)) if m.contains("10000"))
    );
}

#[test]
fn sim_writers_are_readable_and_atomic() {
    let g = small();
    let d = sim::drape(
        &g,
        1,
        &Gripper::default_two_finger(),
        &DrapeConfig {
            max_steps: 20,
            ..DrapeConfig::default()
        },
    )
    .unwrap();
    let dir = tmpdir("writers");
    let obj = dir.join("d.obj");
    d.write_obj(&obj).unwrap();
    let text = std::fs::read_to_string(&obj).unwrap();
    assert_eq!(
        text.lines().filter(|l| l.starts_with("v ")).count(),
        d.vertices.len()
    );
    assert_eq!(
        text.lines().filter(|l| l.starts_with("f ")).count(),
        d.faces.len()
    );
    assert!(
        text.contains("# label 1 36"),
        "label comment for vertex 35 (1-based 36)"
    );
    let first_v: Vec<f32> = text.lines().find(|l| l.starts_with("v ")).unwrap()[2..]
        .split(' ')
        .map(|t| t.parse().unwrap())
        .collect();
    assert_eq!(first_v, d.vertices[0].to_vec());
    let ply = dir.join("d.ply");
    d.write_ply(&ply).unwrap();
    let bytes = std::fs::read(&ply).unwrap();
    let header_end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    let body = bytes.len() - header_end;
    assert_eq!(body, d.vertices.len() * 16 + d.faces.len() * 13);
    let x0 = f32::from_le_bytes(bytes[header_end..header_end + 4].try_into().unwrap());
    assert_eq!(x0, d.vertices[0][0]);
    // No temp files are left behind.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
    assert!(matches!(
        d.write_obj(Path::new("/nonexistent/dir/x.obj")),
        Err(Error::Io { .. })
    ));
}

#[test]
fn sim_user_urdf_with_package_mesh() {
    let dir = tmpdir("urdf");
    std::fs::create_dir_all(dir.join("my_gripper/meshes")).unwrap();
    // A 2 cm cube as the finger mesh.
    let mut obj = String::new();
    for i in 0..8 {
        obj += &format!(
            "v {} {} {}\n",
            (i & 1) as f64 * 0.02,
            (i >> 1 & 1) as f64 * 0.02,
            (i >> 2 & 1) as f64 * 0.02
        );
    }
    obj += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
    std::fs::write(dir.join("my_gripper/meshes/finger.obj"), obj).unwrap();
    let urdf = r#"<?xml version="1.0"?>
<robot name="user">
  <link name="base">
    <visual><geometry><mesh filename="package://my_gripper/meshes/finger.obj"/></geometry></visual>
    <collision><origin xyz="0.01 0 0" rpy="0 0 0"/><geometry><mesh filename="package://my_gripper/meshes/finger.obj"/></geometry></collision>
    <collision><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <link name="tip"/>
  <joint name="j" type="fixed"><parent link="base"/><child link="tip"/><origin xyz="0 0 0.05"/></joint>
</robot>"#;
    let path = dir.join("user.urdf");
    std::fs::write(&path, urdf).unwrap();
    let g = Gripper::from_urdf(&path, "tip", Some(&dir)).unwrap();
    assert_eq!(g.colliders().len(), 2);
    let vis = g.visual_meshes();
    assert_eq!(vis.len(), 1);
    assert_eq!(vis[0].1.len(), 12);
    // The tool link sits 5 cm above the base along its z; held (approach down) the base
    // frame is 5 cm above the origin, so the cube spans z ∈ [0.03, 0.05].
    let zs: Vec<f32> = vis[0].0.iter().map(|p| p[2]).collect();
    let (lo, hi) = zs
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &z| (a.min(z), b.max(z)));
    assert!(
        (lo - 0.03).abs() < 1e-6 && (hi - 0.05).abs() < 1e-6,
        "{lo} {hi}"
    );
    // The cloth still drapes with a user gripper.
    sim::drape(
        &small(),
        1,
        &g,
        &DrapeConfig {
            max_steps: 10,
            ..DrapeConfig::default()
        },
    )
    .unwrap();

    // package:// without a root, a missing mesh, an unknown tool link, malformed XML.
    let e = Gripper::from_urdf(&path, "tip", None).unwrap_err();
    assert!(
        matches!(&e, Error::Urdf { message, .. } if message.contains("no package root")),
        "{e}"
    );
    let e = Gripper::from_urdf(&path, "tip", Some(Path::new("/nonexistent"))).unwrap_err();
    assert!(
        matches!(&e, Error::Urdf { message, .. } if message.contains("not found")),
        "{e}"
    );
    let e = Gripper::from_urdf(&path, "wrist", Some(&dir)).unwrap_err();
    assert!(
        e.to_string().contains("tool link \"wrist\" not found"),
        "{e}"
    );
    let bad = dir.join("bad.urdf");
    std::fs::write(&bad, "<robot name='x'><link name='a'><collision><geometry><box size='1 2'/></geometry></collision></link>").unwrap();
    assert!(matches!(
        Gripper::from_urdf(&bad, "a", None),
        Err(Error::Urdf { .. })
    ));
    assert!(matches!(
        Gripper::from_urdf(&dir.join("missing.urdf"), "a", None),
        Err(Error::Io { .. })
    ));
}

#[test]
fn sim_triangle_intersection_oracle() {
    use cloth_sim::sim::metrics::triangles_intersect;
    use glam::DVec3;
    let t =
        |a: [f64; 3], b: [f64; 3], c: [f64; 3]| [DVec3::from(a), DVec3::from(b), DVec3::from(c)];
    let base = t([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    // Piercing, parallel 2 mm apart, beside.
    assert!(triangles_intersect(
        base,
        t([0.2, 0.2, -0.5], [0.3, 0.2, 0.5], [0.2, 0.3, 0.5])
    ));
    assert!(!triangles_intersect(
        base,
        t([0.0, 0.0, 0.002], [1.0, 0.0, 0.002], [0.0, 1.0, 0.002])
    ));
    assert!(!triangles_intersect(
        base,
        t([2.0, 2.0, -0.5], [2.1, 2.0, 0.5], [2.0, 2.1, 0.5])
    ));
    // Two crossing cloth triangles: 2 cm edges meeting in an X.
    let a = t([0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.01, 0.02, 0.0]);
    let b = t([0.01, 0.005, -0.01], [0.01, 0.005, 0.01], [0.01, 0.03, 0.0]);
    assert!(triangles_intersect(a, b));
}
