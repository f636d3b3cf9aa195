//! The file envelope of drape's trained artefacts — models, classifiers, codebooks — and the
//! atomic write every output of the project goes through.
//!
//! # Layout
//!
//! All integers little-endian; `HEADER_LEN` = 28 bytes before the payload:
//!
//! | bytes | field |
//! |---|---|
//! | 0..8 | magic: eight ASCII bytes naming the kind of file (`DRAPEMDL`, `DRAPECLS`, …) |
//! | 8..12 | format version `u32` of the payload's layout |
//! | 12..20 | payload length `u64` |
//! | 20..28 | FNV-1a 64 of the payload `u64` |
//! | 28.. | payload |
//!
//! The checksum is FNV-1a 64: `h₀ = 0xcbf29ce484222325`, `hᵢ₊₁ = (hᵢ ⊕ bᵢ) · 0x100000001b3
//! mod 2⁶⁴` over the payload's bytes. It is not cryptographic; it catches truncation and bit
//! rot before a decoder sees the bytes (a decoder that sees damaged bytes can only report a
//! confusing parse error, or worse, a plausible wrong value). The length is checked first, so
//! a truncated file is named as such.
//!
//! The format version is the caller's: [`open`] returns it and the caller decides what it
//! reads (a model also compares its code version inside the payload).
//!
//! # Atomic writes
//!
//! [`write_atomic`] writes `DIR/.NAME.partial`, flushes it to disk and renames it over
//! `DIR/NAME`, so a reader sees either the old file or the complete new one — never half a
//! file, even if the writer is killed — and removes the temporary file on any error.
//!
//! # API
//!
//! [`seal`] → bytes, [`open`] → ([format](Opened::format), [payload](Opened::payload)),
//! [`save`] = [`seal`] + [`write_atomic`], [`fnv1a64`] (also as the streaming [`Fnv1a64`]).

use std::io::Write;
use std::path::{Path, PathBuf};

/// Bytes before the payload: magic, format, length, checksum.
pub const HEADER_LEN: usize = 8 + 4 + 8 + 8;

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// FNV-1a 64, fed in pieces.
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a64(u64);

impl Default for Fnv1a64 {
    fn default() -> Self {
        Self(FNV_OFFSET)
    }
}

impl Fnv1a64 {
    pub fn update(&mut self, bytes: &[u8]) -> &mut Self {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(FNV_PRIME);
        }
        self
    }

    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// FNV-1a 64 of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    Fnv1a64::default().update(bytes).finish()
}

/// Why bytes are not an intact envelope of the expected kind.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// Another magic: not this kind of file at all.
    #[error("no {} header: not a {what}", String::from_utf8_lossy(.magic))]
    NotThisKind { magic: [u8; 8], what: String },
    /// The file ends inside its header (what it holds of the magic matches).
    #[error("truncated header: the file ends after {found} of the header's {HEADER_LEN} bytes")]
    TruncatedHeader { found: usize },
    /// The payload is shorter than the header says.
    #[error("truncated: the payload is {found} bytes, the header says {expected}")]
    Length { found: u64, expected: u64 },
    /// The payload is longer than the header says: bytes were appended after it.
    #[error(
        "{} trailing bytes after the payload (the header says {expected} bytes, the file holds {found})",
        .found - .expected
    )]
    TrailingBytes { found: u64, expected: u64 },
    /// The payload's checksum is not the one written.
    #[error("checksum mismatch (the file is damaged)")]
    Checksum,
}

/// An intact envelope's contents.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Opened<'a> {
    pub format: u32,
    pub payload: &'a [u8],
}

/// The file's bytes: header, then `payload`.
pub fn seal(magic: &[u8; 8], format: u32, payload: &[u8]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(HEADER_LEN + payload.len());
    bytes.extend_from_slice(magic);
    bytes.extend_from_slice(&format.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&fnv1a64(payload).to_le_bytes());
    bytes.extend_from_slice(payload);
    bytes
}

