//! `forwardrobe tryon bob.fwr --garment alice.fwr -o bob_in_skirt.fwr`: removes the target's
//! garments and inserts the source garment through the shared canonical anchors, re-evaluated
//! on the target's body shape; exposed body surface gets the target's skin colour, and body
//! Gaussians that carried the removed garment's look (its residue) become body surface too.

use std::path::PathBuf;

use anyhow::{Context, Result};
use avatar::recolor::parse_hex_colour;
use avatar::tryon::{FillColour, ResidueOptions, TryOnOptions};

/// Arguments of `tryon`.
#[derive(clap::Args)]
pub struct TryOnArgs {
    /// The target avatar (`.fwr`): keeps its body and motion.
    pub target: PathBuf,
    /// The source garment: an avatar (`.fwr`, its first garment or --layer) or a garment asset (`.fwg`).
    #[arg(long)]
    pub garment: PathBuf,
    /// Which garment layer of a source avatar to take: `lower`, `upper`, `all` (every layer,
    /// one after the other) or a layer name (default: its first, main garment).
    #[arg(long)]
    pub layer: Option<String>,
    /// Fill exposed body with this colour (`#rrggbb`) instead of the target's skin.
    #[arg(long)]
    pub fill: Option<String>,
    /// Leave the removed garment's residue in the body layer (garment-coloured body Gaussians
    /// where it was, pieces of its hull) as it is.
    #[arg(long)]
    pub keep_residue: bool,
    /// Remove the target's garment layers whole, even the half of a layer (a top merged with a
    /// skirt) that the new garment does not dress.
    #[arg(long)]
    pub whole_layers: bool,
    /// Output avatar file.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// Runs `tryon`.
pub fn run(a: TryOnArgs) -> Result<()> {
    let fill = match &a.fill {
        Some(c) => FillColour::Fixed(parse_hex_colour(c).context("--fill")?),
        None => FillColour::Skin,
    };
    let models = pipeline::Models::load()?;
    let opts = TryOnOptions {
        fill,
        residue: if a.keep_residue {
            None
        } else {
            Some(ResidueOptions::default())
        },
        split_at_waist: !a.whole_layers,
        ..Default::default()
    };
    let done = pipeline::edit::tryon_files(
        &models,
        &a.target,
        &a.garment,
        a.layer.as_deref(),
        &opts,
        &a.output,
    )?;
    for (rep, garment) in &done {
        report(rep, garment);
    }
    eprintln!("{} -> {}", a.target.display(), a.output.display());
    Ok(())
}

/// Prints what one try-on did.
fn report(rep: &avatar::tryon::TryOnReport, garment: &avatar::GarmentAsset) {
    let c = rep.fill_colour.map(|v| (v * 255.0).round() as u8);
    eprintln!(
        "removed {:?} ({} Gaussians), filled {} exposed and {} of its residue in the body layer \
         with #{:02x}{:02x}{:02x}, inserted {} ({}, {})",
        rep.removed_layers,
        rep.removed_gaussians,
        rep.filled,
        rep.residue,
        c[0],
        c[1],
        c[2],
        rep.inserted,
        garment.name,
        garment.description.category
    );
    for (name, n) in &rep.split {
        eprintln!(
            "kept {name} ({n} Gaussians): the half of the layer the new garment does not dress"
        );
    }
}
