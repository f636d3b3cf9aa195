//! Checks of what a command is asked to read and write, made before any work starts.
//!
//! * [`no_unknown_keys`]: a `--config` JSON key that no field takes (a misspelling such as
//!   `crop_size`) was ignored silently, and the run trained with the default. The
//!   configuration types live in five crates and are merged over defaults, so rather than
//!   `deny_unknown_fields` on each, the given JSON is compared with what the parsed
//!   configuration serialises back to: a key that did not survive the round trip was not used.
//! * [`output_file`]: `drape train --out DIR` failed only after training, leaving a
//!   `.partial` file behind.

use crate::error::{Error, IoContext, Result};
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
        return Err(Error::InvalidParameter {
            field: "out".into(),
            value: out.display().to_string(),
            requirement: "exists and is not a regular file; name a file to write".into(),
        });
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
        return Err(Error::InvalidParameter {
            field: "out".into(),
            value: out.display().to_string(),
            requirement: format!("{} is not a directory", dir.display()),
        });
    }
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let probe = dir.join(format!(".{name}.partial"));
    std::fs::File::create(&probe).at(&probe)?;
    std::fs::remove_file(&probe).at(&probe)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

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
