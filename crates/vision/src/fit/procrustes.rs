//! Similarity Procrustes alignment (Horn's quaternion method) and the mean
//! joint error after it, for scoring fits against known poses.

/// Eigen-decomposition of a symmetric 4x4 matrix by Jacobi rotations: (values, vectors as columns).
fn jacobi4(mut a: [[f64; 4]; 4]) -> ([f64; 4], [[f64; 4]; 4]) {
    let mut v = [[0.0; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _ in 0..64 {
        let mut off = 0.0;
        for i in 0..4 {
            for j in i + 1..4 {
                off += a[i][j] * a[i][j];
            }
        }
        if off < 1e-24 {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2], a[3][3]], v)
}

/// The similarity (scale, row-major rotation, translation) that best maps `src` onto `dst` in least squares.
pub fn similarity(src: &[[f64; 3]], dst: &[[f64; 3]]) -> (f64, [f64; 9], [f64; 3]) {
    let n = src.len().min(dst.len()).max(1) as f64;
    let mean = |p: &[[f64; 3]]| {
        let mut m = [0.0; 3];
        for q in p {
            for k in 0..3 {
                m[k] += q[k] / n;
            }
        }
        m
    };
    let (ms, md) = (mean(src), mean(dst));
    let mut s = [[0.0; 3]; 3];
    let mut var_s = 0.0;
    for (a, b) in src.iter().zip(dst) {
        let x = [a[0] - ms[0], a[1] - ms[1], a[2] - ms[2]];
        let y = [b[0] - md[0], b[1] - md[1], b[2] - md[2]];
        var_s += x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += x[i] * y[j];
            }
        }
    }
    let (sxx, sxy, sxz) = (s[0][0], s[0][1], s[0][2]);
    let (syx, syy, syz) = (s[1][0], s[1][1], s[1][2]);
    let (szx, szy, szz) = (s[2][0], s[2][1], s[2][2]);
    let nm = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let (vals, vecs) = jacobi4(nm);
    let best = (0..4)
        .max_by(|&a, &b| vals[a].total_cmp(&vals[b]))
        .unwrap_or(0);
    let (w, x, y, z) = (vecs[0][best], vecs[1][best], vecs[2][best], vecs[3][best]);
    let r = [
        w * w + x * x - y * y - z * z,
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        w * w - x * x + y * y - z * z,
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        w * w - x * x - y * y + z * z,
    ];
    let scale = if var_s > 0.0 { vals[best] / var_s } else { 1.0 };
    let rm = [
        r[0] * ms[0] + r[1] * ms[1] + r[2] * ms[2],
        r[3] * ms[0] + r[4] * ms[1] + r[5] * ms[2],
        r[6] * ms[0] + r[7] * ms[1] + r[8] * ms[2],
    ];
    let t = [0, 1, 2].map(|k| md[k] - scale * rm[k]);
    (scale, r, t)
}

/// Mean distance between `pred` and `truth` after aligning `pred` to `truth` with a similarity.
pub fn pa_mean_error(pred: &[[f64; 3]], truth: &[[f64; 3]]) -> f64 {
    let (s, r, t) = similarity(pred, truth);
    let n = pred.len().min(truth.len()).max(1) as f64;
    pred.iter()
        .zip(truth)
        .map(|(p, q)| {
            let a = [
                s * (r[0] * p[0] + r[1] * p[1] + r[2] * p[2]) + t[0],
                s * (r[3] * p[0] + r[4] * p[1] + r[5] * p[2]) + t[1],
                s * (r[6] * p[0] + r[7] * p[1] + r[8] * p[2]) + t[2],
            ];
            ((a[0] - q[0]).powi(2) + (a[1] - q[1]).powi(2) + (a[2] - q[2]).powi(2)).sqrt()
        })
        .sum::<f64>()
        / n
}
