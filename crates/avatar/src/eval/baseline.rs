//! The monolithic baseline with LHM's behaviour: one Gaussian layer (body and garment merged),
//! each Gaussian skinned with the weights of the body vertex nearest to its canonical centre,
//! no seam closing, no composition.

use body::SkinWeights;

use crate::asset::Avatar;
use crate::canonical::CanonicalBody;
use crate::error::Result;
use crate::gaussians::AvatarGaussians;
use common::grid::PointGrid;

/// Nearest-vertex skinning: row i is the skin row of the Da-pose vertex nearest to `means[i]`.
pub fn nearest_vertex_skin(body: &CanonicalBody, means: &[[f32; 3]]) -> SkinWeights {
    let verts = &body.da.vertices;
    let grid = PointGrid::new(verts, 0.02, |_| true);
    let mut out = SkinWeights {
        offsets: vec![0],
        joints: Vec::new(),
        weights: Vec::new(),
    };
    for &p in means {
        // Widen the search until something is found (Gaussians sit within centimetres).
        let mut hit = None;
        for rings in [2usize, 6, 20, 80] {
            hit = grid.nearest(verts, p, rings, |_| true);
            if hit.is_some() {
                break;
            }
        }
        let v = hit.map_or_else(
            || {
                (0..verts.len())
                    .min_by(|&a, &b| {
                        common::grid::dist2(verts[a], p)
                            .total_cmp(&common::grid::dist2(verts[b], p))
                    })
                    .unwrap_or(0)
            },
            |h| h.0,
        );
        for (j, w) in body.model.skin.influences(v) {
            out.joints.push(j as u16);
            out.weights.push(w);
        }
        out.offsets.push(out.joints.len() as u32);
    }
    out
}

/// The baseline's single layer: every Gaussian of `avatar` (body then garments, before any
/// continuity initialisation), re-skinned by [`nearest_vertex_skin`].
pub fn monolithic(body: &CanonicalBody, avatar: &Avatar) -> Result<AvatarGaussians> {
    let mut all = avatar.body.clone();
    for g in &avatar.garments {
        all.extend(&g.gaussians)?;
    }
    let means = all.canonical_means(body);
    all.skin = nearest_vertex_skin(body, &means);
    Ok(all)
}

/// The baseline as an [`Avatar`] with no garment layer: [`monolithic`]'s single layer as its
/// body, for animating and rendering the baseline through the same [`crate::Animator`]
/// (`forwardrobe animate --baseline`). Animate it with composition off (there is no junction).
pub fn monolithic_avatar(body: &CanonicalBody, avatar: &Avatar) -> Result<Avatar> {
    Ok(Avatar {
        body_model: avatar.body_model.clone(),
        shape: avatar.shape.clone(),
        pose0: avatar.pose0.clone(),
        camera: avatar.camera.clone(),
        body: monolithic(body, avatar)?,
        garments: Vec::new(),
    })
}
