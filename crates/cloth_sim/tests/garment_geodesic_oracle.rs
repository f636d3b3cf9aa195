//! The geometry table against an independent oracle: scipy's Dijkstra on the same surface
//! graph, rebuilt in Python from the mesh alone (tests/oracle/garment_geodesic.py), and
//! numpy's Euclidean distances; and the mesh topology (edge-manifold, consistently oriented,
//! one boundary loop per opening, V − E + F = 2 − openings) recounted there from the faces.

use cloth_sim::garment::{self, Size};
use std::process::Command;

#[test]
fn geometry_tables_match_scipy_dijkstra_and_numpy() {
    let dir = std::env::temp_dir().join(format!("drape-garment-oracle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The manifest directory of this run: cargo sets it for the test process too. (The
    // compile-time `env!` would name wherever the binary was first built: cargo reuses a
    // build for a checkout at another path that shares the target directory.)
    let root = std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo");
    let script = std::path::Path::new(&root).join("tests/oracle/garment_geodesic.py");
    for t in garment::catalogue() {
        let name = t.name;
        let g = garment::template(name, Size::M, 0.015).unwrap();
        let input = dir.join(format!("{name}.in.json"));
        let output = dir.join(format!("{name}.out.json"));
        let doc = serde_json::json!({
            "vertices": g.vertices,
            "faces": g.faces,
            "labels": g.labels.iter().map(|l| l.vertex).collect::<Vec<_>>(),
            "euclidean_cm": g.geometry.euclidean_cm,
            "geodesic_cm": g.geometry.geodesic_cm,
        });
        std::fs::write(&input, serde_json::to_vec(&doc).unwrap()).unwrap();
        let run = Command::new("python3").arg(&script).arg(&input).arg(&output).output().unwrap_or_else(|e| {
            panic!("cannot run python3 ({e}); install the test dependencies with scripts/install-test-deps.sh")
        });
        assert!(
            run.status.success(),
            "oracle failed (needs python3 with numpy and scipy; scripts/install-test-deps.sh installs them):\n{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let r: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&output).unwrap()).unwrap();
        let geo = r["max_abs_geodesic_cm"].as_f64().unwrap();
        let euc = r["max_abs_euclidean_cm"].as_f64().unwrap();
        assert!(
            geo < 1e-9,
            "{name}: geodesic table differs from scipy by {geo} cm"
        );
        assert!(
            euc < 1e-9,
            "{name}: euclidean table differs from numpy by {euc} cm"
        );
        assert!(r["max_geodesic_cm"].as_f64().unwrap() > g.max_label_distance_cm());
        let k = t.openings.len() as i64;
        assert_eq!(
            r["boundary_loops"].as_i64(),
            Some(k),
            "{name}: openings {:?}",
            t.openings
        );
        assert_eq!(r["euler"].as_i64(), Some(2 - k), "{name}");
        assert_eq!(r["max_faces_per_edge"].as_i64(), Some(2), "{name}");
        assert_eq!(r["orientation_ok"].as_bool(), Some(true), "{name}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
