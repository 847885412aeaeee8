//! Loader for users' own SMPL-X model files (`SMPLX_NEUTRAL.npz` and friends).
//!
//! Keys read: `v_template` [V,3], `f` [F,3], `J_regressor` [55,V], `weights`
//! [V,55], `shapedirs` [V,3,S+E] (shape columns then expression columns, as the
//! smplx package splits them: 300 + up to 100 when there are at least 400
//! columns, else 10 + 10), `posedirs` [V,3,486], `kintree_table` [2,55]. Float32
//! and float64 arrays are both accepted; everything is stored as f32.

use crate::error::BodyError;
use crate::joints::{JOINT_PARENTS, NUM_JOINTS};
use crate::model::{BlendShapes, BodyModel, JointRegressor, ShapeKind, SkinWeights};
use crate::npz::Npz;
use std::path::Path;

/// Splits `shapedirs` columns into (shape, expression) the way the smplx package does.
pub fn shape_expression_split(columns: usize) -> (usize, usize) {
    if columns >= 400 {
        (300, (columns - 300).min(100))
    } else if columns >= 20 {
        (10, (columns - 10).min(10))
    } else {
        (columns.min(10), columns.saturating_sub(10))
    }
}

/// `[V, 3, K]` (vertex, coordinate, column) to coefficient-major blend shapes.
fn to_blend_shapes(data: &[f64], v: usize, k: usize, keep: usize) -> BlendShapes {
    let mut deltas = vec![0.0f32; keep * v * 3];
    for vi in 0..v {
        for c in 0..3 {
            let row = &data[(vi * 3 + c) * k..(vi * 3 + c + 1) * k];
            for (col, &x) in row.iter().take(keep).enumerate() {
                deltas[col * v * 3 + vi * 3 + c] = x as f32;
            }
        }
    }
    BlendShapes {
        count: keep,
        num_vertices: v,
        deltas,
    }
}

/// How far a vertex's skinning weights may sum from 1: SMPL-X stores them normalised in
/// float64, and a file rounded to float32 or to 6 printed digits still sums within 1e-5.
const WEIGHT_SUM_TOLERANCE: f64 = 1e-3;

/// Refuses skinning weights that are negative or whose rows do not sum to 1 (all-zero rows put
/// their vertex at the origin in every pose), with the count and the first vertex.
fn check_weight_rows(dense: &[f64]) -> Result<(), String> {
    let mut bad = 0usize;
    let mut first: Option<(usize, f64)> = None;
    for (v, row) in dense.chunks_exact(NUM_JOINTS).enumerate() {
        let sum: f64 = row.iter().sum();
        if (sum - 1.0).abs() > WEIGHT_SUM_TOLERANCE || row.iter().any(|&w| w < 0.0) {
            bad += 1;
            first.get_or_insert((v, sum));
        }
    }
    match first {
        None => Ok(()),
        Some((v, sum)) => Err(format!(
            "key 'weights': {bad} of {} vertices have skinning weights that are negative or do not \
             sum to 1 (the first is vertex {v}, sum {sum})",
            dense.len() / NUM_JOINTS
        )),
    }
}

/// Loads an SMPL-X `.npz` model file.
pub fn load_smplx(path: &Path) -> Result<BodyModel, BodyError> {
    let mut npz = Npz::open(path)?;
    let fmt = |m: String| BodyError::format(path, m);
    let vt = npz.require("v_template", &[None, Some(3)])?;
    let v = vt.shape[0] as usize;
    if v == 0 {
        return Err(fmt("key 'v_template': the model has no vertices".into()));
    }
    let vu = Some(v as u64);
    let j = Some(NUM_JOINTS as u64);
    let f = npz.require("f", &[None, Some(3)])?;
    let reg = npz.require("J_regressor", &[j, vu])?;
    let w = npz.require("weights", &[vu, j])?;
    let sd = npz.require("shapedirs", &[vu, Some(3), None])?;
    let pd = npz.require(
        "posedirs",
        &[vu, Some(3), Some(((NUM_JOINTS - 1) * 9) as u64)],
    )?;
    let kt = npz.require("kintree_table", &[Some(2), j])?;

    let parents: Vec<i32> = kt.data[..NUM_JOINTS]
        .iter()
        .map(|&p| {
            if p >= NUM_JOINTS as f64 || p < 0.0 {
                -1
            } else {
                p as i32
            }
        })
        .collect();
    if parents.as_slice() != JOINT_PARENTS.as_slice() {
        return Err(fmt(format!(
            "key 'kintree_table': parents {:?} are not the SMPL-X 55-joint tree",
            parents
        )));
    }
    let mut faces = Vec::with_capacity(f.shape[0] as usize);
    for tri in f.data.chunks_exact(3) {
        if tri
            .iter()
            .any(|&i| i < 0.0 || i >= v as f64 || i.fract() != 0.0)
        {
            return Err(fmt(format!(
                "key 'f': face {:?} indexes outside the {v} vertices",
                tri
            )));
        }
        faces.push([tri[0] as u32, tri[1] as u32, tri[2] as u32]);
    }
    check_weight_rows(&w.data).map_err(fmt)?;
    let weights32: Vec<f32> = w.data.iter().map(|&x| x as f32).collect();
    let skin = SkinWeights::from_dense(&weights32, NUM_JOINTS, 0.0);
    let columns = sd.shape[2] as usize;
    let (num_betas, num_expression) = shape_expression_split(columns);
    let shape_dirs = to_blend_shapes(&sd.data, v, columns, num_betas + num_expression);
    let pose_dirs = to_blend_shapes(&pd.data, v, (NUM_JOINTS - 1) * 9, (NUM_JOINTS - 1) * 9);
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let model = BodyModel {
        id: format!("smplx:{stem}:{v}"),
        template: vt
            .data
            .chunks_exact(3)
            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
            .collect(),
        faces,
        parts: Vec::new(),
        parents,
        regressor: JointRegressor::from_dense(&reg.data, v),
        skin,
        shape_dirs,
        shape_kind: ShapeKind::Linear {
            num_betas,
            num_expression,
        },
        pose_dirs: Some(pose_dirs),
    };
    model.validate().map_err(|e| fmt(e.to_string()))?;
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_matches_smplx_package() {
        assert_eq!(shape_expression_split(400), (300, 100));
        assert_eq!(shape_expression_split(20), (10, 10));
        assert_eq!(shape_expression_split(10), (10, 0));
    }
}
