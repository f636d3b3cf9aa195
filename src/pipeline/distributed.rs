//! The wire format of distributed generation and training: what crosses between a coordinator
//! and its shard tasks (`drape.distributed`, on Ray) of [`crate::generate`]'s phases and of
//! [`super::train::Training`].
//!
//! ```text
//! generation:  coordinator                         task (any process that sees the directory)
//!   prepare ─► PLAN; its todo, one PLANNED SHARD each ──► make_planned_shard
//!   finish(PLAN, outcomes) ◄──────────────── SHARD OUTCOME
//! training:
//!   shard id ───────────────────────────────────────────► shard_sample
//!   add_sample ◄──────────────────────────── SHARD SAMPLE
//!   learn_codebook ─► CODEBOOK ─────────────────────────► shard_features
//!   add_features ◄────────────────────────── FEATURE PART
//! ```
//!
//! Each message is one [`envelope`] (as the model file): an 8-byte magic naming the kind of
//! message (`DRAPEPLN` plan, `DRAPESHD` planned shard, `DRAPEOUT` shard outcome, `DRAPESMP`
//! shard sample, `DRAPEFTR` feature part, `DRAPECBK` codebook), the format version
//! [`WIRE_FORMAT`], the payload length and its FNV-1a 64 checksum, then the payload — the
//! message as CBOR (ciborium). CBOR carries `f32`/`f64` values bit for bit, so a model trained
//! through the wire is the same bytes as one trained in one process.
//!
//! Decoding checks, in order: the magic (a message of another kind — a codebook handed where
//! a feature part is expected — is [`Error::Envelope`] naming what was expected), the
//! header's length and the checksum (a truncated or flipped message never reaches the
//! decoder), the format, the CBOR, and last the message's own consistency (rows × d values,
//! unit-norm atoms, a plan's todo among its shards). Every failure is a typed [`Error`] naming
//! the kind of message read.

use serde::{Deserialize, Serialize};

use super::range::ObjectStats;
use super::train::{FeatureSet, ShardSample, ViewMeta};
use crate::generate::{Plan, PlannedShard, ShardOutcome};
use crate::variation::GraspTruth;

/// Layout version of the payloads; bumped whenever a message's fields change.
pub const WIRE_FORMAT: u32 = 1;

