//! The 55-joint SMPL-X skeleton: names, order and parents (as in the smplx package).

/// Number of joints of the SMPL-X skeleton.
pub const NUM_JOINTS: usize = 55;

/// Joint names in SMPL-X order.
pub const JOINT_NAMES: [&str; NUM_JOINTS] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "jaw",
    "left_eye_smplhf",
    "right_eye_smplhf",
    "left_index1",
    "left_index2",
    "left_index3",
    "left_middle1",
    "left_middle2",
    "left_middle3",
    "left_pinky1",
    "left_pinky2",
    "left_pinky3",
    "left_ring1",
    "left_ring2",
    "left_ring3",
    "left_thumb1",
    "left_thumb2",
    "left_thumb3",
    "right_index1",
    "right_index2",
    "right_index3",
    "right_middle1",
    "right_middle2",
    "right_middle3",
    "right_pinky1",
    "right_pinky2",
    "right_pinky3",
    "right_ring1",
    "right_ring2",
    "right_ring3",
    "right_thumb1",
    "right_thumb2",
    "right_thumb3",
];

/// Parent of each joint in SMPL-X order (`-1` for the root).
pub const JOINT_PARENTS: [i32; NUM_JOINTS] = [
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15, 15, 20, 25,
    26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49,
    50, 21, 52, 53,
];

/// Index of a joint by SMPL-X name.
pub fn joint_index(name: &str) -> Option<usize> {
    JOINT_NAMES.iter().position(|n| *n == name)
}

/// Index of the left/right mirror joint (itself for joints on the mid-line).
pub fn mirror_joint(j: usize) -> usize {
    let name = JOINT_NAMES[j];
    let swapped = if let Some(rest) = name.strip_prefix("left_") {
        format!("right_{rest}")
    } else if let Some(rest) = name.strip_prefix("right_") {
        format!("left_{rest}")
    } else {
        return j;
    };
    joint_index(&swapped).unwrap_or(j)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_precede_children() {
        for (j, &p) in JOINT_PARENTS.iter().enumerate().skip(1) {
            assert!(p >= 0 && (p as usize) < j, "joint {j} parent {p}");
        }
        assert_eq!(JOINT_PARENTS[0], -1);
    }

    #[test]
    fn mirror_is_an_involution() {
        for j in 0..NUM_JOINTS {
            assert_eq!(mirror_joint(mirror_joint(j)), j);
        }
        assert_eq!(mirror_joint(joint_index("left_hip").unwrap()), 2);
        assert_eq!(mirror_joint(0), 0);
    }
}
