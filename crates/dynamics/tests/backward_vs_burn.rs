//! The plain-Rust training passes of the per-Gaussian MLP and the skinning adapter
//! (`dynamics::infer::backward`) against burn's autodiff of the module's own forward: the
//! same outputs, and the same gradients of a loss sum(output * G) for random weights and
//! random upstream gradients G.

mod common;

use ::common::SplitMix64;
use burn::tensor::{Device, Tensor, TensorData};
use dynamics::features::TOP_K;
use dynamics::infer::InferModel;
use dynamics::model::RAW_DIM;
use dynamics::tensors::{to_vec, z_tensor};
use dynamics::weights::{export, import};
use dynamics::{DynamicsConfig, GarmentDynamics};

/// Gaussians of the test asset: two full chunks of the backward and a partial one.
const N: usize = 600;

fn random(seed: u64, n: usize, scale: f32) -> Vec<f32> {
    let mut r = SplitMix64::scrambled(seed);
    (0..n).map(|_| scale * r.range(-1.0, 1.0)).collect()
}

fn tensor(values: Vec<f32>, cols: usize, dev: &Device) -> Tensor<2> {
    let rows = values.len() / cols;
    Tensor::from_data(TensorData::new(values, [rows, cols]), dev)
}

/// The gradient burn retained for a parameter's tensor, as values.
fn grad<const D: usize>(t: &Tensor<D>, grads: &burn::tensor::Gradients) -> Vec<f32> {
    let g = t.grad(grads).expect("the parameter has a gradient");
    g.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .expect("gradient values")
}

/// `ours` equals `burn`'s within float32 rounding: both sum the same products over the
/// Gaussians in another order and use exps that differ by a few ulp (the fast exp against
/// the standard one), so each entry may differ by a few 1e-7 of the largest magnitude summed
/// into it, times the 600 Gaussians' partial sums; 2e-4 of the tensor's largest entry bounds
/// that with room.
fn assert_close(what: &str, ours: &[f32], burn: &[f32]) {
    assert_eq!(ours.len(), burn.len(), "{what}: lengths");
    let scale = burn.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    assert!(scale > 0.0, "{what}: burn's gradient is all zero");
    let worst = ours
        .iter()
        .zip(burn)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    println!("{what}: max |ours - burn| {worst:.3e} of max |burn| {scale:.3e}");
    assert!(worst <= 2e-4 * scale, "{what}: {worst} > 2e-4 x {scale}");
}

#[test]
fn mlp_and_skin_gradients_equal_burns_autodiff() {
    check_against_burn(&DynamicsConfig::default());
}

#[test]
fn gradients_equal_burns_with_the_gain_held_at_one() {
    // `train --no-shading` sets g_min = 1: the lower clamp then sits at the bound wherever
    // rho <= 0, where burn's clamp still passes the gradient.
    check_against_burn(&DynamicsConfig {
        g_min: 1.0,
        ..DynamicsConfig::default()
    });
}

