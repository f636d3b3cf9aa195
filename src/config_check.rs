//! Checks of what a command is asked to read and write, made before any work starts.
//!
//! * [`no_unknown_keys`]: a `--config` JSON key that no field takes (a misspelling such as
//!   `crop_size`) was ignored silently, and the run trained with the default. The
//!   configuration types live in five crates and are merged over defaults, so rather than
//!   `deny_unknown_fields` on each, the given JSON is compared with what the parsed
//!   configuration serialises back to: a key that did not survive the round trip was not used.
//! * [`output_file`]: `drape train --out DIR` failed only after training, leaving a
//!   `.partial` file behind.
//! * [`pixels`], [`check_views`], [`check_jobs`], [`distinct`]: sizes, counts and lists held
//!   against the bounds of [`crate::limits`] before anything is allocated.

use crate::error::{Error, IoContext, Result};
use crate::limits::{MAX_JOBS, MAX_PIXELS, MAX_SHARD_PIXEL_BYTES, MAX_SIDE, MAX_VIEWS};
use std::path::Path;

/// The first key path of `given` (a JSON object) that `parsed` (the configuration it was
/// parsed into, serialised back) lacks, as `a.b.c`.
pub fn no_unknown_keys(
    given: &serde_json::Value,
    parsed: &serde_json::Value,
) -> std::result::Result<(), String> {
    fn walk(g: &serde_json::Value, p: &serde_json::Value, prefix: &str) -> Option<String> {
        let (serde_json::Value::Object(g), serde_json::Value::Object(p)) = (g, p) else {
            return None;
        };
        g.iter().find_map(|(k, v)| {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match p.get(k) {
                // A null for an omitted optional field says "none", which it is.
                None if v.is_null() => None,
                None => Some(path),
                Some(pv) => walk(v, pv, &path),
            }
        })
    }
    match walk(given, parsed, "") {
        Some(k) => Err(format!("{k:?}")),
        None => Ok(()),
    }
}

/// Checks that a file can be written at `out` (atomically, through `.NAME.partial` beside it):
/// `out` is not a directory or special file, and its directory accepts a new file.
pub fn output_file(out: &Path) -> Result<()> {
    if let Ok(md) = std::fs::metadata(out)
        && !md.is_file()
    {
        return Err(Error::invalid(
            "out",
            out.display().to_string(),
            "exists and is not a regular file; name a file to write",
        ));
    }
    let dir = out
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.exists() {
        // Created by the writer; creating it now would leave it behind on a later failure.
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(Error::invalid(
            "out",
            out.display().to_string(),
            format!("{} is not a directory", dir.display()),
        ));
    }
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let probe = dir.join(format!(".{name}.partial"));
    std::fs::File::create(&probe).at(&probe)?;
    std::fs::remove_file(&probe).at(&probe)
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

/// Checks that a shard of `views` views of `w × h` pixels can be held while it is made.
pub fn check_views(views: usize, w: usize, h: usize) -> Result<()> {
    if views == 0 || views > MAX_VIEWS {
        return Err(Error::invalid(
            "views",
            views,
            format!("views per shard must be 1..={MAX_VIEWS}"),
        ));
    }
    let n = pixels(w, h).map_err(|m| Error::invalid("intrinsics", format!("{w}×{h}"), m))?;
    if n == 0 {
        return Err(Error::invalid(
            "intrinsics",
            format!("{w}×{h}"),
            "empty image",
        ));
    }
    if n.saturating_mul(views).saturating_mul(5) > MAX_SHARD_PIXEL_BYTES {
        return Err(Error::invalid(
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
        Err(Error::invalid(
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
        Some(x) => Err(Error::invalid(field, x, "listed twice")),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn pixel_products_that_overflow_are_refused() {
        assert_eq!(pixels(640, 480), Ok(307_200));
        assert!(pixels(1 << 33, 1 << 33).is_err());
        assert!(pixels(usize::MAX, 2).is_err());
        assert!(pixels(MAX_SIDE, MAX_SIDE).is_err(), "2^28 > MAX_PIXELS");
    }

    #[test]
    fn a_misspelt_key_is_named_with_its_path() {
        let parsed = json!({"crop_size_px": 96, "sift": {"step": 3, "bin_size": 4}});
        assert_eq!(
            no_unknown_keys(&json!({"sift": {"step": 2}}), &parsed),
            Ok(())
        );
        assert_eq!(
            no_unknown_keys(&json!({"crop_size": 64}), &parsed),
            Err("\"crop_size\"".into())
        );
        assert_eq!(
            no_unknown_keys(&json!({"sift": {"bin": 2}}), &parsed),
            Err("\"sift.bin\"".into())
        );
    }
}
