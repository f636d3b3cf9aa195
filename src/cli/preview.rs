//! `drape preview`: a shard's views as one PNG contact sheet.

use super::CliResult;
use drape::{dataset, preview};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    shard: PathBuf,
    /// Output PNG (default: the shard's name with .png).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Tile width in pixels, 16 up to the views' width (a tile downsamples its view).
    #[arg(long, default_value_t = drape::dataset::preview::DEFAULT_TILE_PX)]
    tile: u32,
}

pub fn run(a: Args) -> CliResult<()> {
    let s = dataset::read_shard(&a.shard)?;
    let out = a.out.unwrap_or_else(|| a.shard.with_extension("png"));
    preview::write_preview(&s, &out, a.tile)?;
    println!(
        "wrote {} ({} views of {} #{})",
        out.display(),
        s.views.len(),
        s.meta.garment,
        s.meta.label
    );
    Ok(())
}
