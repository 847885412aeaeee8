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
            DescriberChoice::Vlm { endpoint, model } => {
                Box::new(OpenAiDescriber::new(endpoint, model))
            }
        })
    }
}
