//! `forwardrobe`: one photo to a garment-aware animatable 3D Gaussian avatar.

use anyhow::Result;
use clap::{Parser, Subcommand};

mod demo;

/// Command-line interface.
#[derive(Parser)]
#[command(name = "forwardrobe", version, about = "Garment-aware animatable 3D Gaussian avatars from one photo")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the main job on the built-in default input.
    Demo(demo::DemoArgs),
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Demo(a) => demo::run(a),
    }
}
