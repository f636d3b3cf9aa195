//! Bounds on every size a request or a file can make drape allocate, checked before the
//! allocation, with the limit in the message.
//!
//! Without them an absurd request ran until the kernel stopped it: `--crop-size 100000` grew to
//! 24 GB, `--labels 1-4294967295` asked for 17 GB, `--views rotate:100000000` for 4 GB. Each
//! limit is far above any real use (the paper's dome has 90 views, its garments at most 40
//! labels, its crops are 96 pixels) and low enough that a request at the limit fits a 4 GB
//! address space where the stage's own data allows it. Where a size is a product (pixels,
//! pooled dimension) it is computed with checked arithmetic: `.npy` shapes whose product wrapped
//! around were reported as "no pixel has a valid depth".

use crate::error::{Error, Result};
use crate::generate::{GenerateConfig, ViewSpec};
use crate::pipeline::PipelineConfig;

/// Largest grasp point label (shard files are named with three digits).
pub const MAX_LABEL: u32 = 999;
/// Most views of one shard (the dome has 90).
pub const MAX_VIEWS: usize = 3600;
/// Longest image side, pixels.
pub const MAX_SIDE: usize = 16_384;
/// Most pixels of one image (64 Mpx: 256 MB of f32 depth).
pub const MAX_PIXELS: usize = 1 << 26;
/// Most depth + mask bytes one shard may hold in memory while it is rendered (5 bytes a pixel).
pub const MAX_SHARD_PIXEL_BYTES: usize = 1 << 31;
/// Largest shard file read whole.
pub const MAX_SHARD_BYTES: u64 = 1 << 32;
/// Largest model file read whole.
pub const MAX_MODEL_BYTES: u64 = 1 << 31;
/// Largest `--config` JSON file.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;
/// Largest manifest or test set `truth.json` (a manifest lists every shard).
pub const MAX_LISTING_BYTES: u64 = 1 << 26;
/// Largest `.npy` or PNG file read whole (the largest image as float64, plus a header).
pub const MAX_IMAGE_FILE_BYTES: u64 = (MAX_PIXELS as u64) * 8 + (1 << 20);
/// Longest side of the resized crop dense SIFT runs on.
pub const MAX_CROP_PX: usize = 1024;
/// Most dense SIFT scales (`sift.multiscale.sizes`).
pub const MAX_SCALES: usize = 16;
/// Largest codebook.
pub const MAX_CODEBOOK: usize = 8192;
/// Largest codebook sample (128 floats each: 512 MB).
pub const MAX_CODEBOOK_SAMPLES: usize = 1_000_000;
/// Longest pooled feature vector (pyramid cells × codebook size).
pub const MAX_POOLED_DIM: usize = 1 << 20;
/// Largest iteration cap of the coding and learning steps.
pub const MAX_ITERATIONS: usize = 100_000;
/// Most worker threads of one run: far above the cores of any machine drape runs on, and low
/// enough that starting them cannot exhaust a process's threads (`--jobs 100000` started
/// 1,700 threads and hung).
pub const MAX_JOBS: usize = 256;
/// Most frames of one input to recognition (one grasp): the longest capture a dataset holds.
pub const MAX_FRAMES: usize = MAX_VIEWS;
/// Most pixels of all frames of one input together (1 GB of f32 depth), checked from the
/// files' headers before any frame is decoded: 32 links to one 8192 × 8192 PNG (152 KB on
/// disk) asked for 8 GB.
pub const MAX_INPUT_PIXELS: usize = 1 << 28;
/// Narrowest tile of a contact sheet (the height-group tag needs 12 pixels).
pub const MIN_TILE_PX: u32 = 16;

fn invalid(field: &'static str, value: impl ToString, message: String) -> Error {
    Error::InvalidParameter {
        field: field.into(),
        value: value.to_string(),
        requirement: message,
    }
}

/// The pixel count of a `width × height` image, refused past [`MAX_SIDE`] / [`MAX_PIXELS`].
pub fn pixels(width: usize, height: usize) -> std::result::Result<usize, String> {
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(format!(
            "image is {width} × {height} pixels; the limit is {MAX_SIDE} a side"
        ));
    }
    match width.checked_mul(height) {
        Some(n) if n <= MAX_PIXELS => Ok(n),
        _ => Err(format!(
            "image is {width} × {height} pixels; the limit is {MAX_PIXELS} pixels"
        )),
    }
}

