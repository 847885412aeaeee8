//! `forwardrobe bench ...`: timing subcommands, each printing one JSON object.

use anyhow::Result;

use crate::{cmd_bench_animate, cmd_bench_body, cmd_bench_render};

/// Which benchmark to run.
#[derive(clap::Subcommand)]
pub enum BenchCommand {
    /// Gaussian rasterizer forward/backward timings.
    Render(cmd_bench_render::BenchRenderArgs),
    /// Body layer timings: model load, forward pass, LBS, skinning field.
    Body(cmd_bench_body::BenchBodyArgs),
    /// Animation frame timings: LBS, composition, render (40K Gaussians, 512x512).
    Animate(cmd_bench_animate::BenchAnimateArgs),
}

/// Dispatches a `bench` subcommand.
pub fn run(cmd: BenchCommand) -> Result<()> {
    match cmd {
        BenchCommand::Render(a) => cmd_bench_render::run(a),
        BenchCommand::Body(a) => cmd_bench_body::run(a),
        BenchCommand::Animate(a) => cmd_bench_animate::run(a),
    }
}
