//! `video.json`: the metadata of one real-video sequence, parsed strictly (every key checked,
//! unknown keys refused) so a typo is an error naming the key, not a silent default.

use crate::data::check::{data_err, read_json_value};
use body::MacroSliders;
use serde_json::{Map, Value};
use std::path::Path;
use vision::describe::GarmentDescription;

/// The keys `video.json` may hold.
pub const VIDEO_KEYS: [&str; 8] = [
    "fps",
    "frames",
    "width",
    "height",
    "input",
    "description",
    "betas",
    "macro",
];

/// The largest image side accepted (the renderer's limit).
const MAX_SIDE: u64 = 16384;

/// The content of a `video.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoMeta {
    /// Frames per second (> 0).
    pub fps: f32,
    /// Number of frames (>= 1); frame files are numbered `0..frames`.
    pub frames: usize,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// The input photo's frame (`input.frame`, default 0).
    pub input_frame: usize,
    /// The garment description τ, where given.
    pub description: Option<GarmentDescription>,
    /// SMPL-X shape coefficients, where given (override the pose files' `betas`).
    pub betas: Option<Vec<f32>>,
    /// Built-in body macro sliders, where given (instead of betas).
    pub macro_sliders: Option<MacroSliders>,
}

/// Reads and validates `video.json` at `path`.
pub fn read_video_json(path: &Path) -> crate::Result<VideoMeta> {
    let v = read_json_value(path)?;
    let Value::Object(obj) = v else {
        return Err(data_err(
            path,
            format!("expected a JSON object with keys {VIDEO_KEYS:?}"),
        ));
    };
    if let Some(k) = obj.keys().find(|k| !VIDEO_KEYS.contains(&k.as_str())) {
        return Err(data_err(
            path,
            format!("unknown key '{k}' (accepted keys: {VIDEO_KEYS:?})"),
        ));
    }
    let fps = required(path, &obj, "fps", "a number > 0")?
        .as_f64()
        .filter(|x| x.is_finite() && *x > 0.0)
        .ok_or_else(|| garbled(path, &obj, "fps", "a number > 0"))? as f32;
    let frames = integer(path, &obj, "frames", 1, u32::MAX as u64)? as usize;
    let width = integer(path, &obj, "width", 1, MAX_SIDE)? as u32;
    let height = integer(path, &obj, "height", 1, MAX_SIDE)? as u32;
    let input_frame = input(path, &obj, frames)?;
    let description = match obj.get("description") {
        None | Some(Value::Null) => None,
        Some(d) => Some(
            GarmentDescription::from_json_value(d, "video.json")
                .map_err(|e| data_err(path, format!("key 'description': {e}")))?,
        ),
    };
    let betas = match obj.get("betas") {
        None | Some(Value::Null) => None,
        Some(b) => Some(
            b.as_array()
                .and_then(|a| {
                    a.iter()
                        .map(|x| x.as_f64().filter(|x| x.is_finite()).map(|x| x as f32))
                        .collect::<Option<Vec<f32>>>()
                })
                .ok_or_else(|| garbled(path, &obj, "betas", "an array of finite numbers"))?,
        ),
    };
    let macro_sliders = match obj.get("macro") {
        None | Some(Value::Null) => None,
        Some(m) => Some(macro_sliders(path, m)?),
    };
    if betas.is_some() && macro_sliders.is_some() {
        return Err(data_err(
            path,
            "both 'betas' and 'macro' are given; the shape is one or the other",
        ));
    }
    Ok(VideoMeta {
        fps,
        frames,
        width,
        height,
        input_frame,
        description,
        betas,
        macro_sliders,
    })
}

fn required<'a>(
    path: &Path,
    obj: &'a Map<String, Value>,
    key: &str,
    expected: &str,
) -> crate::Result<&'a Value> {
    obj.get(key)
        .ok_or_else(|| data_err(path, format!("missing key '{key}' (expected {expected})")))
}

fn garbled(path: &Path, obj: &Map<String, Value>, key: &str, expected: &str) -> crate::TrainError {
    let got = obj.get(key).map(Value::to_string).unwrap_or_default();
    data_err(path, format!("key '{key}': expected {expected}, got {got}"))
}

fn integer(
    path: &Path,
    obj: &Map<String, Value>,
    key: &str,
    min: u64,
    max: u64,
) -> crate::Result<u64> {
    let expected = format!("an integer in {min}..={max}");
    required(path, obj, key, &expected)?
        .as_u64()
        .filter(|x| (min..=max).contains(x))
        .ok_or_else(|| garbled(path, obj, key, &expected))
}

fn input(path: &Path, obj: &Map<String, Value>, frames: usize) -> crate::Result<usize> {
    let Some(v) = obj.get("input") else {
        return Ok(0);
    };
    let expected = format!("{{\"frame\": K}} with K in 0..{frames}");
    let o = v
        .as_object()
        .ok_or_else(|| garbled(path, obj, "input", &expected))?;
    if let Some(k) = o.keys().find(|k| !matches!(k.as_str(), "frame" | "view")) {
        return Err(data_err(
            path,
            format!("key 'input': unknown key '{k}' (expected {expected})"),
        ));
    }
    if o.get("view").is_some_and(|x| x.as_u64() != Some(0)) {
        return Err(data_err(
            path,
            "key 'input': 'view' must be 0 (a real-video sequence has one view)",
        ));
    }
    o.get("frame")
        .and_then(Value::as_u64)
        .filter(|&k| (k as usize) < frames)
        .map(|k| k as usize)
        .ok_or_else(|| garbled(path, obj, "input", &expected))
}

fn macro_sliders(path: &Path, m: &Value) -> crate::Result<MacroSliders> {
    let s: MacroSliders = serde_json::from_value(m.clone()).map_err(|e| {
        data_err(
            path,
            format!(
                "key 'macro': {e} (expected {{gender, age, muscle, weight, height, proportions}} in [0, 1])"
            ),
        )
    })?;
    let vals = [s.gender, s.age, s.muscle, s.weight, s.height, s.proportions];
    if vals.iter().any(|x| !(0.0..=1.0).contains(x)) {
        return Err(data_err(
            path,
            format!("key 'macro': every slider must lie in [0, 1], got {vals:?}"),
        ));
    }
    Ok(s)
}
