//! Skirts and tube dresses: rings of vertices around the body's vertical axis,
//! following the canonical body's cross-sections (plus a clearance) down to
//! the widest point of the hips and hanging straight or flared below it.

use super::{nearest_body, GarmentKind, GarmentMesh, GarmentParams};
use crate::canonical::{joint, SubjectBody};
use crate::error::{Result, SynthError};
use std::f32::consts::TAU;

/// Vertices per ring.
pub const COLUMNS: usize = 64;
/// Target spacing of the rings in metres.
pub const RING_SPACING: f32 = 0.025;
/// Gap between body and garment at the waist/chest in metres.
const CLEARANCE: f32 = 0.012;

/// Heights (Da-pose y) of the top ring, the hem and the start of the flare.
pub fn heights(body: &SubjectBody, kind: GarmentKind, length: f32) -> (f32, f32, f32) {
    let pelvis = body.rest_joint(joint::PELVIS)[1];
    let spine1 = body.rest_joint(joint::SPINE1)[1];
    let shoulder = body.rest_joint(joint::L_SHOULDER)[1];
    let ankle = body.da.joints[joint::L_ANKLE][1];
    let top = match kind {
        GarmentKind::Dress => shoulder - 0.11,
        _ => pelvis + 0.7 * (spine1 - pelvis),
    };
    // Mini: a third of the way from the pelvis to the ankle; full: 6 cm above it.
    let leg = pelvis - (ankle + 0.06);
    let hem = pelvis - leg * (0.33 + 0.67 * length.clamp(0.0, 1.0));
    let flare_start = pelvis - 0.07;
    (top, hem, flare_start)
}

/// Polar radius profile of the body (arms excluded) at height `y` around the axis at depth `zc`.
fn body_profile(body: &SubjectBody, y: f32, zc: f32) -> Option<[f32; COLUMNS]> {
    let mut r = [f32::NAN; COLUMNS];
    let mut band = 0.012;
    for _ in 0..3 {
        for &v in &body.surface {
            let p = body.da.vertices[v as usize];
            if (p[1] - y).abs() > band || body.is_arm(v as usize) {
                continue;
            }
            let (dx, dz) = (p[0], p[2] - zc);
            let th = dx.atan2(dz).rem_euclid(TAU);
            let c = ((th / TAU * COLUMNS as f32).round() as usize) % COLUMNS;
            let rad = (dx * dx + dz * dz).sqrt();
            if r[c].is_nan() || rad > r[c] {
                r[c] = rad;
            }
        }
        if r.iter().filter(|x| !x.is_nan()).count() >= COLUMNS / 4 {
            break;
        }
        band *= 2.0;
    }
    let known: Vec<usize> = (0..COLUMNS).filter(|&c| !r[c].is_nan()).collect();
    if known.len() < 3 {
        return None;
    }
    // Fill gaps by circular linear interpolation between known columns.
    let mut out = r;
    for c in 0..COLUMNS {
        if !r[c].is_nan() {
            continue;
        }
        let next = known
            .iter()
            .copied()
            .find(|&k| k > c)
            .unwrap_or(known[0] + COLUMNS);
        let prev = known
            .iter()
            .rev()
            .copied()
            .find(|&k| k < c)
            .map_or(known[known.len() - 1] as isize - COLUMNS as isize, |k| {
                k as isize
            });
        let t = (c as isize - prev) as f32 / (next as isize - prev) as f32;
        let (a, b) = (
            r[prev.rem_euclid(COLUMNS as isize) as usize],
            r[next % COLUMNS],
        );
        out[c] = a + (b - a) * t;
    }
    // Smooth, never going inside the raw profile.
    for _ in 0..3 {
        let s = out;
        for c in 0..COLUMNS {
            let avg =
                0.25 * s[(c + COLUMNS - 1) % COLUMNS] + 0.5 * s[c] + 0.25 * s[(c + 1) % COLUMNS];
            out[c] = avg.max(if r[c].is_nan() { 0.0 } else { r[c] });
        }
    }
    Some(out)
}

/// Depth of the body's vertical axis at height `y` (midpoint of the torso's z extent).
fn axis_depth(body: &SubjectBody, y: f32) -> f32 {
    let (mut lo, mut hi) = (f32::MAX, f32::MIN);
    for &v in &body.surface {
        let p = body.da.vertices[v as usize];
        if (p[1] - y).abs() < 0.02 && p[0].abs() < 0.12 && !body.is_arm(v as usize) {
            lo = lo.min(p[2]);
            hi = hi.max(p[2]);
        }
    }
    if lo <= hi {
        0.5 * (lo + hi)
    } else {
        0.0
    }
}

/// Builds a skirt or dress.
pub fn build(body: &SubjectBody, kind: GarmentKind, params: &GarmentParams) -> Result<GarmentMesh> {
    let (top, hem, flare_start) = heights(body, kind, params.length);
    let rings = (((top - hem) / RING_SPACING).ceil() as usize).max(2) + 1;
    let zc_flare = axis_depth(body, flare_start);
    let mut vertices = Vec::with_capacity(rings * COLUMNS);
    let mut base = [0.0f32; COLUMNS];
    for i in 0..rings {
        let y = top + (hem - top) * i as f32 / (rings - 1) as f32;
        let below = y < flare_start;
        let zc = if below { zc_flare } else { axis_depth(body, y) };
        let prof = body_profile(body, y, zc).unwrap_or([0.0; COLUMNS]);
        for c in 0..COLUMNS {
            let r = prof[c] + CLEARANCE;
            base[c] = if below && i > 0 { base[c].max(r) } else { r };
        }
        let drop = (flare_start - y).max(0.0);
        for (c, b) in base.iter().enumerate() {
            let r = b + params.flare.max(0.0) * drop;
            let th = TAU * c as f32 / COLUMNS as f32;
            vertices.push([r * th.sin(), y, zc + r * th.cos()]);
        }
    }
    if vertices.iter().flatten().any(|x| !x.is_finite()) {
        return Err(SynthError::Invalid(format!(
            "{} mesh has non-finite vertices",
            kind.name()
        )));
    }
    let id = |i: usize, c: usize| (i * COLUMNS + c % COLUMNS) as u32;
    let mut faces = Vec::with_capacity((rings - 1) * COLUMNS * 2);
    for i in 0..rings - 1 {
        for c in 0..COLUMNS {
            let (a, b, d, e) = (id(i, c), id(i, c + 1), id(i + 1, c), id(i + 1, c + 1));
            // Alternate the diagonal so the mesh has no preferred shear direction.
            // Winding (a, d, b): (d - a) x (b - a) points outward.
            if (i + c) % 2 == 0 {
                faces.push([a, d, b]);
                faces.push([b, d, e]);
            } else {
                faces.push([a, d, e]);
                faces.push([a, e, b]);
            }
        }
    }
    let pinned = (0..vertices.len()).map(|v| v < COLUMNS).collect();
    let (body_vertex, skin) = nearest_body(body, &vertices);
    Ok(GarmentMesh {
        kind,
        vertices,
        faces,
        pinned,
        skin,
        body_vertex,
    })
}
