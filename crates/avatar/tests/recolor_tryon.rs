//! Recolouring and try-on on avatars reconstructed from synthetic subjects (true fit).
//! Set `FWR_LOOK_DIR` to get the renders (original | recoloured | try-on) as PNGs.

mod common;

use ::common::colour::srgb_to_lab;
use avatar::backbone::projective::{ProjectiveBackbone, ProjectiveOptions};
use avatar::label::rule::RuleClassifier;
use avatar::pipeline::{reconstruct, PhotoInput};
use avatar::recolor::{base_lab, recolor_avatar, Recolor};
use avatar::tryon::{try_on, TryOnOptions};
use avatar::{Avatar, CanonicalBody, SampleOptions, ShapeJson};
use body::ShapeParams;
use synth::GarmentKind;
use vision::describe::GarmentDescription;

fn avatar_of(seed: u64, kind: GarmentKind, cat: &str) -> (Avatar, synth::SubjectSpec) {
    avatar_described(seed, kind, Some(cat))
}

/// The avatar of a synthetic subject described as wearing `cat`, or as wearing no garment the
/// front end found (`None`: a body-only avatar).
fn avatar_described(
    seed: u64,
    kind: GarmentKind,
    cat: Option<&str>,
) -> (Avatar, synth::SubjectSpec) {
    let s = common::synthetic(seed, kind, 256);
    let model = body::builtin::builtin().unwrap();
    let cat = cat.unwrap_or("none");
    let desc = GarmentDescription {
        category: cat.into(),
        skirt_like: GarmentDescription::category_is_skirt_like(cat),
        colour: "x".into(),
        colour_rgb: [0, 0, 0],
        texture: "solid".into(),
        material: "cotton".into(),
        length: Some("knee".into()),
        source: "test".into(),
    };
    let rec = reconstruct(
        model,
        &PhotoInput {
            photo: &s.photo,
            person_mask: &s.person,
            garment_mask: &s.garment,
            hair_mask: None,
            shape: ShapeParams::Macro(s.subject.spec.macro_sliders()),
            pose0: &s.subject.poses[0],
            camera: &s.subject.cameras[0],
            description: (cat != "none").then_some(&desc),
        },
        &ProjectiveBackbone {
            opts: ProjectiveOptions {
                sample: SampleOptions {
                    count: 12_000,
                    ..Default::default()
                },
                ..Default::default()
            },
        },
        &vision::segment::ColorModelSegmenter::default(),
        &RuleClassifier::default(),
        &|_| {},
    )
    .unwrap();
    (rec.avatar, s.subject.spec)
}

fn render(av: &Avatar) -> image::RgbImage {
    let model = body::builtin::builtin().unwrap();
    let cb = CanonicalBody::new(model, &av.shape.to_params()).unwrap();
    let mut all = av.body.clone();
    for g in &av.garments {
        all.extend(&g.gaussians).unwrap();
    }
    let tr = cb.transforms_to(&av.pose0).unwrap();
    let (cloud, _) = all.posed_cloud(&cb, &tr).unwrap();
    let out = render::render(
        &cloud,
        av.camera.as_ref().unwrap(),
        &render::RenderOptions {
            background: [0.92; 3],
            ..Default::default()
        },
    )
    .unwrap();
    avatar::imaging::image_to_rgb(&out.rgb)
}

fn look(name: &str, imgs: &[image::RgbImage]) {
    let Ok(dir) = std::env::var("FWR_LOOK_DIR") else {
        return;
    };
    let (w, h) = imgs[0].dimensions();
    let mut out = image::RgbImage::new(w * imgs.len() as u32, h);
    for (k, im) in imgs.iter().enumerate() {
        image::imageops::replace(&mut out, im, (k as u32 * w) as i64, 0);
    }
    std::fs::create_dir_all(&dir).unwrap();
    out.save(std::path::Path::new(&dir).join(name)).unwrap();
}

