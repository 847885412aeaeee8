//! `forwardrobe recolor alice.fwr --color '#8a1c3d' -o alice_red.fwr`: moves the garment's base
//! colour in Lab, keeping each Gaussian's shading and pattern offset (see `avatar::recolor`).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use avatar::recolor::{parse_hex_colour, Recolor};

/// Arguments of `recolor`.
#[derive(clap::Args)]
pub struct RecolorArgs {
    /// The avatar file (`.fwr`).
    pub avatar: PathBuf,
    /// Target base colour, `#rrggbb`.
    #[arg(long, alias = "colour", conflicts_with = "hue_shift")]
    pub color: Option<String>,
    /// Rotate the garment's hue by this many degrees instead.
    #[arg(long, allow_hyphen_values = true)]
    pub hue_shift: Option<f32>,
    /// Garment layer to recolour (default: every garment layer).
    #[arg(long)]
    pub layer: Option<String>,
    /// Output avatar file.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// Runs `recolor`.
pub fn run(a: RecolorArgs) -> Result<()> {
    let how = match (&a.color, a.hue_shift) {
        (Some(c), None) => Recolor::Target(parse_hex_colour(c).context("--color")?),
        (None, Some(h)) => {
            if !h.is_finite() {
                bail!("--hue-shift must be a finite number of degrees");
            }
            Recolor::HueShift(h)
        }
        _ => bail!("give --color '#rrggbb' or --hue-shift DEGREES"),
    };
    let models = pipeline::Models::load()?;
    let reports =
        pipeline::edit::recolor_file(&models, &a.avatar, how, a.layer.as_deref(), &a.output)?;
    for r in &reports {
        let hex = |c: [f32; 3]| {
            let u = c.map(|v| (v * 255.0).round() as u8);
            format!("#{:02x}{:02x}{:02x}", u[0], u[1], u[2])
        };
        eprintln!(
            "recoloured {} Gaussians: base {} -> {}",
            r.count,
            hex(r.base_before),
            hex(r.base_after)
        );
    }
    eprintln!("{} -> {}", a.avatar.display(), a.output.display());
    Ok(())
}
