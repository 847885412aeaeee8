//! LPIPS(alex, v0.1) against the `lpips` package's reference distances (random AlexNet trunk,
//! real linear heads; fixtures copied from the shared reference into `fixtures/lpips/`), its
//! autodiff gradient against central finite differences, and the weight-file errors.

use std::path::PathBuf;

use train::metrics::lpips::Lpips;
use train::metrics::lpips::LpipsError;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/lpips")
}

fn weights_path() -> PathBuf {
    fixtures().join("lpips_alex_randtrunk.safetensors")
}

fn load_pairs() -> Vec<(String, Vec<f32>, Vec<f32>, f32)> {
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(fixtures().join("meta.json")).expect("meta.json"),
    )
    .expect("meta.json parses");
    let mut npz = npyz::npz::NpzArchive::open(fixtures().join("pairs.npz")).expect("pairs.npz");
    let mut read = |name: &str| -> Vec<f32> {
        let arr = npz
            .by_name(name)
            .expect("npz readable")
            .unwrap_or_else(|| panic!("{name} in pairs.npz"));
        assert_eq!(arr.shape(), &[64, 64, 3], "{name}");
        arr.into_vec::<f32>().expect("f32 array")
    };
    ["noise", "shift", "random", "identical"]
        .iter()
        .map(|&k| {
            let a = read(&format!("{k}_a"));
            let b = read(&format!("{k}_b"));
            let v = meta["values"][k].as_f64().expect("reference value") as f32;
            (k.to_string(), a, b, v)
        })
        .collect()
}

/// Reference agreement: |got - ref| <= REL_TOL * ref + ABS_TOL.
/// float32 throughout (both sides): the conv sums (up to 192*5*5 = 4800 terms) differ only in
/// summation order, ~1e-6 relative in the features, so 1e-5 relative on the distance suffices.
const REL_TOL: f32 = 1e-5;
/// See [`REL_TOL`]; the floor for the zero (identical) pair.
const ABS_TOL: f32 = 1e-7;

#[test]
fn matches_reference_distances() {
    let lp = Lpips::load(weights_path()).expect("weights load");
    let mut max_err = 0.0f32;
    for (name, a, b, want) in load_pairs() {
        let got = lp.distance(&a, &b, 64, 64).expect("distance");
        let err = (got - want).abs();
        max_err = max_err.max(err);
        println!("{name}: got {got:.9} ref {want:.9} abs err {err:.3e}");
        assert!(
            err <= REL_TOL * want.abs() + ABS_TOL,
            "{name}: got {got}, reference {want}, error {err}"
        );
    }
    println!("max abs error {max_err:.3e}");
}

#[test]
fn identical_images_give_zero() {
    let lp = Lpips::load(weights_path()).expect("weights load");
    let pairs = load_pairs();
    let (_, a, _, _) = &pairs[2];
    assert_eq!(lp.distance(a, a, 64, 64).expect("distance"), 0.0);
    let (d, g) = lp.distance_and_grad(a, a, 64, 64).expect("grad");
    assert_eq!(d, 0.0);
    assert!(g.iter().all(|v| *v == 0.0), "zero gradient at the minimum");
}

