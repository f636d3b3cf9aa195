//! A garment on disk (OBJ + labels JSON): round trips, user garments, and every kind of bad
//! input giving a typed error that names the file, line or field.

use cloth_sim::garment::{self, Category, Garment, Size, io};
use cloth_sim::{Error, Material};
use std::path::{Path, PathBuf};
mod common;
use common::Scratch;

fn tmp(tag: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("drape-garment-io-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A 40 cm × 40 cm sheet as a 3 × 3 grid of quads (16 vertices), 0-based vertex k = 4·row + col.
fn sheet_obj(scale: f64) -> String {
    let mut s = String::from("# a user's square sheet\no sheet\n");
    for r in 0..4 {
        for c in 0..4 {
            s += &format!(
                "v {} {} 0\n",
                scale * 0.4 * c as f64 / 3.0,
                scale * 0.4 * r as f64 / 3.0
            );
        }
    }
    s += "vt 0 0\nvn 0 0 1\ns off\n";
    for r in 0..3 {
        for c in 0..3 {
            let v = |rr: usize, cc: usize| 4 * rr + cc + 1;
            s += &format!(
                "f {}/1/1 {}/1/1 {}/1/1 {}/1/1\n",
                v(r, c),
                v(r, c + 1),
                v(r + 1, c + 1),
                v(r + 1, c)
            );
        }
    }
    s
}

const SHEET_LABELS: &str = r#"{
  "category": "towel",
  "labels": { "2": { "point": [0.4, 0.4, 0.001] }, "1": { "vertex": 0 }, "3": { "vertex": 3 } }
}"#;

#[test]
fn exported_templates_load_back_to_the_same_garment() {
    let dir = tmp("roundtrip");
    for t in garment::catalogue() {
        let g = garment::template(t.name, Size::S, 0.015).unwrap();
        let (obj, labels) = io::export(&g, &dir).unwrap();
        assert_eq!(obj, dir.join(format!("{}.obj", t.name)));
        assert_eq!(labels, dir.join(format!("{}.labels.json", t.name)));
        let back = io::load(&obj, &labels).unwrap();
        assert_eq!(back, g, "{}", t.name);
        let bits = |g: &Garment| {
            g.vertices
                .iter()
                .flat_map(|v| v.map(f32::to_bits))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&back), bits(&g));
        // The labels file is ordered by id and records the panel points.
        let text = std::fs::read_to_string(&labels).unwrap();
        let (i1, i2, i10) = (
            text.find("\"1\"").unwrap(),
            text.find("\"2\"").unwrap(),
            text.find("\"10\"").unwrap(),
        );
        assert!(i1 < i2 && i2 < i10);
        assert!(text.contains("\"panel\"") && text.contains("\"size\": \"S\""));
    }
}

#[test]
fn the_catalogue_exports_in_one_call() {
    let dir = tmp("catalogue");
    let cfg = garment::TemplateConfig {
        edge_length: 0.02,
        ..Default::default()
    };
    let files = io::export_catalogue(&dir, &cfg).unwrap();
    assert_eq!(files.len(), 5);
    let g = io::load(&files[2].0, &files[2].1).unwrap();
    assert_eq!(g, garment::build("shorts", &cfg).unwrap());
}

#[test]
fn a_users_sheet_loads_with_vertex_and_surface_point_labels() {
    let dir = tmp("sheet");
    let obj = write(&dir, "sheet.obj", &sheet_obj(1.0));
    let labels = write(&dir, "sheet.labels.json", SHEET_LABELS);
    let g = io::load(&obj, &labels).unwrap();
    assert_eq!(g.name, "sheet");
    assert_eq!((g.category, g.size), (Category::Towel, Size::M));
    assert_eq!(g.material, cloth_sim::material::preset_for(Category::Towel));
    assert_eq!((g.vertices.len(), g.faces.len()), (16, 18));
    assert_eq!(
        g.labels.iter().map(|l| l.vertex).collect::<Vec<_>>(),
        vec![0, 15, 3]
    );
    assert_eq!(g.boundary_loops().len(), 1);
    // Corner to opposite corner: 40√2 cm; corner to corner along an edge: 40 cm.
    assert!((g.geometry.euclidean(1, 2) - 40.0 * 2f64.sqrt()).abs() < 1e-4);
    assert!((g.geometry.euclidean(1, 3) - 40.0).abs() < 1e-4);
    assert!((g.geometry.geodesic(1, 3) - 40.0).abs() < 1e-4);
    assert!(g.geometry.geodesic(1, 2) >= g.geometry.euclidean(1, 2) - 1e-9);
    assert!((g.max_label_distance_cm() - 40.0 * 2f64.sqrt()).abs() < 1e-4);
}

