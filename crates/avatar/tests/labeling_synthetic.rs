//! The Garment Labeling Module on generated synthetic subjects (projective backbone on the
//! truth body fit, the colour-model segmenter on the photo and canonical renders): accuracy
//! and garment IoU of the rule-based and the trained classifier, and the re-render PSNR.

mod common;

use avatar::backbone::projective::ProjectiveBackbone;
use avatar::backbone::StaticInput;
use avatar::imaging::{psnr_masked, rgb_to_f32};
use avatar::label::logistic::LogisticClassifier;
use avatar::label::rule::RuleClassifier;
use avatar::label::{compute_cues, label_scores, Cues, GarmentClassifier, LabelInput};
use avatar::CanonicalBody;
use body::ShapeParams;
use synth::GarmentKind;
use vision::segment::{ColorModelSegmenter, GarmentSegmenter};

struct Case {
    cues: Cues,
    truth: Vec<bool>,
    psnr_front: f32,
    psnr_back: f32,
    name: String,
}

fn case(seed: u64, kind: GarmentKind) -> Case {
    let size = 384;
    let syn = common::synthetic(seed, kind, size);
    let s = &syn.subject;
    let model = body::builtin::builtin().unwrap();
    let cb = CanonicalBody::new(model, &ShapeParams::Macro(s.spec.macro_sliders())).unwrap();
    let input = StaticInput {
        photo: &syn.photo,
        person_mask: &syn.person,
        pose0: &s.poses[0],
        camera: &s.cameras[0],
    };
    let (sa, det) = ProjectiveBackbone::default()
        .build_detailed(&cb, &input)
        .unwrap();
    let tr = cb.transforms_to(&s.poses[0]).unwrap();
    let (cloud, _) = sa.gaussians.posed_cloud(&cb, &tr).unwrap();
    let ro = render::RenderOptions {
        background: synth::subject::BACKGROUND,
        ..Default::default()
    };
    let front = render::render(&cloud, &s.cameras[0], &ro).unwrap();
    let m0: Vec<bool> = syn.person.iter().map(|&v| v > 0.5).collect();
    let psnr_front = psnr_masked(&front.rgb.data, &rgb_to_f32(&syn.photo), &m0);
    let back = render::render(&cloud, &s.cameras[1], &ro).unwrap();
    let psnr_back = psnr_masked(
        &back.rgb.data,
        &rgb_to_f32(&syn.back_photo),
        &syn.back_person,
    );
    let parts =
        vision::parts::part_map(model, &cb.posed_mesh(&tr).unwrap(), &s.cameras[0]).unwrap();
    let seg = ColorModelSegmenter::default()
        .segment(&syn.photo, &syn.person, &parts)
        .unwrap();
    let gmask: Vec<f32> = seg
        .labels
        .iter()
        .map(|l| l.is_garment() as u8 as f32)
        .collect();
    let (cues, _) = compute_cues(
        &cb,
        &sa.gaussians,
        &LabelInput {
            garment_mask: &gmask,
            camera: &s.cameras[0],
            pose0: &s.poses[0],
            visible: &sa.visible,
            offset_len: &det.offset_len,
            view_height: 384,
        },
        &ColorModelSegmenter::default(),
    )
    .unwrap();
    let truth = common::truth_labels(s, &cb, &sa.gaussians);
    Case {
        cues,
        truth,
        psnr_front,
        psnr_back,
        name: format!("{kind:?} seed {seed}"),
    }
}

fn scores(c: &dyn GarmentClassifier, cases: &[Case]) -> (f32, f32) {
    let (mut a, mut u) = (0.0, 0.0);
    for k in cases {
        let pred: Vec<bool> = c.predict(&k.cues).iter().map(|&m| m > 0.5).collect();
        let (acc, iou) = label_scores(&pred, &k.truth);
        eprintln!("  {}: accuracy {acc:.3}, garment IoU {iou:.3}", k.name);
        a += acc;
        u += iou;
    }
    (a / cases.len() as f32, u / cases.len() as f32)
}

#[test]
fn labels_and_rerender_on_synthetic_subjects() {
    let kinds = [
        GarmentKind::Skirt,
        GarmentKind::Trousers,
        GarmentKind::Dress,
        GarmentKind::Shorts,
    ];
    let train: Vec<Case> = (0..4).map(|k| case(100 + k as u64, kinds[k])).collect();
    let test: Vec<Case> = (0..4).map(|k| case(200 + k as u64, kinds[k])).collect();
    for c in &test {
        eprintln!(
            "{}: re-render PSNR in mask {:.2} dB (input view), {:.2} dB (back, unseen)",
            c.name, c.psnr_front, c.psnr_back
        );
    }
    eprintln!("rule-based:");
    let (rule_acc, rule_iou) = scores(&RuleClassifier::default(), &test);
    let sets: Vec<(&Cues, &[bool])> = train
        .iter()
        .map(|c| (&c.cues, c.truth.as_slice()))
        .collect();
    let lr = LogisticClassifier::train(&sets, 400, 1.0, 1e-4).unwrap();
    eprintln!("logistic (trained on 4 other subjects):");
    let (lr_acc, lr_iou) = scores(&lr, &test);
    eprintln!("mean: rule {rule_acc:.3} / {rule_iou:.3}, logistic {lr_acc:.3} / {lr_iou:.3}");
    // Saved weights load back and predict the same.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("label.json");
    lr.save(&p).unwrap();
    let back = LogisticClassifier::load(&p).unwrap();
    assert_eq!(back.predict(&test[0].cues), lr.predict(&test[0].cues));
    // Measured (deterministic for these seeds): rule 0.900 / 0.739, logistic 0.936 / 0.820,
    // input-view PSNR 22.6-25.7 dB. The bounds sit a little under, so a regression fails.
    // The targets are accuracy >= 0.92 (met by the trained classifier) and IoU >= 0.85
    // (not met yet).
    assert!(lr_acc >= 0.92, "trained accuracy {lr_acc}");
    assert!(rule_acc >= 0.88, "rule accuracy {rule_acc}");
    assert!(
        lr_iou >= 0.78 && rule_iou >= 0.70,
        "IoU {lr_iou} / {rule_iou}"
    );
    let psnr = test.iter().map(|c| c.psnr_front).sum::<f32>() / test.len() as f32;
    assert!(psnr >= 23.0, "mean input-view PSNR {psnr}");
}
