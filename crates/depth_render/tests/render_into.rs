//! `Renderer::render_into` reuses the caller's frames whatever they held before (another scene,
//! another view count, another image size, the sensor model's noise) and gives exactly the
//! frames `render` gives, on every backend.

mod common;

use common::*;
use depth_render::synthetic::{cuboid, folded_cloth, sphere};
use depth_render::*;

fn same_bits(a: &DepthFrame, b: &DepthFrame) -> bool {
    (a.width, a.height) == (b.width, b.height)
        && a.mask == b.mask
        && a.depth.len() == b.depth.len()
        && a.depth
            .iter()
            .zip(&b.depth)
            .all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn render_into_reused_frames_equals_render() {
    let intr = Intrinsics::default();
    let small = quarter_vga();
    let views = dome(&DomeConfig::default(), [0.0, 0.0, -0.45]).unwrap();
    // Scene A: a sphere seen from 11 views; scene B: the cloth and a gripper from 7 others.
    let ball = sphere([0.05, 0.0, -0.5], 0.25, 40, 80);
    let cloth = folded_cloth(41, 0.6, 0.9);
    let gripper = cuboid([0.0, 0.0, 0.04], [0.03, 0.06, 0.04]);
    let scene_a = [ball.as_mesh(true)];
    let scene_b = [cloth.as_mesh(true), gripper.as_mesh(false)];
    let views_a: Vec<View> = views.iter().step_by(8).copied().collect();
    let views_b: Vec<View> = views.iter().skip(3).step_by(13).copied().collect();
    assert_eq!((views_a.len(), views_b.len()), (12, 7));
    let kinect = SensorModel::Kinect(KinectConfig::default());
    for (name, r) in backends() {
        let expected = r.render(&scene_b, &views_b, &intr).unwrap();
        assert!(expected.iter().all(|f| f.valid_count() > 1000), "{name}");

        // More frames than views, holding another scene with sensor noise on top.
        let mut frames = r.render(&scene_a, &views_a, &intr).unwrap();
        for (k, f) in frames.iter_mut().enumerate() {
            kinect.apply(f, &intr, k as u64).unwrap();
        }
        r.render_into(&scene_b, &views_b, &intr, &mut frames)
            .unwrap();
        assert_eq!(frames.len(), views_b.len(), "{name}");
        for (k, (f, e)) in frames.iter().zip(&expected).enumerate() {
            assert!(same_bits(f, e), "{name}: view {k} differs after reuse");
        }

        // Fewer frames than views, of another size (reallocated), then a partly filled one.
        let mut frames = r.render(&scene_a, &views_a[..3], &small).unwrap();
        frames[1].depth.truncate(10);
        r.render_into(&scene_b, &views_b, &intr, &mut frames)
            .unwrap();
        assert_eq!(frames.len(), views_b.len(), "{name}");
        for (k, (f, e)) in frames.iter().zip(&expected).enumerate() {
            assert!(same_bits(f, e), "{name}: view {k} differs after resizing");
        }

        // And back: the same frames at another size and scene.
        r.render_into(&scene_a, &views_a, &small, &mut frames)
            .unwrap();
        let direct = r.render(&scene_a, &views_a, &small).unwrap();
        assert_eq!(frames.len(), direct.len(), "{name}");
        for (k, (f, e)) in frames.iter().zip(&direct).enumerate() {
            assert!(same_bits(f, e), "{name}: small view {k} differs");
        }

        // No views: no frames. An invalid call leaves the frames as they were.
        let before = frames.clone();
        let bad = Intrinsics { width: 0, ..small };
        assert!(
            r.render_into(&scene_a, &views_a, &bad, &mut frames)
                .is_err()
        );
        assert!(frames.iter().zip(&before).all(|(a, b)| same_bits(a, b)));
        r.render_into(&scene_a, &[], &small, &mut frames).unwrap();
        assert!(frames.is_empty(), "{name}");
    }
}

/// Many views on few threads: each rayon worker reuses its scratch buffers from view to view
/// and call to call, and a view whose mesh is off-screen (an empty region) leaves nothing
/// behind for the next one.
#[test]
fn scratch_reuse_across_views_and_sizes_leaves_no_trace() {
    let intr = Intrinsics::default();
    let views = dome(&DomeConfig::default(), [0.0, 0.0, -0.45]).unwrap();
    let cloth = folded_cloth(31, 0.6, 0.9);
    let far = folded_cloth(5, 0.1, 0.1);
    // Translated far to the side: outside every view.
    let far_vertices: Vec<[f32; 3]> = far
        .vertices
        .iter()
        .map(|p| [p[0] + 50.0, p[1], p[2]])
        .collect();
    let off_screen = Mesh {
        vertices: &far_vertices,
        faces: &far.faces,
        is_object: true,
    };
    let r = Renderer::new(&RenderConfig {
        backend: Backend::Reference,
        ..RenderConfig::default()
    })
    .unwrap();
    let one_by_one: Vec<DepthFrame> = views
        .iter()
        .map(|v| {
            r.render(&[cloth.as_mesh(true)], &[*v], &intr)
                .unwrap()
                .remove(0)
        })
        .collect();
    let mut frames = Vec::new();
    for _ in 0..2 {
        r.render_into(&[cloth.as_mesh(true)], &views, &intr, &mut frames)
            .unwrap();
        for (k, (a, b)) in frames.iter().zip(&one_by_one).enumerate() {
            assert!(same_bits(a, b), "view {k}");
        }
        let empty = r.render(&[off_screen], &views[..5], &intr).unwrap();
        assert!(empty.iter().all(|f| f.valid_count() == 0));
        assert!(empty.iter().all(|f| f.mask.iter().all(|&m| m == 0)));
    }
}
