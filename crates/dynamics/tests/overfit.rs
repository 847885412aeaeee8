//! Gradients flow: a few hundred Adam steps fit dx to a fixed target on ~200 Gaussians, and the
//! surrogate-loss pattern (sum(grad * output)) of the trainer backpropagates.

mod common;

use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use dynamics::tensors::{to_vec, z_tensor};
use dynamics::{DynamicsConfig, GarmentDynamics};

#[test]
fn adam_fits_a_fixed_displacement_target() {
    let cfg = DynamicsConfig {
        d_model: 32,
        hidden: 48,
        motion_layers: 1,
        ..Default::default()
    };
    let dev = Device::flex().autodiff();
    let body = common::body();
    let n = 200;
    let feats = common::asset(&body, n, 3);
    let t = feats.to_tensors(cfg.skin_eps, &dev);
    let z = z_tensor(None, n, cfg.z_dim, &dev).unwrap();
    let win = common::window(&cfg, 15).to_tensor(&dev);
    let sem = common::sem().to_tensor(&dev);
    // Target: a smooth field of the normalised position, within the lambda_x bound.
    let target: Vec<f32> = feats
        .asset()
        .chunks_exact(dynamics::features::ASSET_DIM)
        .flat_map(|g| {
            [
                0.6 * (3.0 * g[1]).sin(),
                0.4 * (2.0 * g[0]).cos() - 0.2,
                0.5 * g[2] * 4.0,
            ]
            .map(|v: f32| cfg.lambda_x * v.clamp(-0.8, 0.8))
        })
        .collect();
    let target_t = Tensor::<2>::from_data(TensorData::new(target.clone(), [n, 3]), &dev);

    let mut model = GarmentDynamics::new(&cfg, 9, &dev).unwrap();
    let mut optim = AdamConfig::new().with_epsilon(1e-8).init();
    let mse = |m: &GarmentDynamics| {
        let out = m.forward(t.asset.clone(), z.clone(), win.clone(), sem.clone(), None);
        (out.dx - target_t.clone()).square().mean()
    };
    let first = to_vec(mse(&model).reshape([1, 1])).unwrap()[0];
    let mut last = first;
    for step in 0..300 {
        let loss = mse(&model);
        last = to_vec(loss.clone().reshape([1, 1])).unwrap()[0];
        let grads = loss.backward();
        let gp = GradientsParams::from_grads(grads, &model);
        let lr = if step < 200 { 3e-3 } else { 1e-3 };
        model = optim.step(lr, model, gp);
    }
    eprintln!("overfit: mse {first:.3e} -> {last:.3e}");
    assert!(last.is_finite());
    assert!(last < first * 0.05, "loss {first} -> {last}");

    // Surrogate loss: d/d(params) of sum(g * outputs) for given upstream gradients g.
    let out = model.forward(t.asset.clone(), z.clone(), win.clone(), sem.clone(), None);
    let g = Tensor::<2>::ones([n, 1], &dev);
    let surrogate = (out.gain * g.clone()).sum() + (out.d_sh * 0.5).sum() + (out.dx * 2.0).sum();
    let grads = surrogate.backward();
    let gw = model
        .gauss_head
        .weight
        .val()
        .grad(&grads)
        .expect("head gradient");
    assert!(to_vec(gw).unwrap().iter().any(|v| *v != 0.0));

    // The skinning adapter also receives gradients (zero-initialised last layer).
    let w = model.skin_adapter(t.skin_in.clone(), t.log_w_hat.clone());
    let pick = Tensor::<2>::from_data(
        TensorData::new(
            (0..n * 8).map(|i| (i % 8) as f32).collect::<Vec<f32>>(),
            [n, 8],
        ),
        &dev,
    );
    let grads = (w * pick).sum().backward();
    let gs = model
        .skin_out
        .weight
        .val()
        .grad(&grads)
        .expect("skin gradient");
    assert!(to_vec(gs).unwrap().iter().any(|v| *v != 0.0));
}
