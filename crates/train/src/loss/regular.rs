//! Residual regularisers of `L_reg` and the SH / shading terms of `L_app` (paper Sec. 3.4) as
//! burn tensor functions, so their gradients flow straight into the dynamic module.
//!
//! Inputs are per garment Gaussian (rows in the order of the [`GarmentGraph`] nodes). `dx` is
//! the canonical position residual in metres (`lambda_x dx` of Eq. 15). Geometric terms are
//! measured in units of the graph's mean edge length `h` ([`GarmentGraph::spacing`]), so their
//! weights do not depend on the avatar's sampling density. With `L_i = dx_i - mean_{j~i} dx_j`,
//! edges `e = (i, j)` with rest vector `r_e = x_i - x_j`, and `|v|_eps = sqrt(|v|^2 + eps^2)`
//! (`eps = 1e-3 h`, keeps the square roots differentiable at 0):
//!
//! | name | value | default weight |
//! |---|---|---|
//! | `laplacian` | `mean_i |L_i|^2 / h^2` (isolated nodes give 0) | 1.0 |
//! | `edge` | `mean_e (|r_e + dx_i - dx_j|_eps - |r_e|_eps)^2 / h^2` | 1.0 |
//! | `spring` | `mean_e sum_c Huber_delta((dx_i - dx_j)_c / h)` | 0.1 |
//! | `temporal` | `mean_i |dx_t - 2 dx_{t-1} + dx_{t-2}|^2 / h^2` (`|dx_t - dx_{t-1}|^2 / h^2` without `dx_{t-2}`) | 0.5 |
//! | `boundary` | `mean_i w_i relu(-(dx_i . n_i) / h)^2` (only inward motion) | 1.0 |
//! | `position` | `mean_i relu(|dx_i|_eps - r_free)^2 / h^2` | 1.0 |
//! | `skinning` | `mean (skin_delta)^2` | 0.01 |
//! | `scale` | `mean (d_log_scale)^2` | 0.01 |
//! | `sh_magnitude` | `mean (d_sh)^2` | 0.1 |
//! | `sh_smooth` | `mean_{e, c} (d_sh_i - d_sh_j)_c^2` | 0.1 |
//! | `shading_temporal` | `mean (g_t - g_{t-1})^2` | 0.1 |
//!
//! `Huber_delta(x) = 0.5 min(|x|, delta)^2 + delta relu(|x| - delta)`. A term is computed when its
//! weight is positive and its inputs are given (the temporal terms need the previous frames,
//! the boundary term a [`BoundaryInfo`]).

use burn::tensor::activation::relu;
use burn::tensor::{Int, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::loss::graph::{BoundaryInfo, GarmentGraph};
use crate::{Result, TrainError};

/// Weights and parameters of the residual regularisers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RegularWeights {
    /// Laplacian smoothness of `dx`.
    pub laplacian: f32,
    /// Edge-length preservation.
    pub edge: f32,
    /// Temporal acceleration (velocity without `dx_{t-2}`).
    pub temporal: f32,
    /// Spring (Huber on neighbouring offsets' difference).
    pub spring: f32,
    /// Asymmetric outer boundary.
    pub boundary: f32,
    /// Bounded position correction beyond [`RegularWeights::free_radius`].
    pub position: f32,
    /// Skinning correction magnitude.
    pub skinning: f32,
    /// Log-scale correction magnitude.
    pub scale: f32,
    /// SH correction magnitude.
    pub sh_magnitude: f32,
    /// SH correction spatial smoothness over the graph.
    pub sh_smooth: f32,
    /// Temporal shading-gain smoothness.
    pub shading_temporal: f32,
    /// Displacement that is free of the position penalty, metres.
    pub free_radius: f32,
    /// Huber threshold of the spring term, in graph spacings.
    pub huber_delta: f32,
}

impl Default for RegularWeights {
    fn default() -> Self {
        RegularWeights {
            laplacian: 1.0,
            edge: 1.0,
            temporal: 0.5,
            spring: 0.1,
            boundary: 1.0,
            position: 1.0,
            skinning: 0.01,
            scale: 0.01,
            sh_magnitude: 0.1,
            sh_smooth: 0.1,
            shading_temporal: 0.1,
            free_radius: 0.05,
            huber_delta: 0.5,
        }
    }
}

