//! Saving, loading and caching skinning fields on disk, keyed by body model,
//! shape and build options.

use super::{FieldOptions, SkinningField};
use crate::error::BodyError;
use crate::lbs::skin_points;
use crate::model::{BodyModel, ShapeParams};
use crate::pose::Pose;
use half::f16;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Version of the on-disk layout; part of the cache key.
const FORMAT_VERSION: &str = "1";

/// Version of the field builder (the solver, its sweeps and the weight pruning); part of the
/// cache key, so a changed builder never reads a field an older one cached. Raise it with
/// every change to what `build` computes.
pub const BUILDER_VERSION: &str = "builder-2026-12-21";

/// 64-bit FNV-1a, a stable hash for cache keys.
fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// The cache folder: `$FORWARDROBE_CACHE`, else `$XDG_CACHE_HOME/forwardrobe`,
/// else `$HOME/.cache/forwardrobe`, else the system temp folder.
pub fn cache_dir() -> PathBuf {
    if let Some(p) = std::env::var_os("FORWARDROBE_CACHE") {
        return PathBuf::from(p);
    }
    if let Some(p) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(p).join("forwardrobe");
    }
    if let Some(p) = std::env::var_os("HOME") {
        return PathBuf::from(p).join(".cache").join("forwardrobe");
    }
    std::env::temp_dir().join("forwardrobe")
}

impl SkinningField {
    /// Rounds stored weights to f16 precision, so a freshly built field and its
    /// cached copy answer every query identically.
    pub(crate) fn quantise(&mut self) {
        for w in &mut self.weights {
            *w = f16::from_f32(*w).to_f32();
        }
    }

    /// Writes the field as safetensors (atomically: temp file then rename).
    pub fn save(&self, path: &Path) -> Result<(), BodyError> {
        let w16: Vec<u8> = self
            .weights
            .iter()
            .flat_map(|&w| f16::from_f32(w).to_le_bytes())
            .collect();
        let n = self.dims[0] * self.dims[1] * self.dims[2];
        let shape = vec![n, self.top_k];
        let fmt = |e: safetensors::SafeTensorError| BodyError::format(path, e.to_string());
        let tensors = vec![
            (
                "joints",
                TensorView::new(Dtype::U8, shape.clone(), &self.joints).map_err(fmt)?,
            ),
            (
                "weights",
                TensorView::new(Dtype::F16, shape, &w16).map_err(fmt)?,
            ),
        ];
        let mut meta = HashMap::new();
        meta.insert(
            "format".to_string(),
            format!("forwardrobe-skinning-field-{FORMAT_VERSION}"),
        );
        meta.insert(
            "origin".to_string(),
            serde_json::to_string(&self.origin).unwrap_or_default(),
        );
        meta.insert("voxel".to_string(), self.voxel.to_string());
        meta.insert(
            "dims".to_string(),
            serde_json::to_string(&self.dims).unwrap_or_default(),
        );
        meta.insert("num_joints".to_string(), self.num_joints.to_string());
        let bytes = safetensors::serialize(tensors, &Some(meta)).map_err(fmt)?;
        common::write_atomic(path, &bytes).map_err(|e| crate::BodyError::io(path, e))
    }

