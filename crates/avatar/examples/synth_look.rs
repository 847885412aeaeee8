//! Builds the projective avatar of one synthetic subject from its truth fit and writes debug
//! pictures: `cargo run --release -p avatar --example synth_look -- SEED KIND OUTDIR`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use avatar::backbone::projective::ProjectiveBackbone;
use avatar::backbone::StaticInput;
use avatar::imaging::{image_to_rgb, rgb_to_f32, save_png};
use avatar::CanonicalBody;
use body::ShapeParams;
use synth::{GarmentKind, MakeOptions, SubjectSpec};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let kind = match args.get(2).map(String::as_str) {
        Some("dress") => GarmentKind::Dress,
        Some("trousers") => GarmentKind::Trousers,
        Some("shorts") => GarmentKind::Shorts,
        Some("top") => GarmentKind::Top,
        _ => GarmentKind::Skirt,
    };
    let out = std::path::PathBuf::from(args.get(3).cloned().unwrap_or("out/synth_look".into()));
    std::fs::create_dir_all(&out)?;
    let t = Instant::now();
    let mut spec = SubjectSpec::random(seed, Some(kind), Some("walk"), 2);
    spec.view_azimuths = vec![0.0, 180.0];
    let opts = MakeOptions {
        frames: 1,
        size: 512,
        ..Default::default()
    };
    let mut frames = Vec::new();
    let s = synth::generate_subject(
        &spec,
        &opts,
        |f| {
            frames.push(f);
            Ok(())
        },
        &|| {},
    )?;
    eprintln!("synth {:.2} s", t.elapsed().as_secs_f64());
    let size = opts.size;
    let photo = image::RgbImage::from_raw(size, size, frames[0].rgb.clone()).ok_or("size")?;
    let mask: Vec<f32> = frames[0].person.iter().map(|&v| v as f32 / 255.0).collect();
    let model = body::builtin::builtin()?;
    let cb = CanonicalBody::new(model, &ShapeParams::Macro(spec.macro_sliders()))?;
    let t = Instant::now();
    let (sa, det) = ProjectiveBackbone::default().build_detailed(
        &cb,
        &StaticInput {
            photo: &photo,
            person_mask: &mask,
            pose0: &s.poses[0],
            camera: &s.cameras[0],
            hair_mask: None,
        },
    )?;
    eprintln!("build {:.3} s {:?}", t.elapsed().as_secs_f64(), sa.timings);
    let tr = cb.transforms_to(&s.poses[0])?;
    let (cloud, _) = sa.gaussians.posed_cloud(&cb, &tr)?;
    let ro = render::RenderOptions {
        background: synth::subject::BACKGROUND,
        ..Default::default()
    };
    for (v, cam) in s.cameras.iter().enumerate() {
        let img = render::render(&cloud, cam, &ro)?;
        let truth = rgb_to_f32(
            &image::RgbImage::from_raw(size, size, frames[v].rgb.clone()).ok_or("size")?,
        );
        let m: Vec<bool> = frames[v].person.iter().map(|&x| x > 127).collect();
        let alpha_iou = vision::segment::mask_iou(
            &m,
            &img.alpha.data.iter().map(|&a| a > 0.5).collect::<Vec<_>>(),
        );
        eprintln!(
            "view {v}: PSNR in mask {:.2} dB, silhouette IoU {:.3}",
            psnr_masked(&img.rgb.data, &truth, &m),
            alpha_iou
        );
        let mut side = image::RgbImage::new(size * 2, size);
        image::imageops::replace(
            &mut side,
            &image::RgbImage::from_raw(size, size, frames[v].rgb.clone()).ok_or("size")?,
            0,
            0,
        );
        image::imageops::replace(&mut side, &image_to_rgb(&img.rgb), size as i64, 0);
        save_png(&side, &out.join(format!("rerender_view{v}.png")))?;
    }
    // Labelling: truth from the synthetic garment points' body anchors.
    let canon_anchor = sa.gaussians.anchors(&cb);
    let _ = canon_anchor;
    let truth = common::truth_labels(&s, &cb, &sa.gaussians);
    let seg_parts = vision::parts::part_map(model, &cb.posed_mesh(&tr)?, &s.cameras[0])?;
    use vision::segment::GarmentSegmenter;
    let seg = vision::segment::ColorModelSegmenter::default().segment(&photo, &mask, &seg_parts)?;
    let seg_mask: Vec<f32> = seg
        .labels
        .iter()
        .map(|l| l.is_garment() as u8 as f32)
        .collect();
    let truth_mask: Vec<f32> = frames[0]
        .garment
        .iter()
        .map(|&v| v as f32 / 255.0)
        .collect();
    for (name, gm) in [("segmenter", &seg_mask), ("truth mask", &truth_mask)] {
        let t = Instant::now();
        let (cues, views) = avatar::label::compute_cues(
            &cb,
            &sa.gaussians,
            &avatar::label::LabelInput {
                garment_mask: gm,
                camera: &s.cameras[0],
                pose0: &s.poses[0],
                visible: &sa.visible,
                offset_len: &det.offset_len,
                view_height: 512,
            },
            &vision::segment::ColorModelSegmenter::default(),
        )?;
        let m = avatar::label::GarmentClassifier::predict(
            &avatar::label::rule::RuleClassifier::default(),
            &cues,
        );
        let pred: Vec<bool> = m.iter().map(|&x| x > 0.5).collect();
        let (acc, iou) = avatar::label::label_scores(&pred, &truth);
        eprintln!(
            "labels ({name}): accuracy {:.3}, garment IoU {:.3}, truth garment {} of {} ({:.2} s)",
            acc,
            iou,
            truth.iter().filter(|&&t| t).count(),
            truth.len(),
            t.elapsed().as_secs_f64()
        );
        save_png(&views[0].rgb, &out.join("canon_front.png"))?;
        let cols: Vec<f32> = (0..truth.len())
            .flat_map(|i| match (pred[i], truth[i]) {
                (true, true) => [0.9, 0.1, 0.1],
                (true, false) => [0.1, 0.8, 0.1],
                (false, true) => [0.1, 0.2, 0.9],
                _ => [0.7, 0.7, 0.7],
            })
            .collect();
        let cc = sa.gaussians.canonical_cloud(&cb);
        for (k, v) in views.iter().enumerate() {
            let r = render::render_colors(
                &cc,
                &cols,
                &v.camera,
                &render::RenderOptions {
                    background: [1.0; 3],
                    ..Default::default()
                },
            )?;
            save_png(
                &image_to_rgb(&r.rgb),
                &out.join(format!("conf_{name}_{k}.png").replace(' ', "_")),
            )?;
        }
        let mut by_part = [[0usize; 4]; 8];
        for i in 0..truth.len() {
            by_part[cues.part[i] as usize][(pred[i] as usize) * 2 + truth[i] as usize] += 1;
        }
        eprintln!("  per part [tn, fn, fp, tp]: {by_part:?}");
        save_png(
            &views[0].segmentation.to_rgb_image(),
            &out.join("canon_front_seg.png"),
        )?;
        save_png(
            &views[1].segmentation.to_rgb_image(),
            &out.join("canon_back_seg.png"),
        )?;
    }
    let n_off = det.offset_len.iter().filter(|&&l| l > 0.0).count();
    let max_off = det.offset_len.iter().copied().fold(0.0f32, f32::max);
    eprintln!(
        "offsets: {n_off} Gaussians moved, max {:.3} m; seen {}",
        max_off,
        sa.visible.iter().filter(|&&v| v).count()
    );
    Ok(())
}

/// Masked PSNR ([`common::metrics::psnr_masked`]) as the f32 these reports print.
fn psnr_masked(a: &[f32], b: &[f32], mask: &[bool]) -> f32 {
    ::common::metrics::psnr_masked(a, b, mask) as f32
}
