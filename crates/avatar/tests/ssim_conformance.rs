//! SSIM and PSNR against scikit-image 0.26 (fixtures copied from `ref/metrics/`).
//!
//! Tolerance: the reference is float64; ours runs in f32 (the blurred moments are sums of 121
//! products of values in [0, 1], each with relative error ~6e-8, and variances are differences
//! of such moments: absolute error ~1e-6 per pixel in the map, far less after averaging).
//! 1e-4 on SSIM and 1e-3 dB on PSNR leave a wide margin over that and still catch any window,
//! border or constant mistake (those move SSIM by 1e-3 or more).

use std::io::Read;

use ::common::metrics::{psnr, ssim};

fn load(name: &str) -> (Vec<f32>, usize, usize) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/metrics/pairs.npz"
    );
    let mut npz = npyz::npz::NpzArchive::open(path).unwrap();
    let arr = npz.by_name(name).unwrap().unwrap();
    let shape = arr.shape().to_vec();
    assert_eq!(shape.len(), 3);
    let v: Vec<f64> = arr.into_vec().unwrap();
    (
        v.into_iter().map(|x| x as f32).collect(),
        shape[1] as usize,
        shape[0] as usize,
    )
}

#[test]
fn ssim_and_psnr_match_scikit_image() {
    let mut meta = String::new();
    std::fs::File::open(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/metrics/meta.json"
    ))
    .unwrap()
    .read_to_string(&mut meta)
    .unwrap();
    let meta: serde_json::Value = serde_json::from_str(&meta).unwrap();
    let values = meta["values"].as_object().unwrap();
    assert_eq!(values.len(), 5);
    for (name, v) in values {
        let (a, w, h) = load(&format!("{name}_a"));
        let (b, _, _) = load(&format!("{name}_b"));
        let s = ssim(&a, &b, w, h, 3);
        let want = v["ssim"].as_f64().unwrap();
        eprintln!(
            "{name}: ssim {s:.7} (scikit-image {want:.7}, diff {:.2e})",
            s as f64 - want
        );
        assert!((s as f64 - want).abs() < 1e-4, "{name}: ssim {s} vs {want}");
        let p = psnr(&a, &b);
        match v["psnr"].as_f64() {
            Some(want) => {
                eprintln!("{name}: psnr {p:.5} (scikit-image {want:.5})");
                assert!((p as f64 - want).abs() < 1e-3, "{name}: psnr {p} vs {want}");
            }
            None => assert!(p.is_infinite(), "{name}: identical images, psnr {p}"),
        }
    }
}
