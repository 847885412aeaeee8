//! An untrained module is plain LBS: zero residuals, unit gain, unchanged skinning; and a seed
//! fixes the weights.

mod common;

use body::Pose;
use dynamics::{AssetFeatures, Dynamics, DynamicsConfig};

#[test]
fn zero_initialised_module_gives_no_residual_and_unit_gain() {
    let body = common::body();
    let cfg = DynamicsConfig::default();
    let dynm = Dynamics::new(&cfg, 7).unwrap();
    let feats = common::asset(&body, 300, 1).with_sh_k(16).unwrap();
    let r = dynm
        .residual(&feats, None, &common::window(&cfg, 12), &common::sem())
        .unwrap();
    assert_eq!(r.dx.len(), 300);
    assert_eq!(r.d_sh.len(), 300 * 16 * 3);
    assert!(r.dx.iter().flatten().all(|&v| v == 0.0));
    assert!(r.d_logit_opacity.iter().all(|&v| v == 0.0));
    assert!(r.d_log_scale.iter().flatten().all(|&v| v == 0.0));
    assert!(r.d_rotation.iter().flatten().all(|&v| v == 0.0));
    assert!(r.d_sh.iter().all(|&v| v == 0.0));
    assert!(
        r.shading_gain.iter().all(|&g| g == 1.0),
        "gain must be exactly 1"
    );
}

#[test]
fn zero_initialised_skin_adapter_returns_the_input_weights() {
    let body = common::body();
    let cfg = DynamicsConfig::default();
    let dynm = Dynamics::new(&cfg, 3).unwrap();
    let feats = common::asset(&body, 400, 2);
    let skin = dynm.adapted_skin(&feats).unwrap();
    assert_eq!(skin.num_points(), 400);
    for i in 0..400 {
        let got: Vec<(usize, f32)> = skin.influences(i).collect();
        let k = feats.top_count()[i] as usize;
        assert_eq!(got.len(), k);
        for (s, (j, w)) in got.iter().enumerate() {
            assert_eq!(*j, feats.top_joints()[i * 8 + s] as usize);
            let want = feats.top_weights()[i * 8 + s];
            assert!((w - want).abs() < 1e-5, "row {i} slot {s}: {w} vs {want}");
        }
        let sum: f32 = got.iter().map(|x| x.1).sum();
        assert!((sum - 1.0).abs() < 1e-5);
    }
}

#[test]
fn untrained_module_animates_exactly_like_plain_lbs() {
    let model = body::builtin::builtin().unwrap();
    let av = avatar::animate::fixture::skirt_avatar(model, 3000, true).unwrap();
    let mut anim = avatar::Animator::new(model, &av, &avatar::AnimatorOptions::full()).unwrap();
    let feats = AssetFeatures::from_animator(&anim).unwrap();
    assert_eq!(feats.len(), anim.num_garment());
    assert!(!feats.is_empty());
    let cfg = DynamicsConfig::default();
    let dynm = Dynamics::new(&cfg, 11).unwrap();
    let poses = common::motion(20);
    let win = dynamics::MotionWindow::new(&poses, 5, 30.0, &cfg).unwrap();
    let r = dynm.residual(&feats, None, &win, &common::sem()).unwrap();
    let plain = anim.frame(&poses[5], None).unwrap();
    let dyn_frame = anim.frame(&poses[5], Some(&r)).unwrap();
    assert_eq!(plain.means, dyn_frame.means);
    assert_eq!(plain.quats, dyn_frame.quats);
    assert_eq!(plain.sh, dyn_frame.sh);
    assert_eq!(plain.log_scales, dyn_frame.log_scales);
    assert_eq!(plain.logit_opacities, dyn_frame.logit_opacities);

    // The adapted garment skinning of an untrained adapter changes nothing either.
    let skin = dynm.adapted_skin(&feats).unwrap();
    anim.set_garment_skin(skin).unwrap();
    let again = anim.frame(&poses[5], Some(&r)).unwrap();
    for (a, b) in plain.means.iter().zip(&again.means) {
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() < 1e-4, "{a:?} vs {b:?}");
        }
    }
    let _ = Pose::rest();
}

#[test]
fn a_seed_fixes_the_weights() {
    let cfg = DynamicsConfig::default();
    let a = Dynamics::new(&cfg, 5).unwrap();
    let b = Dynamics::new(&cfg, 5).unwrap();
    let c = Dynamics::new(&cfg, 6).unwrap();
    assert_eq!(a.tensors(), b.tensors());
    assert_ne!(a.tensors(), c.tensors());
    let body = common::body();
    let feats = common::asset(&body, 200, 9);
    let tensors = common::perturbed(a.tensors(), 0.05, 1);
    let a = Dynamics::from_tensors(&cfg, &tensors).unwrap();
    let b = Dynamics::from_tensors(&cfg, &tensors).unwrap();
    let w = common::window(&cfg, 3);
    let ra = a.residual(&feats, None, &w, &common::sem()).unwrap();
    let rb = b.residual(&feats, None, &w, &common::sem()).unwrap();
    assert_eq!(ra, rb);
}
