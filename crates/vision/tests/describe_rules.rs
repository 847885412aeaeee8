//! The one-piece and skirt-like rules on synthetic cases made to look like the hard real photos,
//! and segmentation plus description at the reduced working resolution of large images.

use vision::describe::heuristic::without_feet;
use vision::describe::{GarmentDescriber, HeuristicDescriber};
use vision::segment::synthetic::{render_subject, standard_set, LowerKind, Pattern};
use vision::segment::{mask_iou, ColorModelSegmenter, GarmentSegmenter, SegLabel, WorkingFrame};

#[test]
fn dark_two_colour_top_and_trousers_are_not_one_piece() {
    // A navy top over near-black trousers (as a dark sweater over black jeans): close mean
    // colours, but two colour models.
    let mut spec = standard_set(200, 320).expect("specs")[1].clone();
    assert_eq!(spec.lower, LowerKind::Trousers);
    spec.pattern = Pattern::Solid;
    spec.upper = [30, 38, 90];
    spec.lower_rgb = [28, 28, 32];
    let s = render_subject(&spec).expect("render");
    let desc = HeuristicDescriber::default();
    for seg in [
        s.truth.clone(),
        ColorModelSegmenter::default()
            .segment(&s.rgb, &s.person_mask, &s.parts)
            .expect("segment"),
    ] {
        assert!(!desc.is_one_piece(&s.rgb, &seg, &s.parts));
        let d = desc.describe(&s.rgb, &seg, &s.parts).expect("describe");
        assert_eq!(d.category, "trousers");
        assert!(!d.skirt_like);
    }
}

#[test]
fn wide_trousers_filling_the_gap_between_close_legs_are_not_skirt_like() {
    let specs = standard_set(200, 320).expect("specs");
    let desc = HeuristicDescriber::default();
    let mut tested = 0;
    for spec in specs.iter().filter(|s| s.lower == LowerKind::Trousers) {
        let s = render_subject(spec).expect("render");
        // Widen the trousers: every row from the crotch to the knees is lower garment from the
        // outer edge of one leg to the outer edge of the other.
        let mut seg = s.truth.clone();
        fill_between_legs(
            &mut seg,
            s.parts.crotch_y.ceil() as usize,
            s.parts.knee_y as usize,
        );
        let d = desc.describe(&s.rgb, &seg, &s.parts).expect("describe");
        assert!(!d.skirt_like, "{spec:?}: {d:?}");
        assert_eq!(d.category, "trousers", "{spec:?}");
        tested += 1;
    }
    assert!(tested >= 4);
}

#[test]
fn large_images_work_at_the_reduced_resolution() {
    // 600x960: the person is ~825 px tall, so segmentation and description run shrunk.
    let specs = standard_set(600, 960).expect("specs");
    let seg = ColorModelSegmenter::default();
    let desc = HeuristicDescriber::default();
    let (mut ious, mut right) = (Vec::new(), 0);
    let picked: Vec<_> = specs.iter().take(8).collect();
    for spec in &picked {
        let s = render_subject(spec).expect("render");
        let frame = WorkingFrame::from_soft_mask(&s.person_mask, 600, 960, seg.working_long_side)
            .expect("a working frame");
        assert!(frame.scale < 0.7, "{frame:?}");
        let out = seg
            .segment(&s.rgb, &s.person_mask, &s.parts)
            .expect("segment");
        // Nothing outside the full-resolution person mask is labelled.
        for (l, &m) in out.labels.iter().zip(&s.person_mask) {
            assert_eq!(*l == SegLabel::Background, m < 0.5);
        }
        let iou = mask_iou(&out.garment_mask(), &s.truth.garment_mask());
        let d = desc.describe(&s.rgb, &out, &s.parts).expect("describe");
        println!(
            "{:?} {:?}: iou {iou:.3} {} {}",
            spec.lower, spec.pattern, d.category, d.skirt_like
        );
        right += (d.skirt_like == spec.lower.skirt_like()) as usize;
        ious.push(iou);
    }
    let mean = ious.iter().sum::<f32>() / ious.len() as f32;
    println!("mean garment IoU {mean:.3}");
    assert!(mean >= 0.95, "mean garment IoU {mean:.3}");
    assert_eq!(right, picked.len());
}

