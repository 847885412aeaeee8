//! `forwardrobe`: one photo to a garment-aware animatable 3D Gaussian avatar.

use anyhow::{Context, Result};
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

mod cmd_animate;
mod cmd_bench;
mod cmd_bench_animate;
mod cmd_bench_body;
mod cmd_bench_render;
mod cmd_body;
mod cmd_eval;
mod cmd_eval_tables;
mod cmd_motion;
mod cmd_parse;
mod cmd_recolor;
mod cmd_reconstruct;
mod cmd_render;
mod cmd_synth;
mod cmd_train;
mod cmd_tryon;
mod cmd_view;
mod cmd_wardrobe;
mod demo;

/// Command-line interface.
#[derive(Parser)]
#[command(
    name = "forwardrobe",
    version,
    about = "Garment-aware animatable 3D Gaussian avatars from one photo"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the main job on the built-in default input.
    Demo(demo::DemoArgs),
    /// Inspect, pose and export body models.
    #[command(subcommand)]
    Body(cmd_body::BodyCommand),
    /// Render a 3DGS PLY file from a camera JSON to a PNG.
    Render(cmd_render::RenderArgs),
    /// Timing benchmarks (JSON on stdout).
    #[command(subcommand)]
    Bench(cmd_bench::BenchCommand),
    /// Inspect or convert motions (AMASS, LHM JSON, native, procedural).
    #[command(subcommand)]
    Motion(cmd_motion::MotionCommand),
    /// Synthetic clothed people with simulated garments (`synth preview` for a GIF).
    Synth(cmd_synth::SynthArgs),
    /// Parse a photo: person mask, landmarks, body fit, garment mask and description.
    Parse(cmd_parse::ParseArgs),
    /// Photo to garment-aware Gaussian avatar (body layer + garment asset) in one `.fwr` file.
    Reconstruct(cmd_reconstruct::ReconstructArgs),
    /// Drive an avatar with a motion and render it (GIF, MP4 or a folder of PNGs).
    Animate(cmd_animate::AnimateArgs),
    /// Write one posed frame of an avatar as a 3DGS PLY (for any 3DGS viewer).
    ExportPly(cmd_animate::ExportPlyArgs),
    /// Look at an avatar in the browser: a local page with orbit, playback, layers, recolour,
    /// try-on and downloads.
    View(cmd_view::ViewArgs),
    /// Write the browser viewer of an avatar and a motion as a static folder (no server needed).
    ExportWeb(cmd_view::ExportWebArgs),
    /// Write an avatar as glTF binary (skinned, animated), 3DGS PLY or SPZ.
    Export(cmd_view::ExportArgs),
    /// Recolour an avatar's garment (keeps texture and shading).
    Recolor(cmd_recolor::RecolorArgs),
    /// Put a garment from another avatar or the wardrobe onto an avatar (3D virtual try-on).
    Tryon(cmd_tryon::TryOnArgs),
    /// A folder of garment assets: add, list, show.
    #[command(subcommand)]
    Wardrobe(cmd_wardrobe::WardrobeCommand),
    /// The paper's tables on a dataset's test split (`eval --data DIR [--ablation]`), or
    /// `eval continuity` (skirt split and garment PSNR/SSIM, baseline vs ablations).
    Eval(cmd_eval::EvalArgs),
    /// Train the Garment Dynamic Module on a synthetic or real-video set.
    Train(cmd_train::TrainArgs),
}

fn main() -> Result<()> {
    let command = Cli::command();
    let matches = command.clone().get_matches();
    let mut cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    if let (Command::Train(a), Some(m), Some(c)) = (
        &mut cli.command,
        matches.subcommand_matches("train"),
        command.find_subcommand("train"),
    ) {
        a.given = flags_on_command_line(c, m);
    }
    // The viewer's server handles its own stop signals; every other command removes its open
    // staging folders on Ctrl-C or SIGTERM and exits as interrupted.
    if !matches!(cli.command, Command::View(_)) {
        ctrlc::set_handler(|| {
            let n = common::staging::remove_live();
            eprintln!("interrupted: removed {n} unfinished output folder(s)");
            std::process::exit(130);
        })
        .context("installing the interrupt handler")?;
    }
    dispatch(cli.command)
}

/// The `--long` names of `command`'s arguments that were given on the command line (not
/// defaulted).
fn flags_on_command_line(command: &clap::Command, m: &clap::ArgMatches) -> Vec<String> {
    command
        .get_arguments()
        .filter(|arg| {
            m.value_source(arg.get_id().as_str()) == Some(clap::parser::ValueSource::CommandLine)
        })
        .filter_map(|arg| arg.get_long().map(|l| format!("--{l}")))
        .collect()
}

fn dispatch(command: Command) -> Result<()> {
    match command {
        Command::Demo(a) => demo::run(a),
        Command::Body(c) => cmd_body::run(c),
        Command::Render(a) => cmd_render::run(a),
        Command::Bench(c) => cmd_bench::run(c),
        Command::Motion(c) => cmd_motion::run(c),
        Command::Synth(a) => cmd_synth::run(a),
        Command::Parse(a) => cmd_parse::run(a),
        Command::Reconstruct(a) => cmd_reconstruct::run(a),
        Command::Animate(a) => cmd_animate::run_animate(a),
        Command::ExportPly(a) => cmd_animate::run_export_ply(a),
        Command::View(a) => cmd_view::run_view(a),
        Command::ExportWeb(a) => cmd_view::run_export_web(a),
        Command::Export(a) => cmd_view::run_export(a),
        Command::Recolor(a) => cmd_recolor::run(a),
        Command::Tryon(a) => cmd_tryon::run(a),
        Command::Wardrobe(c) => cmd_wardrobe::run(c),
        Command::Eval(c) => cmd_eval::run(c),
        Command::Train(a) => cmd_train::run(a),
    }
}
