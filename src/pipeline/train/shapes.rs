//! The hanging shapes a model keeps for its regrasp targets ([`crate::pipeline::shape`]): per
//! category and grasp site of the point estimator, the training drape held nearest the site,
//! its rest mesh read from the shard's `drape.ply`.

use super::FeatureSet;
use crate::dataset::Dataset;
use crate::dataset::shard::drape_vertices;
use crate::dataset::surface::SurfaceCache;
use crate::error::Result;
use crate::pipeline::model::GarmentInfo;
use crate::pipeline::point::PointEstimator;
use crate::pipeline::shape::{HangingShape, Shapes};
use crate::progress::Progress;
use rayon::prelude::*;

/// The training shard held nearest each site: `(category, site − 1) → (distance², shard)`.
fn representatives(
    ds: &Dataset,
    fs: &FeatureSet,
    garments: &[GarmentInfo],
    point: &PointEstimator,
) -> Vec<Vec<Option<(f64, usize)>>> {
    let ids = super::features::category_ids(garments);
    let mut best: Vec<Vec<Option<(f64, usize)>>> = point
        .categories
        .iter()
        .map(|c| vec![None; c.sites.len()])
        .collect();
    for (si, entry) in ds.manifest.shards.iter().enumerate() {
        let (Some(&cat), Some(Some(t))) = (ids.get(entry.garment.as_str()), fs.truth.get(si))
        else {
            continue;
        };
        let (Some(c), Some(unit), Some(_)) =
            (point.categories.get(cat as usize), t.unit, &t.instance)
        else {
            continue;
        };
        let site = c.site_of_unit(unit);
        let here = c.extent.fold(c.extent.from_unit(unit));
        let Some(at) = c.sites.get(site as usize - 1) else {
            continue;
        };
        let d2: f64 = (0..3).map(|k| (here[k] - at[k]).powi(2)).sum();
        let slot = &mut best[cat as usize][site as usize - 1];
        if slot.is_none_or(|(d, _)| d2 < d) {
            *slot = Some((d2, si));
        }
    }
    best
}

/// One representative's shape: its rest mesh with every vertex's place on the model's garment.
fn shape_of(
    ds: &Dataset,
    fs: &FeatureSet,
    si: usize,
    extent: &crate::dataset::surface::Extent,
    surfaces: &SurfaceCache,
) -> Result<Option<HangingShape>> {
    let entry = &ds.manifest.shards[si];
    let Some(instance) = fs.truth[si].as_ref().and_then(|t| t.instance.as_ref()) else {
        return Ok(None);
    };
    let Some(ply) = ds.read_mesh(entry)? else {
        return Ok(None);
    };
    let surface = surfaces.get(instance)?;
    let rest = drape_vertices(&ds.dir.join(&entry.file), &ply, surface.vertex_count())?;
    let flat: Vec<[f64; 3]> = (0..surface.vertex_count() as u32)
        .map(|v| surface.extent.map_to(surface.point(v), extent))
        .collect();
    HangingShape::of(&rest, &flat, entry.file.clone()).map(Some)
}

/// The model's hanging shapes (module docs).
pub fn fit_shapes(
    ds: &Dataset,
    fs: &FeatureSet,
    garments: &[GarmentInfo],
    point: &PointEstimator,
    progress: Progress<'_>,
) -> Result<Shapes> {
    let best = representatives(ds, fs, garments, point);
    let jobs: Vec<(usize, usize, usize)> = best
        .iter()
        .enumerate()
        .flat_map(|(c, sites)| {
            sites
                .iter()
                .enumerate()
                .filter_map(move |(s, b)| b.map(|(_, si)| (c, s, si)))
        })
        .collect();
    let pb = progress.phase("shapes", jobs.len() as u64);
    let surfaces = SurfaceCache::default();
    let shapes: Vec<Result<Option<HangingShape>>> = jobs
        .par_iter()
        .map(|&(c, _, si)| {
            let r = shape_of(ds, fs, si, &point.categories[c].extent, &surfaces);
            pb.inc();
            r
        })
        .collect();
    let mut out: Vec<Vec<Option<HangingShape>>> =
        best.iter().map(|s| vec![None; s.len()]).collect();
    for (&(c, s, _), shape) in jobs.iter().zip(shapes) {
        out[c][s] = shape?;
    }
    Ok(Shapes { categories: out })
}