#[test]
fn recolour_moves_the_base_and_keeps_the_shading() {
    let (av, _) = avatar_of(11, GarmentKind::Skirt, "skirt");
    let mut red = av.clone();
    let target = avatar::recolor::parse_hex_colour("#8a1c3d").unwrap();
    let rep = recolor_avatar(&mut red, None, Recolor::Target(target)).unwrap();
    assert_eq!(rep[0].count, av.garments[0].gaussians.len());
    assert_eq!(red.body, av.body, "the body layer is untouched");
    let (g0, g1) = (&av.garments[0].gaussians, &red.garments[0].gaussians);
    assert_eq!(g0.offsets, g1.offsets);
    // The new base is the target (within Lab rounding/clipping).
    let (b1, t) = (base_lab(g1), srgb_to_lab(target));
    let de = ((b1[0] - t[0]).powi(2) + (b1[1] - t[1]).powi(2) + (b1[2] - t[2]).powi(2)).sqrt();
    assert!(de < 3.0, "base after {b1:?} vs target {t:?} (dE {de})");
    // Shading: per-Gaussian lightness offsets keep their order and most of their spread.
    let l0: Vec<f32> = (0..g0.len())
        .map(|i| srgb_to_lab(g0.base_colour(i))[0])
        .collect();
    let l1: Vec<f32> = (0..g1.len())
        .map(|i| srgb_to_lab(g1.base_colour(i))[0])
        .collect();
    let corr = correlation(&l0, &l1);
    assert!(corr > 0.95, "lightness correlation {corr}");
    let (s0, s1) = (std(&l0), std(&l1));
    assert!(s1 > 0.5 * s0 && s1 > 1.0, "lightness spread {s0} -> {s1}");
    assert_eq!(red.garments[0].description.colour_rgb, [0x8a, 0x1c, 0x3d]);
    // A flat overwrite would have spread 0: make sure we are not that.
    let mut hue = av.clone();
    recolor_avatar(&mut hue, None, Recolor::HueShift(120.0)).unwrap();
    look("recolor.png", &[render(&av), render(&red), render(&hue)]);
    // No garment, or an unknown layer: clear errors.
    let mut bare = av.clone();
    bare.garments.clear();
    let e = recolor_avatar(&mut bare, None, Recolor::Target(target)).unwrap_err();
    assert!(e.to_string().contains("no garment"), "{e}");
    let e = recolor_avatar(&mut red, Some("nope"), Recolor::Target(target)).unwrap_err();
    assert!(e.to_string().contains("nope"), "{e}");
}

#[test]
fn try_on_moves_a_skirt_onto_a_trousers_avatar() {
    let model = body::builtin::builtin().unwrap();
    let (alice, _) = avatar_of(11, GarmentKind::Skirt, "skirt");
    let (bob, bob_spec) = avatar_of(12, GarmentKind::Trousers, "trousers");
    let bob_skin = bob_spec.skin;
    let skirt = &alice.garments[0];
    let (out, rep) = try_on(model, &bob, skirt, &alice.shape, &TryOnOptions::default()).unwrap();
    assert_eq!(out.garments.len(), 1);
    assert_eq!(out.garments[0].description.category, "skirt");
    assert_eq!(
        out.garments[0].gaussians.anchor_face,
        skirt.gaussians.anchor_face
    );
    assert_eq!(
        out.garments[0].gaussians.sh, skirt.gaussians.sh,
        "appearance kept"
    );
    assert_eq!(out.pose0, bob.pose0);
    assert_eq!(out.shape, bob.shape);
    assert_eq!(rep.removed_layers, vec!["garment0".to_string()]);
    assert!(rep.filled > 0, "trousers below a skirt leave exposed legs");
    assert_eq!(out.body.len(), bob.body.len() + rep.filled);
    // The fill is the target's skin (the subject's true skin albedo, within shading).
    let d: f32 = (0..3)
        .map(|c| (rep.fill_colour[c] - bob_skin[c]).abs())
        .sum();
    assert!(d < 0.35, "fill {:?} vs skin {bob_skin:?}", rep.fill_colour);
    // Saves and loads.
    let bytes = out.to_bytes(model).unwrap();
    let back = Avatar::from_bytes(std::path::Path::new("mem.fwr"), &bytes, model).unwrap();
    assert_eq!(back.total(), out.total());
    look("tryon.png", &[render(&alice), render(&bob), render(&out)]);
    // A garment made on another body model is refused.
    let mut other = bob.clone();
    other.body_model = "smplx-neutral".into();
    let e = try_on(model, &other, skirt, &alice.shape, &TryOnOptions::default()).unwrap_err();
    assert!(e.to_string().contains("body model"), "{e}");
    let _ = ShapeJson::Neutral;
}

