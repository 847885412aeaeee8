//! Half-body photos: which parts of the fitted body lie outside the photo, and whether the
//! lower garment's hem is cut by the photo's bottom edge (its length cannot be seen).

use crate::parts::PartMap;
use crate::segment::{SegLabel, Segmentation, WorkingFrame};

/// Body-part groups and the joints that place them.
const GROUPS: [(&str, &[&str]); 5] = [
    ("head", &["head"]),
    ("hands", &["left_wrist", "right_wrist"]),
    ("hips", &["left_hip", "right_hip"]),
    ("knees", &["left_knee", "right_knee"]),
    ("feet", &["left_ankle", "right_ankle"]),
];

/// The groups of the fitted body (head, hands, hips, knees, feet) whose joints all project
/// outside the `width` x `height` photo. `parts` carries the projected joints, at the working
/// resolution of `frame` when there is one.
pub fn parts_outside(
    parts: &PartMap,
    frame: Option<&WorkingFrame>,
    width: usize,
    height: usize,
) -> Vec<&'static str> {
    let full = |p: [f32; 3]| match frame {
        Some(f) => [f.x0 as f32 + p[0] / f.scale, f.y0 as f32 + p[1] / f.scale],
        None => [p[0], p[1]],
    };
    let outside = |name: &str| {
        body::joints::joint_index(name)
            .and_then(|i| parts.joints_2d.get(i))
            .map(|&p| {
                let [x, y] = full(p);
                !(x >= 0.0 && y >= 0.0 && x < width as f32 && y < height as f32)
            })
    };
    GROUPS
        .iter()
        .filter(|(_, joints)| {
            let v: Vec<bool> = joints.iter().filter_map(|j| outside(j)).collect();
            !v.is_empty() && v.iter().all(|&o| o)
        })
        .map(|(g, _)| *g)
        .collect()
}

/// How far down the legs the photo reaches: the leg position of its bottom edge, 0 at the
/// fitted hip joints, 1 at the knees, 2 at the ankles (means of both legs, piecewise linear in
/// image rows). `parts` carries the projected joints, at the working resolution of `frame` when
/// there is one. `None` without the leg joints.
pub fn leg_reach(parts: &PartMap, frame: Option<&WorkingFrame>, height: usize) -> Option<f32> {
    let has = |n: &str| body::joints::joint_index(n).is_some_and(|i| i < parts.joints_2d.len());
    if ![
        "left_hip",
        "right_hip",
        "left_knee",
        "right_knee",
        "left_ankle",
        "right_ankle",
    ]
    .iter()
    .all(|n| has(n))
    {
        return None;
    }
    // The photo's bottom edge in the part map's rows.
    let bottom = match frame {
        Some(f) => (height as f32 - f.y0 as f32) * f.scale,
        None => height as f32,
    };
    Some(crate::describe::heuristic::leg_position(parts, bottom))
}

/// A lower garment counts as below the frame when the photo reaches less than this far down
/// the thigh ([`leg_reach`]): a waistband is all it shows, and neither a skirt's hem nor a
/// trouser leg can be told from it.
pub const MIN_LEG_REACH: f32 = 0.35;

/// Whether the lower garment reaches the photo's bottom edge: at least [`CUT_PIXELS`] of its
/// pixels in the last [`CUT_ROWS_SHARE`] of the rows (at least two rows).
pub fn hem_cut_by_frame(seg: &Segmentation) -> bool {
    let rows = ((CUT_ROWS_SHARE * seg.height as f32).ceil() as usize)
        .max(2)
        .min(seg.height);
    let start = (seg.height - rows) * seg.width;
    seg.labels[start..]
        .iter()
        .filter(|&&l| l == SegLabel::Lower)
        .count()
        >= CUT_PIXELS
}

