//! Filling body surface that a removed garment covered and the new garment does not: the
//! removed garment's Gaussians become body Gaussians on the surface (offset zero), coloured with
//! the target's skin (the median colour of its visible skin: arms, hands, face) or a fixed
//! underlayer colour, and skinned with the body model's own vertex weights.

use body::SkinWeights;

use crate::backbone::{dominant_vertex, vertex_groups};
use crate::canonical::CanonicalBody;
use crate::gaussians::AvatarGaussians;
use vision::parts::BodyPart;

/// Colour used when the target shows no skin at all.
pub const DEFAULT_SKIN: [f32; 3] = [0.80, 0.62, 0.52];

/// How to colour filled body surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FillColour {
    /// The target's own visible skin (median over its arm, hand and face Gaussians).
    Skin,
    /// A fixed underlayer colour (sRGB in [0, 1]).
    Fixed([f32; 3]),
}

/// The per-channel `q`-quantile of `cols`; None when empty.
fn quantile3(cols: &mut [[f32; 3]], q: f32) -> Option<[f32; 3]> {
    if cols.is_empty() {
        return None;
    }
    let m = ((cols.len() as f32 * q) as usize).min(cols.len() - 1);
    Some([0, 1, 2].map(|c| {
        let mut v: Vec<f32> = cols.iter().map(|x| x[c]).collect();
        v.select_nth_unstable_by(m, |a, b| a.total_cmp(b));
        v[m]
    }))
}

/// Share of the skin Gaussians darker, channel by channel, than the skin colour taken: the
/// upper quartile, the lit side. The hidden side of the arms is shaded by the photo's light
/// (`backbone::colour::ShadingFit`), so their median would mix in the shadow (on the synthetic
/// trousers subject it fell 0.44 from the true skin albedo, against 0.35 before the shading).
const SKIN_QUANTILE: f32 = 0.75;

/// The lit colour of the body layer's skin Gaussians (arms and hands first, then the face; the
/// per-channel [`SKIN_QUANTILE`]); None when there are none.
pub fn skin_colour(body: &CanonicalBody, layer: &AvatarGaussians) -> Option<[f32; 3]> {
    let groups = vertex_groups(body.model);
    let part = |i: usize| {
        let v = dominant_vertex(body.model, layer.anchor_face[i], layer.anchor_bary[i]);
        groups[v] / 3
    };
    for parts in [
        &[BodyPart::Arms as u8, BodyPart::Hands as u8][..],
        &[BodyPart::Face as u8][..],
    ] {
        let mut cols: Vec<[f32; 3]> = (0..layer.len())
            .filter(|&i| parts.contains(&part(i)))
            .map(|i| layer.base_colour(i))
            .collect();
        if cols.len() >= 8 {
            return quantile3(&mut cols, SKIN_QUANTILE);
        }
    }
    None
}

/// The body model's skinning weights at a surface point (barycentric blend of its vertices').
pub fn surface_skin(body: &CanonicalBody, face: u32, bary: [f32; 3]) -> Vec<(u16, f32)> {
    let mut w: Vec<(u16, f32)> = Vec::new();
    for (k, &v) in body.model.faces[face as usize].iter().enumerate() {
        for (j, x) in body.model.skin.influences(v as usize) {
            let x = x * bary[k];
            match w.iter_mut().find(|e| e.0 as usize == j) {
                Some(e) => e.1 += x,
                None => w.push((j as u16, x)),
            }
        }
    }
    w.retain(|e| e.1 > 1e-4);
    let s: f32 = w.iter().map(|e| e.1).sum();
    if s > 0.0 {
        w.iter_mut().for_each(|e| e.1 /= s);
    }
    w
}

/// Turns `g` (Gaussians of a removed garment, already selected) into body-surface Gaussians
/// with colour `colour`: offsets zeroed, higher SH bands cleared, opacity kept high, skin
/// weights from the body model at each anchor.
pub fn to_body_fill(
    body: &CanonicalBody,
    g: &AvatarGaussians,
    colour: [f32; 3],
) -> AvatarGaussians {
    let mut out = g.clone();
    let k3 = out.sh_k() * 3;
    let mut skin = SkinWeights {
        offsets: vec![0],
        joints: Vec::new(),
        weights: Vec::new(),
    };
    for i in 0..out.len() {
        out.offsets[i] = [0.0; 3];
        for v in &mut out.sh[i * k3 + 3..(i + 1) * k3] {
            *v = 0.0;
        }
        out.set_base_colour(i, colour);
        out.logit_opacities[i] = out.logit_opacities[i].max(3.0);
        for (j, w) in surface_skin(body, out.anchor_face[i], out.anchor_bary[i]) {
            skin.joints.push(j);
            skin.weights.push(w);
        }
        skin.offsets.push(skin.joints.len() as u32);
    }
    out.skin = skin;
    out
}