/// A person without a garment the front end found gets a body-only avatar: every Gaussian in
/// the body layer, no garment layer; it saves and loads, and `try_on` dresses it.
#[test]
fn a_body_only_avatar_is_valid_and_try_on_dresses_it() {
    let model = body::builtin::builtin().unwrap();
    let (bare, _) = avatar_described(12, GarmentKind::Trousers, None);
    assert!(bare.garments.is_empty());
    assert_eq!(bare.body.len(), bare.total());
    let bytes = bare.to_bytes(model).unwrap();
    let back = Avatar::from_bytes(std::path::Path::new("bare.fwr"), &bytes, model).unwrap();
    assert!(back.garments.is_empty());
    assert_eq!(back.total(), bare.total());
    let (alice, _) = avatar_of(11, GarmentKind::Skirt, "skirt");
    let skirt = &alice.garments[0];
    let (out, rep) = try_on(model, &bare, skirt, &alice.shape, &TryOnOptions::default()).unwrap();
    assert_eq!(out.garments.len(), 1);
    assert_eq!(out.garments[0].description.category, "skirt");
    assert!(rep.removed_layers.is_empty(), "{:?}", rep.removed_layers);
    look("tryon_body_only.png", &[render(&bare), render(&out)]);
}

/// The body part (`vision::parts::BodyPart` as u8) of each of `layer`'s anchors.
fn parts_of(layer: &avatar::AvatarGaussians) -> Vec<u8> {
    avatar::backbone::gaussian_parts(layer, body::builtin::builtin().unwrap())
}

/// Counts of `layer`'s Gaussians on the legs: (whose colour is nearest one of `spec`'s garment
/// colours among its garment, skin, hair and shoe albedos; that stand more than 3 cm off the
/// surface).
fn garment_looking_legs(
    layer: &avatar::AvatarGaussians,
    spec: &synth::SubjectSpec,
) -> (usize, usize) {
    let parts = parts_of(layer);
    let albedos = [
        spec.texture.primary,
        spec.texture.secondary,
        spec.skin,
        spec.hair,
        spec.shoes,
    ];
    let (mut looking, mut off) = (0, 0);
    for (i, &part) in parts.iter().enumerate() {
        if part != vision::parts::BodyPart::Legs as u8 {
            continue;
        }
        let c = layer.base_colour(i);
        let d = |a: [f32; 3]| (0..3).map(|k| (a[k] - c[k]).powi(2)).sum::<f32>();
        let nearest = (0..albedos.len())
            .min_by(|&a, &b| d(albedos[a]).total_cmp(&d(albedos[b])))
            .unwrap();
        looking += usize::from(nearest < 2);
        off += usize::from(glam::Vec3::from(layer.offsets[i]).length() > 0.03);
    }
    (looking, off)
}

