//! Mesh topology helpers: unique edges, bending pairs, boundary vertices, components.

use std::collections::HashMap;

/// Unique undirected edges `(a < b)`, sorted.
pub fn edges(faces: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut e: Vec<[u32; 2]> = faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| [f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3])]))
        .collect();
    e.sort_unstable();
    e.dedup();
    e
}

/// For every edge shared by exactly two faces, the two vertices opposite it
/// (the pair a bending constraint keeps at its rest distance), sorted.
pub fn bending_pairs(faces: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut opp: HashMap<[u32; 2], Vec<u32>> = HashMap::new();
    for f in faces {
        for k in 0..3 {
            let (a, b, c) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
            opp.entry([a.min(b), a.max(b)]).or_default().push(c);
        }
    }
    let mut pairs: Vec<[u32; 2]> = opp
        .values()
        .filter(|o| o.len() == 2 && o[0] != o[1])
        .map(|o| [o[0].min(o[1]), o[0].max(o[1])])
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// Per vertex: whether it lies on a boundary edge (an edge of one face only).
pub fn boundary_vertices(faces: &[[u32; 3]], n: usize) -> Vec<bool> {
    let mut count: HashMap<[u32; 2], u32> = HashMap::new();
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            *count.entry([a.min(b), a.max(b)]).or_default() += 1;
        }
    }
    let mut out = vec![false; n];
    for (e, c) in count {
        if c == 1 {
            out[e[0] as usize] = true;
            out[e[1] as usize] = true;
        }
    }
    out
}

/// Connected-component label of every vertex (by shared faces); unused vertices get their own.
pub fn components(faces: &[[u32; 3]], n: usize) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for f in faces {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, f[0]), find(&mut parent, f[k]));
            if a != b {
                parent[a.max(b) as usize] = a.min(b);
            }
        }
    }
    (0..n as u32).map(|v| find(&mut parent, v)).collect()
}

/// Keeps the faces whose vertices all satisfy `keep`, drops components of
/// fewer than `min_vertices` vertices, and compacts: returns the kept source
/// vertex indices (ascending) and faces re-indexed into them.
pub fn extract(
    faces: &[[u32; 3]],
    n: usize,
    keep: impl Fn(u32) -> bool,
    min_vertices: usize,
) -> (Vec<u32>, Vec<[u32; 3]>) {
    let sel: Vec<[u32; 3]> = faces
        .iter()
        .filter(|f| f.iter().all(|&v| keep(v)))
        .copied()
        .collect();
    let comp = components(&sel, n);
    let mut size: HashMap<u32, usize> = HashMap::new();
    let mut used = vec![false; n];
    for f in &sel {
        for &v in f {
            used[v as usize] = true;
        }
    }
    for v in 0..n {
        if used[v] {
            *size.entry(comp[v]).or_default() += 1;
        }
    }
    let sel: Vec<[u32; 3]> = sel
        .into_iter()
        .filter(|f| size[&comp[f[0] as usize]] >= min_vertices)
        .collect();
    let mut remap = vec![u32::MAX; n];
    let mut kept = Vec::new();
    for f in &sel {
        for &v in f {
            if remap[v as usize] == u32::MAX {
                remap[v as usize] = 0;
            }
        }
    }
    for (v, r) in remap.iter_mut().enumerate() {
        if *r == 0 {
            *r = kept.len() as u32;
            kept.push(v as u32);
        }
    }
    let faces = sel.iter().map(|f| f.map(|v| remap[v as usize])).collect();
    (kept, faces)
}

