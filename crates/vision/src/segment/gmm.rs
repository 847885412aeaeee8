//! Gaussian mixtures with full covariances in 3-D (Lab colour), fitted by EM. Deterministic.

/// Variance floor added to every covariance diagonal (Lab units squared).
const VAR_FLOOR: f32 = 4.0;

/// One 3-D Gaussian component.
#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    /// Mixture weight.
    pub weight: f32,
    /// Mean.
    pub mean: [f32; 3],
    /// Inverse covariance (symmetric, row-major).
    pub inv_cov: [[f32; 3]; 3],
    /// log(weight) - 0.5 log det(cov) - 1.5 log(2 pi).
    pub log_norm: f32,
}

/// A Gaussian mixture in 3-D.
#[derive(Clone, Debug, PartialEq)]
pub struct Gmm {
    /// The components (at least one).
    pub components: Vec<Component>,
}

impl Gmm {
    /// Fits `k` components to `samples` with `iters` EM iterations; `None` when there are no
    /// samples. Initialisation splits the samples by lightness quantiles, so it is deterministic.
    pub fn fit(samples: &[[f32; 3]], k: usize, iters: usize) -> Option<Gmm> {
        if samples.is_empty() {
            return None;
        }
        let k = k.clamp(1, samples.len().max(1));
        let mut order: Vec<usize> = (0..samples.len()).collect();
        order.sort_by(|&a, &b| samples[a][0].total_cmp(&samples[b][0]));
        let mut resp = vec![0.0f32; samples.len() * k];
        for (rank, &i) in order.iter().enumerate() {
            let c = (rank * k / samples.len()).min(k - 1);
            resp[i * k + c] = 1.0;
        }
        let mut gmm = m_step(samples, &resp, k);
        for _ in 0..iters {
            e_step(&gmm, samples, &mut resp);
            gmm = m_step(samples, &resp, k);
        }
        Some(gmm)
    }

    /// Log density at `x` (log-sum-exp over the components).
    pub fn log_density(&self, x: [f32; 3]) -> f32 {
        let mut best = f32::NEG_INFINITY;
        let mut terms = [0.0f32; 8];
        let n = self.components.len().min(8);
        for (t, c) in terms.iter_mut().zip(&self.components) {
            *t = c.log_norm - 0.5 * mahalanobis2(c, x);
            best = best.max(*t);
        }
        if !best.is_finite() {
            return best;
        }
        best + terms[..n]
            .iter()
            .map(|t| (t - best).exp())
            .sum::<f32>()
            .ln()
    }

    /// Mean of the heaviest component.
    pub fn dominant_mean(&self) -> [f32; 3] {
        self.components
            .iter()
            .max_by(|a, b| a.weight.total_cmp(&b.weight))
            .map_or([0.0; 3], |c| c.mean)
    }
}

/// Squared Mahalanobis distance of `x` from a component.
fn mahalanobis2(c: &Component, x: [f32; 3]) -> f32 {
    let d = [x[0] - c.mean[0], x[1] - c.mean[1], x[2] - c.mean[2]];
    let m = &c.inv_cov;
    let mut s = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            s += d[i] * m[i][j] * d[j];
        }
    }
    s
}

fn e_step(gmm: &Gmm, samples: &[[f32; 3]], resp: &mut [f32]) {
    let k = gmm.components.len();
    for (x, r) in samples.iter().zip(resp.chunks_exact_mut(k)) {
        let mut best = f32::NEG_INFINITY;
        for (rj, c) in r.iter_mut().zip(&gmm.components) {
            *rj = c.log_norm - 0.5 * mahalanobis2(c, *x);
            best = best.max(*rj);
        }
        let mut sum = 0.0;
        for rj in r.iter_mut() {
            *rj = (*rj - best).exp();
            sum += *rj;
        }
        for rj in r.iter_mut() {
            *rj /= sum.max(1e-30);
        }
    }
}

fn m_step(samples: &[[f32; 3]], resp: &[f32], k: usize) -> Gmm {
    let n = samples.len() as f32;
    let mut components = Vec::with_capacity(k);
    for c in 0..k {
        let mut w = 0.0f64;
        let mut mean = [0.0f64; 3];
        for (x, r) in samples.iter().zip(resp.chunks_exact(k)) {
            let rc = r[c] as f64;
            w += rc;
            for d in 0..3 {
                mean[d] += rc * x[d] as f64;
            }
        }
        if w < 1e-6 {
            continue;
        }
        for m in &mut mean {
            *m /= w;
        }
        let mut cov = [[0.0f64; 3]; 3];
        for (x, r) in samples.iter().zip(resp.chunks_exact(k)) {
            let rc = r[c] as f64;
            let d = [
                x[0] as f64 - mean[0],
                x[1] as f64 - mean[1],
                x[2] as f64 - mean[2],
            ];
            for i in 0..3 {
                for j in 0..3 {
                    cov[i][j] += rc * d[i] * d[j];
                }
            }
        }
        let mut covf = [[0.0f32; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                covf[i][j] = (cov[i][j] / w) as f32;
            }
            covf[i][i] += VAR_FLOOR;
        }
        let (inv, det) = invert3(covf);
        let weight = (w as f32 / n).max(1e-6);
        components.push(Component {
            weight,
            mean: [mean[0] as f32, mean[1] as f32, mean[2] as f32],
            inv_cov: inv,
            log_norm: weight.ln() - 0.5 * det.max(1e-12).ln() - 1.5 * (std::f32::consts::TAU).ln(),
        });
    }
    if components.is_empty() {
        components.push(Component {
            weight: 1.0,
            mean: samples[0],
            inv_cov: [
                [1.0 / VAR_FLOOR, 0.0, 0.0],
                [0.0, 1.0 / VAR_FLOOR, 0.0],
                [0.0, 0.0, 1.0 / VAR_FLOOR],
            ],
            log_norm: -1.5 * (std::f32::consts::TAU * VAR_FLOOR).ln(),
        });
    }
    Gmm { components }
}

/// Inverse and determinant of a symmetric positive definite 3x3 matrix.
fn invert3(m: [[f32; 3]; 3]) -> ([[f32; 3]; 3], f32) {
    let m = m.map(|r| r.map(|v| v as f64));
    let c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    let c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    let c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    let det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    let det = if det.abs() < 1e-12 { 1e-12 } else { det };
    let inv = [
        [
            c00 / det,
            (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det,
            (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det,
        ],
        [
            c01 / det,
            (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det,
            (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det,
        ],
        [
            c02 / det,
            (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det,
            (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det,
        ],
    ];
    (inv.map(|r| r.map(|v| v as f32)), det as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_clusters_are_separated() {
        let mut s = Vec::new();
        for i in 0..200 {
            let t = (i % 7) as f32 - 3.0;
            s.push([20.0 + t, 5.0, -5.0 + t * 0.5]);
            s.push([80.0 - t, -10.0 + t, 30.0]);
        }
        let g = Gmm::fit(&s, 2, 10).expect("samples");
        assert!(g.log_density([20.0, 5.0, -5.0]) > g.log_density([50.0, 0.0, 10.0]) + 5.0);
        assert!(g.log_density([80.0, -10.0, 30.0]) > g.log_density([50.0, 0.0, 10.0]) + 5.0);
        assert!(Gmm::fit(&[], 3, 5).is_none());
    }
}
