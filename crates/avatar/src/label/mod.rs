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

/// Neighbours per Gaussian of the neighbourhood cues.
const NB_K: usize = 16;
/// Radius (metres, canonical) of the neighbourhood cues.
const NB_RADIUS: f32 = 0.05;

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
    // Mid-plane: the centre of the canonical hips' x range, scaled by half their width.
    let (xlo, xhi) = cloud
        .means
        .iter()
        .zip(&part)
        .filter(|(_, &p)| p == 6)
        .fold((f32::INFINITY, f32::NEG_INFINITY), |a, (q, _)| {
            (a.0.min(q[0]), a.1.max(q[0]))
        });
    let (cx, hw) = if xhi > xlo {
        (0.5 * (xlo + xhi), (0.5 * (xhi - xlo)).max(1e-3))
    } else {
        (0.0, 1.0)
    };
    let mid = cloud.means.iter().map(|q| (q[0] - cx) / hw).collect();
    let view: Vec<f32> = (0..n)
        .map(|i| {
            cues::view_vote(
                front.mask[i],
                front.visible[i],
                back.mask[i],
                back.visible[i],
            )
        })
        .collect();
    let graph = knn_graph(&cloud.means, NB_K, NB_RADIUS);
    let nb = cues::neighbourhood(
        &graph,
        &m_img,
        inp.visible,
        &colour_affinity,
        &view,
        &colour,
    );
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
        mid,
        nb,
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

/// Settings of the spatial clean-up of memberships over the canonical neighbour graph.
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothOptions {
    /// Neighbours per Gaussian.
    pub k: usize,
    /// Neighbours farther than this (metres, canonical centres) are ignored.
    pub radius: f32,
    /// Rounds of neighbour averaging.
    pub iters: usize,
    /// Weight a Gaussian keeps of its own m_i per round.
    pub self_weight: f32,
    /// Connected garment (or body) regions with fewer Gaussians than this fraction of all of
    /// them are flipped to the label around them.
    pub min_region: f32,
    /// Garment regions with fewer Gaussians than this fraction of the largest garment region
    /// become body: a garment is one connected piece in canonical space, so a patch far from
    /// it (stray Gaussians beside the neck that the canonical segmentation marks garment) is
    /// not part of it, however many Gaussians it holds.
    pub min_garment_part: f32,
}

impl Default for SmoothOptions {
    fn default() -> Self {
        SmoothOptions {
            k: 8,
            radius: 0.03,
            iters: 3,
            self_weight: 0.4,
            min_region: 0.004,
            min_garment_part: 0.1,
        }
    }
}

/// The k nearest neighbours (within `radius`) of every point, sorted by distance then index.
pub fn knn_graph(pts: &[[f32; 3]], k: usize, radius: f32) -> Vec<Vec<u32>> {
    use rayon::prelude::*;
    let grid = common::grid::PointGrid::new(pts, radius, |_| true);
    let r2 = radius * radius;
    (0..pts.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            let mut near: Vec<(f32, u32)> = Vec::new();
            grid.for_near(pts[i], 1, |j| {
                if j != i {
                    let d = common::grid::dist2(pts[i], pts[j]);
                    if d <= r2 {
                        near.push((d, j as u32));
                    }
                }
            });
            near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            near.truncate(k);
            near.into_iter().map(|x| x.1).collect()
        })
        .collect()
}

