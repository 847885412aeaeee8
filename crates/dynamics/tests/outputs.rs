//! Outputs of trained-looking (random) weights: bounded by the lambdas, and the plain-Rust
//! inference equals the burn forward.

mod common;

use burn::tensor::Device;
use dynamics::tensors::{to_vec, z_tensor};
use dynamics::{Dynamics, DynamicsConfig};

fn random_module(cfg: &DynamicsConfig, std: f32) -> Dynamics {
    let d = Dynamics::new(cfg, 1).unwrap();
    Dynamics::from_tensors(cfg, &common::perturbed(d.tensors(), std, 42)).unwrap()
}

#[test]
fn outputs_stay_within_their_bounds_for_random_weights() {
    let cfg = DynamicsConfig::default();
    let dynm = random_module(&cfg, 1.0);
    let body = common::body();
    let feats = common::asset(&body, 500, 4).with_sh_k(4).unwrap();
    let z: Vec<f32> = (0..500 * cfg.z_dim)
        .map(|i| ((i * 7) % 13) as f32 - 6.0)
        .collect();
    let r = dynm
        .residual(&feats, Some(&z), &common::window(&cfg, 20), &common::sem())
        .unwrap();
    let max = |v: &mut dyn Iterator<Item = f32>| v.fold(0.0f32, |m, x| m.max(x.abs()));
    let mx = max(&mut r.dx.iter().flatten().copied());
    assert!(mx <= cfg.lambda_x && mx > 0.1 * cfg.lambda_x, "dx max {mx}");
    assert!(max(&mut r.d_logit_opacity.iter().copied()) <= cfg.lambda_opacity);
    assert!(max(&mut r.d_log_scale.iter().flatten().copied()) <= cfg.lambda_scale);
    assert!(max(&mut r.d_rotation.iter().flatten().copied()) <= cfg.lambda_rot);
    assert!(max(&mut r.d_sh.iter().copied()) <= cfg.lambda_sh);
    for (i, chunk) in r.d_sh.chunks_exact(12).enumerate() {
        assert!(
            chunk[3..].iter().all(|&v| v == 0.0),
            "row {i}: only the DC slot changes"
        );
    }
    let (lo, hi) = r
        .shading_gain
        .iter()
        .fold((1.0f32, 0.0f32), |(lo, hi), &g| (lo.min(g), hi.max(g)));
    assert!(lo >= cfg.g_min && hi <= 1.0, "gain in [{lo}, {hi}]");
    assert!(lo < 0.999, "random weights should darken somewhere");
    assert!(r.dx.iter().flatten().all(|v| v.is_finite()));

    let skin = dynm.adapted_skin(&feats).unwrap();
    for i in 0..feats.len() {
        let s: f32 = skin.influences(i).map(|x| x.1).sum();
        assert!((s - 1.0).abs() < 1e-5);
        assert!(skin.influences(i).all(|(_, w)| (0.0..=1.0).contains(&w)));
    }
}

#[test]
fn g_min_one_removes_the_shading_branch() {
    // `forwardrobe train --no-shading`: with g_min = 1 the same random weights that darken
    // above give a gain of exactly 1, and nothing else changes.
    let cfg = DynamicsConfig::default();
    let off = DynamicsConfig {
        g_min: 1.0,
        ..cfg.clone()
    };
    let on = random_module(&cfg, 1.0);
    let unshaded = Dynamics::from_tensors(&off, on.tensors()).unwrap();
    let body = common::body();
    let feats = common::asset(&body, 300, 4).with_sh_k(4).unwrap();
    let w = common::window(&cfg, 20);
    let a = on.residual(&feats, None, &w, &common::sem()).unwrap();
    let b = unshaded.residual(&feats, None, &w, &common::sem()).unwrap();
    assert!(a.shading_gain.iter().any(|&g| g < 0.999));
    assert!(b.shading_gain.iter().all(|&g| g == 1.0));
    assert_eq!(a.dx, b.dx);
    assert_eq!(a.d_sh, b.d_sh);
}

#[test]
fn plain_rust_inference_equals_the_burn_forward() {
    let cfg = DynamicsConfig::default();
    let dynm = random_module(&cfg, 0.1);
    let body = common::body();
    let n = 257;
    let img: Vec<f32> = (0..cfg.img_dim).map(|i| (i as f32 * 0.37).sin()).collect();
    let feats = common::asset(&body, n, 5)
        .with_image_feature(img)
        .unwrap()
        .with_garment_mask(&vec![0.75; n])
        .unwrap();
    let z: Vec<f32> = (0..n * cfg.z_dim)
        .map(|i| (i as f32 * 0.11).cos())
        .collect();
    let win = common::window(&cfg, 0);
    let sem = common::sem();
    let r = dynm.residual(&feats, Some(&z), &win, &sem).unwrap();

    let dev = Device::flex();
    let t = feats.to_tensors(cfg.skin_eps, &dev);
    let out = dynm.module().forward(
        t.asset.clone(),
        z_tensor(Some(&z), n, cfg.z_dim, &dev).unwrap(),
        win.to_tensor(&dev),
        sem.to_tensor(&dev),
        t.image.clone(),
    );
    let close = |name: &str, burn: Vec<f32>, ours: Vec<f32>| {
        assert_eq!(burn.len(), ours.len(), "{name}");
        let e = burn
            .iter()
            .zip(&ours)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        eprintln!("{name}: max abs difference burn vs plain {e:.2e}");
        assert!(e < 1e-5, "{name}: max difference {e}");
    };
    close(
        "dx",
        to_vec(out.dx).unwrap(),
        r.dx.iter().flatten().copied().collect(),
    );
    close(
        "d_opacity",
        to_vec(out.d_opacity).unwrap(),
        r.d_logit_opacity.clone(),
    );
    close(
        "d_log_scale",
        to_vec(out.d_log_scale).unwrap(),
        r.d_log_scale.iter().flatten().copied().collect(),
    );
    close(
        "d_rot",
        to_vec(out.d_rot).unwrap(),
        r.d_rotation.iter().flatten().copied().collect(),
    );
    close("d_sh", to_vec(out.d_sh).unwrap(), r.d_sh.clone());
    close("gain", to_vec(out.gain).unwrap(), r.shading_gain.clone());

    let w = to_vec(dynm.module().skin_adapter(t.skin_in, t.log_w_hat)).unwrap();
    let skin = dynm.adapted_skin(&feats).unwrap();
    let mut ours = vec![0.0f32; n * 8];
    for i in 0..n {
        for (s, (_, wt)) in skin.influences(i).enumerate() {
            ours[i * 8 + s] = wt;
        }
    }
    close("skin", w, ours);

    let c = dynm.condition(&win, &sem, feats.image_feature()).unwrap();
    assert_eq!(c.len(), cfg.d_model);
}