    /// Reads a field written by [`SkinningField::save`].
    pub fn load(path: &Path) -> Result<SkinningField, BodyError> {
        let bytes = std::fs::read(path).map_err(|e| BodyError::io(path, e))?;
        let bad = |m: String| BodyError::format(path, m);
        let (_, meta) = SafeTensors::read_metadata(&bytes).map_err(|e| bad(e.to_string()))?;
        let meta = meta.metadata().clone().unwrap_or_default();
        let get = |k: &str| {
            meta.get(k)
                .ok_or_else(|| bad(format!("missing metadata '{k}'")))
        };
        if get("format")? != &format!("forwardrobe-skinning-field-{FORMAT_VERSION}") {
            return Err(bad("not a skinning field of this version".into()));
        }
        let origin: [f32; 3] =
            serde_json::from_str(get("origin")?).map_err(|e| bad(format!("origin: {e}")))?;
        let dims: [usize; 3] =
            serde_json::from_str(get("dims")?).map_err(|e| bad(format!("dims: {e}")))?;
        let voxel: f32 = get("voxel")?
            .parse()
            .map_err(|e| bad(format!("voxel: {e}")))?;
        let num_joints: usize = get("num_joints")?
            .parse()
            .map_err(|e| bad(format!("num_joints: {e}")))?;
        let st = SafeTensors::deserialize(&bytes).map_err(|e| bad(e.to_string()))?;
        let j = st
            .tensor("joints")
            .map_err(|e| bad(format!("joints: {e}")))?;
        let w = st
            .tensor("weights")
            .map_err(|e| bad(format!("weights: {e}")))?;
        let n = dims[0] * dims[1] * dims[2];
        if j.dtype() != Dtype::U8
            || w.dtype() != Dtype::F16
            || j.shape() != w.shape()
            || j.shape().len() != 2
            || j.shape()[0] != n
        {
            return Err(bad(format!("tensors do not match dims {dims:?}")));
        }
        let top_k = j.shape()[1];
        let joints = j.data().to_vec();
        if joints.iter().any(|&x| x as usize >= num_joints) || voxel.is_nan() || voxel <= 0.0 {
            return Err(bad("joint index out of range or bad voxel size".into()));
        }
        let weights = w
            .data()
            .chunks_exact(2)
            .map(|b| f16::from_le_bytes([b[0], b[1]]).to_f32())
            .collect();
        Ok(SkinningField {
            origin,
            voxel,
            dims,
            num_joints,
            top_k,
            joints,
            weights,
        })
    }
}

/// Cache key of a body in a shape with given options, for this builder.
fn cache_key(model: &BodyModel, coeffs: &[f32], opts: &FieldOptions) -> u64 {
    cache_key_of_builder(BUILDER_VERSION, model, coeffs, opts)
}

/// Cache key of a body in a shape with given options, for builder version `builder`.
fn cache_key_of_builder(
    builder: &str,
    model: &BodyModel,
    coeffs: &[f32],
    opts: &FieldOptions,
) -> u64 {
    let mut h = 0xcbf29ce484222325;
    h = fnv1a(FORMAT_VERSION.as_bytes(), h);
    h = fnv1a(builder.as_bytes(), h);
    h = fnv1a(model.id.as_bytes(), h);
    for v in &model.template {
        for x in v {
            h = fnv1a(&x.to_le_bytes(), h);
        }
    }
    for c in coeffs {
        h = fnv1a(&c.to_le_bytes(), h);
    }
    let o = format!("{:?}", opts);
    fnv1a(o.as_bytes(), h)
}

/// The skinning field of `model` in `shape`, canonical Da-pose: loaded from the
/// cache folder when present, else built and cached. Returns the field and
/// whether it came from the cache.
pub fn field_for_body(
    model: &BodyModel,
    shape: &ShapeParams,
    opts: &FieldOptions,
    cache: Option<&Path>,
) -> Result<(SkinningField, bool), BodyError> {
    let coeffs = model.shape_coefficients(shape)?;
    let key = cache_key(model, &coeffs, opts);
    let file = cache.map(|d| d.join(format!("skinfield-{key:016x}.safetensors")));
    if let Some(f) = &file {
        if f.exists() {
            if let Ok(field) = SkinningField::load(f) {
                return Ok((field, true));
            }
        }
    }
    let shaped = model.shape(shape)?;
    let kin =
        crate::kinematics::forward_kinematics(&shaped.joints, &model.parents, &Pose::da_pose())?;
    let mut posed = vec![[0.0; 3]; shaped.vertices.len()];
    skin_points(&kin.skinning, &shaped.vertices, &model.skin, &mut posed)?;
    let mut field =
        SkinningField::build(&posed, &model.faces, &model.skin, model.num_joints(), opts)?;
    field.quantise();
    if let Some(f) = &file {
        if let Some(dir) = f.parent() {
            std::fs::create_dir_all(dir).map_err(|e| BodyError::io(dir, e))?;
        }
        field.save(f)?;
    }
    Ok((field, false))
}

#[cfg(test)]
mod key_tests {
    use super::*;

    #[test]
    fn another_builder_version_gives_another_cache_file() {
        let model = crate::builtin::builtin().expect("built-in body");
        let opts = FieldOptions::default();
        let now = cache_key(model, &[], &opts);
        assert_eq!(
            now,
            cache_key_of_builder(BUILDER_VERSION, model, &[], &opts)
        );
        assert_ne!(
            now,
            cache_key_of_builder("builder-older", model, &[], &opts)
        );
        assert_ne!(
            now,
            cache_key(model, &[0.1], &opts),
            "the shape is in the key"
        );
    }
}
