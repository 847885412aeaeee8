//! Per-Gaussian cues and features of the Garment Labeling Module: m_img (Eq. 2-3), m_front and
//! m_back (canonical views), visibility in each, body part, height, colour, how close the
//! colour is to the garment's colour in the photo, distance to the mid-plane and cues pooled
//! over the canonical neighbour graph.

use rayon::prelude::*;

use crate::imaging::{bilinear1, Projector};

/// Number of features per Gaussian (see [`Features::row`]).
pub const NUM_FEATURES: usize = 38;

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
    /// Signed distance of the canonical centre to the body's mid-plane, in half-widths of the
    /// hips (0 on the plane, about 1 at the outer hip).
    pub mid: Vec<f32>,
    /// Neighbourhood cues over the canonical kNN graph (see [`neighbourhood`]).
    pub nb: Vec<[f32; NB_CUES]>,
}

/// Number of neighbourhood cues per Gaussian.
pub const NB_CUES: usize = 5;

/// Neighbourhood cues of every Gaussian over `graph` (canonical kNN): mean m_img of the
/// photo-seen neighbours, the fraction of neighbours the photo sees, mean colour affinity,
/// mean visibility-weighted canonical-view cue, and m_img of photo-seen neighbours weighted by
/// colour similarity (labels spread only within similar colour).
pub fn neighbourhood(
    graph: &[Vec<u32>],
    m_img: &[f32],
    vis: &[bool],
    affinity: &[f32],
    view: &[f32],
    colour: &[[f32; 3]],
) -> Vec<[f32; NB_CUES]> {
    graph
        .par_iter()
        .enumerate()
        .with_min_len(1024)
        .map(|(i, nb)| {
            let (mut si, mut ni, mut sa, mut sv, mut sc, mut wc) =
                (0.0f32, 0.0f32, 0.0f32, 0.0f32, 0.0f32, 0.0f32);
            for j in nb.iter().map(|&j| j as usize).chain([i]) {
                if vis[j] {
                    si += m_img[j];
                    ni += 1.0;
                    let d2: f32 = (0..3).map(|c| (colour[i][c] - colour[j][c]).powi(2)).sum();
                    let w = (-d2 / (2.0 * 0.08 * 0.08)).exp();
                    sc += w * m_img[j];
                    wc += w;
                }
                sa += affinity[j];
                sv += view[j];
            }
            let n = (nb.len() + 1) as f32;
            [
                if ni > 0.0 { si / ni } else { 0.5 },
                ni / n,
                sa / n,
                sv / n,
                if wc > 1e-3 { sc / wc } else { 0.5 },
            ]
        })
        .collect()
}

/// The canonical-view cue weighed by visibility: the mean of the views that see the Gaussian,
/// 0.5 (no evidence) where neither does.
pub fn view_vote(m_front: f32, vis_front: bool, m_back: f32, vis_back: bool) -> f32 {
    let (wf, wb) = (vis_front as u8 as f32, vis_back as u8 as f32);
    if wf + wb == 0.0 {
        0.5
    } else {
        (wf * m_front + wb * m_back) / (wf + wb)
    }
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
    /// and offset (0-19); m_img where the photo does not see the Gaussian and on off-surface
    /// Gaussians (20-21); the neighbourhood cues and the visibility-weighted view vote
    /// (22-26); five height bands (27-31); distance to the mid-plane alone and on the legs,
    /// height on the legs, colour-similar neighbours' m_img, colour affinity times m_img and
    /// offset on the legs (32-37).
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
        // The image cue where the photo does not see the Gaussian, and on Gaussians the
        // silhouette fit moved off the surface (loose garment filling the silhouette).
        r[20] = r[0] * (1.0 - r[3]);
        r[21] = r[0] * (self.offset[i] * 50.0).clamp(0.0, 1.0);
        let nb = &self.nb[i];
        r[22] = nb[0];
        r[23] = nb[1];
        r[24] = nb[2];
        r[25] = nb[3];
        r[26] = view_vote(
            self.m_front[i],
            self.vis_front[i],
            self.m_back[i],
            self.vis_back[i],
        );
        // Height bands (non-monotone height priors: hem, knee, crotch, waist, chest).
        let h = self.height[i];
        for (k, c) in [0.15f32, 0.3, 0.45, 0.6, 0.75].iter().enumerate() {
            r[27 + k] = (-((h - c) / 0.08).powi(2)).exp();
        }
        let mid = self.mid[i].abs().min(2.0);
        let legs = r[9 + 6];
        r[32] = mid;
        r[33] = legs * mid;
        r[34] = legs * h;
        r[35] = nb[4];
        r[36] = r[18] * r[0];
        r[37] = legs * r[19];
        r
    }
}
