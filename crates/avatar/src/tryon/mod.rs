//! 3D virtual try-on: the target avatar's garment Gaussians are removed and a source garment is
//! inserted through the shared canonical anchors. The anchors (face + barycentrics on the one
//! body template) are re-evaluated on the target's canonical body, so the garment follows the
//! target's shape; each offset and rotation is carried from the source's local surface frame
//! into the target's, so offsets stand off along the target's normals. The garment keeps its
//! appearance, skinning, z_i and dynamic-module reference; the target keeps its body layer,
//! theta_0 and camera. Body surface the removed garment covered and the new one does not is
//! filled ([`fill`]), and body Gaussians that carried the removed garment's look are made body
//! surface too ([`residue`]).

pub mod fill;
pub mod residue;
pub mod slot;

use body::BodyModel;
use glam::{Mat3, Quat, Vec3};

use crate::asset::{Avatar, GarmentAsset};
use crate::canonical::{CanonicalBody, ShapeJson};
use crate::error::{AvatarError, Result};
use crate::gaussians::AvatarGaussians;
use common::grid::PointGrid;
pub use fill::FillColour;
pub use residue::ResidueOptions;
pub use slot::Slot;

/// Options of a try-on.
#[derive(Clone, Debug, PartialEq)]
pub struct TryOnOptions {
    /// Colour of exposed body surface.
    pub fill: FillColour,
    /// Names of the target's garment layers to remove (None: all of them).
    pub remove: Option<Vec<String>>,
    /// A removed-garment point counts as covered when a new-garment anchor lies this close
    /// (metres, canonical target body).
    pub cover_radius: f32,
    /// How the removed garment's residue in the body layer is found (None: left as it is).
    pub residue: Option<ResidueOptions>,
    /// With `remove` None: a target layer that dresses both halves of the body (the labelling
    /// merges a top and a skirt into one) loses only the half the new garment dresses
    /// ([`slot`]); false removes every layer whole.
    pub split_at_waist: bool,
}

impl Default for TryOnOptions {
    fn default() -> Self {
        TryOnOptions {
            fill: FillColour::Skin,
            remove: None,
            cover_radius: 0.03,
            residue: Some(ResidueOptions::default()),
            split_at_waist: true,
        }
    }
}

/// What a try-on did.
#[derive(Clone, Debug, PartialEq)]
pub struct TryOnReport {
    /// Garment layers removed from the target.
    pub removed_layers: Vec<String>,
    /// Their Gaussians.
    pub removed_gaussians: usize,
    /// Removed Gaussians turned into body fill (exposed surface).
    pub filled: usize,
    /// Body Gaussians that carried the removed garment's look, turned into body fill too.
    pub residue: usize,
    /// Target layers split at the waist: (the kept half's layer name, its Gaussians).
    pub split: Vec<(String, usize)>,
    /// The fill colour used.
    pub fill_colour: [f32; 3],
    /// Gaussians of the inserted garment.
    pub inserted: usize,
}

/// The garment `g` made on `src`'s shape, carried onto `dst`'s shape: same anchors, offsets and
/// rotations moved from the source's face frame to the target's.
pub fn retarget_garment(
    g: &AvatarGaussians,
    src: &CanonicalBody,
    dst: &CanonicalBody,
) -> AvatarGaussians {
    let mut out = g.clone();
    for i in 0..g.len() {
        let f = g.anchor_face[i];
        let (fs, fd) = (src.face_frame(f), dst.face_frame(f));
        let r: Mat3 = fd * fs.transpose();
        let o = r * Vec3::from(g.offsets[i]);
        out.offsets[i] = o.to_array();
        let q = g.quats[i];
        let q0 = Quat::from_xyzw(q[1], q[2], q[3], q[0]).normalize();
        let qq = (Quat::from_mat3(&r) * q0).normalize();
        out.quats[i] = [qq.w, qq.x, qq.y, qq.z];
    }
    out
}

