//! The built-in body's compact file: safetensors with a JSON metadata header.
//!
//! Tensors: `template` f32 [N,3]; `faces` u32 [F,3]; `part.<name>` u32 [Fp,3];
//! `skin.offsets` u32 [N+1], `skin.joints` u16 [S], `skin.weights` f32 [S];
//! `regressor.offsets` u32 [56], `regressor.vertices` u32 [R],
//! `regressor.weights` f32 [R]; `mirror` u32 [N]; `shape.basis_half` f16
//! [K,H,3] (the basis on the H vertices `v <= mirror[v]`; the others are their
//! mirror images); `shape.mixing` f32 [T,K]. Metadata: `format`, `version`,
//! `id`, `units`, `targets` (JSON list of T names), `parts` (JSON list).

use super::macros::MacroBlend;
use crate::error::BodyError;
use crate::joints::{JOINT_PARENTS, NUM_JOINTS};
use crate::model::{BlendShapes, BodyModel, JointRegressor, MeshPart, ShapeKind, SkinWeights};
use half::f16;
use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;
use std::collections::HashMap;
use std::path::Path;

/// Value of the `format` metadata key.
pub const FORMAT: &str = "forwardrobe-builtin-body";
/// Value of the `version` metadata key.
pub const VERSION: &str = "1";

fn bytes_of<T: Copy>(xs: &[T], to: impl Fn(T) -> Vec<u8>) -> Vec<u8> {
    xs.iter().flat_map(|&x| to(x)).collect()
}

