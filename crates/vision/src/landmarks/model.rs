//! The MediaPipe pose-landmark network (ONNX, embedded), loaded once with
//! tract-onnx, and its raw outputs for one crop.

use super::roi::CROP;
use crate::error::VisionError;
use std::sync::{Arc, OnceLock};
use tract_onnx::prelude::*;

/// The embedded ONNX file (Apache-2.0, see `models/LICENSE`).
static MODEL_BYTES: &[u8] = include_bytes!("../../models/pose_landmark_full.onnx");

/// Number of landmarks the network outputs (33 body + 2 auxiliary + 4 unused by us).
pub const NUM_RAW: usize = 39;

type Plan = Arc<TypedRunnableModel>;

/// The raw outputs of one inference, identified by shape.
#[derive(Debug, Clone)]
pub struct RawOutput {
    /// Per landmark: x, y, z in crop pixels, visibility logit, presence logit.
    pub landmarks: Vec<[f32; 5]>,
    /// Pose presence probability.
    pub presence: f32,
    /// Segmentation logits, `CROP * CROP`, row-major.
    pub segmentation: Vec<f32>,
    /// World landmarks in metres (crop-aligned axes), origin between the hips.
    pub world: Vec<[f32; 3]>,
}

fn load() -> Result<Plan, String> {
    let mut r = MODEL_BYTES;
    tract_onnx::onnx()
        .model_for_read(&mut r)
        .and_then(|m| {
            m.with_input_fact(0, f32::fact([1, CROP, CROP, 3]).into())?
                .into_optimized()?
                .into_runnable()
        })
        .map_err(|e| format!("cannot load the embedded pose_landmark_full.onnx: {e:#}"))
}

fn plan() -> Result<&'static Plan, VisionError> {
    static PLAN: OnceLock<Result<Plan, String>> = OnceLock::new();
    PLAN.get_or_init(load)
        .as_ref()
        .map_err(|e| VisionError::Model(e.clone()))
}

/// Loads the network now (it loads lazily on first use otherwise).
pub fn warm_up() -> Result<(), VisionError> {
    plan().map(|_| ())
}

/// Runs the network on one NHWC crop (`CROP * CROP * 3` floats, RGB in [0, 1]).
pub fn infer(input: &[f32]) -> Result<RawOutput, VisionError> {
    if input.len() != CROP * CROP * 3 {
        return Err(VisionError::Invalid(format!(
            "network input has {} floats, expected {}",
            input.len(),
            CROP * CROP * 3
        )));
    }
    let plan = plan()?;
    let t = Tensor::from_shape(&[1, CROP, CROP, 3], input)
        .map_err(|e| VisionError::Model(format!("input tensor: {e}")))?;
    let outs = plan
        .run(tvec!(t.into()))
        .map_err(|e| VisionError::Model(format!("inference failed: {e:#}")))?;
    let mut landmarks = None;
    let mut presence = None;
    let mut segmentation = None;
    let mut world = None;
    for o in outs.iter() {
        let v: Vec<f32> = o
            .to_plain_array_view::<f32>()
            .map_err(|e| VisionError::Model(format!("output is not f32: {e}")))?
            .iter()
            .copied()
            .collect();
        match v.len() {
            n if n == NUM_RAW * 5 => {
                landmarks = Some(
                    v.chunks_exact(5)
                        .map(|c| [c[0], c[1], c[2], c[3], c[4]])
                        .collect(),
                )
            }
            1 => presence = Some(v[0]),
            n if n == CROP * CROP => segmentation = Some(v),
            n if n == NUM_RAW * 3 => {
                world = Some(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
            }
            _ => {}
        }
    }
    match (landmarks, presence, segmentation, world) {
        (Some(landmarks), Some(presence), Some(segmentation), Some(world)) => Ok(RawOutput {
            landmarks,
            presence,
            segmentation,
            world,
        }),
        _ => Err(VisionError::Model(
            "the network's outputs do not have the expected shapes".into(),
        )),
    }
}
