//! The Garment Labeling Module on generated synthetic subjects (projective backbone on the
//! truth body fit, the colour-model segmenter on the photo and canonical renders): accuracy
//! and garment IoU of the rule-based and the trained classifier, and the re-render PSNR.

mod common;

use avatar::backbone::projective::{ProjectiveBackbone, ProjectiveDetails};
use avatar::backbone::{StaticAvatar, StaticBackbone, StaticInput};
use avatar::imaging::rgb_to_f32;
use avatar::label::logistic::LogisticClassifier;
use avatar::label::rule::RuleClassifier;
use avatar::label::{
    compute_cues, label_scores, smooth_membership, Cues, GarmentClassifier, LabelInput,
    SmoothOptions, ETA_G,
};
use avatar::CanonicalBody;
use body::ShapeParams;
use synth::GarmentKind;
use vision::segment::{ColorModelSegmenter, GarmentSegmenter};

struct Case {
    cues: Cues,
    truth: Vec<bool>,
    psnr_front: f32,
    psnr_back: f32,
    /// Input-view and back-view PSNR after `REFINE_STEPS` of refinement (test subjects only).
    psnr_refined: Option<(f32, f32)>,
    canon: Vec<[f32; 3]>,
    name: String,
}

const REFINE_STEPS: usize = 100;

/// A synthetic subject at 384 px and its projective static avatar, posed to the photo.
struct Built {
    syn: common::Synthetic,
    cb: CanonicalBody<'static>,
    sa: StaticAvatar,
    det: ProjectiveDetails,
    tr: Vec<body::kinematics::Rigid>,
    cloud: render::GaussianCloud,
}

fn build(seed: u64, kind: GarmentKind) -> Built {
    let syn = common::synthetic(seed, kind, 384);
    let s = &syn.subject;
    let model = body::builtin::builtin().unwrap();
    let cb = CanonicalBody::new(model, &ShapeParams::Macro(s.spec.macro_sliders())).unwrap();
    let (sa, det) = ProjectiveBackbone::default()
        .build_detailed(&cb, &photo_input(&syn))
        .unwrap();
    let tr = cb.transforms_to(&s.poses[0]).unwrap();
    let (cloud, _) = sa.gaussians.posed_cloud(&cb, &tr).unwrap();
    Built {
        syn,
        cb,
        sa,
        det,
        tr,
        cloud,
    }
}

/// The backbone's input: the subject's photo from its first camera and pose.
fn photo_input(syn: &common::Synthetic) -> StaticInput<'_> {
    StaticInput {
        photo: &syn.photo,
        person_mask: &syn.person,
        pose0: &syn.subject.poses[0],
        camera: &syn.subject.cameras[0],
        hair_mask: None,
    }
}

fn case(seed: u64, kind: GarmentKind, refine_too: bool) -> Case {
    let Built {
        syn,
        cb,
        sa,
        det,
        tr,
        cloud,
    } = build(seed, kind);
    let s = &syn.subject;
    let model = cb.model;
    let input = photo_input(&syn);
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
    let psnr_refined = refine_too.then(|| {
        let mut g = sa.gaussians.clone();
        let rep = avatar::backbone::refine::refine(
            &cb,
            &mut g,
            &input,
            &avatar::backbone::refine::RefineOptions {
                steps: REFINE_STEPS,
                background: Some(synth::subject::BACKGROUND),
                ..Default::default()
            },
        )
        .unwrap();
        eprintln!(
            "{kind:?} seed {seed}: refine {:.2} -> {:.2} dB in {:.1} s",
            rep.psnr[0], rep.psnr[REFINE_STEPS], rep.seconds
        );
        let (cloud, _) = g.posed_cloud(&cb, &tr).unwrap();
        let f = render::render(&cloud, &s.cameras[0], &ro).unwrap();
        let b = render::render(&cloud, &s.cameras[1], &ro).unwrap();
        (
            psnr_masked(&f.rgb.data, &rgb_to_f32(&syn.photo), &m0),
            psnr_masked(&b.rgb.data, &rgb_to_f32(&syn.back_photo), &syn.back_person),
        )
    });
    let canon = sa.gaussians.canonical_means(&cb);
    Case {
        cues,
        truth,
        psnr_front,
        psnr_back,
        psnr_refined,
        canon,
        name: format!("{kind:?} seed {seed}"),
    }
}

