//! Which describer a front end uses: the one place that turns a user's choice (a fixed
//! category or JSON file, an OpenAI-compatible endpoint, or the image heuristics) into a
//! [`GarmentDescriber`].

use super::{FixedDescriber, GarmentDescriber, HeuristicDescriber, OpenAiDescriber};
use crate::VisionError;
use std::path::Path;

/// How the garment gets its description.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum DescriberChoice {
    /// The image heuristics (the default).
    #[default]
    Heuristic,
    /// A fixed description: a category name (`skirt`, `trousers`, ...) or a JSON file.
    Fixed(String),
    /// An OpenAI-compatible vision-language endpoint and its model name.
    Vlm {
        /// The endpoint URL (e.g. `http://localhost:8000`).
        endpoint: String,
        /// The model name.
        model: String,
    },
}

impl DescriberChoice {
    /// The describer: a fixed one is read (its JSON file checked) now, so a bad choice fails
    /// before any work.
    pub fn describer(&self) -> Result<Box<dyn GarmentDescriber + Send + Sync>, VisionError> {
        Ok(match self {
            DescriberChoice::Heuristic => Box::new(HeuristicDescriber::default()),
            DescriberChoice::Fixed(g) => {
                let p = Path::new(g);
                Box::new(if g.ends_with(".json") || p.is_file() {
                    FixedDescriber::from_json_file(p)?
                } else {
                    FixedDescriber::from_category(g)
                        .map_err(|e| VisionError::Invalid(format!("garment {g:?}: {e}")))?
                })
            }
            DescriberChoice::Vlm { endpoint, model } => Box::new(VlmWithFallback {
                vlm: OpenAiDescriber::new(endpoint, model),
                rules: HeuristicDescriber::default(),
                warnings: std::sync::Mutex::new(Vec::new()),
            }),
        })
    }
}

/// The VLM describer, falling back to the image heuristics (with a warning) when the endpoint
/// times out, answers with an HTTP error or gives an answer that fails the schema.
struct VlmWithFallback {
    vlm: OpenAiDescriber,
    rules: HeuristicDescriber,
    warnings: std::sync::Mutex<Vec<String>>,
}

impl GarmentDescriber for VlmWithFallback {
    fn describe(
        &self,
        rgb: &image::RgbImage,
        seg: &crate::segment::Segmentation,
        parts: &crate::parts::PartMap,
    ) -> Result<super::GarmentDescription, VisionError> {
        match self.vlm.describe(rgb, seg, parts) {
            Ok(d) => Ok(d),
            Err(e @ VisionError::NoGarment(_)) => Err(e),
            Err(e) => {
                if let Ok(mut w) = self.warnings.lock() {
                    w.push(format!(
                        "the VLM describer failed ({e}); the garment is described by the image \
                         rules instead"
                    ));
                }
                self.rules.describe(rgb, seg, parts)
            }
        }
    }

    fn take_warnings(&self) -> Vec<String> {
        self.warnings
            .lock()
            .map(|mut w| std::mem::take(&mut *w))
            .unwrap_or_default()
    }
}
