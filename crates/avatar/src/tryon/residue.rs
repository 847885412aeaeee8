//! The removed garment's residue in the body layer: body Gaussians that carry the garment's look
//! although the labelling kept them as body. Three kinds show up after a try-on: the lower edge
//! of a waistband or cuff at the label boundary (coloured by the photo's garment pixels), body
//! surface hidden under a loose garment (the photo coloured it with the garment in front of it,
//! and no view saw it to label it), and pieces of a loose garment's hull that the labelling left
//! on the body side. Left alone they float around the new garment as pieces of the old one.
//!
//! Only the body parts the garment covers are searched (a part is covered when at least
//! `min_part_share` of the garment's anchors lie on it). There a body Gaussian is residue when
//! it is garment-coloured (much closer to the garment's palette than to the body's own look,
//! the colours of the parts the garment does not cover) or, on the torso, arms and legs, stands
//! more than `off_surface` off the body (the body lies on its surface; hair and shoes, which do
//! not, grow on other parts). Residue next to the garment (`seed_radius`, anchor to anchor or
//! centre to centre) seeds a flood through residue within `step` of each other (centres), so
//! skin-coloured hull pieces go only where they hang on to the garment; off-surface Gaussians
//! nearer the garment's colours than the body's go wherever they are (hull the labelling cut
//! off from the rest).

use std::collections::VecDeque;

use rayon::prelude::*;
use vision::parts::BodyPart;

use common::grid::{dist2, PointGrid};

/// Parameters of the residue search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResidueOptions {
    /// Garment-coloured: distance to the garment's palette below this fraction of the distance
    /// to the body's own palette.
    pub colour_ratio: f32,
    /// Garment-coloured also needs the garment's palette within this sRGB distance (Euclidean,
    /// [0, 1] units).
    pub max_palette_distance: f32,
    /// A part is the garment's when at least this fraction of the garment's anchors lie on it.
    pub min_part_share: f32,
    /// Off-surface: offset longer than this (metres).
    pub off_surface: f32,
    /// Seeds lie this close to a garment Gaussian (metres, canonical).
    pub seed_radius: f32,
    /// Flood step between neighbouring residue Gaussians (metres, canonical centres).
    pub step: f32,
}

impl Default for ResidueOptions {
    fn default() -> Self {
        ResidueOptions {
            colour_ratio: 0.5,
            max_palette_distance: 0.15,
            min_part_share: 0.02,
            off_surface: 0.03,
            seed_radius: 0.04,
            step: 0.04,
        }
    }
}

/// One layer as [`find_residue`] sees it (one entry per Gaussian, canonical).
pub struct LayerLook<'a> {
    /// Anchors on the body surface.
    pub anchors: &'a [[f32; 3]],
    /// Centres (anchor plus offset).
    pub centres: &'a [[f32; 3]],
    /// Base colours (sRGB in [0, 1]).
    pub colours: &'a [[f32; 3]],
    /// Offset lengths off the surface (metres).
    pub offset_len: &'a [f32],
    /// Body part of each anchor ([`BodyPart`] as u8).
    pub part: &'a [u8],
}

/// Most palette entries compared per body Gaussian (an even stride over the colours).
const PALETTE_MAX: usize = 1024;

/// Parts where standing off the surface means garment (not hair or shoes).
const OFF_SURFACE_PARTS: [BodyPart; 3] = [BodyPart::Torso, BodyPart::Arms, BodyPart::Legs];

/// Up to [`PALETTE_MAX`] of `colours`, evenly strided (deterministic).
fn palette(colours: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let stride = colours.len().div_ceil(PALETTE_MAX).max(1);
    colours.iter().step_by(stride).copied().collect()
}

/// Distance from `c` to the nearest colour of `pal` (infinite when `pal` is empty).
fn palette_distance(pal: &[[f32; 3]], c: [f32; 3]) -> f32 {
    pal.iter()
        .map(|&p| dist2(c, p))
        .fold(f32::INFINITY, f32::min)
        .sqrt()
}

/// The parts (indexed by [`BodyPart`] as u8) on which at least `share` of `parts` lie.
fn covered_parts(parts: &[u8], share: f32) -> [bool; 8] {
    let mut count = [0usize; 8];
    for &p in parts {
        count[(p as usize).min(7)] += 1;
    }
    count.map(|c| c > 0 && c as f32 >= share * parts.len() as f32)
}

