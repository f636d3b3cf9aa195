//! `drape garments`: the template catalogue, and its export as OBJ + labels JSON.

use super::{CliResult, parse_size};
use cloth_sim::{Size, garment};
use drape::Error;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Write each template as NAME.obj + NAME.labels.json into this directory.
    #[arg(long)]
    export: Option<PathBuf>,
    /// Garment size (XS, S, M, L or XL).
    #[arg(long, default_value = "M", value_parser = parse_size)]
    size: Size,
    /// Target mesh edge length in metres.
    #[arg(long, value_parser = super::parse_f32, default_value_t = 0.015)]
    edge_length: f32,
}

pub fn run(a: Args) -> CliResult<()> {
    println!(
        "{:<10} {:<9} {:>6} {:>9} {:>9} {:>10} {:>16}",
        "garment", "category", "labels", "vertices", "faces", "max dist", "area > 15 cm off"
    );
    for info in garment::catalogue() {
        let g = garment::template(info.name, a.size, a.edge_length)?;
        // Where a grasp lies farther than 15 cm from every label (under the symmetry): no
        // estimate among the labels places it within the paper's tolerance.
        println!(
            "{:<10} {:<9} {:>6} {:>9} {:>9} {:>7.1} cm {:>14.1} %",
            g.name,
            format!("{:?}", g.category).to_lowercase(),
            g.labels.len(),
            g.vertices.len(),
            g.faces.len(),
            g.max_label_distance_cm(),
            100.0 * drape::variation::area_beyond_labels(&g, 0.15)
        );
        if let Some(dir) = &a.export {
            std::fs::create_dir_all(dir).map_err(|source| Error::Io {
                path: dir.clone(),
                source,
            })?;
            let (obj, labels) = garment::io::export(&g, dir)?;
            println!("           → {} + {}", obj.display(), labels.display());
        }
    }
    Ok(())
}
