//! How the 163-bone MakeHuman rig folds onto the 55 SMPL-X joints.
//!
//! A joint's position is the mean of the listed `joint-*` cubes of the base
//! mesh (MakeHuman's own joint definition, so joints follow shape linearly).
//! Its skinning weight is the sum of the weights of the MakeHuman bones that
//! fold into it: a bone named in [`explicit_joint`] folds into that joint,
//! any other bone into the joint of its nearest such ancestor.
//!
//! The table printed by `cargo run --release -p body --example
//! convert_makehuman` (SMPL-X joint <- MakeHuman bones [position source]):
//!
//! ```text
//! pelvis           <- pelvis.L pelvis.R root spine05   [joint-pelvis]
//! left_hip         <- upperleg01.L upperleg02.L   [joint-l-upper-leg]
//! right_hip        <- upperleg01.R upperleg02.R   [joint-r-upper-leg]
//! spine1           <- spine03 spine04   [joint-spine-4]
//! left_knee        <- lowerleg01.L lowerleg02.L   [joint-l-knee]
//! right_knee       <- lowerleg01.R lowerleg02.R   [joint-r-knee]
//! spine2           <- spine02   [joint-spine-2]
//! left_ankle       <- foot.L   [joint-l-ankle]
//! right_ankle      <- foot.R   [joint-r-ankle]
//! spine3           <- breast.L breast.R spine01   [joint-spine-1]
//! left_foot        <- toe1-1.L .. toe5-3.L (all 14 toe bones)   [mean of joint-l-toe-{1..5}-1]
//! right_foot       <- toe1-1.R .. toe5-3.R (all 14 toe bones)   [mean of joint-r-toe-{1..5}-1]
//! neck             <- neck01 neck02 neck03   [joint-neck]
//! left_collar      <- clavicle.L shoulder01.L   [joint-l-clavicle]
//! right_collar     <- clavicle.R shoulder01.R   [joint-r-clavicle]
//! head             <- head and all face bones but the jaw's and eyes'
//!                     (levator*, oculi*, orbicularis* (lids), oris03/04/05/06
//!                     (upper lip), risorius*, special01/03/05/06, temporalis*)   [joint-head]
//! left_shoulder    <- upperarm01.L upperarm02.L   [joint-l-shoulder]
//! right_shoulder   <- upperarm01.R upperarm02.R   [joint-r-shoulder]
//! left_elbow       <- lowerarm01.L lowerarm02.L   [joint-l-elbow]
//! right_elbow      <- lowerarm01.R lowerarm02.R   [joint-r-elbow]
//! left_wrist       <- wrist.L metacarpal1..4.L   [joint-l-hand]
//! right_wrist      <- wrist.R metacarpal1..4.R   [joint-r-hand]
//! jaw              <- jaw special04 oris01 oris02 oris06.L/R oris07.L/R tongue*   [joint-mouth]
//! left_eye_smplhf  <- eye.L   [joint-l-eye]
//! right_eye_smplhf <- eye.R   [joint-r-eye]
//! {side}_index{k}  <- finger2-{k}.{S}   [joint-{s}-finger-2-{k}]   (k = 1, 2, 3)
//! {side}_middle{k} <- finger3-{k}.{S}   [joint-{s}-finger-3-{k}]
//! {side}_pinky{k}  <- finger5-{k}.{S}   [joint-{s}-finger-5-{k}]
//! {side}_ring{k}   <- finger4-{k}.{S}   [joint-{s}-finger-4-{k}]
//! {side}_thumb{k}  <- finger1-{k}.{S}   [joint-{s}-finger-1-{k}]
//! ```

use super::rig::Bone;
use crate::error::BodyError;
use crate::joints::{joint_index, JOINT_NAMES};

/// Splits an SMPL-X joint name into (side letter `l`/`r` or none, base name).
fn split_side(joint: &str) -> (Option<char>, &str) {
    if let Some(b) = joint.strip_prefix("left_") {
        (Some('l'), b)
    } else if let Some(b) = joint.strip_prefix("right_") {
        (Some('r'), b)
    } else {
        (None, joint)
    }
}

/// MakeHuman finger number (1 thumb .. 5 little) of an SMPL-X finger name.
fn finger_number(base: &str) -> Option<(u32, u32)> {
    let (name, k) = base.split_at(base.len().checked_sub(1)?);
    let k: u32 = k.parse().ok()?;
    let n = match name {
        "thumb" => 1,
        "index" => 2,
        "middle" => 3,
        "ring" => 4,
        "pinky" => 5,
        _ => return None,
    };
    Some((n, k))
}

