//! The colour-model segmenter and the heuristic skirt-like decision on subjects from the `synth`
//! crate (simulated cloth, exact garment masks, one garment each, the rest bare skin).
//!
//! The part map is rasterised from the subject's true shaped and posed body with the true
//! camera, the person mask is synth's; the garment mask (upper or lower) is compared with synth's
//! garment mask, and the skirt-like decision with synth's description (skirt and dress are
//! skirt-like; trousers, shorts and top are not). Frame 0 of the front camera is the input view;
//! a later frame of the motion (partly blended in from the standing pose) is measured as well.
//! Set `VISION_DEBUG_DIR` to write the images, truth and predicted labels as PNGs.

use std::collections::BTreeMap;

use vision::describe::heuristic::without_feet;
use vision::describe::{GarmentDescriber, HeuristicDescriber};
use vision::parts::part_map;
use vision::segment::{mask_iou, ColorModelSegmenter, GarmentSegmenter, SegLabel};

use synth::{GarmentKind, MakeOptions};

/// Seeds per garment kind.
const SEEDS: [u64; 3] = [11, 23, 37];
/// Image size (square).
const SIZE: u32 = 256;
/// Recorded frames; the last one is the later frame measured besides frame 0.
const FRAMES: usize = 6;

fn debug_dir() -> Option<std::path::PathBuf> {
    std::env::var_os("VISION_DEBUG_DIR").map(std::path::PathBuf::from)
}

/// One measured view of one subject.
struct Measure {
    kind: GarmentKind,
    frame: usize,
    iou: f32,
    skirt_like_right: bool,
}

#[test]
fn garment_mask_and_skirt_like_on_synth_subjects() {
    let seg = ColorModelSegmenter::default();
    let desc = HeuristicDescriber::default();
    let mut opts = MakeOptions {
        frames: FRAMES,
        size: SIZE,
        ..Default::default()
    };
    // A shorter pre-roll keeps the test fast; the cloth still settles on the standing pose.
    opts.sim.blend_in = 10;
    opts.sim.settle = 15;
    let mut measures = Vec::new();
    let t0 = std::time::Instant::now();
    for kind in GarmentKind::ALL {
        for seed in SEEDS {
            let (subject, frames) =
                synth::make_subject(seed, Some(kind), None, &opts).expect("synth subject");
            let truth = subject.spec.description();
            assert_eq!(truth.skirt_like, kind.skirt_like());
            let camera = &subject.cameras[0];
            for k in [0, FRAMES - 1] {
                let img = frames
                    .iter()
                    .find(|f| f.frame == k && f.view == 0)
                    .expect("front view of the frame");
                let posed =
                    synth::sim::pose_body(&subject.body, &subject.poses[k]).expect("posed body");
                let parts = part_map(subject.body.model, &posed.vertices, camera).expect("parts");
                let rgb = image::RgbImage::from_raw(SIZE, SIZE, img.rgb.clone()).expect("rgb");
                let person: Vec<f32> = img.person.iter().map(|&v| v as f32 / 255.0).collect();
                let out = seg.segment(&rgb, &person, &parts).expect("segment");
                let truth_mask: Vec<bool> = img.garment.iter().map(|&v| v > 127).collect();
                let iou = mask_iou(&out.garment_mask(), &truth_mask);
                let (upper, lower) = (out.count(SegLabel::Upper), out.count(SegLabel::Lower));
                let d = desc.describe(&rgb, &out, &parts);
                let ev = desc.bridge_evidence(&without_feet(&out, &parts), &parts);
                let (category, skirt_like) = match &d {
                    Ok(d) => (d.category.clone(), Some(d.skirt_like)),
                    Err(e) => (format!("error: {e}"), None),
                };
                let right = skirt_like == Some(truth.skirt_like);
                println!(
                    "{:8} seed {seed:2} frame {k}: {:?} motion={:7} len={:.2} flare={:.2} iou={iou:.3} \
                     upper={upper} lower={lower} truth={} -> {category} skirt_like={skirt_like:?} {} \
                     (rows {}/{}, off {:.2}, split {:?})",
                    kind.name(),
                    truth.texture,
                    subject.spec.motion,
                    subject.spec.garment_params.length,
                    subject.spec.garment_params.flare,
                    truth.skirt_like,
                    if right { "ok" } else { "WRONG" },
                    ev.bridged_rows,
                    ev.informative_rows,
                    ev.off_body_fraction,
                    ev.hem_split_fraction,
                );
                if let Some(dir) = debug_dir() {
                    std::fs::create_dir_all(&dir).expect("debug dir");
                    let stem = format!("{}_{seed}_f{k}", kind.name());
                    rgb.save(dir.join(format!("{stem}_rgb.png"))).expect("png");
                    image::GrayImage::from_raw(SIZE, SIZE, img.garment.clone())
                        .expect("mask")
                        .save(dir.join(format!("{stem}_truth.png")))
                        .expect("png");
                    out.write_png(&dir.join(format!("{stem}_pred.png")))
                        .expect("png");
                    parts
                        .to_rgb_image()
                        .save(dir.join(format!("{stem}_parts.png")))
                        .expect("png");
                }
                measures.push(Measure {
                    kind,
                    frame: k,
                    iou,
                    skirt_like_right: right,
                });
            }
        }
    }
    println!("{:.1} s", t0.elapsed().as_secs_f32());
    let mut failures = Vec::new();
    for k in [0, FRAMES - 1] {
        let of_frame: Vec<&Measure> = measures.iter().filter(|m| m.frame == k).collect();
        let mut by_kind: BTreeMap<&str, Vec<f32>> = BTreeMap::new();
        for m in &of_frame {
            by_kind.entry(m.kind.name()).or_default().push(m.iou);
        }
        for (name, v) in &by_kind {
            let mean = v.iter().sum::<f32>() / v.len() as f32;
            let min = v.iter().copied().fold(1.0f32, f32::min);
            println!("frame {k} {name:8}: mean IoU {mean:.3}, min {min:.3}");
        }
        let n = of_frame.len();
        let mean = of_frame.iter().map(|m| m.iou).sum::<f32>() / n as f32;
        let min = of_frame.iter().map(|m| m.iou).fold(1.0f32, f32::min);
        let right = of_frame.iter().filter(|m| m.skirt_like_right).count();
        println!("frame {k}: mean IoU {mean:.3}, min {min:.3}, skirt-like right {right}/{n}");
        if mean < 0.85 {
            failures.push(format!("frame {k}: mean garment IoU {mean:.3} < 0.85"));
        }
        if right * 100 < 95 * n {
            failures.push(format!(
                "frame {k}: skirt-like right for {right}/{n} < 95 %"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("; "));
}