#[test]
fn try_on_takes_the_old_garments_residue_out_of_the_body_layer() {
    // Alice's skirt leaves body Gaussians on her legs that carry the skirt's colours (hidden
    // under the skirt, the photo coloured them with the skirt in front) and hull fragments the
    // labelling kept as body; dressed in Bob's trousers, none of that may stay.
    let model = body::builtin::builtin().unwrap();
    let (alice, alice_spec) = avatar_of(11, GarmentKind::Skirt, "skirt");
    let (bob, _) = avatar_of(12, GarmentKind::Trousers, "trousers");
    let (before_look, before_off) = garment_looking_legs(&alice.body, &alice_spec);
    let (out, rep) = try_on(
        model,
        &alice,
        &bob.garments[0],
        &bob.shape,
        &TryOnOptions::default(),
    )
    .unwrap();
    let (after_look, after_off) = garment_looking_legs(&out.body, &alice_spec);
    eprintln!(
        "alice's leg body Gaussians looking like the skirt {before_look} -> {after_look}, off the \
         surface {before_off} -> {after_off}; residue {}, filled {}",
        rep.residue, rep.filled
    );
    assert!(
        before_look >= 100 && before_off >= 20,
        "the fixture has residue to remove"
    );
    assert!(
        after_look * 10 <= before_look,
        "skirt-coloured legs {before_look} -> {after_look}"
    );
    assert!(
        after_off * 10 <= before_off,
        "off-surface legs {before_off} -> {after_off}"
    );
    assert_eq!(
        out.body.len(),
        alice.body.len() + rep.filled,
        "residue is replaced, not added"
    );
    // Parts the skirt does not reach (head, arms, hands, feet) are left alone.
    let untouched = |layer: &avatar::AvatarGaussians| {
        use vision::parts::BodyPart::{Legs, Torso};
        parts_of(layer)
            .iter()
            .filter(|&&p| p != Legs as u8 && p != Torso as u8)
            .count()
    };
    assert_eq!(untouched(&out.body), untouched(&alice.body));
    // Switched off, the body layer is kept as it was.
    let keep = TryOnOptions {
        residue: None,
        ..Default::default()
    };
    let (kept, rep) = try_on(model, &alice, &bob.garments[0], &bob.shape, &keep).unwrap();
    assert_eq!(rep.residue, 0);
    assert_eq!(
        garment_looking_legs(&kept.body, &alice_spec),
        (before_look, before_off)
    );
    look(
        "tryon_residue.png",
        &[render(&alice), render(&out), render(&kept)],
    );
}

fn std(v: &[f32]) -> f32 {
    let m = v.iter().sum::<f32>() / v.len() as f32;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f32>() / v.len() as f32).sqrt()
}

fn correlation(a: &[f32], b: &[f32]) -> f32 {
    let (ma, mb) = (
        a.iter().sum::<f32>() / a.len() as f32,
        b.iter().sum::<f32>() / b.len() as f32,
    );
    let cov: f32 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    cov / (std(a) * std(b) * a.len() as f32)
}

/// `av` with the body Gaussians on its torso and arms above the spine2 joint moved into its
/// garment layer and painted blue: a crop top that the labelling merged with the skirt into
/// one layer. Returns it and the top's size.
fn with_merged_top(av: &Avatar) -> (Avatar, usize) {
    use vision::parts::BodyPart::{Arms, Torso};
    let model = body::builtin::builtin().unwrap();
    let cb = CanonicalBody::new(model, &av.shape.to_params()).unwrap();
    let chest = cb.da.kinematics.joints[6][1];
    let parts = parts_of(&av.body);
    let anchors = av.body.anchors(&cb);
    let (top, rest): (Vec<usize>, Vec<usize>) = (0..av.body.len()).partition(|&i| {
        (parts[i] == Torso as u8 || parts[i] == Arms as u8) && anchors[i][1] > chest
    });
    let mut shirt = av.body.select(&top);
    for i in 0..shirt.len() {
        shirt.set_base_colour(i, BLUE);
    }
    let mut out = av.clone();
    out.body = av.body.select(&rest);
    out.garments[0].gaussians.extend(&shirt).unwrap();
    (out, top.len())
}

const BLUE: [f32; 3] = [0.1, 0.2, 0.8];

fn blue_count(g: &avatar::AvatarGaussians) -> usize {
    // The colour goes through the SH DC coefficient and back: equal to float rounding.
    (0..g.len())
        .filter(|&i| (0..3).all(|c| (g.base_colour(i)[c] - BLUE[c]).abs() < 1e-4))
        .count()
}

