//! Stitching: meshes every panel of a [`Pattern`] and welds the panels along their seams
//! into one garment mesh laid flat.
//!
//! Every panel edge is sampled at ⌈length / h⌉ equal segments; a seam's two edges have the same
//! length and therefore the same samples, which are welded pairwise (union–find over panel
//! vertices, so the corners where four panels meet — armpits, crotch — become one vertex).
//! Rest state: front-layer vertices at z = +gap/2, back-layer vertices at z = −gap/2, and
//! vertices on a seam between the layers (side seams, shoulders, sleeve folds, in- and
//! outseams) at z = 0 — the mean of their panels' offsets. Back-layer triangles are reversed
//! so that every normal points out of the garment.

use super::panel::{Layer, Pattern, boundary_distance, inside, path_length, resample};
use super::triangulate::mesh_polygon;
use crate::error::{Error, Result};
use rayon::prelude::*;

/// The stitched rest mesh and where each vertex came from.
#[derive(Clone, Debug)]
pub struct Stitched {
    pub vertices: Vec<[f32; 3]>,
    pub faces: Vec<[u32; 3]>,
    /// Flat-layout (panel) coordinates of every vertex, metres.
    pub planar: Vec<[f64; 2]>,
    /// Bit p set when the vertex belongs to panel p.
    pub panels: Vec<u64>,
}

fn pattern_bug(msg: String) -> Error {
    Error::Mesh(format!("garment pattern: {msg}"))
}

fn find(p: &mut [usize], mut x: usize) -> usize {
    while p[x] != x {
        p[x] = p[p[x]];
        x = p[x];
    }
    x
}

/// Meshes and stitches `pattern` at edge length `h` (m) with the layers `gap` (m) apart.
///
/// Phases: check the pattern, count every edge's segments (a seam's two edges share theirs),
/// mesh the panels, weld the seams' samples (union–find), then number the welded classes
/// and place each at its members' mean.
pub fn stitch(pattern: &Pattern, h: f64, gap: f64) -> Result<Stitched> {
    assert!(pattern.panels.len() <= 64, "at most 64 panels");
    check_pattern(pattern)?;
    let (counts, seams) = segment_counts(pattern, h)?;
    let meshed = mesh_panels(pattern, &counts, h)?;
    let mut parent = weld_seams(pattern, &meshed, &seams)?;
    let (index, members) = welded_classes(&mut parent);
    let (vertices, planar, panels) = place_vertices(pattern, &meshed, &members, gap);
    let faces = meshed
        .faces
        .iter()
        .map(|t| t.map(|i| index[i] as u32))
        .collect();
    Ok(Stitched {
        vertices,
        faces,
        planar,
        panels,
    })
}

/// A panel edge: (panel index, edge index).
type EdgeRef = (usize, usize);

/// A seam: the two panel edges it joins.
type Seam = (EdgeRef, EdgeRef);

/// Pattern consistency (a template bug if it fails): every panel counter-clockwise and
/// closed, each edge ending where the next starts.
fn check_pattern(pattern: &Pattern) -> Result<()> {
    for p in &pattern.panels {
        if p.area() <= 0.0 {
            return Err(pattern_bug(format!(
                "panel {} is not counter-clockwise",
                p.name
            )));
        }
        for (i, e) in p.edges.iter().enumerate() {
            let next = &p.edges[(i + 1) % p.edges.len()];
            if super::panel::dist2(*e.path.last().unwrap(), next.path[0]) > 1e-12 {
                return Err(pattern_bug(format!(
                    "panel {}: edge {} does not end where {} starts",
                    p.name, e.name, next.name
                )));
            }
        }
    }
    Ok(())
}

/// Segment count of every edge, ⌈length / h⌉; a seam's two edges (which must be equally
/// long, and each in one seam only) take the larger of their counts, so that their samples
/// pair up. Returns the counts per panel and edge, and the seams as edge pairs.
fn segment_counts(pattern: &Pattern, h: f64) -> Result<(Vec<Vec<usize>>, Vec<Seam>)> {
    let panel_index = |name: &str| pattern.panels.iter().position(|p| p.name == name);
    let mut counts: Vec<Vec<usize>> = pattern
        .panels
        .iter()
        .map(|p| {
            p.edges
                .iter()
                .map(|e| ((path_length(&e.path) / h - 1e-9).ceil() as usize).max(1))
                .collect()
        })
        .collect();
    let mut sewn: Vec<Vec<bool>> = pattern
        .panels
        .iter()
        .map(|p| vec![false; p.edges.len()])
        .collect();
    let mut seam_refs = Vec::new();
    for s in &pattern.seams {
        let mut side = |(pn, en): &(String, &'static str)| -> Result<(usize, usize)> {
            let pi = panel_index(pn)
                .ok_or_else(|| pattern_bug(format!("seam names unknown panel {pn}")))?;
            let ei = pattern.panels[pi]
                .edge_index(en)
                .ok_or_else(|| pattern_bug(format!("seam names unknown edge {pn}.{en}")))?;
            if std::mem::replace(&mut sewn[pi][ei], true) {
                return Err(pattern_bug(format!("edge {pn}.{en} is in two seams")));
            }
            Ok((pi, ei))
        };
        let a = side(&s.a)?;
        let b = side(&s.b)?;
        let (pa, pb) = (
            &pattern.panels[a.0].edges[a.1].path,
            &pattern.panels[b.0].edges[b.1].path,
        );
        let (la, lb) = (path_length(pa), path_length(pb));
        if (la - lb).abs() > 1e-9 * la.max(1.0) {
            return Err(pattern_bug(format!(
                "seam {:?}–{:?}: lengths {la} and {lb} differ",
                s.a, s.b
            )));
        }
        let n = counts[a.0][a.1].max(counts[b.0][b.1]);
        counts[a.0][a.1] = n;
        counts[b.0][b.1] = n;
        seam_refs.push((a, b));
    }
    Ok((counts, seam_refs))
}

