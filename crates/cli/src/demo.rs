//! `forwardrobe demo`: the main job on the built-in default input.

use anyhow::Result;

/// Arguments of `demo`.
#[derive(clap::Args)]
pub struct DemoArgs {}

/// Runs the demo.
pub fn run(_args: DemoArgs) -> Result<()> {
    println!("forwardrobe {}", env!("CARGO_PKG_VERSION"));
    Ok(())
}