impl RegularWeights {
    pub(crate) fn check(&self) -> Result<()> {
        let all = [
            ("laplacian", self.laplacian),
            ("edge", self.edge),
            ("temporal", self.temporal),
            ("spring", self.spring),
            ("boundary", self.boundary),
            ("position", self.position),
            ("skinning", self.skinning),
            ("scale", self.scale),
            ("sh_magnitude", self.sh_magnitude),
            ("sh_smooth", self.sh_smooth),
            ("shading_temporal", self.shading_temporal),
            ("free_radius", self.free_radius),
        ];
        for (name, v) in all {
            if !(v.is_finite() && v >= 0.0) {
                return Err(TrainError::Invalid(format!(
                    "RegularWeights.{name}: expected a finite value >= 0, got {v}"
                )));
            }
        }
        if !(self.huber_delta.is_finite() && self.huber_delta > 0.0) {
            return Err(TrainError::Invalid(format!(
                "RegularWeights.huber_delta: expected a finite value > 0, got {}",
                self.huber_delta
            )));
        }
        Ok(())
    }
}

/// The residuals the regularisers see (rows: garment Gaussians, `N = graph.n`).
#[derive(Clone, Debug)]
pub struct RegularInputs {
    /// Canonical position residual at frame t, `[N, 3]`, metres.
    pub dx: Tensor<2>,
    /// The residual at t-1 (temporal term), `[N, 3]`.
    pub dx_prev: Option<Tensor<2>>,
    /// The residual at t-2 (temporal acceleration), `[N, 3]`.
    pub dx_prev2: Option<Tensor<2>>,
    /// Log-scale residual `[N, 3]`.
    pub d_log_scale: Option<Tensor<2>>,
    /// SH residual `[N, C]` (the DC colour `[N, 3]`, or all coefficients).
    pub d_sh: Option<Tensor<2>>,
    /// Shading gain at t, `[N, 1]`.
    pub gain: Option<Tensor<2>>,
    /// Shading gain at t-1, `[N, 1]`.
    pub gain_prev: Option<Tensor<2>>,
    /// Skinning-logit correction `[N, J]`.
    pub skin_delta: Option<Tensor<2>>,
}

impl RegularInputs {
    /// Only the position residual; every other input absent.
    pub fn from_dx(dx: Tensor<2>) -> Self {
        RegularInputs {
            dx,
            dx_prev: None,
            dx_prev2: None,
            d_log_scale: None,
            d_sh: None,
            gain: None,
            gain_prev: None,
            skin_delta: None,
        }
    }
}

/// Errors unless `boundary` (when given) covers the graph's `n` nodes.
pub(crate) fn check_boundary(boundary: Option<&BoundaryInfo>, n: usize) -> Result<()> {
    if let Some(b) = boundary {
        if b.len() != n || b.weight.len() != n {
            return Err(TrainError::Invalid(format!(
                "regularisers: boundary info for {} Gaussians, expected {n}",
                b.len()
            )));
        }
    }
    Ok(())
}

fn check_rows(what: &str, t: &Tensor<2>, n: usize, cols: Option<usize>) -> Result<()> {
    let [r, c] = t.dims();
    if r != n || cols.is_some_and(|k| k != c) {
        let want = match cols {
            Some(k) => format!("[{n}, {k}]"),
            None => format!("[{n}, _]"),
        };
        return Err(TrainError::Invalid(format!(
            "regularisers: {what} has shape [{r}, {c}], expected {want}"
        )));
    }
    Ok(())
}

/// Index tensors and rest geometry of the graph on the residuals' device.
struct GraphTensors {
    ei: Tensor<1, Int>,
    ej: Tensor<1, Int>,
    rest: Tensor<2>,
    rest_len: Tensor<2>,
    /// Padded neighbour table `[N * D]` (self-padded) and its weights `[N, D, 1]`.
    nbr: Tensor<1, Int>,
    nbr_w: Tensor<3>,
    d: usize,
}