#[test]
fn units_in_the_labels_file_scale_the_mesh_and_a_wrong_unit_is_caught() {
    let dir = tmp("units");
    let obj_cm = write(&dir, "sheet_cm.obj", &sheet_obj(100.0));
    let l_cm = write(
        &dir,
        "cm.labels.json",
        &SHEET_LABELS
            .replace("\"category\"", "\"units\": \"cm\", \"category\"")
            .replace("[0.4, 0.4, 0.001]", "[40, 40, 0.1]"),
    );
    let g = io::load(&obj_cm, &l_cm).unwrap();
    assert!((g.max_label_distance_cm() - 40.0 * 2f64.sqrt()).abs() < 1e-3);
    // The same centimetre mesh declared (by default) in metres is 40 m across.
    let l_m = write(&dir, "m.labels.json", SHEET_LABELS);
    let e = io::load(&obj_cm, &l_m).unwrap_err().to_string();
    assert!(
        e.contains("sheet_cm.obj") && e.contains("cm or mm") && e.contains("metres"),
        "{e}"
    );
    // And a millimetre-sized one (4 mm across) is too small.
    let obj_mm = write(&dir, "tiny.obj", &sheet_obj(0.01));
    let e = io::load(&obj_mm, &l_m).unwrap_err().to_string();
    assert!(e.contains("smaller than 0.05 m"), "{e}");
}

fn load_err(obj_text: &str, labels_text: &str) -> Error {
    let dir = tmp(&format!("bad-{:x}", fxhash(obj_text) ^ fxhash(labels_text)));
    let obj = write(&dir, "g.obj", obj_text);
    let labels = write(&dir, "g.labels.json", labels_text);
    io::load(&obj, &labels).expect_err("must fail")
}

