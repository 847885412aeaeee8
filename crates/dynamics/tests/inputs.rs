//! Input builders: motion windows (clamping, derivatives, NaN), semantic codes, asset checks.

mod common;

use body::Pose;
use dynamics::features::{semantic, MOTION_DIM};
use dynamics::{AssetFeatures, DynamicsConfig, DynamicsError, MotionWindow, SemanticCode};

#[test]
fn a_nan_pose_is_refused_naming_the_frame() {
    let cfg = DynamicsConfig::default();
    let mut poses = common::motion(30);
    poses[13].axis_angle[5][1] = f32::NAN;
    match MotionWindow::new(&poses, 10, 30.0, &cfg) {
        Err(DynamicsError::Invalid(m)) => assert!(m.contains("frame 13"), "{m}"),
        other => panic!("expected an invalid-input error, got {other:?}"),
    }
    // A window that does not reach frame 13 is fine.
    assert!(MotionWindow::new(&poses, 3, 30.0, &cfg).is_ok());
    poses[13].axis_angle[5][1] = 0.0;
    poses[2].translation[0] = f32::INFINITY;
    match MotionWindow::new(&poses, 0, 30.0, &cfg) {
        Err(DynamicsError::Invalid(m)) => assert!(m.contains("frame 2"), "{m}"),
        other => panic!("expected an invalid-input error, got {other:?}"),
    }
}

#[test]
fn bad_windows_are_refused() {
    let cfg = DynamicsConfig::default();
    let poses = common::motion(5);
    assert!(MotionWindow::new(&[], 0, 30.0, &cfg).is_err());
    assert!(MotionWindow::new(&poses, 5, 30.0, &cfg).is_err());
    assert!(MotionWindow::new(&poses, 1, 0.0, &cfg).is_err());
    assert!(MotionWindow::new(&poses, 1, f32::NAN, &cfg).is_err());
    let short = Pose {
        axis_angle: vec![[0.0; 3]; 10],
        translation: [0.0; 3],
    };
    assert!(MotionWindow::new(&[short], 0, 30.0, &cfg).is_err());
}

#[test]
fn window_clamps_at_the_ends_and_measures_motion() {
    let cfg = DynamicsConfig::default();
    let poses = common::motion(40);
    let w0 = MotionWindow::new(&poses, 0, 30.0, &cfg).unwrap();
    assert_eq!(w0.window(), 9);
    assert_eq!(w0.tokens().len(), 9 * MOTION_DIM);
    // Frames before the start repeat frame 0.
    let tok =
        |w: &MotionWindow, k: usize| w.tokens()[k * MOTION_DIM..(k + 1) * MOTION_DIM].to_vec();
    assert_eq!(tok(&w0, 0), tok(&w0, 4));
    let wend = MotionWindow::new(&poses, 39, 30.0, &cfg).unwrap();
    assert_eq!(tok(&wend, 8), tok(&wend, 4));
    // The centre token of frame t equals token t - 4 + k of another window.
    let w10 = MotionWindow::new(&poses, 10, 30.0, &cfg).unwrap();
    let w12 = MotionWindow::new(&poses, 12, 30.0, &cfg).unwrap();
    assert_eq!(tok(&w10, 6), tok(&w12, 4));

    // A still pose has zero velocities and accelerations; the rest pose is all zeros.
    let still = vec![Pose::rest(); 12];
    let ws = MotionWindow::new(&still, 6, 30.0, &cfg).unwrap();
    assert!(ws.tokens().iter().all(|&v| v == 0.0));

    // Root moving forward at 1.5 m/s with a constant heading: the root velocity in the root
    // frame is (0, 0, 1.5).
    let walk: Vec<Pose> = (0..12)
        .map(|i| {
            let mut p = Pose::rest();
            p.translation = [0.0, 0.0, 1.5 * i as f32 / 30.0];
            p
        })
        .collect();
    let ww = MotionWindow::new(&walk, 6, 30.0, &cfg).unwrap();
    let c = tok(&ww, 4);
    let v = &c[MOTION_DIM - 6..MOTION_DIM - 3];
    assert!((v[2] - 1.5).abs() < 1e-4 && v[0].abs() < 1e-5, "{v:?}");
    // A knee bending at 2 rad/s: angular velocity 2 * 0.1 in the token.
    let bend: Vec<Pose> = (0..12)
        .map(|i| {
            let mut p = Pose::rest();
            p.axis_angle[4] = [2.0 * i as f32 / 30.0, 0.0, 0.0];
            p
        })
        .collect();
    let wb = MotionWindow::new(&bend, 6, 30.0, &cfg).unwrap();
    let c = tok(&wb, 4);
    assert!((c[4 * 12 + 6] - 0.2).abs() < 1e-4, "{}", c[4 * 12 + 6]);
    assert!(
        c[4 * 12 + 9].abs() < 1e-3,
        "constant speed: no acceleration"
    );

    assert!(MotionWindow::from_tokens(9, vec![0.0; 9 * MOTION_DIM]).is_ok());
    assert!(MotionWindow::from_tokens(9, vec![0.0; 10]).is_err());
}

