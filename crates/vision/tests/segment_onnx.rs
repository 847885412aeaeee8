//! The ONNX parsing segmenter with tiny 1x1-conv models (fixtures written by
//! `tests/fixtures/segment/make_tiny_parsing.py`): logits depend on colour only, so a red /
//! blue / green image must come back as upper / lower / hair, in both layouts.

use std::path::{Path, PathBuf};

use vision::parts::{BodyPart, PartMap};
use vision::segment::{GarmentSegmenter, OnnxParsingSegmenter, SegLabel};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/segment")
        .join(name)
}

fn empty_parts(w: usize, h: usize) -> PartMap {
    PartMap {
        width: w,
        height: h,
        labels: vec![BodyPart::Background; w * h],
        joint: vec![vision::parts::NO_JOINT; w * h],
        depth: vec![f32::INFINITY; w * h],
        joints_2d: Vec::new(),
        crotch_y: 0.0,
        knee_y: 0.0,
        ankle_y: 0.0,
    }
}

/// 90x60 image: red top band, blue middle, green bottom, a grey column on the left.
fn image() -> image::RgbImage {
    image::RgbImage::from_fn(60, 90, |x, y| {
        if x < 6 {
            image::Rgb([128, 128, 128])
        } else if y < 30 {
            image::Rgb([220, 20, 20])
        } else if y < 60 {
            image::Rgb([20, 20, 220])
        } else {
            image::Rgb([20, 220, 20])
        }
    })
}

#[test]
fn both_layouts_label_by_colour() {
    let img = image();
    let (w, h) = (60, 90);
    let mut mask = vec![1.0f32; w * h];
    mask[89 * w + 59] = 0.0;
    for name in ["tiny_parsing_nchw.onnx", "tiny_parsing_nhwc.onnx"] {
        let seg =
            OnnxParsingSegmenter::load(&fixture(name), &fixture("labelmap.json")).expect(name);
        assert_eq!(seg.input_size(), (32, 32));
        let out = seg
            .segment(&img, &mask, &empty_parts(w, h))
            .expect("segment");
        let at = |x: usize, y: usize| out.labels[y * w + x];
        assert_eq!(at(30, 10), SegLabel::Upper, "{name}");
        assert_eq!(at(30, 45), SegLabel::Lower, "{name}");
        assert_eq!(at(30, 75), SegLabel::Hair, "{name}");
        assert_eq!(
            at(1, 45),
            SegLabel::Background,
            "{name}: grey has logits 0.2 for class 0"
        );
        assert_eq!(
            at(59, 89),
            SegLabel::Background,
            "{name}: outside the person mask"
        );
        // Away from the band edges every pixel is right.
        let wrong = (0..h)
            .filter(|y| !(26..34).contains(y) && !(56..64).contains(y))
            .flat_map(|y| (10..w).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let want = if y < 30 {
                    SegLabel::Upper
                } else if y < 60 {
                    SegLabel::Lower
                } else {
                    SegLabel::Hair
                };
                at(x, y) != want && !(x == 59 && y == 89)
            })
            .count();
        assert_eq!(wrong, 0, "{name}");
    }
}

#[test]
fn bad_files_give_clear_errors() {
    let dir = tempfile::tempdir().expect("tmp");
    let bad_map = dir.path().join("map.json");
    std::fs::write(&bad_map, r#"{"classes": {"0": "sky"}}"#).expect("write");
    let err = OnnxParsingSegmenter::load(&fixture("tiny_parsing_nchw.onnx"), &bad_map)
        .expect_err("label");
    assert!(
        err.to_string().contains("map.json") && err.to_string().contains("\"sky\""),
        "{err}"
    );
    std::fs::write(&bad_map, r#"{"classes": ["background"], "layout": "chw"}"#).expect("write");
    let err = OnnxParsingSegmenter::load(&fixture("tiny_parsing_nchw.onnx"), &bad_map)
        .expect_err("layout");
    assert!(err.to_string().contains("layout"), "{err}");
    let not_onnx = dir.path().join("model.onnx");
    std::fs::write(&not_onnx, b"not a model").expect("write");
    let err = OnnxParsingSegmenter::load(&not_onnx, &fixture("labelmap.json")).expect_err("onnx");
    assert!(err.to_string().contains("model.onnx"), "{err}");
    let err =
        OnnxParsingSegmenter::load(&dir.path().join("none.onnx"), &dir.path().join("none.json"))
            .expect_err("missing");
    assert!(err.to_string().contains("none.json"), "{err}");
}