/// Dresses `target` in `garment` (made on a body of shape `garment_shape`, same body model).
/// Errors when the avatar was made for another body model or the garment is empty.
pub fn try_on(
    model: &BodyModel,
    target: &Avatar,
    garment: &GarmentAsset,
    garment_shape: &ShapeJson,
    opts: &TryOnOptions,
) -> Result<(Avatar, TryOnReport)> {
    if target.body_model != model.id {
        return Err(AvatarError::Invalid(format!(
            "try-on: the target avatar is for body model {:?}, the loaded model is {:?}",
            target.body_model, model.id
        )));
    }
    if garment.gaussians.is_empty() {
        return Err(AvatarError::Invalid(format!(
            "try-on: garment {:?} has no Gaussians",
            garment.name
        )));
    }
    if !(opts.cover_radius > 0.0) {
        return Err(AvatarError::Invalid(
            "try-on: cover radius must be positive".into(),
        ));
    }
    let src = CanonicalBody::new(model, &garment_shape.to_params())?;
    let dst = CanonicalBody::new(model, &target.shape.to_params())?;
    let mut new_g = retarget_garment(&garment.gaussians, &src, &dst);
    // Weights that came from the source's diffused field are re-queried from the target's.
    if garment
        .continuity
        .as_ref()
        .is_some_and(|r| r.skin_requeried)
    {
        let field = crate::continuity::skinning_field(&dst)?;
        let means = new_g.canonical_means(&dst);
        new_g.skin =
            crate::continuity::requery_weights(&field, &means, &new_g.quats, &new_g.log_scales)?;
    }

    if let Some(names) = &opts.remove {
        for n in names {
            if !target.garments.iter().any(|g| &g.name == n) {
                return Err(AvatarError::Invalid(format!(
                    "try-on: the target has no garment layer {n:?}"
                )));
            }
        }
    }
    let (removed, kept, split) = choose_removed(&dst, target, garment, opts);
    let skin = fill::skin_colour(&dst, &target.body).unwrap_or(fill::DEFAULT_SKIN);
    let fill_colour = match opts.fill {
        FillColour::Fixed(c) => c,
        FillColour::Skin => skin,
    };

    // Exposed: removed-garment Gaussians whose anchor has no new-garment anchor nearby.
    let new_anchors = new_g.anchors(&dst);
    let grid = PointGrid::new(&new_anchors, opts.cover_radius, |_| true);
    let r2 = opts.cover_radius * opts.cover_radius;
    let (mut body, residue_n) = match &opts.residue {
        Some(ro) => without_residue(&dst, &target.body, &removed, skin, fill_colour, ro)?,
        None => (target.body.clone(), 0),
    };
    let mut removed_n = 0;
    let mut filled = 0;
    for g in &removed {
        removed_n += g.gaussians.len();
        let anchors = g.gaussians.anchors(&dst);
        let exposed: Vec<usize> = (0..g.gaussians.len())
            .filter(|&i| {
                grid.nearest(&new_anchors, anchors[i], 1, |_| true)
                    .is_none_or(|(_, d)| d > r2)
            })
            .collect();
        filled += exposed.len();
        let mut fill_g = fill::to_body_fill(&dst, &g.gaussians.select(&exposed), fill_colour);
        // The body layer's SH degree and z_i size rule.
        fill_g = match_layout(fill_g, body.sh_degree, body.feature_dim);
        body.extend(&fill_g)?;
    }

    let mut name = garment.name.clone();
    let taken: Vec<&str> = kept.iter().map(|g| g.name.as_str()).collect();
    let mut k = 0;
    while taken.contains(&name.as_str()) || name == "body" {
        name = format!("garment{k}");
        k += 1;
    }
    let mut garments: Vec<GarmentAsset> = kept;
    garments.push(GarmentAsset {
        name,
        gaussians: new_g,
        description: garment.description.clone(),
        dynamics: garment.dynamics.clone(),
        continuity: garment.continuity.clone(),
    });
    let report = TryOnReport {
        removed_layers: removed.iter().map(|g| g.name.clone()).collect(),
        removed_gaussians: removed_n,
        filled,
        residue: residue_n,
        split,
        fill_colour,
        inserted: garment.gaussians.len(),
    };
    Ok((
        Avatar {
            body_model: target.body_model.clone(),
            shape: target.shape.clone(),
            pose0: target.pose0.clone(),
            camera: target.camera.clone(),
            body,
            garments,
        },
        report,
    ))
}

