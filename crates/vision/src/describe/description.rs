//! The garment description type, its vocabulary and its strict JSON validation.

use serde::{Deserialize, Serialize};

/// Known garment categories; the skirt-like ones are `skirt` and `dress`.
pub const CATEGORIES: [&str; 9] = [
    "skirt", "dress", "trousers", "shorts", "top", "jumpsuit", "jacket", "coat", "other",
];
/// Known textures.
pub const TEXTURES: [&str; 5] = ["solid", "striped", "checked", "dotted", "patterned"];
/// Known lengths (of lower garments and dresses).
pub const LENGTHS: [&str; 4] = ["mini", "knee", "midi", "ankle"];

/// The structured garment description tau (stable JSON: these field names, this order).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GarmentDescription {
    /// One of [`CATEGORIES`].
    pub category: String,
    /// True when the garment spans the space between the legs (skirts, dresses).
    pub skirt_like: bool,
    /// Colour name (e.g. `navy blue`).
    pub colour: String,
    /// Representative sRGB colour.
    pub colour_rgb: [u8; 3],
    /// One of [`TEXTURES`].
    pub texture: String,
    /// Material (`unknown` unless there is visible evidence).
    pub material: String,
    /// One of [`LENGTHS`], or none (tops).
    pub length: Option<String>,
    /// Where the description came from (`heuristic`, `fixed`, `file:...`, `openai:...`).
    pub source: String,
}

/// The fields a description must have (`source` is optional in input and filled in by us).
const FIELDS: [&str; 7] = [
    "category",
    "skirt_like",
    "colour",
    "colour_rgb",
    "texture",
    "material",
    "length",
];

impl GarmentDescription {
    /// True for categories that are skirt-like by default.
    pub fn category_is_skirt_like(category: &str) -> bool {
        matches!(category, "skirt" | "dress")
    }

    /// Parses and validates a JSON object with exactly the fields of a description (`source`
    /// may be missing and is then set to `source`). Errors say which field is wrong and why.
    pub fn from_json_value(
        v: &serde_json::Value,
        source: &str,
    ) -> Result<GarmentDescription, String> {
        let obj = v
            .as_object()
            .ok_or_else(|| format!("expected a JSON object, got {}", kind(v)))?;
        let unknown: Vec<&str> = obj
            .keys()
            .map(String::as_str)
            .filter(|k| !FIELDS.contains(k) && *k != "source")
            .collect();
        if !unknown.is_empty() {
            return Err(format!(
                "unknown field(s) {unknown:?}; expected exactly {FIELDS:?} (and optional \"source\")"
            ));
        }
        let missing: Vec<&str> = FIELDS
            .iter()
            .copied()
            .filter(|k| !obj.contains_key(*k))
            .collect();
        if !missing.is_empty() {
            return Err(format!("missing field(s) {missing:?}"));
        }
        let string = |k: &str| -> Result<String, String> {
            obj[k]
                .as_str()
                .map(|s| s.trim().to_ascii_lowercase())
                .ok_or_else(|| format!("\"{k}\": expected a string, got {}", kind(&obj[k])))
        };
        let one_of = |k: &str, allowed: &[&str]| -> Result<String, String> {
            let s = string(k)?;
            if allowed.contains(&s.as_str()) {
                Ok(s)
            } else {
                Err(format!("\"{k}\": {s:?} is not one of {allowed:?}"))
            }
        };
        let category = one_of("category", &CATEGORIES)?;
        let skirt_like = obj["skirt_like"].as_bool().ok_or_else(|| {
            format!(
                "\"skirt_like\": expected true or false, got {}",
                kind(&obj["skirt_like"])
            )
        })?;
        let colour = string("colour")?;
        if colour.is_empty() {
            return Err("\"colour\": expected a colour name, got an empty string".into());
        }
        let rgb = obj["colour_rgb"]
            .as_array()
            .filter(|a| a.len() == 3)
            .ok_or_else(|| {
                format!(
                    "\"colour_rgb\": expected [r, g, b] with 0..=255 integers, got {}",
                    obj["colour_rgb"]
                )
            })?;
        let mut colour_rgb = [0u8; 3];
        for (dst, c) in colour_rgb.iter_mut().zip(rgb) {
            *dst = c
                .as_u64()
                .filter(|&c| c <= 255)
                .ok_or_else(|| format!("\"colour_rgb\": {c} is not an integer in 0..=255"))?
                as u8;
        }
        let texture = one_of("texture", &TEXTURES)?;
        let material = string("material")?;
        let material = if material.is_empty() {
            "unknown".to_string()
        } else {
            material
        };
        let length = match &obj["length"] {
            serde_json::Value::Null => None,
            _ => Some(one_of("length", &LENGTHS)?),
        };
        let source = match obj.get("source") {
            Some(serde_json::Value::String(s)) if !s.is_empty() => s.clone(),
            _ => source.to_string(),
        };
        Ok(GarmentDescription {
            category,
            skirt_like,
            colour,
            colour_rgb,
            texture,
            material,
            length,
            source,
        })
    }

    /// The description as pretty JSON.
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|_| "{}".into())
    }
}

fn kind(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}
