//! One garment layer per garment: the labelling separates garment from body in one layer; when
//! the photo shows a top over a lower garment, that layer is split here. A Gaussian the photo
//! saw takes the segmentation label under its projected centre; a hidden one goes by the body
//! part of its anchor: arms, hands and head to the top, legs and feet to the lower garment,
//! and on the torso by height against the waist line that best separates the seen torso
//! Gaussians (the back of a sweater is the sweater, whatever the front's print).

use avatar::pipeline::Reconstruction;
use avatar::{AvatarGaussians, GarmentAsset};
use vision::analyse::PhotoAnalysis;
use vision::parts::BodyPart;
use vision::segment::SegLabel;

use crate::Result;

/// A split-off layer smaller than this many Gaussians, or than [`MIN_SHARE`] of the merged
/// layer, is label noise: the layer stays whole.
pub const MIN_GAUSSIANS: usize = 200;
/// See [`MIN_GAUSSIANS`].
pub const MIN_SHARE: f32 = 0.1;

/// Which garment each Gaussian of the merged layer belongs to: `Some(true)` for the top,
/// `Some(false)` for the main garment, from the segmentation label under its projected centre
/// where the photo saw it; `None` where it did not.
fn seen_labels(
    a: &PhotoAnalysis,
    r: &Reconstruction<'_>,
    layer: &AvatarGaussians,
) -> Result<Vec<Option<bool>>> {
    let av = &r.avatar;
    let tr = r.body.transforms_to(&av.pose0)?;
    let (cloud, _) = layer.posed_cloud(&r.body, &tr)?;
    let camera = av.camera.as_ref().unwrap_or(&a.fit.camera);
    let proj = avatar::imaging::Projector::new(camera);
    let seen: Vec<bool> = r
        .is_garment
        .iter()
        .zip(&r.static_avatar.visible)
        .filter(|(g, _)| **g)
        .map(|(_, v)| *v)
        .collect();
    let seg = &a.segmentation;
    Ok(cloud
        .means
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            if !seen.get(i).copied().unwrap_or(false) {
                return None;
            }
            let q = proj.project(p)?;
            let k = proj.pixel(q[0], q[1])?;
            match seg.labels.get(k)? {
                SegLabel::Upper => Some(true),
                SegLabel::Lower => Some(false),
                _ => None,
            }
        })
        .collect())
}

/// The height that best separates `(height, is_top)` samples with the tops above: the cut
/// between two consecutive sorted heights that misplaces the fewest samples (ties: the lowest).
/// `None` unless both kinds are present.
pub fn separating_height(samples: &[(f32, bool)]) -> Option<f32> {
    let tops = samples.iter().filter(|s| s.1).count();
    if tops == 0 || tops == samples.len() {
        return None;
    }
    let mut s = samples.to_vec();
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Cut below sample k: samples 0..k count as the main garment, k.. as the top.
    let (mut best, mut best_k) = (usize::MAX, 0usize);
    let mut tops_below = 0usize;
    for k in 0..=s.len() {
        let mains_above = (s.len() - k) - (tops - tops_below);
        let wrong = tops_below + mains_above;
        if wrong < best {
            best = wrong;
            best_k = k;
        }
        if k < s.len() && s[k].1 {
            tops_below += 1;
        }
    }
    Some(match best_k {
        0 => s[0].0 - 1e-4,
        k if k == s.len() => s[k - 1].0 + 1e-4,
        k => 0.5 * (s[k - 1].0 + s[k].0),
    })
}

/// Splits the one garment layer of `r` into the main garment (`garment0`) and the top
/// (`garment1`) when `a` found both; returns a warning when they had to stay one layer.
pub fn split_garment_layers(
    a: &PhotoAnalysis,
    r: &mut Reconstruction<'_>,
) -> Result<Option<String>> {
    let [main, top] = match a.garments.as_slice() {
        [m, t] => [m.clone(), t.clone()],
        _ => return Ok(None),
    };
    if r.avatar.garments.len() != 1 {
        return Ok(None);
    }
    let layer = r.avatar.garments[0].gaussians.clone();
    let seen = seen_labels(a, r, &layer)?;
    let parts = avatar::backbone::gaussian_parts(&layer, r.body.model);
    let anchors = layer.anchors(&r.body);
    let torso = BodyPart::Torso as u8;
    let seen_torso: Vec<(f32, bool)> = (0..layer.len())
        .filter(|&i| parts[i] == torso)
        .filter_map(|i| seen[i].map(|t| (anchors[i][1], t)))
        .collect();
    let waist = separating_height(&seen_torso)
        .unwrap_or_else(|| avatar::tryon::slot::waist_height(&r.body, &layer));
    let is_top: Vec<bool> = (0..layer.len())
        .map(|i| {
            seen[i].unwrap_or_else(|| match parts[i] {
                p if p == BodyPart::Arms as u8
                    || p == BodyPart::Hands as u8
                    || p == BodyPart::Face as u8
                    || p == BodyPart::HeadBack as u8 =>
                {
                    true
                }
                p if p == torso => anchors[i][1] > waist,
                _ => false,
            })
        })
        .collect();
    let (top_idx, main_idx): (Vec<usize>, Vec<usize>) = (0..layer.len()).partition(|&i| is_top[i]);
    let small = |n: usize| n < MIN_GAUSSIANS || (n as f32) < MIN_SHARE * layer.len() as f32;
    if small(top_idx.len()) || small(main_idx.len()) {
        return Ok(Some(format!(
            "the {} and the {} stay one layer: the split would leave {} and {} Gaussians",
            main.category,
            top.category,
            main_idx.len(),
            top_idx.len()
        )));
    }
    let asset = |name: &str, idx: &[usize], description| GarmentAsset {
        name: name.into(),
        gaussians: layer.select(idx),
        description,
        dynamics: None,
        continuity: None,
    };
    r.avatar.garments = vec![
        asset("garment0", &main_idx, main.clone()),
        asset("garment1", &top_idx, top.clone()),
    ];
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::separating_height;

    #[test]
    fn the_cut_misplaces_the_fewest_samples() {
        let s = [
            (0.9, false),
            (1.0, false),
            (1.1, true),
            (1.05, false),
            (1.2, true),
            (0.95, true),
        ];
        // Sorted: 0.9 m, 0.95 t, 1.0 m, 1.05 m, 1.1 t, 1.2 t: the cut between 1.05 and 1.1
        // misplaces one (0.95).
        let y = separating_height(&s).unwrap();
        assert!((y - 1.075).abs() < 1e-6, "{y}");
        assert_eq!(separating_height(&[(1.0, true)]), None);
    }
}