fn check_against_burn(cfg: &DynamicsConfig) {
    let cfg = cfg.clone();
    let dev = Device::flex().autodiff();
    let base = GarmentDynamics::new(&cfg, 1, &dev).expect("module");
    // Every weight perturbed, so the zero-initialised heads pass gradients back.
    let tensors = common::perturbed(&export(&base).expect("export"), 0.3, 9);
    let model = import(base, &tensors).expect("import");
    let infer = InferModel::from_tensors(&cfg, &tensors).expect("plain weights");
    let body = common::body();
    let feats = common::asset(&body, N, 4);
    let inputs = feats.to_tensors(cfg.skin_eps, &dev);

    // burn: the module's forward, and sum(output * G) + sum(rho * G_rho) backward.
    let motion = common::window(&cfg, 20).to_tensor(&dev);
    let sem = common::sem().to_tensor(&dev);
    let cond = model.condition(motion, sem, None);
    let film = model.film.forward(cond.clone());
    let z = z_tensor(None, N, cfg.z_dim, &dev).expect("z");
    let raw = model.raw_from_base(model.gaussian_base(inputs.asset.clone(), z), cond);
    let out = model.bounds.apply(raw);
    let g_out = random(11, N * RAW_DIM, 1.0);
    let g_rho = random(12, N, 1.0);
    let col = |from: usize, cols: usize| -> Vec<f32> {
        g_out
            .chunks_exact(RAW_DIM)
            .flat_map(|r| r[from..from + cols].iter().copied())
            .collect()
    };
    let terms = [
        (out.dx.clone(), col(0, 3), 3),
        (out.d_opacity.clone(), col(3, 1), 1),
        (out.d_log_scale.clone(), col(4, 3), 3),
        (out.d_rot.clone(), col(7, 4), 4),
        (out.d_sh.clone(), col(11, 3), 3),
        (out.gain.clone(), col(14, 1), 1),
        (out.rho.clone(), g_rho.clone(), 1),
    ];
    let mut loss: Option<Tensor<1>> = None;
    for (o, g, cols) in terms {
        let s = (o * tensor(g, cols, &dev)).sum();
        loss = Some(match loss {
            Some(l) => l + s,
            None => s,
        });
    }
    let grads = loss.expect("terms").backward();

    // Ours: the same forward from the FiLM vector, then the backward.
    let film_v = to_vec(film).expect("film");
    let prep = infer.prepare(&feats, None).expect("prepare");
    let fwd = infer.mlp_forward(&prep, &film_v).expect("forward");
    let mut burn_bounded = vec![0.0f32; N * RAW_DIM];
    let put = |dst: &mut [f32], t: &Tensor<2>, from: usize, cols: usize| {
        for (i, v) in to_vec(t.clone()).expect("values").chunks(cols).enumerate() {
            dst[i * RAW_DIM + from..i * RAW_DIM + from + cols].copy_from_slice(v);
        }
    };
    put(&mut burn_bounded, &out.dx, 0, 3);
    put(&mut burn_bounded, &out.d_opacity, 3, 1);
    put(&mut burn_bounded, &out.d_log_scale, 4, 3);
    put(&mut burn_bounded, &out.d_rot, 7, 4);
    put(&mut burn_bounded, &out.d_sh, 11, 3);
    put(&mut burn_bounded, &out.gain, 14, 1);
    assert_close("bounded outputs", &fwd.bounded, &burn_bounded);
    assert_close("rho", &fwd.rho, &to_vec(out.rho.clone()).expect("rho"));
    let g = infer
        .mlp_backward(&prep, feats.asset(), &fwd, &g_out, &g_rho)
        .expect("backward");
    // The local features z are zero: only the asset rows of the first layer get a gradient.
    let asset_rows = dynamics::features::ASSET_DIM * cfg.hidden;
    let w_in = grad(&model.gauss_in.weight.val(), &grads);
    assert!(w_in[asset_rows..].iter().all(|&v| v == 0.0));
    assert_close("gauss_in.weight", &g.gauss_in.weight, &w_in);
    assert_close(
        "gauss_in.bias",
        &g.gauss_in.bias,
        &grad(&model.gauss_in.bias.as_ref().expect("bias").val(), &grads),
    );
    assert_close(
        "gauss_mid.weight",
        &g.gauss_mid.weight,
        &grad(&model.gauss_mid.weight.val(), &grads),
    );
    assert_close(
        "gauss_mid.bias",
        &g.gauss_mid.bias,
        &grad(&model.gauss_mid.bias.as_ref().expect("bias").val(), &grads),
    );
    assert_close(
        "gauss_head.weight",
        &g.gauss_head.weight,
        &grad(&model.gauss_head.weight.val(), &grads),
    );
    assert_close(
        "gauss_head.bias",
        &g.gauss_head.bias,
        &grad(&model.gauss_head.bias.as_ref().expect("bias").val(), &grads),
    );
    // The FiLM layer's output is cond W + b, so its bias gradient is the FiLM vector's.
    assert_close(
        "film (bias gradient)",
        &g.film,
        &grad(&model.film.bias.as_ref().expect("bias").val(), &grads),
    );

    // The skinning adapter: sum(w * G_w) + sum(delta * G_delta).
    let w = model.skin_adapter(inputs.skin_in.clone(), inputs.log_w_hat.clone());
    let delta = model.skin_logit_delta(inputs.skin_in.clone());
    let g_w = random(13, N * TOP_K, 1.0);
    let g_d = random(14, N * TOP_K, 1.0);
    let loss = (w.clone() * tensor(g_w.clone(), TOP_K, &dev)).sum()
        + (delta.clone() * tensor(g_d.clone(), TOP_K, &dev)).sum();
    let grads = loss.backward();
    let sf = infer.skin_forward(&feats, cfg.skin_eps);
    assert_close("skin weights", &sf.weights, &to_vec(w).expect("w"));
    assert_close("skin delta", &sf.delta, &to_vec(delta).expect("delta"));
    let sg = infer
        .skin_backward(&feats, &sf, &g_w, &g_d)
        .expect("skin backward");
    for (name, ours, layer) in [
        ("skin_in", &sg.skin_in, &model.skin_in),
        ("skin_mid", &sg.skin_mid, &model.skin_mid),
        ("skin_out", &sg.skin_out, &model.skin_out),
    ] {
        assert_close(
            &format!("{name}.weight"),
            &ours.weight,
            &grad(&layer.weight.val(), &grads),
        );
        assert_close(
            &format!("{name}.bias"),
            &ours.bias,
            &grad(&layer.bias.as_ref().expect("bias").val(), &grads),
        );
    }
}

