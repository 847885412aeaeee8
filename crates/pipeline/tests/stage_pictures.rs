//! Debug pictures first: every front-end stage that ran has its pictures on disk before a
//! later stage's error stops the run.

use pipeline::photo::write_stage;
use pipeline::Models;
use vision::analyse::{analyse_photo_observed, AnalyseOptions};
use vision::describe::{GarmentDescriber, GarmentDescription};
use vision::parts::PartMap;
use vision::segment::Segmentation;
use vision::VisionError;

/// A describer that always fails (as a broken plug-in would).
struct Broken;

impl GarmentDescriber for Broken {
    fn describe(
        &self,
        _: &image::RgbImage,
        _: &Segmentation,
        _: &PartMap,
    ) -> Result<GarmentDescription, VisionError> {
        Err(VisionError::Invalid("the describer is broken".into()))
    }
}

#[test]
fn a_failing_description_leaves_the_pictures_of_every_earlier_stage() {
    let dir = tempfile::tempdir().unwrap();
    let mut opts = synth::MakeOptions {
        frames: 1,
        size: 384,
        ..Default::default()
    };
    opts.sim.blend_in = 4;
    opts.sim.settle = 4;
    let (_, frames) =
        synth::make_subject(11, Some(synth::GarmentKind::Skirt), None, &opts).unwrap();
    let f = frames.iter().find(|f| f.view == 0).unwrap();
    let photo = dir.path().join("photo.png");
    image::RgbImage::from_raw(384, 384, f.rgb.clone())
        .unwrap()
        .save(&photo)
        .unwrap();
    let pictures = dir.path().join("debug");
    std::fs::create_dir(&pictures).unwrap();
    let models = Models::load().unwrap();
    let mut stages = Vec::new();
    let err = analyse_photo_observed(
        models.body,
        &photo,
        &AnalyseOptions::default(),
        &Broken,
        &|_| {},
        &mut |s| {
            stages.push(match &s {
                vision::analyse::Stage::Parsed { .. } => "parsed",
                vision::analyse::Stage::Fitted { .. } => "fitted",
                vision::analyse::Stage::Segmented { .. } => "segmented",
            });
            write_stage(&models, &s, &pictures).unwrap();
        },
    )
    .expect_err("the broken describer stops the run");
    assert!(err.to_string().contains("broken"), "{err}");
    assert_eq!(stages, ["parsed", "fitted", "segmented"]);
    for name in [
        "stage1_person_mask.png",
        "stage1_landmarks.png",
        "stage2_fit.png",
        "stage3_parts.png",
        "stage4_segmentation.png",
        "stage4_garment_overlay.png",
    ] {
        let img = image::open(pictures.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((img.width(), img.height()), (384, 384), "{name}");
    }
}
