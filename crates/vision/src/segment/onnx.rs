//! Garment segmentation with any ONNX human-parsing model (Sapiens, SCHP, ...) and a JSON label
//! map from its class ids to our labels.
//!
//! The label map file:
//! ```json
//! { "classes": {"0": "background", "5": "upper", "9": "lower", "2": "hair", "14": "skin"},
//!   "layout": "nchw", "input_size": [512, 384], "output_layout": "nchw",
//!   "scale": 1.0, "mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225],
//!   "use_person_mask": true }
//! ```
//! `classes` maps ids to `background`, `skin`, `hair`, `upper`, `lower` (or `dress`) and
//! `other` (or `shoes`); it may also be a list indexed by id. Unlisted ids are `other`.
//! Everything else is optional: the layout (NCHW/NHWC) and input size `[height, width]` are
//! read from the model when it has fixed shapes; the output layout is guessed (the smaller of
//! dims 1 and 3 is the class axis); pixels get `(rgb / 255 * scale - mean) / std`. The image
//! is resized to the input size, the logits are sampled back bilinearly and the argmax wins;
//! with `use_person_mask` pixels outside the person mask are background.

use std::path::{Path, PathBuf};

use tract_onnx::prelude::*;

use super::{check_sizes, GarmentSegmenter, SegLabel, Segmentation};
use crate::error::VisionError;
use crate::parts::PartMap;

/// The label map's JSON form.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct LabelMapFile {
    classes: serde_json::Value,
    layout: Option<String>,
    output_layout: Option<String>,
    input_size: Option<[usize; 2]>,
    scale: Option<f32>,
    mean: Option<[f32; 3]>,
    std: Option<[f32; 3]>,
    use_person_mask: Option<bool>,
}

/// A human-parsing ONNX model with a label map from its classes to ours.
pub struct OnnxParsingSegmenter {
    plan: std::sync::Arc<TypedRunnableModel>,
    model_path: PathBuf,
    nhwc: bool,
    output_nhwc: Option<bool>,
    in_h: usize,
    in_w: usize,
    scale: f32,
    mean: [f32; 3],
    std: [f32; 3],
    classes: Vec<SegLabel>,
    use_person_mask: bool,
}