#[test]
fn gradient_matches_finite_differences() {
    let lp = Lpips::load(weights_path()).expect("weights load");
    let pairs = load_pairs();
    let (_, a, b, want) = &pairs[2]; // the "random" pair
    let (w, h) = (64, 64);
    let (d, g) = lp.distance_and_grad(a, b, w, h).expect("grad");
    assert_eq!(g.len(), a.len());
    assert!((d - want).abs() <= REL_TOL * want + ABS_TOL);
    assert!(g.iter().all(|v| v.is_finite()));
    let f = |x: &[f32]| f64::from(lp.distance(x, b, w, h).expect("distance"));

    // Directional derivative along the normalised gradient: should equal |g|.
    let gnorm = g.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>().sqrt();
    let t = 1e-2f64;
    let step = |s: f64| -> Vec<f32> {
        a.iter()
            .zip(&g)
            .map(|(x, gi)| (f64::from(*x) + s * f64::from(*gi) / gnorm) as f32)
            .collect()
    };
    let dir = (f(&step(t)) - f(&step(-t))) / (2.0 * t);
    println!("directional: autodiff {gnorm:.6e} finite difference {dir:.6e}");
    assert!(
        (dir - gnorm).abs() <= 0.02 * gnorm,
        "directional derivative {dir} vs |grad| {gnorm}"
    );

    // Single values with the largest gradients, and a few fixed ones.
    let mut idx: Vec<usize> = (0..g.len()).collect();
    idx.sort_by(|&i, &j| g[j].abs().total_cmp(&g[i].abs()));
    let gmax = g[idx[0]].abs();
    let picks: Vec<usize> = idx[..4]
        .iter()
        .copied()
        .chain([
            (20 * w + 30) * 3,
            (40 * w + 10) * 3 + 1,
            (5 * w + 50) * 3 + 2,
        ])
        .collect();
    let eps = 2e-3f32;
    for i in picks {
        let mut p = a.clone();
        p[i] += eps;
        let up = f(&p);
        p[i] = a[i] - eps;
        let dn = f(&p);
        let fd = (up - dn) / (2.0 * f64::from(eps));
        println!(
            "value {i}: autodiff {:.6e} finite difference {fd:.6e}",
            g[i]
        );
        // f32 forward: roundoff ~1e-8 in the distance / 4e-3 ~ 3e-6 absolute; kinks of ReLU
        // and max-pool within +-eps add a little more, so compare at 5% of the largest entry.
        assert!(
            (fd - f64::from(g[i])).abs() <= 0.05 * f64::from(gmax),
            "value {i}: autodiff {} vs finite difference {fd}",
            g[i]
        );
    }
}

#[test]
fn rejects_bad_inputs() {
    let lp = Lpips::load(weights_path()).expect("weights load");
    let a = vec![0.5f32; 64 * 64 * 3];
    assert!(matches!(
        lp.distance(&a, &a[..10], 64, 64),
        Err(LpipsError::Invalid(_))
    ));
    let small = vec![0.5f32; 16 * 16 * 3];
    assert!(matches!(
        lp.distance(&small, &small, 16, 16),
        Err(LpipsError::Invalid(_))
    ));
}

#[test]
fn weight_errors_name_file_and_key() {
    let bytes = std::fs::read(weights_path()).expect("weights");
    let st = safetensors::SafeTensors::deserialize(&bytes).expect("safetensors");
    let dir = tempfile::tempdir().expect("tempdir");

    // Missing key.
    let kept: Vec<(String, safetensors::tensor::TensorView<'_>)> = st
        .tensors()
        .into_iter()
        .filter(|(k, _)| k != "lin3.model.1.weight")
        .collect();
    let path = dir.path().join("missing.safetensors");
    safetensors::serialize_to_file(kept, &None, &path).expect("write");
    match Lpips::load(&path) {
        Err(e @ LpipsError::Weights { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("missing.safetensors"), "{msg}");
            assert!(msg.contains("lin3.model.1.weight"), "{msg}");
        }
        other => panic!("expected a weights error, got {other:?}"),
    }

    // Wrong shape.
    let data = vec![0u8; 4 * 10];
    let bad =
        safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![1, 10, 1, 1], &data)
            .expect("view");
    let replaced: Vec<(String, safetensors::tensor::TensorView<'_>)> = st
        .tensors()
        .into_iter()
        .map(|(k, v)| {
            if k == "lin0.model.1.weight" {
                (k, bad.clone())
            } else {
                (k, v)
            }
        })
        .collect();
    let path = dir.path().join("shape.safetensors");
    safetensors::serialize_to_file(replaced, &None, &path).expect("write");
    match Lpips::load(&path) {
        Err(e @ LpipsError::Weights { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("lin0.model.1.weight"), "{msg}");
            assert!(
                msg.contains("[1, 10, 1, 1]") && msg.contains("[1, 64, 1, 1]"),
                "{msg}"
            );
        }
        other => panic!("expected a weights error, got {other:?}"),
    }

    // Not a file.
    assert!(matches!(
        Lpips::load(dir.path().join("nope.safetensors")),
        Err(LpipsError::Io { .. })
    ));
}

#[test]
fn lpips_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Lpips>();
}
