//! A garment on disk: a Wavefront OBJ mesh plus a JSON labels file.
//!
//! The OBJ holds the rest mesh laid flat (`v x y z` in metres, unless the labels file says
//! otherwise; `f` with 1-based or negative indices, `v/vt/vn` forms accepted; polygons are
//! fan-triangulated; `vt`, `vn`, `g`, `o`, `s`, `usemtl`, `mtllib`, `l`, `p` are ignored).
//! The labels file (format `drape-garment-labels`, version 1):
//!
//! ```json
//! {
//!   "format": "drape-garment-labels", "version": 1,
//!   "name": "sweater", "category": "sweater", "size": "M", "units": "m",
//!   "material": "knit",
//!   "labels": {
//!     "1": { "vertex": 4711, "panel": "sleeve_right_front", "at": [0.62, 0.24] },
//!     "2": { "point": [0.10, 0.35, 0.0025] }
//!   }
//! }
//! ```
//!
//! `category` and `labels` are required; `name` defaults to the file's stem, `size` to M,
//! `units` (`m`, `cm` or `mm`) to metres, `material` (a preset name or a full
//! [`Material`] object) to the category's preset. Label ids must be 1..=n. A label is a
//! `vertex` index (0-based) or a surface `point`, which maps to its nearest vertex and must lie
//! within the mesh's longest edge of it. `panel`/`at` record the sewing-pattern point a
//! built-in template defined the label at. Loading validates everything and names the file,
//! line or field at fault; [`export`] writes the same two files, and loading them back gives
//! the same garment.

use super::{Category, Garment, GraspLabel, Size};
use crate::error::{Error, Result};
use crate::material::{Material, preset_for};
use serde::Serialize;
use serde::ser::SerializeMap;
use serde_json::Value;
use std::path::{Path, PathBuf};

pub const FORMAT: &str = "drape-garment-labels";
pub const VERSION: u64 = 1;

fn io_err(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Parses OBJ text (`path` only names the source in errors): [`crate::obj::parse`] in f32.
pub fn parse_obj(text: &str, path: &Path) -> Result<crate::obj::Mesh> {
    crate::obj::parse(text, path)
}

/// OBJ text of a garment's rest mesh (f32 coordinates written to round-trip exactly).
pub fn write_obj(g: &Garment) -> String {
    use std::io::Write;
    let mut s: Vec<u8> = Vec::with_capacity(g.vertices.len() * 40 + g.faces.len() * 24);
    // Writing into memory cannot fail.
    let _ = writeln!(
        s,
        "# drape garment {:?}: {} size {}, rest state laid flat",
        g.name,
        g.category.name(),
        g.size.name()
    );
    let _ = writeln!(
        s,
        "# metres, {} vertices, {} faces; labels in the .labels.json file",
        g.vertices.len(),
        g.faces.len()
    );
    let _ = crate::obj::write(&mut s, &g.vertices, &g.faces);
    String::from_utf8(s).expect("OBJ text is UTF-8")
}

struct Labels<'a>(&'a [GraspLabel]);

#[derive(Serialize)]
struct LabelOut<'a> {
    vertex: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    panel: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    at: Option<[f64; 2]>,
}

impl Serialize for Labels<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for l in self.0 {
            let out = LabelOut {
                vertex: l.vertex,
                panel: l.panel.as_ref().map(|p| p.0.as_str()),
                at: l.panel.as_ref().map(|p| p.1),
            };
            m.serialize_entry(&l.id.to_string(), &out)?;
        }
        m.end()
    }
}

#[derive(Serialize)]
struct LabelsFile<'a> {
    format: &'static str,
    version: u64,
    name: &'a str,
    category: Category,
    size: Size,
    units: &'static str,
    material: &'a Material,
    labels: Labels<'a>,
}

/// The labels file's JSON text.
pub fn labels_json(g: &Garment) -> String {
    let f = LabelsFile {
        format: FORMAT,
        version: VERSION,
        name: &g.name,
        category: g.category,
        size: g.size,
        units: "m",
        material: &g.material,
        labels: Labels(&g.labels),
    };
    serde_json::to_string_pretty(&f).expect("labels serialise") + "\n"
}