/// A kept half smaller than this share of its layer (or [`MIN_KEPT`]) is label noise, not a
/// garment: the layer goes whole.
const MIN_KEPT_SHARE: f32 = 0.1;
/// Fewest Gaussians of a kept half.
const MIN_KEPT: usize = 200;

/// The target's garments split into those (or the halves of them) the try-on of `garment`
/// removes and those it keeps, and the layers kept in part (name, Gaussians).
fn choose_removed(
    dst: &CanonicalBody,
    target: &Avatar,
    garment: &GarmentAsset,
    opts: &TryOnOptions,
) -> (Vec<GarmentAsset>, Vec<GarmentAsset>, Vec<(String, usize)>) {
    let (mut removed, mut kept, mut split) = (Vec::new(), Vec::new(), Vec::new());
    let new_slot = slot::slot_of(&garment.description.category);
    for g in &target.garments {
        let named = match &opts.remove {
            None => true,
            Some(names) => names.contains(&g.name),
        };
        if !named {
            kept.push(g.clone());
            continue;
        }
        let own_slot = slot::slot_of(&g.description.category);
        if opts.remove.is_some()
            || !opts.split_at_waist
            || new_slot == Slot::Whole
            || own_slot == Slot::Whole
        {
            removed.push(g.clone());
            continue;
        }
        if own_slot != new_slot {
            // A layer of its own for the other half (a top under new trousers): kept whole.
            kept.push(g.clone());
            continue;
        }
        // Described as what the new garment dresses, it may still hold the other half too
        // (a top merged into a skirt's layer): split at the waist.
        let (upper, lower, _) = slot::split_at_waist(dst, &g.gaussians);
        let (gone, stay, stay_slot) = match new_slot {
            Slot::Lower => (lower, upper, Slot::Upper),
            _ => (upper, lower, Slot::Lower),
        };
        let big = stay.len() >= MIN_KEPT
            && stay.len() as f32 >= MIN_KEPT_SHARE * g.gaussians.len() as f32;
        if !big {
            // What lies in the other half is label noise: the layer goes whole.
            removed.push(g.clone());
            continue;
        }
        if gone.is_empty() {
            // All of it dresses the other half (a top under new trousers): kept whole.
            kept.push(g.clone());
            continue;
        }
        let half = |idx: &[usize], slot: Slot, name: String| GarmentAsset {
            name,
            gaussians: g.gaussians.select(idx),
            description: if slot == own_slot {
                g.description.clone()
            } else {
                half_description(&g.description, slot)
            },
            dynamics: g.dynamics.clone(),
            continuity: g.continuity.clone(),
        };
        let suffix = if stay_slot == Slot::Upper {
            "upper"
        } else {
            "lower"
        };
        let stay_name = format!("{}_{suffix}", g.name);
        split.push((stay_name.clone(), stay.len()));
        removed.push(half(&gone, new_slot, g.name.clone()));
        kept.push(half(&stay, stay_slot, stay_name));
    }
    (removed, kept, split)
}

/// The description of the half of a layer described by `d` that dresses `slot` (the other
/// half of what `d` describes): a generic top or lower garment in `d`'s colours.
fn half_description(
    d: &vision::describe::GarmentDescription,
    slot: Slot,
) -> vision::describe::GarmentDescription {
    let category = if slot == Slot::Upper { "top" } else { "other" };
    vision::describe::GarmentDescription {
        category: category.into(),
        skirt_like: false,
        length: None,
        source: format!("{} (split at the waist by try-on)", d.source),
        ..d.clone()
    }
}