fn fxhash(s: &str) -> u64 {
    s.bytes().fold(0xcbf29ce484222325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

#[test]
fn malformed_obj_files_name_the_line() {
    let cases: &[(&str, usize, &str)] = &[
        ("v 0 0 0\nv 1 0 x\nv 0 1 0\nf 1 2 3\n", 2, "not a number"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, "at least 3"),
        (
            "v 0 0 0\nv 0.3 0 0\nv 0 0.3 0\nf 1 2 9\n",
            4,
            "out of range",
        ),
        ("v 0 0 0\nv 0.3 0 0\nv 0 0.3 0\nf 1 2 0\n", 4, "index 0"),
        (
            "v 0 0 0\nv 0.3 0 0\nv 0 0.3 0\nf 1 2 -7\n",
            4,
            "refers to no vertex",
        ),
        (
            "v 0 0 0\nv 0.3 0 0\nbogus 1 2\n",
            3,
            "unknown OBJ statement",
        ),
        ("v 0 0 0\nv 0.3 0 0\nv 0 0.3 0\n", 3, "no faces"),
        ("v 0 0\n", 1, "3 coordinates"),
        ("v 0 0 inf\n", 1, "not finite"),
    ];
    for &(text, line, what) in cases {
        match load_err(text, SHEET_LABELS) {
            Error::Obj {
                line: l,
                message,
                path,
            } => {
                assert_eq!(l, line, "{text:?}: {message}");
                assert!(message.contains(what), "{text:?}: {message}");
                assert!(path.ends_with("g.obj"));
            }
            other => panic!("{text:?}: {other:?}"),
        }
    }
}

#[test]
fn invalid_meshes_are_rejected_with_the_reason() {
    let quad = "v 0 0 0\nv 0.3 0 0\nv 0.3 0.3 0\nv 0 0.3 0\n";
    let labels = r#"{"category": "towel", "labels": {"1": {"vertex": 0}}}"#;
    let cases: &[(String, &str)] = &[
        // Three triangles on edge 1–2.
        (
            format!("{quad}v 0.15 -0.3 0.1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n"),
            "not edge-manifold",
        ),
        (
            format!("{quad}f 1 2 3\nf 1 3 4\nf 1 4 3\n"),
            "not edge-manifold",
        ),
        (
            format!("{quad}f 1 2 3\nf 1 4 3\n"),
            "inconsistent orientation",
        ),
        (format!("{quad}v 0.6 0 0\nf 1 2 5\nf 1 3 4\n"), "degenerate"),
        (format!("{quad}f 1 2 2\nf 1 3 4\n"), "repeats a vertex"),
        (
            format!("{quad}v 0.6 0.3 0\nv 0.6 0 0\nf 1 2 3\nf 1 3 4\nf 3 6 5\n"),
            "non-manifold",
        ),
        (format!("{quad}v 0.5 0.5 0\nf 1 2 3\n"), "used by no face"),
        (
            format!("{quad}v 1 1 0\nv 1.3 1 0\nv 1 1.3 0\nf 1 2 3\nf 5 6 7\n"),
            "used by no face",
        ),
        (
            format!("{quad}v 1 1 0\nv 1.3 1 0\nv 1 1.3 0\nf 1 2 3\nf 1 3 4\nf 5 6 7\n"),
            "separate pieces",
        ),
    ];
    for (obj, what) in cases {
        match load_err(obj, labels) {
            Error::Mesh(m) => assert!(m.contains(what) && m.contains("g.obj"), "{obj:?}: {m}"),
            other => panic!("{obj:?}: {other:?}"),
        }
    }
}

#[test]
fn bad_labels_files_name_the_field() {
    let obj = sheet_obj(1.0);
    let cases: &[(&str, &str, &str)] = &[
        (
            r#"{"category": "towel", "labels": {"1": {"vertex": 0}, "2": {"vertex": 99999}}}"#,
            "labels.2.vertex",
            "does not exist",
        ),
        (
            r#"{"category": "dress", "labels": {"1": {"vertex": 0}}}"#,
            "category",
            "unknown category \"dress\"",
        ),
        (r#"{"labels": {"1": {"vertex": 0}}}"#, "category", "missing"),
        (
            r#"{"category": "towel", "labels": {"1": {"vertex": 0}, "3": {"vertex": 1}}}"#,
            "labels",
            "label 2 is missing",
        ),
        (
            r#"{"category": "towel", "labels": {"0": {"vertex": 0}}}"#,
            "labels.0",
            "≥ 1",
        ),
        (
            r#"{"category": "towel", "labels": {}}"#,
            "labels",
            "no grasp point labels",
        ),
        (r#"{"category": "towel"}"#, "labels", "missing"),
        (
            r#"{"category": "towel", "labels": {"1": {"vertex": -1}}}"#,
            "labels.1.vertex",
            "index",
        ),
        (
            r#"{"category": "towel", "labels": {"1": {"vertex": 0, "point": [0,0,0]}}}"#,
            "labels.1",
            "exactly one",
        ),
        (
            r#"{"category": "towel", "labels": {"1": {"point": [2, 2, 0]}}}"#,
            "labels.1.point",
            "not on the surface",
        ),
        (
            r#"{"category": "towel", "labels": {"1": {"point": [0, 0]}}}"#,
            "labels.1.point",
            "[x, y, z]",
        ),
        (
            r#"{"category": "towel", "labels": {"1": {"vertex": 0}, "2": {"vertex": 0}}}"#,
            "labels.2",
            "already holds",
        ),
        (
            r#"{"category": "towel", "labels": {"1": {"vertex": 0, "colour": 3}}}"#,
            "labels.1.colour",
            "unknown field",
        ),
        (
            r#"{"category": "towel", "size": "XXL", "labels": {"1": {"vertex": 0}}}"#,
            "size",
            "unknown size",
        ),
        (
            r#"{"category": "towel", "units": "inch", "labels": {"1": {"vertex": 0}}}"#,
            "units",
            "\"m\"",
        ),
        (
            r#"{"category": "towel", "material": "silk", "labels": {"1": {"vertex": 0}}}"#,
            "material",
            "unknown preset",
        ),
        (
            r#"{"category": "towel", "material": {"name": "x"}, "labels": {"1": {"vertex": 0}}}"#,
            "material",
            "not a material",
        ),
        (
            r#"{"category": "towel", "labelz": {}}"#,
            "labelz",
            "unknown field",
        ),
        (
            r#"{"category": "towel", "version": 2, "labels": {"1": {"vertex": 0}}}"#,
            "version",
            "not supported",
        ),
        (
            r#"{"category": "towel", "labels": {"1": {"vertex": 0}}"#,
            "(file)",
            "not valid JSON",
        ),
        (r#"[1, 2]"#, "(file)", "JSON object"),
    ];
    for &(json, field, what) in cases {
        match load_err(&obj, json) {
            Error::Labels {
                field: f,
                message,
                path,
            } => {
                assert_eq!(f, field, "{json}: {message}");
                assert!(message.contains(what), "{json}: {message}");
                assert!(path.ends_with("g.labels.json"));
            }
            other => panic!("{json}: {other:?}"),
        }
    }
}

#[test]
fn a_material_that_fails_validation_is_rejected() {
    let mut m = Material::knit();
    m.density = -1.0;
    let json = format!(
        r#"{{"category": "sweater", "material": {}, "labels": {{"1": {{"vertex": 0}}}}}}"#,
        serde_json::to_string(&m).unwrap()
    );
    match load_err(&sheet_obj(1.0), &json) {
        Error::Material {
            field: "density",
            value,
            ..
        } => assert_eq!(value, -1.0),
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_files_are_io_errors_naming_the_path() {
    let dir = tmp("missing");
    let labels = write(&dir, "x.labels.json", SHEET_LABELS);
    match io::load(&dir.join("nope.obj"), &labels) {
        Err(Error::Io { path, .. }) => assert!(path.ends_with("nope.obj")),
        other => panic!("{other:?}"),
    }
}
