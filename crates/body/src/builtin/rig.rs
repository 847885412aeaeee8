//! Readers for the MakeHuman rig files: bone hierarchy (`rig.default.json`),
//! skinning weights (`weights.default.json`) and the `hm08.mirror` table.

use crate::error::BodyError;
use serde_json::Value;
use std::path::Path;

/// One bone of the MakeHuman rig (only what the conversion needs).
#[derive(Debug, Clone, PartialEq)]
pub struct Bone {
    /// Bone name, e.g. `upperarm01.L`.
    pub name: String,
    /// Parent bone name (`None` for the root).
    pub parent: Option<String>,
    /// The `joint-*` cube the head is placed at, when its strategy is CUBE.
    pub head_cube: Option<String>,
}

fn read_json(path: &Path) -> Result<Value, BodyError> {
    let text = std::fs::read_to_string(path).map_err(|e| BodyError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| BodyError::format(path, format!("invalid JSON: {e}")))
}

/// Reads the bones of a MakeHuman rig JSON (`{bone: {parent, head: {...}}}`), sorted by name.
pub fn read_rig(path: &Path) -> Result<Vec<Bone>, BodyError> {
    let v = read_json(path)?;
    let obj = v
        .as_object()
        .ok_or_else(|| BodyError::format(path, "expected an object of bones"))?;
    let mut bones = Vec::with_capacity(obj.len());
    for (name, b) in obj {
        let parent = b.get("parent").and_then(Value::as_str).ok_or_else(|| {
            BodyError::format(path, format!("bone {name}: missing string `parent`"))
        })?;
        let head_cube = b
            .get("head")
            .and_then(|h| h.get("cube_name"))
            .and_then(Value::as_str)
            .map(str::to_owned);
        bones.push(Bone {
            name: name.clone(),
            parent: (!parent.is_empty()).then(|| parent.to_owned()),
            head_cube,
        });
    }
    bones.sort_by(|a, b| a.name.cmp(&b.name));
    for b in &bones {
        if let Some(p) = &b.parent {
            if !bones.iter().any(|x| &x.name == p) {
                return Err(BodyError::format(
                    path,
                    format!("bone {}: parent {p} is not a bone", b.name),
                ));
            }
        }
    }
    Ok(bones)
}

/// Skinning weights of a MakeHuman rig: per bone, `(vertex, weight)` pairs.
pub type BoneWeights = Vec<(String, Vec<(u32, f64)>)>;

/// Reads `weights.default.json` (`{"weights": {bone: [[vertex, weight], ...]}}`), sorted by bone.
pub fn read_weights(path: &Path, num_vertices: usize) -> Result<BoneWeights, BodyError> {
    let v = read_json(path)?;
    let obj = v
        .get("weights")
        .and_then(Value::as_object)
        .ok_or_else(|| BodyError::format(path, "missing object `weights`"))?;
    let mut out = Vec::with_capacity(obj.len());
    for (bone, list) in obj {
        let bad = || {
            BodyError::format(
                path,
                format!("weights.{bone}: expected a list of [vertex index < {num_vertices}, weight >= 0]"),
            )
        };
        let arr = list.as_array().ok_or_else(bad)?;
        let mut pairs = Vec::with_capacity(arr.len());
        for e in arr {
            let p = e.as_array().filter(|p| p.len() == 2).ok_or_else(bad)?;
            let vi = p[0]
                .as_u64()
                .filter(|&i| (i as usize) < num_vertices)
                .ok_or_else(bad)?;
            let w = p[1]
                .as_f64()
                .filter(|w| w.is_finite() && *w >= 0.0)
                .ok_or_else(bad)?;
            pairs.push((vi as u32, w));
        }
        out.push((bone.clone(), pairs));
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(out)
}

/// Reads `hm08.mirror` (lines `vertex mirror side`): the mirror vertex of every vertex.
pub fn read_mirror(path: &Path, num_vertices: usize) -> Result<Vec<u32>, BodyError> {
    let text = std::fs::read_to_string(path).map_err(|e| BodyError::io(path, e))?;
    let mut m = vec![u32::MAX; num_vertices];
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        let (Some(a), Some(b)) = (it.next(), it.next()) else {
            continue;
        };
        let parse = |s: &str| s.parse::<usize>().ok().filter(|&i| i < num_vertices);
        let (Some(a), Some(b)) = (parse(a), parse(b)) else {
            return Err(BodyError::format(
                path,
                format!(
                    "line {}: expected two vertex indices < {num_vertices}",
                    ln + 1
                ),
            ));
        };
        m[a] = b as u32;
    }
    if let Some(v) = m.iter().position(|&x| x == u32::MAX) {
        return Err(BodyError::format(
            path,
            format!("vertex {v} has no mirror entry"),
        ));
    }
    if let Some(v) = (0..num_vertices).find(|&v| m[m[v] as usize] as usize != v) {
        return Err(BodyError::format(
            path,
            format!("mirror table is not an involution at vertex {v}"),
        ));
    }
    Ok(m)
}
