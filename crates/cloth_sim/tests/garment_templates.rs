//! Built-in garment templates: topology, proportions, grasp point labels, geometry table.
//!
//! Oracles: topology (a garment of sphere topology with k openings has V − E + F = 2 − k and k
//! boundary loops), the patterns' published dimensions (opening perimeters, panel areas by the
//! shoelace formula), the paper's Fig. 7 label distances and label counts (§III-C), mirror
//! symmetry, and triangle-inequality bounds on the geodesic distances.

use cloth_sim::Error;
use cloth_sim::garment::{
    self, Category, Garment, Size, TemplateConfig, panel, templates, topology,
};

fn build(name: &str, size: Size, h: f32) -> Garment {
    garment::template(name, size, h).unwrap_or_else(|e| panic!("{name} {size:?} h={h}: {e}"))
}

fn loop_length(g: &Garment, lp: &[u32]) -> f64 {
    (0..lp.len())
        .map(|i| {
            let (a, b) = (
                g.vertices[lp[i] as usize],
                g.vertices[lp[(i + 1) % lp.len()] as usize],
            );
            (0..3)
                .map(|k| ((a[k] - b[k]) as f64).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum()
}

fn shoelace(p: &[[f64; 2]]) -> f64 {
    0.5 * (0..p.len())
        .map(|i| p[i][0] * p[(i + 1) % p.len()][1] - p[(i + 1) % p.len()][0] * p[i][1])
        .sum::<f64>()
}

#[test]
fn catalogue_lists_the_five_templates_with_the_papers_label_counts() {
    let cat = garment::catalogue();
    let got: Vec<(&str, usize, usize)> = cat
        .iter()
        .map(|t| (t.name, t.labels, t.openings.len()))
        .collect();
    assert_eq!(
        got,
        vec![
            ("sweater", 50, 4),
            ("jeans", 40, 3),
            ("shorts", 25, 3),
            ("tshirt", 30, 4),
            ("towel", 12, 1)
        ]
    );
    for t in &cat {
        assert_eq!(Category::from_name(t.name), Some(t.category));
        assert_eq!(t.sizes, [Size::XS, Size::S, Size::M, Size::L, Size::XL]);
    }
}

#[test]
fn every_template_is_a_valid_closed_garment_with_its_openings_at_several_resolutions() {
    for t in garment::catalogue() {
        for (size, h) in [
            (Size::M, 0.015),
            (Size::S, 0.01),
            (Size::L, 0.025),
            (Size::M, 0.008),
        ] {
            let g = build(t.name, size, h);
            topology::validate(&g.vertices, &g.faces).unwrap();
            let k = t.openings.len() as i64;
            assert_eq!(
                g.boundary_loops().len() as i64,
                k,
                "{} {size:?} h={h}",
                t.name
            );
            // Sphere with k holes (the towel: a disk, k = 1).
            assert_eq!(g.euler_characteristic(), 2 - k, "{} {size:?} h={h}", t.name);
            assert_eq!(g.labels.len(), t.labels);
            let (mean, max) = g.edge_lengths();
            assert!(
                (mean / h as f64 - 1.0).abs() < 0.1,
                "{}: mean edge {mean} vs target {h}",
                t.name
            );
            assert!(max < 1.8 * h as f64, "{}: longest edge {max}", t.name);
        }
    }
}

#[test]
fn triangles_are_counter_clockwise_seen_from_outside() {
    // Laid flat, outside is +z for the front layer and −z for the back layer.
    for t in garment::catalogue() {
        let g = build(t.name, Size::M, 0.015);
        let mut checked = 0;
        for f in &g.faces {
            let p = f.map(|i| g.vertices[i as usize].map(|c| c as f64));
            let nz = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
            let z = p[0][2] + p[1][2] + p[2][2];
            if t.category == Category::Towel {
                assert!(nz > 0.0);
                checked += 1;
            } else if z.abs() > 1e-6 {
                assert_eq!(nz > 0.0, z > 0.0, "{}: face {f:?}", t.name);
                checked += 1;
            }
        }
        assert!(checked > g.faces.len() * 9 / 10);
    }
}

#[test]
fn default_sweater_has_about_five_thousand_vertices() {
    let g = build("sweater", Size::M, 0.015);
    assert!(
        (4000..6000).contains(&g.vertices.len()),
        "{}",
        g.vertices.len()
    );
    assert_eq!(
        g.material,
        cloth_sim::material::preset_for(Category::Sweater)
    );
}

#[test]
fn openings_have_the_patterns_perimeters() {
    // Sweater M: hem = front + back hem = 2 × 54 cm; each cuff = 2 × 10 cm.
    let g = build("sweater", Size::M, 0.015);
    let mut lens: Vec<f64> = g
        .boundary_loops()
        .iter()
        .map(|l| loop_length(&g, l))
        .collect();
    lens.sort_by(f64::total_cmp);
    assert!(
        (lens[0] - 0.20).abs() < 1e-3 && (lens[1] - 0.20).abs() < 1e-3,
        "cuffs {lens:?}"
    );
    let hem = g
        .boundary_loops()
        .into_iter()
        .find(|l| l.iter().all(|&v| g.vertices[v as usize][1].abs() < 1e-6))
        .expect("a loop along the hem (y = 0)");
    assert!(
        (loop_length(&g, &hem) - 1.08).abs() < 2e-3,
        "hem {}",
        loop_length(&g, &hem)
    );
    // Neck: between the two straight openings' lengths and a plausible crew neck (40–60 cm).
    assert!(lens[2] > 0.40 && lens[3] < 1.2, "{lens:?}");

    // Jeans M: waist = front 2 × 20 cm + back 2 × √(20² + 3²) cm; leg openings 2 × 19 cm.
    let g = build("jeans", Size::M, 0.015);
    let mut lens: Vec<f64> = g
        .boundary_loops()
        .iter()
        .map(|l| loop_length(&g, l))
        .collect();
    lens.sort_by(f64::total_cmp);
    let waist = 0.40 + 2.0 * (0.20f64.powi(2) + 0.03f64.powi(2)).sqrt();
    assert!(
        (lens[0] - 0.38).abs() < 1e-3 && (lens[1] - 0.38).abs() < 1e-3,
        "{lens:?}"
    );
    assert!(
        (lens[2] - waist).abs() < 2e-3,
        "waist {} vs {waist}",
        lens[2]
    );

    // Towel M: one rim of 2 × (50 + 90) cm.
    let g = build("towel", Size::M, 0.015);
    let l = g.boundary_loops();
    assert!((loop_length(&g, &l[0]) - 2.8).abs() < 1e-9 * 2.8 + 1e-5);
}

#[test]
fn surface_area_equals_the_panels_area() {
    // Jeans M from the published corner points (straight edges): two front and two back legs.
    let front = [
        [0.0, 1.04],
        [0.0, 0.77],
        [0.065, 0.0],
        [0.255, 0.0],
        [0.25, 0.84],
        [0.20, 1.04],
    ];
    let mut back = front;
    back[0][1] = 1.07;
    let expected = 2.0 * (shoelace(&front) + shoelace(&back));
    let g = build("jeans", Size::M, 0.015);
    // The seam rows tilt by gap/2 over one edge: ≤ 0.5 % more area.
    let r = g.surface_area() / expected;
    assert!((1.0..1.005).contains(&r), "area ratio {r}");
    // Every template: the panels' shoelace areas (curves included) at two sizes.
    for t in garment::catalogue() {
        for size in [Size::S, Size::L] {
            let (p, _) = templates::pattern(t.category, size);
            let expected: f64 = p.panels.iter().map(|q| q.area()).sum();
            let g = build(t.name, size, 0.012);
            let r = g.surface_area() / expected;
            assert!(
                (0.998..1.006).contains(&r),
                "{} {size:?}: area ratio {r}",
                t.name
            );
        }
    }
    assert!((build("towel", Size::M, 0.015).surface_area() - 0.45).abs() < 1e-6);
}

#[test]
fn max_label_distance_matches_fig7_within_ten_percent() {
    for (name, paper) in [("sweater", 70.0), ("jeans", 65.0), ("shorts", 51.0)] {
        let d = build(name, Size::M, 0.015).max_label_distance_cm();
        assert!(
            (d / paper - 1.0).abs() <= 0.10,
            "{name}: {d:.1} cm vs paper {paper} cm"
        );
    }
    // Sizes grade it: S < M < L.
    for name in ["sweater", "jeans", "shorts", "tshirt", "towel"] {
        let d: Vec<f64> = Size::ALL
            .iter()
            .map(|&s| build(name, s, 0.015).max_label_distance_cm())
            .collect();
        assert!(d[0] < d[1] && d[1] < d[2], "{name}: {d:?}");
        assert!(d[2] / d[0] < 1.2, "{name}: {d:?}");
    }
}

#[test]
fn labels_lie_in_the_symmetry_region_of_interest_and_are_distinct() {
    for t in garment::catalogue() {
        let g = build(t.name, Size::M, 0.015);
        let mut seen = std::collections::HashSet::new();
        for (i, l) in g.labels.iter().enumerate() {
            assert_eq!(l.id as usize, i + 1);
            assert!(
                seen.insert(l.vertex),
                "{}: label {} shares a vertex",
                t.name,
                l.id
            );
            let p = g.vertices[l.vertex as usize];
            assert!(p[0] >= 0.0, "{}: label {} at x = {}", t.name, l.id, p[0]);
            if t.category == Category::Towel {
                assert!(p[1] >= 0.0, "towel label {} at y = {}", l.id, p[1]);
            } else {
                // Front layer or a seam between the layers, never the back layer.
                assert!(p[2] >= 0.0, "{}: label {} at z = {}", t.name, l.id, p[2]);
            }
            assert_eq!(g.label(l.id).unwrap(), l);
        }
        assert_eq!(
            g.vertex_labels().iter().filter(|&&v| v > 0).count(),
            g.labels.len()
        );
    }
}

#[test]
fn garments_are_left_right_symmetric_so_one_side_of_labels_suffices() {
    for t in garment::catalogue() {
        let g = build(t.name, Size::M, 0.015);
        // Grid of 10 µm cells; a mirror image may fall in a neighbouring cell.
        let key = |p: [f32; 3]| p.map(|c| (c as f64 * 1e5).round() as i64);
        let set: std::collections::HashSet<[i64; 3]> = g.vertices.iter().map(|&p| key(p)).collect();
        let has = |p: [f32; 3]| {
            let k = key(p);
            (-1..=1).any(|a| {
                (-1..=1).any(|b| (-1..=1).any(|c| set.contains(&[k[0] + a, k[1] + b, k[2] + c])))
            })
        };
        let missing = g
            .vertices
            .iter()
            .filter(|&&p| !has([-p[0], p[1], p[2]]))
            .count();
        assert_eq!(
            missing, 0,
            "{}: {missing} vertices without a mirror image",
            t.name
        );
    }
}

#[test]
fn labels_stay_at_their_panel_points_when_the_resolution_changes() {
    for t in garment::catalogue() {
        let (h1, h2) = (0.015f32, 0.009f32);
        let (a, b) = (build(t.name, Size::M, h1), build(t.name, Size::M, h2));
        for (la, lb) in a.labels.iter().zip(&b.labels) {
            assert_eq!(la.panel, lb.panel, "{} label {}", t.name, la.id);
            let (_, at) = la.panel.clone().expect("templates record the panel point");
            for (g, l, h) in [(&a, la, h1), (&b, lb, h2)] {
                let p = g.vertices[l.vertex as usize];
                let d = ((p[0] as f64 - at[0]).powi(2) + (p[1] as f64 - at[1]).powi(2)).sqrt();
                // The nearest vertex of a mesh with edges ≈ h is within about one edge.
                assert!(
                    d <= h as f64,
                    "{} label {}: {d:.4} m from its panel point (h = {h})",
                    t.name,
                    l.id
                );
            }
        }
        // So the geometry tables agree to within the two snapping distances.
        let n = a.labels.len();
        for i in 0..n * n {
            let diff = (a.geometry.euclidean_cm[i] - b.geometry.euclidean_cm[i]).abs();
            assert!(
                diff <= 100.0 * (h1 + h2) as f64,
                "{}: entry {i} differs by {diff} cm",
                t.name
            );
        }
    }
}

#[test]
fn sizes_grade_the_label_sites_linearly() {
    let m = build("sweater", Size::M, 0.015);
    let l = build("sweater", Size::L, 0.015);
    let (sx, sy) = templates::grading(Size::L);
    for (a, b) in m.labels.iter().zip(&l.labels) {
        let (pa, pb) = (a.panel.clone().unwrap(), b.panel.clone().unwrap());
        assert_eq!(pa.0, pb.0);
        assert!((pa.1[0] * sx - pb.1[0]).abs() < 1e-12 && (pa.1[1] * sy - pb.1[1]).abs() < 1e-12);
    }
}

#[test]
fn geometry_table_is_consistent_and_geodesics_respect_the_triangle_inequality() {
    for t in garment::catalogue() {
        let g = build(t.name, Size::M, 0.015);
        let gt = &g.geometry;
        let n = g.labels.len();
        assert_eq!(
            (gt.flat.len(), gt.euclidean_cm.len(), gt.geodesic_cm.len()),
            (n, n * n, n * n)
        );
        for i in 0..n {
            let p = g.vertices[g.labels[i].vertex as usize];
            assert_eq!(gt.flat[i], p.map(|c| c as f64));
            assert_eq!(gt.euclidean_cm[i * n + i], 0.0);
            assert_eq!(gt.geodesic_cm[i * n + i], 0.0);
            for j in 0..n {
                let e = gt.euclidean_cm[i * n + j];
                let q = gt.flat[j];
                let d = 100.0
                    * ((gt.flat[i][0] - q[0]).powi(2)
                        + (gt.flat[i][1] - q[1]).powi(2)
                        + (gt.flat[i][2] - q[2]).powi(2))
                    .sqrt();
                assert!((e - d).abs() < 1e-9);
                assert_eq!(e, gt.euclidean_cm[j * n + i]);
                assert_eq!(gt.geodesic_cm[i * n + j], gt.geodesic_cm[j * n + i]);
                // A path along the surface is never shorter than the straight line.
                assert!(gt.geodesic_cm[i * n + j] >= e - 1e-9, "{}: {i}-{j}", t.name);
            }
        }
        assert_eq!(
            g.max_label_distance_cm(),
            gt.euclidean_cm.iter().copied().fold(0.0, f64::max)
        );
    }
}

#[test]
fn geodesics_on_flat_regions_are_within_the_documented_graph_bound() {
    // On a flat region the true geodesic is the straight line; the graph metric may exceed it
    // by 1/cos 15° − 1 ≈ 3.5 % plus about one edge length.
    let h = 0.015;
    let g = build("towel", Size::M, h as f32);
    let n = g.labels.len();
    for i in 0..n * n {
        let (e, d) = (g.geometry.euclidean_cm[i], g.geometry.geodesic_cm[i]);
        assert!(d.is_finite());
        assert!(
            d <= 1.036 * e + 100.0 * h,
            "towel entry {i}: geodesic {d} vs straight {e}"
        );
    }
    // Sweater: label pairs whose straight segment stays inside the front panel.
    let g = build("sweater", Size::M, h as f32);
    let (p, _) = templates::pattern(Category::Sweater, Size::M);
    let front = p
        .panels
        .iter()
        .find(|q| q.name == "front")
        .unwrap()
        .outline();
    let on_front: Vec<usize> = (0..g.labels.len())
        .filter(|&i| g.labels[i].panel.as_ref().unwrap().0 == "front")
        .collect();
    let n = g.labels.len();
    let mut checked = 0;
    for &i in &on_front {
        for &j in &on_front {
            let (a, b) = (g.geometry.flat[i], g.geometry.flat[j]);
            let inside = (1..20).all(|k| {
                let t = k as f64 / 20.0;
                panel::inside(&front, [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])])
            });
            if inside && i != j {
                let (e, d) = (
                    g.geometry.euclidean_cm[i * n + j],
                    g.geometry.geodesic_cm[i * n + j],
                );
                assert!(
                    d <= 1.036 * e + 100.0 * h,
                    "sweater {i}-{j}: geodesic {d} vs straight {e}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 200, "{checked}");
}

#[test]
fn templates_are_deterministic() {
    let (a, b) = (
        build("jeans", Size::L, 0.012),
        build("jeans", Size::L, 0.012),
    );
    assert_eq!(a, b);
    let bits = |g: &Garment| {
        g.vertices
            .iter()
            .flat_map(|v| v.map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
}

#[test]
fn bad_requests_give_typed_errors() {
    match garment::template("dress", Size::M, 0.015) {
        Err(Error::UnknownGarment { name, known }) => {
            assert_eq!(name, "dress");
            assert!(
                known.contains("sweater") && known.contains("towel"),
                "{known}"
            );
        }
        other => panic!("{other:?}"),
    }
    for h in [0.0, -0.01, f32::NAN, 1.0] {
        match garment::template("sweater", Size::M, h) {
            Err(e @ Error::InvalidParameter { .. }) if invalid_field(&e) == "edge_length" => {
                assert!(e.to_string().contains("edge_length"))
            }
            other => panic!("h = {h}: {other:?}"),
        }
    }
    let bad_gap = TemplateConfig {
        layer_gap: 0.03,
        ..TemplateConfig::default()
    };
    assert!(matches!(
        garment::build("towel", &bad_gap),
        Err(Error::InvalidParameter { field, .. }) if field == "layer_gap"
    ));
    let g = build("shorts", Size::M, 0.015);
    for id in [0, 26, 1000] {
        match g.label(id) {
            Err(e @ Error::LabelOutOfRange { .. }) => {
                let s = e.to_string();
                assert!(s.contains(&id.to_string()) && s.contains("1..=25"), "{s}");
            }
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(g.label(25).unwrap().id, 25);
}

#[test]
fn layer_gap_sets_the_rest_state_z_offsets() {
    let cfg = TemplateConfig {
        layer_gap: 0.008,
        ..TemplateConfig::default()
    };
    let g = garment::build("sweater", &cfg).unwrap();
    let mut zs: Vec<i32> = g
        .vertices
        .iter()
        .map(|v| (v[2] * 1e4).round() as i32)
        .collect();
    zs.sort();
    zs.dedup();
    assert_eq!(zs, vec![-40, 0, 40]);
}

#[test]
fn the_whole_allowed_resolution_range_gives_a_valid_garment_or_a_typed_error() {
    let cases = [
        (0.05f32, None),
        (0.035, None),
        (0.005, Some("shorts")),
        (0.004, Some("towel")),
    ];
    for (h, only) in cases {
        for t in garment::catalogue()
            .iter()
            .filter(|t| only.is_none_or(|o| o == t.name))
        {
            match garment::template(t.name, Size::M, h) {
                Ok(g) => {
                    topology::validate(&g.vertices, &g.faces).unwrap();
                    assert_eq!(
                        g.boundary_loops().len(),
                        t.openings.len(),
                        "{} h={h}",
                        t.name
                    );
                    assert_eq!(g.labels.len(), t.labels);
                }
                // Too coarse for the labels: two of them would share a vertex.
                Err(e @ Error::InvalidParameter { .. }) if invalid_field(&e) == "edge_length" => {
                    assert!(
                        h > 0.02 && e.to_string().contains("too coarse"),
                        "{} h={h}: {e}",
                        t.name
                    )
                }
                Err(e) => panic!("{} h={h}: {e}", t.name),
            }
        }
    }
}

#[test]
fn pattern_corners_are_not_sharp_so_the_boundary_is_delaunay() {
    // triangulate.rs relies on corners ≥ 70° (no boundary point encroaches on a neighbouring
    // boundary segment's diametral disk).
    for t in garment::catalogue() {
        for size in Size::ALL {
            let (p, _) = templates::pattern(t.category, size);
            for q in &p.panels {
                let n = q.edges.len();
                for i in 0..n {
                    let (e, f) = (&q.edges[i].path, &q.edges[(i + 1) % n].path);
                    let c = *e.last().unwrap();
                    let (a, b) = (e[e.len() - 2], f[1]);
                    let u = [a[0] - c[0], a[1] - c[1]];
                    let w = [b[0] - c[0], b[1] - c[1]];
                    let cos =
                        (u[0] * w[0] + u[1] * w[1]) / ((u[0].hypot(u[1])) * (w[0].hypot(w[1])));
                    let angle = cos.clamp(-1.0, 1.0).acos().to_degrees();
                    assert!(
                        angle >= 70.0,
                        "{} {size:?} {}: corner {angle:.1}° after edge {}",
                        t.name,
                        q.name,
                        q.edges[i].name
                    );
                }
            }
        }
    }
}

/// Garments of other proportions (`Proportions`, ±12 % per factor, every corner of the box)
/// mesh into valid garments with every label, and a wider body moves the labels outwards by
/// the factor (to within a mesh edge: labels sit on the nearest vertex).
#[test]
fn every_proportion_within_twelve_percent_meshes_with_its_labels() {
    use cloth_sim::garment::templates::Proportions;
    for name in ["sweater", "jeans", "shorts"] {
        let m = garment::build(
            name,
            &TemplateConfig {
                edge_length: 0.03,
                ..TemplateConfig::default()
            },
        )
        .unwrap();
        for i in 0..81usize {
            let f = |k: usize| 1.0 + 0.12 * (((i / 3usize.pow(k as u32)) % 3) as f64 - 1.0);
            let proportions = Proportions {
                width: f(0),
                length: f(1),
                limb_length: f(2),
                limb_width: f(3),
                ..Proportions::default()
            };
            let cfg = TemplateConfig {
                edge_length: 0.03,
                proportions,
                ..TemplateConfig::default()
            };
            let g = garment::build(name, &cfg)
                .unwrap_or_else(|e| panic!("{name} {proportions:?}: {e}"));
            assert_eq!(g.labels.len(), m.labels.len());
        }
        let wide = garment::build(
            name,
            &TemplateConfig {
                edge_length: 0.03,
                proportions: Proportions {
                    width: 1.12,
                    ..Proportions::default()
                },
                ..TemplateConfig::default()
            },
        )
        .unwrap();
        if name != "sweater" {
            // The body's width moves trouser labels outwards, at most by the factor (the leg
            // openings keep their width: `limb_width`), and those at the waist by the factor.
            let top = m
                .geometry
                .flat
                .iter()
                .map(|a| a[1])
                .fold(f64::MIN, f64::max);
            for (a, b) in m.geometry.flat.iter().zip(&wide.geometry.flat) {
                let (lo, hi) = (a[0].abs(), 1.12 * a[0].abs());
                assert!(
                    (lo - 0.03..=hi + 0.03).contains(&b[0].abs()),
                    "{name}: {a:?} → {b:?}"
                );
                if a[1] > top - 0.03 {
                    assert!((b[0] - 1.12 * a[0]).abs() <= 0.03, "{name}: {a:?} → {b:?}");
                }
                assert!((b[1] - a[1]).abs() <= 0.03, "{name}: {a:?} → {b:?}");
            }
        }
    }
}

/// The field an [`Error::InvalidParameter`] names ("" for another error).
fn invalid_field(e: &Error) -> &str {
    match e {
        Error::InvalidParameter { field, .. } => field,
        _ => "",
    }
}

/// Every label's vertex lies on the panel its site was defined on (the flat layout is the
/// panels' own coordinates, each layer at its own z) — the only one, or one of those its seam
/// (or the corner where seams meet) joins.
#[test]
fn panel_at_finds_each_labels_own_panel() {
    for name in ["sweater", "jeans", "shorts", "tshirt", "towel"] {
        let g = cloth_sim::garment::template(name, cloth_sim::Size::M, 0.02).unwrap();
        let cfg = cloth_sim::garment::TemplateConfig {
            edge_length: 0.02,
            ..Default::default()
        };
        for l in &g.labels {
            let p = g.vertices[l.vertex as usize].map(|c| c as f64);
            let found = cloth_sim::garment::panels_at(g.category, &cfg, p, 0.03);
            let (want, _) = l.panel.clone().unwrap();
            assert!(found.contains(&want), "{name} label {}: {found:?}", l.id);
        }
        let far = cloth_sim::garment::panel_at(g.category, &cfg, [5.0, 5.0, 0.0], 0.03);
        assert_eq!(far, None);
    }
}

/// Every garment of every family — the two corners of its cube, each parameter alone at
/// either end, and 24 further corners drawn by a fixed rule — meshes into a valid garment
/// with every label on the panel its site names; at the grade's end the body is graded by
/// the size steps (the flat width of the largest garment over the template's, to within two
/// mesh edges).
#[test]
fn every_garment_of_every_family_meshes_with_its_labels_on_their_panels() {
    use cloth_sim::garment::family;
    for c in Category::ALL {
        let d = family::parameters(c).len();
        let mut corners: Vec<Vec<f64>> = vec![vec![1.0; d], vec![-1.0; d]];
        for k in 0..d {
            for s in [-1.0, 1.0] {
                let mut u = vec![0.0; d];
                u[k] = s;
                corners.push(u);
            }
        }
        for i in 0..24u64 {
            // A fixed scramble of the corner bits (no RNG: the same corners on every run).
            let bits = (i + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 17;
            corners.push(
                (0..d)
                    .map(|k| if bits >> k & 1 == 1 { 1.0 } else { -1.0 })
                    .collect(),
            );
        }
        let template = garment::template(c.name(), Size::M, 0.03).unwrap();
        for u in &corners {
            let proportions = family::proportions(c, u).unwrap();
            let cfg = TemplateConfig {
                edge_length: 0.03,
                proportions,
                ..TemplateConfig::default()
            };
            let g =
                garment::build(c.name(), &cfg).unwrap_or_else(|e| panic!("{c:?} at {u:?}: {e}"));
            assert_eq!(g.labels.len(), template.labels.len());
            for l in &g.labels {
                let p = g.vertices[l.vertex as usize].map(|x| x as f64);
                let (want, _) = l.panel.clone().unwrap();
                let found = garment::panels_at(c, &cfg, p, 0.045);
                assert!(
                    found.contains(&want),
                    "{c:?} at {u:?}: label {} on {found:?}",
                    l.id
                );
            }
        }
        if c != Category::Towel {
            let mut u = vec![0.0; d];
            u[0] = 1.0; // the grade
            let big = garment::build(
                c.name(),
                &TemplateConfig {
                    edge_length: 0.03,
                    proportions: family::proportions(c, &u).unwrap(),
                    ..TemplateConfig::default()
                },
            )
            .unwrap();
            let width = |g: &Garment| {
                let xs = g.vertices.iter().map(|v| v[0] as f64);
                xs.clone().fold(f64::MIN, f64::max) - xs.fold(f64::MAX, f64::min)
            };
            let want = width(&template) * (1.0 + templates::WIDTH_STEP * 2.5);
            assert!(
                (width(&big) - want).abs() <= 0.06,
                "{c:?}: {} vs {want}",
                width(&big)
            );
        }
    }
}

/// XS and XL grade like the other sizes: two steps either side of M.
#[test]
fn xs_and_xl_are_two_size_steps_from_m() {
    let (w, l) = templates::grading(Size::XL);
    assert!((w - (1.0 + 2.0 * templates::WIDTH_STEP)).abs() < 1e-12);
    assert!((l - (1.0 + 2.0 * templates::LENGTH_STEP)).abs() < 1e-12);
    let (w, l) = templates::grading(Size::XS);
    assert!((w - (1.0 - 2.0 * templates::WIDTH_STEP)).abs() < 1e-12);
    assert!((l - (1.0 - 2.0 * templates::LENGTH_STEP)).abs() < 1e-12);
    assert_eq!(Size::M.nearest(1.6), Size::XL);
    assert_eq!(Size::M.nearest(-0.4), Size::M);
    assert_eq!(Size::S.nearest(-2.4), Size::XS);
    for s in Size::ALL {
        assert_eq!(Size::from_name(s.name()), Some(s));
        build("jeans", s, 0.04);
    }
}
