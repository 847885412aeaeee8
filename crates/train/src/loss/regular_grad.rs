//! The regularisers of [`crate::loss::regular`] in plain Rust with their gradients, what a
//! training step uses: the same terms, conditions and order as the burn tensor functions,
//! which stay the reference (`tests/loss_regular.rs` compares the two, values and gradients).
//! Differentiating the tensor versions with burn's autodiff cost about 7 ms of a training
//! step; these passes take about 2 (BENCHMARKS, "A training step in plain Rust").
//!
//! Sums run over fixed blocks in order and edge gradients are scattered in edge order, so
//! values and gradients are the same bits for any thread count.

// Component loops (`c in 0..3`) mirror the vector formulas of the module table.
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

use crate::loss::graph::{BoundaryInfo, GarmentGraph};
use crate::loss::regular::{check_boundary, RegularWeights};
use crate::{Result, TrainError};

/// Rows (or edges) per parallel block of a sum.
const BLOCK: usize = 1024;

/// The residuals the regularisers see, as row-major values (rows: the graph's nodes).
#[derive(Clone, Copy, Debug)]
pub struct PlainInputs<'a> {
    /// Position residual at frame t, `[N, 3]`.
    pub dx: &'a [f32],
    /// The residual at t-1, `[N, 3]`.
    pub dx_prev: Option<&'a [f32]>,
    /// The residual at t-2, `[N, 3]`.
    pub dx_prev2: Option<&'a [f32]>,
    /// Log-scale residual `[N, 3]`.
    pub d_log_scale: Option<&'a [f32]>,
    /// SH residual `[N, C]`, with C.
    pub d_sh: Option<(&'a [f32], usize)>,
    /// Shading gain at t `[N]`.
    pub gain: Option<&'a [f32]>,
    /// Shading gain at t-1 `[N]`.
    pub gain_prev: Option<&'a [f32]>,
    /// Skinning-logit correction `[N, J]`, with J.
    pub skin_delta: Option<(&'a [f32], usize)>,
}

/// The regularisers' values and their gradients with respect to every input given: the
/// input's length, zeros where no computed term reads it; empty for an input not given.
#[derive(Clone, Debug, PartialEq)]
pub struct PlainRegular {
    /// The weighted total.
    pub total: f64,
    /// Each computed term's unweighted value, in the order of the module table of
    /// [`crate::loss::regular`].
    pub terms: Vec<(&'static str, f64)>,
    /// d total / d dx `[N, 3]`.
    pub dx: Vec<f32>,
    /// d total / d d_log_scale `[N, 3]`.
    pub d_log_scale: Vec<f32>,
    /// d total / d d_sh `[N, C]`.
    pub d_sh: Vec<f32>,
    /// d total / d gain `[N]`.
    pub gain: Vec<f32>,
    /// d total / d dx_prev `[N, 3]`.
    pub dx_prev: Vec<f32>,
    /// d total / d dx_prev2 `[N, 3]`.
    pub dx_prev2: Vec<f32>,
    /// d total / d gain_prev `[N]`.
    pub gain_prev: Vec<f32>,
    /// d total / d skin_delta `[N, J]`.
    pub skin_delta: Vec<f32>,
}

/// A sum over `0..n` of `f(i)` in fixed blocks, added in block order.
fn block_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let parts: Vec<f64> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| (b * BLOCK..((b + 1) * BLOCK).min(n)).map(&f).sum())
        .collect();
    parts.iter().sum()
}

fn row3(v: &[f32], i: usize) -> [f64; 3] {
    [v[3 * i] as f64, v[3 * i + 1] as f64, v[3 * i + 2] as f64]
}

fn check(what: &str, v: &[f32], rows: usize, cols: usize) -> Result<()> {
    if v.len() != rows * cols {
        return Err(TrainError::Invalid(format!(
            "regularisers: {what} has {} values, expected {rows} x {cols}",
            v.len()
        )));
    }
    Ok(())
}

/// The gradient of an input: `g` when a term computed it, zeros of the input's length when
/// none did, empty for an input not given.
fn given(g: Vec<f32>, input: Option<&[f32]>) -> Vec<f32> {
    match input {
        Some(v) if g.is_empty() => vec![0.0; v.len()],
        Some(_) => g,
        None => Vec::new(),
    }
}

