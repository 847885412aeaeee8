//! Criterion benchmarks of the training losses: LPIPS distance (256 and 512 px) and its
//! gradient (256 px), and the image loss at 256 and 512 px with the default weights. These were
//! ignored timing tests; `cargo bench -p train --bench losses` runs them.

use std::path::PathBuf;

use common::SplitMix64;
use criterion::{criterion_group, criterion_main, Criterion};
use train::loss::image::{image_loss, Anchor, ImageLossWeights, ImageTarget};
use train::metrics::lpips::Lpips;

/// The LPIPS test weights shipped with the crate's fixtures.
fn weights_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/lpips/lpips_alex_randtrunk.safetensors")
}

/// `n` deterministic values in [0, 1).
fn noise(seed: u64, n: usize) -> Vec<f32> {
    let mut r = SplitMix64::new(seed);
    (0..n).map(|_| r.next_f32()).collect()
}

fn lpips(c: &mut Criterion) {
    let lp = Lpips::load(weights_path()).expect("LPIPS fixture weights");
    for side in [256usize, 512] {
        let (a, b) = (noise(1, side * side * 3), noise(2, side * side * 3));
        c.bench_function(&format!("lpips_distance_{side}"), |bch| {
            bch.iter(|| lp.distance(&a, &b, side, side).expect("distance"))
        });
    }
    let side = 256;
    let (a, b) = (noise(3, side * side * 3), noise(4, side * side * 3));
    let mut g = c.benchmark_group("lpips_grad");
    g.sample_size(10);
    g.bench_function("lpips_distance_and_grad_256", |bch| {
        bch.iter(|| lp.distance_and_grad(&a, &b, side, side).expect("grad"))
    });
    g.finish();
}

fn image(c: &mut Criterion) {
    for side in [256usize, 512] {
        let (w, h) = (side, side);
        let n = w * h;
        let (rgb, tgt, base) = (noise(5, n * 3), noise(6, n * 3), noise(7, n * 3));
        let (alpha, pm) = (noise(8, n), noise(9, n));
        let t = ImageTarget {
            width: w,
            height: h,
            rgb: &tgt,
            person_mask: &pm,
            garment_mask: &pm,
            background: [1.0; 3],
            anchor: Some(Anchor {
                base_rgb: &base,
                reliable: None,
            }),
        };
        let wts = ImageLossWeights::default();
        c.bench_function(&format!("image_loss_{side}"), |bch| {
            bch.iter(|| image_loss(&rgb, &alpha, &t, &wts).expect("image loss"))
        });
    }
}

criterion_group!(benches, lpips, image);
criterion_main!(benches);
