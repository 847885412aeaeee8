//! Trousers, shorts and tops from the built-in body's `helper-tights` proxy:
//! the part cut at the waist, knees, ankles, neckline or sleeves, loosened by
//! an offset along its outward normals.

use super::{copy_weights, nearest_body, topology, GarmentKind, GarmentMesh, GarmentParams};
use crate::canonical::{joint, SubjectBody};
use crate::error::{Result, SynthError};
use crate::vec3::{add, dot, scale, vertex_normals};

/// Edges of the helper mesh shorter than this (metres) are collapsed.
pub const MIN_EDGE: f32 = 0.008;

/// Builds trousers, shorts or a top.
pub fn build(body: &SubjectBody, kind: GarmentKind, params: &GarmentParams) -> Result<GarmentMesh> {
    let part = body
        .model
        .part("helper-tights")
        .ok_or_else(|| SynthError::Invalid("the body model has no 'helper-tights' part".into()))?;
    let rest = &body.shaped.vertices;
    let pelvis = body.rest_joint(joint::PELVIS)[1];
    let spine1 = body.rest_joint(joint::SPINE1)[1];
    let knee = body.rest_joint(joint::L_KNEE)[1];
    let ankle = body.rest_joint(joint::L_ANKLE)[1];
    let neck = body.rest_joint(joint::NECK)[1];
    let shoulder_x = body.rest_joint(joint::L_SHOULDER)[0];
    let waist = pelvis + 0.7 * (spine1 - pelvis);
    let (lo, hi, sleeve) = match kind {
        GarmentKind::Trousers => (ankle + 0.05, waist, f32::INFINITY),
        GarmentKind::Shorts => (knee + 0.12 * (pelvis - knee), waist, f32::INFINITY),
        GarmentKind::Top => (pelvis - 0.02, neck - 0.02, shoulder_x + 0.12),
        _ => {
            return Err(SynthError::Invalid(format!(
                "{} is not built from the tights",
                kind.name()
            )))
        }
    };
    let keep = |v: u32| {
        let p = rest[v as usize];
        p[1] >= lo && p[1] <= hi && p[0].abs() <= sleeve
    };
    let (src, faces) = topology::extract(&part.faces, rest.len(), keep, 50);
    if faces.is_empty() {
        return Err(SynthError::Invalid(format!(
            "{}: the tights cut left no faces",
            kind.name()
        )));
    }
    let da: Vec<[f32; 3]> = src.iter().map(|&v| body.da.vertices[v as usize]).collect();
    let mut faces = faces;
    let mut normals = vertex_normals(&da, &faces);
    // Orient outward: most normals must point away from the nearest body vertex's joint side.
    let (near, _) = nearest_body(body, &da);
    let bn = vertex_normals(&body.da.vertices, &body.model.faces);
    let agree: f32 = (0..da.len())
        .map(|i| dot(normals[i], bn[near[i] as usize]).signum())
        .sum();
    if agree < 0.0 {
        for f in &mut faces {
            f.swap(1, 2);
        }
        normals.iter_mut().for_each(|n| *n = scale(*n, -1.0));
    }
    let vertices: Vec<[f32; 3]> = da
        .iter()
        .zip(&normals)
        .map(|(&p, &n)| add(p, scale(n, params.ease.max(0.0))))
        .collect();
    // The outward offset shrinks the concave crotch saddle into slivers
    // (edges of 1-5 mm along the seam between the legs) that no cloth
    // resolution needs and that the thighs squeeze far past any strain
    // bound: merge them away.
    let (kept, faces) = topology::collapse_short_edges(&vertices, &faces, MIN_EDGE);
    let src: Vec<u32> = kept.iter().map(|&k| src[k as usize]).collect();
    let vertices: Vec<[f32; 3]> = kept.iter().map(|&k| vertices[k as usize]).collect();
    let boundary = topology::boundary_vertices(&faces, vertices.len());
    let pinned: Vec<bool> = (0..vertices.len())
        .map(|i| {
            let y = rest[src[i] as usize][1];
            boundary[i]
                && match kind {
                    GarmentKind::Top => {
                        y > neck - 0.07 && rest[src[i] as usize][0].abs() < shoulder_x
                    }
                    _ => y > waist - 0.03,
                }
        })
        .collect();
    let (body_vertex, _) = nearest_body(body, &vertices);
    Ok(GarmentMesh {
        kind,
        vertices,
        faces,
        pinned,
        skin: copy_weights(&body.model.skin, &src),
        body_vertex,
    })
}