/// Writes `DIR/NAME.obj` and `DIR/NAME.labels.json` (NAME = the garment's name with anything
/// but letters, digits, `-` and `_` replaced by `_`), creating DIR if needed.
pub fn export(g: &Garment, dir: &Path) -> Result<(PathBuf, PathBuf)> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let stem: String = g
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let stem = if stem.is_empty() {
        "garment".to_string()
    } else {
        stem
    };
    let obj = dir.join(format!("{stem}.obj"));
    let labels = dir.join(format!("{stem}.labels.json"));
    envelope::write_atomic(&obj, write_obj(g).as_bytes()).map_err(|e| io_err(&obj, e))?;
    envelope::write_atomic(&labels, labels_json(g).as_bytes()).map_err(|e| io_err(&labels, e))?;
    Ok((obj, labels))
}

/// Exports every built-in template (at `config`'s size and resolution) into `dir`: what
/// `drape garments --export DIR` writes. Returns the (OBJ, labels) paths in catalogue order.
pub fn export_catalogue(
    dir: &Path,
    config: &super::TemplateConfig,
) -> Result<Vec<(PathBuf, PathBuf)>> {
    super::catalogue()
        .iter()
        .map(|t| export(&super::build(t.name, config)?, dir))
        .collect()
}

/// Loads and validates a garment from an OBJ mesh and its labels file.
pub fn load(obj: &Path, labels: &Path) -> Result<Garment> {
    let text = std::fs::read_to_string(obj).map_err(|e| io_err(obj, e))?;
    let (mut vertices, faces) = parse_obj(&text, obj)?;
    let json = std::fs::read_to_string(labels).map_err(|e| io_err(labels, e))?;
    let spec = parse_labels(&json, labels)?;
    if spec.scale != 1.0 {
        for v in &mut vertices {
            *v = v.map(|c| (c as f64 * spec.scale) as f32);
        }
    }
    // Mesh first (its errors name the OBJ), then labels against it.
    super::topology::validate(&vertices, &faces)
        .map_err(|e| Error::Mesh(format!("{}: {}", obj.display(), strip_mesh(e))))?;
    let longest = longest_edge(&vertices, &faces);
    let lerr = |field: String, message: String| Error::Labels {
        path: labels.to_path_buf(),
        field,
        message,
    };
    let mut out = Vec::with_capacity(spec.labels.len());
    for (id, target, panel) in spec.labels {
        let vertex = match target {
            Target::Vertex(v) => {
                if v as usize >= vertices.len() {
                    return Err(lerr(
                        format!("labels.{id}.vertex"),
                        format!(
                            "vertex {v} does not exist (the mesh has {} vertices, 0-based)",
                            vertices.len()
                        ),
                    ));
                }
                v
            }
            Target::Point(p) => {
                let (best, d) = nearest_vertex(&vertices, p);
                if d > longest {
                    return Err(lerr(
                        format!("labels.{id}.point"),
                        format!(
                            "{p:?} is {d:.4} m from the nearest vertex, farther than the longest edge ({longest:.4} m): not on the surface"
                        ),
                    ));
                }
                best
            }
        };
        if let Some(prev) = out.iter().find(|l: &&GraspLabel| l.vertex == vertex) {
            return Err(lerr(
                format!("labels.{id}"),
                format!(
                    "maps to vertex {vertex}, which label {} already holds",
                    prev.id
                ),
            ));
        }
        out.push(GraspLabel { id, vertex, panel });
    }
    let name = spec.name.unwrap_or_else(|| {
        let stem = labels
            .file_name()
            .and_then(|s| s.to_str())
            .unwrap_or("garment");
        stem.trim_end_matches(".json")
            .trim_end_matches(".labels")
            .to_string()
    });
    let material = spec.material.unwrap_or_else(|| preset_for(spec.category));
    Garment::new(
        name,
        spec.category,
        spec.size,
        vertices,
        faces,
        out,
        material,
    )
}

fn strip_mesh(e: Error) -> String {
    match e {
        Error::Mesh(m) => m,
        other => other.to_string(),
    }
}

fn longest_edge(v: &[[f32; 3]], faces: &[[u32; 3]]) -> f64 {
    let mut m = 0.0f64;
    for t in faces {
        for k in 0..3 {
            let (a, b) = (v[t[k] as usize], v[t[(k + 1) % 3] as usize]);
            m = m.max(
                (0..3)
                    .map(|i| ((a[i] - b[i]) as f64).powi(2))
                    .sum::<f64>()
                    .sqrt(),
            );
        }
    }
    m
}

