//! The garment rules on synthetic subjects made to look like photographs: the same subjects
//! (simulated cloth, exact masks) under dim and coloured light, washed-out colour, greyscale
//! and a busy background. Per look, how many garments get the right category and the right
//! skirt-like decision, and that none takes a failure path (no garment found falls back to the
//! body-part prior, `analyse`'s own chain). The part map and person mask are the subject's own, so
//! this measures the colour segmentation and the description, not the person parse.

use std::collections::BTreeMap;

use common::rng::SplitMix64;
use vision::analyse::{segment_garments, GarmentLabels};
use vision::describe::{GarmentDescriber, HeuristicDescriber};
use vision::parts::part_map;
use vision::segment::ColorModelSegmenter;

use synth::{GarmentKind, MakeOptions};

const SEEDS: [u64; 2] = [11, 23];
const SIZE: u32 = 256;

/// A photographic look applied to a rendered subject.
#[derive(Clone, Copy, Debug)]
enum Look {
    Plain,
    /// Under-exposed: every channel at 45 %.
    Dim,
    /// Warm tungsten light: red kept, green 85 %, blue 60 %.
    Warm,
    /// Washed out: a quarter of the colour's saturation left.
    LowSaturation,
    /// Greyscale (Rec. 601 luma).
    Grey,
    /// Sepia-toned greyscale (an archival print): luma tinted warm.
    Sepia,
    /// The background replaced by coloured checks and noise.
    Busy,
}

const LOOKS: [Look; 7] = [
    Look::Plain,
    Look::Dim,
    Look::Warm,
    Look::LowSaturation,
    Look::Grey,
    Look::Sepia,
    Look::Busy,
];

fn apply(look: Look, rgb: &mut image::RgbImage, person: &[f32], seed: u64) {
    let mut rng = SplitMix64::new(seed);
    let w = rgb.width();
    for (i, p) in rgb.pixels_mut().enumerate() {
        let [r, g, b] = p.0.map(|v| v as f32);
        let luma = 0.299 * r + 0.587 * g + 0.114 * b;
        let out = match look {
            Look::Plain => [r, g, b],
            Look::Dim => [r, g, b].map(|v| 0.45 * v),
            Look::Warm => [r, 0.85 * g, 0.6 * b],
            Look::LowSaturation => [r, g, b].map(|v| luma + 0.25 * (v - luma)),
            Look::Grey => [luma; 3],
            Look::Sepia => {
                [1.08 * luma + 10.0, 0.94 * luma + 6.0, 0.76 * luma].map(|v: f32| v.min(255.0))
            }
            Look::Busy => {
                if person[i] >= 0.5 {
                    [r, g, b]
                } else {
                    let (x, y) = (i as u32 % w, i as u32 / w);
                    let check = ((x / 24) + (y / 24)) % 3;
                    let base = [
                        [180.0, 60.0, 40.0],
                        [40.0, 120.0, 170.0],
                        [210.0, 200.0, 90.0],
                    ][check as usize];
                    let n = 60.0 * (rng.next_f32() - 0.5);
                    base.map(|c: f32| c + n)
                }
            }
        };
        p.0 = out.map(|v| v.round().clamp(0.0, 255.0) as u8);
    }
}

