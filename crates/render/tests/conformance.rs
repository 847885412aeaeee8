//! Conformance against gsplat's float64 reference (`tests/fixtures/splat/`).

mod common;

use common::{cosine, flat, max_abs, to64, Case};
use render::{backward, render, RenderOptions};

const CASES: [&str; 4] = ["tiny", "basic", "sh3", "extreme"];

#[test]
fn forward_matches_reference() {
    for name in CASES {
        let case = Case::load(name);
        let cloud = case.cloud();
        let cam = case.camera();
        let opts = RenderOptions {
            background: case.background(),
            want_depth: true,
            want_n_contrib: true,
        };
        let out = render(&cloud, &cam, &opts).unwrap();
        let st = &out.state;
        // Radii are integers from ceil(): exact unless 3.33*sqrt(c) lands within f32 rounding of an integer.
        let radii: Vec<f64> = st.radii().iter().flatten().map(|&r| r as f64).collect();
        assert_eq!(radii, case.get("radii"), "{name}: radii");
        let valid: Vec<bool> = st.radii().iter().map(|r| r[0] > 0).collect();
        let pick = |v: Vec<f64>, k: usize| -> Vec<f64> {
            v.chunks(k)
                .zip(&valid)
                .filter(|(_, &ok)| ok)
                .flat_map(|(c, _)| c.to_vec())
                .collect()
        };
        let pick_ref = |key: &str, k: usize| pick(case.get(key).to_vec(), k);
        // Pixel coordinates ~100 in f32: ~1e-5 absolute rounding; 1e-3 px leaves margin for the chain of products.
        let e = max_abs(&pick(flat(&st.means2d()), 2), &pick_ref("means2d", 2));
        assert!(e < 1e-3, "{name}: means2d err {e}");
        // Conic entries are O(0.01..10) from a 2x2 inverse in f32: relative 1e-5, so 1e-4 absolute-relative.
        let rc = pick_ref("conics", 3);
        let e = max_abs(&pick(flat(&st.conics()), 3), &rc)
            / rc.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        assert!(e < 1e-4, "{name}: conics rel err {e}");
        let e = max_abs(&pick(to64(&st.depths()), 1), &pick_ref("depths", 1));
        assert!(e < 1e-5, "{name}: depths err {e}");
        let e = max_abs(&pick(flat(&st.colors()), 3), &pick_ref("colors", 3));
        assert!(e < 1e-5, "{name}: colors err {e}");
        let e_rgb = max_abs(&to64(&out.rgb.data), case.get("rgb"));
        let e_a = max_abs(&to64(&out.alpha.data), case.get("alpha"));
        println!("{name}: rgb err {e_rgb:.3e} alpha err {e_a:.3e}");
        assert!(e_rgb <= 1e-4, "{name}: rgb err {e_rgb}");
        assert!(e_a <= 1e-4, "{name}: alpha err {e_a}");
        let nc: Vec<f64> = out
            .n_contrib
            .as_ref()
            .unwrap()
            .iter()
            .map(|&v| v as f64)
            .collect();
        let mism = nc
            .iter()
            .zip(case.get("n_contrib"))
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(mism, 0, "{name}: n_contrib differs at {mism} pixels");
    }
}

#[test]
fn gradients_match_reference() {
    for name in CASES {
        let case = Case::load(name);
        let cloud = case.cloud();
        let cam = case.camera();
        let opts = RenderOptions {
            background: case.background(),
            ..Default::default()
        };
        let out = render(&cloud, &cam, &opts).unwrap();
        let wr: Vec<f32> = case
            .get("loss_weight_rgb")
            .iter()
            .map(|&v| v as f32)
            .collect();
        let wa: Vec<f32> = case
            .get("loss_weight_alpha")
            .iter()
            .map(|&v| v as f32)
            .collect();
        let g = backward(&cloud, &cam, &out.state, &wr, &wa).unwrap();
        let loss: f64 = out
            .rgb
            .data
            .iter()
            .zip(&wr)
            .map(|(a, b)| (*a as f64) * (*b as f64))
            .sum::<f64>()
            + out
                .alpha
                .data
                .iter()
                .zip(&wa)
                .map(|(a, b)| (*a as f64) * (*b as f64))
                .sum::<f64>();
        let lref = case.get("loss")[0];
        // Sum of ~10^4 f32 pixel values of size ~1: relative 1e-5 is well above accumulated rounding.
        assert!(
            (loss - lref).abs() <= 1e-5 * lref.abs().max(1.0) * 10.0,
            "{name}: loss {loss} vs {lref}"
        );
        for (key, ours) in [
            ("grad_means", flat(&g.means)),
            ("grad_quats", flat(&g.quats)),
            ("grad_log_scales", flat(&g.log_scales)),
            ("grad_logit_opacities", to64(&g.logit_opacities)),
            ("grad_sh", to64(&g.sh)),
        ] {
            let r = case.get(key);
            let cos = cosine(&ours, r);
            let mag = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let e = max_abs(&ours, r);
            println!("{name} {key}: cos {cos:.7} max err {e:.3e} (max |ref| {mag:.3e})");
            assert!(cos >= 0.9999, "{name} {key}: cosine {cos}");
            assert!(e <= 1e-3 * mag, "{name} {key}: max err {e} > 1e-3 * {mag}");
        }
    }
}
