//! Loss-weight and option overrides from a JSON file (`forwardrobe train --options FILE`):
//! a partial [`TrainOptions`] object deep-merged over the defaults, unknown keys rejected by
//! their dotted path so a misspelt weight never trains silently with the default.

use serde_json::Value;

use crate::error::{Result, TrainError};
use crate::trainer::TrainOptions;

fn merge(base: &mut Value, over: &Value, path: &str) -> std::result::Result<(), String> {
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            for (k, v) in o {
                let here = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match b.get_mut(k) {
                    Some(slot) => merge(slot, v, &here)?,
                    None => {
                        let known: Vec<&str> = b.keys().map(|s| s.as_str()).collect();
                        return Err(format!(
                            "unknown option `{here}` (known here: {})",
                            known.join(", ")
                        ));
                    }
                }
            }
            Ok(())
        }
        (Value::Object(_), _) => Err(format!("`{path}` must be an object")),
        (slot, v) => {
            *slot = v.clone();
            Ok(())
        }
    }
}

impl TrainOptions {
    /// `self` with the fields of `over` (a partial options object, e.g.
    /// `{"image": {"l1": 2.0}, "shading_weight": 0.2}`) replacing its own; `origin` names the
    /// source in errors.
    pub fn with_overrides(&self, over: &Value, origin: &str) -> Result<TrainOptions> {
        let bad = |msg: String| TrainError::Invalid(format!("{origin}: {msg}"));
        let mut base = serde_json::to_value(self).map_err(|e| bad(e.to_string()))?;
        if !over.is_object() {
            return Err(bad("the options must be a JSON object".into()));
        }
        merge(&mut base, over, "").map_err(bad)?;
        serde_json::from_value(base).map_err(|e| bad(format!("invalid value: {e}")))
    }

    /// [`TrainOptions::with_overrides`] with the JSON read from `path`.
    pub fn with_overrides_file(&self, path: &std::path::Path) -> Result<TrainOptions> {
        // An options file is a few hundred bytes; 1 MB bounds a hostile one (`/dev/zero`).
        let bytes =
            common::files::read_regular(path, 1 << 20).map_err(|source| TrainError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        let v: Value = serde_json::from_slice(&bytes).map_err(|e| TrainError::Data {
            path: path.to_path_buf(),
            msg: format!("not valid JSON: {e}"),
        })?;
        self.with_overrides(&v, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_replace_only_the_named_fields() {
        let d = TrainOptions::default();
        let o = d
            .with_overrides(
                &serde_json::json!({"image": {"l1": 2.5}, "shading_weight": 0.1}),
                "t",
            )
            .unwrap();
        assert_eq!(o.image.l1, 2.5);
        assert_eq!(o.shading_weight, 0.1);
        assert_eq!(o.image.garment_l1, d.image.garment_l1);
        assert_eq!(o.regular, d.regular);
    }

    #[test]
    fn unknown_and_mistyped_options_are_named() {
        let d = TrainOptions::default();
        let e = d
            .with_overrides(&serde_json::json!({"image": {"l11": 1.0}}), "w.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("w.json") && e.contains("image.l11"), "{e}");
        let e = d
            .with_overrides(&serde_json::json!({"image": {"l1": "big"}}), "w.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("w.json") && e.contains("invalid"), "{e}");
        let e = d
            .with_overrides(&serde_json::json!({"image": 3}), "w.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`image` must be an object"), "{e}");
    }
}
