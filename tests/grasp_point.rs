//! Grasps anywhere: dense grasp sites in generation, the grasp point estimator trained on them,
//! its answer in the frame of `drape garments --export`, and the geodesic scorer. Real drapes
//! of a coarse mesh (kept small so that the whole file runs in well under a minute).

use depth_render::{Backend, Intrinsics, RenderConfig};
use drape::dataset::Dataset;
use drape::generate::{GenerateConfig, ViewSpec, generate};
use drape::pipeline::input::DepthImage;
use drape::pipeline::recognize::Recognizer;
use drape::pipeline::train::train;
use drape::pipeline::{Estimate, PipelineConfig};
use drape::progress::Progress;
use drape::surface::Surface;
use drape::variation::{GraspSpec, GraspTruth};
use std::path::PathBuf;
use std::sync::OnceLock;

const EDGE: f32 = 0.04;
const SPACING: f64 = 0.15;

fn config() -> GenerateConfig {
    let mut cfg = GenerateConfig {
        garments: vec!["shorts".into(), "jeans".into()],
        labels: Some(vec![1, 8]),
        grasps: GraspSpec::LabelsAndDense((SPACING * 1000.0) as u32),
        edge_length: EDGE,
        views: ViewSpec::Rotate(8),
        seed: 11,
        intrinsics: Intrinsics {
            width: 160,
            height: 120,
            fx: 131.0,
            fy: 131.0,
            cx: 79.5,
            cy: 59.5,
        },
        ..Default::default()
    };
    cfg.drape.max_steps = 150;
    cfg
}

struct Fixture {
    dir: PathBuf,
    data: PathBuf,
    model: drape::pipeline::Model,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("drape-grasp-point-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let data = dir.join("train");
        let render = RenderConfig {
            backend: Backend::Reference,
            ..Default::default()
        };
        generate(&data, &config(), false, 2, &render, Progress::NONE).unwrap();
        let model = train(&data, &PipelineConfig::small(), Progress::NONE).unwrap();
        Fixture { dir, data, model }
    })
}

fn truth(shard: &drape::dataset::Shard) -> GraspTruth {
    serde_json::from_str(shard.meta.grasp.as_deref().unwrap()).unwrap()
}

fn frames(shard: &drape::dataset::Shard) -> Vec<DepthImage> {
    shard
        .views
        .iter()
        .map(|v| {
            let depth: Vec<f32> = v
                .depth
                .iter()
                .zip(&v.mask)
                .map(|(&d, &m)| if m != 0 { d } else { f32::NAN })
                .collect();
            DepthImage {
                width: v.intrinsics.width as usize,
                height: v.intrinsics.height as usize,
                depth,
                mask: None,
                source: "view".into(),
                camera: None,
                stamp: None,
                gripper: None,
                tf: None,
            }
        })
        .collect()
}

/// A dense dataset holds one shard per grasp site of each garment besides the labels; each
/// site shard records its site, its point's layer and panel, and its place on the garment.
#[test]
fn dense_grasps_cover_the_garment_and_record_where_they_were() {
    let f = fixture();
    let ds = Dataset::open(&f.data).unwrap();
    for name in ["shorts", "jeans"] {
        let g = cloth_sim::garment::template(name, cloth_sim::Size::M, EDGE).unwrap();
        let n_sites = Surface::new(&g).unwrap().sites(SPACING).unwrap().len();
        let files: Vec<&str> = ds
            .manifest
            .shards
            .iter()
            .filter(|s| s.garment == name)
            .map(|s| s.file.as_str())
            .collect();
        assert_eq!(files.len(), 2 + n_sites, "{name}: {files:?}");
        assert!(files.contains(&format!("{name}_s0000.mcap").as_str()));
    }
    for (entry, shard) in ds.manifest.shards.iter().zip(ds.shards()) {
        let shard = shard.unwrap();
        let t = truth(&shard);
        assert_eq!(
            t.site.is_some(),
            entry.file.contains("_s"),
            "{}",
            entry.file
        );
        assert!(t.layer.is_some() && t.unit.is_some(), "{}", entry.file);
        assert!(
            t.panel.is_some(),
            "{}: no panel for {:?}",
            entry.file,
            t.point
        );
    }
}

