//! Datasets (the root package's `dataset` module): MCAP shards read into numpy arrays with
//! their metadata, the manifest of a dataset directory (the Python `drape.Dataset` reads its
//! shards lazily, one at a time), and shard writing.

use std::path::PathBuf;

use drape::dataset::{self, Pinhole, ShardMeta, ViewRecord};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::arrays::{In, out, out_rows, rows};
use crate::convert::bytes_or_none;
use crate::convert::{dict, to_py};
use crate::errors::{Failure, heavy};

/// Shard content as a dict: `meta` (dict; `material`, `drape_stats` and `grasp` parsed from JSON),
/// `depth` float32 `[n, h, w]`, `mask` uint8 `[n, h, w]`, `position` float64 `[n, 3]`,
/// `orientation` float64 `[n, 4]` (x, y, z, w), `height_group` uint8 `[n]`, `azimuth_deg`
/// float64 `[n]`, `intrinsics` (dict: width, height, fx, fy, cx, cy; views share it) and
/// `mesh_ply` (bytes or None).
pub fn shard_to_py<'py>(
    py: Python<'py>,
    meta: &ShardMeta,
    views: Vec<ViewRecord>,
    mesh_ply: Option<Vec<u8>>,
) -> PyResult<Bound<'py, PyDict>> {
    let n = views.len();
    let intr = views.first().map(|v| v.intrinsics).unwrap_or(Pinhole {
        width: 0,
        height: 0,
        fx: 0.0,
        fy: 0.0,
        cx: 0.0,
        cy: 0.0,
    });
    if let Some(i) = views.iter().position(|v| v.intrinsics != intr) {
        return Err(Failure::Drape(format!(
            "view {i} has intrinsics {:?} but view 0 has {:?}; drape shards share one camera",
            views[i].intrinsics, intr
        ))
        .into());
    }
    let (w, h) = (intr.width as usize, intr.height as usize);
    let mut depth = Vec::with_capacity(n * w * h);
    let mut mask = Vec::with_capacity(n * w * h);
    let mut pos = Vec::with_capacity(n);
    let mut ori = Vec::with_capacity(n);
    let mut hg = Vec::with_capacity(n);
    let mut az = Vec::with_capacity(n);
    for v in views {
        depth.extend_from_slice(&v.depth);
        mask.extend_from_slice(&v.mask);
        pos.push(v.position);
        ori.push(v.orientation);
        hg.push(v.height_group);
        az.push(v.azimuth_deg);
    }
    let m = to_py(py, meta)?;
    let json = py.import("json")?;
    // `grasp` (where the gripper really closed) is absent from shards of older generators.
    for key in ["material", "drape_stats", "grasp"] {
        let Ok(raw) = m.get_item(key) else { continue };
        if let Ok(parsed) = json.call_method1("loads", (raw,)) {
            m.set_item(key, parsed)?;
        }
    }
    dict(
        py,
        vec![
            ("meta", m),
            ("depth", out(py, depth, &[n, h, w])?.into_any()),
            ("mask", out(py, mask, &[n, h, w])?.into_any()),
            ("position", out_rows(py, &pos)?.into_any()),
            ("orientation", out_rows(py, &ori)?.into_any()),
            ("height_group", out(py, hg, &[n])?.into_any()),
            ("azimuth_deg", out(py, az, &[n])?.into_any()),
            ("intrinsics", to_py(py, &intr)?),
            ("mesh_ply", bytes_or_none(py, mesh_ply)),
        ],
    )
}

/// Reads one MCAP shard (see `shard_to_py` for the dict).
#[pyfunction]
pub fn read_shard(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let s = heavy(py, move || Ok(dataset::read_shard(&path)?))?;
    shard_to_py(py, &s.meta, s.views, s.mesh_ply)
}