fn nearest_vertex(v: &[[f32; 3]], p: [f64; 3]) -> (u32, f64) {
    let mut best = (0u32, f64::INFINITY);
    for (i, q) in v.iter().enumerate() {
        let d = (0..3)
            .map(|k| (q[k] as f64 - p[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        if d < best.1 {
            best = (i as u32, d);
        }
    }
    best
}

enum Target {
    Vertex(u32),
    Point([f64; 3]),
}

struct LabelsSpec {
    name: Option<String>,
    category: Category,
    size: Size,
    scale: f64,
    material: Option<Material>,
    labels: Vec<LabelSpec>,
}

/// One label of a labels file: id, where it is, and the panel point it came from.
type LabelSpec = (u32, Target, Option<(String, [f64; 2])>);

const TOP_FIELDS: [&str; 8] = [
    "format", "version", "name", "category", "size", "units", "material", "labels",
];

/// Parses and checks a labels file (everything but the mesh-dependent checks).
///
/// Phases, in the order their errors are reported: the top level (a JSON object of known
/// fields, this format and version), then each top-level field, then every label, then the
/// label ids (1..=n without gaps).
fn parse_labels(json: &str, path: &Path) -> Result<LabelsSpec> {
    let err = |field: &str, message: String| labels_err(path, field, message);
    let root: Value =
        serde_json::from_str(json).map_err(|e| err("(file)", format!("not valid JSON: {e}")))?;
    let obj = root
        .as_object()
        .ok_or_else(|| err("(file)", "the top level must be a JSON object".into()))?;
    check_top_level(obj, path)?;
    let name = match obj.get("name") {
        None => None,
        Some(Value::String(s)) if !s.is_empty() => Some(s.clone()),
        Some(v) => return Err(err("name", format!("{v} must be a non-empty string"))),
    };
    let category = parse_category(obj.get("category"), path)?;
    let size = match obj.get("size") {
        None => Size::M,
        Some(Value::String(s)) => Size::from_name(s)
            .ok_or_else(|| err("size", format!("unknown size {s:?} (XS, S, M, L or XL)")))?,
        Some(v) => return Err(err("size", format!("{v} must be \"S\", \"M\" or \"L\""))),
    };
    let scale = match obj.get("units").map(|u| u.as_str()) {
        None | Some(Some("m")) => 1.0,
        Some(Some("cm")) => 0.01,
        Some(Some("mm")) => 0.001,
        Some(_) => {
            return Err(err(
                "units",
                format!("{} must be \"m\", \"cm\" or \"mm\"", obj["units"]),
            ));
        }
    };
    let material = parse_material(obj.get("material"), path)?;
    let entries = match obj.get("labels") {
        Some(Value::Object(m)) => m,
        Some(v) => {
            return Err(err(
                "labels",
                format!("must be an object mapping label ids to labels, not {v}"),
            ));
        }
        None => return Err(err("labels", "missing".into())),
    };
    if entries.is_empty() {
        return Err(err("labels", "no grasp point labels".into()));
    }
    let mut labels = entries
        .iter()
        .map(|(key, v)| parse_label(key, v, scale, path))
        .collect::<Result<Vec<_>>>()?;
    labels.sort_by_key(|l| l.0);
    check_label_ids(&labels, path)?;
    Ok(LabelsSpec {
        name,
        category,
        size,
        scale,
        material,
        labels,
    })
}

/// [`Error::Labels`] of the labels file at `path`, at `field`.
fn labels_err(path: &Path, field: &str, message: String) -> Error {
    Error::Labels {
        path: path.to_path_buf(),
        field: field.to_string(),
        message,
    }
}

/// The top level: only known fields, and `format` and `version` (optional) this file's.
fn check_top_level(obj: &serde_json::Map<String, Value>, path: &Path) -> Result<()> {
    let err = |field: &str, message: String| labels_err(path, field, message);
    for k in obj.keys() {
        if !TOP_FIELDS.contains(&k.as_str()) {
            return Err(err(
                k,
                format!("unknown field (known: {})", TOP_FIELDS.join(", ")),
            ));
        }
    }
    if let Some(f) = obj.get("format")
        && f.as_str() != Some(FORMAT)
    {
        return Err(err("format", format!("{f} is not {FORMAT:?}")));
    }
    if let Some(v) = obj.get("version")
        && v.as_u64() != Some(VERSION)
    {
        return Err(err(
            "version",
            format!("{v} is not supported (this is version {VERSION})"),
        ));
    }
    Ok(())
}

/// The required `category`: one of the category names.
fn parse_category(v: Option<&Value>, path: &Path) -> Result<Category> {
    let err = |message: String| labels_err(path, "category", message);
    let known = Category::ALL
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ");
    match v {
        None => Err(err(format!("missing (one of: {known})"))),
        Some(Value::String(s)) => Category::from_name(s)
            .ok_or_else(|| err(format!("unknown category {s:?} (known: {known})"))),
        Some(v) => Err(err(format!("{v} must be a string (one of: {known})"))),
    }
}

/// The optional `material`: a preset name or a full material object.
fn parse_material(v: Option<&Value>, path: &Path) -> Result<Option<Material>> {
    let err = |message: String| labels_err(path, "material", message);
    match v {
        None => Ok(None),
        Some(Value::String(s)) => Ok(Some(Material::preset(s).map_err(|e| err(e.to_string()))?)),
        Some(v @ Value::Object(_)) => Ok(Some(
            serde_json::from_value::<Material>(v.clone())
                .map_err(|e| err(format!("not a material: {e}")))?,
        )),
        Some(v) => Err(err(format!(
            "{v} must be a preset name or a material object"
        ))),
    }
}

/// One entry `key: v` of `labels`: an id ≥ 1, exactly one of `vertex` or `point` (scaled to
/// metres by `scale`), and optionally the `panel` and `at` it was defined at.
fn parse_label(key: &str, v: &Value, scale: f64, path: &Path) -> Result<LabelSpec> {
    let err = |field: &str, message: String| labels_err(path, field, message);
    let id: u32 = key.parse().ok().filter(|&i| i >= 1).ok_or_else(|| {
        err(
            &format!("labels.{key}"),
            "label ids must be integers ≥ 1".into(),
        )
    })?;
    let field = |f: &str| format!("labels.{id}{f}");
    let o = v
        .as_object()
        .ok_or_else(|| err(&field(""), format!("{v} must be an object")))?;
    for k in o.keys() {
        if !["vertex", "point", "panel", "at"].contains(&k.as_str()) {
            return Err(err(
                &field(&format!(".{k}")),
                "unknown field (known: vertex, point, panel, at)".into(),
            ));
        }
    }
    let target = match (o.get("vertex"), o.get("point")) {
        (Some(x), None) => Target::Vertex(
            x.as_u64()
                .filter(|&i| i <= u32::MAX as u64)
                .ok_or_else(|| err(&field(".vertex"), format!("{x} must be a vertex index ≥ 0")))?
                as u32,
        ),
        (None, Some(p)) => Target::Point(
            point3(p)
                .ok_or_else(|| err(&field(".point"), format!("{p} must be [x, y, z]")))?
                .map(|c| c * scale),
        ),
        _ => {
            return Err(err(
                &field(""),
                "needs exactly one of \"vertex\" or \"point\"".into(),
            ));
        }
    };
    let panel = match (o.get("panel"), o.get("at")) {
        (None, None) => None,
        (Some(Value::String(p)), Some(a)) => {
            let at = point2(a).ok_or_else(|| err(&field(".at"), format!("{a} must be [x, y]")))?;
            Some((p.clone(), at))
        }
        _ => {
            return Err(err(
                &field(".panel"),
                "\"panel\" (a string) and \"at\" ([x, y]) go together".into(),
            ));
        }
    };
    Ok((id, target, panel))
}

/// Sorted label ids must be exactly 1..=n.
fn check_label_ids(labels: &[LabelSpec], path: &Path) -> Result<()> {
    for (i, l) in labels.iter().enumerate() {
        if l.0 as usize != i + 1 {
            return Err(labels_err(
                path,
                "labels",
                format!(
                    "label ids must be 1..={} without gaps; label {} is missing",
                    labels.len(),
                    i + 1
                ),
            ));
        }
    }
    Ok(())
}

fn point3(v: &Value) -> Option<[f64; 3]> {
    let a = v.as_array()?;
    if a.len() != 3 {
        return None;
    }
    let p = [a[0].as_f64()?, a[1].as_f64()?, a[2].as_f64()?];
    p.iter().all(|c| c.is_finite()).then_some(p)
}

fn point2(v: &Value) -> Option<[f64; 2]> {
    let a = v.as_array()?;
    if a.len() != 2 {
        return None;
    }
    Some([a[0].as_f64()?, a[1].as_f64()?])
}
