//! Residual regularisers: zero where they must be, positive otherwise, and autodiff gradients
//! against central finite differences.

use burn::tensor::{DType, Device, Tensor, TensorData};
use train::loss::graph::{BoundaryInfo, BoundaryParams, GarmentGraph, K_NEIGHBOURS};
use train::loss::regular::{regularisers, RegularInputs, RegularWeights};
use train::TrainError;

/// The project's SplitMix64 (`common::rng`).
use common::SplitMix64 as Rng;

/// Signed draws for the fixtures.
trait Signed {
    fn signed(&mut self, a: f64) -> f64;
}

impl Signed for Rng {
    fn signed(&mut self, a: f64) -> f64 {
        a * (2.0 * self.next_f64() - 1.0)
    }
}

/// A jittered 5x4x2 lattice with 1 cm spacing above a body plane at z = -1 cm (normals +z).
struct Fixture {
    pts: Vec<[f32; 3]>,
    graph: GarmentGraph,
    boundary: BoundaryInfo,
}

fn fixture() -> Fixture {
    let mut r = Rng(7);
    let mut pts = Vec::new();
    for i in 0..5 {
        for j in 0..4 {
            for k in 0..2 {
                pts.push([
                    (i as f64 * 0.01 + r.signed(0.001)) as f32,
                    (j as f64 * 0.01 + r.signed(0.001)) as f32,
                    (k as f64 * 0.01 + r.signed(0.001)) as f32,
                ]);
            }
        }
    }
    let graph = GarmentGraph::new(&pts, K_NEIGHBOURS).unwrap();
    let mut verts = Vec::new();
    for i in 0..12 {
        for j in 0..10 {
            verts.push([i as f32 * 0.005 - 0.005, j as f32 * 0.005 - 0.005, -0.01]);
        }
    }
    let normals = vec![[0.0, 0.0, 1.0]; verts.len()];
    let boundary = BoundaryInfo::from_surface(
        &pts,
        &verts,
        &normals,
        // Vertex normals everywhere (+z), weight 1.
        &BoundaryParams {
            far_offset: 1.0,
            falloff: f32::INFINITY,
        },
    )
    .unwrap();
    Fixture {
        pts,
        graph,
        boundary,
    }
}

fn t2(v: &[f64], cols: usize, device: &Device) -> Tensor<2> {
    Tensor::<2>::from_data(
        TensorData::new(v.to_vec(), [v.len() / cols, cols]),
        (device, DType::F64),
    )
}

fn value(t: &Tensor<1>) -> f64 {
    t.to_data().try_to_vec::<f64>().unwrap()[0]
}