/// The `joint-*` cubes whose mean is SMPL-X joint `j`'s position.
pub fn position_cubes(j: usize) -> Vec<String> {
    let (side, base) = split_side(JOINT_NAMES[j]);
    let s = side.unwrap_or('m');
    let one = |c: &str| vec![c.to_string()];
    match base {
        "pelvis" => one("joint-pelvis"),
        "hip" => one(&format!("joint-{s}-upper-leg")),
        "knee" => one(&format!("joint-{s}-knee")),
        "ankle" => one(&format!("joint-{s}-ankle")),
        "foot" => (1..=5).map(|t| format!("joint-{s}-toe-{t}-1")).collect(),
        "spine1" => one("joint-spine-4"),
        "spine2" => one("joint-spine-2"),
        "spine3" => one("joint-spine-1"),
        "neck" => one("joint-neck"),
        "collar" => one(&format!("joint-{s}-clavicle")),
        "head" => one("joint-head"),
        "shoulder" => one(&format!("joint-{s}-shoulder")),
        "elbow" => one(&format!("joint-{s}-elbow")),
        "wrist" => one(&format!("joint-{s}-hand")),
        "jaw" => one("joint-mouth"),
        "eye_smplhf" => one(&format!("joint-{s}-eye")),
        other => match finger_number(other) {
            Some((n, k)) => one(&format!("joint-{s}-finger-{n}-{k}")),
            None => Vec::new(),
        },
    }
}

/// The cube at the tip of SMPL-X finger joint `j`'s segment (`joint-*-finger-N-{k+1}`).
pub fn finger_tip_cube(j: usize) -> Option<String> {
    let (side, base) = split_side(JOINT_NAMES[j]);
    let (n, k) = finger_number(base)?;
    Some(format!("joint-{}-finger-{n}-{}", side?, k + 1))
}

/// The SMPL-X joint a bone folds into when named explicitly (see module docs).
pub fn explicit_joint(bone: &str) -> Option<String> {
    let (stem, side) = match bone.rsplit_once('.') {
        Some((s, "L")) => (s, Some("left_")),
        Some((s, "R")) => (s, Some("right_")),
        _ => (bone, None),
    };
    let mid = |n: &str| (side.is_none()).then(|| n.to_string());
    let sided = |n: &str| side.map(|p| format!("{p}{n}"));
    match stem {
        "root" | "spine05" => mid("pelvis"),
        "spine04" => mid("spine1"),
        "spine02" => mid("spine2"),
        "spine01" => mid("spine3"),
        "breast" => side.map(|_| "spine3".to_string()),
        "neck01" => mid("neck"),
        "head" => mid("head"),
        "jaw" => mid("jaw"),
        "eye" => sided("eye_smplhf"),
        "clavicle" => sided("collar"),
        "upperarm01" => sided("shoulder"),
        "lowerarm01" => sided("elbow"),
        "wrist" => sided("wrist"),
        "upperleg01" => sided("hip"),
        "lowerleg01" => sided("knee"),
        "foot" => sided("ankle"),
        "toe1-1" | "toe2-1" | "toe3-1" | "toe4-1" | "toe5-1" => sided("foot"),
        _ => {
            let rest = stem.strip_prefix("finger")?;
            let (n, k) = rest.split_once('-')?;
            let name = match n {
                "1" => "thumb",
                "2" => "index",
                "3" => "middle",
                "4" => "ring",
                "5" => "pinky",
                _ => return None,
            };
            let k: u32 = k.parse().ok().filter(|k| (1..=3).contains(k))?;
            sided(&format!("{name}{k}"))
        }
    }
}

/// The SMPL-X joint index every bone folds into (bones in `bones` order).
pub fn fold_bones(bones: &[Bone]) -> Result<Vec<usize>, BodyError> {
    bones
        .iter()
        .map(|b| {
            let mut cur = b;
            for _ in 0..=bones.len() {
                if let Some(j) = explicit_joint(&cur.name) {
                    return joint_index(&j).ok_or_else(|| {
                        BodyError::Invalid(format!("bone {} maps to unknown joint {j}", cur.name))
                    });
                }
                let p = cur.parent.as_deref().ok_or_else(|| {
                    BodyError::Invalid(format!(
                        "bone {} has no ancestor that maps to an SMPL-X joint",
                        b.name
                    ))
                })?;
                cur = bones.iter().find(|x| x.name == p).ok_or_else(|| {
                    BodyError::Invalid(format!("bone {}: parent {p} missing", cur.name))
                })?;
            }
            Err(BodyError::Invalid(format!("bone {}: parent cycle", b.name)))
        })
        .collect()
}

/// The mapping table as text: one line per SMPL-X joint, `joint <- bones [cubes]`.
pub fn mapping_table(bones: &[Bone], fold: &[usize]) -> String {
    let mut s = String::new();
    for (j, name) in JOINT_NAMES.iter().enumerate() {
        let bs: Vec<&str> = bones
            .iter()
            .zip(fold)
            .filter(|(_, &f)| f == j)
            .map(|(b, _)| b.name.as_str())
            .collect();
        s.push_str(&format!(
            "{name:<17} <- {}   [{}]\n",
            bs.join(" "),
            position_cubes(j).join(" + ")
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_joint_has_a_position_source() {
        for (j, name) in JOINT_NAMES.iter().enumerate() {
            assert!(!position_cubes(j).is_empty(), "{name}");
        }
        assert_eq!(
            position_cubes(joint_index("left_index2").unwrap()),
            vec!["joint-l-finger-2-2"]
        );
        assert_eq!(
            explicit_joint("finger1-3.R").as_deref(),
            Some("right_thumb3")
        );
        assert_eq!(explicit_joint("toe3-1.L").as_deref(), Some("left_foot"));
        assert_eq!(explicit_joint("levator02.L"), None);
    }
}