#[test]
fn trousers_replace_the_skirt_half_of_a_merged_layer_and_keep_the_top() {
    let model = body::builtin::builtin().unwrap();
    let (alice, _) = avatar_of(11, GarmentKind::Skirt, "skirt");
    let (bob, _) = avatar_of(12, GarmentKind::Trousers, "trousers");
    let (merged, n_top) = with_merged_top(&alice);
    let skirt_n = alice.garments[0].gaussians.len();
    assert!(n_top >= 500, "the fixture's top has {n_top} Gaussians");
    let trousers = &bob.garments[0];
    let (out, rep) = try_on(
        model,
        &merged,
        trousers,
        &bob.shape,
        &TryOnOptions::default(),
    )
    .unwrap();
    eprintln!(
        "top {n_top}, skirt {skirt_n}: split {:?}, removed {}",
        rep.split, rep.removed_gaussians
    );
    assert_eq!(out.garments.len(), 2);
    let top = &out.garments[0];
    assert_eq!(top.name, "garment0_upper");
    assert_eq!(rep.split, vec![(top.name.clone(), top.gaussians.len())]);
    // All of the top is kept, and at most a few skirt Gaussians (label noise above the waist)
    // come with it.
    assert_eq!(blue_count(&top.gaussians), n_top);
    assert!(
        top.gaussians.len() - n_top <= skirt_n / 20,
        "{} kept",
        top.gaussians.len()
    );
    assert_eq!(top.description.category, "top");
    assert!(!top.description.skirt_like);
    assert_eq!(out.garments[1].description.category, "trousers");
    assert_eq!(rep.removed_gaussians + top.gaussians.len(), n_top + skirt_n);
    // A dress dresses both halves: the whole layer goes. So it does when asked to.
    let mut dress = trousers.clone();
    dress.description.category = "dress".into();
    let (out, rep) = try_on(model, &merged, &dress, &bob.shape, &TryOnOptions::default()).unwrap();
    assert!(rep.split.is_empty());
    assert_eq!(out.garments.len(), 1);
    assert_eq!(rep.removed_gaussians, n_top + skirt_n);
    let whole = TryOnOptions {
        split_at_waist: false,
        ..Default::default()
    };
    let (_, rep) = try_on(model, &merged, trousers, &bob.shape, &whole).unwrap();
    assert_eq!(rep.removed_gaussians, n_top + skirt_n);
    // The skirt alone: what lies above its waist is label noise, and nothing is kept.
    let (out, rep) = try_on(
        model,
        &alice,
        trousers,
        &bob.shape,
        &TryOnOptions::default(),
    )
    .unwrap();
    assert!(rep.split.is_empty(), "{:?}", rep.split);
    assert_eq!(out.garments.len(), 1);
}

/// A top of its own layer (as the photo pipeline makes it beside a skirt): trousers replace the
/// skirt layer and keep the top layer whole; a top replaces the top and keeps the skirt.
#[test]
fn separate_layers_are_swapped_one_at_a_time() {
    let model = body::builtin::builtin().unwrap();
    let (alice, _) = avatar_of(11, GarmentKind::Skirt, "skirt");
    let (bob, _) = avatar_of(12, GarmentKind::Trousers, "trousers");
    let (merged, n_top) = with_merged_top(&alice);
    // The merged layer's blue Gaussians become their own `top` layer.
    let g = &merged.garments[0].gaussians;
    let blue: Vec<usize> = (0..g.len()).filter(|&i| is_blue(g, i)).collect();
    let rest: Vec<usize> = (0..g.len()).filter(|&i| !is_blue(g, i)).collect();
    assert_eq!(blue.len(), n_top);
    let mut two = merged.clone();
    let mut top = two.garments[0].clone();
    top.name = "garment1".into();
    top.description.category = "top".into();
    top.description.skirt_like = false;
    top.gaussians = g.select(&blue);
    two.garments[0].gaussians = g.select(&rest);
    two.garments.push(top);
    let (out, rep) = try_on(
        model,
        &two,
        &bob.garments[0],
        &bob.shape,
        &TryOnOptions::default(),
    )
    .unwrap();
    assert_eq!(rep.removed_layers, vec!["garment0".to_string()]);
    assert!(rep.split.is_empty(), "{:?}", rep.split);
    let kept = out
        .garments
        .iter()
        .find(|g| g.name == "garment1")
        .expect("top kept");
    assert_eq!(kept.gaussians.len(), n_top, "the top layer kept whole");
    assert!(out
        .garments
        .iter()
        .any(|g| g.description.category == "trousers"));
    // And the other way: a top replaces only the top layer.
    let mut shirt = bob.garments[0].clone();
    shirt.description.category = "top".into();
    let (out, rep) = try_on(model, &two, &shirt, &bob.shape, &TryOnOptions::default()).unwrap();
    assert_eq!(rep.removed_layers, vec!["garment1".to_string()]);
    let skirt = out
        .garments
        .iter()
        .find(|g| g.name == "garment0")
        .expect("skirt kept");
    assert_eq!(skirt.gaussians.len(), rest.len());
}

