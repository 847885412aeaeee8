//! Parses the real photos of `../shared/photos/` when that folder exists (it
//! is not part of the repository) and writes overlays to the temp folder for
//! looking at; skips, saying so, when it does not.

use std::path::PathBuf;
use vision::landmarks::{overlay::parse_overlay, parse_file, ParseOptions};

fn photos() -> Option<Vec<PathBuf>> {
    let dir = testkit::shared(
        "photos_parse_with_full_bodies",
        "photos",
        "pleated_skirt.png",
    )?;
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png" || x == "jpg"))
        .collect();
    v.sort();
    Some(v)
}

#[test]
fn photos_parse_with_full_bodies() {
    let Some(list) = photos() else {
        return;
    };
    let out = std::env::temp_dir().join("vision_landmarks_photos");
    std::fs::create_dir_all(&out).unwrap();
    for p in list {
        let t = std::time::Instant::now();
        let (img, parse) = parse_file(&p, &ParseOptions::default()).unwrap();
        let dt = t.elapsed().as_secs_f32();
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        parse_overlay(&img, &parse)
            .save(out.join(format!("{name}_parse.png")))
            .unwrap();
        let mask_area =
            parse.mask.iter().filter(|&&m| m > 0.5).count() as f32 / parse.mask.len() as f32;
        eprintln!(
            "{name}: {}x{} presence {:.3} roi {:?} mask {:.3} {:.3}s warnings {:?}",
            parse.width, parse.height, parse.presence, parse.roi, mask_area, dt, parse.warnings
        );
        assert!(parse.presence > 0.9, "{name}");
        assert!(mask_area > 0.05, "{name}");
        assert!(parse.warnings.is_empty(), "{name}: {:?}", parse.warnings);
    }
}
