//! Runs the MakeHuman converter when the raw assets exist (`../shared/makehuman`
//! beside the workspace) and checks it reproduces the shipped model.

use body::builtin::convert::convert_makehuman_with_report;
use body::builtin::{builtin, file};
use std::path::PathBuf;

fn assets(test: &str) -> Option<PathBuf> {
    testkit::shared(test, "makehuman", "3dobjs/base.obj")
}

#[test]
fn converter_reproduces_the_shipped_file() {
    let Some(dir) = assets("converter_reproduces_the_shipped_file") else {
        return;
    };
    let (model, report) = convert_makehuman_with_report(&dir).unwrap();
    println!(
        "components {} of {} targets, max target error {:.3e} m, max slider error {:.3e} m",
        report.num_components, report.num_targets, report.max_target_error, report.max_slider_error
    );
    // compression: the f16 basis rounding dominates (~5e-4 relative of <= 1 dm deltas).
    assert!(
        report.max_slider_error < 1e-3,
        "slider error {}",
        report.max_slider_error
    );
    assert!(
        report.max_target_error < 1e-3,
        "target error {}",
        report.max_target_error
    );
    let shipped = builtin().unwrap();
    assert!(model == *shipped, "conversion differs from assets/builtin_body.safetensors: rebuild it with the convert_makehuman example");
    // and it survives a save/load round trip unchanged
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("b.safetensors");
    file::save(&model, &path).unwrap();
    assert!(file::load_file(&path).unwrap() == model);
}

#[test]
fn bad_files_give_errors_not_panics() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("x.safetensors");
    std::fs::write(&p, b"not a model").unwrap();
    let e = file::load_file(&p).unwrap_err().to_string();
    assert!(e.contains("x.safetensors"), "{e}");
    assert!(file::load_file(&tmp.path().join("missing.safetensors")).is_err());
    assert!(convert_makehuman_with_report(tmp.path()).is_err());
}