/// Cleans memberships spatially: a few rounds of averaging over the canonical kNN graph of
/// the centres `canon`, then connected regions (same side of `eta`, linked by graph edges)
/// smaller than `min_region` of all Gaussians take the label around them (when something is
/// around them: a speck with no neighbour of the other label keeps its own), and garment
/// regions smaller than `min_garment_part` of the largest garment region become body. Stray skin Gaussians
/// labelled garment (and garment specks labelled skin) go; region borders stay where they were.
pub fn smooth_membership(canon: &[[f32; 3]], m: &[f32], eta: f32, o: &SmoothOptions) -> Vec<f32> {
    let n = m.len().min(canon.len());
    if n == 0 {
        return m.to_vec();
    }
    let graph = knn_graph(&canon[..n], o.k, o.radius);
    let mut cur = m[..n].to_vec();
    for _ in 0..o.iters {
        cur = (0..n)
            .map(|i| {
                let nb = &graph[i];
                if nb.is_empty() {
                    return cur[i];
                }
                let mean = nb.iter().map(|&j| cur[j as usize]).sum::<f32>() / nb.len() as f32;
                o.self_weight * cur[i] + (1.0 - o.self_weight) * mean
            })
            .collect();
    }
    // Garment regions go first (specks, and parts far smaller than the garment), then body
    // specks on the labels that are left: a body speck takes the garment label only when the
    // garment around it stays (one pass flipped a speck of skin beside an armpit patch to
    // garment while the patch itself went back to body, leaving garment Gaussians alone on
    // the chest).
    flip_regions(&graph, &mut cur, eta, o, true);
    flip_regions(&graph, &mut cur, eta, o, false);
    cur.extend_from_slice(&m[n..]);
    cur
}

/// One clean-up pass of [`smooth_membership`] over the connected regions of the labels
/// `cur > eta` (linked by edges of `graph`): with `garment` the garment regions that are
/// bordered specks or smaller than `min_garment_part` of the largest garment region become
/// body, otherwise the bordered body specks become garment.
fn flip_regions(graph: &[Vec<u32>], cur: &mut [f32], eta: f32, o: &SmoothOptions, garment: bool) {
    let n = graph.len();
    let label: Vec<bool> = cur.iter().map(|&v| v > eta).collect();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (i, nb) in graph.iter().enumerate() {
        for &j in nb {
            if label[i] == label[j as usize] {
                adj[i].push(j);
                adj[j as usize].push(i as u32);
            }
        }
    }
    let regions = label_regions(&adj);
    // A region touches the other label when a graph edge leaves it; only those can take the
    // label around them (an isolated speck has none around it).
    let mut region_of = vec![0u32; n];
    for (r, members) in regions.iter().enumerate() {
        members
            .iter()
            .for_each(|&i| region_of[i as usize] = r as u32);
    }
    let mut bordered = vec![false; regions.len()];
    for (i, nb) in graph.iter().enumerate() {
        for &j in nb {
            if label[i] != label[j as usize] {
                bordered[region_of[i] as usize] = true;
                bordered[region_of[j as usize] as usize] = true;
            }
        }
    }
    let min = (o.min_region * n as f32).ceil() as usize;
    let largest_garment = regions
        .iter()
        .filter(|r| label[r[0] as usize])
        .map(Vec::len)
        .max()
        .unwrap_or(0);
    let min_garment = (o.min_garment_part * largest_garment as f32).ceil() as usize;
    for (members, &bordered) in regions.iter().zip(&bordered) {
        if label[members[0] as usize] != garment {
            continue;
        }
        let speck = members.len() < min && bordered;
        if speck || (garment && members.len() < min_garment) {
            for &i in members {
                let i = i as usize;
                cur[i] = if garment {
                    cur[i].min(eta - 0.05)
                } else {
                    cur[i].max(eta + 0.05)
                };
            }
        }
    }
}