impl OnnxParsingSegmenter {
    /// Loads `model` (ONNX) and its label map; errors name the file at fault.
    pub fn load(model: &Path, labelmap: &Path) -> Result<OnnxParsingSegmenter, VisionError> {
        let text = std::fs::read_to_string(labelmap).map_err(|source| VisionError::Io {
            path: labelmap.to_path_buf(),
            source,
        })?;
        let bad_map = |message: String| VisionError::Format {
            path: labelmap.to_path_buf(),
            message,
        };
        let map: LabelMapFile =
            serde_json::from_str(&text).map_err(|e| bad_map(format!("label map: {e}")))?;
        let classes = parse_classes(&map.classes).map_err(bad_map)?;
        let layout = match map
            .layout
            .as_deref()
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            None => None,
            Some("nchw") => Some(false),
            Some("nhwc") => Some(true),
            Some(o) => {
                return Err(bad_map(format!(
                    "layout {o:?}: expected \"nchw\" or \"nhwc\""
                )))
            }
        };
        let output_nhwc = match map
            .output_layout
            .as_deref()
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            None => None,
            Some("nchw") => Some(false),
            Some("nhwc") => Some(true),
            Some(o) => {
                return Err(bad_map(format!(
                    "output_layout {o:?}: expected \"nchw\" or \"nhwc\""
                )))
            }
        };
        let std = map.std.unwrap_or([1.0; 3]);
        if std.iter().any(|s| s.is_nan() || s.abs() <= 1e-12) {
            return Err(bad_map("std: expected non-zero values".into()));
        }
        let bad_model = |e: String| VisionError::Format {
            path: model.to_path_buf(),
            message: format!("ONNX model: {e}"),
        };
        let mut inf = tract_onnx::onnx()
            .model_for_path(model)
            .map_err(|e| bad_model(format!("{e:#}")))?;
        if let (Some([h, w]), Some(nhwc)) = (map.input_size, layout) {
            let shape = if nhwc { [1, h, w, 3] } else { [1, 3, h, w] };
            inf = inf
                .with_input_fact(0, f32::fact(shape).into())
                .map_err(|e| bad_model(format!("{e:#}")))?;
        }
        let typed = inf.into_typed().map_err(|e| {
            bad_model(format!(
                "{e:#} (if the model has dynamic input shapes, give \"layout\" and \"input_size\" in the label map)"
            ))
        })?;
        let fact = typed
            .input_fact(0)
            .map_err(|e| bad_model(format!("{e:#}")))?;
        let dims: Vec<usize> = fact
            .shape
            .as_concrete()
            .map(|d| d.to_vec())
            .ok_or_else(|| {
                bad_model(
                    "input shape is not fixed; give \"layout\" and \"input_size\" in the label map"
                        .into(),
                )
            })?;
        if dims.len() != 4 || dims[0] != 1 {
            return Err(bad_model(format!(
                "input shape {dims:?}: expected [1, 3, H, W] or [1, H, W, 3]"
            )));
        }
        let nhwc = match layout {
            Some(l) => l,
            None if dims[1] == 3 => false,
            None if dims[3] == 3 => true,
            None => {
                return Err(bad_model(format!(
                    "input shape {dims:?}: no axis of 3 colour channels"
                )))
            }
        };
        let (in_h, in_w) = if nhwc {
            (dims[1], dims[2])
        } else {
            (dims[2], dims[3])
        };
        let plan = typed
            .into_optimized()
            .and_then(|m| m.into_runnable())
            .map_err(|e| bad_model(format!("{e:#}")))?;
        Ok(OnnxParsingSegmenter {
            plan,
            model_path: model.to_path_buf(),
            nhwc,
            output_nhwc,
            in_h,
            in_w,
            scale: map.scale.unwrap_or(1.0),
            mean: map.mean.unwrap_or([0.0; 3]),
            std,
            classes,
            use_person_mask: map.use_person_mask.unwrap_or(true),
        })
    }

    /// The model's input size (height, width).
    pub fn input_size(&self) -> (usize, usize) {
        (self.in_h, self.in_w)
    }

    /// Runs the model: class logits, (classes, height, width) and the values class-major.
    fn logits(
        &self,
        rgb: &image::RgbImage,
    ) -> Result<(usize, usize, usize, Vec<f32>), VisionError> {
        let err = |m: String| VisionError::Model(format!("{}: {m}", self.model_path.display()));
        let small = image::imageops::resize(
            rgb,
            self.in_w as u32,
            self.in_h as u32,
            image::imageops::FilterType::Triangle,
        );
        let (h, w) = (self.in_h, self.in_w);
        let mut input = vec![0.0f32; 3 * h * w];
        for (k, p) in small.pixels().enumerate() {
            for c in 0..3 {
                let v = (p.0[c] as f32 / 255.0 * self.scale - self.mean[c]) / self.std[c];
                let at = if self.nhwc { k * 3 + c } else { c * h * w + k };
                input[at] = v;
            }
        }
        let shape = if self.nhwc {
            [1, h, w, 3]
        } else {
            [1, 3, h, w]
        };
        let t =
            Tensor::from_shape(&shape, &input).map_err(|e| err(format!("input tensor: {e}")))?;
        let outs = self
            .plan
            .run(tvec!(t.into()))
            .map_err(|e| err(format!("inference failed: {e:#}")))?;
        let out = outs.first().ok_or_else(|| err("no output".into()))?;
        let view = out
            .to_plain_array_view::<f32>()
            .map_err(|e| err(format!("output is not f32: {e}")))?;
        let d = view.shape().to_vec();
        if d.len() != 4 || d[0] != 1 {
            return Err(err(format!(
                "output shape {d:?}: expected [1, C, H, W] or [1, H, W, C]"
            )));
        }
        let nhwc = self.output_nhwc.unwrap_or(d[3] < d[1]);
        let (c, oh, ow) = if nhwc {
            (d[3], d[1], d[2])
        } else {
            (d[1], d[2], d[3])
        };
        let flat: Vec<f32> = view.iter().copied().collect();
        let data = if nhwc {
            let mut v = vec![0.0f32; flat.len()];
            for k in 0..oh * ow {
                for ci in 0..c {
                    v[ci * oh * ow + k] = flat[k * c + ci];
                }
            }
            v
        } else {
            flat
        };
        Ok((c, oh, ow, data))
    }
}

