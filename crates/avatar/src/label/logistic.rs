//! The trainable f_label: logistic regression over the cue features, trained by full-batch
//! gradient descent with L2 on labelled Gaussians (the synthetic set), saved and loaded as JSON.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::cues::{Cues, NUM_FEATURES};
use super::GarmentClassifier;
use crate::error::{AvatarError, Result};

/// Logistic regression weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogisticClassifier {
    /// Format tag `forwardrobe.label.logistic`.
    pub format: String,
    /// One weight per feature.
    pub weights: Vec<f32>,
    /// Bias.
    pub bias: f32,
}

/// Format tag of the weights file.
pub const LOGISTIC_FORMAT: &str = "forwardrobe.label.logistic";

/// The shipped weights (JSON).
const SHIPPED: &str = include_str!("../../assets/label_logistic.json");

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

impl LogisticClassifier {
    /// Trains on `(cues, labels)` pairs (label 1 = garment) for `iters` steps of rate `lr`.
    pub fn train(sets: &[(&Cues, &[bool])], iters: usize, lr: f32, l2: f32) -> Result<Self> {
        let rows: Vec<([f32; NUM_FEATURES], f32)> = sets
            .iter()
            .flat_map(|(c, y)| (0..c.len()).map(move |i| (c.row(i), y[i] as u8 as f32)))
            .collect();
        if rows.is_empty() {
            return Err(AvatarError::Invalid("train: no labelled Gaussians".into()));
        }
        let n = rows.len() as f32;
        let mut w = [0.0f32; NUM_FEATURES];
        let mut b = 0.0f32;
        for _ in 0..iters {
            let mut gw = [0.0f64; NUM_FEATURES];
            let mut gb = 0.0f64;
            for (x, y) in &rows {
                let z: f32 = b + x.iter().zip(&w).map(|(a, c)| a * c).sum::<f32>();
                let e = (sigmoid(z) - y) as f64;
                for k in 0..NUM_FEATURES {
                    gw[k] += e * x[k] as f64;
                }
                gb += e;
            }
            for k in 0..NUM_FEATURES {
                w[k] -= lr * (gw[k] as f32 / n + l2 * w[k]);
            }
            b -= lr * gb as f32 / n;
        }
        Ok(LogisticClassifier {
            format: LOGISTIC_FORMAT.into(),
            weights: w.to_vec(),
            bias: b,
        })
    }

    /// Writes the weights as JSON (atomically).
    pub fn save(&self, path: &Path) -> Result<()> {
        let s = serde_json::to_string_pretty(self)
            .map_err(|e| AvatarError::Invalid(format!("classifier JSON: {e}")))?;
        render::write_atomic(path, s.as_bytes()).map_err(AvatarError::from)
    }

    /// Reads and checks a weights file.
    pub fn load(path: &Path) -> Result<Self> {
        let s = std::fs::read_to_string(path).map_err(|e| AvatarError::io(path, e))?;
        Self::from_json_str(&s, path)
    }

    /// The weights shipped with the project (`assets/label_logistic.json`), trained on
    /// synthetic subjects by `tests/labeling_synthetic.rs` (regenerate with
    /// `FORWARDROBE_WRITE_LABEL_WEIGHTS=1 cargo test --release -p avatar --test labeling_synthetic`).
    pub fn shipped() -> Result<Self> {
        Self::from_json_str(SHIPPED, Path::new("<embedded label_logistic.json>"))
    }

    /// Parses and checks weights JSON; `path` names the source in errors.
    pub fn from_json_str(s: &str, path: &Path) -> Result<Self> {
        let c: LogisticClassifier = serde_json::from_str(s)
            .map_err(|e| AvatarError::format(path, format!("classifier JSON: {e}")))?;
        if c.format != LOGISTIC_FORMAT {
            return Err(AvatarError::format(
                path,
                format!("format {:?}, expected {LOGISTIC_FORMAT:?}", c.format),
            ));
        }
        if c.weights.len() != NUM_FEATURES {
            return Err(AvatarError::format(
                path,
                format!(
                    "{} weights, this build's features need {NUM_FEATURES}",
                    c.weights.len()
                ),
            ));
        }
        if c.weights.iter().chain([&c.bias]).any(|v| !v.is_finite()) {
            return Err(AvatarError::format(
                path,
                "weights hold NaN or infinite values",
            ));
        }
        Ok(c)
    }
}

impl GarmentClassifier for LogisticClassifier {
    fn predict(&self, c: &Cues) -> Vec<f32> {
        (0..c.len())
            .map(|i| {
                let x = c.row(i);
                sigmoid(self.bias + x.iter().zip(&self.weights).map(|(a, b)| a * b).sum::<f32>())
            })
            .collect()
    }
}