#[test]
fn semantic_codes_use_fixed_vocabularies_with_other() {
    let mut d = avatar::animate::fixture::skirt_description();
    let c = SemanticCode::from_description(&d);
    assert_eq!(semantic::CATEGORY_VOCAB[c.category], "skirt");
    assert_eq!(semantic::COLOUR_VOCAB[c.colour], "red");
    assert_eq!(semantic::TEXTURE_VOCAB[c.texture], "solid");
    assert_eq!(semantic::MATERIAL_VOCAB[c.material], "cotton");
    assert_eq!(semantic::LENGTH_VOCAB[c.length], "knee");
    assert!(c.skirt_like);
    let v = c.to_vector();
    assert_eq!(v.len(), semantic::SEMANTIC_DIM);
    assert_eq!(v.iter().sum::<f32>(), 6.0);

    d.category = "kimono".into();
    d.colour = "Navy Blue".into();
    d.material = "gore-tex".into();
    d.length = None;
    d.skirt_like = false;
    let c = SemanticCode::from_description(&d);
    assert_eq!(semantic::CATEGORY_VOCAB[c.category], "other");
    assert_eq!(semantic::COLOUR_VOCAB[c.colour], "navy blue");
    assert_eq!(semantic::MATERIAL_VOCAB[c.material], "other");
    assert_eq!(semantic::LENGTH_VOCAB[c.length], "none");
    assert_eq!(c.to_vector().iter().sum::<f32>(), 5.0);
    // Every vision palette colour and category has its own id.
    for (name, _) in vision::describe::colour::PALETTE {
        assert_ne!(
            semantic::COLOUR_VOCAB.iter().position(|c| *c == name),
            None,
            "{name}"
        );
    }
    for name in vision::describe::CATEGORIES {
        assert!(semantic::CATEGORY_VOCAB.contains(&name), "{name}");
    }
}

#[test]
fn asset_features_check_their_inputs() {
    let body = common::body();
    let f = common::asset(&body, 50, 1);
    assert_eq!(f.len(), 50);
    assert_eq!(f.asset().len(), 50 * dynamics::features::ASSET_DIM);
    assert!(f.asset().iter().all(|v| v.is_finite()));
    // Positions are normalised: |p| stays below one body height.
    for row in f.asset().chunks_exact(dynamics::features::ASSET_DIM) {
        assert!(row[..3].iter().all(|v| v.abs() < 1.0));
    }
    let skin = body::SkinWeights {
        offsets: vec![0, 1],
        joints: vec![0],
        weights: vec![1.0],
    };
    let ok = AssetFeatures::new(
        &[[0.0, 0.0, 0.0]],
        &[[-5.0; 3]],
        &[0.0],
        &[[0.0; 3]],
        &skin,
        &body,
    );
    assert!(ok.is_ok());
    let bad_len = AssetFeatures::new(
        &[[0.0; 3]; 2],
        &[[-5.0; 3]],
        &[0.0],
        &[[0.0; 3]],
        &skin,
        &body,
    );
    assert!(matches!(bad_len, Err(DynamicsError::Invalid(_))));
    let nan = AssetFeatures::new(
        &[[f32::NAN, 0.0, 0.0]],
        &[[-5.0; 3]],
        &[0.0],
        &[[0.0; 3]],
        &skin,
        &body,
    );
    assert!(matches!(nan, Err(DynamicsError::Invalid(_))));
    let far = body::SkinWeights {
        offsets: vec![0, 1],
        joints: vec![200],
        weights: vec![1.0],
    };
    let bad_joint = AssetFeatures::new(&[[0.0; 3]], &[[-5.0; 3]], &[0.0], &[[0.0; 3]], &far, &body);
    assert!(matches!(bad_joint, Err(DynamicsError::Invalid(_))));
    assert!(f.clone().with_garment_mask(&[0.5; 3]).is_err());
    assert!(f.clone().with_garment_mask(&[1.5; 50]).is_err());
    assert!(f.clone().with_sh_k(0).is_err());

    let cfg = DynamicsConfig::default();
    let d = dynamics::Dynamics::new(&cfg, 0).unwrap();
    assert!(d.prepare(&f, Some(&[0.0; 3])).is_err());
    let wrong_img = f.clone().with_image_feature(vec![0.0; 5]).unwrap();
    assert!(d.prepare(&wrong_img, None).is_err());
    let short_window = MotionWindow::from_tokens(3, vec![0.0; 3 * MOTION_DIM]).unwrap();
    assert!(d.residual(&f, None, &short_window, &common::sem()).is_err());
}