fn scores(c: &dyn GarmentClassifier, cases: &[Case], smooth: bool) -> (f32, f32) {
    let (mut a, mut u) = (0.0, 0.0);
    for k in cases {
        let mut m = c.predict(&k.cues);
        if smooth {
            m = smooth_membership(&k.canon, &m, ETA_G, &SmoothOptions::default());
        }
        let pred: Vec<bool> = m.iter().map(|&m| m > ETA_G).collect();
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
    let train: Vec<Case> = (0..4)
        .map(|k| case(100 + k as u64, kinds[k], false))
        .collect();
    let test: Vec<Case> = (0..4)
        .map(|k| case(200 + k as u64, kinds[k], true))
        .collect();
    for c in &test {
        eprintln!(
            "{}: re-render PSNR in mask {:.2} dB (input view), {:.2} dB (back, unseen)",
            c.name, c.psnr_front, c.psnr_back
        );
        if let Some((f, b)) = c.psnr_refined {
            eprintln!("  after {REFINE_STEPS} refine steps: {f:.2} dB (input), {b:.2} dB (back)");
        }
    }
    eprintln!("rule-based:");
    let (rule_acc0, rule_iou0) = scores(&RuleClassifier::default(), &test, false);
    eprintln!("rule-based, smoothed:");
    let (rule_acc, rule_iou) = scores(&RuleClassifier::default(), &test, true);
    let sets: Vec<(&Cues, &[bool])> = train
        .iter()
        .map(|c| (&c.cues, c.truth.as_slice()))
        .collect();
    let lr = LogisticClassifier::train(&sets, 1000, 1.0, 1e-4).unwrap();
    eprintln!("logistic (trained on 4 other subjects):");
    let (lr_acc0, lr_iou0) = scores(&lr, &test, false);
    eprintln!("logistic, smoothed:");
    let (lr_acc, lr_iou) = scores(&lr, &test, true);
    eprintln!(
        "mean raw: rule {rule_acc0:.3} / {rule_iou0:.3}, logistic {lr_acc0:.3} / {lr_iou0:.3}"
    );
    eprintln!(
        "mean smoothed: rule {rule_acc:.3} / {rule_iou:.3}, logistic {lr_acc:.3} / {lr_iou:.3}"
    );
    // The shipped default weights: regenerated from this training run on request, and in any
    // case they must meet the targets on the test subjects.
    let shipped_path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/label_logistic.json");
    if std::env::var_os("FORWARDROBE_WRITE_LABEL_WEIGHTS").is_some() {
        lr.save(&shipped_path).unwrap();
    }
    let shipped = LogisticClassifier::shipped().unwrap();
    eprintln!("shipped weights, smoothed:");
    let (sh_acc, sh_iou) = scores(&shipped, &test, true);
    assert!(
        sh_acc >= 0.92 && sh_iou >= 0.85,
        "shipped weights: accuracy {sh_acc}, IoU {sh_iou}"
    );
    // Saved weights load back and predict the same.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("label.json");
    lr.save(&p).unwrap();
    let back = LogisticClassifier::load(&p).unwrap();
    assert_eq!(back.predict(&test[0].cues), lr.predict(&test[0].cues));
    // Measured (deterministic for these seeds), after the kNN smoothing: rule 0.919 / 0.776,
    // logistic 0.965 / 0.890 (raw: 0.911 / 0.758 and 0.962 / 0.876; per subject, smoothed,
    // skirt 0.935 / 0.789, trousers 0.989 / 0.966, dress 0.950 / 0.864, shorts 0.988 / 0.939);
    // input-view PSNR 22.1-25.7 dB without refinement, 31.5-44.7 dB after 100 refine steps.
    // The bounds sit a little under, so a regression fails. The targets, accuracy
    // >= 0.92 and IoU >= 0.85, are met by the trained classifier (not by the rule).
    assert!(lr_acc >= 0.96, "trained accuracy {lr_acc}");
    assert!(rule_acc >= 0.91, "rule accuracy {rule_acc}");
    assert!(
        lr_iou >= 0.885 && rule_iou >= 0.765,
        "IoU {lr_iou} / {rule_iou}"
    );
    let refined: Vec<(f32, f32)> = test.iter().filter_map(|c| c.psnr_refined).collect();
    let rf = refined.iter().map(|p| p.0).sum::<f32>() / refined.len() as f32;
    let rb = refined.iter().map(|p| p.1).sum::<f32>() / refined.len() as f32;
    let back = test.iter().map(|c| c.psnr_back).sum::<f32>() / test.len() as f32;
    eprintln!("mean PSNR after refine: {rf:.2} dB input view, {rb:.2} dB back (was {back:.2})");
    assert!(
        refined.iter().all(|p| p.0 >= 24.0) && rf >= 35.0,
        "refined input-view PSNR {refined:?}"
    );
    // Refinement sees only the input view; the unseen back may lose a little, not much.
    assert!(rb >= back - 2.0, "back view after refine {rb} vs {back}");
    // The unseen back, its hidden colours shaded by the light the seen side shows: 19.30 /
    // 19.21 / 15.48 / 18.10 dB, mean 18.02 (14.68 before the shading; issue 21 asks 17).
    assert!(back >= 17.5, "mean unseen back view PSNR {back}");
    let psnr = test.iter().map(|c| c.psnr_front).sum::<f32>() / test.len() as f32;
    assert!(psnr >= 23.0, "mean input-view PSNR {psnr}");
}

/// The canonical body of a synthetic subject's shape.
fn canonical_of(syn: &common::Synthetic) -> CanonicalBody<'static> {
    let model = body::builtin::builtin().unwrap();
    let shape = ShapeParams::Macro(syn.subject.spec.macro_sliders());
    CanonicalBody::new(model, &shape).unwrap()
}

