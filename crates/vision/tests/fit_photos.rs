//! Fits the body to the real photos of `../shared/photos/` when that folder
//! exists (not part of the repository), writing overlays to the temp folder
//! for looking at; skips, saying so, when it does not.

use std::path::PathBuf;
use vision::fit::{fit_body, FitObservations, FitOptions};
use vision::landmarks::{parse_file, ParseOptions};

#[test]
fn photos_fit_overlays() {
    let Some(dir) = testkit::shared("photos_fit_overlays", "photos", "pleated_skirt.png") else {
        return;
    };
    let rd = std::fs::read_dir(&dir).expect("list ../shared/photos");
    let mut list: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png" || x == "jpg"))
        .collect();
    list.sort();
    let out = std::env::temp_dir().join("vision_fit_photos");
    std::fs::create_dir_all(&out).unwrap();
    let model = body::builtin::builtin().unwrap();
    for p in list {
        let (img, parse) = parse_file(&p, &ParseOptions::default()).unwrap();
        let obs = FitObservations::from_parse(&parse);
        let t = std::time::Instant::now();
        let fit = fit_body(model, &obs, Some(&parse.mask), &FitOptions::default()).unwrap();
        let dt = t.elapsed().as_secs_f32();
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        fit.overlay(model, &img)
            .unwrap()
            .save(out.join(format!("{name}_fit.png")))
            .unwrap();
        eprintln!(
            "{name}: root {:?} 2D {:.2} % ({:.1} px), iou {:?}, focal {:.0}, sliders h {:.2} w {:.2}, trans {:?}, {dt:.2}s, warnings {:?}",
            fit.pose.axis_angle[0],
            100.0 * fit.reprojection_rel,
            fit.reprojection_px,
            fit.silhouette_iou,
            fit.camera.fx,
            fit.sliders.height,
            fit.sliders.weight,
            fit.pose.translation,
            fit.warnings
        );
        assert!(fit.reprojection_rel < 0.03, "{name}");
        assert!(fit.silhouette_iou.unwrap() > 0.6, "{name}");
    }
}
