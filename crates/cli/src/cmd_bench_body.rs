//! `forwardrobe bench body`: timings of the body layer, printed as JSON.

use anyhow::{Context, Result};
use body::lbs::{skin_points, skin_points_and_frames};
use body::skinning_field::{field_for_body, FieldOptions};
use body::surface::{sample_surface, surface_position, surface_weights};
use body::{MacroSliders, ShapeParams};
use std::time::Instant;

/// Median of `runs` timings of `f` in milliseconds.
pub fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// The CPU model from /proc/cpuinfo, if readable.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// Arguments of `bench body`.
#[derive(clap::Args)]
pub struct BenchBodyArgs {
    /// Points skinned in the LBS benchmark.
    #[arg(long, default_value_t = 40_000)]
    pub points: usize,
    /// Skinning-field resolution (voxels along the longest side).
    #[arg(long, default_value_t = 128)]
    pub field_resolution: usize,
}

/// Runs the body benchmarks and prints one JSON object.
pub fn run(args: BenchBodyArgs) -> Result<()> {
    let (points, field_resolution) = (args.points, args.field_resolution);
    avatar::check_gaussian_count(points, "--points")?;
    if !(8..=512).contains(&field_resolution) {
        anyhow::bail!("--field-resolution {field_resolution} is out of range 8..=512");
    }
    let t0 = Instant::now();
    let model = body::builtin::builtin().context("loading the built-in body")?;
    let load_ms = t0.elapsed().as_secs_f64() * 1e3;

    let shape = ShapeParams::Macro(MacroSliders {
        gender: 0.3,
        weight: 0.6,
        height: 0.55,
        ..Default::default()
    });
    let walk = body::motion::resolve_motion("walk", 30.0)?;
    let pose = walk.frame(walk.num_frames() / 3);
    let forward_ms = median_ms(50, || {
        let _ = std::hint::black_box(model.forward(&shape, &pose));
    });

    let shaped = model.shape(&shape)?;
    let samples = sample_surface(&shaped.vertices, &model.faces, |_| 1.0, points, 1);
    let pts: Vec<[f32; 3]> = samples
        .iter()
        .map(|s| surface_position(&shaped.vertices, &model.faces, s))
        .collect();
    let weights = surface_weights(&model.skin, &model.faces, &samples);
    let kin = body::kinematics::forward_kinematics(&shaped.joints, &model.parents, &pose)?;
    let mut out = vec![[0.0f32; 3]; pts.len()];
    let mut frames = vec![[0.0f32; 9]; pts.len()];
    let lbs_ms = median_ms(100, || {
        let _ = skin_points(&kin.skinning, &pts, &weights, &mut out);
    });
    let lbs_frames_ms = median_ms(100, || {
        let _ = skin_points_and_frames(&kin.skinning, &pts, &weights, &mut out, &mut frames);
    });
    let influences = weights.joints.len() as f64 / pts.len() as f64;
    // The same points with ~8 influences each (dense, SMPL-X-like weights): the harder case.
    let dense8: Vec<f32> = (0..pts.len())
        .flat_map(|i| (0..55).map(move |j| if (j + i) % 7 == 0 { 0.125 } else { 0.0 }))
        .collect();
    let weights8 = body::SkinWeights::from_dense(&dense8, 55, 0.0);
    let lbs8_ms = median_ms(100, || {
        let _ = skin_points_and_frames(&kin.skinning, &pts, &weights8, &mut out, &mut frames);
    });

    let cache = std::env::temp_dir().join(format!("forwardrobe-bench-{}", std::process::id()));
    let opts = FieldOptions {
        resolution: field_resolution,
        ..Default::default()
    };
    let t1 = Instant::now();
    let (field, cached) = field_for_body(model, &shape, &opts, Some(&cache))?;
    let build_ms = t1.elapsed().as_secs_f64() * 1e3;
    let load_field_ms = median_ms(5, || {
        let _ = std::hint::black_box(field_for_body(model, &shape, &opts, Some(&cache)));
    });
    let _ = std::fs::remove_dir_all(&cache);

    let json = serde_json::json!({
        "bench": "body",
        "threads": rayon::current_num_threads(),
        "cpu": cpu_model(),
        "builtin_load_ms": load_ms,
        "forward_builtin_ms": forward_ms,
        "forward_vertices": model.num_vertices(),
        "lbs_points": pts.len(),
        "lbs_mean_influences": influences,
        "lbs_ms": lbs_ms,
        "lbs_with_frames_ms": lbs_frames_ms,
        "lbs_dense_mean_influences": weights8.joints.len() as f64 / pts.len() as f64,
        "lbs_dense_with_frames_ms": lbs8_ms,
        "field_resolution": field_resolution,
        "field_dims": field.dims,
        "field_build_ms": build_ms,
        "field_build_was_cached": cached,
        "field_cache_load_ms": load_field_ms,
    });
    println!("{}", serde_json::to_string_pretty(&json)?);
    Ok(())
}
