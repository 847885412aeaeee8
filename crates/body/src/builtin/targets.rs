//! MakeHuman morph targets (`*.target.gz`: lines `vertex dx dy dz`, OBJ units)
//! and the list of macro targets the built-in model blends.

use super::macros::{AGE_CHILD, MIDDLE};
use crate::error::BodyError;
use flate2::read::GzDecoder;
use std::io::Read;
use std::path::{Path, PathBuf};

/// A sparse target: `(vertex, delta)` pairs in file units.
pub type Target = Vec<(u32, [f64; 3])>;

/// Reads one gzip target file; vertex indices must be `< num_vertices`.
pub fn read_target(path: &Path, num_vertices: usize) -> Result<Target, BodyError> {
    let f = std::fs::File::open(path).map_err(|e| BodyError::io(path, e))?;
    let mut text = String::new();
    GzDecoder::new(f)
        .read_to_string(&mut text)
        .map_err(|e| BodyError::io(path, e))?;
    let mut out = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let bad = || {
            BodyError::format(
                path,
                format!(
                    "line {}: expected `vertex dx dy dz` with vertex < {num_vertices}",
                    ln + 1
                ),
            )
        };
        let mut it = line.split_whitespace();
        let v: usize = it
            .next()
            .and_then(|s| s.parse().ok())
            .filter(|&v| v < num_vertices)
            .ok_or_else(bad)?;
        let mut d = [0.0f64; 3];
        for c in &mut d {
            *c = it
                .next()
                .and_then(|s| s.parse().ok())
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(bad)?;
        }
        out.push((v as u32, d));
    }
    Ok(out)
}

/// One macro target of the model: its name (`family/values`) and source files
/// (several files are averaged: the three races).
#[derive(Debug, Clone)]
pub struct MacroTargetSource {
    /// Name as in [`super::macros::parse_target_name`].
    pub name: String,
    /// Files whose deltas are averaged.
    pub files: Vec<PathBuf>,
}

const GENDERS: [&str; 2] = ["female", "male"];
const AGES: [&str; 4] = ["baby", "child", "young", "old"];
const MUSCLES: [&str; 3] = ["minmuscle", "averagemuscle", "maxmuscle"];
const WEIGHTS: [&str; 3] = ["minweight", "averageweight", "maxweight"];

/// Lists the macro targets under `macrodetails/` in a fixed order: universal
/// (gender-age-muscle-weight), race (gender-age; african/asian/caucasian
/// averaged), height (min/max), proportions (uncommon/ideal). Missing files
/// are an error; the caller drops all-zero targets.
pub fn macro_target_sources(macrodetails: &Path) -> Result<Vec<MacroTargetSource>, BodyError> {
    let mut out = Vec::new();
    let file = |rel: String| -> Result<PathBuf, BodyError> {
        let p = macrodetails.join(rel);
        if p.is_file() {
            Ok(p)
        } else {
            Err(BodyError::format(&p, "macro target file missing"))
        }
    };
    let gamw = || {
        let mut v = Vec::new();
        for g in GENDERS {
            for a in AGES {
                for m in MUSCLES {
                    for w in WEIGHTS {
                        v.push(format!("{g}-{a}-{m}-{w}"));
                    }
                }
            }
        }
        v
    };
    for s in gamw() {
        out.push(MacroTargetSource {
            files: vec![file(format!("universal-{s}.target.gz"))?],
            name: format!("universal/{s}"),
        });
    }
    for g in GENDERS {
        for a in AGES {
            let files = ["african", "asian", "caucasian"]
                .iter()
                .map(|r| file(format!("{r}-{g}-{a}.target.gz")))
                .collect::<Result<Vec<_>, _>>()?;
            out.push(MacroTargetSource {
                name: format!("race/{g}-{a}"),
                files,
            });
        }
    }
    for (family, ends) in [
        ("height", ["minheight", "maxheight"]),
        ("proportions", ["uncommonproportions", "idealproportions"]),
    ] {
        for s in gamw() {
            for e in ends {
                let rel = format!("{family}/{s}-{e}.target.gz");
                let p = macrodetails.join(&rel);
                // MakeHuman ships no proportions targets for babies: skip absent ones there.
                if !p.is_file() && family == "proportions" {
                    continue;
                }
                out.push(MacroTargetSource {
                    files: vec![file(rel)?],
                    name: format!("{family}/{s}-{e}"),
                });
            }
        }
    }
    Ok(out)
}

/// Checks that `macro.json` splits the sliders where [`super::macros`] assumes
/// (age at 0.1875 and 0.5, the others at 0.5): interior break points are the
/// midpoints between one part's `highest` and the next part's `lowest`.
pub fn check_macro_json(path: &Path) -> Result<(), BodyError> {
    let text = std::fs::read_to_string(path).map_err(|e| BodyError::io(path, e))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| BodyError::format(path, format!("invalid JSON: {e}")))?;
    let expect: [(&str, &[f32]); 6] = [
        ("gender", &[]),
        ("age", &[AGE_CHILD, MIDDLE]),
        ("muscle", &[MIDDLE]),
        ("weight", &[MIDDLE]),
        ("height", &[MIDDLE]),
        ("proportions", &[MIDDLE]),
    ];
    for (name, breaks) in expect {
        let key = format!("macrotargets.{name}.parts");
        let parts = v
            .get("macrotargets")
            .and_then(|m| m.get(name))
            .and_then(|m| m.get("parts"))
            .and_then(|p| p.as_array())
            .ok_or_else(|| BodyError::format(path, format!("missing list `{key}`")))?;
        let num = |p: &serde_json::Value, k: &str| {
            p.get(k)
                .and_then(|x| x.as_f64())
                .ok_or_else(|| BodyError::format(path, format!("`{key}[]`: missing number `{k}`")))
        };
        if parts.len() != breaks.len() + 1 {
            return Err(BodyError::format(
                path,
                format!(
                    "`{key}` has {} parts, expected {}",
                    parts.len(),
                    breaks.len() + 1
                ),
            ));
        }
        for (i, &b) in breaks.iter().enumerate() {
            let mid = 0.5 * (num(&parts[i], "highest")? + num(&parts[i + 1], "lowest")?);
            if (mid - b as f64).abs() > 0.011 {
                return Err(BodyError::format(
                    path,
                    format!("`{key}` breaks at {mid}, the built-in blending assumes {b}"),
                ));
            }
        }
    }
    Ok(())
}