/// Checks `bytes` are an intact envelope with this `magic` (`what` names the kind of file in
/// the error, e.g. "model written by `drape train`") and returns its format and payload.
pub fn open<'a>(bytes: &'a [u8], magic: &[u8; 8], what: &str) -> Result<Opened<'a>, Error> {
    let held = bytes.len().min(magic.len());
    if bytes[..held] != magic[..held] || bytes.is_empty() {
        return Err(Error::NotThisKind {
            magic: *magic,
            what: what.into(),
        });
    }
    if bytes.len() < HEADER_LEN {
        return Err(Error::TruncatedHeader { found: bytes.len() });
    }
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().expect("8 bytes"));
    let format = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    let (expected, sum) = (u64_at(12), u64_at(20));
    let payload = &bytes[HEADER_LEN..];
    let found = payload.len() as u64;
    if found < expected {
        return Err(Error::Length { found, expected });
    }
    if found > expected {
        return Err(Error::TrailingBytes { found, expected });
    }
    if fnv1a64(payload) != sum {
        return Err(Error::Checksum);
    }
    Ok(Opened { format, payload })
}

/// [`seal`]s `payload` and writes it to `path` with [`write_atomic`].
pub fn save(path: &Path, magic: &[u8; 8], format: u32, payload: &[u8]) -> std::io::Result<()> {
    write_atomic(path, &seal(magic, format, payload))
}

/// The temporary file [`write_atomic`] writes before the rename: `DIR/.NAME.partial`.
pub fn partial_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.partial"))
}

/// Writes `bytes` to `path` atomically (see the module documentation); the temporary file is
/// removed if any step fails.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = partial_path(path);
    let r = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        // The rename must not reach the disk before the data it names.
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAGIC: &[u8; 8] = b"TESTFILE";

    #[test]
    fn fnv1a64_matches_the_published_test_vectors() {
        // From the FNV reference (Fowler, Noll, Vo): "" and "a" and "foobar".
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
        let mut h = Fnv1a64::default();
        h.update(b"foo").update(b"bar");
        assert_eq!(h.finish(), fnv1a64(b"foobar"));
    }

    #[test]
    fn a_sealed_payload_opens_and_every_damage_is_named() {
        let bytes = seal(MAGIC, 7, b"payload bytes");
        assert_eq!(bytes.len(), HEADER_LEN + 13);
        let o = open(&bytes, MAGIC, "test file").unwrap();
        assert_eq!((o.format, o.payload), (7, &b"payload bytes"[..]));

        let e = open(&bytes, b"OTHERMAG", "model").unwrap_err();
        assert_eq!(e.to_string(), "no OTHERMAG header: not a model");
        assert_eq!(
            open(&bytes[..10], MAGIC, "x"),
            Err(Error::TruncatedHeader { found: 10 })
        );
        assert_eq!(
            open(&bytes[..5], MAGIC, "x"),
            Err(Error::TruncatedHeader { found: 5 })
        );
        assert!(matches!(
            open(b"", MAGIC, "x"),
            Err(Error::NotThisKind { .. })
        ));
        let mut longer = bytes.clone();
        longer.extend_from_slice(b"xyz");
        let e = open(&longer, MAGIC, "x").unwrap_err();
        assert_eq!(
            e,
            Error::TrailingBytes {
                found: 16,
                expected: 13
            }
        );
        assert!(e.to_string().starts_with("3 trailing bytes"), "{e}");
        assert_eq!(
            open(&bytes[..bytes.len() - 1], MAGIC, "x"),
            Err(Error::Length {
                found: 12,
                expected: 13
            })
        );
        for i in HEADER_LEN..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x10;
            assert_eq!(open(&b, MAGIC, "x"), Err(Error::Checksum), "byte {i}");
        }
    }

    #[test]
    fn write_atomic_replaces_whole_files_and_leaves_no_partial() {
        let dir = std::env::temp_dir().join(format!("envelope-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("f.bin");
        save(&path, MAGIC, 1, b"first").unwrap();
        save(&path, MAGIC, 1, b"second").unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(open(&bytes, MAGIC, "x").unwrap().payload, b"second");
        assert!(!partial_path(&path).exists());
        // A directory in the way: the write fails and the temporary file is gone.
        let blocked = dir.join("d");
        std::fs::create_dir(&blocked).unwrap();
        std::fs::write(blocked.join("x"), b"").unwrap();
        assert!(write_atomic(&blocked, b"data").is_err());
        assert!(!partial_path(&blocked).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