/// Every panel meshed, in one index space (panel after panel) before welding.
struct Meshed {
    /// Panel coordinates of every panel vertex, metres.
    planar: Vec<[f64; 2]>,
    /// The panel each vertex belongs to.
    owner: Vec<usize>,
    /// Triangles, back-layer ones reversed so that every normal points out of the garment.
    faces: Vec<[usize; 3]>,
    /// Per panel and edge, the indices of the edge's samples, first to last.
    edge_samples: Vec<Vec<Vec<usize>>>,
}

/// Meshes every panel at edge length `h` with its edges resampled at `counts`, and gathers
/// the meshes in panel order.
fn mesh_panels(pattern: &Pattern, counts: &[Vec<usize>], h: f64) -> Result<Meshed> {
    let mut out = Meshed {
        planar: Vec::new(),
        owner: Vec::new(),
        faces: Vec::new(),
        edge_samples: Vec::new(),
    };
    // Panels mesh independently (in parallel; collected in panel order, so deterministic).
    let meshed: Vec<Result<_>> = pattern
        .panels
        .par_iter()
        .enumerate()
        .map(|(pi, p)| {
            let mut boundary = Vec::new();
            let mut starts = Vec::new();
            for (ei, e) in p.edges.iter().enumerate() {
                starts.push(boundary.len());
                let pts = resample(&e.path, counts[pi][ei]);
                boundary.extend_from_slice(&pts[..pts.len() - 1]);
            }
            let nb = boundary.len();
            let samples: Vec<Vec<usize>> = (0..p.edges.len())
                .map(|ei| {
                    (0..=counts[pi][ei])
                        .map(|k| (starts[ei] + k) % nb)
                        .collect()
                })
                .collect();
            let mesh = mesh_polygon(&boundary, h).map_err(|m| {
                Error::Mesh(format!(
                    "triangulating panel {} at edge length {h} m: {m}",
                    p.name
                ))
            })?;
            Ok((samples, mesh))
        })
        .collect();
    for (pi, (p, res)) in pattern.panels.iter().zip(meshed).enumerate() {
        let (samples, mesh) = res?;
        let off = out.planar.len();
        out.planar.extend_from_slice(&mesh.points);
        out.owner.extend(std::iter::repeat_n(pi, mesh.points.len()));
        for t in &mesh.triangles {
            let t = [t[0] + off, t[1] + off, t[2] + off];
            out.faces.push(if p.layer == Layer::Back {
                [t[0], t[2], t[1]]
            } else {
                t
            });
        }
        out.edge_samples.push(
            samples
                .into_iter()
                .map(|s| s.into_iter().map(|i| i + off).collect())
                .collect(),
        );
    }
    Ok(out)
}

/// Unites each seam's samples pairwise (the second edge run backwards when its first sample
/// is not the first edge's); the samples must coincide in the flat layout. Returns the
/// union–find forest, each class rooted at its smallest index.
fn weld_seams(pattern: &Pattern, m: &Meshed, seams: &[(EdgeRef, EdgeRef)]) -> Result<Vec<usize>> {
    let planar = &m.planar;
    let mut parent: Vec<usize> = (0..planar.len()).collect();
    for &((a_p, a_e), (b_p, b_e)) in seams {
        let (sa, sb) = (&m.edge_samples[a_p][a_e], &m.edge_samples[b_p][b_e]);
        let n = sa.len() - 1;
        let same = super::panel::dist2(planar[sa[0]], planar[sb[0]]) < 1e-9;
        for k in 0..=n {
            let (i, j) = (sa[k], if same { sb[k] } else { sb[n - k] });
            if super::panel::dist2(planar[i], planar[j]) > 1e-7 {
                return Err(pattern_bug(format!(
                    "seam {}.{} – {}.{}: the edges do not coincide ({:?} vs {:?})",
                    pattern.panels[a_p].name,
                    pattern.panels[a_p].edges[a_e].name,
                    pattern.panels[b_p].name,
                    pattern.panels[b_p].edges[b_e].name,
                    planar[i],
                    planar[j]
                )));
            }
            let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
            if ri != rj {
                parent[ri.max(rj)] = ri.min(rj);
            }
        }
    }
    Ok(parent)
}

