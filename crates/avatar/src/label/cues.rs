//! Per-Gaussian cues and features of the Garment Labeling Module: m_img (Eq. 2-3), m_front and
//! m_back (canonical views), visibility in each, body part, height, colour and how close the
//! colour is to the garment's colour in the photo.

use rayon::prelude::*;

use crate::imaging::{bilinear1, Projector};

/// Number of features per Gaussian (see [`Features::row`]).
pub const NUM_FEATURES: usize = 20;

/// The cues of every Gaussian (structure of arrays).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Cues {
    /// Image cue m_img: the photo's garment mask at the posed, projected Gaussian.
    pub m_img: Vec<f32>,
    /// Seen by the photo's camera.
    pub vis_img: Vec<bool>,
    /// Front canonical view cue.
    pub m_front: Vec<f32>,
    /// Seen by the front view.
    pub vis_front: Vec<bool>,
    /// Back canonical view cue.
    pub m_back: Vec<f32>,
    /// Seen by the back view.
    pub vis_back: Vec<bool>,
    /// Body part (vision `BodyPart` as u8) of the anchor.
    pub part: Vec<u8>,
    /// Canonical height, 0 at the lowest and 1 at the highest Gaussian.
    pub height: Vec<f32>,
    /// Base colour.
    pub colour: Vec<[f32; 3]>,
    /// Colour affinity to the garment: 1 near the colours of seen garment Gaussians, 0 near the
    /// colours of seen non-garment ones.
    pub colour_affinity: Vec<f32>,
    /// Offset length along the normal (metres).
    pub offset: Vec<f32>,
}

/// m_img: sample the photo's garment mask (`w x h`, values in [0, 1]) at projected centres.
pub fn image_cue(proj: &Projector, posed: &[[f32; 3]], garment_mask: &[f32]) -> Vec<f32> {
    let (w, h) = (proj.width, proj.height);
    posed
        .par_iter()
        .with_min_len(4096)
        .map(|&p| match proj.project(p) {
            Some([x, y, _]) if x >= 0.0 && y >= 0.0 && x < w as f32 && y < h as f32 => {
                bilinear1(garment_mask, w, h, x, y)
            }
            _ => 0.0,
        })
        .collect()
}

/// Colour affinity: a nearest-mean vote between the mean colours of seen Gaussians with a
/// confident image cue (garment > 0.7, not garment < 0.3), mapped to [0, 1].
pub fn colour_affinity(colour: &[[f32; 3]], m_img: &[f32], vis: &[bool]) -> Vec<f32> {
    let (mut g, mut ng, mut b, mut nb) = ([0.0f64; 3], 0.0f64, [0.0f64; 3], 0.0f64);
    for i in 0..colour.len() {
        if !vis[i] {
            continue;
        }
        if m_img[i] > 0.7 {
            (0..3).for_each(|c| g[c] += colour[i][c] as f64);
            ng += 1.0;
        } else if m_img[i] < 0.3 {
            (0..3).for_each(|c| b[c] += colour[i][c] as f64);
            nb += 1.0;
        }
    }
    if ng < 1.0 || nb < 1.0 {
        return vec![0.5; colour.len()];
    }
    let gm: [f32; 3] = std::array::from_fn(|c| (g[c] / ng) as f32);
    let bm: [f32; 3] = std::array::from_fn(|c| (b[c] / nb) as f32);
    let d = |x: [f32; 3], m: [f32; 3]| ((0..3).map(|c| (x[c] - m[c]).powi(2)).sum::<f32>()).sqrt();
    colour
        .iter()
        .map(|&c| {
            let (dg, db) = (d(c, gm), d(c, bm));
            db / (dg + db + 1e-6)
        })
        .collect()
}

impl Cues {
    /// Number of Gaussians.
    pub fn len(&self) -> usize {
        self.m_img.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.m_img.is_empty()
    }

    /// The feature row of Gaussian `i` (length [`NUM_FEATURES`]): the three mask cues, their
    /// visibilities and visibility-gated products, 8 part indicators, height, colour affinity
    /// and offset.
    pub fn row(&self, i: usize) -> [f32; NUM_FEATURES] {
        let mut r = [0.0f32; NUM_FEATURES];
        let b = |x: bool| x as u8 as f32;
        r[0] = self.m_img[i];
        r[1] = self.m_front[i];
        r[2] = self.m_back[i];
        r[3] = b(self.vis_img[i]);
        r[4] = b(self.vis_front[i]);
        r[5] = b(self.vis_back[i]);
        r[6] = r[0] * r[3];
        r[7] = r[1] * r[4];
        r[8] = r[2] * r[5];
        let p = (self.part[i] as usize).min(7);
        r[9 + p] = 1.0;
        r[17] = self.height[i];
        r[18] = self.colour_affinity[i];
        r[19] = (self.offset[i] * 10.0).clamp(-1.0, 1.0);
        r
    }
}
