//! `forwardrobe bench render`: rasterizer timings on an avatar-shaped scene, printed as JSON.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use render::scene::{front_camera, sample_surface_cloud};
use render::{backward, render, render_colors, Camera, GaussianCloud, RenderOptions};
use serde_json::json;

/// Arguments of `bench render`.
#[derive(clap::Args)]
pub struct BenchRenderArgs {
    /// Repetitions per timed configuration (median reported).
    #[arg(long, default_value_t = 21)]
    pub reps: usize,
    /// Repetitions of the naive per-pixel reference.
    #[arg(long, default_value_t = 3)]
    pub naive_reps: usize,
    /// Skip the resolution and count scalings.
    #[arg(long)]
    pub quick: bool,
    /// Also write the main scene's render to this PNG.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Also write the main scene as `scene.ply` and its camera as `camera.json` into this folder
    /// (for timing other builds on exactly the same input).
    #[arg(long)]
    pub dump: Option<PathBuf>,
}

/// Median wall time of `reps` calls of `f`, in milliseconds.
fn median_ms(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// The avatar-shaped scene: `n` Gaussians on the built-in body's surface (neutral shape, rest
/// pose), shifted so the feet stand at y = 0 in front of [`front_camera`].
pub fn bench_scene(n: usize) -> Result<GaussianCloud> {
    let model = body::builtin::builtin()?;
    let mut v = model.shape(&body::ShapeParams::Neutral)?.vertices;
    let floor = model
        .faces
        .iter()
        .flatten()
        .map(|&i| v[i as usize][1])
        .fold(f32::INFINITY, f32::min);
    for p in &mut v {
        p[1] -= floor;
    }
    Ok(sample_surface_cloud(&v, &model.faces, n, 7)?)
}

/// Forward and backward medians for one scene and camera.
fn time_pair(cloud: &GaussianCloud, cam: &Camera, reps: usize) -> Result<(f64, f64, usize)> {
    let opts = RenderOptions::default();
    let out = render(cloud, cam, &opts)?;
    let npx = (cam.width * cam.height) as usize;
    // A fixed, non-trivial loss: L = sum(rgb * w) + sum(alpha * w').
    let wr: Vec<f32> = (0..npx * 3)
        .map(|i| ((i * 7919) % 101) as f32 / 101.0 - 0.5)
        .collect();
    let wa: Vec<f32> = (0..npx)
        .map(|i| ((i * 104729) % 97) as f32 / 97.0 - 0.5)
        .collect();
    let fwd = median_ms(reps, || {
        let _ = std::hint::black_box(render(cloud, cam, &opts));
    });
    let bwd = median_ms(reps, || {
        let _ = std::hint::black_box(backward(cloud, cam, &out.state, &wr, &wa));
    });
    Ok((fwd, bwd, out.state.n_intersections()))
}

/// Runs the benchmark and prints one JSON object.
pub fn run(a: BenchRenderArgs) -> Result<()> {
    let threads = rayon::current_num_threads();
    let cloud = bench_scene(40_000)?;
    let cam = front_camera(512, 512)?;
    let opts = RenderOptions::default();
    let warm = render(&cloud, &cam, &opts)?;
    if let Some(p) = &a.png {
        pipeline::images::save_png(p, &warm.rgb)?;
    }
    if let Some(d) = &a.dump {
        std::fs::create_dir_all(d)?;
        render::write_ply(&d.join("scene.ply"), &cloud)?;
        cam.save(&d.join("camera.json"))?;
    }
    let (forward_ms, backward_ms, isects) = time_pair(&cloud, &cam, a.reps)?;
    let colors: Vec<f32> = warm.state.colors().iter().flatten().copied().collect();
    let forward_colors_ms = median_ms(a.reps, || {
        let _ = std::hint::black_box(render_colors(&cloud, &colors, &cam, &opts));
    });
    let naive_ms = median_ms(a.naive_reps, || {
        let _ = std::hint::black_box(render::naive::render_naive(&cloud, &cam, [0.0; 3]));
    });
    let mut res_scaling = Vec::new();
    let mut count_scaling = Vec::new();
    if !a.quick {
        for r in [128u32, 256, 512, 1024] {
            let c = front_camera(r, r)?;
            let (f, b, _) = time_pair(&cloud, &c, a.reps)?;
            res_scaling.push(json!({"resolution": r, "forward_ms": f, "backward_ms": b}));
        }
        for n in [10_000usize, 40_000, 160_000] {
            let s = bench_scene(n)?;
            let (f, b, _) = time_pair(&s, &cam, a.reps)?;
            count_scaling.push(json!({"gaussians": n, "forward_ms": f, "backward_ms": b}));
        }
    }
    let report = json!({
        "threads": threads,
        "scene": {"gaussians": cloud.len(), "width": 512, "height": 512, "sh_degree": cloud.sh_degree,
                  "intersections": isects},
        "reps": a.reps,
        "forward_ms": forward_ms,
        "backward_ms": backward_ms,
        "forward_colors_ms": forward_colors_ms,
        "naive_forward_ms": naive_ms,
        "naive_speedup": naive_ms / forward_ms,
        "resolution_scaling": res_scaling,
        "count_scaling": count_scaling,
    });
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