#[test]
fn the_backward_is_the_same_bits_for_any_thread_count() {
    let cfg = DynamicsConfig::default();
    let dev = Device::flex();
    let base = GarmentDynamics::new(&cfg, 1, &dev).expect("module");
    let tensors = common::perturbed(&export(&base).expect("export"), 0.3, 9);
    let infer = InferModel::from_tensors(&cfg, &tensors).expect("plain weights");
    let feats = common::asset(&common::body(), N, 5);
    let film = random(15, 4 * cfg.hidden, 0.5);
    let g_out = random(16, N * RAW_DIM, 1.0);
    let g_rho = random(17, N, 1.0);
    let g_w = random(18, N * TOP_K, 1.0);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let prep = infer.prepare(&feats, None).expect("prepare");
            let fwd = infer.mlp_forward(&prep, &film).expect("forward");
            let g = infer
                .mlp_backward(&prep, feats.asset(), &fwd, &g_out, &g_rho)
                .expect("backward");
            let sf = infer.skin_forward(&feats, cfg.skin_eps);
            let sg = infer
                .skin_backward(&feats, &sf, &g_w, &g_w)
                .expect("skin backward");
            (fwd.bounded.clone(), g, sf.weights, sg)
        })
    };
    let one = run(1);
    let three = run(3);
    assert!(one.0 == three.0 && one.1 == three.1 && one.2 == three.2 && one.3 == three.3);
}

#[test]
fn conditions_of_several_windows_equal_each_windows_own() {
    // A training step fuses the windows of t, t-1 and t-2 in one graph (block-diagonal
    // attention): the same condition vectors as one window at a time, and the same gradients.
    let cfg = DynamicsConfig::default();
    let dev = Device::flex().autodiff();
    let base = GarmentDynamics::new(&cfg, 1, &dev).expect("module");
    let tensors = common::perturbed(&export(&base).expect("export"), 0.3, 9);
    let model = import(base, &tensors).expect("import");
    let windows = || {
        [20usize, 19, 18]
            .map(|t| common::window(&cfg, t).to_tensor(&dev))
            .to_vec()
    };
    let sem = || common::sem().to_tensor(&dev);
    let img = || Some(tensor(random(31, cfg.img_dim, 1.0), cfg.img_dim, &dev));
    let batched = model.conditions(windows(), sem(), img());
    let g = random(32, 3 * cfg.d_model, 1.0);
    let loss = (batched.clone() * tensor(g.clone(), cfg.d_model, &dev)).sum();
    let grads_b = loss.backward();
    let mut one_by_one = Vec::new();
    let mut loss: Option<Tensor<1>> = None;
    for (f, w) in windows().into_iter().enumerate() {
        let c = model.condition(w, sem(), img());
        one_by_one.extend(to_vec(c.clone()).expect("c"));
        let gf = g[f * cfg.d_model..(f + 1) * cfg.d_model].to_vec();
        let s = (c * tensor(gf, cfg.d_model, &dev)).sum();
        loss = Some(match loss {
            Some(l) => l + s,
            None => s,
        });
    }
    let grads_1 = loss.expect("three").backward();
    // The masked scores' softmax weights are exactly 0; the sums over more (zero) terms
    // and the longer products change only the float32 rounding.
    assert_close("conditions", &to_vec(batched).expect("b"), &one_by_one);
    for (name, t) in [
        ("motion_embed.weight", model.motion_embed.weight.val()),
        (
            "motion_blocks.0.qkv.weight",
            model.motion_blocks[0].qkv.weight.val(),
        ),
        (
            "fusion_blocks.0.fc1.weight",
            model.fusion_blocks[0].fc1.weight.val(),
        ),
        ("img_embed.weight", model.img_embed.weight.val()),
        ("motion_pos", model.motion_pos.val()),
    ] {
        assert_close(name, &grad(&t, &grads_b), &grad(&t, &grads_1));
    }
}