/// Serialises a built-in-style model (macro shapes, mirror table, symmetric basis).
pub fn to_bytes(model: &BodyModel) -> Result<Vec<u8>, BodyError> {
    let inv = |m: &str| BodyError::Invalid(format!("cannot save body model {}: {m}", model.id));
    let ShapeKind::Macro(blend) = &model.shape_kind else {
        return Err(inv("only macro-shaped models have this file format"));
    };
    let n = model.num_vertices();
    let mirror = &blend.mirror;
    if mirror.len() != n || mirror.iter().any(|&m| m as usize >= n) {
        return Err(inv("its mirror table does not cover the vertices"));
    }
    let sd = &model.shape_dirs;
    let k = sd.count;
    if sd.num_vertices != n && k > 0 || blend.num_components != k {
        return Err(inv("shape basis and macro blend disagree on size"));
    }
    let half_v: Vec<usize> = (0..n).filter(|&v| v <= mirror[v] as usize).collect();
    let mut basis = Vec::with_capacity(k * half_v.len() * 3 * 2);
    for c in 0..k {
        for &v in &half_v {
            let m = mirror[v] as usize;
            let d = &sd.deltas[(c * n + v) * 3..][..3];
            let e = &sd.deltas[(c * n + m) * 3..][..3];
            if e != [-d[0], d[1], d[2]] {
                return Err(inv("shape basis is not mirror-symmetric"));
            }
            for &x in d {
                basis.extend(f16::from_f32(x).to_le_bytes());
            }
        }
    }
    let f32b = |x: &[f32]| bytes_of(x, |v| v.to_le_bytes().to_vec());
    let u32b = |x: &[u32]| bytes_of(x, |v| v.to_le_bytes().to_vec());
    let flat3 = |f: &[[u32; 3]]| u32b(f.as_flattened());
    let mut tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = vec![
        (
            "template".into(),
            Dtype::F32,
            vec![n, 3],
            f32b(model.template.as_flattened()),
        ),
        (
            "faces".into(),
            Dtype::U32,
            vec![model.faces.len(), 3],
            flat3(&model.faces),
        ),
        (
            "skin.offsets".into(),
            Dtype::U32,
            vec![n + 1],
            u32b(&model.skin.offsets),
        ),
        (
            "skin.joints".into(),
            Dtype::U16,
            vec![model.skin.joints.len()],
            bytes_of(&model.skin.joints, |v| v.to_le_bytes().to_vec()),
        ),
        (
            "skin.weights".into(),
            Dtype::F32,
            vec![model.skin.weights.len()],
            f32b(&model.skin.weights),
        ),
        (
            "regressor.offsets".into(),
            Dtype::U32,
            vec![model.regressor.offsets.len()],
            u32b(&model.regressor.offsets),
        ),
        (
            "regressor.vertices".into(),
            Dtype::U32,
            vec![model.regressor.vertices.len()],
            u32b(&model.regressor.vertices),
        ),
        (
            "regressor.weights".into(),
            Dtype::F32,
            vec![model.regressor.weights.len()],
            f32b(&model.regressor.weights),
        ),
        ("mirror".into(), Dtype::U32, vec![n], u32b(mirror)),
        (
            "shape.basis_half".into(),
            Dtype::F16,
            vec![k, half_v.len(), 3],
            basis,
        ),
        (
            "shape.mixing".into(),
            Dtype::F32,
            vec![blend.targets.len(), k],
            f32b(&blend.mixing),
        ),
    ];
    for p in &model.parts {
        tensors.push((
            format!("part.{}", p.name),
            Dtype::U32,
            vec![p.faces.len(), 3],
            flat3(&p.faces),
        ));
    }
    let views = tensors
        .iter()
        .map(|(name, dt, shape, data)| {
            TensorView::new(*dt, shape.clone(), data)
                .map(|v| (name.clone(), v))
                .map_err(|e| inv(&format!("tensor {name}: {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let json = |v: Vec<&str>| serde_json::to_string(&v).unwrap_or_default();
    let meta: HashMap<String, String> = [
        ("format", FORMAT.to_string()),
        ("version", VERSION.to_string()),
        ("id", model.id.clone()),
        (
            "units",
            "metres, y up, x = body's left, z forward; T-pose".to_string(),
        ),
        (
            "targets",
            json(blend.targets.iter().map(String::as_str).collect()),
        ),
        (
            "parts",
            json(model.parts.iter().map(|p| p.name.as_str()).collect()),
        ),
        (
            "source",
            "MakeHuman HM08 base mesh, rig and macro targets (CC0 1.0)".to_string(),
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    safetensors::serialize(views, &Some(meta)).map_err(|e| inv(&e.to_string()))
}

/// Writes `model` to `path` atomically (temporary file, then rename).
pub fn save(model: &BodyModel, path: &Path) -> Result<(), BodyError> {
    let bytes = to_bytes(model)?;
    let tmp = path.with_extension("safetensors.tmp");
    std::fs::write(&tmp, &bytes).map_err(|e| BodyError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| BodyError::io(path, e))
}

/// Reads a model file from disk.
pub fn load_file(path: &Path) -> Result<BodyModel, BodyError> {
    let bytes = std::fs::read(path).map_err(|e| BodyError::io(path, e))?;
    from_bytes(&bytes, path)
}

struct Reader<'a> {
    st: SafeTensors<'a>,
    path: &'a Path,
}

impl Reader<'_> {
    fn err(&self, m: String) -> BodyError {
        BodyError::format(self.path, m)
    }

    fn raw(
        &self,
        name: &str,
        dt: Dtype,
        shape: &[Option<usize>],
    ) -> Result<(Vec<usize>, &[u8]), BodyError> {
        let want = || {
            let s: Vec<String> = shape
                .iter()
                .map(|d| d.map_or("_".into(), |x| x.to_string()))
                .collect();
            format!("{dt:?} [{}]", s.join(", "))
        };
        let t = self
            .st
            .tensor(name)
            .map_err(|_| self.err(format!("missing tensor `{name}` ({})", want())))?;
        let ok = t.dtype() == dt
            && t.shape().len() == shape.len()
            && t.shape()
                .iter()
                .zip(shape)
                .all(|(a, b)| b.is_none_or(|b| b == *a));
        if !ok {
            return Err(self.err(format!(
                "tensor `{name}` is {:?} {:?}, expected {}",
                t.dtype(),
                t.shape(),
                want()
            )));
        }
        Ok((t.shape().to_vec(), t.data()))
    }

    fn u32s(
        &self,
        name: &str,
        shape: &[Option<usize>],
    ) -> Result<(Vec<usize>, Vec<u32>), BodyError> {
        let (s, d) = self.raw(name, Dtype::U32, shape)?;
        Ok((
            s,
            d.chunks_exact(4)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        ))
    }

    fn f32s(
        &self,
        name: &str,
        shape: &[Option<usize>],
    ) -> Result<(Vec<usize>, Vec<f32>), BodyError> {
        let (s, d) = self.raw(name, Dtype::F32, shape)?;
        Ok((
            s,
            d.chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        ))
    }

    fn faces(&self, name: &str) -> Result<Vec<[u32; 3]>, BodyError> {
        let (_, f) = self.u32s(name, &[None, Some(3)])?;
        Ok(f.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }
}

/// Parses a model file's bytes; `path` names the file in errors.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<BodyModel, BodyError> {
    let (_, header) = SafeTensors::read_metadata(bytes)
        .map_err(|e| BodyError::format(path, format!("not a safetensors file: {e}")))?;
    let st = SafeTensors::deserialize(bytes)
        .map_err(|e| BodyError::format(path, format!("not a safetensors file: {e}")))?;
    let r = Reader { st, path };
    let meta = header.metadata().clone().unwrap_or_default();
    let get = |k: &str| {
        meta.get(k)
            .cloned()
            .ok_or_else(|| BodyError::format(path, format!("missing metadata key `{k}`")))
    };
    if get("format")? != FORMAT || get("version")? != VERSION {
        return Err(BodyError::format(
            path,
            format!("metadata `format`/`version` must be {FORMAT:?} / {VERSION:?}"),
        ));
    }
    let list = |k: &str| -> Result<Vec<String>, BodyError> {
        serde_json::from_str(&get(k)?).map_err(|_| {
            BodyError::format(
                path,
                format!("metadata `{k}` must be a JSON list of strings"),
            )
        })
    };
    let targets = list("targets")?;
    let part_names = list("parts")?;
    let (_, t) = r.f32s("template", &[None, Some(3)])?;
    let template: Vec<[f32; 3]> = t.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let n = template.len();
    let (_, mirror) = r.u32s("mirror", &[Some(n)])?;
    if let Some(v) =
        (0..n).find(|&v| mirror[v] as usize >= n || mirror[mirror[v] as usize] as usize != v)
    {
        return Err(r.err(format!("tensor `mirror` is not a vertex involution at {v}")));
    }
    let (_, offsets) = r.u32s("skin.offsets", &[Some(n + 1)])?;
    let (js, jd) = r.raw("skin.joints", Dtype::U16, &[None])?;
    let joints: Vec<u16> = jd
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    let (_, weights) = r.f32s("skin.weights", &[Some(js[0])])?;
    if offsets.windows(2).any(|w| w[0] > w[1])
        || offsets.last().copied() != Some(js[0] as u32)
        || offsets[0] != 0
    {
        return Err(r.err("tensor `skin.offsets` must rise from 0 to len(skin.joints)".into()));
    }
    let (_, roff) = r.u32s("regressor.offsets", &[Some(NUM_JOINTS + 1)])?;
    let (rs, rv) = r.u32s("regressor.vertices", &[None])?;
    let (_, rw) = r.f32s("regressor.weights", &[Some(rs[0])])?;
    if roff.windows(2).any(|w| w[0] > w[1])
        || roff.last().copied() != Some(rs[0] as u32)
        || roff[0] != 0
    {
        return Err(
            r.err("tensor `regressor.offsets` must rise from 0 to len(regressor.vertices)".into())
        );
    }
    let (ms, mixing) = r.f32s("shape.mixing", &[Some(targets.len()), None])?;
    let k = ms[1];
    let half_v: Vec<usize> = (0..n).filter(|&v| v <= mirror[v] as usize).collect();
    let (_, bd) = r.raw(
        "shape.basis_half",
        Dtype::F16,
        &[Some(k), Some(half_v.len()), Some(3)],
    )?;
    let mut deltas = vec![0.0f32; k * n * 3];
    let mut it = bd
        .chunks_exact(2)
        .map(|c| f16::from_le_bytes([c[0], c[1]]).to_f32());
    for c in 0..k {
        for &v in &half_v {
            let d = [
                it.next().unwrap_or(0.0),
                it.next().unwrap_or(0.0),
                it.next().unwrap_or(0.0),
            ];
            let m = mirror[v] as usize;
            deltas[(c * n + v) * 3..][..3].copy_from_slice(&d);
            deltas[(c * n + m) * 3..][..3].copy_from_slice(&[-d[0], d[1], d[2]]);
        }
    }
    let mut blend = MacroBlend::new(targets, mixing, k)
        .map_err(|e| r.err(format!("metadata `targets`: {e}")))?;
    blend.mirror = mirror;
    let parts = part_names
        .iter()
        .map(|p| {
            Ok(MeshPart {
                name: p.clone(),
                faces: r.faces(&format!("part.{p}"))?,
            })
        })
        .collect::<Result<Vec<_>, BodyError>>()?;
    let model = BodyModel {
        id: get("id")?,
        template,
        faces: r.faces("faces")?,
        parts,
        parents: JOINT_PARENTS.to_vec(),
        regressor: JointRegressor {
            offsets: roff,
            vertices: rv,
            weights: rw,
        },
        skin: SkinWeights {
            offsets,
            joints,
            weights,
        },
        shape_dirs: BlendShapes {
            count: k,
            num_vertices: n,
            deltas,
        },
        shape_kind: ShapeKind::Macro(blend),
        pose_dirs: None,
    };
    model.validate().map_err(|e| r.err(e.to_string()))?;
    Ok(model)
}