fn graph_tensors(graph: &GarmentGraph, like: &Tensor<2>, eps: f32) -> GraphTensors {
    let device = like.device();
    let fopt = (&device, like.dtype());
    let e = graph.n_edges();
    let ei: Vec<i64> = graph.edges.iter().map(|e| e[0] as i64).collect();
    let ej: Vec<i64> = graph.edges.iter().map(|e| e[1] as i64).collect();
    let rest: Vec<f32> = graph.rest.iter().flatten().copied().collect();
    let rest_len: Vec<f32> = graph
        .rest_len
        .iter()
        .map(|&l| (l * l + eps * eps).sqrt())
        .collect();
    let n = graph.n;
    let d = graph.max_degree().max(1);
    let mut nbr = vec![0i64; n * d];
    let mut nbr_w = vec![0.0f32; n * d];
    for i in 0..n {
        let row = graph.neighbours_of(i);
        if row.is_empty() {
            // An isolated node is its own neighbourhood: its Laplacian is 0.
            nbr[i * d] = i as i64;
            nbr_w[i * d] = 1.0;
            for k in 1..d {
                nbr[i * d + k] = i as i64;
            }
            continue;
        }
        let w = 1.0 / row.len() as f32;
        for k in 0..d {
            if let Some(&j) = row.get(k) {
                nbr[i * d + k] = j as i64;
                nbr_w[i * d + k] = w;
            } else {
                nbr[i * d + k] = i as i64;
            }
        }
    }
    GraphTensors {
        ei: Tensor::<1, Int>::from_data(TensorData::new(ei, [e]), &device),
        ej: Tensor::<1, Int>::from_data(TensorData::new(ej, [e]), &device),
        rest: Tensor::<2>::from_data(TensorData::new(rest, [e, 3]), fopt),
        rest_len: Tensor::<2>::from_data(TensorData::new(rest_len, [e, 1]), fopt),
        nbr: Tensor::<1, Int>::from_data(TensorData::new(nbr, [n * d]), &device),
        nbr_w: Tensor::<3>::from_data(TensorData::new(nbr_w, [n, d, 1]), fopt),
        d,
    }
}

/// Per-element Huber: `0.5 min(|x|, delta)^2 + delta relu(|x| - delta)`.
fn huber<const D: usize>(x: Tensor<D>, delta: f32) -> Tensor<D> {
    let a = x.abs();
    a.clone().clamp_max(delta).square().mul_scalar(0.5)
        + relu(a.sub_scalar(delta)).mul_scalar(delta)
}

/// `sqrt(sum_c v_c^2 + eps^2)` per row, `[R, 1]`.
fn soft_norm(v: Tensor<2>, eps: f32) -> Tensor<2> {
    v.square().sum_dim(1).add_scalar(eps * eps).sqrt()
}

