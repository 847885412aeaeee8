//! The avatar and garment files: round trip, and clear errors on every kind of bad file.

use avatar::asset::{Avatar, GarmentAsset};
use avatar::{sample_canonical, CanonicalBody, SampleOptions, ShapeJson};
use body::{MacroSliders, Pose, ShapeParams};
use vision::describe::FixedDescriber;

fn small_avatar() -> Avatar {
    let model = body::builtin::builtin().unwrap();
    let sliders = MacroSliders {
        height: 0.6,
        ..Default::default()
    };
    let shape = ShapeParams::Macro(sliders);
    let cb = CanonicalBody::new(model, &shape).unwrap();
    let mut g = sample_canonical(
        &cb,
        &SampleOptions {
            count: 2000,
            sh_degree: 1,
            ..Default::default()
        },
    )
    .unwrap();
    for (i, o) in g.offsets.iter_mut().enumerate() {
        *o = [0.001 * (i % 7) as f32, 0.0, -0.002];
    }
    let idx_g: Vec<usize> = (0..g.len()).filter(|i| i % 3 == 0).collect();
    let idx_b: Vec<usize> = (0..g.len()).filter(|i| i % 3 != 0).collect();
    let mut garment = g.select(&idx_g);
    garment.feature_dim = 4;
    garment.features = (0..garment.len() * 4).map(|i| i as f32 * 0.5).collect();
    let desc = FixedDescriber::from_category("skirt").unwrap();
    let description = vision::describe::GarmentDescriber::describe(
        &desc,
        &image::RgbImage::new(4, 4),
        &vision::segment::Segmentation::background(4, 4),
        &test_parts(),
    )
    .unwrap();
    let mut pose0 = Pose::rest();
    pose0.axis_angle[16] = [0.0, 0.0, -1.0];
    pose0.translation = [0.1, 0.2, -3.0];
    Avatar {
        body_model: model.id.clone(),
        shape: ShapeJson::from_params(&shape),
        pose0,
        camera: Some(
            render::Camera::look_at(
                [0.0, 0.0, 3.0],
                [0.0; 3],
                [0.0, 1.0, 0.0],
                64,
                96,
                80.0,
                80.0,
            )
            .unwrap(),
        ),
        body: g.select(&idx_b),
        garments: vec![GarmentAsset {
            name: "garment0".into(),
            gaussians: garment,
            description,
            dynamics: Some("checkpoints/skirt.ckpt".into()),
            continuity: None,
        }],
    }
}

fn test_parts() -> vision::parts::PartMap {
    vision::parts::PartMap {
        width: 4,
        height: 4,
        labels: vec![vision::parts::BodyPart::Background; 16],
        joint: vec![vision::parts::NO_JOINT; 16],
        depth: vec![f32::INFINITY; 16],
        joints_2d: vec![],
        crotch_y: 0.0,
        knee_y: 0.0,
        ankle_y: 0.0,
    }
}

#[test]
fn avatar_round_trips_bit_exactly() {
    let model = body::builtin::builtin().unwrap();
    let a = small_avatar();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.fwr");
    a.save(&p, model).unwrap();
    let b = Avatar::load(&p, model).unwrap();
    assert_eq!(a, b);
    // Saving again gives the same bytes (deterministic layout).
    assert_eq!(a.to_bytes(model).unwrap(), b.to_bytes(model).unwrap());
}

#[test]
fn garment_asset_round_trips() {
    let model = body::builtin::builtin().unwrap();
    let a = small_avatar();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("skirt.fwg");
    a.garments[0].save(&p, model, &a.shape).unwrap();
    let (g, shape) = GarmentAsset::load(&p, model).unwrap();
    assert_eq!(g, a.garments[0]);
    assert_eq!(shape, a.shape);
    // A garment file is not an avatar file and vice versa.
    let e = Avatar::load(&p, model).unwrap_err().to_string();
    assert!(e.contains("skirt.fwg") && e.contains("format"), "{e}");
}

/// Re-encodes `a` with its header edited by `f`.
fn with_header(a: &Avatar, f: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
    let model = body::builtin::builtin().unwrap();
    let bytes = a.to_bytes(model).unwrap();
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let mut h: serde_json::Value =
        serde_json::from_str(&meta.metadata().as_ref().unwrap()["forwardrobe"]).unwrap();
    f(&mut h);
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let tensors: Vec<(String, safetensors::tensor::TensorView)> = st.tensors();
    let meta = std::collections::HashMap::from([("forwardrobe".to_string(), h.to_string())]);
    safetensors::serialize(tensors, &Some(meta)).unwrap()
}

