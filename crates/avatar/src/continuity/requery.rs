//! Skinning re-query (Eq. 9): each garment Gaussian's weights from the diffused skinning field
//! at 13 samples over its anisotropic extent (centre, +/-1 and +/-2 sigma along each local
//! axis), normalised, kept sparse.

use body::skinning_field::SkinningField;
use body::SkinWeights;
use glam::{Mat3, Quat};
use rayon::prelude::*;

use crate::error::{AvatarError, Result};

/// Weights below this are dropped (the rest renormalised).
pub const MIN_WEIGHT: f32 = 1e-3;
/// At most this many joints per Gaussian.
pub const MAX_INFLUENCES: usize = 8;

/// Re-queried weights of Gaussians at `means` with rotations `quats` (wxyz) and `log_scales`.
pub fn requery_weights(
    field: &SkinningField,
    means: &[[f32; 3]],
    quats: &[[f32; 4]],
    log_scales: &[[f32; 3]],
) -> Result<SkinWeights> {
    if quats.len() != means.len() || log_scales.len() != means.len() {
        return Err(AvatarError::Invalid(
            "skin re-query: means, quats and scales differ in length".into(),
        ));
    }
    let nj = field.num_joints;
    let rows: Vec<Vec<(u16, f32)>> = (0..means.len())
        .into_par_iter()
        .with_min_len(256)
        .map_init(
            || vec![0.0f32; nj],
            |dense, i| {
                let q = quats[i];
                let r = Mat3::from_quat(Quat::from_xyzw(q[1], q[2], q[3], q[0]).normalize());
                let axes = r.transpose().to_cols_array(); // row-major r
                let s = log_scales[i].map(f32::exp);
                field.query_gaussian(means[i], &axes, s, dense);
                sparse_row(dense)
            },
        )
        .collect();
    let mut out = SkinWeights {
        offsets: Vec::with_capacity(means.len() + 1),
        joints: Vec::new(),
        weights: Vec::new(),
    };
    out.offsets.push(0);
    for r in rows {
        for (j, w) in r {
            out.joints.push(j);
            out.weights.push(w);
        }
        out.offsets.push(out.joints.len() as u32);
    }
    Ok(out)
}

/// The largest `MAX_INFLUENCES` entries above `MIN_WEIGHT`, renormalised to sum 1.
pub fn sparse_row(dense: &[f32]) -> Vec<(u16, f32)> {
    let mut v: Vec<(u16, f32)> = dense
        .iter()
        .enumerate()
        .filter(|(_, &w)| w > MIN_WEIGHT)
        .map(|(j, &w)| (j as u16, w))
        .collect();
    if v.is_empty() {
        // Keep the largest one.
        let (j, _) =
            dense.iter().enumerate().fold(
                (0, f32::NEG_INFINITY),
                |b, (j, &w)| if w > b.1 { (j, w) } else { b },
            );
        return vec![(j as u16, 1.0)];
    }
    v.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    v.truncate(MAX_INFLUENCES);
    v.sort_by_key(|e| e.0);
    let s: f32 = v.iter().map(|e| e.1).sum();
    v.iter_mut().for_each(|e| e.1 /= s);
    v
}

/// Per Gaussian, `(1 - b) surface + b field` (rows renormalised and kept sparse): the surface
/// weights where `b = 0`, the re-queried field weights where `b = 1`.
pub fn blend_weights(
    surface: &SkinWeights,
    field: &SkinWeights,
    b: &[f32],
    num_joints: usize,
) -> Result<SkinWeights> {
    let n = b.len();
    if surface.num_points() != n || field.num_points() != n {
        return Err(AvatarError::Invalid(
            "skin blend: weights and blend factors differ in length".into(),
        ));
    }
    let mut out = SkinWeights {
        offsets: vec![0],
        joints: Vec::new(),
        weights: Vec::new(),
    };
    let mut dense = vec![0.0f32; num_joints];
    for (i, &t) in b.iter().enumerate() {
        let t = t.clamp(0.0, 1.0);
        if t == 0.0 {
            // Exactly the surface row (no re-sparsification).
            let r = surface.offsets[i] as usize..surface.offsets[i + 1] as usize;
            out.joints.extend_from_slice(&surface.joints[r.clone()]);
            out.weights.extend_from_slice(&surface.weights[r]);
            out.offsets.push(out.joints.len() as u32);
            continue;
        }
        dense.iter_mut().for_each(|x| *x = 0.0);
        for (s, f) in [(surface, 1.0 - t), (field, t)] {
            for e in s.offsets[i] as usize..s.offsets[i + 1] as usize {
                dense[s.joints[e] as usize] += f * s.weights[e];
            }
        }
        for (j, w) in sparse_row(&dense) {
            out.joints.push(j);
            out.weights.push(w);
        }
        out.offsets.push(out.joints.len() as u32);
    }
    Ok(out)
}
