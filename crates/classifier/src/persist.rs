//! Versioned single-file serialisation of trained models.
//!
//! Layout: `b"DRAPECLS"` magic, format version (u32 LE), payload length (u64 LE),
//! FNV-1a 64 checksum of the payload (u64 LE), then the payload: JSON
//! `{"kind": …, "model": …}`. JSON keeps f32/f64 values exact (shortest round-trip
//! representation) and the file inspectable; the checksum catches truncation and
//! bit rot before the parser sees the bytes.

use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{ClassifierError, Result};

/// Magic bytes opening every classifier file.
pub const MAGIC: &[u8; 8] = b"DRAPECLS";
/// Format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
const HEADER_LEN: usize = 8 + 4 + 8 + 8;

fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[derive(Serialize)]
struct EnvelopeRef<'a, T> {
    kind: &'a str,
    model: &'a T,
}

#[derive(serde::Deserialize)]
struct Envelope<T> {
    model: T,
}

#[derive(serde::Deserialize)]
struct KindOnly {
    kind: String,
}

pub(crate) fn save<T: Serialize>(path: &Path, kind: &str, model: &T) -> Result<()> {
    let ps = path.display().to_string();
    let payload =
        serde_json::to_vec(&EnvelopeRef { kind, model }).map_err(|e| ClassifierError::Corrupt {
            path: ps.clone(),
            reason: format!("serialisation failed: {e}"),
        })?;
    let mut bytes = Vec::with_capacity(HEADER_LEN + payload.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&fnv1a64(&payload).to_le_bytes());
    bytes.extend_from_slice(&payload);
    std::fs::write(path, bytes).map_err(|source| ClassifierError::Io { path: ps, source })
}

pub(crate) fn load<T: DeserializeOwned>(path: &Path, kind: &str) -> Result<T> {
    let ps = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| ClassifierError::Io {
        path: ps.clone(),
        source,
    })?;
    let corrupt = |reason: String| ClassifierError::Corrupt {
        path: ps.clone(),
        reason,
    };
    if bytes.len() < HEADER_LEN || &bytes[..8] != MAGIC {
        return Err(corrupt(
            "not a drape classifier file (bad magic or header)".into(),
        ));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    if version != FORMAT_VERSION {
        return Err(ClassifierError::VersionMismatch {
            path: ps,
            found: version,
            expected: FORMAT_VERSION,
        });
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
    let sum = u64::from_le_bytes(bytes[20..28].try_into().unwrap());
    let payload = &bytes[HEADER_LEN..];
    if payload.len() != len {
        return Err(corrupt(format!(
            "payload is {} bytes, header says {len} (truncated or padded)",
            payload.len()
        )));
    }
    if fnv1a64(payload) != sum {
        return Err(corrupt("checksum mismatch".into()));
    }
    let head: KindOnly = serde_json::from_slice(payload)
        .map_err(|e| corrupt(format!("payload does not parse: {e}")))?;
    if head.kind != kind {
        return Err(corrupt(format!("file holds a {}, not a {kind}", head.kind)));
    }
    let env: Envelope<T> = serde_json::from_slice(payload)
        .map_err(|e| corrupt(format!("payload does not parse: {e}")))?;
    Ok(env.model)
}
