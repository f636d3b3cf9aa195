//! Bad input gives typed errors naming the field and value, on every backend; degenerate but
//! valid input (no meshes, no views, empty meshes) gives empty results.

// `.err().expect()` rather than `expect_err`: the latter would print whole frames on failure.
#![allow(clippy::err_expect)]

mod common;

use common::*;
use depth_render::synthetic::folded_cloth;
use depth_render::*;

#[test]
fn invalid_scenes_are_rejected_on_every_backend() {
    let cloth = folded_cloth(5, 0.5, 0.5);
    let intr = Intrinsics::default();
    let views = dome(&DomeConfig::default(), [0.0, 0.0, -0.45]).unwrap();
    for (name, r) in backends() {
        let faces = [[0u32, 1, 25]];
        let bad = Mesh {
            vertices: &cloth.vertices,
            faces: &faces,
            is_object: true,
        };
        let e = r
            .render(&[cloth.as_mesh(true), bad], &views[..1], &intr)
            .err()
            .expect("must be rejected");
        assert_eq!(
            e.to_string(),
            "meshes[1].faces[0] references vertex 25 but the mesh has 25 vertices",
            "{name}"
        );
        let mut verts = cloth.vertices.clone();
        verts[3][1] = f32::NAN;
        let nan = Mesh {
            vertices: &verts,
            faces: &cloth.faces,
            is_object: true,
        };
        let e = r
            .render(&[nan], &views[..1], &intr)
            .err()
            .expect("must be rejected");
        assert!(
            matches!(
                e,
                Error::NonFiniteVertex {
                    mesh: 0,
                    vertex: 3,
                    ..
                }
            ),
            "{name}: {e}"
        );

        let zero_width = Intrinsics { width: 0, ..intr };
        let e = r
            .render(&[cloth.as_mesh(true)], &views[..1], &zero_width)
            .err()
            .expect("must be rejected");
        assert_eq!(e.to_string(), "intrinsics.width = 0 must be ≥ 1", "{name}");
        let neg_f = Intrinsics { fy: -1.0, ..intr };
        let e = r
            .render(&[cloth.as_mesh(true)], &views[..1], &neg_f)
            .err()
            .expect("must be rejected");
        assert_eq!(
            e.to_string(),
            "intrinsics.fy = -1 must be finite and > 0",
            "{name}"
        );

        let mut skewed = views[0];
        skewed.world_from_camera.0[0][0] += 0.1;
        let e = r
            .render(&[cloth.as_mesh(true)], &[views[1], skewed], &intr)
            .err()
            .expect("must be rejected");
        assert!(
            e.to_string()
                .starts_with("views[1].world_from_camera rotation is not a proper rotation"),
            "{name}: {e}"
        );
        let mut mirrored = views[0];
        for row in &mut mirrored.world_from_camera.0 {
            row[0] = -row[0];
        }
        assert!(matches!(
            r.render(&[cloth.as_mesh(true)], &[mirrored], &intr),
            Err(Error::InvalidPose { view: 0, .. })
        ));
        let mut nan_pose = views[0];
        nan_pose.world_from_camera.1[2] = f64::INFINITY;
        assert!(matches!(
            r.render(&[cloth.as_mesh(true)], &[nan_pose], &intr),
            Err(Error::InvalidPose { view: 0, .. })
        ));

        // Valid but empty.
        assert!(
            r.render(&[cloth.as_mesh(true)], &[], &intr)
                .unwrap()
                .is_empty()
        );
        let small = Intrinsics {
            width: 40,
            height: 30,
            fx: 30.0,
            fy: 30.0,
            cx: 19.5,
            cy: 14.5,
        };
        for meshes in [
            vec![],
            vec![Mesh {
                vertices: &[],
                faces: &[],
                is_object: true,
            }],
        ] {
            let frames = r.render(&meshes, &views[..3], &small).unwrap();
            assert_eq!(frames.len(), 3);
            assert!(
                frames
                    .iter()
                    .all(|f| f.valid_count() == 0 && f.mask.iter().all(|&m| m == 0))
            );
        }
    }
}

#[test]
fn invalid_configs_are_rejected() {
    let e = Renderer::new(&RenderConfig {
        near_m: 0.0,
        ..RenderConfig::default()
    })
    .err()
    .unwrap();
    assert_eq!(e.to_string(), "near_m = 0 must be finite and > 0");
    let e = Renderer::new(&RenderConfig {
        views_per_submission: 0,
        ..RenderConfig::default()
    })
    .err()
    .unwrap();
    assert_eq!(e.to_string(), "views_per_submission = 0 must be ≥ 1");
    let e = Renderer::new(&RenderConfig {
        sensor: SensorModel::Kinect(KinectConfig {
            grazing_full_deg: 95.0,
            ..KinectConfig::default()
        }),
        ..RenderConfig::default()
    })
    .err()
    .unwrap();
    assert_eq!(e.to_string(), "kinect.grazing_full_deg = 95 must be ≤ 90");
    let e = dome(
        &DomeConfig {
            radius_m: -1.0,
            ..DomeConfig::default()
        },
        [0.0; 3],
    )
    .err()
    .expect("must be rejected");
    assert_eq!(e.to_string(), "dome.radius_m = -1 must be finite and > 0");
    let e = dome(&DomeConfig::default(), [0.0, f64::NAN, 0.0])
        .err()
        .expect("must be rejected");
    assert!(e.to_string().starts_with("target = [0.0, NaN, 0.0]"), "{e}");
    // The whole config round-trips through JSON (the dataset manifest stores it).
    let cfg = RenderConfig {
        sensor: SensorModel::Kinect(KinectConfig::default()),
        ..RenderConfig::default()
    };
    let back: RenderConfig = serde_json::from_str(&serde_json::to_string(&cfg).unwrap()).unwrap();
    assert_eq!(back, cfg);
}

/// Geometry crossing the near plane and behind the camera is clipped, not wrapped around.
#[test]
fn near_plane_clipping_matches_across_backends() {
    let intr = Intrinsics {
        width: 200,
        height: 150,
        fx: 164.0,
        fy: 164.0,
        cx: 99.5,
        cy: 74.5,
    };
    let view = View {
        world_from_camera: look_at([0.0, 0.0, -0.45], [0.0, 1.0, -0.45]).unwrap(),
        height_group: 0,
        azimuth_deg: 90.0,
        elevation_deg: 0.0,
    };
    // The cloth hangs in the x–z plane around y ∈ ±0.13 through the camera: partly behind it, partly in
    // front and through the near plane (0.05 m).
    let cloth = folded_cloth(41, 0.8, 0.9);
    let mut frames = Vec::new();
    for (name, r) in backends() {
        let f = r
            .render(&[cloth.as_mesh(true)], &[view], &intr)
            .unwrap()
            .remove(0);
        assert!(f.valid_count() > 1000, "{name}");
        assert!(
            f.depth.iter().all(|d| d.is_nan() || *d >= 0.05 * 0.999),
            "{name}"
        );
        frames.push((name, f));
    }
    let (_, reference) = &frames[0];
    for (name, f) in &frames[1..] {
        let (a, u) = agreement(f, reference, 0.001);
        assert!(a as f64 >= 0.99 * u as f64, "{name}: {a} of {u}");
    }
}