/// A synthetic subject's first frame as the backbone's input.
fn input_view(syn: &common::Synthetic) -> StaticInput<'_> {
    let s = &syn.subject;
    StaticInput {
        photo: &syn.photo,
        person_mask: &syn.person,
        pose0: &s.poses[0],
        camera: &s.cameras[0],
        hair_mask: None,
    }
}

#[test]
fn refine_raises_input_view_psnr() {
    use avatar::backbone::refine::{refine, RefineOptions};
    let syn = common::synthetic(200, GarmentKind::Skirt, 256);
    let cb = canonical_of(&syn);
    let input = input_view(&syn);
    let mut sa = ProjectiveBackbone::default().build(&cb, &input).unwrap();
    let opts = RefineOptions {
        steps: 40,
        background: Some(synth::subject::BACKGROUND),
        ..Default::default()
    };
    let mut g2 = sa.gaussians.clone();
    let rep = refine(&cb, &mut sa.gaussians, &input, &opts).unwrap();
    let curve: Vec<String> = rep
        .psnr
        .iter()
        .enumerate()
        .filter(|(k, _)| k % 5 == 0)
        .map(|(k, p)| format!("{k}:{p:.2}"))
        .collect();
    eprintln!(
        "refine PSNR by step {} ({:.2} s)",
        curve.join(" "),
        rep.seconds
    );
    let (first, last) = (rep.psnr[0], *rep.psnr.last().unwrap());
    assert!(last > first + 1.0, "refine {first} -> {last}");
    sa.gaussians.validate().unwrap();
    // Deterministic.
    refine(&cb, &mut g2, &input, &opts).unwrap();
    assert_eq!(g2.sh, sa.gaussians.sh);
    assert_eq!(g2.offsets, sa.gaussians.offsets);
}