/// Checks a generation request before any work: sizes, duplicates, numeric ranges.
pub fn check_generate(cfg: &GenerateConfig) -> Result<()> {
    if cfg.garments.is_empty() {
        return Err(invalid("garments", "", "no garment given".into()));
    }
    if cfg.garments.iter().any(|g| g.trim().is_empty()) {
        return Err(invalid(
            "garments",
            format!("{:?}", cfg.garments.join(",")),
            "an empty item in the list: name each garment once, separated by commas".into(),
        ));
    }
    // Two entries would make two workers write the same shard files at once.
    distinct("garments", &cfg.garments)?;
    if let Some(labels) = &cfg.labels {
        if labels.is_empty() {
            return Err(invalid(
                "labels",
                "",
                "no label given (omit --labels for every label of each garment)".into(),
            ));
        }
        for &l in labels {
            if l == 0 || l > MAX_LABEL {
                return Err(invalid(
                    "labels",
                    l,
                    format!("grasp point labels are 1..={MAX_LABEL}"),
                ));
            }
        }
        distinct("labels", labels)?;
    }
    // A configuration file reaches here without the `random:N` parser's check.
    if let crate::variation::GraspSpec::Random(n) = cfg.grasps {
        let max = crate::variation::MAX_RANDOM_GRASPS;
        if !(1..=max).contains(&n) {
            return Err(invalid(
                "grasps",
                format!("random:{n}"),
                format!("random:N needs N in 1..={max}"),
            ));
        }
    }
    let p = cfg.perturb_material;
    if !(p.is_finite() && (0.0..1.0).contains(&p)) {
        return Err(invalid(
            "perturb_material",
            p,
            "must be a fraction in [0, 1): stiffness and density are scaled by 1 ± it".into(),
        ));
    }
    let e = cfg.edge_length;
    // The templates' own range (cloth_sim meshes them), checked before any garment is built.
    let (lo, hi) = (
        cloth_sim::garment::MIN_EDGE_LENGTH,
        cloth_sim::garment::MAX_EDGE_LENGTH,
    );
    if !(e.is_finite() && (lo..=hi).contains(&e)) {
        return Err(invalid(
            "edge_length",
            e,
            format!("must lie in [{lo}, {hi}] metres"),
        ));
    }
    let views = match cfg.views {
        ViewSpec::Dome => cfg.dome.ring_cameras.iter().map(|&n| n as usize).sum(),
        ViewSpec::Rotate(n) => n.saturating_mul(cfg.rotation.turns as usize),
        ViewSpec::Random(n) => n,
    };
    if cfg.cameras.len() > crate::generate::MAX_CAMERAS {
        return Err(invalid(
            "cameras",
            cfg.cameras.len(),
            format!("at most {} cameras", crate::generate::MAX_CAMERAS),
        ));
    }
    for c in std::iter::once(&cfg.intrinsics).chain(&cfg.cameras) {
        check_views(views, c.width as usize, c.height as usize)?;
    }
    Ok(())
}

/// Checks that a shard of `views` views of `w × h` pixels can be held while it is made.
pub fn check_views(views: usize, w: usize, h: usize) -> Result<()> {
    if views == 0 || views > MAX_VIEWS {
        return Err(invalid(
            "views",
            views,
            format!("views per shard must be 1..={MAX_VIEWS}"),
        ));
    }
    let n = pixels(w, h).map_err(|m| invalid("intrinsics", format!("{w}×{h}"), m))?;
    if n == 0 {
        return Err(invalid(
            "intrinsics",
            format!("{w}×{h}"),
            "empty image".into(),
        ));
    }
    if n.saturating_mul(views).saturating_mul(5) > MAX_SHARD_PIXEL_BYTES {
        return Err(invalid(
            "views",
            views,
            format!(
                "{views} views of {w} × {h} pixels exceed the {MAX_SHARD_PIXEL_BYTES}-byte limit of one shard"
            ),
        ));
    }
    Ok(())
}

/// Checks a worker thread count: 1 ..= [`MAX_JOBS`].
pub fn check_jobs(jobs: usize) -> Result<usize> {
    if (1..=MAX_JOBS).contains(&jobs) {
        Ok(jobs)
    } else {
        Err(invalid(
            "jobs",
            jobs,
            format!("worker threads must be 1..={MAX_JOBS}"),
        ))
    }
}

/// The default worker count: every core, up to [`MAX_JOBS`].
pub fn all_cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(MAX_JOBS)
}

/// Refuses a list that names an item twice (merging the two would hide a mistake in the
/// request, and two workers given one shard would write the same file at once).
pub fn distinct<T: Ord + std::fmt::Display>(field: &'static str, items: &[T]) -> Result<()> {
    let mut seen = std::collections::BTreeSet::new();
    match items.iter().find(|x| !seen.insert(*x)) {
        Some(x) => Err(invalid(field, x, "listed twice".into())),
        None => Ok(()),
    }
}

