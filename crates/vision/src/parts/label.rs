//! Per-vertex body-part labels from the dominant skinning joint.

use body::joints::joint_index;
use body::BodyModel;

/// A coarse body part, as used to seed the garment colour models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum BodyPart {
    /// Not on the body.
    Background = 0,
    /// The front of the head (head, jaw, eyes; facing forward, below the hairline).
    Face = 1,
    /// The top and back of the head (where hair grows).
    HeadBack = 2,
    /// Wrists and fingers.
    Hands = 3,
    /// Shoulders, upper arms and forearms.
    Arms = 4,
    /// Spine, neck, collars and the upper pelvis.
    Torso = 5,
    /// Lower pelvis, hips (thighs) and knees (shins).
    Legs = 6,
    /// Ankles and feet.
    Feet = 7,
}

impl BodyPart {
    /// Every part, in `repr` order.
    pub const ALL: [BodyPart; 8] = [
        BodyPart::Background,
        BodyPart::Face,
        BodyPart::HeadBack,
        BodyPart::Hands,
        BodyPart::Arms,
        BodyPart::Torso,
        BodyPart::Legs,
        BodyPart::Feet,
    ];

    /// A display colour for debug images.
    pub fn colour(self) -> [u8; 3] {
        match self {
            BodyPart::Background => [0, 0, 0],
            BodyPart::Face => [255, 200, 160],
            BodyPart::HeadBack => [120, 60, 20],
            BodyPart::Hands => [255, 120, 200],
            BodyPart::Arms => [80, 200, 80],
            BodyPart::Torso => [60, 90, 230],
            BodyPart::Legs => [230, 200, 40],
            BodyPart::Feet => [200, 40, 40],
        }
    }
}

/// Height above the head joint (rest pose, metres) from which the head counts as head top.
const HAIRLINE_ABOVE_HEAD_JOINT: f32 = 0.07;
/// Forward offset from the head joint (rest pose, metres) behind which the head counts as back.
const FACE_FRONT_OF_HEAD_JOINT: f32 = 0.035;

/// The part of each vertex of `model` (rest-pose geometry decides face vs head back and the
/// upper vs lower pelvis).
pub fn vertex_parts(model: &BodyModel) -> Vec<BodyPart> {
    let rest_joints = model.regressor.regress(&model.template);
    let head = joint_index("head").unwrap_or(15);
    let pelvis = joint_index("pelvis").unwrap_or(0);
    let joint_part = joint_parts();
    (0..model.num_vertices())
        .map(|v| {
            let mut best = (usize::MAX, f32::NEG_INFINITY);
            for (j, w) in model.skin.influences(v) {
                if w > best.1 {
                    best = (j, w);
                }
            }
            let Some(&part) = joint_part.get(best.0) else {
                return BodyPart::Torso;
            };
            let p = model.template[v];
            match part {
                BodyPart::Face => {
                    let h = rest_joints.get(head).copied().unwrap_or([0.0; 3]);
                    let top = p[1] - h[1] > HAIRLINE_ABOVE_HEAD_JOINT;
                    let back = p[2] - h[2] < FACE_FRONT_OF_HEAD_JOINT;
                    if top || back {
                        BodyPart::HeadBack
                    } else {
                        BodyPart::Face
                    }
                }
                BodyPart::Torso if best.0 == pelvis => {
                    let py = rest_joints.get(pelvis).map_or(0.0, |j| j[1]);
                    if p[1] < py {
                        BodyPart::Legs
                    } else {
                        BodyPart::Torso
                    }
                }
                other => other,
            }
        })
        .collect()
}

/// The part of each SMPL-X joint (head joints map to `Face`, refined by geometry).
fn joint_parts() -> Vec<BodyPart> {
    body::joints::JOINT_NAMES
        .iter()
        .map(|name| match *name {
            "head" | "jaw" | "left_eye_smplhf" | "right_eye_smplhf" => BodyPart::Face,
            "pelvis" | "spine1" | "spine2" | "spine3" | "neck" | "left_collar" | "right_collar" => {
                BodyPart::Torso
            }
            "left_hip" | "right_hip" | "left_knee" | "right_knee" => BodyPart::Legs,
            "left_ankle" | "right_ankle" | "left_foot" | "right_foot" => BodyPart::Feet,
            "left_shoulder" | "right_shoulder" | "left_elbow" | "right_elbow" => BodyPart::Arms,
            _ => BodyPart::Hands,
        })
        .collect()
}
