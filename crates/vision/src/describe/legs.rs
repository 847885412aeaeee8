//! Where the lower garment runs along the legs, measured on the segmentation and the fitted
//! body's part map: the hem's position along the leg and its length class, each leg's hem, the
//! gap between the legs, runs per row towards the hem, and the hem band of shorts over leg
//! wear. The garment rules ([`super::heuristic`]) decide on these.

use crate::parts::{BodyPart, PartMap};
use crate::segment::{SegLabel, Segmentation};

/// Of the rows in the lower half between the crotch and the lower garment's hem, the fraction
/// (among rows with lower garment) where it is two or more runs that background separates
/// (gaps and runs under 2 pixels ignored).
pub(crate) fn hem_split_fraction(seg: &Segmentation, parts: &PartMap) -> Option<f32> {
    let w = seg.width;
    let hem = lowest_row(seg, SegLabel::Lower)?;
    let crotch = parts.crotch_y.max(0.0);
    if (hem as f32) <= crotch + 4.0 {
        return None;
    }
    let y0 = (crotch + 0.5 * (hem as f32 - crotch)) as usize;
    let (mut rows, mut split) = (0usize, 0usize);
    for y in y0..=hem {
        let row = &seg.labels[y * w..(y + 1) * w];
        // Runs of lower garment; a gap of one pixel does not end a run.
        let (mut runs, mut len, mut last) = (0usize, 0usize, None::<usize>);
        for x in (0..w).filter(|&x| row[x] == SegLabel::Lower) {
            // Runs are apart only where the person's silhouette is: a patch of other labels
            // inside one piece of cloth (a print, shading, a label error) does not split it.
            let apart = |p: usize| {
                x > p + 2
                    && row[p + 1..x]
                        .iter()
                        .filter(|&&l| l == SegLabel::Background)
                        .count()
                        >= 2
            };
            if last.is_some_and(apart) {
                runs += (len >= 2) as usize;
                len = 0;
            }
            len += 1;
            last = Some(x);
        }
        runs += (len >= 2) as usize;
        if runs > 0 {
            rows += 1;
            split += (runs >= 2) as usize;
        }
    }
    (rows >= 3).then(|| split as f32 / rows as f32)
}

/// The lowest hem (leg position, [`hem_position`]) of shorts: the upper limit of the "knee"
/// length class ([`length_name`]).
pub const SHORTS_MAX_HEM: f32 = 1.3;

/// Length class of a hem at leg position `u` (see [`hem_position`]).
pub fn length_name(u: f32) -> &'static str {
    if u < 0.65 {
        "mini"
    } else if u < 1.3 {
        "knee"
    } else if u < 1.8 {
        "midi"
    } else {
        "ankle"
    }
}

/// Position of the lower garment's hem along the leg: 0 at the hip joint, 1 at the knee, 2 at
/// the ankle (piecewise linear in image rows), measured on the leg whose thigh looks longest
/// in the image (the least foreshortened); the hem is the lowest row of that leg's lower
/// garment (its main body: the lowest row holding at least 3 pixels and a fifth of the widest row).
/// Ratios along a limb survive projection, so this holds for bent and swinging legs.
pub fn hem_position(seg: &Segmentation, parts: &PartMap) -> Option<f32> {
    let j = |n: &str| {
        body::joints::joint_index(n)
            .and_then(|i| parts.joints_2d.get(i))
            .map(|p| p[1])
    };
    let legs = [
        (true, j("left_hip")?, j("left_knee")?, j("left_ankle")?),
        (false, j("right_hip")?, j("right_knee")?, j("right_ankle")?),
    ];
    let &(side, hip, knee, ankle) = legs
        .iter()
        .max_by(|a, b| (a.2 - a.1).total_cmp(&(b.2 - b.1)))?;
    let hem = main_body_lowest(&leg_lower_counts(seg, parts, side));
    let hem = hem.or_else(|| lowest_row(seg, SegLabel::Lower))? as f32 + 0.5;
    let thigh = (knee - hip).max(1.0);
    let shin = (ankle - knee).max(1.0);
    Some(if hem <= knee {
        (hem - hip) / thigh
    } else {
        1.0 + (hem - knee) / shin
    })
}

