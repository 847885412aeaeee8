//! `parse`'s garment description end to end: the demo's built-in skirt photo (the skirt-like
//! description is what switches the continuity initialisation on) and, when `../shared/photos/`
//! is there, the real photos (skipped, saying so, when it is not).

use std::path::Path;
use std::process::Command;

/// Runs `forwardrobe parse PHOTO -o DIR` and returns the (category, skirt_like) of
/// garment.json's main garment (the file is a list of garments, the main one first).
fn describe(photo: &Path, dir: &Path) -> (String, bool) {
    let list = garments(photo, dir);
    let v = &list[0];
    (
        v["category"].as_str().unwrap().to_string(),
        v["skirt_like"].as_bool().unwrap(),
    )
}

/// Runs `forwardrobe parse PHOTO -o DIR` and returns garment.json's list of garments.
fn garments(photo: &Path, dir: &Path) -> Vec<serde_json::Value> {
    let out = Command::new(env!("CARGO_BIN_EXE_forwardrobe"))
        .arg("parse")
        .arg(photo)
        .arg("-o")
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "parse {}: {}",
        photo.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("garment.json")).unwrap();
    let list: serde_json::Value = serde_json::from_str(&text).unwrap();
    let list = list.as_array().cloned().unwrap_or_default();
    assert!(!list.is_empty(), "{text}");
    list
}

#[test]
fn the_demos_skirt_photo_is_described_as_a_skirt() {
    // The demo's default skirt subject (seed 11, twirl, 512 px): its white shoes and white hem
    // band split the segmented hem into one run per leg, which read as trousers before the
    // shoes were taken out of the lower garment and flared fabric overruled the hem.
    let dir = tempfile::tempdir().unwrap();
    let opts = synth::MakeOptions {
        frames: 1,
        size: 512,
        ..Default::default()
    };
    let (_, frames) =
        synth::make_subject(11, Some(synth::GarmentKind::Skirt), Some("twirl"), &opts).unwrap();
    let f = frames.iter().find(|f| f.frame == 0 && f.view == 0).unwrap();
    let photo = dir.path().join("skirt.png");
    image::RgbImage::from_raw(512, 512, f.rgb.clone())
        .unwrap()
        .save(&photo)
        .unwrap();
    assert_eq!(
        describe(&photo, &dir.path().join("parse")),
        ("skirt".to_string(), true)
    );
}

#[test]
fn the_real_photos_get_their_garments_category() {
    let Some(photos) = testkit::shared(
        "the_real_photos_get_their_garments_category",
        "photos",
        "pleated_skirt.png",
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // black_outfit's black boots were taken for its trousers' hems and it read as a skirt;
    // basketball_shorts' long shorts over black tights read as trousers until the hem band
    // between loose shorts and tight leg wear was read (`width_step_hem`).
    // Each also wears a top over the lower garment: the list is [main, top].
    for (name, category, skirt_like) in [
        ("pleated_skirt.png", Some("skirt"), true),
        ("sweater_jeans.png", Some("trousers"), false),
        ("black_outfit.jpg", Some("trousers"), false),
        ("basketball_shorts.png", Some("shorts"), false),
    ] {
        let list = garments(&photos.join(name), &dir.path().join(name));
        let cats: Vec<&str> = list.iter().filter_map(|g| g["category"].as_str()).collect();
        eprintln!("{name}: {cats:?}");
        assert_eq!(cats.len(), 2, "{name}: {cats:?}");
        if let Some(want) = category {
            assert_eq!(cats[0], want, "{name}");
        }
        assert_eq!(cats[1], "top", "{name}");
        assert_eq!(list[0]["skirt_like"].as_bool(), Some(skirt_like), "{name}");
    }
}
