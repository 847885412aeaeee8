//! Analytic gradients against central finite differences on random small scenes.

mod common;

use common::{cosine, smooth_scene};
use render::{backward, render, render_colors, GaussianCloud, RenderOptions};

fn loss(
    cloud: &GaussianCloud,
    cam: &render::Camera,
    wr: &[f32],
    wa: &[f32],
    colors: Option<&[f32]>,
) -> f64 {
    let opts = RenderOptions {
        background: [0.2, 0.3, 0.4],
        ..Default::default()
    };
    let out = match colors {
        Some(c) => render_colors(cloud, c, cam, &opts).unwrap(),
        None => render(cloud, cam, &opts).unwrap(),
    };
    let a: f64 = out
        .rgb
        .data
        .iter()
        .zip(wr)
        .map(|(x, w)| *x as f64 * *w as f64)
        .sum();
    let b: f64 = out
        .alpha
        .data
        .iter()
        .zip(wa)
        .map(|(x, w)| *x as f64 * *w as f64)
        .sum();
    a + b
}

/// Compares one parameter group. `numeric` holds (fd at h, fd at h/2) per entry.
///
/// The blend skips alpha < 1/255, so moving a splat makes border pixels jump by ~1/255 and a
/// difference quotient that straddles such a jump is meaningless. Those entries are found by
/// the two step sizes disagreeing and left out (at most 10% may be; the smooth scene has none in practice); on the rest the match is
/// tight.
fn check(name: &str, analytic: &[f64], numeric: &[(f64, f64)]) {
    let mag = analytic.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // Rounding noise of the f32 loss (~1e-5 absolute over ~5000 pixel terms) divided by 2h = 1e-3
    // is ~1e-2; 5e-3 of the largest gradient plus 5e-3 relative is above it for O(1..10) gradients.
    let tol = |v: f64| 5e-3 * mag + 5e-3 * v.abs();
    let (mut a, mut b, mut skipped) = (Vec::new(), Vec::new(), 0usize);
    for (&an, &(f1, f2)) in analytic.iter().zip(numeric) {
        if (f1 - f2).abs() > tol(f2) {
            skipped += 1;
            continue;
        }
        a.push(an);
        b.push(f2);
    }
    let cos = cosine(&a, &b);
    let err = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs() - tol(*y))
        .fold(f64::MIN, f64::max);
    println!(
        "{name}: {} of {} entries smooth, cos {cos:.7}, worst excess over tolerance {err:.3e}, max |grad| {mag:.3e}",
        a.len(),
        analytic.len()
    );
    assert!(
        skipped * 5 <= analytic.len(),
        "{name}: {skipped} non-smooth entries"
    );
    assert!(cos >= 0.9999, "{name}: cosine {cos}");
    assert!(
        err <= 0.0,
        "{name}: an entry is off by {err} beyond the tolerance"
    );
}

#[test]
fn sh_render_gradients_match_finite_differences() {
    for (seed, degree) in [(1u64, 3u32), (2, 1)] {
        let (cloud, cam, wr, wa) = smooth_scene(degree, seed);
        let opts = RenderOptions {
            background: [0.2, 0.3, 0.4],
            ..Default::default()
        };
        let out = render(&cloud, &cam, &opts).unwrap();
        let g = backward(&cloud, &cam, &out.state, &wr, &wa).unwrap();
        let fd1 = |edit: &dyn Fn(&mut GaussianCloud, f32), h: f32| -> f64 {
            let mut p = cloud.clone();
            edit(&mut p, h);
            let mut m = cloud.clone();
            edit(&mut m, -h);
            (loss(&p, &cam, &wr, &wa, None) - loss(&m, &cam, &wr, &wa, None)) / (2.0 * h as f64)
        };
        let fd = |edit: &dyn Fn(&mut GaussianCloud, f32)| (fd1(edit, 2e-3), fd1(edit, 1e-3));
        let n = cloud.len();
        let (mut an, mut nu) = (Vec::new(), Vec::new());
        for i in 0..n {
            for j in 0..3 {
                an.push(g.means[i][j] as f64);
                nu.push(fd(&|c, d| c.means[i][j] += d));
            }
        }
        check("means", &an, &nu);
        let (mut an, mut nu) = (Vec::new(), Vec::new());
        for i in 0..n {
            for j in 0..4 {
                an.push(g.quats[i][j] as f64);
                nu.push(fd(&|c, d| c.quats[i][j] += d));
            }
        }
        check("quats", &an, &nu);
        let (mut an, mut nu) = (Vec::new(), Vec::new());
        for i in 0..n {
            for j in 0..3 {
                an.push(g.log_scales[i][j] as f64);
                nu.push(fd(&|c, d| c.log_scales[i][j] += d));
            }
        }
        check("log_scales", &an, &nu);
        let (mut an, mut nu) = (Vec::new(), Vec::new());
        for i in 0..n {
            an.push(g.logit_opacities[i] as f64);
            nu.push(fd(&|c, d| c.logit_opacities[i] += d));
        }
        check("logit_opacities", &an, &nu);
        let (mut an, mut nu) = (Vec::new(), Vec::new());
        for j in 0..cloud.sh.len() {
            an.push(g.sh[j] as f64);
            nu.push(fd(&|c, d| c.sh[j] += d));
        }
        check("sh", &an, &nu);
    }
}

#[test]
fn color_render_gradients_match_finite_differences() {
    let (cloud, cam, wr, wa) = smooth_scene(0, 5);
    let mut rng = ::common::SplitMix64(9);
    let colors: Vec<f32> = (0..cloud.len() * 3).map(|_| rng.range(0.0, 1.0)).collect();
    let opts = RenderOptions {
        background: [0.2, 0.3, 0.4],
        ..Default::default()
    };
    let out = render_colors(&cloud, &colors, &cam, &opts).unwrap();
    let g = backward(&cloud, &cam, &out.state, &wr, &wa).unwrap();
    assert!(g.sh.is_empty());
    let fdc = |c: &[f32], j: usize, h: f32, means: Option<(usize, usize)>| -> f64 {
        let (mut p, mut m) = (c.to_vec(), c.to_vec());
        let (mut cp, mut cm) = (cloud.clone(), cloud.clone());
        match means {
            None => {
                p[j] += h;
                m[j] -= h;
            }
            Some((i, k)) => {
                cp.means[i][k] += h;
                cm.means[i][k] -= h;
            }
        }
        (loss(&cp, &cam, &wr, &wa, Some(&p)) - loss(&cm, &cam, &wr, &wa, Some(&m)))
            / (2.0 * h as f64)
    };
    let (mut an, mut nu) = (Vec::new(), Vec::new());
    for j in 0..colors.len() {
        an.push(g.colors[j] as f64);
        nu.push((fdc(&colors, j, 2e-3, None), fdc(&colors, j, 1e-3, None)));
    }
    check("colors", &an, &nu);
    let (mut an, mut nu) = (Vec::new(), Vec::new());
    for i in 0..cloud.len() {
        for j in 0..3 {
            an.push(g.means[i][j] as f64);
            nu.push((
                fdc(&colors, 0, 2e-3, Some((i, j))),
                fdc(&colors, 0, 1e-3, Some((i, j))),
            ));
        }
    }
    check("means (colour path)", &an, &nu);
}