/// `seg` with the lower-garment pixels on the part map's feet below the ankle joints taken for
/// shoes (`Other`). A garment does not dress the feet, and a light shoe under a skirt whose
/// colours it shares would otherwise reach the ground on each leg apart, the mark of trousers.
pub fn without_feet(seg: &Segmentation, parts: &PartMap) -> Segmentation {
    let mut out = seg.clone();
    let w = seg.width.max(1);
    for (i, l) in out.labels.iter_mut().enumerate() {
        if *l == SegLabel::Lower
            && parts.labels[i] == BodyPart::Feet
            && leg_position(parts, (i / w) as f32 + 0.5) > 2.0
        {
            *l = SegLabel::Other;
        }
    }
    out
}

/// Position of image row `y` along the legs (0 at the hip joints, 1 at the knees, 2 at the
/// ankles; means of both legs).
pub fn leg_position(parts: &PartMap, y: f32) -> f32 {
    let j = |a: &str, b: &str| {
        let v: Vec<f32> = [a, b]
            .iter()
            .filter_map(|n| body::joints::joint_index(n).and_then(|i| parts.joints_2d.get(i)))
            .map(|p| p[1])
            .collect();
        v.iter().sum::<f32>() / v.len().max(1) as f32
    };
    let (hip, knee, ankle) = (
        j("left_hip", "right_hip"),
        j("left_knee", "right_knee"),
        j("left_ankle", "right_ankle"),
    );
    if y <= knee {
        (y - hip) / (knee - hip).max(1.0)
    } else {
        1.0 + (y - knee) / (ankle - knee).max(1.0)
    }
}

/// Position along each leg (left, right; as [`hem_position`]) of the lowest row of the lower
/// garment (main body) on that leg's own pixels of the part map.
pub fn leg_hems(seg: &Segmentation, parts: &PartMap) -> [Option<f32>; 2] {
    let j = |n: &str| {
        body::joints::joint_index(n)
            .and_then(|i| parts.joints_2d.get(i))
            .map(|p| p[1])
    };
    let low = [true, false].map(|left| main_body_lowest(&leg_lower_counts(seg, parts, left)));
    let mut out = [None; 2];
    for (k, side) in ["left", "right"].iter().enumerate() {
        let (Some(hip), Some(knee), Some(ankle), Some(hem)) = (
            j(&format!("{side}_hip")),
            j(&format!("{side}_knee")),
            j(&format!("{side}_ankle")),
            low[k],
        ) else {
            continue;
        };
        let y = hem as f32 + 0.5;
        out[k] = Some(if y <= knee {
            (y - hip) / (knee - hip).max(1.0)
        } else {
            1.0 + (y - knee) / (ankle - knee).max(1.0)
        });
    }
    out
}

/// The columns strictly between the two legs in row `y`: (first gap column, end, width of the
/// narrower leg), from the
/// part map's left- and right-leg pixels; `None` when a leg is missing or they overlap.
pub(crate) fn leg_gap(parts: &PartMap, y: usize) -> Option<(usize, usize, usize)> {
    let w = parts.width;
    let leg = |i: usize| {
        matches!(parts.labels[i], BodyPart::Legs | BodyPart::Feet)
            && parts.joint[i] != 0
            && parts.joint[i] != crate::parts::NO_JOINT
    };
    let (mut l, mut r) = ((w, 0usize, 0usize), (w, 0usize, 0usize));
    for x in 0..w {
        let i = y * w + x;
        if !leg(i) {
            continue;
        }
        let side = match parts.is_left(i) {
            Some(true) => &mut l,
            Some(false) => &mut r,
            None => continue,
        };
        side.0 = side.0.min(x);
        side.1 = side.1.max(x);
        side.2 += 1;
    }
    if l.2 == 0 || r.2 == 0 {
        return None;
    }
    let (a, b) = if l.0 < r.0 { (l, r) } else { (r, l) };
    if a.1 >= b.0 {
        return None;
    }
    Some((a.1 + 1, b.0, (a.1 + 1 - a.0).min(b.1 + 1 - b.0)))
}

/// Lowest row of the main body of a region given its pixel count per row: the lowest row
/// holding at least 3 pixels and a fifth of the widest row, so a thin mislabelled strip (a
/// pixel or two wide) trailing below the real hem does not count as hem.
fn main_body_lowest(counts: &[usize]) -> Option<usize> {
    let widest = counts.iter().copied().max()?;
    let need = 3.max(widest.div_ceil(5));
    counts.iter().rposition(|&c| c >= need)
}

