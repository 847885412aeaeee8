//! A fixed garment description: from a category name (`--garment skirt`) or a user JSON file.

use std::path::Path;

use super::{GarmentDescriber, GarmentDescription, CATEGORIES};
use crate::error::VisionError;
use crate::parts::PartMap;
use crate::segment::Segmentation;

/// Returns the same description for every image.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedDescriber {
    /// The description returned.
    pub description: GarmentDescription,
}

impl FixedDescriber {
    /// From a category name; `skirt_like` follows the category, the rest is unknown.
    pub fn from_category(category: &str) -> Result<FixedDescriber, VisionError> {
        let c = category.trim().to_ascii_lowercase();
        if !CATEGORIES.contains(&c.as_str()) {
            return Err(VisionError::Invalid(format!(
                "garment category {category:?} is not one of {CATEGORIES:?}"
            )));
        }
        Ok(FixedDescriber {
            description: GarmentDescription {
                skirt_like: GarmentDescription::category_is_skirt_like(&c),
                category: c,
                colour: "unknown".into(),
                colour_rgb: [128, 128, 128],
                texture: "solid".into(),
                material: "unknown".into(),
                length: None,
                source: "fixed".into(),
            },
        })
    }

    /// From a JSON file holding one description (schema-checked; errors name the file).
    pub fn from_json_file(path: &Path) -> Result<FixedDescriber, VisionError> {
        let text = std::fs::read_to_string(path).map_err(|source| VisionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json_str(&text, path)
    }

    /// From JSON text; `path` is only used in error messages.
    pub fn from_json_str(text: &str, path: &Path) -> Result<FixedDescriber, VisionError> {
        let bad = |message: String| VisionError::Format {
            path: path.to_path_buf(),
            message,
        };
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("not valid JSON: {e}")))?;
        let source = format!("file:{}", path.display());
        let description = GarmentDescription::from_json_value(&v, &source).map_err(bad)?;
        Ok(FixedDescriber { description })
    }
}

impl GarmentDescriber for FixedDescriber {
    fn describe(
        &self,
        _rgb: &image::RgbImage,
        _seg: &Segmentation,
        _parts: &PartMap,
    ) -> Result<GarmentDescription, VisionError> {
        Ok(self.description.clone())
    }
}