/// `refine_some` changes each Gaussian only as far as its freedom allows: a `Shape` one (a
/// side or back Gaussian) keeps its colour while its footprint follows the photo, a `Fixed`
/// one keeps everything.
#[test]
fn refine_keeps_the_colours_of_shape_only_gaussians() {
    use avatar::backbone::refine::{refine_some, Freedom, RefineOptions};
    let syn = common::synthetic(200, GarmentKind::Skirt, 256);
    let cb = canonical_of(&syn);
    let input = input_view(&syn);
    let sa = ProjectiveBackbone::default().build(&cb, &input).unwrap();
    let before = sa.gaussians.clone();
    let mut g = sa.gaussians.clone();
    let freedom: Vec<Freedom> = (0..g.len())
        .map(|i| [Freedom::Free, Freedom::Shape, Freedom::Fixed][i % 3])
        .collect();
    let opts = RefineOptions {
        steps: 10,
        background: Some(synth::subject::BACKGROUND),
        ..Default::default()
    };
    refine_some(&cb, &mut g, &input, &opts, &freedom, None).unwrap();
    let k3 = g.sh_k() * 3;
    let (mut colour_moved, mut shape_moved) = ([0usize; 3], [0usize; 3]);
    for (i, f) in freedom.iter().enumerate() {
        let slot = *f as usize;
        if g.sh[i * k3..i * k3 + 3] != before.sh[i * k3..i * k3 + 3] {
            colour_moved[slot] += 1;
        }
        if g.log_scales[i] != before.log_scales[i]
            || g.logit_opacities[i] != before.logit_opacities[i]
            || g.offsets[i] != before.offsets[i]
        {
            shape_moved[slot] += 1;
        }
    }
    eprintln!("changed colours / shapes by freedom (fixed, shape, free): {colour_moved:?} / {shape_moved:?}");
    assert_eq!(colour_moved[Freedom::Fixed as usize], 0);
    assert_eq!(shape_moved[Freedom::Fixed as usize], 0);
    assert_eq!(colour_moved[Freedom::Shape as usize], 0);
    assert!(
        shape_moved[Freedom::Shape as usize] > 100,
        "{shape_moved:?}"
    );
    assert!(
        colour_moved[Freedom::Free as usize] > 100,
        "{colour_moved:?}"
    );
}

/// The backbone's silhouette offsets never carry a Gaussian out of the person mask in the
/// photo (every point of the person projects into it), and the loose-garment hull stays below
/// the upper chest: above `spine3` no offset is longer than the rim cap. Before both rules, rim
/// smoothing left fans beside the neck and the hull pushed the back of the neck 0.3 m behind
/// the head.
#[test]
fn offsets_stay_in_the_person_mask_and_the_hull_below_the_chest() {
    let rim_cap = avatar::backbone::silhouette::SilhouetteOptions::default().max_rim_offset;
    for (seed, kind) in [(200, GarmentKind::Skirt), (202, GarmentKind::Dress)] {
        let Built {
            syn,
            cb,
            sa,
            det,
            cloud,
            ..
        } = build(seed, kind);
        let proj = avatar::imaging::Projector::new(&syn.subject.cameras[0]);
        let in_mask = |p: [f32; 3]| {
            proj.project(p)
                .and_then(|a| proj.pixel(a[0], a[1]))
                .is_some_and(|k| syn.person[k] >= 0.5)
        };
        let offset: Vec<usize> = (0..sa.gaussians.len())
            .filter(|&i| det.offset_len[i] > 0.0)
            .collect();
        let outside = offset.iter().filter(|&&i| !in_mask(cloud.means[i])).count();
        assert!(!offset.is_empty());
        assert_eq!(
            outside,
            0,
            "{kind:?}: {outside} of {} offset Gaussians leave the mask",
            offset.len()
        );
        let spine3 = body::joints::JOINT_NAMES
            .iter()
            .position(|&n| n == "spine3")
            .unwrap();
        let chest = cb.da.joints[spine3][1];
        let surface = {
            let mut g = sa.gaussians.clone();
            g.offsets.iter_mut().for_each(|d| *d = [0.0; 3]);
            g.canonical_means(&cb)
        };
        let longest_above = (0..surface.len())
            .filter(|&i| surface[i][1] > chest)
            .map(|i| det.offset_len[i])
            .fold(0.0f32, f32::max);
        assert!(
            longest_above <= rim_cap * 1.0001,
            "{kind:?}: an offset of {longest_above} m above the upper chest"
        );
    }
}

/// Masked PSNR ([`::common::metrics::psnr_masked`]) as the f32 these reports print.
fn psnr_masked(a: &[f32], b: &[f32], mask: &[bool]) -> f32 {
    ::common::metrics::psnr_masked(a, b, mask) as f32
}