/// `body` with the residue of the `removed` garments ([`residue`]) made body surface coloured
/// `fill_colour` (moved to the end of the layer), and how many Gaussians that was. `skin` is the
/// target's skin, against which garment-like colours are told.
fn without_residue(
    dst: &CanonicalBody,
    body: &AvatarGaussians,
    removed: &[GarmentAsset],
    skin: [f32; 3],
    fill_colour: [f32; 3],
    opts: &ResidueOptions,
) -> Result<(AvatarGaussians, usize)> {
    let mut g = LayerData::default();
    for r in removed {
        g.append(LayerData::of(dst, &r.gaussians));
    }
    let b = LayerData::of(dst, body);
    // Ascending and each once (`find_residue`'s contract).
    let found = residue::find_residue(&b.look(), &g.look(), skin, opts);
    if found.is_empty() {
        return Ok((body.clone(), 0));
    }
    let mut is_residue = vec![false; body.len()];
    found.iter().for_each(|&i| is_residue[i] = true);
    let kept: Vec<usize> = (0..body.len()).filter(|&i| !is_residue[i]).collect();
    let mut out = body.select(&kept);
    let surface = fill::to_body_fill(dst, &body.select(&found), fill_colour);
    out.extend(&match_layout(surface, body.sh_degree, body.feature_dim))?;
    Ok((out, found.len()))
}

/// The body-layer Gaussians of `avatar` (indices, ascending) that carry the look of its garment
/// layer `k` ([`residue::find_residue`] with the default options, against the avatar's own
/// skin): what a recolouring of that garment must move too. `body` is the avatar's canonical
/// body; empty for a layer that is not there.
pub fn garment_residue(body: &CanonicalBody, avatar: &Avatar, k: usize) -> Vec<usize> {
    let Some(garment) = avatar.garments.get(k) else {
        return Vec::new();
    };
    let skin = fill::skin_colour(body, &avatar.body).unwrap_or(fill::DEFAULT_SKIN);
    let b = LayerData::of(body, &avatar.body);
    let g = LayerData::of(body, &garment.gaussians);
    residue::find_residue(&b.look(), &g.look(), skin, &ResidueOptions::default())
}

/// What [`residue::find_residue`] needs of one layer, computed on `dst`.
#[derive(Default)]
struct LayerData {
    anchors: Vec<[f32; 3]>,
    centres: Vec<[f32; 3]>,
    colours: Vec<[f32; 3]>,
    offset_len: Vec<f32>,
    part: Vec<u8>,
}

impl LayerData {
    fn of(dst: &CanonicalBody, g: &AvatarGaussians) -> LayerData {
        LayerData {
            anchors: g.anchors(dst),
            centres: g.canonical_means(dst),
            colours: (0..g.len()).map(|i| g.base_colour(i)).collect(),
            offset_len: g.offsets.iter().map(|o| Vec3::from(*o).length()).collect(),
            part: crate::backbone::gaussian_parts(g, dst.model),
        }
    }

    fn append(&mut self, mut o: LayerData) {
        self.anchors.append(&mut o.anchors);
        self.centres.append(&mut o.centres);
        self.colours.append(&mut o.colours);
        self.offset_len.append(&mut o.offset_len);
        self.part.append(&mut o.part);
    }

    fn look(&self) -> residue::LayerLook<'_> {
        residue::LayerLook {
            anchors: &self.anchors,
            centres: &self.centres,
            colours: &self.colours,
            offset_len: &self.offset_len,
            part: &self.part,
        }
    }
}

/// `g` with SH degree `deg` (bands added as zero or dropped) and z_i of size `dim` (zeros).
pub fn match_layout(mut g: AvatarGaussians, deg: u32, dim: usize) -> AvatarGaussians {
    if g.sh_degree != deg {
        let (k_old, k_new) = (g.sh_k(), ((deg + 1) * (deg + 1)) as usize);
        let mut sh = vec![0.0f32; g.len() * k_new * 3];
        for i in 0..g.len() {
            let k = k_old.min(k_new) * 3;
            sh[i * k_new * 3..i * k_new * 3 + k]
                .copy_from_slice(&g.sh[i * k_old * 3..i * k_old * 3 + k]);
        }
        g.sh = sh;
        g.sh_degree = deg;
    }
    if g.feature_dim != dim {
        g.features = vec![0.0; g.len() * dim];
        g.feature_dim = dim;
    }
    g
}