/// See [`hem_cut_by_frame`].
pub const CUT_ROWS_SHARE: f32 = 0.01;
/// See [`hem_cut_by_frame`].
pub const CUT_PIXELS: usize = 20;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legs_below_the_photo_are_named_and_a_working_frame_is_undone() {
        use crate::parts::BodyPart;
        let (w, h) = (100usize, 200usize);
        let mut joints = vec![[50.0f32, 100.0, 1.0]; body::joints::NUM_JOINTS];
        for n in ["left_knee", "right_knee", "left_ankle", "right_ankle"] {
            joints[body::joints::joint_index(n).unwrap()][1] = 260.0;
        }
        let parts = PartMap {
            width: w,
            height: h,
            labels: vec![BodyPart::Background; w * h],
            joint: vec![0; w * h],
            depth: vec![f32::INFINITY; w * h],
            joints_2d: joints.clone(),
            crotch_y: 90.0,
            knee_y: 260.0,
            ankle_y: 300.0,
        };
        assert_eq!(parts_outside(&parts, None, w, h), vec!["knees", "feet"]);
        // The same joints at half scale in a working frame offset by 10 rows: back in the photo
        // they sit at rows 10 + 2 * y, so the hips (row 210) leave the 200-row photo too.
        let frame = WorkingFrame {
            full_width: w,
            full_height: h,
            x0: 0,
            y0: 10,
            width: w / 2,
            height: h / 2,
            scale: 0.5,
        };
        assert_eq!(
            parts_outside(&parts, Some(&frame), w, h),
            vec!["head", "hands", "hips", "knees", "feet"]
        );
    }

    #[test]
    fn the_photo_reaches_down_the_legs_as_far_as_its_bottom_edge() {
        let (w, h) = (100usize, 200usize);
        let mut joints = vec![[50.0f32, 0.0, 1.0]; body::joints::NUM_JOINTS];
        let mut set = |names: [&str; 2], y: f32| {
            for n in names {
                joints[body::joints::joint_index(n).unwrap()][1] = y;
            }
        };
        set(["left_hip", "right_hip"], 180.0);
        set(["left_knee", "right_knee"], 280.0);
        set(["left_ankle", "right_ankle"], 380.0);
        let parts = PartMap {
            width: w,
            height: h,
            labels: vec![crate::parts::BodyPart::Background; w * h],
            joint: vec![0; w * h],
            depth: vec![f32::INFINITY; w * h],
            joints_2d: joints,
            crotch_y: 190.0,
            knee_y: 280.0,
            ankle_y: 380.0,
        };
        // The bottom edge (row 200) is a fifth of the way from the hips to the knees.
        let reach = leg_reach(&parts, None, h).unwrap();
        assert!((reach - 0.2).abs() < 1e-6, "{reach}");
        assert!(reach < MIN_LEG_REACH);
        // In a half-scale working frame starting at photo row 0, the part map's rows are half
        // the photo's: a 400-row photo's bottom edge sits at part-map row 200 again.
        let frame = WorkingFrame {
            full_width: 2 * w,
            full_height: 2 * h,
            x0: 0,
            y0: 0,
            width: w,
            height: h,
            scale: 0.5,
        };
        let reach = leg_reach(&parts, Some(&frame), 2 * h).unwrap();
        assert!((reach - 0.2).abs() < 1e-6, "{reach}");
        // Past the knees the ankles count: row 330 is half way down the shins.
        assert!((leg_reach(&parts, None, 330).unwrap() - 1.5).abs() < 1e-6);
    }

    #[test]
    fn a_lower_garment_on_the_bottom_rows_is_cut() {
        let mut seg = Segmentation::background(100, 200);
        assert!(!hem_cut_by_frame(&seg));
        for l in &mut seg.labels[199 * 100..199 * 100 + 30] {
            *l = SegLabel::Lower;
        }
        assert!(hem_cut_by_frame(&seg));
        let mut high = Segmentation::background(100, 200);
        for l in &mut high.labels[150 * 100..151 * 100] {
            *l = SegLabel::Lower;
        }
        assert!(!hem_cut_by_frame(&high), "a hem inside the photo");
    }
}
