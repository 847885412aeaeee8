//! The Garment Labeling Module (Eq. 2-5): per-Gaussian cues from the photo's garment mask and
//! from segmented canonical front/back renders, a classifier f_label giving m_i, and the split
//! at eta_g into body layer G^b and garment layer G^g.

pub mod cues;
pub mod logistic;
pub mod rule;
pub mod views;

use render::Camera;
use vision::segment::GarmentSegmenter;

use crate::canonical::CanonicalBody;
use crate::error::{AvatarError, Result};
use crate::gaussians::AvatarGaussians;
use crate::imaging::Projector;
pub use cues::Cues;
pub use views::ViewCue;

/// The garment membership threshold eta_g of Eq. 5.
pub const ETA_G: f32 = 0.5;

/// A classifier f_label: cues to memberships m_i in [0, 1].
pub trait GarmentClassifier {
    /// m_i for every Gaussian.
    fn predict(&self, cues: &Cues) -> Vec<f32>;
}

/// What the labelling needs from the photo side.
pub struct LabelInput<'a> {
    /// The photo's garment mask in [0, 1], photo resolution.
    pub garment_mask: &'a [f32],
    /// The photo's camera.
    pub camera: &'a Camera,
    /// theta_0.
    pub pose0: &'a body::Pose,
    /// Per Gaussian: seen by the photo (from the backbone).
    pub visible: &'a [bool],
    /// Per Gaussian: offset length (metres).
    pub offset_len: &'a [f32],
    /// Height of the canonical renders in pixels.
    pub view_height: u32,
}

/// Cues of every Gaussian and the two canonical views they came from.
pub fn compute_cues(
    body: &CanonicalBody,
    g: &AvatarGaussians,
    inp: &LabelInput,
    segmenter: &dyn GarmentSegmenter,
) -> Result<(Cues, [ViewCue; 2])> {
    let n = g.len();
    if inp.visible.len() != n || inp.offset_len.len() != n {
        return Err(AvatarError::Invalid(format!(
            "labelling: {n} Gaussians but {} visibility and {} offset values",
            inp.visible.len(),
            inp.offset_len.len()
        )));
    }
    let (w, h) = (inp.camera.width as usize, inp.camera.height as usize);
    if inp.garment_mask.len() != w * h {
        return Err(AvatarError::Invalid(format!(
            "labelling: garment mask has {} values, the {w}x{h} camera needs {}",
            inp.garment_mask.len(),
            w * h
        )));
    }
    let transforms = body.transforms_to(inp.pose0)?;
    let (posed, _) = g.posed_cloud(body, &transforms)?;
    let m_img = cues::image_cue(&Projector::new(inp.camera), &posed.means, inp.garment_mask);
    let cloud = g.canonical_cloud(body);
    let front = views::view_cue(
        body,
        &cloud,
        views::canonical_camera(body, false, inp.view_height)?,
        segmenter,
    )?;
    let back = views::view_cue(
        body,
        &cloud,
        views::canonical_camera(body, true, inp.view_height)?,
        segmenter,
    )?;
    let vparts = vision::parts::vertex_parts(body.model);
    let part: Vec<u8> = (0..n)
        .map(|i| {
            vparts[crate::backbone::dominant_vertex(body.model, g.anchor_face[i], g.anchor_bary[i])]
                as u8
        })
        .collect();
    let ys: Vec<f32> = cloud.means.iter().map(|p| p[1]).collect();
    let (lo, hi) = ys.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |a, &y| {
        (a.0.min(y), a.1.max(y))
    });
    let height = ys.iter().map(|y| (y - lo) / (hi - lo).max(1e-6)).collect();
    let colour: Vec<[f32; 3]> = (0..n).map(|i| g.base_colour(i)).collect();
    let colour_affinity = cues::colour_affinity(&colour, &m_img, inp.visible);
    let c = Cues {
        m_img,
        vis_img: inp.visible.to_vec(),
        m_front: front.mask.clone(),
        vis_front: front.visible.clone(),
        m_back: back.mask.clone(),
        vis_back: back.visible.clone(),
        part,
        height,
        colour,
        colour_affinity,
        offset: inp.offset_len.to_vec(),
    };
    Ok((c, [front, back]))
}

/// Eq. 5: indices of the body layer (m_i <= eta) and of the garment layer (m_i > eta).
pub fn split(membership: &[f32], eta: f32) -> (Vec<usize>, Vec<usize>) {
    (0..membership.len()).partition(|&i| membership[i] <= eta)
}

/// Per-Gaussian accuracy and garment IoU of predicted vs true labels.
pub fn label_scores(pred: &[bool], truth: &[bool]) -> (f32, f32) {
    let n = pred.len().min(truth.len());
    let correct = (0..n).filter(|&i| pred[i] == truth[i]).count();
    let inter = (0..n).filter(|&i| pred[i] && truth[i]).count();
    let uni = (0..n).filter(|&i| pred[i] || truth[i]).count();
    (
        correct as f32 / n.max(1) as f32,
        if uni == 0 {
            1.0
        } else {
            inter as f32 / uni as f32
        },
    )
}