impl std::fmt::Debug for OnnxParsingSegmenter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxParsingSegmenter")
            .field("model", &self.model_path)
            .field(
                "input",
                &(
                    self.in_h,
                    self.in_w,
                    if self.nhwc { "nhwc" } else { "nchw" },
                ),
            )
            .field("classes", &self.classes)
            .finish()
    }
}

impl GarmentSegmenter for OnnxParsingSegmenter {
    fn segment(
        &self,
        rgb: &image::RgbImage,
        person_mask: &[f32],
        parts: &PartMap,
    ) -> Result<Segmentation, VisionError> {
        let (w, h) = check_sizes(rgb, person_mask, parts)?;
        let (c, oh, ow, logits) = self.logits(rgb)?;
        let mut seg = Segmentation::background(w, h);
        let (sx, sy) = (ow as f32 / w as f32, oh as f32 / h as f32);
        for i in 0..h {
            let v = ((i as f32 + 0.5) * sy - 0.5).clamp(0.0, (oh - 1) as f32);
            let (v0, fv) = (v.floor() as usize, v.fract());
            let v1 = (v0 + 1).min(oh - 1);
            for j in 0..w {
                let p = i * w + j;
                if self.use_person_mask && person_mask[p] < 0.5 {
                    continue;
                }
                let u = ((j as f32 + 0.5) * sx - 0.5).clamp(0.0, (ow - 1) as f32);
                let (u0, fu) = (u.floor() as usize, u.fract());
                let u1 = (u0 + 1).min(ow - 1);
                let mut best = (0usize, f32::NEG_INFINITY);
                for k in 0..c {
                    let m = &logits[k * oh * ow..(k + 1) * oh * ow];
                    let top = m[v0 * ow + u0] * (1.0 - fu) + m[v0 * ow + u1] * fu;
                    let bot = m[v1 * ow + u0] * (1.0 - fu) + m[v1 * ow + u1] * fu;
                    let s = top * (1.0 - fv) + bot * fv;
                    if s > best.1 {
                        best = (k, s);
                    }
                }
                seg.labels[p] = self.classes.get(best.0).copied().unwrap_or(SegLabel::Other);
            }
        }
        Ok(seg)
    }
}

/// Class id to label, from `{"id": "label"}` or `["label", ...]`.
fn parse_classes(v: &serde_json::Value) -> Result<Vec<SegLabel>, String> {
    let label = |s: &serde_json::Value| -> Result<SegLabel, String> {
        let name = s
            .as_str()
            .ok_or_else(|| format!("classes: {s} is not a label name"))?;
        SegLabel::from_name(name).ok_or_else(|| {
            format!(
                "classes: {name:?} is not one of background, skin, hair, upper, lower (dress), other (shoes)"
            )
        })
    };
    let pairs: Vec<(usize, SegLabel)> = match v {
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .map(|(i, s)| label(s).map(|l| (i, l)))
            .collect::<Result<_, _>>()?,
        serde_json::Value::Object(o) => o
            .iter()
            .map(|(k, s)| {
                let id = k
                    .trim()
                    .parse::<usize>()
                    .ok()
                    .filter(|&i| i < 4096)
                    .ok_or_else(|| format!("classes: key {k:?} is not a class id (0..4096)"))?;
                label(s).map(|l| (id, l))
            })
            .collect::<Result<_, _>>()?,
        _ => {
            return Err(
                "classes: expected an object {\"id\": \"label\"} or a list of labels".into(),
            )
        }
    };
    if pairs.is_empty() {
        return Err("classes: empty".into());
    }
    let n = pairs.iter().map(|p| p.0).max().unwrap_or(0) + 1;
    let mut out = vec![SegLabel::Other; n];
    for (i, l) in pairs {
        out[i] = l;
    }
    Ok(out)
}