/// Numbers the welded classes in order of their first member: the garment vertex of every
/// panel vertex, and each garment vertex's panel vertices.
fn welded_classes(parent: &mut [usize]) -> (Vec<usize>, Vec<Vec<usize>>) {
    let total = parent.len();
    let mut index = vec![usize::MAX; total];
    let mut members: Vec<Vec<usize>> = Vec::new();
    for i in 0..total {
        let r = find(parent, i);
        if index[r] == usize::MAX {
            index[r] = members.len();
            members.push(Vec::new());
        }
        index[i] = index[r];
        members[index[r]].push(i);
    }
    (index, members)
}

/// Each garment vertex at its members' mean in the flat layout, at z = gap/2 times the mean
/// of its panels' layer signs (the module header's rest state), with its panel bit mask.
/// Returns the rest positions, the flat-layout coordinates and the masks.
fn place_vertices(
    pattern: &Pattern,
    m: &Meshed,
    members: &[Vec<usize>],
    gap: f64,
) -> (Vec<[f32; 3]>, Vec<[f64; 2]>, Vec<u64>) {
    let (planar, owner) = (&m.planar, &m.owner);
    let mut vertices = Vec::with_capacity(members.len());
    let mut flat = Vec::with_capacity(members.len());
    let mut panels = Vec::with_capacity(members.len());
    for m in members {
        let k = m.len() as f64;
        // Snap rounding residue (arc-length resampling of a mirrored curve) onto the centre
        // line and the hem, so that x ≥ 0 exactly decides the region of interest.
        let snap = |c: f64| if c.abs() < 1e-12 { 0.0 } else { c };
        let x = snap(m.iter().map(|&i| planar[i][0]).sum::<f64>() / k);
        let y = snap(m.iter().map(|&i| planar[i][1]).sum::<f64>() / k);
        let mut mask = 0u64;
        for &i in m {
            mask |= 1 << owner[i];
        }
        let signs: Vec<f64> = (0..pattern.panels.len())
            .filter(|p| mask & (1 << p) != 0)
            .map(|p| pattern.panels[p].layer.z_sign())
            .collect();
        let z = 0.5 * gap * signs.iter().sum::<f64>() / signs.len() as f64;
        vertices.push([x as f32, y as f32, z as f32]);
        flat.push([x, y]);
        panels.push(mask);
    }
    (vertices, flat, panels)
}

/// Maps every label site of the pattern to the nearest vertex of its panel that lies in the
/// region of interest (`roi` half-planes n·p ≥ c in panel coordinates). Errors when a site
/// lies off its panel or two labels land on one vertex (the mesh is too coarse).
pub fn map_labels(
    pattern: &Pattern,
    st: &Stitched,
    roi: &[([f64; 2], f64)],
    h: f64,
) -> Result<Vec<u32>> {
    let mut out: Vec<u32> = Vec::with_capacity(pattern.labels.len());
    for (li, site) in pattern.labels.iter().enumerate() {
        let pi = pattern
            .panels
            .iter()
            .position(|p| p.name == site.panel)
            .ok_or_else(|| {
                pattern_bug(format!(
                    "label {} names unknown panel {}",
                    li + 1,
                    site.panel
                ))
            })?;
        let outline = pattern.panels[pi].outline();
        if !inside(&outline, site.at) && boundary_distance(&outline, site.at) > 1e-6 {
            return Err(pattern_bug(format!(
                "label {} at {:?} lies off panel {}",
                li + 1,
                site.at,
                site.panel
            )));
        }
        let in_roi = |q: [f64; 2]| {
            roi.iter()
                .all(|(n, c)| n[0] * q[0] + n[1] * q[1] >= c - 1e-9)
        };
        let best = (0..st.planar.len())
            .filter(|&v| st.panels[v] & (1 << pi) != 0 && in_roi(st.planar[v]))
            .min_by(|&a, &b| {
                let (da, db) = (
                    super::panel::dist2(st.planar[a], site.at),
                    super::panel::dist2(st.planar[b], site.at),
                );
                da.total_cmp(&db).then(a.cmp(&b))
            })
            .ok_or_else(|| {
                pattern_bug(format!(
                    "label {}: panel {} has no vertex in the region of interest",
                    li + 1,
                    site.panel
                ))
            })?;
        if let Some(prev) = out.iter().position(|&v| v == best as u32) {
            return Err(Error::invalid(
                "edge_length",
                h,
                format!(
                    "must be fine enough for the grasp point labels: too coarse, labels {} and {} map to the same vertex {best}",
                    prev + 1,
                    li + 1
                ),
            ));
        }
        out.push(best as u32);
    }
    Ok(out)
}