#[test]
fn garment_rules_under_photographic_looks() {
    let seg = ColorModelSegmenter::default();
    let desc = HeuristicDescriber::default();
    let mut opts = MakeOptions {
        frames: 1,
        size: SIZE,
        ..Default::default()
    };
    opts.sim.blend_in = 4;
    opts.sim.settle = 10;
    // Per look: (category right, skirt-like right, prior fallbacks, cases, chroma normalised).
    let mut tally: BTreeMap<String, [usize; 5]> = BTreeMap::new();
    let mut failures = Vec::new();
    for kind in GarmentKind::ALL {
        for seed in SEEDS {
            let (subject, frames) =
                synth::make_subject(seed, Some(kind), None, &opts).expect("synth subject");
            let truth = subject.spec.description();
            let img = frames
                .iter()
                .find(|f| f.frame == 0 && f.view == 0)
                .expect("front view");
            let posed =
                synth::sim::pose_body(&subject.body, &subject.poses[0]).expect("posed body");
            let parts =
                part_map(subject.body.model, &posed.vertices, &subject.cameras[0]).expect("parts");
            let person: Vec<f32> = img.person.iter().map(|&v| v as f32 / 255.0).collect();
            for look in LOOKS {
                let mut rgb = image::RgbImage::from_raw(SIZE, SIZE, img.rgb.clone()).expect("rgb");
                apply(look, &mut rgb, &person, seed);
                // The front end's chain: the colour model, the same with its chroma judged
                // against the photo's own skin, the body-part prior.
                let (out, from, _) =
                    segment_garments(&seg, &rgb, &person, &parts, None).expect("segment");
                let normalised = from == GarmentLabels::ChromaNormalised;
                let fallback = from == GarmentLabels::Prior;
                let t = tally.entry(format!("{look:?}")).or_default();
                t[2] += fallback as usize;
                t[3] += 1;
                t[4] += normalised as usize;
                if let Some(dir) = std::env::var_os("SYNTH_VARIATION_OUT") {
                    dump(
                        std::path::Path::new(&dir),
                        &format!("{}_{seed}_{look:?}", kind.name()),
                        &rgb,
                        &out,
                        &parts,
                        &desc,
                    );
                }
                match desc.describe(&rgb, &out, &parts) {
                    Ok(d) => {
                        t[0] += (d.category == truth.category.name()) as usize;
                        t[1] += (d.skirt_like == truth.skirt_like) as usize;
                        println!(
                            "{:8} seed {seed:2} {look:?}: {} (skirt_like {}){}",
                            kind.name(),
                            d.category,
                            d.skirt_like,
                            if fallback {
                                ", prior fallback"
                            } else if normalised {
                                ", chroma normalised"
                            } else {
                                ""
                            }
                        );
                    }
                    Err(e) => failures.push(format!("{} seed {seed} {look:?}: {e}", kind.name())),
                }
            }
        }
    }
    for (look, [cat, sl, fb, n, norm]) in &tally {
        println!(
            "{look:14}: category right {cat}/{n}, skirt-like right {sl}/{n}, chroma normalised \
             {norm}, prior fallbacks {fb}"
        );
    }
    assert!(failures.is_empty(), "failure paths: {failures:?}");
    // Floors from the first measurement (see BENCHMARKS, "synthetic subjects under photographic
    // looks"): the rules must not lose ground on any look.
    for (look, [cat, sl, _, n, _]) in &tally {
        let (min_cat, min_sl) = floor(look);
        assert!(
            *cat >= min_cat && *sl >= min_sl,
            "{look}: category right {cat}/{n} (floor {min_cat}), skirt-like {sl}/{n} (floor {min_sl})"
        );
    }
}

/// The measured (category right, skirt-like right) counts per look, out of 10 (2026-12-22;
/// the rules and the generator are deterministic, so these are exact). Before the chroma
/// retry, greyscale gave 2 / 8 (every one from the body-part prior) and the washed-out look
/// 6 / 9. The plain look's misses were the two dresses (read as skirt and shorts); since the
/// shaded-fabric rule (2026-12-25) one of them is a dress in the plain, busy and warm looks.
/// Since the hem split is judged on the silhouette, the skin seeds on the skin locus and the
/// shaded-fabric rule from chroma 5 (2026-12-25, fourth session) every skirt-like decision is
/// right (plain, busy, washed out and grey were 9, 9, 9 and 8) and the plain and busy looks get
/// every category (both were 9). Sepia (added then) is segmented as greyscale and misses the
/// same two dresses: a monochrome photo cannot tell one fabric from two by colour. Since the
/// garment rules see the photo levelled to its white point the dim look is the plain one (8).
fn floor(look: &str) -> (usize, usize) {
    match look {
        "LowSaturation" | "Grey" | "Sepia" => (8, 10),
        _ => (10, 10),
    }
}

/// With `SYNTH_VARIATION_OUT` set: writes the look's picture with its labels over it and prints
/// what the rules saw, for looking at the misses.
fn dump(
    dir: &std::path::Path,
    name: &str,
    rgb: &image::RgbImage,
    seg: &vision::segment::Segmentation,
    parts: &vision::parts::PartMap,
    desc: &HeuristicDescriber,
) {
    use vision::describe::heuristic::{hem_position, waist_band, without_feet};
    std::fs::create_dir_all(dir).expect("dump dir");
    let mut overlay = rgb.clone();
    for (p, q) in overlay.pixels_mut().zip(seg.to_rgb_image().pixels()) {
        if q.0 != [0, 0, 0] {
            p.0 = [0, 1, 2].map(|c| ((p.0[c] as u16 + q.0[c] as u16) / 2) as u8);
        }
    }
    overlay.save(dir.join(format!("{name}.png"))).expect("png");
    let seg = without_feet(seg, parts);
    let ev = desc.bridge_evidence(&seg, parts);
    println!(
        "  {name}: bridge {}/{} off {:.2} split {:?} skirt_like {} hem {:?} | dress {} gap {:.2} \
         shaded {} waist {:?}",
        ev.bridged_rows,
        ev.informative_rows,
        ev.off_body_fraction,
        ev.hem_split_fraction,
        ev.skirt_like,
        hem_position(&seg, parts),
        desc.is_dress(rgb, &seg, parts),
        desc.model_gap(rgb, &seg),
        desc.same_fabric_shaded(rgb, &seg),
        waist_band(rgb, &seg, parts),
    );
}