/// Every term's value by name.
fn terms(inp: &RegularInputs, f: &Fixture, w: &RegularWeights) -> Vec<(&'static str, f64)> {
    let (total, terms) = regularisers(inp, &f.graph, Some(&f.boundary), w).unwrap();
    let out: Vec<(&'static str, f64)> = terms.iter().map(|(k, v)| (*k, value(v))).collect();
    let sum: f64 = out.iter().map(|(k, v)| v * weight_of(w, k) as f64).sum();
    assert!(
        (value(&total) - sum).abs() <= 1e-9 * sum.abs().max(1e-12),
        "total {} vs {sum}",
        value(&total)
    );
    out
}

fn weight_of(w: &RegularWeights, name: &str) -> f32 {
    match name {
        "laplacian" => w.laplacian,
        "edge" => w.edge,
        "temporal" => w.temporal,
        "spring" => w.spring,
        "boundary" => w.boundary,
        "position" => w.position,
        "skinning" => w.skinning,
        "scale" => w.scale,
        "sh_magnitude" => w.sh_magnitude,
        "sh_smooth" => w.sh_smooth,
        "shading_temporal" => w.shading_temporal,
        _ => panic!("unknown term {name}"),
    }
}

fn get(t: &[(&'static str, f64)], name: &str) -> f64 {
    t.iter()
        .find(|(k, _)| *k == name)
        .unwrap_or_else(|| panic!("term {name} missing from {t:?}"))
        .1
}

fn full_inputs(dx: &[f64], prev: &[f64], prev2: &[f64], n: usize, d: &Device) -> RegularInputs {
    RegularInputs {
        dx: t2(dx, 3, d),
        dx_prev: Some(t2(prev, 3, d)),
        dx_prev2: Some(t2(prev2, 3, d)),
        d_log_scale: Some(t2(&vec![0.0; n * 3], 3, d)),
        d_sh: Some(t2(&vec![0.0; n * 3], 3, d)),
        gain: Some(t2(&vec![0.8; n], 1, d)),
        gain_prev: Some(t2(&vec![0.8; n], 1, d)),
        skin_delta: Some(t2(&vec![0.0; n * 5], 5, d)),
    }
}

const ALL: [&str; 11] = [
    "laplacian",
    "edge",
    "spring",
    "temporal",
    "boundary",
    "position",
    "skinning",
    "scale",
    "sh_magnitude",
    "sh_smooth",
    "shading_temporal",
];

#[test]
fn zero_residuals_give_zero_terms() {
    let f = fixture();
    let n = f.graph.n;
    let d = Device::flex();
    let z = vec![0.0; n * 3];
    let t = terms(
        &full_inputs(&z, &z, &z, n, &d),
        &f,
        &RegularWeights::default(),
    );
    let names: Vec<&str> = t.iter().map(|x| x.0).collect();
    assert_eq!(names, ALL);
    for (k, v) in &t {
        assert!(v.abs() < 1e-12, "{k} = {v}");
    }
}

#[test]
fn rigid_translation_is_free_for_the_graph_terms() {
    let f = fixture();
    let n = f.graph.n;
    let d = Device::flex();
    // 2 cm sideways and up (inside the 5 cm free radius, outward from the body plane), at
    // constant velocity over three frames.
    let v = [0.01, -0.005, 0.005];
    let at = |s: f64| -> Vec<f64> { (0..n).flat_map(|_| v.map(|c| c * s)).collect() };
    let t = terms(
        &full_inputs(&at(2.0), &at(1.0), &at(0.0), n, &d),
        &f,
        &RegularWeights::default(),
    );
    for k in [
        "laplacian",
        "edge",
        "spring",
        "temporal",
        "boundary",
        "position",
    ] {
        assert!(get(&t, k).abs() < 1e-12, "{k} = {}", get(&t, k));
    }
}

#[test]
fn non_rigid_motion_is_penalised() {
    let f = fixture();
    let n = f.graph.n;
    let d = Device::flex();
    let mut r = Rng(11);
    let dx: Vec<f64> = (0..n * 3).map(|_| r.signed(0.004)).collect();
    let z = vec![0.0; n * 3];
    let t = terms(
        &full_inputs(&dx, &z, &z, n, &d),
        &f,
        &RegularWeights::default(),
    );
    for k in ["laplacian", "edge", "spring", "temporal", "boundary"] {
        assert!(get(&t, k) > 1e-6, "{k} = {}", get(&t, k));
    }
    // Inside the free radius the position term is still zero.
    assert_eq!(get(&t, "position"), 0.0);
    // Beyond it, positive.
    let far: Vec<f64> = (0..n).flat_map(|_| [0.0, 0.0, 0.08]).collect();
    let t = terms(
        &RegularInputs::from_dx(t2(&far, 3, &d)),
        &f,
        &RegularWeights::default(),
    );
    assert!(get(&t, "position") > 0.0);
    assert_eq!(get(&t, "boundary"), 0.0);
}

#[test]
fn boundary_term_penalises_inward_motion_only() {
    let f = fixture();
    let n = f.graph.n;
    let d = Device::flex();
    let w = RegularWeights::default();
    let along = |v: [f64; 3]| -> f64 {
        let dx: Vec<f64> = (0..n).flat_map(|_| v).collect();
        get(
            &terms(&RegularInputs::from_dx(t2(&dx, 3, &d)), &f, &w),
            "boundary",
        )
    };
    assert_eq!(along([0.0, 0.0, 0.01]), 0.0, "outward");
    assert_eq!(along([0.01, 0.02, 0.0]), 0.0, "tangential");
    let inward = along([0.0, 0.0, -0.01]);
    assert!(inward > 0.0);
    // relu(-dx.n / h)^2 with weight 1 (infinite fall-off): (0.01 / h)^2.
    let h = f.graph.spacing as f64;
    assert!((inward - (0.01 / h).powi(2)).abs() < 1e-6 * inward);
}

#[test]
fn appearance_terms() {
    let f = fixture();
    let n = f.graph.n;
    let d = Device::flex();
    let z = vec![0.0; n * 3];
    let w = RegularWeights::default();
    let mut inp = full_inputs(&z, &z, &z, n, &d);
    // A constant SH shift: magnitude only.
    inp.d_sh = Some(t2(&vec![0.1; n * 3], 3, &d));
    let t = terms(&inp, &f, &w);
    assert!((get(&t, "sh_magnitude") - 0.01).abs() < 1e-12);
    assert!(get(&t, "sh_smooth").abs() < 1e-12);
    // A varying one is rough.
    let mut r = Rng(3);
    inp.d_sh = Some(t2(
        &(0..n * 3).map(|_| r.signed(0.1)).collect::<Vec<_>>(),
        3,
        &d,
    ));
    inp.gain_prev = Some(t2(&vec![0.7; n], 1, &d));
    inp.skin_delta = Some(t2(&vec![0.5; n * 5], 5, &d));
    inp.d_log_scale = Some(t2(&vec![-0.2; n * 3], 3, &d));
    let t = terms(&inp, &f, &w);
    assert!(get(&t, "sh_smooth") > 0.0);
    assert!((get(&t, "shading_temporal") - 0.01).abs() < 1e-9);
    assert!((get(&t, "skinning") - 0.25).abs() < 1e-12);
    assert!((get(&t, "scale") - 0.04).abs() < 1e-12);
}

#[test]
fn missing_inputs_and_zero_weights_skip_terms() {
    let f = fixture();
    let d = Device::flex();
    let dx = t2(&vec![0.001; f.graph.n * 3], 3, &d);
    let (total, t) = regularisers(
        &RegularInputs::from_dx(dx.clone()),
        &f.graph,
        None,
        &RegularWeights::default(),
    )
    .unwrap();
    let names: Vec<&str> = t.iter().map(|x| x.0).collect();
    assert_eq!(names, ["laplacian", "edge", "spring", "position"]);
    assert!(value(&total).abs() < 1e-12);
    let none = RegularWeights {
        laplacian: 0.0,
        edge: 0.0,
        spring: 0.0,
        position: 0.0,
        ..RegularWeights::default()
    };
    let (total, t) = regularisers(&RegularInputs::from_dx(dx), &f.graph, None, &none).unwrap();
    assert!(t.is_empty());
    assert_eq!(total.dims(), [1]);
    assert_eq!(value(&total), 0.0);
}

#[test]
fn shape_mismatches_are_invalid() {
    let f = fixture();
    let n = f.graph.n;
    let d = Device::flex();
    let bad_rows = RegularInputs::from_dx(t2(&vec![0.0; (n - 1) * 3], 3, &d));
    let r = regularisers(&bad_rows, &f.graph, None, &RegularWeights::default());
    assert!(matches!(r, Err(TrainError::Invalid(_))));
    let mut bad_gain = RegularInputs::from_dx(t2(&vec![0.0; n * 3], 3, &d));
    bad_gain.gain = Some(t2(&vec![0.0; n * 2], 2, &d));
    let r = regularisers(&bad_gain, &f.graph, None, &RegularWeights::default());
    assert!(matches!(r, Err(TrainError::Invalid(_))));
    let bad_w = RegularWeights {
        edge: f32::NAN,
        ..RegularWeights::default()
    };
    let r = regularisers(
        &RegularInputs::from_dx(t2(&vec![0.0; n * 3], 3, &d)),
        &f.graph,
        None,
        &bad_w,
    );
    assert!(matches!(r, Err(TrainError::Invalid(_))));
}

/// Loss of `dx` (the other inputs fixed) on the plain device, in f64.
fn loss_of(dx: &[f64], rest: &[Vec<f64>; 4], f: &Fixture, w: &RegularWeights) -> f64 {
    let d = Device::flex();
    let n = f.graph.n;
    let inp = RegularInputs {
        dx: t2(dx, 3, &d),
        dx_prev: Some(t2(&rest[0], 3, &d)),
        dx_prev2: Some(t2(&rest[1], 3, &d)),
        d_log_scale: None,
        d_sh: Some(t2(&rest[2], 3, &d)),
        gain: Some(t2(&rest[3], 1, &d)),
        gain_prev: Some(t2(&vec![0.9; n], 1, &d)),
        skin_delta: None,
    };
    value(
        &regularisers(&inp, &f.graph, Some(&f.boundary), w)
            .unwrap()
            .0,
    )
}

/// Autodiff gradient of the total with respect to `dx` against central differences (f64).
fn grad_check(name: &str, w: &RegularWeights) {
    let f = fixture();
    let n = f.graph.n;
    let mut r = Rng(5);
    // Residuals of a few mm (inward and outward), some beyond the free radius.
    let mut dx: Vec<f64> = (0..n * 3).map(|_| r.signed(0.006)).collect();
    for v in dx.iter_mut().step_by(7) {
        *v += 0.06;
    }
    let rest = [
        (0..n * 3).map(|_| r.signed(0.005)).collect::<Vec<_>>(),
        (0..n * 3).map(|_| r.signed(0.005)).collect::<Vec<_>>(),
        (0..n * 3).map(|_| r.signed(0.1)).collect::<Vec<_>>(),
        (0..n).map(|_| 0.5 + r.next_f64() * 0.5).collect::<Vec<_>>(),
    ];
    let ad = Device::flex().autodiff();
    let x = t2(&dx, 3, &ad).require_grad();
    let inp = RegularInputs {
        dx: x.clone(),
        dx_prev: Some(t2(&rest[0], 3, &ad)),
        dx_prev2: Some(t2(&rest[1], 3, &ad)),
        d_log_scale: None,
        d_sh: Some(t2(&rest[2], 3, &ad)),
        gain: Some(t2(&rest[3], 1, &ad)),
        gain_prev: Some(t2(&vec![0.9; n], 1, &ad)),
        skin_delta: None,
    };
    let (total, _) = regularisers(&inp, &f.graph, Some(&f.boundary), w).unwrap();
    let grads = total.backward();
    let g: Vec<f64> = x
        .grad(&grads)
        .expect("dx has a gradient")
        .to_data()
        .try_to_vec::<f64>()
        .unwrap();
    let step = 1e-6;
    let mut err = 0.0f64;
    let mut gmax = 0.0f64;
    for k in 0..dx.len() {
        let mut p = dx.clone();
        p[k] += step;
        let lp = loss_of(&p, &rest, &f, w);
        p[k] -= 2.0 * step;
        let lm = loss_of(&p, &rest, &f, w);
        let fd = (lp - lm) / (2.0 * step);
        err = err.max((fd - g[k]).abs());
        gmax = gmax.max(g[k].abs());
    }
    println!(
        "{name}: max |autodiff - fd| = {err:.3e}, max |grad| = {gmax:.3e}, relative {:.3e}",
        err / gmax
    );
    // f64 throughout: central differences with a 1e-6 m step (1e-4 spacings) have a truncation
    // error ~ step^2 f''' / 6 and a rounding error ~ 1e-16 |L| / step, both below 1e-6 of the
    // largest entry here; the Huber and relu kinks are not within a step of any input (checked
    // by the bound holding).
    assert!(gmax > 0.0);
    assert!(err <= 1e-6 * gmax, "{name}: {err:.3e} > 1e-6 * {gmax:.3e}");
}

#[test]
fn edge_term_autodiff_matches_finite_differences() {
    let only_edge = RegularWeights {
        laplacian: 0.0,
        edge: 1.0,
        temporal: 0.0,
        spring: 0.0,
        boundary: 0.0,
        position: 0.0,
        skinning: 0.0,
        scale: 0.0,
        sh_magnitude: 0.0,
        sh_smooth: 0.0,
        shading_temporal: 0.0,
        ..RegularWeights::default()
    };
    grad_check("edge", &only_edge);
}

#[test]
fn all_geometric_terms_autodiff_matches_finite_differences() {
    grad_check("all terms (default weights)", &RegularWeights::default());
}

#[test]
fn builds_on_an_f32_autodiff_device() {
    // The trainer's setting: f32 tensors on the autodiff device; gradients flow to dx.
    let f = fixture();
    let n = f.graph.n;
    let ad = Device::flex().autodiff();
    let mut r = Rng(9);
    let v: Vec<f32> = (0..n * 3).map(|_| r.signed(0.01) as f32).collect();
    let x = Tensor::<2>::from_data(TensorData::new(v, [n, 3]), &ad).require_grad();
    let (total, _) = regularisers(
        &RegularInputs::from_dx(x.clone()),
        &f.graph,
        Some(&f.boundary),
        &RegularWeights::default(),
    )
    .unwrap();
    let g = x
        .grad(&total.backward())
        .unwrap()
        .to_data()
        .try_to_vec::<f32>()
        .unwrap();
    assert_eq!(g.len(), n * 3);
    assert!(g.iter().all(|v| v.is_finite()) && g.iter().any(|&v| v != 0.0));
    let _ = &f.pts;
}

#[test]
fn plain_regularisers_equal_the_tensor_ones_and_their_autodiff() {
    // `regular_grad` (what a training step runs) against the burn functions in f64 on the
    // same inputs: every term on, residuals that cross the Huber threshold, the free radius
    // and the boundary, a 5-wide skinning correction.
    use train::loss::regular_grad::{regularisers_with_grads, PlainInputs};
    let f = fixture();
    let n = f.graph.n;
    let mut r = Rng(11);
    let mut signed =
        |a: f64, k: usize| -> Vec<f32> { (0..k).map(|_| r.signed(a) as f32).collect() };
    let mut dx = signed(0.008, n * 3);
    for v in dx.iter_mut().step_by(5) {
        *v += 0.06;
    }
    let (prev, prev2) = (signed(0.005, n * 3), signed(0.005, n * 3));
    let (scale, sh, skin) = (signed(0.2, n * 3), signed(0.1, n * 3), signed(0.5, n * 5));
    let gain: Vec<f32> = signed(0.2, n).iter().map(|v| 0.7 + v).collect();
    let gain_prev: Vec<f32> = signed(0.2, n).iter().map(|v| 0.7 + v).collect();
    let w = RegularWeights::default();
    let ours = regularisers_with_grads(
        &PlainInputs {
            dx: &dx,
            dx_prev: Some(&prev),
            dx_prev2: Some(&prev2),
            d_log_scale: Some(&scale),
            d_sh: Some((&sh, 3)),
            gain: Some(&gain),
            gain_prev: Some(&gain_prev),
            skin_delta: Some((&skin, 5)),
        },
        &f.graph,
        Some(&f.boundary),
        &w,
    )
    .unwrap();
    let ad = Device::flex().autodiff();
    let wide = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
    let leaf = |v: &[f32], cols: usize| t2(&wide(v), cols, &ad).require_grad();
    let (x, s, h, g, k) = (
        leaf(&dx, 3),
        leaf(&scale, 3),
        leaf(&sh, 3),
        leaf(&gain, 1),
        leaf(&skin, 5),
    );
    let (p1, p2, gp) = (leaf(&prev, 3), leaf(&prev2, 3), leaf(&gain_prev, 1));
    let inp = RegularInputs {
        dx: x.clone(),
        dx_prev: Some(p1.clone()),
        dx_prev2: Some(p2.clone()),
        d_log_scale: Some(s.clone()),
        d_sh: Some(h.clone()),
        gain: Some(g.clone()),
        gain_prev: Some(gp.clone()),
        skin_delta: Some(k.clone()),
    };
    let (total, terms) = regularisers(&inp, &f.graph, Some(&f.boundary), &w).unwrap();
    // Both sum in f64 over the same float32 inputs; the tensor functions form their
    // constants (1 / h^2, eps, the weights) in float32, a few 2^-24 relative: 1e-6.
    let names: Vec<&str> = terms.iter().map(|(k, _)| *k).collect();
    let our_names: Vec<&str> = ours.terms.iter().map(|(k, _)| *k).collect();
    assert_eq!(names, our_names);
    assert_eq!(names.len(), 11, "every term computed");
    for ((name, t), (_, v)) in terms.iter().zip(&ours.terms) {
        let want = value(t);
        println!("{name}: burn {want:.9e}, plain {v:.9e}");
        assert!(
            want > 0.0,
            "{name} is zero: the fixture does not exercise it"
        );
        assert!(
            (v - want).abs() <= 1e-6 * want.abs(),
            "{name}: {v} vs {want}"
        );
    }
    assert!((ours.total - value(&total)).abs() <= 1e-6 * value(&total));
    let grads = total.backward();
    for (name, leaf, plain) in [
        ("dx", &x, &ours.dx),
        ("d_log_scale", &s, &ours.d_log_scale),
        ("d_sh", &h, &ours.d_sh),
        ("gain", &g, &ours.gain),
        ("skin_delta", &k, &ours.skin_delta),
        ("dx_prev", &p1, &ours.dx_prev),
        ("dx_prev2", &p2, &ours.dx_prev2),
        ("gain_prev", &gp, &ours.gain_prev),
    ] {
        let want: Vec<f64> = leaf
            .grad(&grads)
            .expect("a gradient")
            .to_data()
            .try_to_vec::<f64>()
            .unwrap();
        let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = want
            .iter()
            .zip(plain.iter())
            .map(|(a, &b)| (a - b as f64).abs())
            .fold(0.0f64, f64::max);
        println!("grad {name}: max |plain - autodiff| {err:.3e} of {scale:.3e}");
        // As the values, plus the plain gradients' final rounding to float32: 1e-6.
        assert!(
            scale > 0.0 && err <= 1e-6 * scale,
            "{name}: {err:.3e} vs {scale:.3e}"
        );
    }
}