/// Indices (ascending, each once) of the `body` layer's Gaussians that are the residue of the removed
/// `garment` (both canonical on the same body). `skin` is the body's look when every body
/// Gaussian lies on the garment's parts.
pub fn find_residue(
    body: &LayerLook,
    garment: &LayerLook,
    skin: [f32; 3],
    opts: &ResidueOptions,
) -> Vec<usize> {
    let n = body.anchors.len();
    if garment.anchors.is_empty() || n == 0 {
        return Vec::new();
    }
    let covered = covered_parts(garment.part, opts.min_part_share);
    let on_garment_part = |i: usize| covered[(body.part[i] as usize).min(7)];
    let own: Vec<[f32; 3]> = (0..n)
        .filter(|&i| !on_garment_part(i))
        .map(|i| body.colours[i])
        .collect();
    let body_pal = if own.is_empty() {
        vec![skin]
    } else {
        palette(&own)
    };
    let garment_pal = palette(garment.colours);
    let off_parts = OFF_SURFACE_PARTS.map(|p| p as u8);
    // Per Gaussian: (residue-like, residue wherever it is).
    let kind: Vec<(bool, bool)> = (0..n)
        .into_par_iter()
        .with_min_len(256)
        .map(|i| {
            if !on_garment_part(i) {
                return (false, false);
            }
            let off = body.offset_len[i] > opts.off_surface && off_parts.contains(&body.part[i]);
            let c = body.colours[i];
            let (d_g, d_b) = (
                palette_distance(&garment_pal, c),
                palette_distance(&body_pal, c),
            );
            let coloured = d_g < opts.max_palette_distance && d_g < opts.colour_ratio * d_b;
            (off || coloured, off && d_g < d_b)
        })
        .collect();
    let residue_like: Vec<bool> = kind.iter().map(|k| k.0).collect();
    let r = opts.seed_radius;
    let (anchor_grid, centre_grid) = (
        PointGrid::new(garment.anchors, r, |_| true),
        PointGrid::new(garment.centres, r, |_| true),
    );
    let near = |grid: &PointGrid, pts: &[[f32; 3]], p: [f32; 3]| {
        grid.nearest(pts, p, 1, |_| true)
            .is_some_and(|(_, d)| d <= r * r)
    };
    let mut taken: Vec<bool> = (0..n)
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            kind[i].1
                || (residue_like[i]
                    && (near(&anchor_grid, garment.anchors, body.anchors[i])
                        || near(&centre_grid, garment.centres, body.centres[i])))
        })
        .collect();
    let mut queue: VecDeque<usize> = (0..n).filter(|&i| taken[i]).collect();
    let step_grid = PointGrid::new(body.centres, opts.step, |i| residue_like[i]);
    let step2 = opts.step * opts.step;
    while let Some(i) = queue.pop_front() {
        step_grid.for_near(body.centres[i], 1, |j| {
            if !taken[j] && dist2(body.centres[i], body.centres[j]) <= step2 {
                taken[j] = true;
                queue.push_back(j);
            }
        });
    }
    (0..n).filter(|&i| taken[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SKIN: [f32; 3] = [0.55, 0.38, 0.28];
    const RED: [f32; 3] = [0.85, 0.1, 0.1];
    const LEGS: u8 = BodyPart::Legs as u8;
    const ARMS: u8 = BodyPart::Arms as u8;
    const HEAD: u8 = BodyPart::HeadBack as u8;

    /// Gaussians of one layer, owned.
    #[derive(Clone, Default)]
    struct Layer {
        at: Vec<[f32; 3]>,
        colour: Vec<[f32; 3]>,
        off: Vec<f32>,
        part: Vec<u8>,
    }

    impl Layer {
        /// Adds a row along x from `x0`, `n` Gaussians `h` apart at height `y`, all of one
        /// (colour, offset, part) `what` (anchor and centre at the same place).
        fn row(mut self, x0: f32, n: usize, h: f32, y: f32, what: ([f32; 3], f32, u8)) -> Self {
            let (c, off, part) = what;
            for k in 0..n {
                self.at.push([x0 + k as f32 * h, y, 0.0]);
                self.colour.push(c);
                self.off.push(off);
                self.part.push(part);
            }
            self
        }

        fn look(&self) -> LayerLook<'_> {
            LayerLook {
                anchors: &self.at,
                centres: &self.at,
                colours: &self.colour,
                offset_len: &self.off,
                part: &self.part,
            }
        }
    }

    /// A red garment on the legs: a row at y = 0, x = 0 ..= 0.19.
    fn red_garment() -> Layer {
        Layer::default().row(0.0, 20, 0.01, 0.0, (RED, 0.0, LEGS))
    }

    /// Skin-coloured arms far from everything: the body's own look.
    fn arms(body: Layer) -> Layer {
        body.row(0.0, 5, 0.01, 0.5, (SKIN, 0.0, ARMS))
    }

    fn residue(body: &Layer, garment: &Layer) -> Vec<usize> {
        find_residue(
            &body.look(),
            &garment.look(),
            SKIN,
            &ResidueOptions::default(),
        )
    }

    #[test]
    fn garment_coloured_body_next_to_the_garment_is_residue_and_skin_is_not() {
        // Body on the legs 1.5 cm above the garment: red for x < 0.1 (a waistband's edge),
        // skin after.
        let body = Layer::default()
            .row(0.0, 10, 0.01, 0.015, (RED, 0.0, LEGS))
            .row(0.1, 10, 0.01, 0.015, (SKIN, 0.0, LEGS));
        let body = arms(body);
        assert_eq!(residue(&body, &red_garment()), (0..10).collect::<Vec<_>>());
        // A body that wears the garment's colour on parts the garment does not cover (red
        // arms): colour cannot tell, and nothing on the surface is taken.
        let mut red_arms = body.clone();
        red_arms.colour[20] = RED;
        assert!(residue(&red_arms, &red_garment()).is_empty());
    }

    #[test]
    fn the_flood_follows_garment_coloured_surface_until_a_gap_wider_than_a_step() {
        // A red strip on the legs from x = 0.20 on, 1 cm apart, continuing the garment's row:
        // the first four lie within 4 cm of the garment, the flood takes all 30 however far
        // they go.
        let body = arms(Layer::default().row(0.2, 30, 0.01, 0.0, (RED, 0.0, LEGS)));
        assert_eq!(residue(&body, &red_garment()), (0..30).collect::<Vec<_>>());
        // One skin Gaussian in the strip is skipped; the 2 cm gap it leaves is within a step
        // (4 cm).
        let mut broken = body.clone();
        broken.colour[6] = SKIN;
        let got = residue(&broken, &red_garment());
        assert_eq!(got.len(), 29);
        assert!(!got.contains(&6));
        // Four in a row leave a 5 cm gap: the flood stops there.
        for k in 6..10 {
            broken.colour[k] = SKIN;
        }
        assert_eq!(residue(&broken, &red_garment()), (0..6).collect::<Vec<_>>());
    }

    #[test]
    fn off_surface_body_where_the_garment_is_goes_whatever_its_colour() {
        // Skin-coloured body Gaussians on the legs, 1 cm from the garment: 5 cm off the surface
        // (a hull piece) and 1 cm off (the body).
        let body = arms(
            Layer::default()
                .row(0.0, 1, 0.01, 0.01, (SKIN, 0.05, LEGS))
                .row(0.01, 1, 0.01, 0.01, (SKIN, 0.01, LEGS)),
        );
        assert_eq!(residue(&body, &red_garment()), [0]);
        // On a part the garment does not cover: kept.
        let mut other = body.clone();
        other.part[0] = ARMS;
        assert!(residue(&other, &red_garment()).is_empty());
        // On the head, even where the garment covers it (a hood): hair stands off the head.
        let hooded = red_garment().row(0.0, 5, 0.01, 0.0, (RED, 0.0, HEAD));
        let mut hair = body.clone();
        hair.part[0] = HEAD;
        assert!(residue(&hair, &hooded).is_empty());
        // Off the surface and nearer the garment's colours than the body's, it goes however
        // far from the garment it is (a hull piece the labelling cut off); skin-coloured there,
        // it stays (nothing connects it to the garment).
        let far = arms(
            Layer::default()
                .row(0.0, 1, 0.01, -0.3, ([0.75, 0.15, 0.12], 0.05, LEGS))
                .row(0.05, 1, 0.01, -0.3, (SKIN, 0.05, LEGS)),
        );
        assert_eq!(residue(&far, &red_garment()), [0]);
    }

    #[test]
    fn a_part_is_the_garments_only_with_enough_of_its_anchors() {
        // 1 of 100 garment anchors on the arms: the arms stay the body's own, their red
        // Gaussian next to it is kept.
        let garment = Layer::default()
            .row(0.0, 99, 0.01, 0.0, (RED, 0.0, LEGS))
            .row(0.0, 1, 0.01, 0.5, (RED, 0.0, ARMS));
        let body = Layer::default()
            .row(0.0, 1, 0.01, 0.51, (RED, 0.0, ARMS))
            .row(0.05, 5, 0.01, 0.5, (SKIN, 0.0, ARMS));
        assert!(residue(&body, &garment).is_empty());
        assert!(!covered_parts(&garment.part, 0.02)[ARMS as usize]);
        assert!(covered_parts(&garment.part, 0.01)[ARMS as usize]);
    }

    #[test]
    fn nothing_to_find_without_a_garment_or_a_body() {
        let g = red_garment();
        assert!(residue(&Layer::default(), &g).is_empty());
        assert!(residue(&arms(Layer::default()), &Layer::default()).is_empty());
    }
}
