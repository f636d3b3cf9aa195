//! Integrity of files on disk: every shard is checked in full when it is read, and a dataset
//! records each finished shard's SHA-256 in its manifest.
//!
//! An MCAP file carries CRC-32s of every chunk's records, of the whole data section and of the
//! summary section; the readers used elsewhere (`mcap::Summary`, `mcap::MessageStream`) check
//! none of them, so a flipped byte inside a zstd chunk or a metadata record went unnoticed (19
//! of 20 single-byte flips passed). [`verify_mcap`] makes one linear pass with all three
//! checks on, and requires the end magic and nothing after it, which covers every byte of the
//! file: a flip lands either inside a CRC-covered region, in a CRC field itself, in a length
//! (the records no longer line up) or in a magic. The SHA-256 in the manifest adds what a CRC
//! cannot: a shard swapped for another valid shard, or edited and re-checksummed.
//!
//! Recordings given to `drape recognize` get the same pass first, for the same reason.
//!
//! Inputs are refused by type before they are opened ([`regular_file`]): opening a FIFO for
//! reading blocks until a writer appears, so `drape recognize x.npy` on a FIFO hung forever.

use crate::dataset::Manifest;
use crate::error::{Error, IoContext, Result};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use sha2::{Digest, Sha256};
use std::path::Path;

/// Checks every CRC of an MCAP file held in memory; `Err` says what is damaged.
pub fn verify_mcap(buf: &[u8]) -> std::result::Result<(), String> {
    let opts = LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        // Whole chunks are checked before their records are parsed, and their declared sizes
        // are held to the record limit (the stream readers allocate a damaged chunk's declared
        // size: 444 GB in one fuzz case).
        .with_prevalidate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_check_finishes_after_end_magic(true)
        // A damaged length is refused, not allocated. Records inside a chunk are decompressed,
        // so they may exceed the file; none exceeds the largest depth image drape writes.
        .with_record_length_limit(buf.len().max(crate::limits::MAX_PIXELS * 4 + (1 << 20)));
    let mut reader = LinearReader::new_with_options(opts);
    let (mut pos, mut footer, mut data_end) = (0usize, false, false);
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = need.min(buf.len() - pos);
                reader.insert(n).copy_from_slice(&buf[pos..pos + n]);
                reader.notify_read(n);
                pos += n;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                record_fields_fit(opcode, data).map_err(|m| {
                    format!("malformed record (opcode {opcode:#04x}) near byte {pos}: {m}")
                })?;
                match opcode {
                    mcap::records::op::FOOTER => footer = true,
                    mcap::records::op::DATA_END => data_end = true,
                    _ => {}
                }
            }
            Err(mcap::McapError::UnexpectedEof) => {
                return Err(format!(
                    "truncated: the file ends after {} bytes, before its {}",
                    buf.len(),
                    if data_end {
                        "footer"
                    } else {
                        "data section ends"
                    }
                ));
            }
            Err(e) => return Err(describe(e, pos)),
        }
    }
    if !footer {
        return Err(format!("truncated: no footer in {} bytes", buf.len()));
    }
    Ok(())
}

/// A field of an MCAP record, as the specification lays them out.
#[derive(Clone, Copy)]
enum Field {
    /// A fixed number of bytes.
    Fixed(usize),
    /// A `u32` length, then that many bytes (strings, byte arrays).
    Bytes32,
    /// A `u64` length, then that many bytes (chunk records, attachment data).
    Bytes64,
    /// A `u32` byte length, then entries of two strings (metadata maps).
    StringMap,
}

