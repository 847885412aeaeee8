//! The rule-based f_label: a visibility-weighted vote of the three mask cues and the colour
//! affinity, with part priors (face, hands, feet are never garment) and the loose-garment hull
//! (Gaussians moved onto it are garment unless every cue disagrees).

use super::cues::Cues;
use super::GarmentClassifier;

/// Weights of the rule-based classifier.
#[derive(Clone, Debug, PartialEq)]
pub struct RuleClassifier {
    /// Weight of m_img where the photo sees the Gaussian (and where it does not).
    pub img: (f32, f32),
    /// Weight of each canonical view where it sees the Gaussian (and where it does not).
    pub view: (f32, f32),
    /// Weight of the colour affinity.
    pub colour: f32,
    /// Factor on the vote for parts that are never garment (face, hands, feet).
    pub bare_part: f32,
    /// Vote floor of hull Gaussians (offset > 2 cm).
    pub hull_floor: f32,
}

impl Default for RuleClassifier {
    fn default() -> Self {
        RuleClassifier {
            img: (1.0, 0.25),
            view: (0.6, 0.15),
            colour: 0.5,
            bare_part: 0.2,
            hull_floor: 0.65,
        }
    }
}

impl GarmentClassifier for RuleClassifier {
    fn predict(&self, c: &Cues) -> Vec<f32> {
        (0..c.len())
            .map(|i| {
                // The canonical views matter where the photo does not see the Gaussian.
                let seen = c.vis_img[i];
                let wi = if seen { self.img.0 } else { self.img.1 };
                let k = if seen { 0.4 } else { 1.0 };
                let wf = k * if c.vis_front[i] {
                    self.view.0
                } else {
                    self.view.1
                };
                let wb = k * if c.vis_back[i] {
                    self.view.0
                } else {
                    self.view.1
                };
                let mut v = (wi * c.m_img[i]
                    + wf * c.m_front[i]
                    + wb * c.m_back[i]
                    + self.colour * c.colour_affinity[i])
                    / (wi + wf + wb + self.colour);
                if c.offset[i] > 0.02 {
                    v = v.max(self.hull_floor);
                }
                // vision BodyPart: 1 face, 3 hands, 7 feet.
                if matches!(c.part[i], 1 | 3 | 7) {
                    v *= self.bare_part;
                }
                v.clamp(0.0, 1.0)
            })
            .collect()
    }
}
