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
    #[arg(long, value_parser = super::parse_f32, default_value_t = cloth_sim::garment::DEFAULT_EDGE_LENGTH)]
    edge_length: f32,
    /// Print each category's garment family and cloth ranges instead: every parameter's
    /// range, the part of it that `--vary train` draws (the training box), and the shell
    /// beyond it that `--vary test` draws half its garments and cloths from (held out).
    #[arg(long, conflicts_with = "export")]
    family: bool,
}

/// The family and cloth ranges of every category, with the training box's part of each.
fn print_families() {
    let b = drape::variation::Variation::TRAINING_BOX;
    println!(
        "{:<9} {:<18} {:>10} {:>10} {:>10}   {:>21}",
        "category", "parameter", "low", "template", "high", "training box"
    );
    for c in cloth_sim::Category::ALL {
        for p in garment::family::parameters(c) {
            println!(
                "{:<9} {:<18} {:>10.3} {:>10.3} {:>10.3}   {:>10.3} – {:<10.3}",
                c.name(),
                p.name,
                p.lo,
                p.template(),
                p.hi,
                p.at(-b),
                p.at(b)
            );
        }
        let r = cloth_sim::material::ClothRange::of(c);
        let m = cloth_sim::material::preset_for(c);
        let thick = cloth_sim::DrapeConfig::default().thickness;
        let box_end = |u: f64| r.at(&m, thick, &[u; cloth_sim::material::CLOTH_PARAMETERS]);
        let (Ok(lo_box), Ok(hi_box)) = (box_end(-b), box_end(b)) else {
            continue;
        };
        let values = |k: &cloth_sim::material::Cloth| {
            [
                k.material.density,
                1.0 / k.material.stretch_compliance,
                1.0 / k.material.bend_compliance,
                k.material.friction,
                k.material.damping,
                k.thickness,
            ]
        };
        let ranges = [
            r.density,
            r.stretch_stiffness,
            r.bending_rigidity,
            r.friction,
            r.damping,
            r.thickness,
        ];
        let names = [
            "density kg/m²",
            "stretch N/m",
            "bending N·m",
            "friction",
            "damping 1/s",
            "thickness m",
        ];
        let preset = cloth_sim::material::Cloth {
            material: m.clone(),
            thickness: thick,
        };
        let (x0, bl, bh) = (values(&preset), values(&lo_box), values(&hi_box));
        for k in 0..names.len() {
            println!(
                "{:<9} {:<18} {:>10.3e} {:>10.3e} {:>10.3e}   {:>10.3e} – {:<10.3e}",
                c.name(),
                format!("cloth {}", names[k]),
                ranges[k].0,
                x0[k],
                ranges[k].1,
                bl[k],
                bh[k]
            );
        }
    }
}

pub fn run(a: Args) -> CliResult<()> {
    if a.family {
        print_families();
        return Ok(());
    }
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