/// Why bytes are not an intact message of the expected kind.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Another kind of message, truncated, or damaged (the checksum disagrees).
    #[error("{what}: {source}")]
    Envelope {
        what: &'static str,
        #[source]
        source: envelope::Error,
    },
    /// Written by a drape with another wire format.
    #[error("{what}: wire format {found} (this build reads {expected})")]
    Format {
        what: &'static str,
        found: u32,
        expected: u32,
    },
    /// An intact envelope whose payload is not this message's CBOR.
    #[error("{what}: undecodable payload: {reason}")]
    Payload { what: &'static str, reason: String },
    /// A decoded message that contradicts itself.
    #[error("{what}: {reason}")]
    Inconsistent { what: &'static str, reason: String },
}

impl Error {
    /// Whether the bytes are not this kind of message at all (the caller handed the wrong
    /// thing), as opposed to one that is damaged, cut short, or of another format.
    pub fn is_another_kind(&self) -> bool {
        matches!(
            self,
            Error::Envelope {
                source: envelope::Error::NotThisKind { .. },
                ..
            }
        )
    }
}

/// A value that crosses the wire: its magic, what it is called in errors, and its CBOR form.
pub trait Message: Sized {
    const MAGIC: [u8; 8];
    const WHAT: &'static str;
    type Wire: Serialize + for<'de> Deserialize<'de>;
    fn to_wire(&self) -> Self::Wire;
    fn from_wire(w: Self::Wire) -> Result<Self, Error>;
}

/// The message as bytes: its envelope around its CBOR. (Writing plain structs of numbers and
/// strings into memory does not fail; the error is ciborium's, passed on rather than assumed
/// away.)
pub fn encode<M: Message>(m: &M) -> Result<Vec<u8>, Error> {
    let mut payload = Vec::new();
    ciborium::into_writer(&m.to_wire(), &mut payload).map_err(|e| Error::Payload {
        what: M::WHAT,
        reason: e.to_string(),
    })?;
    Ok(envelope::seal(&M::MAGIC, WIRE_FORMAT, &payload))
}

/// The message in `bytes`, checked (see the module documentation).
pub fn decode<M: Message>(bytes: &[u8]) -> Result<M, Error> {
    let what = M::WHAT;
    let opened = envelope::open(bytes, &M::MAGIC, what)
        .map_err(|source| Error::Envelope { what, source })?;
    if opened.format != WIRE_FORMAT {
        return Err(Error::Format {
            what,
            found: opened.format,
            expected: WIRE_FORMAT,
        });
    }
    let wire: M::Wire = ciborium::from_reader(opened.payload).map_err(|e| Error::Payload {
        what,
        reason: e.to_string(),
    })?;
    M::from_wire(wire)
}

/// A view's origin on the wire.
#[derive(Serialize, Deserialize)]
pub struct ViewMetaWire {
    pub shard: usize,
    pub category: u32,
    pub label: u32,
    pub height_group: u8,
}

/// [`ShardSample`] on the wire.
#[derive(Serialize, Deserialize)]
pub struct SampleWire {
    pub descriptors: Vec<f32>,
    pub stats: Vec<[f64; 7]>,
}

impl Message for ShardSample {
    const MAGIC: [u8; 8] = *b"DRAPESMP";
    const WHAT: &'static str = "shard sample of a drape training task";
    type Wire = SampleWire;

    fn to_wire(&self) -> SampleWire {
        SampleWire {
            descriptors: self.descriptors.clone(),
            stats: self.stats.iter().map(|s| s.values).collect(),
        }
    }

    fn from_wire(w: SampleWire) -> Result<Self, Error> {
        Ok(ShardSample {
            descriptors: w.descriptors,
            stats: w
                .stats
                .into_iter()
                .map(|values| ObjectStats { values })
                .collect(),
        })
    }
}

/// [`FeatureSet`] on the wire.
#[derive(Serialize, Deserialize)]
pub struct FeaturesWire {
    pub x: Vec<f32>,
    pub d: usize,
    pub meta: Vec<ViewMetaWire>,
    pub truth: Vec<Option<GraspTruth>>,
    pub stats: Vec<[f64; 7]>,
    pub skipped: usize,
    pub descriptors: usize,
    pub nonzeros: usize,
}

impl Message for FeatureSet {
    const MAGIC: [u8; 8] = *b"DRAPEFTR";
    const WHAT: &'static str = "feature part of a drape training task";
    type Wire = FeaturesWire;

    fn to_wire(&self) -> FeaturesWire {
        FeaturesWire {
            x: self.x.clone(),
            d: self.d,
            meta: self
                .meta
                .iter()
                .map(|m| ViewMetaWire {
                    shard: m.shard,
                    category: m.category,
                    label: m.label,
                    height_group: m.height_group,
                })
                .collect(),
            truth: self.truth.clone(),
            stats: self.stats.iter().map(|s| s.values).collect(),
            skipped: self.skipped,
            descriptors: self.descriptors,
            nonzeros: self.nonzeros,
        }
    }

    fn from_wire(w: FeaturesWire) -> Result<Self, Error> {
        // One row of d values per view (d = 0 only with no rows: an empty part).
        if w.x.len() != w.meta.len() * w.d || (w.d == 0 && !w.meta.is_empty()) {
            return Err(Error::Inconsistent {
                what: Self::WHAT,
                reason: format!(
                    "{} values are not {} rows of d = {}",
                    w.x.len(),
                    w.meta.len(),
                    w.d
                ),
            });
        }
        Ok(FeatureSet {
            x: w.x,
            d: w.d,
            meta: w
                .meta
                .into_iter()
                .map(|m| ViewMeta {
                    shard: m.shard,
                    category: m.category,
                    label: m.label,
                    height_group: m.height_group,
                })
                .collect(),
            truth: w.truth,
            stats: w
                .stats
                .into_iter()
                .map(|values| ObjectStats { values })
                .collect(),
            skipped: w.skipped,
            descriptors: w.descriptors,
            nonzeros: w.nonzeros,
        })
    }
}

/// A codebook on the wire: `k` atoms of dimension `d`, row-major.
#[derive(Serialize, Deserialize)]
pub struct CodebookWire {
    pub k: usize,
    pub d: usize,
    pub atoms: Vec<f32>,
}

impl Message for sparse_code::Codebook {
    const MAGIC: [u8; 8] = *b"DRAPECBK";
    const WHAT: &'static str = "codebook of a drape training task";
    type Wire = CodebookWire;

    fn to_wire(&self) -> CodebookWire {
        CodebookWire {
            k: self.k,
            d: self.d,
            atoms: self.atoms.clone(),
        }
    }

    fn from_wire(w: CodebookWire) -> Result<Self, Error> {
        // Through the checked constructor: shape and unit-norm atoms.
        sparse_code::Codebook::new(w.k, w.d, w.atoms).map_err(|e| Error::Inconsistent {
            what: Self::WHAT,
            reason: e.to_string(),
        })
    }
}

impl Message for Plan {
    const MAGIC: [u8; 8] = *b"DRAPEPLN";
    const WHAT: &'static str = "plan of a drape generation";
    type Wire = Plan;

    fn to_wire(&self) -> Plan {
        self.clone()
    }

    fn from_wire(w: Plan) -> Result<Self, Error> {
        // `finish` trusts that the shards to make are shards of the dataset.
        if let Some(t) = w.todo.iter().find(|t| !w.shards.contains(t)) {
            return Err(Error::Inconsistent {
                what: Self::WHAT,
                reason: format!("shard {} to make is not among the plan's shards", t.file),
            });
        }
        Ok(w)
    }
}

impl Message for PlannedShard {
    const MAGIC: [u8; 8] = *b"DRAPESHD";
    const WHAT: &'static str = "planned shard of a drape generation";
    type Wire = PlannedShard;

    fn to_wire(&self) -> PlannedShard {
        self.clone()
    }

    fn from_wire(w: PlannedShard) -> Result<Self, Error> {
        Ok(w)
    }
}

impl Message for ShardOutcome {
    const MAGIC: [u8; 8] = *b"DRAPEOUT";
    const WHAT: &'static str = "shard outcome of a drape generation";
    type Wire = ShardOutcome;

    fn to_wire(&self) -> ShardOutcome {
        self.clone()
    }

    fn from_wire(w: ShardOutcome) -> Result<Self, Error> {
        Ok(w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn features() -> FeatureSet {
        FeatureSet {
            // Values whose bits a lossy format would change.
            x: vec![0.1, -3.5e-8, f32::MIN_POSITIVE, 1.0 / 3.0, 7.0, -0.0],
            d: 3,
            meta: vec![
                ViewMeta {
                    shard: 4,
                    category: 1,
                    label: 9,
                    height_group: 2,
                },
                ViewMeta {
                    shard: 5,
                    category: 0,
                    label: 0,
                    height_group: 0,
                },
            ],
            truth: vec![None, None],
            stats: vec![
                ObjectStats {
                    values: [0.25, 1e-300, 3.0, 0.5, 0.125, 2.0 / 3.0, 41.5],
                },
                ObjectStats { values: [0.0; 7] },
            ],
            skipped: 3,
            descriptors: 1234,
            nonzeros: 567,
        }
    }

    #[test]
    fn messages_round_trip_bit_for_bit() {
        let f = features();
        let back: FeatureSet = decode(&encode(&f).unwrap()).unwrap();
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.x), bits(&f.x));
        assert_eq!(back.meta, f.meta);
        assert_eq!(back.stats, f.stats);
        assert_eq!(
            (back.d, back.skipped, back.descriptors, back.nonzeros),
            (3, 3, 1234, 567)
        );

        let s = ShardSample {
            descriptors: vec![0.5, -1.25, 3.0e-7],
            stats: f.stats.clone(),
        };
        assert_eq!(decode::<ShardSample>(&encode(&s).unwrap()).unwrap(), s);

        let cb = sparse_code::Codebook::new(2, 2, vec![1.0, 0.0, 0.6, 0.8]).unwrap();
        assert_eq!(
            decode::<sparse_code::Codebook>(&encode(&cb).unwrap()).unwrap(),
            cb
        );
    }

    #[test]
    fn a_flipped_byte_is_a_typed_error_naming_what_was_read() {
        let mut b = encode(&features()).unwrap();
        let last = b.len() - 1;
        b[last] ^= 0x10;
        let e = decode::<FeatureSet>(&b).unwrap_err();
        assert!(matches!(
            e,
            Error::Envelope {
                what: "feature part of a drape training task",
                source: envelope::Error::Checksum,
            }
        ));
        assert_eq!(
            e.to_string(),
            "feature part of a drape training task: checksum mismatch (the file is damaged)"
        );
        // A flipped magic byte: not this kind of message at all.
        let mut b = encode(&features()).unwrap();
        b[0] ^= 0x01;
        assert!(matches!(
            decode::<FeatureSet>(&b),
            Err(Error::Envelope {
                source: envelope::Error::NotThisKind { .. },
                ..
            })
        ));
        // Cut short.
        let b = encode(&features()).unwrap();
        assert!(matches!(
            decode::<FeatureSet>(&b[..b.len() - 5]),
            Err(Error::Envelope {
                source: envelope::Error::Length { .. },
                ..
            })
        ));
    }

    #[test]
    fn another_kind_or_format_or_an_inconsistent_message_is_refused() {
        let cb = sparse_code::Codebook::new(1, 2, vec![0.6, 0.8]).unwrap();
        let e = decode::<FeatureSet>(&encode(&cb).unwrap()).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("feature part of a drape training task: ")
        );
        assert!(matches!(
            e,
            Error::Envelope {
                source: envelope::Error::NotThisKind { .. },
                ..
            }
        ));

        let mut payload = Vec::new();
        ciborium::into_writer(&features().to_wire(), &mut payload).unwrap();
        let newer = envelope::seal(&FeatureSet::MAGIC, WIRE_FORMAT + 1, &payload);
        assert!(matches!(
            decode::<FeatureSet>(&newer),
            Err(Error::Format {
                found: 2,
                expected: 1,
                ..
            })
        ));

        let mut w = features().to_wire();
        w.x.pop();
        let mut payload = Vec::new();
        ciborium::into_writer(&w, &mut payload).unwrap();
        let bad = envelope::seal(&FeatureSet::MAGIC, WIRE_FORMAT, &payload);
        assert_eq!(
            decode::<FeatureSet>(&bad).unwrap_err().to_string(),
            "feature part of a drape training task: 5 values are not 2 rows of d = 3"
        );

        let garbage = envelope::seal(&ShardSample::MAGIC, WIRE_FORMAT, b"\xff\x00");
        assert!(matches!(
            decode::<ShardSample>(&garbage),
            Err(Error::Payload { .. })
        ));
    }

    #[test]
    fn a_plan_round_trips_and_one_whose_todo_is_not_its_shards_is_refused() {
        let shard = |file: &str| PlannedShard {
            id: crate::generate::ShardId {
                garment: 0,
                grasp: crate::generate::Grasp::Label(3),
                drape: 0,
            },
            file: file.into(),
            garment: "shorts".into(),
            category: "shorts".into(),
        };
        let plan = Plan {
            shards: vec![shard("a.mcap"), shard("b.mcap")],
            todo: vec![shard("b.mcap")],
            skipped: 1,
            rewritten: vec![("a.mcap".into(), "hash mismatch".into())],
        };
        assert_eq!(decode::<Plan>(&encode(&plan).unwrap()).unwrap(), plan);
        let s = &plan.todo[0];
        assert_eq!(decode::<PlannedShard>(&encode(s).unwrap()).unwrap(), *s);
        let o = ShardOutcome {
            file: "b.mcap".into(),
            rest_reached: true,
            drape: None,
        };
        assert_eq!(decode::<ShardOutcome>(&encode(&o).unwrap()).unwrap(), o);
        // A planned shard where an outcome is expected.
        assert!(
            decode::<ShardOutcome>(&encode(s).unwrap())
                .unwrap_err()
                .is_another_kind()
        );
        let mut bad = plan.clone();
        bad.todo = vec![shard("c.mcap")];
        assert_eq!(
            decode::<Plan>(&encode(&bad).unwrap())
                .unwrap_err()
                .to_string(),
            "plan of a drape generation: shard c.mcap to make is not among the plan's shards"
        );
    }
}