/// Lowest row of the main body of `label` (see [`main_body_lowest`]).
pub(crate) fn lowest_row(seg: &Segmentation, label: SegLabel) -> Option<usize> {
    let counts: Vec<usize> = (0..seg.height)
        .map(|y| {
            seg.labels[y * seg.width..(y + 1) * seg.width]
                .iter()
                .filter(|&&l| l == label)
                .count()
        })
        .collect();
    main_body_lowest(&counts)
}

/// Shorts over leg wear of the same colour (tights, leggings) with a hem band of another
/// colour: between mid-thigh and the upper shin, a band of rows where both legs' lower garment
/// breaks off at once (the band), under rows where it is wide and over rows where it goes on,
/// narrower (loose fabric ending over a close-fitting layer). Returns the row above the band.
/// Trousers neither break off on both legs at once nor go on narrower after a break.
pub fn width_step_hem(seg: &Segmentation, parts: &PartMap) -> Option<usize> {
    let (w, h) = (seg.width, seg.height);
    let (crotch, knee, ankle) = (parts.crotch_y, parts.knee_y, parts.ankle_y);
    if !(crotch < knee && knee < ankle) {
        return None;
    }
    let x_of = |n: &str| {
        body::joints::joint_index(n)
            .and_then(|i| parts.joints_2d.get(i))
            .map(|p| p[0])
    };
    let mid = 0.5 * (x_of("left_hip")? + x_of("right_hip")?);
    let mid = (mid.max(0.0) as usize).min(w);
    let widths = |y: usize| {
        let row = &seg.labels[y * w..(y + 1) * w];
        let left = row[..mid].iter().filter(|&&l| l == SegLabel::Lower).count();
        let right = row[mid..].iter().filter(|&&l| l == SegLabel::Lower).count();
        [left, right]
    };
    let leg = ankle - crotch;
    let k = ((0.04 * leg) as usize).max(3);
    let max_band = ((BAND_MAX * leg) as usize).max(2);
    let y0 = ((crotch + 0.5 * (knee - crotch)).max(0.0) as usize).max(k);
    let y1 = ((knee + 0.35 * (ankle - knee)).max(0.0) as usize).min(h.saturating_sub(k + 1));
    let quantile = |rows: std::ops::Range<usize>, side: usize, q: f32| {
        let mut v: Vec<usize> = rows.map(|r| widths(r)[side]).collect();
        v.sort_unstable();
        let i = ((v.len() as f32 * q) as usize).min(v.len().saturating_sub(1));
        v.get(i).copied().unwrap_or(0)
    };
    let median = |rows: std::ops::Range<usize>, side: usize| quantile(rows, side, 0.5);
    let broken = |y: usize, above: [usize; 2]| {
        let wy = widths(y);
        (0..2).all(|s| (wy[s] as f32) <= BAND_REMAINS * above[s] as f32)
    };
    let mut y = y0;
    while y < y1 {
        // The garment's width over the thigh above: three band heights (a hem seen at an angle
        // narrows the garment over a few rows before the band), their upper fifth (a hand or a
        // ball in front of the thigh only narrows it).
        let back = y.saturating_sub(3 * k).max(y0.saturating_sub(k));
        let above = [quantile(back..y, 0, 0.8), quantile(back..y, 1, 0.8)];
        if above.iter().all(|&a| a >= 4) && broken(y, above) {
            let end = (y..(y + max_band + 1).min(h)).find(|&r| !broken(r, above))?;
            if end + k >= h || end == y {
                return None;
            }
            let below = [median(end..end + k, 0), median(end..end + k, 1)];
            // On both legs, and by LOOSE_OVER_TIGHT on average over them (one leg's outline
            // can be a few pixels off: an ink line, a hand).
            let ratio = |s: usize| above[s] as f32 / below[s].max(1) as f32;
            let goes_on_narrower = (0..2).all(|s| below[s] > 0 && ratio(s) > 1.0)
                && ratio(0) + ratio(1) >= 2.0 * LOOSE_OVER_TIGHT;
            return (end - y <= max_band && goes_on_narrower).then_some(y - 1);
        }
        y += 1;
    }
    None
}

/// See [`width_step_hem`]: in the band's rows both legs keep at most this share of the lower
/// garment's width above it. A band of another colour breaks the garment off; seen partly (a
/// stripe or piping half read as the garment, as in a greyscale photo) it still takes two
/// thirds of the width, which trousers never lose on both legs at once.
pub const BAND_REMAINS: f32 = 0.35;
/// See [`width_step_hem`]: the band is at most this share of the hip-to-ankle length.
pub const BAND_MAX: f32 = 0.15;
/// See [`width_step_hem`]: the garment above the band is wider than the leg wear below it on
/// both legs, and at least this much on average over them.
pub const LOOSE_OVER_TIGHT: f32 = 1.15;