/// Collapses every edge shorter than `min_len` (at positions `pos`) whose
/// collapse keeps the mesh manifold and flips no triangle: the removed end
/// merges into the kept one (a boundary end is kept, and an interior edge
/// between two boundary vertices is left alone so holes keep their shape),
/// which keeps its position. Degenerate and repeated faces are dropped, and
/// unused vertices compacted away: returns the kept vertex indices
/// (ascending) and the faces re-indexed into them.
pub fn collapse_short_edges(
    pos: &[[f32; 3]],
    faces: &[[u32; 3]],
    min_len: f32,
) -> (Vec<u32>, Vec<[u32; 3]>) {
    let n = pos.len();
    let mut faces: Vec<[u32; 3]> = faces.to_vec();
    let len = |e: [u32; 2]| crate::vec3::dist2(pos[e[0] as usize], pos[e[1] as usize]).sqrt();
    let normal = |f: [u32; 3]| {
        let [a, b, c] = f.map(|k| pos[k as usize]);
        crate::vec3::cross(crate::vec3::sub(b, a), crate::vec3::sub(c, a))
    };
    for _round in 0..16 {
        let boundary = boundary_vertices(&faces, n);
        let mut incident: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (fi, f) in faces.iter().enumerate() {
            for &v in f {
                incident[v as usize].push(fi);
            }
        }
        let edge_faces = |e: [u32; 2]| {
            incident[e[0] as usize]
                .iter()
                .filter(|&&fi| faces[fi].contains(&e[1]))
                .count()
        };
        let neighbours = |v: u32| {
            let mut o: Vec<u32> = incident[v as usize]
                .iter()
                .flat_map(|&fi| faces[fi])
                .filter(|&u| u != v)
                .collect();
            o.sort_unstable();
            o.dedup();
            o
        };
        let mut short: Vec<([u32; 2], f32)> = edges(&faces)
            .into_iter()
            .map(|e| (e, len(e)))
            .filter(|&(_, l)| l < min_len)
            .collect();
        short.sort_by(|p, q| p.1.total_cmp(&q.1).then(p.0.cmp(&q.0)));
        let mut touched = vec![false; n];
        let mut merge: Vec<u32> = (0..n as u32).collect();
        let mut any = false;
        for (e, _) in short {
            let [a, b] = e;
            if touched[a as usize] || touched[b as usize] {
                continue;
            }
            let on_rim = edge_faces(e) == 1;
            let (keep, gone) = match (boundary[a as usize], boundary[b as usize]) {
                (true, true) if !on_rim => continue,
                (false, true) => (b, a),
                _ => (a, b),
            };
            // Link condition: the ends share only the vertices opposite the edge.
            let (na, nb) = (neighbours(keep), neighbours(gone));
            let common = na.iter().filter(|v| nb.binary_search(v).is_ok()).count();
            if common != edge_faces(e) {
                continue;
            }
            // No triangle around the removed end may flip or collapse.
            let flips = incident[gone as usize].iter().any(|&fi| {
                let f = faces[fi];
                if f.contains(&keep) {
                    return false;
                }
                let g = f.map(|v| if v == gone { keep } else { v });
                crate::vec3::dot(normal(f), normal(g)) <= 0.0
            });
            if flips {
                continue;
            }
            merge[gone as usize] = keep;
            for v in na.iter().chain(&nb).copied().chain([keep, gone]) {
                touched[v as usize] = true;
            }
            any = true;
        }
        if !any {
            break;
        }
        let mut seen = std::collections::HashSet::new();
        faces = faces
            .iter()
            .map(|f| f.map(|v| merge[v as usize]))
            .filter(|f| f[0] != f[1] && f[1] != f[2] && f[0] != f[2])
            .filter(|f| {
                let mut k = *f;
                k.sort_unstable();
                seen.insert(k)
            })
            .collect();
    }
    extract(&faces, n, |_| true, 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_topology() {
        // Two triangles forming a square: 5 edges, 1 bending pair, all boundary.
        let f = [[0, 1, 2], [0, 2, 3]];
        assert_eq!(edges(&f).len(), 5);
        assert_eq!(bending_pairs(&f), vec![[1, 3]]);
        assert!(boundary_vertices(&f, 4).iter().all(|&b| b));
        let (kept, faces) = extract(&f, 6, |v| v != 3, 1);
        assert_eq!(kept, vec![0, 1, 2]);
        assert_eq!(faces, vec![[0, 1, 2]]);
    }

    #[test]
    fn short_edge_collapse() {
        // A square split into four triangles by a centre vertex 4, with a
        // sixth vertex 5 just 1 mm from the centre splitting one of them.
        let p = [
            [0.0, 0.0, 0.0],
            [0.1, 0.0, 0.0],
            [0.1, 0.1, 0.0],
            [0.0, 0.1, 0.0],
            [0.05, 0.05, 0.0],
            [0.05, 0.049, 0.0],
        ];
        let f = [
            [0, 1, 5],
            [1, 4, 5],
            [5, 4, 0],
            [1, 2, 4],
            [2, 3, 4],
            [3, 0, 4],
        ];
        let (kept, faces) = collapse_short_edges(&p, &f, 0.008);
        assert_eq!(kept.len(), 5);
        assert_eq!(faces.len(), 4);
        assert_eq!(edges(&faces).len(), 8);
        // Nothing to collapse: unchanged.
        let (kept, faces) = collapse_short_edges(&p, &f, 0.0005);
        assert_eq!((kept.len(), faces.len()), (6, 6));
    }
}
