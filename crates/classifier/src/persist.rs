//! Versioned single-file serialisation of trained models.
//!
//! The file is an [`envelope`] with magic `DRAPECLS` (format version, length, FNV-1a checksum,
//! atomic write) around a CBOR payload `{"kind": …, "model": …}`. CBOR is self-describing like
//! JSON (fields by name, so a kind mismatch is named before the model is decoded) but stores
//! every float as its bits: exact, compact and several times faster to read than decimal text.

use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{Error, Result};

/// Magic bytes opening every classifier file.
pub const MAGIC: &[u8; 8] = b"DRAPECLS";
/// Format version this build writes and reads (2: CBOR payload).
pub const FORMAT_VERSION: u32 = 2;

#[derive(Serialize)]
struct EnvelopeRef<'a, T> {
    kind: &'a str,
    model: &'a T,
}

#[derive(serde::Deserialize)]
struct Payload<T> {
    kind: String,
    model: T,
}

#[derive(serde::Deserialize)]
struct KindOnly {
    kind: String,
}

pub(crate) fn save<T: Serialize>(path: &Path, kind: &str, model: &T) -> Result<()> {
    let mut payload = Vec::new();
    ciborium::into_writer(&EnvelopeRef { kind, model }, &mut payload).map_err(|e| {
        Error::Corrupt {
            path: path.into(),
            reason: format!("serialisation failed: {e}"),
        }
    })?;
    envelope::save(path, MAGIC, FORMAT_VERSION, &payload).map_err(|source| Error::Io {
        path: path.into(),
        source,
    })
}

pub(crate) fn load<T: DeserializeOwned>(path: &Path, kind: &str) -> Result<T> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.into(),
        source,
    })?;
    let corrupt = |reason: String| Error::Corrupt {
        path: path.into(),
        reason,
    };
    let opened = envelope::open(&bytes, MAGIC, "drape classifier file")
        .map_err(|e| corrupt(e.to_string()))?;
    if opened.format != FORMAT_VERSION {
        return Err(Error::VersionMismatch {
            path: path.into(),
            found: opened.format,
            expected: FORMAT_VERSION,
        });
    }
    // Decoded once, whole; only a payload that does not decode as this kind is read again
    // for its kind alone, to name it (a partial decode still walks the whole payload).
    let (found, model) = match ciborium::from_reader::<Payload<T>, _>(opened.payload) {
        Ok(p) => (p.kind, Ok(p.model)),
        Err(e) => {
            let head: KindOnly = ciborium::from_reader(opened.payload)
                .map_err(|_| corrupt(format!("payload does not parse: {e}")))?;
            (head.kind, Err(e))
        }
    };
    if found != kind {
        return Err(corrupt(format!("file holds a {found}, not a {kind}")));
    }
    model.map_err(|e| corrupt(format!("payload does not parse: {e}")))
}
