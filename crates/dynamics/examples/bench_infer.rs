//! Per-frame cost of the Garment Dynamic Module on 15,000 garment Gaussians (2 threads):
//! motion window + condition + per-Gaussian MLP + residual assembly, after the per-asset
//! `prepare`. Also times `prepare`, the skinning adapter and the burn forward for comparison.
//!
//! `cargo run --release -p dynamics --example bench_infer [-- N THREADS FRAMES]`

use std::time::Instant;

use avatar::canonical::CanonicalBody;
use body::{Pose, ShapeParams, SkinWeights};
use burn::tensor::Device;
use common::SplitMix64;
use dynamics::{AssetFeatures, Dynamics, DynamicsConfig, MotionWindow, SemanticCode};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let n = args.first().copied().unwrap_or(15_000);
    let threads = args.get(1).copied().unwrap_or(2);
    let frames = args.get(2).copied().unwrap_or(60);
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()?;

    let model = body::builtin::builtin()?;
    let body = CanonicalBody::new(model, &ShapeParams::Neutral)?;
    let mut r = SplitMix64::scrambled(1);
    let nv = body.da.vertices.len();
    let mut means = Vec::with_capacity(n);
    let mut skin = SkinWeights {
        offsets: vec![0],
        joints: Vec::new(),
        weights: Vec::new(),
    };
    for _ in 0..n {
        let v = (r.next_u64() as usize) % nv;
        means.push(body.da.vertices[v]);
        for (j, w) in model.skin.influences(v) {
            skin.joints.push(j as u16);
            skin.weights.push(w);
        }
        skin.offsets.push(skin.joints.len() as u32);
    }
    let ls = vec![[-5.0f32; 3]; n];
    let op = vec![2.0f32; n];
    let dc = vec![[0.3f32; 3]; n];
    let feats = AssetFeatures::new(&means, &ls, &op, &dc, &skin, &body)?.with_sh_k(16)?;

    let cfg = DynamicsConfig::default();
    let d0 = Dynamics::new(&cfg, 3)?;
    // Perturb the zero heads so every branch does real work.
    let mut t = d0.tensors().clone();
    for v in t.values_mut().flat_map(|t| t.values.iter_mut()) {
        *v += 0.05 * r.normal();
    }
    let dynm = Dynamics::from_tensors(&cfg, &t)?;
    println!("parameters: {}", dynm.num_params());

    let poses: Vec<Pose> = (0..frames + 10)
        .map(|i| {
            let mut p = Pose::rest();
            let s = (i as f32 * 0.2).sin();
            p.axis_angle[1] = [0.5 * s, 0.0, 0.1];
            p.axis_angle[2] = [-0.5 * s, 0.0, -0.1];
            p.translation = [0.0, 0.0, 0.03 * i as f32];
            p
        })
        .collect();
    let z = vec![0.1f32; n * cfg.z_dim];
    let sem = SemanticCode::from_description(&avatar::animate::fixture::skirt_description());

    let t0 = Instant::now();
    let prep = dynm.prepare(&feats, Some(&z))?;
    let prep_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t0 = Instant::now();
    let skin = dynm.adapted_skin(&feats)?;
    let skin_ms = t0.elapsed().as_secs_f64() * 1e3;
    assert_eq!(skin.num_points(), n);

    let mut per_frame = Vec::new();
    let mut cond_ms = Vec::new();
    for f in 0..frames {
        let t0 = Instant::now();
        let win = MotionWindow::new(&poses, f + 5, 30.0, &cfg)?;
        let t1 = Instant::now();
        let _ = dynm.condition(&win, &sem, None)?;
        cond_ms.push(t1.elapsed().as_secs_f64() * 1e3);
        let res = dynm.residual_prepared(&prep, &win, &sem)?;
        per_frame.push(t0.elapsed().as_secs_f64() * 1e3);
        assert_eq!(res.dx.len(), n);
    }

    let dev = Device::flex();
    let tens = feats.to_tensors(cfg.skin_eps, &dev);
    let zt = dynamics::tensors::z_tensor(Some(&z), n, cfg.z_dim, &dev)?;
    let mut burn_ms = Vec::new();
    for f in 0..5 {
        let win = MotionWindow::new(&poses, f + 5, 30.0, &cfg)?;
        let t0 = Instant::now();
        let out = dynm.module().forward(
            tens.asset.clone(),
            zt.clone(),
            win.to_tensor(&dev),
            sem.to_tensor(&dev),
            None,
        );
        let _ = dynamics::tensors::to_vec(out.dx)?;
        burn_ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }

    println!("garment Gaussians: {n}, threads: {threads}, frames: {frames}");
    println!("prepare (once per asset):       {prep_ms:8.2} ms");
    println!("adapted_skin (once per asset):  {skin_ms:8.2} ms");
    println!(
        "condition c_t (per frame):      {:8.3} ms (median)",
        median(cond_ms)
    );
    println!(
        "residual per frame, all-in:     {:8.2} ms (median)",
        median(per_frame.clone())
    );
    println!(
        "  min / max:                    {:8.2} / {:.2} ms",
        per_frame.iter().copied().fold(f64::INFINITY, f64::min),
        per_frame.iter().copied().fold(0.0, f64::max)
    );
    println!(
        "burn forward (flex), per frame: {:8.2} ms (median of 5)",
        median(burn_ms)
    );
    Ok(())
}