/// Huber of `x` with threshold `delta`, and its derivative.
fn huber(x: f64, delta: f64) -> (f64, f64) {
    let a = x.abs();
    if a < delta {
        (0.5 * a * a, x)
    } else {
        (
            0.5 * delta * delta + delta * (a - delta),
            delta * x.signum(),
        )
    }
}

/// The regularisers of `inputs` on `graph` (and `boundary`) with the weights `w`, and their
/// gradients. Errors as [`crate::loss::regular::regularisers`] on mismatched sizes or weights.
pub fn regularisers_with_grads(
    inputs: &PlainInputs,
    graph: &GarmentGraph,
    boundary: Option<&BoundaryInfo>,
    w: &RegularWeights,
) -> Result<PlainRegular> {
    w.check()?;
    let n = graph.n;
    check("dx", inputs.dx, n, 3)?;
    for (name, v) in [
        ("dx_prev", inputs.dx_prev),
        ("dx_prev2", inputs.dx_prev2),
        ("d_log_scale", inputs.d_log_scale),
    ] {
        if let Some(v) = v {
            check(name, v, n, 3)?;
        }
    }
    for (name, v) in [("gain", inputs.gain), ("gain_prev", inputs.gain_prev)] {
        if let Some(v) = v {
            check(name, v, n, 1)?;
        }
    }
    if let Some((v, c)) = inputs.d_sh {
        check("d_sh", v, n, c)?;
    }
    if let Some((v, c)) = inputs.skin_delta {
        check("skin_delta", v, n, c)?;
    }
    check_boundary(boundary, n)?;
    let dx = inputs.dx;
    let h = graph.spacing as f64;
    let inv_h2 = 1.0 / (h * h);
    let eps = 1e-3 * graph.spacing as f64;
    let ne = graph.n_edges();
    let has_edges = ne > 0;
    let needs_graph = n > 0
        && (w.laplacian > 0.0
            || (has_edges && (w.edge > 0.0 || w.spring > 0.0 || w.sh_smooth > 0.0)));
    let nf = n.max(1) as f64;
    let mut terms: Vec<(&'static str, f32, f64)> = Vec::new();
    let mut g_dx = vec![0.0f64; n * 3];
    let (mut g_prev, mut g_prev2, mut g_gain_prev) = (Vec::new(), Vec::new(), Vec::new());

    if needs_graph && w.laplacian > 0.0 {
        // L_i = dx_i - mean of the neighbours (0 for an isolated node); the gradient at i is
        // c (L_i - sum over neighbours k of L_k / deg k), the graph being undirected (as
        // `GarmentGraph` builds it: every neighbour list is the other end's too).
        let lap: Vec<[f64; 3]> = (0..n)
            .into_par_iter()
            .with_min_len(BLOCK)
            .map(|i| {
                let nb = graph.neighbours_of(i);
                if nb.is_empty() {
                    return [0.0; 3];
                }
                let x = row3(dx, i);
                let mut m = [0.0f64; 3];
                for &j in nb {
                    let y = row3(dx, j as usize);
                    for c in 0..3 {
                        m[c] += y[c];
                    }
                }
                let k = nb.len() as f64;
                [x[0] - m[0] / k, x[1] - m[1] / k, x[2] - m[2] / k]
            })
            .collect();
        let v = block_sum(n, |i| lap[i].iter().map(|l| l * l).sum::<f64>()) / nf * inv_h2;
        terms.push(("laplacian", w.laplacian, v));
        let c = w.laplacian as f64 * 2.0 * inv_h2 / nf;
        g_dx.par_chunks_mut(3).enumerate().for_each(|(i, g)| {
            let mut s = lap[i];
            for &k in graph.neighbours_of(i) {
                let k = k as usize;
                let dk = graph.neighbours_of(k).len() as f64;
                for cc in 0..3 {
                    s[cc] -= lap[k][cc] / dk;
                }
            }
            for cc in 0..3 {
                g[cc] += c * s[cc];
            }
        });
    }
    // Edge terms: per-edge gradients with respect to diff = dx_i - dx_j, scattered in edge
    // order.
    let mut g_edge: Option<Vec<[f64; 3]>> = None;
    if needs_graph && has_edges && (w.edge > 0.0 || w.spring > 0.0) {
        let ef = ne as f64;
        let diff = |e: usize| {
            let [i, j] = graph.edges[e];
            let (a, b) = (row3(dx, i as usize), row3(dx, j as usize));
            [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
        };
        let mut ge = vec![[0.0f64; 3]; ne];
        if w.edge > 0.0 {
            let stretch = |e: usize| {
                let d = diff(e);
                let r = graph.rest[e];
                let v = [r[0] as f64 + d[0], r[1] as f64 + d[1], r[2] as f64 + d[2]];
                let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + eps * eps).sqrt();
                let rl = graph.rest_len[e] as f64;
                let rest = (rl * rl + eps * eps).sqrt();
                (len - rest, v, len)
            };
            let value = block_sum(ne, |e| stretch(e).0.powi(2)) / ef * inv_h2;
            terms.push(("edge", w.edge, value));
            let c = w.edge as f64 * 2.0 * inv_h2 / ef;
            ge.par_iter_mut()
                .with_min_len(BLOCK)
                .enumerate()
                .for_each(|(e, g)| {
                    let (s, v, len) = stretch(e);
                    for cc in 0..3 {
                        g[cc] += c * s * v[cc] / len;
                    }
                });
        }
        if w.spring > 0.0 {
            let delta = w.huber_delta as f64;
            let value = block_sum(ne, |e| {
                diff(e).iter().map(|&d| huber(d / h, delta).0).sum::<f64>()
            }) / ef;
            terms.push(("spring", w.spring, value));
            let c = w.spring as f64 / ef / h;
            ge.par_iter_mut()
                .with_min_len(BLOCK)
                .enumerate()
                .for_each(|(e, g)| {
                    let d = diff(e);
                    for cc in 0..3 {
                        g[cc] += c * huber(d[cc] / h, delta).1;
                    }
                });
        }
        g_edge = Some(ge);
    }
    if let Some(ge) = &g_edge {
        for (e, g) in ge.iter().enumerate() {
            let [i, j] = graph.edges[e];
            for c in 0..3 {
                g_dx[i as usize * 3 + c] += g[c];
                g_dx[j as usize * 3 + c] -= g[c];
            }
        }
    }
    if w.temporal > 0.0 && n > 0 {
        if let Some(prev) = inputs.dx_prev {
            let acc = |k: usize| match inputs.dx_prev2 {
                Some(p2) => dx[k] as f64 - 2.0 * prev[k] as f64 + p2[k] as f64,
                None => dx[k] as f64 - prev[k] as f64,
            };
            let v = block_sum(n, |i| (0..3).map(|c| acc(3 * i + c).powi(2)).sum()) / nf * inv_h2;
            terms.push(("temporal", w.temporal, v));
            let c = w.temporal as f64 * 2.0 * inv_h2 / nf;
            g_dx.par_iter_mut()
                .with_min_len(BLOCK)
                .enumerate()
                .for_each(|(k, g)| *g += c * acc(k));
            // The earlier frames' residuals enter with -2 and 1 (-1 without dx_{t-2}).
            let k_prev = if inputs.dx_prev2.is_some() {
                -2.0
            } else {
                -1.0
            };
            g_prev = (0..n * 3).map(|k| (k_prev * c * acc(k)) as f32).collect();
            if inputs.dx_prev2.is_some() {
                g_prev2 = (0..n * 3).map(|k| (c * acc(k)) as f32).collect();
            }
        }
    }
    if w.boundary > 0.0 && n > 0 {
        if let Some(b) = boundary {
            let inward = |i: usize| {
                let (x, nr) = (row3(dx, i), b.normals[i]);
                let dot = x[0] * nr[0] as f64 + x[1] * nr[1] as f64 + x[2] * nr[2] as f64;
                (-dot / h).max(0.0)
            };
            let v = block_sum(n, |i| inward(i).powi(2) * b.weight[i] as f64) / nf;
            terms.push(("boundary", w.boundary, v));
            let c = w.boundary as f64 * 2.0 / nf;
            g_dx.par_chunks_mut(3).enumerate().for_each(|(i, g)| {
                let s = inward(i);
                if s > 0.0 {
                    for cc in 0..3 {
                        g[cc] -= c * b.weight[i] as f64 * s * b.normals[i][cc] as f64 / h;
                    }
                }
            });
        }
    }
    if w.position > 0.0 && n > 0 {
        let r_free = w.free_radius as f64;
        let excess = |i: usize| {
            let x = row3(dx, i);
            let len = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + eps * eps).sqrt();
            ((len - r_free).max(0.0), x, len)
        };
        let v = block_sum(n, |i| excess(i).0.powi(2)) / nf * inv_h2;
        terms.push(("position", w.position, v));
        let c = w.position as f64 * 2.0 * inv_h2 / nf;
        g_dx.par_chunks_mut(3).enumerate().for_each(|(i, g)| {
            let (s, x, len) = excess(i);
            if s > 0.0 {
                for cc in 0..3 {
                    g[cc] += c * s * x[cc] / len;
                }
            }
        });
    }
    // Mean squares: the value and 2 w v / count as the gradient.
    let mean_square = |v: &[f32], weight: f32| -> (f64, Vec<f32>) {
        let count = v.len().max(1) as f64;
        let value = block_sum(v.len(), |k| (v[k] as f64).powi(2)) / count;
        let c = weight as f64 * 2.0 / count;
        (value, v.iter().map(|&x| (c * x as f64) as f32).collect())
    };
    let mut g_skin = Vec::new();
    if w.skinning > 0.0 {
        if let Some((s, _)) = inputs.skin_delta.filter(|(_, c)| *c > 0 && n > 0) {
            let (v, g) = mean_square(s, w.skinning);
            terms.push(("skinning", w.skinning, v));
            g_skin = g;
        }
    }
    let mut g_scale = Vec::new();
    if w.scale > 0.0 && n > 0 {
        if let Some(s) = inputs.d_log_scale {
            let (v, g) = mean_square(s, w.scale);
            terms.push(("scale", w.scale, v));
            g_scale = g;
        }
    }
    let mut g_sh = Vec::new();
    if let Some((sh, cols)) = inputs.d_sh.filter(|(_, c)| *c > 0 && n > 0) {
        g_sh = vec![0.0f32; sh.len()];
        if w.sh_magnitude > 0.0 {
            let (v, g) = mean_square(sh, w.sh_magnitude);
            terms.push(("sh_magnitude", w.sh_magnitude, v));
            g_sh = g;
        }
        if w.sh_smooth > 0.0 && has_edges && needs_graph {
            let count = (ne * cols) as f64;
            let d = |e: usize, c: usize| {
                let [i, j] = graph.edges[e];
                sh[i as usize * cols + c] as f64 - sh[j as usize * cols + c] as f64
            };
            let v = block_sum(ne, |e| (0..cols).map(|c| d(e, c).powi(2)).sum()) / count;
            terms.push(("sh_smooth", w.sh_smooth, v));
            let k = w.sh_smooth as f64 * 2.0 / count;
            let mut g = vec![0.0f64; sh.len()];
            for (e, &[i, j]) in graph.edges.iter().enumerate() {
                for c in 0..cols {
                    let v = k * d(e, c);
                    g[i as usize * cols + c] += v;
                    g[j as usize * cols + c] -= v;
                }
            }
            for (o, v) in g_sh.iter_mut().zip(&g) {
                *o = (*o as f64 + v) as f32;
            }
        }
    }
    let mut g_gain = Vec::new();
    if w.shading_temporal > 0.0 && n > 0 {
        if let (Some(g), Some(gp)) = (inputs.gain, inputs.gain_prev) {
            let v = block_sum(n, |i| (g[i] as f64 - gp[i] as f64).powi(2)) / nf;
            terms.push(("shading_temporal", w.shading_temporal, v));
            let c = w.shading_temporal as f64 * 2.0 / nf;
            g_gain = g
                .iter()
                .zip(gp)
                .map(|(&a, &b)| (c * (a as f64 - b as f64)) as f32)
                .collect();
            g_gain_prev = g_gain.iter().map(|v| -v).collect();
        }
    }
    let total = terms.iter().map(|(_, wt, v)| *wt as f64 * v).sum();
    Ok(PlainRegular {
        total,
        terms: terms.into_iter().map(|(k, _, v)| (k, v)).collect(),
        dx: g_dx.into_iter().map(|v| v as f32).collect(),
        d_log_scale: given(g_scale, inputs.d_log_scale),
        d_sh: given(g_sh, inputs.d_sh.map(|(v, _)| v)),
        gain: given(g_gain, inputs.gain),
        dx_prev: given(g_prev, inputs.dx_prev),
        dx_prev2: given(g_prev2, inputs.dx_prev2),
        gain_prev: given(g_gain_prev, inputs.gain_prev),
        skin_delta: given(g_skin, inputs.skin_delta.map(|(v, _)| v)),
    })
}
