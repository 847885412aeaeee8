//! `forwardrobe wardrobe add|list|show`: a wardrobe is a folder of garment assets (`.fwg`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use avatar::asset::GarmentAsset;

/// Wardrobe subcommands.
#[derive(clap::Subcommand)]
pub enum WardrobeCommand {
    /// Add a garment (from an avatar `.fwr` or a garment `.fwg`) to the wardrobe folder.
    Add {
        /// The wardrobe folder (created when missing).
        #[arg(long, default_value = "wardrobe")]
        dir: PathBuf,
        /// Source avatar or garment file.
        source: PathBuf,
        /// Garment layer of a source avatar (default: its first).
        #[arg(long)]
        layer: Option<String>,
        /// Name in the wardrobe (default: the source file's stem and layer).
        #[arg(long)]
        name: Option<String>,
    },
    /// List the garments in the wardrobe.
    List {
        /// The wardrobe folder.
        #[arg(long, default_value = "wardrobe")]
        dir: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Show one garment's header: description, counts, shape, dynamics.
    Show {
        /// The wardrobe folder.
        #[arg(long, default_value = "wardrobe")]
        dir: PathBuf,
        /// Garment name (file stem) or a path to a `.fwg`.
        name: String,
    },
}

fn valid_name(n: &str) -> bool {
    !n.is_empty()
        && n.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

fn entries(dir: &Path) -> Result<Vec<PathBuf>> {
    if !dir.is_dir() {
        bail!("{}: no such wardrobe folder", dir.display());
    }
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "fwg"))
        .collect();
    v.sort();
    Ok(v)
}

fn summary(p: &Path, g: &GarmentAsset) -> serde_json::Value {
    serde_json::json!({
        "name": p.file_stem().map(|s| s.to_string_lossy().to_string()),
        "file": p.display().to_string(),
        "layer": g.name,
        "gaussians": g.gaussians.len(),
        "sh_degree": g.gaussians.sh_degree,
        "category": g.description.category,
        "colour": g.description.colour,
        "colour_rgb": g.description.colour_rgb,
        "texture": g.description.texture,
        "skirt_like": g.description.skirt_like,
        "dynamics": g.dynamics,
        "continuity": g.continuity.is_some(),
    })
}

/// Runs a wardrobe subcommand.
pub fn run(c: WardrobeCommand) -> Result<()> {
    let models = pipeline::Models::load()?;
    let model = models.body;
    match c {
        WardrobeCommand::Add {
            dir,
            source,
            layer,
            name,
        } => {
            let (g, shape) = pipeline::edit::load_garment(&models, &source, layer.as_deref())?;
            let stem = source
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            let name = name.unwrap_or_else(|| format!("{stem}_{}", g.name));
            if !valid_name(&name) {
                bail!("wardrobe name {name:?}: use letters, digits, '_' and '-' only");
            }
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            let path = dir.join(format!("{name}.fwg"));
            if path.exists() {
                bail!("{}: already in the wardrobe (pick --name)", path.display());
            }
            g.save(&path, model, &shape)
                .with_context(|| format!("writing {}", path.display()))?;
            eprintln!(
                "added {} ({}, {} Gaussians) -> {}",
                name,
                g.description.category,
                g.gaussians.len(),
                path.display()
            );
        }
        WardrobeCommand::List { dir, json } => {
            let mut rows = Vec::new();
            for p in entries(&dir)? {
                match GarmentAsset::load(&p, model) {
                    Ok((g, _)) => rows.push(summary(&p, &g)),
                    Err(e) => eprintln!("warning: skipping {e}"),
                }
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                println!(
                    "{:<24} {:<10} {:<14} {:<10} {:>9}",
                    "name", "category", "colour", "texture", "gaussians"
                );
                for r in &rows {
                    println!(
                        "{:<24} {:<10} {:<14} {:<10} {:>9}",
                        r["name"].as_str().unwrap_or(""),
                        r["category"].as_str().unwrap_or(""),
                        r["colour"].as_str().unwrap_or(""),
                        r["texture"].as_str().unwrap_or(""),
                        r["gaussians"]
                    );
                }
                if rows.is_empty() {
                    println!("(empty wardrobe: {})", dir.display());
                }
            }
        }
        WardrobeCommand::Show { dir, name } => {
            let p = if name.ends_with(".fwg") || Path::new(&name).is_file() {
                PathBuf::from(&name)
            } else {
                if !valid_name(&name) {
                    bail!("wardrobe name {name:?}: use letters, digits, '_' and '-' only");
                }
                dir.join(format!("{name}.fwg"))
            };
            if !p.is_file() {
                bail!("{}: no such garment in the wardrobe", p.display());
            }
            let (g, shape) = GarmentAsset::load(&p, model)?;
            let mut v = summary(&p, &g);
            v["description"] = serde_json::to_value(&g.description)?;
            v["shape"] = serde_json::to_value(&shape)?;
            println!("{}", serde_json::to_string_pretty(&v)?);
        }
    }
    Ok(())
}
