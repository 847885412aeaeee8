//! The whole MakeHuman -> built-in body conversion: read the raw assets, fold
//! the rig onto the SMPL-X joints, re-pose A -> T, symmetrise, compress the
//! macro targets, and assemble a [`BodyModel`].

use super::compress::low_rank;
use super::joint_map::{finger_tip_cube, fold_bones, mapping_table, position_cubes};
use super::macros::MacroBlend;
use super::obj::{read_obj, Obj};
use super::repose::{skin_vertices, tpose_rotations, transforms};
use super::rig::{read_mirror, read_rig, read_weights};
use super::targets::{check_macro_json, macro_target_sources, read_target};
use super::BUILTIN_ID;
use crate::error::BodyError;
use crate::joints::{mirror_joint, JOINT_PARENTS, NUM_JOINTS};
use crate::model::{
    BlendShapes, BodyModel, JointRegressor, MacroSliders, MeshPart, ShapeKind, SkinWeights,
};
use glam::{DMat3, DVec3};
use half::f16;
use rayon::prelude::*;
use std::path::Path;

/// OBJ units (decimetres) to metres.
pub const UNIT: f64 = 0.1;

/// Singular values below this fraction of the largest are dropped.
pub const REL_TOL: f64 = 1e-6;

/// How many pseudo-random slider settings the compression error is measured at.
pub const NUM_ERROR_SLIDERS: usize = 64;

/// Deterministic pseudo-random slider settings in `[0, 1]^6` (a fixed LCG).
pub fn error_sliders() -> Vec<MacroSliders> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 40) as f32) / (1u64 << 24) as f32
    };
    (0..NUM_ERROR_SLIDERS)
        .map(|_| MacroSliders {
            gender: next(),
            age: next(),
            muscle: next(),
            weight: next(),
            height: next(),
            proportions: next(),
        })
        .collect()
}

/// Names of the garment-template meshes kept as [`BodyModel::parts`].
pub const PARTS: [&str; 2] = ["helper-skirt", "helper-tights"];

/// What the conversion did, for the converter's printout.
#[derive(Debug, Clone)]
pub struct ConversionReport {
    /// SMPL-X joint <- MakeHuman bones [position cubes], one line per joint.
    pub mapping_table: String,
    /// Macro targets kept (non-zero).
    pub num_targets: usize,
    /// Basis vectors kept.
    pub num_components: usize,
    /// All singular values of the T-posed target deltas.
    pub singular_values: Vec<f64>,
    /// Largest per-vertex error over all targets' deltas after compression (metres).
    pub max_target_error: f64,
    /// Largest per-vertex error of the compressed shape over
    /// [`NUM_ERROR_SLIDERS`] pseudo-random slider settings (metres).
    pub max_slider_error: f64,
    /// Stature of the neutral shape (metres, top of head to sole).
    pub neutral_height: f64,
    /// Rotation angle (degrees) of each joint's A -> T re-pose world rotation.
    pub rotation_degrees: Vec<f64>,
}

/// Converts the MakeHuman assets in `dir` (the layout of `shared/makehuman/`).
pub fn convert_makehuman(dir: &Path) -> Result<BodyModel, BodyError> {
    convert_makehuman_with_report(dir).map(|r| r.0)
}

fn regress(reg: &JointRegressor, v: &[DVec3]) -> Vec<DVec3> {
    (0..reg.num_joints())
        .map(|j| {
            let (a, b) = (reg.offsets[j] as usize, reg.offsets[j + 1] as usize);
            (a..b)
                .map(|k| reg.weights[k] as f64 * v[reg.vertices[k] as usize])
                .sum()
        })
        .collect()
}

/// Makes points exactly mirror-symmetric: `p[m(v)] = S p[v]`, `S = diag(-1,1,1)`.
fn symmetrize(p: &mut [DVec3], mirror: &[u32]) {
    let s = DVec3::new(-1.0, 1.0, 1.0);
    for v in 0..p.len() {
        let m = mirror[v] as usize;
        if v <= m {
            let a = 0.5 * (p[v] + s * p[m]);
            p[v] = a;
            p[m] = s * a;
        }
    }
}

fn cube_mean(obj: &Obj, pos: &[DVec3], cube: &str, path: &Path) -> Result<DVec3, BodyError> {
    let vs = obj
        .group_vertices(cube)
        .filter(|v| !v.is_empty())
        .ok_or_else(|| BodyError::format(path, format!("missing joint cube group `{cube}`")))?;
    Ok(vs.iter().map(|&v| pos[v as usize]).sum::<DVec3>() / vs.len() as f64)
}

