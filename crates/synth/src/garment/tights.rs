//! Trousers, shorts and tops from the built-in body's `helper-tights` proxy:
//! the part cut at the waist, knees, ankles, neckline or sleeves, loosened by
//! an offset along its outward normals. Trousers and shorts are cut the way
//! real ones are: a higher front rise and extra ease where the body bends
//! (hips, seat, crotch, legs; see [`cut_ease`]).

use super::{copy_weights, nearest_body, topology, GarmentKind, GarmentMesh, GarmentParams};
use crate::canonical::{joint, SubjectBody};
use crate::error::{Result, SynthError};
use crate::vec3::{add, dot, scale, vertex_normals};

/// Edges of the helper mesh shorter than this (metres) are collapsed (tops).
pub const MIN_EDGE: f32 = 0.008;

/// Edges shorter than this (metres) are collapsed in trousers and shorts: the
/// crotch saddle the offset and the crotch ease squeeze together, whose short
/// edges the thighs strain far past any bound.
pub const MIN_EDGE_LOWER: f32 = 0.015;

/// How far above the tights' waist (metres) trousers and shorts are cut: the
/// tights' front waist sits 2 cm above the pelvis joint, where the thighs,
/// flexed 100 degrees in a squat, push into the belly and would drag the
/// waistband with them.
pub const RISE: f32 = 0.04;

/// Extra ease of trousers and shorts, metres: all round the hips and the
/// seat's upper part (fading out toward the waistband over [`WAIST_FADE`]).
pub const HIP_EASE: f32 = 0.015;
/// Further ease at the back of the hips (the seat, which stretches most when the hips flex).
pub const SEAT_EASE: f32 = 0.025;
/// Ease at the crotch (a crotch that does not hug the body).
pub const CROTCH_EASE: f32 = 0.012;
/// Ease of the legs from the knee down (straight legs rather than tights). 0: with 1.5 cm
/// (and 2 cm at the hips, 2.5 cm at the crotch) the strain was lower still, but the trousers
/// read as culottes in the photo and the avatar tests' trousers subject reconstructed at
/// 22 dB instead of 29 after refinement (crates/avatar/tests/labeling_synthetic.rs).
pub const LEG_EASE: f32 = 0.0;
/// Distance below the tights' waist over which the hip and seat ease fade in, metres.
pub const WAIST_FADE: f32 = 0.05;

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
    let lower = matches!(kind, GarmentKind::Trousers | GarmentKind::Shorts);
    let waist = pelvis + 0.7 * (spine1 - pelvis) + if lower { RISE } else { 0.0 };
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
    let extra = if lower {
        cut_ease(body, &da, &faces)
    } else {
        vec![0.0; da.len()]
    };
    let vertices: Vec<[f32; 3]> = da
        .iter()
        .zip(&normals)
        .zip(&extra)
        .map(|((&p, &n), &e)| add(p, scale(n, params.ease.max(0.0) + e)))
        .collect();
    // The outward offset shrinks the concave crotch saddle into slivers
    // (edges of 1-5 mm along the seam between the legs) that no cloth
    // resolution needs and that the thighs squeeze far past any strain
    // bound: merge them away.
    let min_edge = if lower { MIN_EDGE_LOWER } else { MIN_EDGE };
    let (kept, faces) = topology::collapse_short_edges(&vertices, &faces, min_edge);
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

/// Smooth step from 0 at `a` to 1 at `b` (either order).
fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The extra ease (metres, added to the garment's offset) of every vertex of
/// trousers or shorts at Da-pose positions `da` with `faces`: the slack a
/// tailor cuts in where the body bends. A squat flexes the hips by 100
/// degrees and stretches the skinned seat, crotch and groin by 30-300 %; cloth
/// cut to the standing body must stretch as much wherever it lies on them.
/// The ease is [`HIP_EASE`] around the hips (down to 6 cm below the hip
/// joints, tapering out over the next 14 cm), plus [`SEAT_EASE`] at the
/// back, both fading in over [`WAIST_FADE`] below the tights' waist;
/// [`CROTCH_EASE`] at the crotch (full within 3 cm of the body's midline,
/// gone at 8 cm, fading in from 2 to 8 cm below the hip joints); and
/// [`LEG_EASE`] from 10 cm below the hips growing to the knees. Three
/// neighbour-averaging passes smooth it.
pub fn cut_ease(body: &SubjectBody, da: &[[f32; 3]], faces: &[[u32; 3]]) -> Vec<f32> {
    let j = &body.da.joints;
    let p = j[joint::PELVIS];
    let hip = 0.5 * (j[joint::L_HIP][1] + j[joint::R_HIP][1]);
    let knee = j[joint::L_KNEE][1];
    let waist = p[1] + 0.7 * (j[joint::SPINE1][1] - p[1]);
    let mut e: Vec<f32> = da
        .iter()
        .map(|v| {
            let hips = smoothstep(hip - 0.2, hip - 0.06, v[1])
                * smoothstep(waist, waist - WAIST_FADE, v[1]);
            let back = smoothstep(0.02, -0.06, v[2] - p[2]);
            let crotch = (1.0 - smoothstep(0.03, 0.08, (v[0] - p[0]).abs()))
                * smoothstep(hip - 0.02, hip - 0.08, v[1]);
            let legs = 1.0 - smoothstep(knee, hip - 0.1, v[1]);
            hips * (HIP_EASE + SEAT_EASE * back) + CROTCH_EASE * crotch + LEG_EASE * legs
        })
        .collect();
    let edges = topology::edges(faces);
    for _ in 0..3 {
        let mut sum = e.clone();
        let mut count = vec![1.0f32; e.len()];
        for ed in &edges {
            let (a, b) = (ed[0] as usize, ed[1] as usize);
            sum[a] += e[b];
            sum[b] += e[a];
            count[a] += 1.0;
            count[b] += 1.0;
        }
        e = sum.iter().zip(&count).map(|(s, c)| s / c).collect();
    }
    e
}
