//! The colour-model segmenter on synthetic subjects: garment-mask IoU against exact truth.
//! Set `VISION_DEBUG_DIR` to write the images, truth and predicted labels as PNGs.

use vision::segment::synthetic::{render_subject, standard_set};
use vision::segment::{mask_iou, ColorModelSegmenter, GarmentSegmenter, SegLabel};

fn debug_dir() -> Option<std::path::PathBuf> {
    std::env::var_os("VISION_DEBUG_DIR").map(std::path::PathBuf::from)
}

#[test]
fn garment_mask_iou_on_synthetic_subjects() {
    let specs = standard_set(200, 320).expect("specs");
    let seg = ColorModelSegmenter::default();
    let mut ious = Vec::new();
    for (n, spec) in specs.iter().enumerate() {
        let s = render_subject(spec).expect("render");
        let out = seg
            .segment(&s.rgb, &s.person_mask, &s.parts)
            .expect("segment");
        let iou = mask_iou(&out.garment_mask(), &s.truth.garment_mask());
        let iou_lower = mask_iou(&out.lower_mask(), &s.truth.lower_mask());
        println!(
            "subject {n:2} {:?} {:?} back={} iou={iou:.3} lower={iou_lower:.3}",
            spec.lower, spec.pattern, spec.back_view
        );
        if let Some(dir) = debug_dir() {
            std::fs::create_dir_all(&dir).expect("debug dir");
            s.rgb
                .save(dir.join(format!("s{n:02}_rgb.png")))
                .expect("png");
            s.truth
                .write_png(&dir.join(format!("s{n:02}_truth.png")))
                .expect("png");
            out.write_png(&dir.join(format!("s{n:02}_pred.png")))
                .expect("png");
            s.parts
                .to_rgb_image()
                .save(dir.join(format!("s{n:02}_parts.png")))
                .expect("png");
        }
        ious.push(iou);
    }
    let mean = ious.iter().sum::<f32>() / ious.len() as f32;
    let min = ious.iter().copied().fold(1.0f32, f32::min);
    println!("mean garment IoU {mean:.3}, min {min:.3}");
    assert!(mean >= 0.85, "mean garment IoU {mean:.3} < 0.85");
    assert!(min >= 0.7, "worst garment IoU {min:.3} < 0.7");
}

#[test]
fn empty_mask_gives_background_and_sizes_are_checked() {
    let spec = &standard_set(64, 96).expect("specs")[0];
    let s = render_subject(spec).expect("render");
    let seg = ColorModelSegmenter::default();
    let out = seg
        .segment(&s.rgb, &vec![0.0; 64 * 96], &s.parts)
        .expect("segment");
    assert_eq!(out.count(SegLabel::Background), 64 * 96);
    let err = seg
        .segment(&s.rgb, &[1.0; 10], &s.parts)
        .expect_err("size mismatch");
    assert!(err.to_string().contains("person mask"), "{err}");
}
