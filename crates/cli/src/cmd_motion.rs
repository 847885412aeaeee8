//! `forwardrobe motion ...`: inspect and convert motions (AMASS `.npz`, LHM
//! JSON folders, the native `.npz`, or a procedural name like `walk`).

use anyhow::{Context, Result};
use body::motion::{resolve_motion, write_native, Motion};
use std::path::PathBuf;

/// Motion subcommands.
#[derive(clap::Subcommand)]
pub enum MotionCommand {
    /// Print frames, fps, duration, detected format and whether betas are present.
    Info(InfoArgs),
    /// Convert any motion to the native `.npz` (optionally resampled).
    Convert(ConvertArgs),
}

/// Arguments of `motion info`.
#[derive(clap::Args)]
pub struct InfoArgs {
    /// Motion file, LHM JSON folder, or procedural name (walk, twirl, sway, kick, squat, wave).
    pub motion: String,
    /// Frame rate for LHM folders and procedural motions (files with a rate keep theirs).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f32,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `motion convert`.
#[derive(clap::Args)]
pub struct ConvertArgs {
    /// Input motion (file, LHM folder or procedural name).
    pub motion: String,
    /// Output `.npz` (native format, written atomically).
    pub output: PathBuf,
    /// Frame rate for LHM folders and procedural motions.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f32,
    /// Resample the output to this frame rate.
    #[arg(long)]
    pub resample: Option<f32>,
}

/// Runs a motion subcommand.
pub fn run(cmd: MotionCommand) -> Result<()> {
    match cmd {
        MotionCommand::Info(a) => info(a),
        MotionCommand::Convert(a) => convert(a),
    }
}

fn load(spec: &str, fps: f32) -> Result<Motion> {
    resolve_motion(spec, fps).with_context(|| format!("reading motion {spec}"))
}

fn info(a: InfoArgs) -> Result<()> {
    let m = load(&a.motion, a.fps)?;
    let betas = m.betas.as_ref().map(Vec::len);
    if a.json {
        let v = serde_json::json!({
            "motion": a.motion,
            "format": m.format.to_string(),
            "frames": m.num_frames(),
            "fps": m.fps,
            "duration_s": m.duration(),
            "looping": m.looping,
            "betas": betas,
            "gender": m.gender,
            "world_turn": m.world_turn,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("motion:   {}", a.motion);
        println!("format:   {}", m.format);
        println!("frames:   {}", m.num_frames());
        println!("fps:      {}", m.fps);
        println!("duration: {:.3} s", m.duration());
        println!("looping:  {}", if m.looping { "yes" } else { "no" });
        match betas {
            Some(n) => println!("betas:    yes ({n} values)"),
            None => println!("betas:    no"),
        }
        if let Some(g) = &m.gender {
            println!("gender:   {g}");
        }
        if let Some(r) = m.world_turn {
            let deg = r.iter().map(|x| x * x).sum::<f32>().sqrt().to_degrees();
            println!(
                "turn:     {deg:.0} degrees about ({:.0}, {:.0}, {:.0}) into y-up, rigid about the origin",
                r[0] / deg.to_radians(),
                r[1] / deg.to_radians(),
                r[2] / deg.to_radians()
            );
        }
    }
    Ok(())
}

fn convert(a: ConvertArgs) -> Result<()> {
    let mut m = load(&a.motion, a.fps)?;
    if let Some(fps) = a.resample {
        m = m
            .resample(fps)
            .with_context(|| format!("resampling {} to {fps} fps", a.motion))?;
    }
    write_native(&m, &a.output).with_context(|| format!("writing {}", a.output.display()))?;
    println!(
        "wrote {} ({} frames at {} fps)",
        a.output.display(),
        m.num_frames(),
        m.fps
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn info_and_convert_run_and_bad_input_names_the_motion() {
        let info_of = |m: &str| {
            info(InfoArgs {
                motion: m.into(),
                fps: 30.0,
                json: true,
            })
        };
        assert!(info_of("wave").is_ok());
        let err = format!("{:#}", info_of("no/such/file.npz").unwrap_err());
        assert!(err.contains("no/such/file.npz"), "{err}");
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("kick.npz");
        convert(ConvertArgs {
            motion: "kick".into(),
            output: out.clone(),
            fps: 30.0,
            resample: Some(15.0),
        })
        .unwrap();
        let m = body::motion::load_motion(&out).unwrap();
        assert_eq!((m.num_frames(), m.fps), (30, 15.0));
    }
}