/// `seg` with the part map's feet below the ankle row labelled lower garment (light shoes that
/// the colour model takes for the skirt's or the trousers' fabric).
fn shoes_as_lower(
    seg: &vision::segment::Segmentation,
    parts: &vision::parts::PartMap,
) -> vision::segment::Segmentation {
    let mut out = seg.clone();
    let w = out.width;
    for (i, l) in out.labels.iter_mut().enumerate() {
        if parts.labels[i] == vision::parts::BodyPart::Feet
            && *l != SegLabel::Background
            && (i / w) as f32 > parts.ankle_y
        {
            *l = SegLabel::Lower;
        }
    }
    out
}

#[test]
fn shoes_segmented_as_the_lower_garment_do_not_change_its_category() {
    let desc = HeuristicDescriber::default();
    let specs = standard_set(200, 320).expect("specs");
    let mut tested = 0;
    for spec in specs
        .iter()
        .filter(|s| matches!(s.lower, LowerKind::Skirt | LowerKind::Trousers))
    {
        let s = render_subject(spec).expect("render");
        let plain = desc.describe(&s.rgb, &s.truth, &s.parts).expect("describe");
        let shod = desc
            .describe(&s.rgb, &shoes_as_lower(&s.truth, &s.parts), &s.parts)
            .expect("describe");
        assert_eq!(
            (shod.category.as_str(), shod.skirt_like),
            (plain.category.as_str(), plain.skirt_like),
            "{spec:?}"
        );
        tested += 1;
    }
    assert!(tested >= 2);
}

/// A dress of one coloured fabric whose bodice lies in the shade (the synthetic subjects'
/// dresses: bodice 0.60-0.72 of the skirt's brightness, Lab distance 18-30, BENCHMARKS "one
/// fabric under uneven light") is a dress; the same colours over trousers stay two garments
/// (a tracksuit is not a jumpsuit), and so do a shade too deep for light alone (a factor
/// over 2) and grey garments, whose chromaticity every grey shares.
#[test]
fn one_coloured_fabric_in_the_shade_is_one_dress_only_over_a_skirt() {
    let specs = standard_set(200, 320).expect("specs");
    let base = |kind: LowerKind| {
        let mut spec = specs
            .iter()
            .find(|s| s.lower == kind && !s.back_view)
            .expect("a spec of the kind")
            .clone();
        spec.pattern = Pattern::Solid;
        spec
    };
    let desc = HeuristicDescriber::default();
    let case = |kind: LowerKind, upper: [u8; 3], lower: [u8; 3]| {
        let mut spec = base(kind);
        spec.upper = upper;
        spec.lower_rgb = lower;
        spec.lower_rgb2 = lower;
        let s = render_subject(&spec).expect("render");
        let d = desc.describe(&s.rgb, &s.truth, &s.parts).expect("describe");
        (
            desc.is_one_piece(&s.rgb, &s.truth, &s.parts),
            desc.same_fabric_shaded(&s.rgb, &s.truth),
            d.category,
        )
    };
    let green = [46u8, 141, 67];
    let shaded = green.map(|c| (c as f32 * 0.62).round() as u8);
    // Over a skirt: a dress, though the Lab rules alone keep the two apart.
    let (lab_rule, shaded_rule, cat) = case(LowerKind::Skirt, shaded, green);
    assert!(!lab_rule && shaded_rule, "{lab_rule} {shaded_rule}");
    assert_eq!(cat, "dress");
    // Over trousers: two garments.
    let (_, shaded_rule, cat) = case(LowerKind::Trousers, shaded, green);
    assert!(shaded_rule);
    assert_eq!(cat, "trousers");
    // A shade deeper than light makes (a factor of 3): a top and a skirt.
    let deep = green.map(|c| (c as f32 / 3.0).round() as u8);
    let (_, shaded_rule, cat) = case(LowerKind::Skirt, deep, green);
    assert!(!shaded_rule);
    assert_eq!(cat, "skirt");
    // Greys of the same chromaticity: left to the Lab rules, which keep them apart.
    let (lab_rule, shaded_rule, cat) = case(LowerKind::Skirt, [70, 70, 72], [125, 125, 129]);
    assert!(!lab_rule && !shaded_rule);
    assert_eq!(cat, "skirt");
}

