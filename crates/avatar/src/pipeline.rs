//! Photo (already parsed and fitted) to avatar: the projective backbone, the Garment Labeling
//! Module and the split into a body layer and a garment asset, with timings per stage.

use std::time::Instant;

use body::{BodyModel, Pose, ShapeParams};
use render::Camera;
use vision::describe::GarmentDescription;
use vision::segment::GarmentSegmenter;

use crate::asset::{Avatar, GarmentAsset};
use crate::backbone::colour::ColourSource;
use crate::backbone::import::ImportBackbone;
use crate::backbone::projective::{ProjectiveBackbone, ProjectiveDetails};
use crate::backbone::refine::RefineOptions;
use crate::backbone::{StaticAvatar, StaticBackbone, StaticInput};
use crate::canonical::{CanonicalBody, ShapeJson};
use crate::error::{AvatarError, Result};
use crate::label::{
    compute_cues, smooth_membership, split, Cues, GarmentClassifier, LabelInput, SmoothOptions,
    ViewCue, ETA_G,
};

/// The photo side of a reconstruction.
pub struct PhotoInput<'a> {
    /// The photo.
    pub photo: &'a image::RgbImage,
    /// Soft person mask, photo resolution.
    pub person_mask: &'a [f32],
    /// Garment mask of the photo in [0, 1] (from the segmentation).
    pub garment_mask: &'a [f32],
    /// Hair pixels of the photo (from the segmentation), if known (see
    /// [`StaticInput::hair_mask`]).
    pub hair_mask: Option<&'a [bool]>,
    /// Fitted shape.
    pub shape: ShapeParams,
    /// Fitted pose theta_0.
    pub pose0: &'a Pose,
    /// Fitted camera.
    pub camera: &'a Camera,
    /// Garment description tau; `None` for a person without a garment the front end found
    /// (the avatar is then body-only: every Gaussian in the body layer, no garment layer).
    pub description: Option<&'a GarmentDescription>,
}

/// Everything a reconstruction made, for saving and for debug pictures.
pub struct Reconstruction<'m> {
    /// The canonical body.
    pub body: CanonicalBody<'m>,
    /// The static avatar before the split.
    pub static_avatar: StaticAvatar,
    /// Backbone details (colour sources, offsets).
    pub details: ProjectiveDetails,
    /// Labelling cues.
    pub cues: Cues,
    /// The canonical front and back views.
    pub views: [ViewCue; 2],
    /// m_i per Gaussian.
    pub membership: Vec<f32>,
    /// Garment flag per Gaussian of the static avatar.
    pub is_garment: Vec<bool>,
    /// The split avatar.
    pub avatar: Avatar,
    /// (stage, seconds).
    pub timings: Vec<(String, f64)>,
}

/// A static backbone as the pipeline calls it: the avatar and its per-Gaussian details.
pub type BuildFn<'f> =
    dyn Fn(&CanonicalBody, &StaticInput) -> Result<(StaticAvatar, ProjectiveDetails)> + 'f;

/// Runs backbone (projective), labelling and split.
pub fn reconstruct<'m>(
    model: &'m BodyModel,
    inp: &PhotoInput,
    backbone: &ProjectiveBackbone,
    segmenter: &dyn GarmentSegmenter,
    classifier: &dyn GarmentClassifier,
    progress: &dyn Fn(&str),
) -> Result<Reconstruction<'m>> {
    progress("static avatar (projective backbone)");
    reconstruct_with(
        model,
        inp,
        &|b: &CanonicalBody, s: &StaticInput| backbone.build_detailed(b, s),
        segmenter,
        classifier,
        progress,
    )
}

