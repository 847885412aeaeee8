//! [`TrainSet`]: a folder of sequences in either layout, detected on open, every sequence
//! verified whole, with its train/test split.

use super::check::{data_err, read_json_value, rel};
use super::real::{self, VIDEO_JSON};
use super::sequence::Sequence;
use super::synthetic::{self, DATASET_JSON};
use rayon::prelude::*;
use serde_json::Value;
use std::collections::HashSet;
use std::path::{Path, PathBuf};

pub use synth::layout::Split;

/// The list of sequence folders of a real-video set.
pub const SEQUENCES_JSON: &str = "sequences.json";
/// The split file (both layouts).
pub const SPLIT_JSON: &str = "split.json";

/// The layout a set was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `forwardrobe synth` output (`dataset.json`).
    Synthetic,
    /// Real-video sequences (`video.json` per sequence folder; crates/train/DATA.md).
    RealVideo,
}

/// An opened, verified training/evaluation set.
#[derive(Debug, Clone)]
pub struct TrainSet {
    /// The folder it was opened from.
    pub root: PathBuf,
    /// The layout detected.
    pub layout: Layout,
    /// Every sequence, in the order of the set's list.
    pub sequences: Vec<Sequence>,
    /// Sequence ids for training and testing.
    pub split: Split,
}

impl TrainSet {
    /// Opens `dir`: a synthetic set (`dataset.json`), one real-video sequence (`video.json`), or
    /// a real-video set (`sequences.json`, else every sub-folder with a `video.json`). Every
    /// sequence is checked whole (files, image header sizes, cameras, poses), so a later
    /// [`Sequence::load_frame`] only fails if the files change.
    pub fn open(dir: &Path) -> crate::Result<TrainSet> {
        if !dir.is_dir() {
            return Err(data_err(dir, "no such folder (expected a training set)"));
        }
        if dir.join(DATASET_JSON).is_file() {
            let (sequences, split) = synthetic::open_synthetic(dir)?;
            check_split(&dir.join(SPLIT_JSON), &split, &sequences)?;
            return Ok(TrainSet {
                root: dir.to_path_buf(),
                layout: Layout::Synthetic,
                sequences,
                split,
            });
        }
        let sequences = if dir.join(VIDEO_JSON).is_file() {
            let id = dir
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_else(|| "sequence".into());
            vec![real::open_sequence(dir, &id)?]
        } else {
            let ids = real_ids(dir)?;
            ids.par_iter()
                .map(|id| real::open_sequence(&dir.join(id), id))
                .collect::<crate::Result<Vec<_>>>()?
        };
        let split_path = dir.join(SPLIT_JSON);
        let split = if split_path.is_file() {
            let s = read_split(&split_path)?;
            check_split(&split_path, &s, &sequences)?;
            s
        } else {
            Split {
                train: sequences.iter().map(|s| s.id.clone()).collect(),
                test: Vec::new(),
            }
        };
        Ok(TrainSet {
            root: dir.to_path_buf(),
            layout: Layout::RealVideo,
            sequences,
            split,
        })
    }

    /// The sequence with id `id`.
    pub fn get(&self, id: &str) -> Option<&Sequence> {
        self.sequences.iter().find(|s| s.id == id)
    }

    /// The training sequences, in split order.
    pub fn train(&self) -> Vec<&Sequence> {
        self.split
            .train
            .iter()
            .filter_map(|id| self.get(id))
            .collect()
    }

    /// The test sequences, in split order.
    pub fn test(&self) -> Vec<&Sequence> {
        self.split
            .test
            .iter()
            .filter_map(|id| self.get(id))
            .collect()
    }
}

/// The sequence folders of a real-video set: `sequences.json`, else sub-folders with `video.json`.
fn real_ids(dir: &Path) -> crate::Result<Vec<String>> {
    let list = dir.join(SEQUENCES_JSON);
    if list.is_file() {
        let ids = read_id_list(&list)?;
        for id in &ids {
            let seq = common::files::inside(dir, id).map_err(|m| data_err(&list, m))?;
            let v = seq.join(VIDEO_JSON);
            if !v.is_file() {
                return Err(data_err(
                    &v,
                    format!("missing: sequence '{id}' is listed in {SEQUENCES_JSON}"),
                ));
            }
        }
        return Ok(ids);
    }
    let bad = |e: std::io::Error| data_err(dir, format!("cannot list: {e}"));
    let mut ids = Vec::new();
    for e in std::fs::read_dir(dir).map_err(bad)? {
        let p = e.map_err(bad)?.path();
        if p.join(VIDEO_JSON).is_file() {
            ids.push(rel(dir, &p));
        }
    }
    ids.sort();
    if ids.is_empty() {
        return Err(data_err(
            dir,
            format!(
                "unknown dataset layout: looked for {DATASET_JSON} (synthetic set, `forwardrobe \
                 synth`), {VIDEO_JSON} (one real-video sequence), {SEQUENCES_JSON} or sub-folders \
                 holding {VIDEO_JSON} (real-video set), and found none (see crates/train/DATA.md)"
            ),
        ));
    }
    Ok(ids)
}

/// `sequences.json`: `["a", "b"]` or `{"sequences": ["a", "b"]}`.
fn read_id_list(path: &Path) -> crate::Result<Vec<String>> {
    let v = read_json_value(path)?;
    let arr = match &v {
        Value::Array(a) => Some(a),
        Value::Object(o) if o.len() == 1 => o.get("sequences").and_then(Value::as_array),
        _ => None,
    };
    let ids = arr
        .and_then(|a| {
            a.iter()
                .map(|x| x.as_str().map(str::to_string))
                .collect::<Option<Vec<_>>>()
        })
        .ok_or_else(|| {
            data_err(
                path,
                "expected a list of sequence folder names: [\"a\", ...] or {\"sequences\": [...]}",
            )
        })?;
    let mut seen = HashSet::new();
    if let Some(d) = ids.iter().find(|id| !seen.insert(id.as_str())) {
        return Err(data_err(path, format!("sequence '{d}' is listed twice")));
    }
    if ids.is_empty() {
        return Err(data_err(path, "lists no sequence"));
    }
    Ok(ids)
}

fn read_split(path: &Path) -> crate::Result<Split> {
    let v = read_json_value(path)?;
    serde_json::from_value(v).map_err(|e| {
        data_err(
            path,
            format!("{e} (expected {{\"train\": [ids], \"test\": [ids]}})"),
        )
    })
}

/// Every id of the split is a sequence of the set, and none is in both lists.
fn check_split(path: &Path, split: &Split, sequences: &[Sequence]) -> crate::Result<()> {
    let known: HashSet<&str> = sequences.iter().map(|s| s.id.as_str()).collect();
    for (name, list) in [("train", &split.train), ("test", &split.test)] {
        if let Some(id) = list.iter().find(|id| !known.contains(id.as_str())) {
            return Err(data_err(
                path,
                format!("'{name}' names '{id}', which is not a sequence of the set"),
            ));
        }
    }
    let train: HashSet<&str> = split.train.iter().map(String::as_str).collect();
    if let Some(id) = split.test.iter().find(|id| train.contains(id.as_str())) {
        return Err(data_err(
            path,
            format!("'{id}' is in both 'train' and 'test'"),
        ));
    }
    Ok(())
}
