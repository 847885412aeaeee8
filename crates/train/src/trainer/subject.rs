//! One training/evaluation subject made ready: the avatar reconstructed from the sequence's
//! input photo (its own fit: shape, pose, camera, masks, description τ), the animator, the
//! dynamic module's per-asset inputs, and the garment graph and boundary of the regularisers.

use avatar::backbone::projective::{ProjectiveBackbone, ProjectiveOptions};
use avatar::label::logistic::LogisticClassifier;
use avatar::pipeline::{reconstruct, PhotoInput};
use avatar::{Animator, AnimatorOptions, Avatar, CanonicalBody, SampleOptions};
use body::BodyModel;
use dynamics::{AssetFeatures, SemanticCode};

use crate::data::Sequence;
use crate::error::{Result, TrainError};
use crate::loss::graph::{BoundaryInfo, BoundaryParams, GarmentGraph};

/// Neighbours per garment Gaussian in the regularisers' graph (paper: K = 8).
pub const GRAPH_K: usize = 8;

/// A subject ready for training or evaluation.
pub struct PreparedSubject<'m> {
    /// Index of the sequence in the list it came from.
    pub index: usize,
    /// The reconstructed avatar (garments not yet continuity-initialised on disk; the
    /// animator applies it).
    pub avatar: Avatar,
    /// The animator of the full method.
    pub animator: Animator<'m>,
    /// The dynamic module's per-Gaussian inputs (garment Gaussians, animator order).
    pub features: AssetFeatures,
    /// The garment's semantic code.
    pub semantic: SemanticCode,
    /// K-NN graph over the canonical garment centres.
    pub graph: GarmentGraph,
    /// Outward directions from the body for the asymmetric boundary term.
    pub boundary: BoundaryInfo,
}

/// Reconstructs the avatar of `seq` from its input photo with `gaussians` Gaussians.
pub fn reconstruct_sequence(model: &BodyModel, seq: &Sequence, gaussians: usize) -> Result<Avatar> {
    let frame = seq.load_input()?;
    let (f, v) = seq.input;
    let camera = seq.camera(v, f)?;
    let photo = image::RgbImage::from_raw(
        frame.width,
        frame.height,
        frame
            .rgb
            .iter()
            .map(|&x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)
            .collect(),
    )
    .ok_or_else(|| TrainError::Invalid(format!("{}: input frame has a wrong size", seq.id)))?;
    let garment = frame
        .garment
        .clone()
        .unwrap_or_else(|| vec![0.0; frame.pixels()]);
    let backbone = ProjectiveBackbone {
        opts: ProjectiveOptions {
            sample: SampleOptions {
                count: gaussians,
                ..Default::default()
            },
            ..Default::default()
        },
    };
    let seg = vision::segment::ColorModelSegmenter::default();
    let classifier = LogisticClassifier::shipped()?;
    let rec = reconstruct(
        model,
        &PhotoInput {
            photo: &photo,
            person_mask: &frame.person,
            garment_mask: &garment,
            hair_mask: None,
            shape: seq.shape.clone(),
            pose0: &seq.poses[f],
            camera,
            description: Some(&seq.description),
        },
        &backbone,
        &seg,
        &classifier,
        &|_| {},
    )?;
    Ok(rec.avatar)
}

impl<'m> PreparedSubject<'m> {
    /// Prepares sequence `index` of `seqs` under the animator options `opts`.
    pub fn new(
        model: &'m BodyModel,
        index: usize,
        seq: &Sequence,
        gaussians: usize,
        opts: &AnimatorOptions,
    ) -> Result<PreparedSubject<'m>> {
        let avatar = reconstruct_sequence(model, seq, gaussians)?;
        Self::from_avatar(model, index, seq, avatar, opts)
    }

    /// As [`PreparedSubject::new`] from an already reconstructed avatar.
    pub fn from_avatar(
        model: &'m BodyModel,
        index: usize,
        seq: &Sequence,
        avatar: Avatar,
        opts: &AnimatorOptions,
    ) -> Result<PreparedSubject<'m>> {
        if avatar.garments.is_empty() {
            return Err(TrainError::Invalid(format!(
                "{}: the reconstructed avatar has no garment layer",
                seq.id
            )));
        }
        if avatar.garments.iter().all(|g| g.gaussians.is_empty()) {
            return Err(TrainError::Invalid(format!(
                "{}: the reconstructed avatar's garment layers hold no Gaussians, so there is \
                 nothing for the dynamic module to learn",
                seq.id
            )));
        }
        let animator = Animator::new(model, &avatar, opts)?;
        let features = AssetFeatures::from_animator(&animator)?;
        let semantic = SemanticCode::from_description(&seq.description);
        let nb = animator.len() - animator.num_garment();
        let centres = &animator.canonical_means()[nb..];
        let graph = GarmentGraph::new(centres, GRAPH_K)?;
        let body = CanonicalBody::new(model, &avatar.shape.to_params())?;
        let boundary = BoundaryInfo::from_body(centres, &body, &BoundaryParams::default())?;
        Ok(PreparedSubject {
            index,
            avatar,
            animator,
            features,
            semantic,
            graph,
            boundary,
        })
    }

    /// Number of garment Gaussians.
    pub fn num_garment(&self) -> usize {
        self.animator.num_garment()
    }
}
