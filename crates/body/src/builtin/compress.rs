//! Compression of many shape deltas into a few basis vectors: an SVD computed
//! through the Gram matrix and a Jacobi eigen-solver (all in f64).

use rayon::prelude::*;

/// Eigen-decomposition of a symmetric row-major `n x n` matrix by cyclic
/// Jacobi rotations: eigenvalues (descending) and the matching eigenvectors as
/// the columns of a row-major `n x n` matrix.
pub fn symmetric_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    let scale: f64 = a
        .iter()
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    for _sweep in 0..60 {
        let off: f64 = (0..n)
            .flat_map(|p| ((p + 1)..n).map(move |q| (p, q)))
            .map(|(p, q)| a[p * n + q] * a[p * n + q])
            .sum();
        if off.sqrt() <= 1e-15 * scale {
            break;
        }
        for p in 0..n {
            for q in (p + 1)..n {
                let apq = a[p * n + q];
                if apq.abs() <= 1e-300 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[k * n + p], v[k * n + q]);
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| a[j * n + j].total_cmp(&a[i * n + i]));
    let vals = order.iter().map(|&i| a[i * n + i]).collect();
    let mut vecs = vec![0.0; n * n];
    for (newc, &oldc) in order.iter().enumerate() {
        for r in 0..n {
            vecs[r * n + newc] = v[r * n + oldc];
        }
    }
    (vals, vecs)
}

/// A low-rank factorisation `rows[t] ~= sum_k mixing[t][k] * basis[k]` with
/// orthonormal basis vectors.
#[derive(Debug, Clone)]
pub struct LowRank {
    /// `k` basis vectors of length `dim`, row-major.
    pub basis: Vec<f64>,
    /// Row-major `[num_rows, k]` mixing matrix.
    pub mixing: Vec<f64>,
    /// Number of basis vectors kept.
    pub k: usize,
    /// Singular values, descending (all of them).
    pub singular_values: Vec<f64>,
}

/// Truncated SVD of `rows` (each of length `dim`), keeping the singular values
/// above `rel_tol * sigma_max`, at most `max_k` of them.
pub fn low_rank(rows: &[Vec<f64>], rel_tol: f64, max_k: usize) -> LowRank {
    let t = rows.len();
    let dim = rows.first().map_or(0, Vec::len);
    let mut gram: Vec<f64> = (0..t * t)
        .into_par_iter()
        .map(|ij| {
            let (i, j) = (ij / t, ij % t);
            if i > j {
                return 0.0;
            }
            rows[i].iter().zip(&rows[j]).map(|(a, b)| a * b).sum()
        })
        .collect();
    for i in 0..t {
        for j in 0..i {
            gram[i * t + j] = gram[j * t + i];
        }
    }
    let (vals, vecs) = symmetric_eigen(&gram, t);
    let sig: Vec<f64> = vals.iter().map(|&l| l.max(0.0).sqrt()).collect();
    let smax = sig.first().copied().unwrap_or(0.0);
    let k = sig
        .iter()
        .take(max_k)
        .take_while(|&&s| s > rel_tol * smax && s > 0.0)
        .count();
    let basis: Vec<f64> = (0..k)
        .into_par_iter()
        .flat_map_iter(|c| {
            let mut b = vec![0.0; dim];
            for (r, row) in rows.iter().enumerate() {
                let u = vecs[r * t + c] / sig[c];
                for (x, y) in b.iter_mut().zip(row) {
                    *x += u * y;
                }
            }
            b
        })
        .collect();
    let mut mixing = vec![0.0; t * k];
    for r in 0..t {
        for c in 0..k {
            mixing[r * k + c] = vecs[r * t + c] * sig[c];
        }
    }
    LowRank {
        basis,
        mixing,
        k,
        singular_values: sig,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_reconstructs_a_symmetric_matrix() {
        let n = 5;
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] =
                    ((i * 7 + j * 7 + i * j) % 11) as f64 - 3.0 + if i == j { 4.0 } else { 0.0 };
            }
        }
        let (l, v) = symmetric_eigen(&a, n);
        for i in 0..n {
            for j in 0..n {
                let r: f64 = (0..n).map(|k| v[i * n + k] * l[k] * v[j * n + k]).sum();
                // f64 Jacobi on an O(10) matrix: residuals ~1e-14.
                assert!(
                    (r - a[i * n + j]).abs() < 1e-10,
                    "{i},{j}: {r} vs {}",
                    a[i * n + j]
                );
            }
        }
        assert!(l.windows(2).all(|w| w[0] >= w[1]));
    }

    #[test]
    fn low_rank_recovers_rank_two_rows() {
        let b1 = [1.0, 0.0, 2.0, 0.5];
        let b2 = [0.0, 1.0, -1.0, 0.3];
        let rows: Vec<Vec<f64>> = (0..6)
            .map(|r| {
                (0..4)
                    .map(|i| (r as f64) * b1[i] - 0.5 * (r as f64 - 2.0) * b2[i])
                    .collect()
            })
            .collect();
        // the Gram route resolves singular values down to ~1e-8 of the largest.
        let lr = low_rank(&rows, 1e-6, 10);
        assert_eq!(lr.k, 2);
        for (r, row) in rows.iter().enumerate() {
            for (i, &want) in row.iter().enumerate() {
                let x: f64 = (0..lr.k)
                    .map(|c| lr.mixing[r * lr.k + c] * lr.basis[c * 4 + i])
                    .sum();
                // rank-2 data exactly representable: f64 round-off only.
                assert!((x - want).abs() < 1e-9);
            }
        }
    }
}