/// The answer lies on the mesh `drape garments --export` writes at the model's size and edge
/// length — the frame the answer names — near the true grasp vertex of a training grasp.
#[test]
fn the_answer_is_a_vertex_of_the_exported_garment_near_the_true_one() {
    let f = fixture();
    let p = f.model.point.as_ref().expect("a point estimator");
    assert_eq!((p.size, p.edge_length), (cloth_sim::Size::M, EDGE));
    let export = f.dir.join("export");
    std::fs::create_dir_all(&export).unwrap();
    let rec = Recognizer::new(&f.model).unwrap();
    let ds = Dataset::open(&f.data).unwrap();
    let (mut checked, mut seen) = (0, 0);
    let mut distances: Vec<f64> = Vec::new();
    for (entry, shard) in ds.manifest.shards.iter().zip(ds.shards()) {
        if !entry.file.contains("_s00") {
            continue;
        }
        let shard = shard.unwrap();
        let g =
            cloth_sim::garment::template(&shard.meta.garment, cloth_sim::Size::M, EDGE).unwrap();
        let (obj, labels) = cloth_sim::garment::io::export(&g, &export).unwrap();
        let exported = cloth_sim::garment::io::load(&obj, &labels).unwrap();
        let (r, _) = rec.recognize(&frames(&shard)).unwrap();
        seen += 1;
        // The small model names the category of most, not all, of its training grasps; the
        // point is only answered (and checked) for a named category.
        if r.garment.as_deref() != Some(shard.meta.garment.as_str()) {
            continue;
        }
        let a = r.point.expect("an answer");
        let v = exported.vertices[a.vertex as usize].map(|c| c as f64);
        assert!(
            (0..3).all(|k| (v[k] - a.flat_xyz[k]).abs() < 1e-6),
            "{:?} is not vertex {} {v:?} of {}",
            a.flat_xyz,
            a.vertex,
            obj.display()
        );
        assert!(
            r.point_frame
                .as_deref()
                .unwrap()
                .contains(&format!("--size M --edge-length {EDGE}"))
        );
        let t = truth(&shard);
        let s = Surface::new(&exported).unwrap();
        distances.push(s.geodesic_cm(t.vertex, a.flat_xyz));
        let nl = r.point_nearest_label.unwrap();
        assert_eq!(
            r.point_nearest_label_xyz,
            Some(g.geometry.flat[nl as usize - 1])
        );
        checked += 1;
    }
    assert!(
        checked >= 4 && 2 * checked >= seen,
        "{checked} of {seen} site shards named"
    );
    // The small model places most of its own training grasps within a site spacing.
    distances.sort_by(f64::total_cmp);
    let median = distances[distances.len() / 2];
    assert!(
        median < 100.0 * SPACING,
        "median {median} cm: {distances:?}"
    );
}

/// The evaluation scores every estimate along the cloth: the grasp point estimator's error
/// on its own training grasps is small, and the geodesic distance is never below the
/// flat-plane one (a path along the cloth is at least the straight line).
#[test]
fn the_scorer_is_geodesic_and_the_estimator_fits_its_training_grasps() {
    let f = fixture();
    let (_, fs) =
        drape::pipeline::train::dataset_features(&f.data, &f.model, Progress::NONE).unwrap();
    let ev = drape::pipeline::eval::evaluate_model(&f.model, &fs).unwrap();
    let trials = &ev.test[0].trials;
    let scored: Vec<f64> = trials.iter().filter_map(|t| t.point_geodesic_cm).collect();
    assert!(
        scored.len() >= trials.len() * 3 / 4,
        "{} of {}",
        scored.len(),
        trials.len()
    );
    let mut sorted = scored.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    assert!(median < 100.0 * SPACING, "median {median} cm");
    for t in trials {
        for e in [Estimate::Label, Estimate::Point] {
            if let (Some(g), Some(flat)) = (t.score_of(e), t.euclidean_of(e)) {
                // The flat distance drops z (the layers' gap, 5 mm): allow that much.
                assert!(g + 0.6 >= flat, "{e:?}: geodesic {g} < flat {flat} ({t:?})");
            }
        }
    }
}
