//! Reads a synthetic dataset back (the layout [`crate::write`] produces), for
//! training, labelling and evaluation in other crates.

use crate::binio::{parse_points, parse_sim, PointRecords};
use crate::error::{Result, SynthError};
use crate::layout::*;
use body::motion::Motion;
use render::Camera;
use std::path::{Path, PathBuf};

/// An opened dataset.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// Its folder.
    pub root: PathBuf,
    /// `dataset.json`.
    pub meta: DatasetMeta,
    /// `split.json`.
    pub split: Split,
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let s = std::fs::read_to_string(path).map_err(|e| SynthError::io(path, e))?;
    serde_json::from_str(&s).map_err(|e| SynthError::format(path, e.to_string()))
}

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| SynthError::io(path, e))
}

impl Dataset {
    /// Opens the dataset in `root` (reads `dataset.json` and `split.json`).
    pub fn open(root: &Path) -> Result<Self> {
        let meta: DatasetMeta = read_json(&root.join("dataset.json"))?;
        if meta.format_version != FORMAT_VERSION {
            return Err(SynthError::format(
                &root.join("dataset.json"),
                format!(
                    "format version {}, this reader knows {FORMAT_VERSION}",
                    meta.format_version
                ),
            ));
        }
        let split = read_json(&root.join("split.json"))?;
        Ok(Dataset {
            root: root.to_path_buf(),
            meta,
            split,
        })
    }

    /// Opens subject `id` (a folder inside the dataset; names leading outside are refused).
    pub fn subject(&self, id: &str) -> Result<Subject> {
        let dir = common::files::inside(&self.root, id)
            .map_err(|m| SynthError::format(&self.root.join("dataset.json"), m))?;
        Subject::open(&dir)
    }
}

/// An opened subject folder; images and large records load on demand.
#[derive(Debug, Clone)]
pub struct Subject {
    /// Its folder.
    pub dir: PathBuf,
    /// `subject.json`.
    pub meta: SubjectMeta,
    /// One camera per view.
    pub cameras: Vec<Camera>,
    /// The pose of every frame.
    pub motion: Motion,
    /// The canonical garment mesh.
    pub garment: GarmentFile,
}

impl Subject {
    /// Opens the subject in `dir`.
    pub fn open(dir: &Path) -> Result<Self> {
        let meta: SubjectMeta = read_json(&dir.join("subject.json"))?;
        let cameras = (0..meta.views)
            .map(|v| Camera::load(&camera_path(dir, v)).map_err(SynthError::from))
            .collect::<Result<Vec<_>>>()?;
        let motion = body::motion::load_motion(&dir.join("motion.npz"))?;
        if motion.num_frames() != meta.frames {
            return Err(SynthError::format(
                &dir.join("motion.npz"),
                format!("{} poses for {} frames", motion.num_frames(), meta.frames),
            ));
        }
        let garment: GarmentFile = read_json(&dir.join("garment.json"))?;
        Ok(Subject {
            dir: dir.to_path_buf(),
            meta,
            cameras,
            motion,
            garment,
        })
    }

    /// Path of image `what` (`rgb`, `person`, `garment`) of frame `k`, view `v`.
    pub fn image_path(&self, v: usize, what: &str, k: usize) -> PathBuf {
        image_path(&self.dir, v, what, k)
    }

    /// RGB of frame `k`, view `v` (8-bit, row-major).
    pub fn rgb(&self, v: usize, k: usize) -> Result<image::RgbImage> {
        let p = self.image_path(v, "rgb", k);
        Ok(image::open(&p)
            .map_err(|e| SynthError::io(&p, e))?
            .to_rgb8())
    }

    /// Mask `what` (`person` or `garment`) of frame `k`, view `v` (true = inside).
    pub fn mask(&self, v: usize, what: &str, k: usize) -> Result<Vec<bool>> {
        let p = self.image_path(v, what, k);
        let img = image::open(&p)
            .map_err(|e| SynthError::io(&p, e))?
            .to_luma8();
        Ok(img.as_raw().iter().map(|&x| x >= 128).collect())
    }

    /// Simulated garment vertices of every frame.
    pub fn garment_frames(&self) -> Result<Vec<Vec<[f32; 3]>>> {
        let p = self.dir.join("garment_sim.bin");
        let f = parse_sim(&p, &read_bytes(&p)?)?;
        if f.len() != self.meta.frames || f.iter().any(|x| x.len() != self.garment.vertices.len()) {
            return Err(SynthError::format(
                &p,
                "frame or vertex count disagrees with subject.json/garment.json",
            ));
        }
        Ok(f)
    }

    /// Per-Gaussian labels and canonical positions.
    pub fn points(&self) -> Result<PointRecords> {
        let p = self.dir.join("points.bin");
        parse_points(&p, &read_bytes(&p)?)
    }
}
