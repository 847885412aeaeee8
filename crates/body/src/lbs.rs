//! Linear blend skinning of meshes and arbitrary point sets (the avatar's
//! Gaussians) given per-joint skinning transforms.

use crate::error::BodyError;
use crate::kinematics::Rigid;
use crate::model::SkinWeights;
use rayon::prelude::*;

/// Points per rayon task: large enough that scheduling is negligible.
const CHUNK: usize = 2048;

/// Packs transforms as 12 floats (row-major 3x4) for the inner loop.
fn pack(transforms: &[Rigid]) -> Vec<[f32; 12]> {
    transforms
        .iter()
        .map(|t| {
            let r = &t.rot;
            [
                r[0], r[1], r[2], t.trans[0], r[3], r[4], r[5], t.trans[1], r[6], r[7], r[8],
                t.trans[2],
            ]
        })
        .collect()
}

fn check(
    transforms: &[Rigid],
    points: usize,
    weights: &SkinWeights,
    out: usize,
) -> Result<(), BodyError> {
    if weights.num_points() != points || out != points {
        return Err(BodyError::Invalid(format!(
            "LBS: {points} points, {} weight rows, {out} outputs",
            weights.num_points()
        )));
    }
    if weights
        .joints
        .iter()
        .any(|&j| j as usize >= transforms.len())
    {
        return Err(BodyError::Invalid(format!(
            "LBS: a weight refers to a joint beyond the {} transforms",
            transforms.len()
        )));
    }
    Ok(())
}

#[inline]
fn blend(packed: &[[f32; 12]], weights: &SkinWeights, v: usize) -> [f32; 12] {
    let mut m = [0.0f32; 12];
    let (a, b) = (weights.offsets[v] as usize, weights.offsets[v + 1] as usize);
    for k in a..b {
        let w = weights.weights[k];
        let t = &packed[weights.joints[k] as usize];
        for i in 0..12 {
            m[i] += w * t[i];
        }
    }
    m
}

#[inline]
fn apply(m: &[f32; 12], p: [f32; 3]) -> [f32; 3] {
    [
        m[0] * p[0] + m[1] * p[1] + m[2] * p[2] + m[3],
        m[4] * p[0] + m[5] * p[1] + m[6] * p[2] + m[7],
        m[8] * p[0] + m[9] * p[1] + m[10] * p[2] + m[11],
    ]
}

/// Skins `points` with per-point `weights`: `out[v] = (sum_j w_vj A_j) points[v]`.
pub fn skin_points(
    transforms: &[Rigid],
    points: &[[f32; 3]],
    weights: &SkinWeights,
    out: &mut [[f32; 3]],
) -> Result<(), BodyError> {
    check(transforms, points.len(), weights, out.len())?;
    let packed = pack(transforms);
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            let base = c * CHUNK;
            for (i, o) in chunk.iter_mut().enumerate() {
                let v = base + i;
                *o = apply(&blend(&packed, weights, v), points[v]);
            }
        });
    Ok(())
}

/// Like [`skin_points`], also writing each point's blended 3x3 linear part
/// (row-major; not orthonormal in general) for transforming Gaussian frames.
pub fn skin_points_and_frames(
    transforms: &[Rigid],
    points: &[[f32; 3]],
    weights: &SkinWeights,
    out: &mut [[f32; 3]],
    out_frames: &mut [[f32; 9]],
) -> Result<(), BodyError> {
    check(transforms, points.len(), weights, out.len())?;
    if out_frames.len() != points.len() {
        return Err(BodyError::Invalid(
            "LBS: frame output has the wrong length".into(),
        ));
    }
    let packed = pack(transforms);
    out.par_chunks_mut(CHUNK)
        .zip(out_frames.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (chunk, frames))| {
            let base = c * CHUNK;
            for (i, (o, f)) in chunk.iter_mut().zip(frames.iter_mut()).enumerate() {
                let v = base + i;
                let m = blend(&packed, weights, v);
                *o = apply(&m, points[v]);
                *f = [m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]];
            }
        });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blends_two_translations() {
        let t = |x: f32| Rigid {
            rot: Rigid::IDENTITY.rot,
            trans: [x, 0.0, 0.0],
        };
        let transforms = vec![t(0.0), t(1.0)];
        let w = SkinWeights::from_dense(&[1.0, 0.0, 0.25, 0.75], 2, 0.0);
        let pts = [[0.0; 3], [0.0, 1.0, 0.0]];
        let mut out = [[0.0; 3]; 2];
        skin_points(&transforms, &pts, &w, &mut out).unwrap();
        assert_eq!(out[0], [0.0, 0.0, 0.0]);
        assert_eq!(out[1], [0.75, 1.0, 0.0]);
    }

    #[test]
    fn rejects_mismatched_lengths() {
        let w = SkinWeights::from_dense(&[1.0], 1, 0.0);
        let mut out = [[0.0; 3]; 2];
        assert!(skin_points(&[Rigid::IDENTITY], &[[0.0; 3]; 2], &w, &mut out).is_err());
    }
}