/// The fields of each record whose layout holds a length prefix (the others are fixed or end
/// in data that runs to the record's end, and cannot declare more than they hold).
fn layout(opcode: u8) -> &'static [Field] {
    use Field::*;
    use mcap::records::op;
    match opcode {
        op::HEADER => &[Bytes32, Bytes32],
        op::SCHEMA => &[Fixed(2), Bytes32, Bytes32, Bytes32],
        op::CHANNEL => &[Fixed(4), Bytes32, Bytes32, StringMap],
        op::CHUNK => &[Fixed(28), Bytes32, Bytes64],
        op::MESSAGE_INDEX => &[Fixed(2), Bytes32],
        op::CHUNK_INDEX => &[Fixed(32), Bytes32, Fixed(8), Bytes32, Fixed(16)],
        op::ATTACHMENT => &[Fixed(16), Bytes32, Bytes32, Bytes64, Fixed(4)],
        op::ATTACHMENT_INDEX => &[Fixed(40), Bytes32, Bytes32],
        op::STATISTICS => &[Fixed(42), Bytes32],
        op::METADATA => &[Bytes32, StringMap],
        op::METADATA_INDEX => &[Fixed(16), Bytes32],
        _ => &[],
    }
}

/// Checks that every length a record declares fits in the record: the MCAP parser allocates
/// a declared string or byte-array length before it reads (a 4 GB allocation from one inflated
/// schema-name length, in a file of 8 KB whose CRCs were not computed).
fn record_fields_fit(opcode: u8, data: &[u8]) -> std::result::Result<(), String> {
    fn take<'a>(d: &mut &'a [u8], n: u64, what: &str) -> std::result::Result<&'a [u8], String> {
        if n > d.len() as u64 {
            return Err(format!(
                "{what} of {n} bytes, {} left in the record",
                d.len()
            ));
        }
        let (head, tail) = d.split_at(n as usize);
        *d = tail;
        Ok(head)
    }
    fn length(d: &mut &[u8], width: usize) -> std::result::Result<u64, String> {
        let b = take(d, width as u64, "a length field")?;
        Ok(b.iter().rev().fold(0u64, |a, &x| (a << 8) | x as u64))
    }
    let mut d = data;
    for f in layout(opcode) {
        match *f {
            Field::Fixed(n) => drop(take(&mut d, n as u64, "a fixed field")?),
            Field::Bytes32 => {
                let n = length(&mut d, 4)?;
                take(&mut d, n, "a string or array")?;
            }
            Field::Bytes64 => {
                let n = length(&mut d, 8)?;
                take(&mut d, n, "a byte array")?;
            }
            Field::StringMap => {
                let n = length(&mut d, 4)?;
                let mut map = take(&mut d, n, "a map")?;
                while !map.is_empty() {
                    for _ in 0..2 {
                        let k = length(&mut map, 4)?;
                        take(&mut map, k, "a map entry")?;
                    }
                }
            }
        }
    }
    Ok(())
}

fn describe(e: mcap::McapError, pos: usize) -> String {
    use mcap::McapError as M;
    match e {
        M::BadChunkCrc { saved, calculated } => format!(
            "a chunk's CRC does not match its records (saved {saved:#010x}, computed {calculated:#010x})"
        ),
        M::BadDataCrc { saved, calculated } => format!(
            "the data section's CRC does not match (saved {saved:#010x}, computed {calculated:#010x})"
        ),
        M::BadSummaryCrc { saved, calculated } => format!(
            "the summary section's CRC does not match (saved {saved:#010x}, computed {calculated:#010x})"
        ),
        M::BadMagic => {
            "bad MCAP magic (not an MCAP file, or its first or last bytes are damaged)".into()
        }
        e => format!("malformed near byte {pos}: {e}"),
    }
}

/// SHA-256 of `bytes`, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Refuses anything but a regular file (after following symlinks) before it is opened.
pub fn regular_file(path: &Path) -> Result<std::fs::Metadata> {
    let md = std::fs::metadata(path).at(path)?;
    if !md.is_file() {
        let ft = md.file_type();
        use std::os::unix::fs::FileTypeExt;
        let kind = if ft.is_dir() {
            "a directory"
        } else if ft.is_fifo() {
            "a FIFO"
        } else if ft.is_socket() {
            "a socket"
        } else if ft.is_block_device() || ft.is_char_device() {
            "a device"
        } else {
            "not a regular file"
        };
        return Err(Error::invalid(
            "path",
            path.display().to_string(),
            format!("is {kind}; a regular file is needed"),
        ));
    }
    Ok(md)
}