/// Reads and checks a dataset directory's `manifest.json` (dict: `format`, `code_version`,
/// `config`, `shards` [{file, garment, category, label, views}], `complete`).
#[pyfunction]
pub fn read_manifest(py: Python<'_>, dir: PathBuf) -> PyResult<Bound<'_, PyAny>> {
    let d = heavy(py, move || Ok(dataset::Dataset::open(&dir)?))?;
    crate::convert::config_to_py(py, &d.manifest)
}

/// Writes one shard atomically. `meta`: ShardMeta JSON (garment, category, label, size,
/// material, sensor, seed, drape_stats, code_version); `depth` float32 `[n, h, w]`, `mask`
/// uint8 `[n, h, w]`, `position` float64 `[n, 3]`, `orientation` float64 `[n, 4]`,
/// `height_group` uint8 `[n]`, `azimuth_deg` float64 `[n]`, `intrinsics` Pinhole JSON
/// (`width`, `height` must match the frames), `mesh_ply` bytes or None.
#[pyfunction]
#[pyo3(signature = (path, meta, depth, mask, position, orientation, height_group, azimuth_deg, intrinsics, mesh_ply = None))]
#[allow(clippy::too_many_arguments)]
pub fn write_shard(
    py: Python<'_>,
    path: PathBuf,
    meta: &str,
    depth: &Bound<'_, PyAny>,
    mask: &Bound<'_, PyAny>,
    position: &Bound<'_, PyAny>,
    orientation: &Bound<'_, PyAny>,
    height_group: &Bound<'_, PyAny>,
    azimuth_deg: &Bound<'_, PyAny>,
    intrinsics: &str,
    mesh_ply: Option<&Bound<'_, PyBytes>>,
) -> PyResult<()> {
    let meta: ShardMeta = serde_json::from_str(meta).map_err(Failure::from)?;
    let intr: Pinhole = serde_json::from_str(intrinsics).map_err(Failure::from)?;
    let d = In::<f32>::new(depth, "depth", Some(3))?;
    let m = In::<u8>::new(mask, "mask", Some(3))?;
    let n = d.shape()[0];
    let (h, w) = (intr.height as usize, intr.width as usize);
    if d.shape() != [n, h, w] || m.shape() != [n, h, w] {
        return Err(PyValueError::new_err(format!(
            "depth {:?} and mask {:?} must both be [n, {h}, {w}] (the intrinsics' size)",
            d.shape(),
            m.shape()
        )));
    }
    let p = In::<f64>::new(position, "position", Some(2))?;
    let o = In::<f64>::new(orientation, "orientation", Some(2))?;
    let g = In::<u8>::new(height_group, "height_group", Some(1))?;
    let a = In::<f64>::new(azimuth_deg, "azimuth_deg", Some(1))?;
    for (name, len) in [
        ("position", p.shape()[0]),
        ("orientation", o.shape()[0]),
        ("height_group", g.shape()[0]),
        ("azimuth_deg", a.shape()[0]),
    ] {
        if len != n {
            return Err(PyValueError::new_err(format!(
                "{name} has {len} rows but depth has {n} views"
            )));
        }
    }
    let p: Vec<[f64; 3]> = rows(&p, "position")?;
    let o: Vec<[f64; 4]> = rows(&o, "orientation")?;
    let (ds, ms, gs, az) = (d.slice(), m.slice(), g.slice(), a.slice());
    let views: Vec<ViewRecord> = (0..n)
        .map(|i| ViewRecord {
            intrinsics: intr,
            depth: ds[i * h * w..(i + 1) * h * w].to_vec(),
            mask: ms[i * h * w..(i + 1) * h * w].to_vec(),
            position: p[i],
            orientation: o[i],
            height_group: gs[i],
            azimuth_deg: az[i],
        })
        .collect();
    let ply = mesh_ply.map(|b| b.as_bytes().to_vec());
    heavy(py, move || {
        Ok(dataset::write_shard(&path, &meta, &views, ply.as_deref())?)
    })
}

/// The contact sheet `drape preview` writes for the shard file at `path`, as uint8 RGB
/// `[h, w, 3]`: one tile `tile_width` pixels wide per view, depth colour-mapped over the
/// garment's range in that view (near = warm), no return black, the gripper grey, each tile
/// stamped with its height group.
#[pyfunction]
#[pyo3(signature = (path, tile_width = 160))]
pub fn preview(py: Python<'_>, path: PathBuf, tile_width: u32) -> PyResult<Bound<'_, PyAny>> {
    let img = heavy(py, move || {
        let s = dataset::read_shard(&path)?;
        Ok(drape::preview::contact_sheet(&s, tile_width)?)
    })?;
    let (w, h) = img.dimensions();
    Ok(out(py, img.into_raw(), &[h as usize, w as usize, 3])?.into_any())
}
