//! Garment continuity initialisation (paper Eq. 6-9), applied once when a garment asset is
//! built: for skirt-like garments, seam closing moves inner-thigh garment Gaussians toward the
//! canonical mid-plane ([`seam`]) and the skinning weights of every garment Gaussian are
//! re-queried from the diffused skinning field at 13 samples over its extent ([`requery`]).
//! Non-skirt-like garments keep their positions and weights. Which steps ran is recorded in the
//! asset ([`ContinuityRecord`], stored in the file header), so ablations can switch them off.

pub mod bridge;
pub mod requery;
pub mod seam;

use body::skinning_field::{cache_dir, field_for_body, FieldOptions, SkinningField};

use crate::asset::{Avatar, GarmentAsset};
pub use crate::asset::{ContinuityOptions, ContinuityRecord};
use crate::canonical::CanonicalBody;
use crate::error::{AvatarError, Result};

pub use requery::{blend_weights, requery_weights};
pub use seam::{close_seam, stretch_gaussian_x, SeamGeometry};

/// Bounds of the seam map's slope that the moved Gaussians' x-extent follows (beyond
/// [`bridge::MAX_CHILD_STRETCH`] it is covered by bridging copies, not by one stretch).
const MIN_STRETCH: f32 = 0.25;
/// See [`MIN_STRETCH`].
const MAX_STRETCH: f32 = 4.0;

/// Moves every garment Gaussian to its closed centre (`closed`, from `means`) and gives its
/// x-extent the seam map's slope there; where that slope would stretch it past
/// [`bridge::MAX_CHILD_STRETCH`] (or past [`bridge::MAX_CHILD_SIGMA_X`]), the Gaussian becomes
/// a row of copies along x ([`bridge::bridge`]) appended to `g`. Every moved Gaussian and copy
/// sinks toward the leg's centre depth ([`SeamGeometry::sink`]). Copies that would cross the
/// mid-plane are left out (the other leg's side covers it). Returns, for every Gaussian of the
/// grown `g`, its source centre (a copy's is its parent's) and its closed centre.
fn close_with_bridges(
    g: &mut crate::gaussians::AvatarGaussians,
    geom: &SeamGeometry,
    means: &[[f32; 3]],
    closed: &[[f32; 3]],
) -> Result<Closed> {
    let n = means.len();
    let mut sources = means.to_vec();
    let mut placed = closed.to_vec();
    let (mut parents, mut copies) = (Vec::new(), Vec::new());
    for i in 0..n {
        let k = geom.stretch(means[i]).clamp(MIN_STRETCH, MAX_STRETCH);
        let moved = closed[i] != means[i];
        if k == 1.0 && !moved {
            continue;
        }
        let plan = bridge::bridge(k, bridge::sigma_x(g.quats[i], g.log_scales[i]));
        let (q, s) = stretch_gaussian_x(g.quats[i], g.log_scales[i], plan.stretch);
        g.quats[i] = q;
        g.log_scales[i] = s;
        let side = means[i][0].signum();
        let mut first = true;
        for j in 0..plan.count {
            let mut p = closed[i];
            p[0] += plan.offset(j);
            // The copies that would reach or cross the mid-plane are left out; the one
            // pointing away from it is always kept.
            if plan.count > 1 && p[0] * side <= 0.0 {
                continue;
            }
            if moved {
                p = geom.sink(p);
            }
            if first {
                placed[i] = p;
                first = false;
            } else {
                parents.push(i);
                copies.push(p);
            }
        }
    }
    let extra = g.select(&parents);
    g.extend(&extra)?;
    for (&i, &p) in parents.iter().zip(&copies) {
        sources.push(means[i]);
        placed.push(p);
    }
    for (o, (a, b)) in g.offsets.iter_mut().zip(sources.iter().zip(&placed)) {
        for c in 0..3 {
            o[c] += b[c] - a[c];
        }
    }
    Ok(Closed { sources, placed })
}

/// Where [`close_with_bridges`] put a garment's Gaussians, one entry per Gaussian of the grown
/// garment.
struct Closed {
    /// The pre-closing centre (a bridging copy's is its parent's).
    sources: Vec<[f32; 3]>,
    /// The closed centre.
    placed: Vec<[f32; 3]>,
}

/// The diffused skinning field of `body`'s shape in the Da-pose, from the on-disk cache
/// (`body::skinning_field::cache_dir()`) when present, else built and cached.
pub fn skinning_field(body: &CanonicalBody) -> Result<SkinningField> {
    let dir = cache_dir();
    let (field, _) = field_for_body(
        body.model,
        &body.shape,
        &FieldOptions::default(),
        Some(&dir),
    )
    .map_err(AvatarError::from)?;
    Ok(field)
}