/// Reads a regular file whole, refusing special files and files over `limit` bytes.
pub fn read_regular(path: &Path, limit: u64) -> Result<Vec<u8>> {
    let md = regular_file(path)?;
    if md.len() > limit {
        return Err(Error::invalid(
            "file size",
            format!("{} ({} bytes)", path.display(), md.len()),
            format!("larger than the {limit}-byte limit for this kind of file"),
        ));
    }
    std::fs::read(path).at(path)
}

/// The error for a damaged shard, naming it and what to do.
pub fn damaged(path: &Path, reason: &str) -> Error {
    Error::Dataset {
        path: path.into(),
        message: format!(
            "damaged shard: {reason}; rerun `drape generate` on the dataset to rewrite it"
        ),
    }
}

/// Checks a shard's bytes: every MCAP CRC, then the SHA-256 the manifest recorded, if any.
pub fn check_shard_bytes(
    path: &Path,
    bytes: &[u8],
    sha256: Option<&str>,
) -> std::result::Result<(), Error> {
    verify_mcap(bytes).map_err(|r| damaged(path, &r))?;
    if let Some(want) = sha256 {
        let got = sha256_hex(bytes);
        if got != want {
            return Err(damaged(
                path,
                &format!("SHA-256 {got} differs from {want} recorded in the manifest"),
            ));
        }
    }
    Ok(())
}

/// What a resumed generation finds in a finished shard's place.
#[derive(Debug)]
pub enum ShardState {
    /// Every CRC (and the recorded hash, if any) checks out.
    Intact,
    /// Damaged after it was written: why.
    Damaged(String),
}

/// Re-verifies a finished shard before a resumed generation skips it: its bytes, then its own
/// metadata, which `foreign` says is not the shard planned there (and why), if it is not.
/// Every CRC of a valid shard copied over another passes, so only its metadata tells.
pub fn existing_shard(
    path: &Path,
    sha256: Option<&str>,
    foreign: impl FnOnce(&crate::dataset::ShardMeta) -> Option<String>,
) -> Result<ShardState> {
    let bytes = read_regular(path, crate::limits::MAX_SHARD_BYTES)?;
    if let Err(e) = check_shard_bytes(path, &bytes, sha256) {
        return Ok(ShardState::Damaged(e.to_string()));
    }
    Ok(match crate::dataset::shard_meta(path, &bytes) {
        Err(e) => ShardState::Damaged(e.to_string()),
        Ok(meta) => match foreign(&meta) {
            Some(why) => ShardState::Damaged(damaged(path, &why).to_string()),
            None => ShardState::Intact,
        },
    })
}

/// The SHA-256 each shard of a previous manifest recorded, by file name.
pub fn recorded_hashes(manifest: &Manifest) -> std::collections::BTreeMap<String, String> {
    manifest
        .shards
        .iter()
        .filter_map(|s| Some((s.file.clone(), s.sha256.clone()?)))
        .collect()
}

/// Verifies every shard the manifest lists and records its SHA-256 (before the manifest is
/// marked complete: a complete manifest vouches for its shards).
pub fn record_hashes(dir: &Path, manifest: &mut Manifest) -> Result<()> {
    for s in &mut manifest.shards {
        let path = dir.join(&s.file);
        let bytes = read_regular(&path, crate::limits::MAX_SHARD_BYTES)?;
        verify_mcap(&bytes).map_err(|r| damaged(&path, &r))?;
        s.sha256 = Some(sha256_hex(&bytes));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_matches_the_fips_test_vector() {
        // FIPS 180-2, appendix B.1.
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
