//! Determinism across thread counts, equality with the naive renderer, and hostile inputs.

mod common;

use common::{loss_weights, random_scene};
use render::naive::render_naive;
use render::scene::{front_camera, procedural_humanoid, sample_surface_cloud};
use render::{backward, render, Gradients, RenderOptions};

fn grads_with_threads(k: usize) -> (Vec<f32>, Gradients) {
    let (v, f) = procedural_humanoid();
    let cloud = sample_surface_cloud(&v, &f, 3000, 3).unwrap();
    let cam = front_camera(96, 96).unwrap();
    let (wr, wa) = loss_weights(96 * 96, 4);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(k)
        .build()
        .unwrap();
    pool.install(|| {
        let out = render(&cloud, &cam, &RenderOptions::default()).unwrap();
        let g = backward(&cloud, &cam, &out.state, &wr, &wa).unwrap();
        (out.rgb.data, g)
    })
}

#[test]
fn bit_identical_across_thread_counts() {
    let (rgb1, g1) = grads_with_threads(1);
    let (rgb2, g2) = grads_with_threads(2);
    let (rgb3, g3) = grads_with_threads(3);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&rgb1), bits(&rgb2));
    assert_eq!(bits(&rgb1), bits(&rgb3));
    for (a, b) in [(&g1, &g2), (&g1, &g3)] {
        let fl = |g: &Gradients| {
            let mut v: Vec<f32> = g.means.iter().flatten().copied().collect();
            v.extend(g.quats.iter().flatten());
            v.extend(g.log_scales.iter().flatten());
            v.extend(&g.logit_opacities);
            v.extend(&g.sh);
            v.extend(&g.colors);
            bits(&v)
        };
        assert_eq!(fl(a), fl(b), "gradients differ between thread counts");
    }
    assert!(
        g1.means.iter().flatten().any(|v| *v != 0.0),
        "gradients are all zero"
    );
}

#[test]
fn tiled_equals_naive_reference() {
    for seed in [11u64, 12] {
        let (cloud, cam) = random_scene(150, 2, seed, 70, 50);
        let bg = [0.1, 0.5, 0.9];
        let out = render(
            &cloud,
            &cam,
            &RenderOptions {
                background: bg,
                ..Default::default()
            },
        )
        .unwrap();
        let (rgb, alpha) = render_naive(&cloud, &cam, bg).unwrap();
        // Same per-pixel operations in the same order: bit-identical.
        assert_eq!(out.rgb.data, rgb.data);
        assert_eq!(out.alpha.data, alpha.data);
    }
}

/// Mean, quaternion, log-scales, logit opacity of one test splat.
type Params = ([f32; 3], [f32; 4], [f32; 3], f32);

#[test]
fn hostile_parameters_are_skipped_without_nan() {
    let (mut cloud, cam) = random_scene(40, 1, 21, 64, 48);
    let good = render(&cloud, &cam, &RenderOptions::default()).unwrap();
    let n0 = cloud.len();
    let bad: [Params; 10] = [
        ([f32::NAN, 0.0, 3.0], [1.0, 0.0, 0.0, 0.0], [-3.0; 3], 1.0),
        (
            [0.0, f32::INFINITY, 3.0],
            [1.0, 0.0, 0.0, 0.0],
            [-3.0; 3],
            1.0,
        ),
        ([0.0, 0.0, 3.0], [0.0, 0.0, 0.0, 0.0], [-3.0; 3], 1.0),
        ([0.0, 0.0, 3.0], [f32::NAN, 0.0, 0.0, 0.0], [-3.0; 3], 1.0),
        ([0.0, 0.0, 3.0], [1e-30, 0.0, 0.0, 0.0], [-3.0; 3], 1.0),
        ([0.0, 0.0, 3.0], [1.0, 0.0, 0.0, 0.0], [200.0; 3], 1.0),
        (
            [0.0, 0.0, 3.0],
            [1.0, 0.0, 0.0, 0.0],
            [f32::NAN, 0.0, 0.0],
            1.0,
        ),
        (
            [0.0, 0.0, 3.0],
            [1.0, 0.0, 0.0, 0.0],
            [f32::NEG_INFINITY; 3],
            1.0,
        ),
        ([0.0, 0.0, 3.0], [1.0, 0.0, 0.0, 0.0], [-3.0; 3], f32::NAN),
        ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [-3.0; 3], 1.0),
    ];
    let k3 = cloud.sh_k() * 3;
    for (m, q, s, o) in bad {
        cloud.push(m, q, s, o, &vec![0.5; k3]).unwrap();
    }
    // NaN SH on an otherwise valid splat.
    let mut sh = vec![0.5; k3];
    sh[0] = f32::NAN;
    cloud
        .push([0.0, 0.0, 3.0], [1.0, 0.0, 0.0, 0.0], [-3.0; 3], 1.0, &sh)
        .unwrap();
    let out = render(&cloud, &cam, &RenderOptions::default()).unwrap();
    assert!(out
        .rgb
        .data
        .iter()
        .chain(&out.alpha.data)
        .all(|v| v.is_finite()));
    for i in n0..cloud.len() {
        if i == n0 + 4 || i == n0 + 7 {
            continue; // a tiny quaternion is still a rotation; a zero scale is a valid (filtered) point
        }
        assert_eq!(
            out.state.radii()[i],
            [0, 0],
            "hostile splat {} not skipped",
            i - n0
        );
    }
    let (wr, wa) = loss_weights(64 * 48, 1);
    let g = backward(&cloud, &cam, &out.state, &wr, &wa).unwrap();
    let all = g
        .means
        .iter()
        .flatten()
        .chain(g.quats.iter().flatten())
        .chain(g.log_scales.iter().flatten());
    assert!(all
        .chain(&g.logit_opacities)
        .chain(&g.sh)
        .all(|v| v.is_finite()));
    // Without the two valid-but-odd splats the hostile ones change nothing at all.
    let mut only_bad = cloud.clone();
    for i in [n0 + 7, n0 + 4] {
        only_bad.means.remove(i);
        only_bad.quats.remove(i);
        only_bad.log_scales.remove(i);
        only_bad.logit_opacities.remove(i);
        only_bad.sh.drain(i * k3..(i + 1) * k3);
    }
    let out2 = render(&only_bad, &cam, &RenderOptions::default()).unwrap();
    assert_eq!(good.rgb.data, out2.rgb.data);
}

#[test]
fn shape_errors_are_reported() {
    let (mut cloud, cam) = random_scene(5, 1, 2, 16, 16);
    cloud.quats.pop();
    let e = render(&cloud, &cam, &RenderOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("quats"), "{e}");
    let (cloud, cam) = random_scene(5, 1, 2, 16, 16);
    let out = render(&cloud, &cam, &RenderOptions::default()).unwrap();
    let e = backward(&cloud, &cam, &out.state, &[0.0; 3], &[0.0; 256])
        .unwrap_err()
        .to_string();
    assert!(e.contains("dl_drgb"), "{e}");
    let e = render::render_colors(&cloud, &[0.0; 4], &cam, &RenderOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("colors"), "{e}");
}