/// Like [`reconstruct`] with an imported 3DGS avatar (PLY + the pose it was made in) as the
/// static backbone, optionally refined against the photo.
pub fn reconstruct_imported<'m>(
    model: &'m BodyModel,
    inp: &PhotoInput,
    import: &ImportBackbone,
    refine: &RefineOptions,
    segmenter: &dyn GarmentSegmenter,
    classifier: &dyn GarmentClassifier,
    progress: &dyn Fn(&str),
) -> Result<Reconstruction<'m>> {
    progress("static avatar (imported PLY)");
    reconstruct_with(
        model,
        inp,
        &|b: &CanonicalBody, s: &StaticInput| {
            let mut sa = import.build(b, s)?;
            if refine.steps > 0 {
                let rep = crate::backbone::refine::refine(b, &mut sa.gaussians, s, refine)?;
                sa.timings.push((
                    format!(
                        "refine {} steps ({:.2} -> {:.2} dB)",
                        refine.steps,
                        rep.psnr.first().copied().unwrap_or(f32::NAN),
                        rep.psnr.last().copied().unwrap_or(f32::NAN)
                    ),
                    rep.seconds,
                ));
            }
            let g = &sa.gaussians;
            let offset_len = (0..g.len())
                .map(|i| {
                    let n = b.normal(&g.anchor(i));
                    (0..3).map(|c| n[c] * g.offsets[i][c]).sum::<f32>()
                })
                .collect();
            let groups = crate::backbone::gaussian_groups(
                g,
                b.model,
                &crate::backbone::vertex_groups(b.model),
            );
            let sources = sa
                .visible
                .iter()
                .map(|&v| {
                    if v {
                        ColourSource::Seen
                    } else {
                        ColourSource::Nearest
                    }
                })
                .collect();
            let details = ProjectiveDetails {
                sources,
                offset_len,
                groups,
            };
            Ok((sa, details))
        },
        segmenter,
        classifier,
        progress,
    )
}

/// Runs `build` as the static backbone, then labelling and split.
pub fn reconstruct_with<'m>(
    model: &'m BodyModel,
    inp: &PhotoInput,
    build: &BuildFn,
    segmenter: &dyn GarmentSegmenter,
    classifier: &dyn GarmentClassifier,
    progress: &dyn Fn(&str),
) -> Result<Reconstruction<'m>> {
    let mut timings = Vec::new();
    let t = Instant::now();
    let body = CanonicalBody::new(model, &inp.shape)?;
    timings.push(("canonical body".to_string(), t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let (sa, details) = build(
        &body,
        &StaticInput {
            photo: inp.photo,
            person_mask: inp.person_mask,
            pose0: inp.pose0,
            camera: inp.camera,
            hair_mask: inp.hair_mask,
        },
    )?;
    timings.push(("static avatar".to_string(), t.elapsed().as_secs_f64()));
    if !sa.visible.iter().any(|&v| v) {
        return Err(AvatarError::Invalid(format!(
            "none of the {} Gaussians of the posed body is in view of the camera (is the person \
             behind it or outside the picture?)",
            sa.visible.len()
        )));
    }
    for (k, v) in &sa.timings {
        timings.push((format!("  {k}"), *v));
    }
    progress("garment labelling (image + canonical front/back cues)");
    let t = Instant::now();
    let (cues, views) = compute_cues(
        &body,
        &sa.gaussians,
        &LabelInput {
            garment_mask: inp.garment_mask,
            camera: inp.camera,
            pose0: inp.pose0,
            visible: &sa.visible,
            offset_len: &details.offset_len,
            view_height: 512,
        },
        segmenter,
    )?;
    // f_label, then the spatial clean-up over the canonical neighbour graph.
    let mut membership = smooth_membership(
        &sa.gaussians.canonical_means(&body),
        &classifier.predict(&cues),
        ETA_G,
        &SmoothOptions::default(),
    );
    // What lies outside the photo, beyond what it shows of its body part, is no garment the
    // photo shows: it stays in the body layer with its neutral fill.
    for (m, s) in membership.iter_mut().zip(&details.sources) {
        if *s == ColourSource::OutsidePhoto {
            *m = 0.0;
        }
    }
    let (bi, gi) = match inp.description {
        Some(_) => split(&membership, ETA_G),
        None => ((0..membership.len()).collect(), Vec::new()),
    };
    let mut is_garment = vec![false; membership.len()];
    gi.iter().for_each(|&i| is_garment[i] = true);
    timings.push(("labelling".to_string(), t.elapsed().as_secs_f64()));
    let avatar = Avatar {
        body_model: model.id.clone(),
        shape: ShapeJson::from_params(&inp.shape),
        pose0: inp.pose0.clone(),
        camera: Some(inp.camera.clone()),
        body: sa.gaussians.select(&bi),
        garments: inp
            .description
            .map(|d| GarmentAsset {
                name: "garment0".into(),
                gaussians: sa.gaussians.select(&gi),
                description: d.clone(),
                dynamics: None,
                continuity: None,
            })
            .into_iter()
            .collect(),
    };
    Ok(Reconstruction {
        body,
        static_avatar: sa,
        details,
        cues,
        views,
        membership,
        is_garment,
        avatar,
        timings,
    })
}