/// Whether Gaussian `i` of `g` carries the fixture's blue top colour.
fn is_blue(g: &avatar::AvatarGaussians, i: usize) -> bool {
    let c = g.base_colour(i);
    (0..3).all(|k| (c[k] - BLUE[k]).abs() < 1e-3)
}

/// Share of the photo's garment pixels whose colour in `img` is nearer the garment's old base
/// colour (Lab) than the new one.
fn old_coloured_share(img: &image::RgbImage, garment: &[f32], old: [f32; 3], new: [f32; 3]) -> f32 {
    let (mut n, mut stale) = (0usize, 0usize);
    for (p, &g) in img.pixels().zip(garment) {
        if g < 0.5 {
            continue;
        }
        let lab = srgb_to_lab(p.0.map(|v| v as f32 / 255.0));
        let d = |c: [f32; 3]| (0..3).map(|k| (lab[k] - c[k]).powi(2)).sum::<f32>();
        n += 1;
        stale += (d(old) < d(new)) as usize;
    }
    stale as f32 / n.max(1) as f32
}

#[test]
fn recolour_moves_the_garment_coloured_body_under_the_skirt_too() {
    let (av, _) = avatar_of(11, GarmentKind::Skirt, "skirt");
    let model = body::builtin::builtin().unwrap();
    let cb = CanonicalBody::new(model, &av.shape.to_params()).unwrap();
    let residue = avatar::tryon::garment_residue(&cb, &av, 0);
    assert!(
        !residue.is_empty(),
        "the body under the synthetic skirt carries the skirt's colours"
    );
    let target = avatar::recolor::parse_hex_colour("#8a1c3d").unwrap();
    let mut plain = av.clone();
    recolor_avatar(&mut plain, None, Recolor::Target(target)).unwrap();
    let mut full = av.clone();
    let rep =
        avatar::recolor::recolor_avatar_with_residue(&cb, &mut full, None, Recolor::Target(target))
            .unwrap();
    assert_eq!(rep[0].count, av.garments[0].gaussians.len() + residue.len());
    assert_eq!(
        full.garments, plain.garments,
        "the garment layer moves the same"
    );
    // Only the residue changes in the body layer, and it keeps its shading.
    let is_residue: std::collections::HashSet<usize> = residue.iter().copied().collect();
    for i in 0..av.body.len() {
        let (a, b) = (av.body.base_colour(i), full.body.base_colour(i));
        if is_residue.contains(&i) {
            continue;
        }
        assert_eq!(
            a, b,
            "body Gaussian {i} is not residue and keeps its colour"
        );
    }
    let l0: Vec<f32> = residue
        .iter()
        .map(|&i| srgb_to_lab(av.body.base_colour(i))[0])
        .collect();
    let l1: Vec<f32> = residue
        .iter()
        .map(|&i| srgb_to_lab(full.body.base_colour(i))[0])
        .collect();
    let corr = correlation(&l0, &l1);
    assert!(corr > 0.9, "residue lightness correlation {corr}");
    // What the photo shows as the skirt no longer shows the old look.
    let s = common::synthetic(11, GarmentKind::Skirt, 256);
    let old = base_lab(&av.garments[0].gaussians);
    let new = srgb_to_lab(target);
    let (img_plain, img_full) = (render(&plain), render(&full));
    let stale_plain = old_coloured_share(&img_plain, &s.garment, old, new);
    let stale_full = old_coloured_share(&img_full, &s.garment, old, new);
    eprintln!(
        "garment pixels nearer the old colour: {:.3} recolouring the garment layer alone, {:.3} with its residue",
        stale_plain, stale_full
    );
    look("recolor_residue.png", &[render(&av), img_plain, img_full]);
    // Measured: 0.72 with the garment layer alone, 0.02 with its residue (the rest are the
    // skirt's edge pixels mixed with the background).
    assert!(
        stale_full < 0.05 && stale_full < stale_plain,
        "{stale_full} vs {stale_plain}"
    );
}
