//! A minimal Wavefront OBJ reader: vertex positions and faces per `g` group.

use crate::error::BodyError;
use std::path::Path;

/// One face group of an OBJ file.
#[derive(Debug, Clone, Default)]
pub struct ObjGroup {
    /// Group name (the `g` line).
    pub name: String,
    /// Polygons as 0-based vertex indices (3 or more each).
    pub faces: Vec<Vec<u32>>,
}

/// Vertex positions and face groups of an OBJ file.
#[derive(Debug, Clone, Default)]
pub struct Obj {
    /// Vertex positions in file units.
    pub vertices: Vec<[f64; 3]>,
    /// Face groups in file order (faces before any `g` line go to group `""`).
    pub groups: Vec<ObjGroup>,
}

impl Obj {
    /// The group named `name`.
    pub fn group(&self, name: &str) -> Option<&ObjGroup> {
        self.groups.iter().find(|g| g.name == name)
    }

    /// Sorted distinct vertex indices used by the faces of group `name`.
    pub fn group_vertices(&self, name: &str) -> Option<Vec<u32>> {
        let g = self.group(name)?;
        let mut v: Vec<u32> = g.faces.iter().flatten().copied().collect();
        v.sort_unstable();
        v.dedup();
        Some(v)
    }
}

/// Reads an OBJ file.
pub fn read_obj(path: &Path) -> Result<Obj, BodyError> {
    let text = std::fs::read_to_string(path).map_err(|e| BodyError::io(path, e))?;
    parse_obj(&text).map_err(|m| BodyError::format(path, m))
}

/// Parses OBJ text; the error message names the line.
pub fn parse_obj(text: &str) -> Result<Obj, String> {
    let mut obj = Obj::default();
    let mut current: Option<usize> = None;
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut p = [0.0f64; 3];
                for c in &mut p {
                    *c = it
                        .next()
                        .and_then(|s| s.parse().ok())
                        .ok_or_else(|| format!("line {}: expected `v x y z`", ln + 1))?;
                }
                obj.vertices.push(p);
            }
            Some("g") | Some("o") => {
                let name = it.collect::<Vec<_>>().join(" ");
                obj.groups.push(ObjGroup {
                    name,
                    faces: Vec::new(),
                });
                current = Some(obj.groups.len() - 1);
            }
            Some("f") => {
                let gi = match current {
                    Some(g) => g,
                    None => {
                        obj.groups.push(ObjGroup::default());
                        current = Some(obj.groups.len() - 1);
                        obj.groups.len() - 1
                    }
                };
                let nv = obj.vertices.len() as i64;
                let mut face = Vec::with_capacity(4);
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let i: i64 = first
                        .parse()
                        .map_err(|_| format!("line {}: bad face index {tok:?}", ln + 1))?;
                    let idx = if i < 0 { nv + i } else { i - 1 };
                    if idx < 0 || idx >= nv {
                        return Err(format!(
                            "line {}: face index {i} out of range (1..={nv})",
                            ln + 1
                        ));
                    }
                    face.push(idx as u32);
                }
                if face.len() < 3 {
                    return Err(format!("line {}: face with fewer than 3 vertices", ln + 1));
                }
                obj.groups[gi].faces.push(face);
            }
            _ => {}
        }
    }
    Ok(obj)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_groups_and_indices() {
        let o = parse_obj(
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng a\nf 1/1 2/2 3/3 4/4\ng b\nf -1 -2 -3\n",
        )
        .unwrap();
        assert_eq!(o.vertices.len(), 4);
        assert_eq!(o.group("a").unwrap().faces, vec![vec![0, 1, 2, 3]]);
        assert_eq!(o.group("b").unwrap().faces, vec![vec![3, 2, 1]]);
        assert!(parse_obj("v 0 0\n").is_err());
        assert!(parse_obj("v 0 0 0\nf 1 2 3\n").is_err());
    }
}
