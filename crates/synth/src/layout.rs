//! The on-disk layout: file names, binary record formats and JSON metadata
//! shared by the writer and the reader (see README "Synthetic data").

use crate::garment::GarmentKind;
use crate::spec::{GarmentDescription, SubjectSpec};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Layout version written into `dataset.json`.
pub const FORMAT_VERSION: u32 = 1;
/// Magic of `garment_sim.bin`.
pub const SIM_MAGIC: &[u8; 8] = b"FWGSIM01";
/// Magic of `points.bin`.
pub const POINTS_MAGIC: &[u8; 8] = b"FWPTS001";

/// `dataset.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetMeta {
    /// Layout version.
    pub format_version: u32,
    /// Seed of the whole set.
    pub seed: u64,
    /// Subject folder names, in order.
    pub subjects: Vec<String>,
    /// Frames per subject.
    pub frames: usize,
    /// Frames per second.
    pub fps: f32,
    /// Image size (square).
    pub size: u32,
    /// Cameras per subject.
    pub views: usize,
    /// Body model id.
    pub body_model: String,
}

/// `split.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Split {
    /// Training subjects.
    pub train: Vec<String>,
    /// Test subjects.
    pub test: Vec<String>,
}

/// Which image is the input photo.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InputView {
    /// Frame index (0: near-rest standing pose).
    pub frame: usize,
    /// Camera index (0: front).
    pub view: usize,
}

/// `subject.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubjectMeta {
    /// Folder name.
    pub id: String,
    /// Frames recorded.
    pub frames: usize,
    /// Frames per second.
    pub fps: f32,
    /// Image size.
    pub size: u32,
    /// Cameras.
    pub views: usize,
    /// The structured garment description τ.
    pub description: GarmentDescription,
    /// Garment category.
    pub garment: GarmentKind,
    /// Garment vertex count.
    pub garment_vertices: usize,
    /// Number of Gaussians in `points.bin`.
    pub points: usize,
    /// The input photo.
    pub input: InputView,
    /// Everything random about the subject.
    pub spec: SubjectSpec,
}

/// `garment.json`: the canonical (Da-pose) garment mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GarmentFile {
    /// Category.
    pub kind: GarmentKind,
    /// Canonical vertices.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles.
    pub faces: Vec<[u32; 3]>,
    /// Indices of the vertices attached to the body.
    pub pinned: Vec<u32>,
    /// Nearest canonical body vertex of each vertex.
    pub body_vertex: Vec<u32>,
}

/// Subject folder name.
pub fn subject_name(i: usize) -> String {
    format!("subject_{i:04}")
}

/// Camera file of view `v`.
pub fn camera_path(subject: &Path, v: usize) -> PathBuf {
    subject.join("cameras").join(format!("view_{v}.json"))
}

/// Frame folder of view `v`.
pub fn view_dir(subject: &Path, v: usize) -> PathBuf {
    subject.join("frames").join(format!("view_{v}"))
}

/// Image `what` (`rgb`, `person`, `garment`) of frame `k` in view `v`.
pub fn image_path(subject: &Path, v: usize, what: &str, k: usize) -> PathBuf {
    view_dir(subject, v).join(format!("{what}_{k:04}.png"))
}