/// The connected components of the graph `adj` (symmetric), each a list of its members, in
/// order of their smallest member.
fn label_regions(adj: &[Vec<u32>]) -> Vec<Vec<u32>> {
    let n = adj.len();
    let mut seen = vec![false; n];
    let mut stack = Vec::new();
    let mut regions = Vec::new();
    for s in 0..n {
        if seen[s] {
            continue;
        }
        seen[s] = true;
        stack.push(s as u32);
        let mut members = Vec::new();
        while let Some(i) = stack.pop() {
            members.push(i);
            for &j in &adj[i as usize] {
                if !seen[j as usize] {
                    seen[j as usize] = true;
                    stack.push(j);
                }
            }
        }
        regions.push(members);
    }
    regions
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a regular grid of `nx * ny` with spacing `h`, offset by `origin`.
    fn patch(origin: [f32; 3], nx: usize, ny: usize, h: f32) -> Vec<[f32; 3]> {
        (0..nx * ny)
            .map(|k| {
                let (x, y) = ((k % nx) as f32, (k / nx) as f32);
                [origin[0] + x * h, origin[1] + y * h, origin[2]]
            })
            .collect()
    }

    /// A skirt-sized garment patch (40 x 40, m 0.9) and a body patch (40 x 50, m 0.1) beside
    /// it, spacing `h`: centres and memberships.
    fn skirt_and_body(h: f32) -> (Vec<[f32; 3]>, Vec<f32>) {
        let mut pts = patch([0.0, 0.0, 0.0], 40, 40, h);
        let mut m = vec![0.9; pts.len()];
        let body = patch([0.0, 0.41, 0.0], 40, 50, h);
        m.extend(std::iter::repeat_n(0.1, body.len()));
        pts.extend(body);
        (pts, m)
    }

    #[test]
    fn detached_garment_patches_become_body_and_lone_specks_keep_their_label() {
        // A skirt-sized garment patch (40 x 40), a body patch beside it, and a detached garment
        // patch of 10 x 10 far away: 100 of 3700 Gaussians, above `min_region` (15) but under a
        // tenth of the skirt (160).
        let h = 0.01;
        let (mut pts, mut m) = skirt_and_body(h);
        let island = patch([1.0, 1.0, 0.0], 10, 10, h);
        m.extend(std::iter::repeat_n(0.9, island.len()));
        pts.extend(island);
        // A lone body speck far from everything: nothing around it to take a label from.
        pts.push([3.0, 3.0, 0.0]);
        m.push(0.1);
        let o = SmoothOptions::default();
        let out = smooth_membership(&pts, &m, 0.5, &o);
        let garment = |r: std::ops::Range<usize>| r.filter(|&i| out[i] > 0.5).count();
        assert_eq!(garment(0..1600), 1600, "the skirt stays garment");
        assert_eq!(garment(1600..3600), 0, "the body stays body");
        assert_eq!(garment(3600..3700), 0, "the detached patch becomes body");
        assert_eq!(garment(3700..3701), 0, "the lone body speck stays body");
        // With the rule off, the detached patch (above min_region) stays garment.
        let keep = SmoothOptions {
            min_garment_part: 0.0,
            ..o
        };
        let out = smooth_membership(&pts, &m, 0.5, &keep);
        assert_eq!((3600..3700).filter(|&i| out[i] > 0.5).count(), 100);
    }

    #[test]
    fn a_skin_speck_inside_a_detached_patch_goes_back_to_body_with_the_patch() {
        // As above, with a 4 x 4 body speck punched into the middle of the detached garment
        // patch (under `min_region`'s 15 Gaussians once the averaging has blurred its rim):
        // the patch goes back to body, and so must the speck, which touches only the patch.
        // (The single-pass clean-up turned the speck into garment.)
        let h = 0.01;
        let (mut pts, mut m) = skirt_and_body(h);
        let island = patch([1.0, 1.0, 0.0], 12, 12, h);
        let first = pts.len();
        for p in &island {
            let (ix, iy) = ((p[0] - 1.0) / h, (p[1] - 1.0) / h);
            let inside = (4.0..7.5).contains(&ix.round()) && (4.0..7.5).contains(&iy.round());
            m.push(if inside { 0.02 } else { 0.95 });
        }
        pts.extend(island);
        // The speck survives the neighbour averaging as body.
        let o = SmoothOptions::default();
        let out = smooth_membership(&pts, &m, 0.5, &o);
        let garment = |r: std::ops::Range<usize>| r.filter(|&i| out[i] > 0.5).count();
        assert_eq!(garment(0..1600), 1600, "the skirt stays garment");
        assert_eq!(garment(first..first + 144), 0, "patch and speck are body");
        // A speck inside the skirt itself still takes the skirt's label.
        let mut m2 = m.clone();
        for k in [820usize, 821, 860, 861] {
            m2[k] = 0.02;
        }
        let out = smooth_membership(&pts, &m2, 0.5, &o);
        assert!([820usize, 821, 860, 861].iter().all(|&k| out[k] > 0.5));
    }
}