/// The regularisers of `inputs` on `graph` (and `boundary`, for the boundary term) with the
/// weights `w`: the weighted total `[1]` and each computed term's unweighted value `[1]`, in
/// the order of the table in the module docs. With no term computed the total is a zero `[1]`.
///
/// Errors with [`TrainError::Invalid`] when a tensor's rows differ from `graph.n`, a column
/// count is wrong (`dx`, `dx_prev`, `dx_prev2`, `d_log_scale` need 3 columns, the gains 1,
/// `d_sh` and `gain_prev` must match their partners), `boundary` has another length, or a
/// weight is negative or not finite.
pub fn regularisers(
    inputs: &RegularInputs,
    graph: &GarmentGraph,
    boundary: Option<&BoundaryInfo>,
    w: &RegularWeights,
) -> Result<(Tensor<1>, Vec<(&'static str, Tensor<1>)>)> {
    w.check()?;
    let n = graph.n;
    let dx = &inputs.dx;
    check_rows("dx", dx, n, Some(3))?;
    if let Some(t) = &inputs.dx_prev {
        check_rows("dx_prev", t, n, Some(3))?;
    }
    if let Some(t) = &inputs.dx_prev2 {
        check_rows("dx_prev2", t, n, Some(3))?;
    }
    if let Some(t) = &inputs.d_log_scale {
        check_rows("d_log_scale", t, n, Some(3))?;
    }
    if let Some(t) = &inputs.d_sh {
        check_rows("d_sh", t, n, None)?;
    }
    if let Some(t) = &inputs.gain {
        check_rows("gain", t, n, Some(1))?;
    }
    if let Some(t) = &inputs.gain_prev {
        check_rows("gain_prev", t, n, Some(1))?;
    }
    if let Some(t) = &inputs.skin_delta {
        check_rows("skin_delta", t, n, None)?;
    }
    check_boundary(boundary, n)?;

    let device = dx.device();
    let fopt = (&device, dx.dtype());
    let h = graph.spacing;
    let inv_h2 = 1.0 / (h * h);
    let eps = 1e-3 * h;
    let has_edges = graph.n_edges() > 0;
    let needs_graph = n > 0
        && (w.laplacian > 0.0
            || (has_edges && (w.edge > 0.0 || w.spring > 0.0 || w.sh_smooth > 0.0)));
    let gt = needs_graph.then(|| graph_tensors(graph, dx, eps));
    let mut terms: Vec<(&'static str, f32, Tensor<1>)> = Vec::new();

    if let Some(g) = &gt {
        if w.laplacian > 0.0 {
            let mean_nb = dx
                .clone()
                .select(0, g.nbr.clone())
                .reshape([n, g.d, 3])
                .mul(g.nbr_w.clone())
                .sum_dim(1)
                .reshape([n, 3]);
            let lap = dx.clone() - mean_nb;
            let v = lap.square().sum_dim(1).mean().mul_scalar(inv_h2);
            terms.push(("laplacian", w.laplacian, v));
        }
        if has_edges && (w.edge > 0.0 || w.spring > 0.0) {
            let diff = dx.clone().select(0, g.ei.clone()) - dx.clone().select(0, g.ej.clone());
            if w.edge > 0.0 {
                let len = soft_norm(g.rest.clone() + diff.clone(), eps);
                let v = (len - g.rest_len.clone())
                    .square()
                    .mean()
                    .mul_scalar(inv_h2);
                terms.push(("edge", w.edge, v));
            }
            if w.spring > 0.0 {
                let v = huber(diff.div_scalar(h), w.huber_delta).sum_dim(1).mean();
                terms.push(("spring", w.spring, v));
            }
        }
    }
    if w.temporal > 0.0 && n > 0 {
        if let Some(prev) = &inputs.dx_prev {
            let acc = match &inputs.dx_prev2 {
                Some(prev2) => dx.clone() - prev.clone().mul_scalar(2.0) + prev2.clone(),
                None => dx.clone() - prev.clone(),
            };
            let v = acc.square().sum_dim(1).mean().mul_scalar(inv_h2);
            terms.push(("temporal", w.temporal, v));
        }
    }
    if w.boundary > 0.0 && n > 0 {
        if let Some(b) = boundary {
            let nrm: Vec<f32> = b.normals.iter().flatten().copied().collect();
            let nrm = Tensor::<2>::from_data(TensorData::new(nrm, [n, 3]), fopt);
            let bw = Tensor::<2>::from_data(TensorData::new(b.weight.clone(), [n, 1]), fopt);
            let inward = relu(dx.clone().mul(nrm).sum_dim(1).neg().div_scalar(h));
            let v = inward.square().mul(bw).mean();
            terms.push(("boundary", w.boundary, v));
        }
    }
    if w.position > 0.0 && n > 0 {
        let excess = relu(soft_norm(dx.clone(), eps).sub_scalar(w.free_radius));
        let v = excess.square().mean().mul_scalar(inv_h2);
        terms.push(("position", w.position, v));
    }
    if w.skinning > 0.0 {
        if let Some(s) = inputs
            .skin_delta
            .as_ref()
            .filter(|s| s.dims()[1] > 0 && n > 0)
        {
            terms.push(("skinning", w.skinning, s.clone().square().mean()));
        }
    }
    if w.scale > 0.0 && n > 0 {
        if let Some(s) = &inputs.d_log_scale {
            terms.push(("scale", w.scale, s.clone().square().mean()));
        }
    }
    if let Some(sh) = inputs.d_sh.as_ref().filter(|s| s.dims()[1] > 0 && n > 0) {
        if w.sh_magnitude > 0.0 {
            terms.push(("sh_magnitude", w.sh_magnitude, sh.clone().square().mean()));
        }
        if w.sh_smooth > 0.0 && has_edges {
            if let Some(g) = &gt {
                let d = sh.clone().select(0, g.ei.clone()) - sh.clone().select(0, g.ej.clone());
                terms.push(("sh_smooth", w.sh_smooth, d.square().mean()));
            }
        }
    }
    if w.shading_temporal > 0.0 && n > 0 {
        if let (Some(g), Some(gp)) = (&inputs.gain, &inputs.gain_prev) {
            let v = (g.clone() - gp.clone()).square().mean();
            terms.push(("shading_temporal", w.shading_temporal, v));
        }
    }

    let mut total = Tensor::<1>::zeros([1], fopt);
    for (_, wt, v) in &terms {
        total = total + v.clone().mul_scalar(*wt);
    }
    Ok((total, terms.into_iter().map(|(k, _, v)| (k, v)).collect()))
}
