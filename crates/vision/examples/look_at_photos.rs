//! Looks at the real photos in `../shared/photos/` (not part of the project): MediaPipe mask,
//! body fit, part map, colour-model segmentation and heuristic description, written to
//! `$VISION_PHOTOS_OUT` (default `/tmp/vision_photos`), for looking at, not a test (the photos
//! are not in the repo): `cargo run --release -p vision --example look_at_photos`.

use std::path::Path;

use vision::describe::{GarmentDescriber, HeuristicDescriber};
use vision::segment::{ColorModelSegmenter, GarmentSegmenter};

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/photos");
    if !dir.exists() {
        println!("skipped: {} does not exist", dir.display());
        return;
    }
    let out = std::env::var_os("VISION_PHOTOS_OUT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| "/tmp/vision_photos".into());
    std::fs::create_dir_all(&out).expect("out dir");
    let model = body::builtin::builtin().expect("model");
    for name in [
        "pleated_skirt.png",
        "sweater_jeans.png",
        "basketball_shorts.png",
        "black_outfit.jpg",
    ] {
        let (img, parse) =
            vision::landmarks::parse_file(&dir.join(name), &Default::default()).expect("parse");
        let obs = vision::fit::FitObservations::from_parse(&parse);
        let fit = vision::fit::fit_body(model, &obs, Some(&parse.mask), &Default::default())
            .expect("fit");
        let verts = fit.posed_vertices(model).expect("verts");
        let parts = vision::parts::part_map(model, &verts, &fit.camera).expect("parts");
        let seg = ColorModelSegmenter::default()
            .segment(&img, &parse.mask, &parts)
            .expect("segment");
        let d = HeuristicDescriber::default()
            .describe(&img, &seg, &parts)
            .expect("describe");
        let ev = HeuristicDescriber::default().bridge_evidence(&seg, &parts);
        println!(
            "{name}: {} (bridge rows {}/{}, off-body {:.2})",
            d.to_json_pretty(),
            ev.bridged_rows,
            ev.informative_rows,
            ev.off_body_fraction
        );
        let stem = name.split('.').next().unwrap_or(name);
        parts
            .to_rgb_image()
            .save(out.join(format!("{stem}_parts.png")))
            .expect("png");
        seg.write_png(&out.join(format!("{stem}_seg.png")))
            .expect("png");
        let mut overlay = img.clone();
        let lab = seg.to_rgb_image();
        for (p, q) in overlay.pixels_mut().zip(lab.pixels()) {
            if q.0 != [0, 0, 0] {
                for c in 0..3 {
                    p.0[c] = ((p.0[c] as u16 + q.0[c] as u16) / 2) as u8;
                }
            }
        }
        overlay
            .save(out.join(format!("{stem}_overlay.png")))
            .expect("png");
    }
}
