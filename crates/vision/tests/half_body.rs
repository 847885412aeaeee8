//! Half-body photos: a synthetic person's front photo cut above the knees and above the hips.
//! Neither stops: the person is found, the body is fitted (from the shoulders when the hips
//! are outside), the parts below the frame are named, and a lower garment the photo shows too
//! little of is "not visible" (dropped, no category guessed) rather than described.

use vision::analyse::{analyse_image, AnalyseOptions, PhotoAnalysis};
use vision::describe::HeuristicDescriber;
use vision::landmarks::{parse_person, ParseOptions};

const SIZE: u32 = 640;

/// The front photo of a synthetic person in trousers.
fn photo() -> image::RgbImage {
    let mut opts = synth::MakeOptions {
        frames: 1,
        size: SIZE,
        ..Default::default()
    };
    opts.sim.blend_in = 4;
    opts.sim.settle = 4;
    let (_, frames) =
        synth::make_subject(5, Some(synth::GarmentKind::Trousers), None, &opts).expect("subject");
    let f = frames.iter().find(|f| f.view == 0).expect("front view");
    image::RgbImage::from_raw(SIZE, SIZE, f.rgb.clone()).expect("rgb")
}

/// The mean row of two landmarks of the full photo's parse.
fn row(p: &vision::landmarks::PersonParse, a: &str, b: &str) -> f32 {
    let at = |n: &str| {
        let k = vision::landmarks::LANDMARK_NAMES
            .iter()
            .position(|x| *x == n)
            .expect("landmark name");
        p.landmarks[k].y
    };
    0.5 * (at(a) + at(b))
}

/// The top `rows` rows of `img` between columns `x0..x1`, enlarged twice (the synthetic person
/// is small in its frame; a half-body photo is a closer shot, framed tight).
fn cut(img: &image::RgbImage, rows: u32, [x0, x1]: [u32; 2]) -> image::RgbImage {
    let top = image::imageops::crop_imm(img, x0, 0, x1 - x0, rows).to_image();
    image::imageops::resize(
        &top,
        2 * top.width(),
        2 * top.height(),
        image::imageops::FilterType::Triangle,
    )
}

fn analyse(img: image::RgbImage) -> PhotoAnalysis {
    let model = body::builtin::builtin().expect("built-in body");
    analyse_image(
        model,
        img,
        &AnalyseOptions::default(),
        &HeuristicDescriber::default(),
        &|_| {},
    )
    .expect("a half-body photo gives an analysis")
}

fn lower_slot(a: &PhotoAnalysis) -> Vec<String> {
    a.garments
        .iter()
        .map(|d| d.category.clone())
        .filter(|c| {
            matches!(
                c.as_str(),
                "skirt" | "trousers" | "shorts" | "dress" | "jumpsuit"
            )
        })
        .collect()
}

#[test]
fn photos_cut_above_the_knees_and_above_the_hips_give_an_upper_body_analysis() {
    let full = photo();
    let parse = parse_person(&full, &ParseOptions::default()).expect("full photo parses");
    let (shoulder, hip, knee) = (
        row(&parse, "left_shoulder", "right_shoulder"),
        row(&parse, "left_hip", "right_hip"),
        row(&parse, "left_knee", "right_knee"),
    );
    assert!(shoulder < hip && hip < knee, "{shoulder} {hip} {knee}");
    // Columns: the person's mask box with a margin of a fifth of its width.
    let (mut lo, mut hi) = (SIZE, 0);
    for (i, _) in parse.mask.iter().enumerate().filter(|(_, &m)| m >= 0.5) {
        let x = i as u32 % SIZE;
        (lo, hi) = (lo.min(x), hi.max(x + 1));
    }
    let margin = (hi - lo) / 5;
    let cols = [lo.saturating_sub(margin), (hi + margin).min(SIZE)];

    // Cut a tenth of the way down the thighs: the trousers show only as a waistband.
    let waist = cut(&full, (hip + 0.1 * (knee - hip)) as u32, cols);
    let a = analyse(waist);
    assert!(lower_slot(&a).is_empty(), "{:?}", a.garment_summary());
    assert!(
        a.warnings.iter().any(|w| w.contains("below the frame")),
        "{:?}",
        a.warnings
    );
    assert!(
        a.warnings
            .iter()
            .any(|w| w.contains("outside the photo") && w.contains("knees")),
        "{:?}",
        a.warnings
    );
    // The network reads a cut photo as the top of a taller one: the fitted hips land near the
    // full photo's, not squeezed into the frame (a tenth of the thigh's length).
    let fitted_hip = {
        let j = |n: &str| a.parts.joints_2d[body::joints::joint_index(n).expect("joint")];
        let y = 0.5 * (j("left_hip")[1] + j("right_hip")[1]);
        // Back to the full photo's rows: out of the working frame, then half the enlargement.
        0.5 * match &a.frame {
            Some(f) => f.y0 as f32 + y / f.scale,
            None => y,
        }
    };
    assert!(
        (fitted_hip - hip).abs() < 0.15 * (knee - hip),
        "fitted hips at row {fitted_hip}, the full photo's at {hip}"
    );

    // Cut between the shoulders and the hips: the hips are not seen, the fit places the body
    // from the shoulders.
    let chest = cut(&full, (shoulder + 0.75 * (hip - shoulder)) as u32, cols);
    let a = analyse(chest);
    assert!(lower_slot(&a).is_empty(), "{:?}", a.garment_summary());
    assert!(
        a.warnings.iter().any(|w| w.contains("outside the photo")),
        "{:?}",
        a.warnings
    );
}