fn triangulate(faces: &[Vec<u32>], new_of: &[u32]) -> Vec<[u32; 3]> {
    let mut out = Vec::with_capacity(faces.len() * 2);
    for f in faces {
        for i in 1..f.len() - 1 {
            out.push([
                new_of[f[0] as usize],
                new_of[f[i] as usize],
                new_of[f[i + 1] as usize],
            ]);
        }
    }
    out
}

/// Converts and also reports what was done (see [`ConversionReport`]).
pub fn convert_makehuman_with_report(
    dir: &Path,
) -> Result<(BodyModel, ConversionReport), BodyError> {
    let obj_path = dir.join("3dobjs/base.obj");
    let obj = read_obj(&obj_path)?;
    let nfull = obj.vertices.len();
    let mirror_path = dir.join("mesh_metadata/hm08.mirror");
    let mirror_full = read_mirror(&mirror_path, nfull)?;
    let rig_path = dir.join("rigs/standard/rig.default.json");
    let bones = read_rig(&rig_path)?;
    let weights_path = dir.join("rigs/standard/weights.default.json");
    let bone_weights = read_weights(&weights_path, nfull)?;
    check_macro_json(&dir.join("targets/macrodetails/macro.json"))?;
    let fold = fold_bones(&bones)?;
    let table = mapping_table(&bones, &fold);

    // Vertices kept: body, garment helpers, and the joint cubes the regressor uses.
    let mut keep = vec![false; nfull];
    let group = |name: &str| {
        obj.group(name)
            .ok_or_else(|| BodyError::format(&obj_path, format!("missing group `{name}`")))
    };
    let body = group("body")?;
    let parts_src = PARTS
        .iter()
        .map(|p| group(p))
        .collect::<Result<Vec<_>, _>>()?;
    for g in std::iter::once(body).chain(parts_src.iter().copied()) {
        for &v in g.faces.iter().flatten() {
            keep[v as usize] = true;
        }
    }
    let mut joint_cube_verts: Vec<Vec<u32>> = Vec::with_capacity(NUM_JOINTS);
    for j in 0..NUM_JOINTS {
        let mut vs = Vec::new();
        for c in position_cubes(j) {
            let cv = obj
                .group_vertices(&c)
                .filter(|v| !v.is_empty())
                .ok_or_else(|| {
                    BodyError::format(&obj_path, format!("missing joint cube group `{c}`"))
                })?;
            vs.extend(cv);
        }
        for &v in &vs {
            keep[v as usize] = true;
        }
        joint_cube_verts.push(vs);
    }
    if let Some(v) = (0..nfull).find(|&v| keep[v] && !keep[mirror_full[v] as usize]) {
        return Err(BodyError::format(
            &mirror_path,
            format!(
                "kept vertex {v} mirrors to vertex {}, which is not kept",
                mirror_full[v]
            ),
        ));
    }
    let kept: Vec<u32> = (0..nfull as u32).filter(|&v| keep[v as usize]).collect();
    let mut new_of = vec![u32::MAX; nfull];
    for (i, &v) in kept.iter().enumerate() {
        new_of[v as usize] = i as u32;
    }
    let n = kept.len();
    let mirror: Vec<u32> = kept
        .iter()
        .map(|&v| new_of[mirror_full[v as usize] as usize])
        .collect();

    // Joint regressor: cube means.
    let mut regressor = JointRegressor {
        offsets: vec![0],
        ..Default::default()
    };
    for vs in &joint_cube_verts {
        let w = 1.0 / vs.len() as f32;
        for &v in vs {
            regressor.vertices.push(new_of[v as usize]);
            regressor.weights.push(w);
        }
        regressor.offsets.push(regressor.vertices.len() as u32);
    }

    // Skinning weights folded onto the SMPL-X joints, cubes rigid, symmetrised.
    let mut dense = vec![0.0f64; n * NUM_JOINTS];
    for (bone, pairs) in &bone_weights {
        let bi = bones
            .binary_search_by(|b| b.name.as_str().cmp(bone))
            .map_err(|_| {
                BodyError::format(
                    &weights_path,
                    format!("weights.{bone}: no such bone in the rig"),
                )
            })?;
        let j = fold[bi];
        for &(v, w) in pairs {
            let nv = new_of[v as usize];
            if nv != u32::MAX {
                dense[nv as usize * NUM_JOINTS + j] += w;
            }
        }
    }
    for (j, vs) in joint_cube_verts.iter().enumerate() {
        for &v in vs {
            let row = &mut dense[new_of[v as usize] as usize * NUM_JOINTS..][..NUM_JOINTS];
            row.fill(0.0);
            row[j] = 1.0;
        }
    }
    for v in 0..n {
        let m = mirror[v] as usize;
        if v > m {
            continue;
        }
        let mut r = [0.0f64; NUM_JOINTS];
        for (jj, x) in r.iter_mut().enumerate() {
            *x = 0.5 * (dense[v * NUM_JOINTS + jj] + dense[m * NUM_JOINTS + mirror_joint(jj)]);
        }
        let sum: f64 = r.iter().sum();
        if sum <= 0.0 {
            return Err(BodyError::format(
                &weights_path,
                format!("vertex {} has no skinning weight", kept[v]),
            ));
        }
        for jj in 0..NUM_JOINTS {
            dense[v * NUM_JOINTS + jj] = r[jj] / sum;
            dense[m * NUM_JOINTS + mirror_joint(jj)] = r[jj] / sum;
        }
    }
    let dense32: Vec<f32> = dense.iter().map(|&x| x as f32).collect();
    let skin = SkinWeights::from_dense(&dense32, NUM_JOINTS, 0.0);

    // Macro targets (metres, full vertex space, sparse).
    let sources = macro_target_sources(&dir.join("targets/macrodetails"))?;
    let loaded: Vec<(String, Vec<(u32, DVec3)>)> = sources
        .par_iter()
        .map(|s| {
            let mut acc = vec![DVec3::ZERO; nfull];
            for f in &s.files {
                for (v, d) in read_target(f, nfull)? {
                    acc[v as usize] += DVec3::from(d) * (UNIT / s.files.len() as f64);
                }
            }
            let sparse: Vec<(u32, DVec3)> = acc
                .iter()
                .enumerate()
                .filter(|(_, d)| **d != DVec3::ZERO)
                .map(|(v, d)| (v as u32, *d))
                .collect();
            Ok((s.name.clone(), sparse))
        })
        .collect::<Result<Vec<_>, BodyError>>()?;
    let loaded: Vec<_> = loaded.into_iter().filter(|(_, d)| !d.is_empty()).collect();
    let names: Vec<String> = loaded.iter().map(|(n, _)| n.clone()).collect();
    let mut blend = MacroBlend::new(names.clone(), Vec::new(), 0)?;
    let neutral_w = blend.target_weights(&MacroSliders::default());

    // Rotations from the neutral A-pose.
    let base_full: Vec<DVec3> = obj
        .vertices
        .iter()
        .map(|p| DVec3::from(*p) * UNIT)
        .collect();
    let mut neutral_full = base_full.clone();
    for ((_, d), &w) in loaded.iter().zip(&neutral_w) {
        if w != 0.0 {
            for &(v, dv) in d {
                neutral_full[v as usize] += w as f64 * dv;
            }
        }
    }
    let base: Vec<DVec3> = kept.iter().map(|&v| base_full[v as usize]).collect();
    let neutral_kept: Vec<DVec3> = kept.iter().map(|&v| neutral_full[v as usize]).collect();
    let j_a = regress(&regressor, &neutral_kept);
    let mut tips = vec![None; NUM_JOINTS];
    for (j, t) in tips.iter_mut().enumerate() {
        if let Some(c) = finger_tip_cube(j) {
            *t = Some(cube_mean(&obj, &neutral_full, &c, &obj_path)?);
        }
    }
    let q = tpose_rotations(&j_a, &|j| tips[j]);

    // Re-pose template and every target delta (affine, so deltas re-pose exactly).
    let repose = |v: &[DVec3]| {
        let j = regress(&regressor, v);
        skin_vertices(v, &skin, &transforms(&j, &q))
    };
    let mut template = repose(&base);
    symmetrize(&mut template, &mirror);
    let rows: Vec<Vec<f64>> = loaded
        .iter()
        .map(|(_, d)| {
            let mut v = base.clone();
            for &(i, dv) in d {
                let ni = new_of[i as usize];
                if ni != u32::MAX {
                    v[ni as usize] += dv;
                }
            }
            let mut r = repose(&v);
            for (a, b) in r.iter_mut().zip(&template) {
                *a -= *b;
            }
            symmetrize(&mut r, &mirror);
            r.iter().flat_map(|p| p.to_array()).collect()
        })
        .collect();

    // Compress: orthonormal basis (f16-rounded, symmetric) + mixing matrix.
    let lr = low_rank(&rows, REL_TOL, usize::MAX);
    let k = lr.k;
    let mut basis32 = vec![0.0f32; k * n * 3];
    for c in 0..k {
        let mut b: Vec<DVec3> = lr.basis[c * n * 3..(c + 1) * n * 3]
            .chunks_exact(3)
            .map(|p| DVec3::new(p[0], p[1], p[2]))
            .collect();
        symmetrize(&mut b, &mirror);
        for (o, x) in basis32[c * n * 3..(c + 1) * n * 3]
            .iter_mut()
            .zip(b.iter().flat_map(|p| p.to_array()))
        {
            *o = f16::from_f64(x).to_f32();
        }
    }
    let mixing32: Vec<f32> = lr.mixing.iter().map(|&x| x as f32).collect();
    let max_target_error = (0..rows.len())
        .into_par_iter()
        .map(|t| {
            let mut worst = 0.0f64;
            for v in 0..n {
                let mut e = DVec3::ZERO;
                for c in 0..3 {
                    let recon: f64 = (0..k)
                        .map(|kk| {
                            mixing32[t * k + kk] as f64 * basis32[(kk * n + v) * 3 + c] as f64
                        })
                        .sum();
                    e[c] = rows[t][v * 3 + c] - recon;
                }
                worst = worst.max(e.length());
            }
            worst
        })
        .reduce(|| 0.0, f64::max);
    blend = MacroBlend::new(names, mixing32, k)?;
    let max_slider_error = error_sliders()
        .par_iter()
        .map(|sl| {
            let w = blend.target_weights(sl);
            let c = blend.coefficients(sl);
            let mut worst = 0.0f64;
            for v in 0..n {
                let mut e = DVec3::ZERO;
                for comp in 0..3 {
                    let exact: f64 = (0..rows.len())
                        .map(|t| w[t] as f64 * rows[t][v * 3 + comp])
                        .sum();
                    let approx: f64 = (0..k)
                        .map(|kk| c[kk] as f64 * basis32[(kk * n + v) * 3 + comp] as f64)
                        .sum();
                    e[comp] = exact - approx;
                }
                worst = worst.max(e.length());
            }
            worst
        })
        .reduce(|| 0.0, f64::max);
    blend.mirror = mirror;
    let shape_dirs = BlendShapes {
        count: k,
        num_vertices: n,
        deltas: basis32,
    };

    // Pelvis of the neutral shape at the origin (x stays 0: mid-line).
    let coeffs = blend.coefficients(&MacroSliders::default());
    let mut neutral_t = template.clone();
    for (c, &w) in coeffs.iter().enumerate() {
        let dirs = &shape_dirs.deltas[c * n * 3..(c + 1) * n * 3];
        for (p, d) in neutral_t.iter_mut().zip(dirs.chunks_exact(3)) {
            *p += w as f64 * DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64);
        }
    }
    let pelvis = regress(&regressor, &neutral_t)[0];
    let shift = DVec3::new(0.0, pelvis.y, pelvis.z);
    let template32: Vec<[f32; 3]> = template
        .iter()
        .map(|p| (*p - shift).as_vec3().to_array())
        .collect();
    let body_verts: Vec<usize> = body
        .faces
        .iter()
        .flatten()
        .map(|&v| new_of[v as usize] as usize)
        .collect();
    let (lo, hi) = body_verts
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &v| {
            (lo.min(neutral_t[v].y), hi.max(neutral_t[v].y))
        });

    let model = BodyModel {
        id: BUILTIN_ID.to_string(),
        template: template32,
        faces: triangulate(&body.faces, &new_of),
        parts: PARTS
            .iter()
            .zip(&parts_src)
            .map(|(name, g)| MeshPart {
                name: name.to_string(),
                faces: triangulate(&g.faces, &new_of),
            })
            .collect(),
        parents: JOINT_PARENTS.to_vec(),
        regressor,
        skin,
        shape_dirs,
        shape_kind: ShapeKind::Macro(blend),
        pose_dirs: None,
    };
    model.validate()?;
    let angle = |r: &DMat3| {
        let c = ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0);
        c.acos().to_degrees()
    };
    let report = ConversionReport {
        mapping_table: table,
        num_targets: rows.len(),
        num_components: k,
        singular_values: lr.singular_values,
        max_target_error,
        max_slider_error,
        neutral_height: hi - lo,
        rotation_degrees: q.iter().map(angle).collect(),
    };
    Ok((model, report))
}