fn load_err(bytes: &[u8]) -> String {
    let model = body::builtin::builtin().unwrap();
    Avatar::from_bytes(std::path::Path::new("bad.fwr"), bytes, model)
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_files_fail_clearly() {
    let a = small_avatar();
    let e = load_err(&with_header(&a, |h| {
        h["body_model"] = "smplx-neutral".into()
    }));
    assert!(e.contains("bad.fwr") && e.contains("smplx-neutral"), "{e}");
    let e = load_err(&with_header(&a, |h| h["version"] = 99.into()));
    assert!(e.contains("version 99"), "{e}");
    let e = load_err(&with_header(&a, |h| h["layers"][0]["count"] = 5.into()));
    assert!(e.contains("shape") && e.contains("body.anchor_face"), "{e}");
    let e = load_err(&with_header(&a, |h| {
        h["theta0"]["full_pose"] = serde_json::json!([0.0, 1.0])
    }));
    assert!(e.contains("theta0"), "{e}");
    let e = load_err(&with_header(&a, |h| {
        h["layers"][1]["tau"]["category"] = "spacesuit".into()
    }));
    assert!(
        e.contains("garment description") && e.contains("spacesuit"),
        "{e}"
    );
    let e = load_err(b"not a safetensors file at all");
    assert!(
        e.contains("bad.fwr") && e.contains("not a safetensors"),
        "{e}"
    );
    let e = load_err(&[]);
    assert!(e.contains("bad.fwr"), "{e}");

    // NaN in a tensor, an anchor beyond the faces: caught on load.
    let model = body::builtin::builtin().unwrap();
    let mut b = a.clone();
    b.body.offsets[3][1] = f32::NAN;
    assert!(b.to_bytes(model).is_err(), "saving refuses NaN");
    let e = load_err(&raw_with_nan(&a));
    assert!(e.contains("NaN"), "{e}");
    let mut c = a.clone();
    c.garments[0].gaussians.anchor_face[0] = 10_000_000;
    let bytes = c.to_bytes(model).unwrap();
    let e = load_err(&bytes);
    assert!(e.contains("face 10000000"), "{e}");
}

/// The avatar with a NaN written straight into its bytes (bypassing save-time validation),
/// without its checksum (as a file from before checksums would be).
fn raw_with_nan(a: &Avatar) -> Vec<u8> {
    raw_edited(a, false, |b| {
        b[8..12].copy_from_slice(&f32::NAN.to_le_bytes())
    })
}

/// The avatar's bytes with `edit` applied to the data of `body.log_scales`, keeping or dropping
/// the checksum.
fn raw_edited(a: &Avatar, keep_checksum: bool, edit: impl Fn(&mut Vec<u8>)) -> Vec<u8> {
    let model = body::builtin::builtin().unwrap();
    let bytes = a.to_bytes(model).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let mut owned: Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)> = st
        .tensors()
        .into_iter()
        .map(|(k, t)| (k, t.dtype(), t.shape().to_vec(), t.data().to_vec()))
        .collect();
    for t in &mut owned {
        if t.0 == "body.log_scales" {
            edit(&mut t.3);
        }
    }
    let mut meta = meta.metadata().clone().unwrap_or_default();
    if !keep_checksum {
        let mut h: serde_json::Value = serde_json::from_str(&meta["forwardrobe"]).unwrap();
        h.as_object_mut().unwrap().remove("checksum");
        meta.insert("forwardrobe".into(), h.to_string());
    }
    let views: Vec<(String, safetensors::tensor::TensorView)> = owned
        .iter()
        .map(|(k, d, s, b)| {
            (
                k.clone(),
                safetensors::tensor::TensorView::new(*d, s.clone(), b).unwrap(),
            )
        })
        .collect();
    safetensors::serialize(views, &Some(meta)).unwrap()
}

/// One flipped bit in tensor data is caught by the checksum, naming the file.
#[test]
fn a_flipped_byte_fails_the_checksum() {
    let a = small_avatar();
    let model = body::builtin::builtin().unwrap();
    let same = raw_edited(&a, true, |_| {});
    assert!(Avatar::from_bytes(std::path::Path::new("ok.fwr"), &same, model).is_ok());
    let flipped = raw_edited(&a, true, |b| b[5] ^= 0x04);
    let e = load_err(&flipped);
    assert!(
        e.contains("bad.fwr") && e.contains("checksum") && e.contains("corrupt"),
        "{e}"
    );
}

#[test]
fn sampling_is_deterministic_head_dense_and_on_surface() {
    let model = body::builtin::builtin().unwrap();
    let cb = CanonicalBody::new(model, &ShapeParams::Neutral).unwrap();
    let opts = SampleOptions {
        count: 20_000,
        ..Default::default()
    };
    let a = sample_canonical(&cb, &opts).unwrap();
    let b = sample_canonical(&cb, &opts).unwrap();
    assert_eq!(a, b);
    let head = avatar::sample::head_faces(&cb);
    let on_head =
        a.anchor_face.iter().filter(|&&f| head[f as usize]).count() as f32 / a.len() as f32;
    // 3:1 body:head by count; binomial sd at n = 20000 is 0.3 %.
    assert!((on_head - 0.25).abs() < 0.015, "{on_head}");
    // Skin weights sum to one (barycentric blend of vertex weights).
    for i in 0..a.len() {
        let s: f32 = a.skin.influences(i).map(|x| x.1).sum();
        assert!((s - 1.0).abs() < 1e-4, "{i}: {s}");
    }
    a.validate().unwrap();
}
