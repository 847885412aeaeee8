//! `forwardrobe bench animate`: per-frame timings of animating and rendering an avatar (LBS,
//! composition, frame assembly, render) at 512x512, printed as JSON with per-stage medians.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use avatar::animate::cameras::CameraPath;
use avatar::animate::fixture::skirt_avatar;
use avatar::{Animator, AnimatorOptions, Avatar, GarmentResidual};
use render::RenderOptions;
use serde_json::json;

/// Arguments of `bench animate`.
#[derive(clap::Args)]
pub struct BenchAnimateArgs {
    /// Avatar to animate (default: a synthetic 40K-Gaussian avatar in a skirt).
    #[arg(long)]
    pub avatar: Option<PathBuf>,
    /// Gaussians of the synthetic avatar.
    #[arg(long, default_value_t = 40_000)]
    pub gaussians: usize,
    /// Motion.
    #[arg(long, default_value = "kick")]
    pub motion: String,
    /// Frames timed (cycling through the motion).
    #[arg(long, default_value_t = 60)]
    pub frames: usize,
    /// Image size.
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Also time with a (synthetic) garment residual, so composition carries displacements.
    #[arg(long)]
    pub residual: bool,
    /// Drive the garment with the Garment Dynamic Module (its per-frame inference is timed as
    /// a stage; budget 40 ms per frame in all).
    #[arg(long)]
    pub dynamics: bool,
    /// Dynamic-module checkpoint for `--dynamics` (default: the shipped one).
    #[arg(long, requires = "dynamics")]
    pub model: Option<PathBuf>,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs the benchmark.
pub fn run(a: BenchAnimateArgs) -> Result<()> {
    avatar::check_gaussian_count(a.gaussians, "--gaussians")?;
    let model = body::builtin::builtin().context("loading the built-in body")?;
    let t = Instant::now();
    let av = match &a.avatar {
        Some(p) => Avatar::load(p, model)?,
        None => skirt_avatar(model, a.gaussians, true)?,
    };
    let mut anim = Animator::new(model, &av, &AnimatorOptions::full())?;
    let m = body::motion::resolve_motion(&a.motion, 30.0)?;
    let module = match (&a.model, a.dynamics) {
        (Some(p), true) => Some(dynamics::Dynamics::load(p)?),
        (None, true) => Some(dynamics::Dynamics::shipped()?),
        (_, false) => None,
    };
    let driver = match (&module, av.garments.first()) {
        (Some(d), Some(g)) => Some(dynamics::GarmentDriver::attach(
            d,
            &mut anim,
            &g.description,
        )?),
        _ => None,
    };
    let setup_ms = t.elapsed().as_secs_f64() * 1e3;
    let mut cloud = anim.frame(&m.frame(0), None)?;
    let (centre, height) = pipeline::animate::framing(&cloud);
    let path = CameraPath::front(centre, height, [a.size, a.size])?;
    let cam = path.camera(0, 1)?;
    let opts = RenderOptions::default();
    let ng = anim.num_garment();
    let residual = a.residual.then(|| GarmentResidual {
        dx: (0..ng)
            .map(|i| [0.0, 0.0, 0.005 * ((i % 7) as f32 / 7.0)])
            .collect(),
        ..Default::default()
    });
    let (mut lbs, mut comp, mut asm, mut ren, mut total, mut dynm) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    for k in 0..a.frames.max(1) + 3 {
        let kk = k % m.num_frames();
        let pose = m.frame(kk);
        let t0 = Instant::now();
        let learned = match &driver {
            Some(d) => Some(d.residual(&m.poses, kk, m.fps)?),
            None => None,
        };
        let td = Instant::now();
        let res = learned.as_ref().or(residual.as_ref());
        let ft = anim.frame_into(&pose, res, &mut cloud)?;
        let t1 = Instant::now();
        let _ = std::hint::black_box(render::render(&cloud, &cam, &opts)?);
        let t2 = Instant::now();
        if k < 3 {
            continue; // warm-up
        }
        dynm.push((td - t0).as_secs_f64() * 1e3);
        lbs.push(ft.lbs_ms);
        comp.push(ft.composition_ms);
        asm.push(ft.assemble_ms);
        ren.push((t2 - t1).as_secs_f64() * 1e3);
        total.push((t2 - t0).as_secs_f64() * 1e3);
    }
    let report = json!({
        "benchmark": "animate",
        "threads": rayon::current_num_threads(),
        "gaussians": anim.len(),
        "garment_gaussians": ng,
        "junction_body_gaussians": anim.composition().len(),
        "resolution": a.size,
        "motion": a.motion,
        "frames": lbs.len(),
        "residual": a.residual,
        "dynamics": a.dynamics,
        "setup_ms": setup_ms,
        "median_ms": {
            "dynamics": median(&mut dynm),
            "lbs": median(&mut lbs),
            "composition": median(&mut comp),
            "assemble": median(&mut asm),
            "render": median(&mut ren),
            "frame_total": median(&mut total),
        },
        "budget_ms": if a.dynamics { 40.0 } else { 20.0 },
    });
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