/// Checks the sizes of a training configuration before any data is read.
pub fn check_pipeline(cfg: &PipelineConfig) -> std::result::Result<(), Error> {
    let bad = |field: &'static str, value: String, message: String| {
        Err(Error::InvalidParameter {
            field: field.into(),
            value,
            requirement: message,
        })
    };
    let within = |field: &'static str, v: usize, lo: usize, hi: usize| {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            bad(field, v.to_string(), format!("must lie in {lo}..={hi}"))
        }
    };
    within("crop_size_px", cfg.crop_size_px, 1, MAX_CROP_PX)?;
    within("crop_margin_px", cfg.crop_margin_px, 0, MAX_CROP_PX)?;
    within("sift.step", cfg.sift.step, 1, MAX_CROP_PX)?;
    within("sift.bin_size", cfg.sift.bin_size, 1, MAX_CROP_PX)?;
    within("dict.n_atoms", cfg.dict.n_atoms, 1, MAX_CODEBOOK)?;
    within(
        "dict.batch_size",
        cfg.dict.batch_size,
        1,
        MAX_CODEBOOK_SAMPLES,
    )?;
    // Iteration counts bound time, not memory, but a loaded model's coding step runs on every
    // recognition: an absurd cap must not turn one frame into hours.
    within("dict.max_iter", cfg.dict.max_iter, 1, MAX_ITERATIONS)?;
    within("dict.n_passes", cfg.dict.n_passes, 1, MAX_ITERATIONS)?;
    within("dict.sweeps", cfg.dict.sweeps, 1, MAX_ITERATIONS)?;
    within(
        "max_codebook_samples",
        cfg.max_codebook_samples,
        1,
        MAX_CODEBOOK_SAMPLES,
    )?;
    within(
        "descriptors_per_view",
        cfg.descriptors_per_view,
        1,
        MAX_CODEBOOK_SAMPLES,
    )?;
    // The Gaussian pre-smoothing allocates 6σ + 1 taps: a σ wider than any crop is absurd.
    let sigma_ok = |s: f32| s.is_finite() && (0.0..=MAX_CROP_PX as f32).contains(&s);
    if !sigma_ok(cfg.sift.smoothing_sigma) {
        return bad(
            "sift.smoothing_sigma",
            cfg.sift.smoothing_sigma.to_string(),
            format!("must lie in [0, {MAX_CROP_PX}] pixels"),
        );
    }
    if let Some(ms) = &cfg.sift.multiscale {
        if ms.sizes.is_empty() || ms.sizes.len() > MAX_SCALES {
            return bad(
                "sift.multiscale.sizes",
                format!("{:?}", ms.sizes),
                format!("1..={MAX_SCALES} bin sizes"),
            );
        }
        for &b in &ms.sizes {
            within("sift.multiscale.sizes[i]", b, 1, MAX_CROP_PX)?;
            if !sigma_ok(b as f32 / ms.magnif) {
                return bad(
                    "sift.multiscale.magnif",
                    ms.magnif.to_string(),
                    format!(
                        "bin size {b} / magnif must lie in [0, {MAX_CROP_PX}] pixels (the smoothing σ)"
                    ),
                );
            }
        }
    }
    let levels = &cfg.pyramid.levels;
    if levels.is_empty() || levels.iter().any(|&l| l == 0 || l as usize > MAX_CROP_PX) {
        return bad(
            "pyramid.levels",
            format!("{levels:?}"),
            format!("each level has 1..={MAX_CROP_PX} cells a side"),
        );
    }
    let cells = levels
        .iter()
        .try_fold(0usize, |a, &l| a.checked_add((l as usize).pow(2)));
    let dim = cells.and_then(|c| c.checked_mul(cfg.dict.n_atoms));
    if dim.is_none_or(|d| d > MAX_POOLED_DIM) {
        return bad(
            "pyramid.levels",
            format!("{levels:?}"),
            format!(
                "pooled vector of {} × {} values exceeds the limit of {MAX_POOLED_DIM}",
                cells.map_or("too many".into(), |c| c.to_string()),
                cfg.dict.n_atoms
            ),
        );
    }
    if let Some(g) = &cfg.train_groups {
        // Height groups: 1–5 on the dome, 0 the rotating capture.
        if g.is_empty() || g.iter().any(|&x| x > 5) {
            return bad(
                "train_groups",
                format!("{g:?}"),
                "height groups are 1–5 (dome) and 0 (rotating capture)".into(),
            );
        }
        distinct("train_groups", g)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_products_that_overflow_are_refused() {
        assert_eq!(pixels(640, 480), Ok(307_200));
        assert!(pixels(1 << 33, 1 << 33).is_err());
        assert!(pixels(usize::MAX, 2).is_err());
        assert!(pixels(MAX_SIDE, MAX_SIDE).is_err(), "2^28 > MAX_PIXELS");
    }
}