/// Applies the continuity initialisation to one garment in place: moves its canonical centres
/// (stored as offsets from the unchanged anchors) and replaces its skinning weights, as `opts`
/// and its description tau say; records what ran in `garment.continuity` and returns it.
/// `field` is needed only when re-query runs (skirt-like and switched on); pass `None` to have
/// it loaded from the cache. Errors when the garment was already initialised.
pub fn initialise_garment(
    body: &CanonicalBody,
    garment: &mut GarmentAsset,
    field: Option<&SkinningField>,
    opts: &ContinuityOptions,
) -> Result<ContinuityRecord> {
    if garment.continuity.is_some() {
        return Err(AvatarError::Invalid(format!(
            "garment {}: the continuity initialisation has already been applied",
            garment.name
        )));
    }
    let skirt_like = garment.description.skirt_like;
    let g = &mut garment.gaussians;
    let mut rec = ContinuityRecord {
        options: *opts,
        skirt_like,
        seam_closed: false,
        skin_requeried: false,
        moved: 0,
        max_shift: 0.0,
        bridged: 0,
    };
    if !skirt_like || g.is_empty() {
        garment.continuity = Some(rec.clone());
        return Ok(rec);
    }
    let means = g.canonical_means(body);
    let geom = SeamGeometry::new(body, &means);
    // `sources[i]`: the pre-closing centre of Gaussian i (a bridging copy's is its parent's).
    let (sources, closed) = if opts.seam_closing {
        let closed = close_seam(&geom, &means);
        let Closed {
            sources,
            placed: closed,
        } = close_with_bridges(g, &geom, &means, &closed)?;
        // Moved: the originals that left their place; the largest move counts the copies'
        // and the sink too.
        for (k, (a, b)) in sources.iter().zip(&closed).enumerate() {
            let len = common::grid::dist2(*a, *b).sqrt();
            if len > 0.0 {
                rec.moved += (k < means.len()) as usize;
                rec.max_shift = rec.max_shift.max(len);
            }
        }
        rec.bridged = sources.len() - means.len();
        rec.seam_closed = true;
        (sources, closed)
    } else {
        (means.clone(), means.clone())
    };
    if opts.skin_requery {
        let owned;
        let field = match field {
            Some(f) => f,
            None => {
                owned = skinning_field(body)?;
                &owned
            }
        };
        let queried = requery_weights(field, &closed, &g.quats, &g.log_scales)?;
        let b: Vec<f32> = field_share(body, &geom, &sources, &closed)
            .iter()
            .map(|x| x * MAX_FIELD_SHARE)
            .collect();
        g.skin = blend_weights(&g.skin, &queried, &b, body.model.num_joints())?;
        rec.skin_requeried = true;
    }
    garment.continuity = Some(rec.clone());
    Ok(rec)
}

/// Upper bound of the field's share in the blended weights (scales [`field_share`]). Measured
/// by `forwardrobe eval continuity --subjects 2 --motions kick` (BENCHMARKS.md "###
/// Continuity"): kick split of `full` at share 0.1 / 0.3 / 1.0 = 0.0009 / 0.0013 / 0.0041
/// (baseline 0.0098), garment PSNR 12.43 / 12.30 / 11.94 dB. Taken whole, the field's weights
/// (blurred across the 1.6 cm voxels between the thighs) drag the sheet between the legs apart.
pub const MAX_FIELD_SHARE: f32 = 0.1;

/// Distance from the Da-pose body surface below which a re-queried Gaussian keeps its surface
/// weights (m), and the distance over which it hands over to the field's.
const SURFACE_NEAR: f32 = 0.01;
/// See [`SURFACE_NEAR`].
const SURFACE_RAMP: f32 = 0.03;

/// How much of each garment Gaussian's re-queried weights comes from the field (the rest from
/// its surface weights): `max(gamma, ramp(distance of the closed centre from the body))`.
///
/// The diffused field is what makes the weights continuous between the legs and off the body,
/// but at the surface it is a blurred copy of the surface weights (trilinear over ~1.6 cm
/// voxels, f16, top-8; `body/tests/skinning_field_builtin.rs` measures 1-15 % total-variation
/// error there). Gaussians lying on the body (waist, upper skirt, outer thigh) therefore keep
/// their exact surface weights, the ones seam closing moved (gamma, 1 at the seam) and the
/// ones standing off the body (flare, hem, the closed gap) take the field's. The caller
/// scales the share by [`MAX_FIELD_SHARE`].
pub fn field_share(
    body: &CanonicalBody,
    geom: &SeamGeometry,
    means: &[[f32; 3]],
    closed: &[[f32; 3]],
) -> Vec<f32> {
    let verts = &body.da.vertices;
    let reach = SURFACE_NEAR + SURFACE_RAMP;
    let grid = common::grid::PointGrid::new(verts, reach, |_| true);
    means
        .iter()
        .zip(closed)
        .map(|(&p, &q)| {
            let d = grid
                .nearest(verts, q, 1, |_| true)
                .map_or(f32::INFINITY, |h| common::grid::dist2(verts[h.0], q).sqrt());
            let t = ((d - SURFACE_NEAR) / SURFACE_RAMP).clamp(0.0, 1.0);
            let ramp = t * t * (3.0 - 2.0 * t);
            geom.gamma(p).max(ramp)
        })
        .collect()
}

/// [`initialise_garment`] for every garment of `avatar` not yet initialised (the field is loaded
/// once, only when needed). Returns one record per garment, `None` for those left alone.
pub fn initialise_avatar(
    avatar: &mut Avatar,
    body: &CanonicalBody,
    opts: &ContinuityOptions,
) -> Result<Vec<Option<ContinuityRecord>>> {
    let need_field = opts.skin_requery
        && avatar
            .garments
            .iter()
            .any(|g| g.continuity.is_none() && g.description.skirt_like && !g.gaussians.is_empty());
    let field = if need_field {
        Some(skinning_field(body)?)
    } else {
        None
    };
    let mut out = Vec::new();
    for g in &mut avatar.garments {
        if g.continuity.is_some() {
            out.push(None);
        } else {
            out.push(Some(initialise_garment(body, g, field.as_ref(), opts)?));
        }
    }
    Ok(out)
}
