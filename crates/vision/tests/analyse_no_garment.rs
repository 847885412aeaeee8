//! The front end never stops because of garments: a describer that finds no garment gives a
//! body-only analysis (no description, an all-zero garment mask, a warning that says so)
//! instead of an error, and a photo whose colour segmentation finds no garment falls back to
//! the body-part prior inside the person mask.

use vision::analyse::{analyse_image, garment_share, AnalyseOptions, MIN_GARMENT_SHARE};
use vision::describe::{GarmentDescriber, GarmentDescription};
use vision::parts::PartMap;
use vision::segment::Segmentation;
use vision::VisionError;

/// A describer that never finds a garment.
struct FindsNothing;

impl GarmentDescriber for FindsNothing {
    fn describe(
        &self,
        _: &image::RgbImage,
        _: &Segmentation,
        _: &PartMap,
    ) -> Result<GarmentDescription, VisionError> {
        Err(VisionError::NoGarment("test describer".into()))
    }
}

/// The front photo of a synthetic person in a skirt, 384 px.
fn photo() -> image::RgbImage {
    let mut opts = synth::MakeOptions {
        frames: 1,
        size: 384,
        ..Default::default()
    };
    opts.sim.blend_in = 4;
    opts.sim.settle = 4;
    let (_, frames) =
        synth::make_subject(11, Some(synth::GarmentKind::Skirt), None, &opts).expect("subject");
    let f = frames.iter().find(|f| f.view == 0).expect("front view");
    image::RgbImage::from_raw(384, 384, f.rgb.clone()).expect("rgb")
}

#[test]
fn no_garment_found_is_a_body_only_analysis_with_a_warning() {
    let model = body::builtin::builtin().expect("built-in body");
    let a = analyse_image(
        model,
        photo(),
        &AnalyseOptions::default(),
        &FindsNothing,
        &|_| {},
    )
    .expect("no error for a photo without garments");
    assert!(a.garments.is_empty());
    assert!(a.garment_mask().iter().all(|&m| m == 0.0));
    assert!(
        a.warnings.iter().any(|w| w.contains("body-only")),
        "{:?}",
        a.warnings
    );
    assert_eq!(a.garment_summary(), "none (body-only)");
}

#[test]
fn the_share_of_garment_pixels_decides_the_prior_fallback() {
    let (w, h) = (10, 10);
    let mask = vec![1.0f32; w * h];
    let mut seg = Segmentation::background(w, h);
    assert_eq!(garment_share(&seg, &mask), 0.0);
    assert!(
        garment_share(&seg, &mask) < MIN_GARMENT_SHARE,
        "nothing found: fall back"
    );
    for l in seg.labels.iter_mut().take(10) {
        *l = vision::segment::SegLabel::Lower;
    }
    assert!((garment_share(&seg, &mask) - 0.1).abs() < 1e-6);
    assert!(
        garment_share(&seg, &mask) >= MIN_GARMENT_SHARE,
        "a garment found: no fallback"
    );
}

#[test]
fn a_failing_vlm_falls_back_to_the_rules_with_a_warning() {
    // A closed port: the endpoint refuses the connection.
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
        l.local_addr().expect("addr").port()
    };
    let choice = vision::describe::DescriberChoice::Vlm {
        endpoint: format!("http://127.0.0.1:{port}"),
        model: "test-vlm".into(),
    };
    let describer = choice.describer().expect("describer");
    let model = body::builtin::builtin().expect("built-in body");
    let a = analyse_image(
        model,
        photo(),
        &AnalyseOptions::default(),
        describer.as_ref(),
        &|_| {},
    )
    .expect("a VLM failure is no error");
    let d = a.main_garment().expect("described by the rules");
    assert_eq!(d.category, "skirt");
    assert!(
        a.warnings
            .iter()
            .any(|w| w.contains("VLM describer failed")),
        "{:?}",
        a.warnings
    );
    assert_eq!(
        vision::describe::OpenAiDescriber::new("http://x", "m").timeout,
        std::time::Duration::from_secs(30),
        "the stated default timeout"
    );
}
