//! A small dense Levenberg-Marquardt solver with forward-difference Jacobians.

/// Result of [`levenberg_marquardt`].
#[derive(Debug, Clone)]
pub struct LmReport {
    /// Final parameters.
    pub params: Vec<f64>,
    /// Final cost (half the sum of squared residuals).
    pub cost: f64,
    /// Iterations run.
    pub iterations: usize,
}

fn cost_of(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|x| x * x).sum::<f64>()
}

/// Solves `a x = b` for a symmetric positive definite `a` (n x n, row-major) by Cholesky; `None` if not SPD.
pub fn cholesky_solve(a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                if !(s > 0.0) {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * y[k];
        }
        y[i] = s / l[i * n + i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= l[k * n + i] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
    Some(x)
}

/// Minimises `0.5 |r(p)|^2` from `p0`, at most `max_iter` iterations; `residuals` writes into its output vector.
pub fn levenberg_marquardt(
    p0: &[f64],
    max_iter: usize,
    mut residuals: impl FnMut(&[f64], &mut Vec<f64>),
) -> LmReport {
    let n = p0.len();
    let mut p = p0.to_vec();
    let mut r = Vec::new();
    residuals(&p, &mut r);
    let mut cost = cost_of(&r);
    let m = r.len();
    let mut lambda = 1e-3;
    let mut jac = vec![0.0; m * n];
    let mut rp = Vec::with_capacity(m);
    let mut iterations = 0;
    for _ in 0..max_iter {
        iterations += 1;
        // Forward-difference Jacobian, column by column.
        for c in 0..n {
            let h = 1e-6 * (1.0 + p[c].abs());
            let keep = p[c];
            p[c] = keep + h;
            residuals(&p, &mut rp);
            p[c] = keep;
            for i in 0..m {
                jac[i * n + c] = (rp[i] - r[i]) / h;
            }
        }
        let mut jtj = vec![0.0; n * n];
        let mut jtr = vec![0.0; n];
        for i in 0..m {
            let row = &jac[i * n..(i + 1) * n];
            if row.iter().all(|&x| x == 0.0) {
                continue;
            }
            for a in 0..n {
                if row[a] == 0.0 {
                    continue;
                }
                jtr[a] += row[a] * r[i];
                for b in 0..=a {
                    jtj[a * n + b] += row[a] * row[b];
                }
            }
        }
        for a in 0..n {
            for b in 0..a {
                jtj[b * n + a] = jtj[a * n + b];
            }
        }
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj.clone();
            for d in 0..n {
                a[d * n + d] += lambda * (jtj[d * n + d] + 1e-6);
            }
            let neg: Vec<f64> = jtr.iter().map(|x| -x).collect();
            if let Some(step) = cholesky_solve(&a, &neg, n) {
                let cand: Vec<f64> = p.iter().zip(&step).map(|(x, s)| x + s).collect();
                residuals(&cand, &mut rp);
                let c = cost_of(&rp);
                if c.is_finite() && c < cost {
                    let rel = (cost - c) / cost.max(1e-12);
                    p = cand;
                    std::mem::swap(&mut r, &mut rp);
                    cost = c;
                    lambda = (lambda * 0.3).max(1e-9);
                    improved = true;
                    if rel < 1e-7 {
                        return LmReport {
                            params: p,
                            cost,
                            iterations,
                        };
                    }
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    LmReport {
        params: p,
        cost,
        iterations,
    }
}
