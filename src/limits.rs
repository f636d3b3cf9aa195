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
//!
//! Constants only: each configuration checks itself against them beside its definition
//! (`GenerateConfig::validate`, `PipelineConfig::validate`), and the checks shared by several
//! are in [`crate::config_check`].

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
