//! BlazePose's 33 landmark names and indices.

/// Number of BlazePose body landmarks.
pub const NUM_LANDMARKS: usize = 33;

/// Landmark names in BlazePose order (odd indices are the body's left).
pub const LANDMARK_NAMES: [&str; NUM_LANDMARKS] = [
    "nose",
    "left_eye_inner",
    "left_eye",
    "left_eye_outer",
    "right_eye_inner",
    "right_eye",
    "right_eye_outer",
    "left_ear",
    "right_ear",
    "mouth_left",
    "mouth_right",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_pinky",
    "right_pinky",
    "left_index",
    "right_index",
    "left_thumb",
    "right_thumb",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
    "left_heel",
    "right_heel",
    "left_foot_index",
    "right_foot_index",
];

/// Nose.
pub const NOSE: usize = 0;
/// Left eye.
pub const LEFT_EYE: usize = 2;
/// Right eye.
pub const RIGHT_EYE: usize = 5;
/// Left ear.
pub const LEFT_EAR: usize = 7;
/// Right ear.
pub const RIGHT_EAR: usize = 8;
/// Left shoulder.
pub const LEFT_SHOULDER: usize = 11;
/// Right shoulder.
pub const RIGHT_SHOULDER: usize = 12;
/// Left elbow.
pub const LEFT_ELBOW: usize = 13;
/// Right elbow.
pub const RIGHT_ELBOW: usize = 14;
/// Left wrist.
pub const LEFT_WRIST: usize = 15;
/// Right wrist.
pub const RIGHT_WRIST: usize = 16;
/// Left hip.
pub const LEFT_HIP: usize = 23;
/// Right hip.
pub const RIGHT_HIP: usize = 24;
/// Left knee.
pub const LEFT_KNEE: usize = 25;
/// Right knee.
pub const RIGHT_KNEE: usize = 26;
/// Left ankle.
pub const LEFT_ANKLE: usize = 27;
/// Right ankle.
pub const RIGHT_ANKLE: usize = 28;
/// Left heel.
pub const LEFT_HEEL: usize = 29;
/// Right heel.
pub const RIGHT_HEEL: usize = 30;
/// Left foot index (toe tip).
pub const LEFT_FOOT_INDEX: usize = 31;
/// Right foot index (toe tip).
pub const RIGHT_FOOT_INDEX: usize = 32;
/// Auxiliary landmark: body centre (MediaPipe's ROI centre).
pub const AUX_CENTRE: usize = 33;
/// Auxiliary landmark: the point giving the ROI's size and rotation.
pub const AUX_SIZE: usize = 34;