/// Per-row counts of lower-garment pixels on the leg/foot pixels of one side.
fn leg_lower_counts(seg: &Segmentation, parts: &PartMap, left: bool) -> Vec<usize> {
    let w = seg.width;
    let mut counts = vec![0usize; seg.height];
    for (i, &l) in seg.labels.iter().enumerate() {
        if l == SegLabel::Lower
            && matches!(parts.labels[i], BodyPart::Legs | BodyPart::Feet)
            && parts.is_left(i) == Some(left)
        {
            counts[i / w] += 1;
        }
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 100 x 200 part map with the hips at x 40 and 60, the crotch at row 60, the knees at
    /// row 120 and the ankles at row 180.
    fn parts() -> PartMap {
        let (w, h) = (100, 200);
        let mut joints = vec![[50.0f32, 100.0, 1.0]; body::joints::NUM_JOINTS];
        let mut put = |n: &str, x: f32, y: f32| {
            joints[body::joints::joint_index(n).unwrap()] = [x, y, 1.0];
        };
        put("left_hip", 40.0, 55.0);
        put("right_hip", 60.0, 55.0);
        PartMap {
            width: w,
            height: h,
            labels: vec![BodyPart::Background; w * h],
            joint: vec![0; w * h],
            depth: vec![f32::INFINITY; w * h],
            joints_2d: joints,
            crotch_y: 60.0,
            knee_y: 120.0,
            ankle_y: 180.0,
        }
    }

    /// Lower garment on both legs, row by row: `half_width(y)` pixels each side of x 35 and 65
    /// (0: none).
    fn legs(half_width: impl Fn(usize) -> usize) -> Segmentation {
        let mut seg = Segmentation::background(100, 200);
        for y in 60..180 {
            let hw = half_width(y);
            for centre in [35usize, 65] {
                for x in centre.saturating_sub(hw)..(centre + hw).min(100) {
                    if hw > 0 {
                        seg.labels[y * 100 + x] = SegLabel::Lower;
                    }
                }
            }
        }
        seg
    }

    #[test]
    fn a_hem_band_between_loose_shorts_and_tights_is_found() {
        // Shorts 12 px wide each side down to row 110, a white band to row 114, tights 8 px.
        let seg = legs(|y| match y {
            ..110 => 12,
            110..114 => 0,
            _ => 8,
        });
        assert_eq!(width_step_hem(&seg, &parts()), Some(109));
    }

    #[test]
    fn a_hem_band_seen_at_an_angle_and_partly_read_as_garment_is_found() {
        // As the greyscale basketball photo: the shorts narrow over the rows before the band
        // (the hem seen at an angle), the band keeps 4 of 24 px per leg, a hand narrows one
        // thigh higher up.
        let mut seg = legs(|y| match y {
            ..106 => 12,
            106..110 => 12 - (y - 105) * 2,
            110..113 => 2,
            _ => 8,
        });
        for y in 80..100 {
            for x in 53..75 {
                seg.labels[y * 100 + x] = SegLabel::Skin;
            }
        }
        // Row 109 keeps 8 of 24 px: the band starts there.
        assert_eq!(width_step_hem(&seg, &parts()), Some(108));
    }

    #[test]
    fn trousers_tapering_or_ending_have_no_hem_band() {
        // Tapered trousers: no break.
        let seg = legs(|y| 14 - (y - 60) / 12);
        assert_eq!(width_step_hem(&seg, &parts()), None);
        // A gap that does not end (the garment ends there: bare legs below).
        let seg = legs(|y| if y < 110 { 12 } else { 0 });
        assert_eq!(width_step_hem(&seg, &parts()), None);
        // A break on one leg only (a hand over the thigh).
        let mut seg = legs(|_| 10);
        for y in 100..104 {
            for x in 20..50 {
                seg.labels[y * 100 + x] = SegLabel::Skin;
            }
        }
        assert_eq!(width_step_hem(&seg, &parts()), None);
        // After the band, the same width goes on: a stripe across trousers, not shorts.
        let seg = legs(|y| if (110..114).contains(&y) { 0 } else { 12 });
        assert_eq!(width_step_hem(&seg, &parts()), None);
    }
}
