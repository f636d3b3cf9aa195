//! The regrasp target of a recognised grasp: a label or flat-garment point the user names,
//! located on the observed frame and in the camera's (and a TF) frame — the hanging shape of
//! the estimated grasp site registered against the frame ([`super::shape`]).

use super::input::DepthImage;
use super::locate::Located;
use super::model::Model;
use super::point::{PointEstimate, nearest_site};
use super::shape::{
    Observed, RegraspTarget, TargetSpec, choose, image_point, locate_images, register,
};

/// The target `spec` of a grasp recognised as `category` with point estimate `point`, located
/// in frame `f` whose garment mask is `mask`; `Err` says, in words, why it cannot be.
pub fn locate(
    model: &Model,
    spec: &TargetSpec,
    category: u32,
    point: &PointEstimate,
    f: &DepthImage,
    mask: &[u8],
) -> std::result::Result<RegraspTarget, String> {
    let est = model
        .point
        .as_ref()
        .ok_or("the model has no grasp point estimator (trained with point.enabled = false)")?;
    let sites = est
        .categories
        .get(category as usize)
        .ok_or_else(|| format!("category {category} has no sites"))?;
    let site = nearest_site(&sites.sites, sites.extent.fold(point.flat_xyz));
    let shape = model
        .shapes
        .nearest(category, site, &sites.sites)
        .ok_or("the model keeps no hanging shape of this garment (trained before regrasp targets, or on shards without draped meshes): retrain it")?;
    let garment = model
        .garment(category)
        .ok_or_else(|| format!("category {category} has no garment"))?;
    let flat = match *spec {
        TargetSpec::Label(n) => *garment.flat.get(n as usize - 1).ok_or_else(|| {
            format!(
                "label {n}: garment {} has labels 1–{}",
                garment.name, garment.labels
            )
        })?,
        TargetSpec::Flat([x, y, side]) => [x, y, side * sites.extent.half_gap],
    };
    let obs = Observed::of(f, mask).ok_or("no valid depth on the garment's mask")?;
    let reg = register(&obs, shape);
    let images = locate_images(
        &obs,
        shape,
        &reg,
        &sites.extent,
        &sites.extent.image_points(flat),
    );
    let k = choose(&images).ok_or("the target lies on no layer of the hanging shape")?;
    let chosen = &images[k];
    let pixel = chosen
        .pixel
        .ok_or("the target lies behind the camera in the registered shape")?;
    let method = if chosen.visible {
        "the registered hanging shape's point, on the observed surface at its pixel"
    } else {
        "the registered hanging shape's point, hidden behind the observed surface"
    };
    Ok(RegraspTarget {
        target: spec.describe(),
        flat_xyz: chosen.flat_xyz,
        located: Located::at(f, pixel, image_point(&obs, chosen), method.into()),
        visible: chosen.visible,
        yaw_deg: reg.yaw_deg,
        mirrored: reg.mirrored,
        scale: reg.scale,
        fit_cm: 100.0 * reg.fit_m,
        shape: shape.shard.clone(),
        images,
    })
}
