//! The heuristic describer on synthetic subjects: the skirt-like decision, category, length,
//! colour and texture, on the segmenter's output (not the truth).

use vision::describe::heuristic::without_feet;
use vision::describe::{GarmentDescriber, HeuristicDescriber};
use vision::segment::synthetic::{render_subject, standard_set, LowerKind, Pattern};
use vision::segment::{ColorModelSegmenter, GarmentSegmenter};

#[test]
fn skirt_like_decision_on_synthetic_subjects() {
    let specs = standard_set(200, 320).expect("specs");
    let seg = ColorModelSegmenter::default();
    let desc = HeuristicDescriber::default();
    let (mut right, mut right_truth, mut category_right) = (0, 0, 0);
    for (n, spec) in specs.iter().enumerate() {
        let s = render_subject(spec).expect("render");
        let out = seg
            .segment(&s.rgb, &s.person_mask, &s.parts)
            .expect("segment");
        let d = desc.describe(&s.rgb, &out, &s.parts).expect("describe");
        let dt = desc
            .describe(&s.rgb, &s.truth, &s.parts)
            .expect("describe truth");
        let ev = desc.bridge_evidence(&without_feet(&out, &s.parts), &s.parts);
        println!(
            "{n:2} {:?} {:?}: {} skirt_like={} len={:?} colour={} {:?} texture={} (rows {}/{}, off {:.2}) truth-seg: {} {}",
            spec.lower, spec.pattern, d.category, d.skirt_like, d.length, d.colour, d.colour_rgb,
            d.texture, ev.bridged_rows, ev.informative_rows, ev.off_body_fraction, dt.category, dt.texture
        );
        right += (d.skirt_like == spec.lower.skirt_like()) as usize;
        right_truth += (dt.skirt_like == spec.lower.skirt_like()) as usize;
        let want = match spec.lower {
            LowerKind::Skirt => "skirt",
            LowerKind::Dress => "dress",
            LowerKind::Trousers => "trousers",
            LowerKind::Shorts => "shorts",
        };
        category_right += (d.category == want) as usize;
    }
    let n = specs.len();
    println!("skirt-like right {right}/{n} (on truth {right_truth}/{n}), category right {category_right}/{n}");
    assert!(right * 100 >= 95 * n, "skirt-like right for {right}/{n}");
    assert!(
        right_truth * 100 >= 95 * n,
        "skirt-like on truth right for {right_truth}/{n}"
    );
    assert!(
        category_right * 100 >= 85 * n,
        "category right for {category_right}/{n}"
    );
}

#[test]
fn length_colour_and_texture() {
    let specs = standard_set(200, 320).expect("specs");
    let desc = HeuristicDescriber::default();
    let (mut tex_right, mut tex_n) = (0, 0);
    for spec in &specs {
        let s = render_subject(spec).expect("render");
        let d = desc.describe(&s.rgb, &s.truth, &s.parts).expect("describe");
        if spec.lower == LowerKind::Trousers {
            assert_eq!(d.length.as_deref(), Some("ankle"), "{spec:?}");
        }
        if spec.lower == LowerKind::Shorts {
            assert_eq!(d.length.as_deref(), Some("mini"), "{spec:?}");
        }
        let want = match spec.pattern {
            Pattern::Solid => "solid",
            Pattern::Stripes => "striped",
            Pattern::Checks => "checked",
            Pattern::Dots => "dotted",
        };
        tex_n += 1;
        tex_right += (d.texture == want) as usize;
        if spec.pattern == Pattern::Solid {
            // Shading darkens the garment: its name is that of the colour or of a darker shade.
            let name = vision::describe::colour::colour_name;
            let shaded = spec.lower_rgb.map(|c| (c as f32 * 0.85) as u8);
            assert!(
                d.colour == name(spec.lower_rgb) || d.colour == name(shaded),
                "{:?} described as {}",
                spec.lower_rgb,
                d.colour
            );
        }
        assert_eq!(d.material, "unknown");
        assert_eq!(d.source, "heuristic");
    }
    println!("texture right {tex_right}/{tex_n}");
    assert!(
        tex_right * 10 >= tex_n * 8,
        "texture right for {tex_right}/{tex_n}"
    );
}