/// The first and last column of lower garment in `row`.
fn lower_extent(row: &[SegLabel]) -> Option<(usize, usize)> {
    Some((
        row.iter().position(|&l| l == SegLabel::Lower)?,
        row.iter().rposition(|&l| l == SegLabel::Lower)?,
    ))
}

/// `seg` with every row from the crotch down to row `y1` lower garment from the outer edge of
/// one leg's lower garment to the other's (wide trousers, or a long skirt, filling the gap).
fn fill_between_legs(seg: &mut vision::segment::Segmentation, y0: usize, y1: usize) {
    let w = seg.width;
    for y in y0..y1.min(seg.height) {
        let Some((a, b)) = lower_extent(&seg.labels[y * w..(y + 1) * w]) else {
            continue;
        };
        for l in &mut seg.labels[y * w + a..=y * w + b] {
            *l = SegLabel::Lower;
        }
    }
}

#[test]
fn full_length_cloth_between_legs_is_a_long_skirt_only_where_the_legs_are_wide_apart() {
    // The synthetic subjects stand with their feet 2-4 leg widths apart; cloth filling that
    // gap down to the ankles is a long skirt. The same cloth is trousers when no row has the
    // legs `wide_apart` (here: more apart than any subject's), as wide trousers on legs held
    // close (the shared black-trousers photo: 0.25-0.54 leg widths).
    let wide = HeuristicDescriber::default();
    let close = HeuristicDescriber {
        wide_apart: 10.0,
        ..Default::default()
    };
    let mut tested = 0;
    for spec in standard_set(200, 320)
        .expect("specs")
        .iter()
        .filter(|s| s.lower == LowerKind::Trousers)
    {
        let s = render_subject(spec).expect("render");
        let mut seg = s.truth.clone();
        let (y0, y1) = (s.parts.crotch_y.ceil() as usize, s.parts.ankle_y as usize);
        fill_between_legs(&mut seg, y0, y1);
        let long = wide.describe(&s.rgb, &seg, &s.parts).expect("describe");
        let ev = wide.bridge_evidence(&without_feet(&seg, &s.parts), &s.parts);
        println!("off body {:.2}: {}", ev.off_body_fraction, long.category);
        if !long.skirt_like || ev.off_body_fraction >= wide.hangs_off {
            // Not a long skirt either way (the hem splits per leg below the ankles' row), or
            // flared: cloth hanging this far off the legs is a skirt however close they are.
            continue;
        }
        let d = close.describe(&s.rgb, &seg, &s.parts).expect("describe");
        assert_eq!(d.category, "trousers", "{spec:?}: {d:?}");
        tested += 1;
    }
    assert!(tested >= 2, "{tested} subjects read as a long skirt");
}

#[test]
fn patches_of_other_labels_inside_a_skirt_do_not_split_its_hem() {
    let desc = HeuristicDescriber::default();
    let mut tested = 0;
    for spec in standard_set(200, 320)
        .expect("specs")
        .iter()
        .filter(|s| s.lower == LowerKind::Skirt)
    {
        let s = render_subject(spec).expect("render");
        let mut seg = s.truth.clone();
        let w = seg.width;
        // Two stripes of skin-labelled pixels down the skirt's lower half, over the legs (a
        // print, shading, or a light fabric read as skin in a greyscale photo): three runs of
        // lower garment per row, but one piece of cloth in the silhouette.
        let rows: Vec<usize> = (0..seg.height)
            .filter(|&y| seg.labels[y * w..(y + 1) * w].contains(&SegLabel::Lower))
            .collect();
        let (top, hem) = (rows[0], rows[rows.len() - 1]);
        for y in (top + hem) / 2..=hem {
            let Some((a, b)) = lower_extent(&seg.labels[y * w..(y + 1) * w]) else {
                continue;
            };
            for x in [a + (b - a) / 6, b - (b - a) / 6] {
                for l in &mut seg.labels[y * w + x - 2..=y * w + x + 2] {
                    *l = SegLabel::Skin;
                }
            }
        }
        let d = desc.describe(&s.rgb, &seg, &s.parts).expect("describe");
        assert!(d.skirt_like, "{spec:?}: {d:?}");
        assert_eq!(d.category, "skirt", "{spec:?}");
        tested += 1;
    }
    assert!(tested >= 2, "{tested} skirts");
}
