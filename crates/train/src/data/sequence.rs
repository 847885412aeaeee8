//! [`Sequence`]: one training/evaluation sequence in memory whatever its layout (cameras,
//! poses, shape, description τ, the input frame), its images read lazily with
//! [`Sequence::load_frame`], and the whole-sequence check run when a set is opened.

use super::check::{check_poses, data_err, image_size, rel, require_files};
use super::frame::{read_mask, read_rgb, FrameData};
use super::real;
use body::{Pose, ShapeParams};
use rayon::prelude::*;
use render::Camera;
use std::path::PathBuf;
use vision::describe::GarmentDescription;

/// The cameras of one view: one for the whole sequence, or one per frame (real video with a
/// moving or re-estimated camera).
#[derive(Debug, Clone, PartialEq)]
pub enum ViewCameras {
    /// The same camera for every frame.
    Fixed(Camera),
    /// One camera per frame.
    PerFrame(Vec<Camera>),
}

impl ViewCameras {
    /// The camera of frame `frame` (`None` past the end of a per-frame list).
    pub fn at(&self, frame: usize) -> Option<&Camera> {
        match self {
            ViewCameras::Fixed(c) => Some(c),
            ViewCameras::PerFrame(v) => v.get(frame),
        }
    }

    /// Whether there is one camera per frame.
    pub fn is_per_frame(&self) -> bool {
        matches!(self, ViewCameras::PerFrame(_))
    }
}

/// Which image of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageKind {
    /// The RGB frame.
    Rgb,
    /// The person mask.
    Person,
    /// The garment mask.
    Garment,
}

impl ImageKind {
    /// The file-name stem of the kind (`rgb`, `person`, `garment`).
    pub fn name(self) -> &'static str {
        match self {
            ImageKind::Rgb => "rgb",
            ImageKind::Person => "person",
            ImageKind::Garment => "garment",
        }
    }
}

/// Where a sequence came from, with what its layout needs to name its files.
#[derive(Debug, Clone)]
pub enum Source {
    /// A subject of a synthetic set (`forwardrobe synth`), with its ground truth
    /// (garment mesh, simulated vertices and point labels load on demand from it).
    Synthetic(Box<synth::dataset::Subject>),
    /// A real-video sequence folder (crates/train/DATA.md).
    RealVideo(real::RealFiles),
}

/// One sequence: a clothed person filmed (or rendered) over `frames` frames from one or more
/// views; the input photo is frame `input.0` of view `input.1`, every other (frame, view) a target.
#[derive(Debug, Clone)]
pub struct Sequence {
    /// Identifier, unique in its set (the folder name, or the path relative to the set root).
    pub id: String,
    /// The sequence's folder.
    pub root: PathBuf,
    /// Number of frames.
    pub frames: usize,
    /// Frames per second.
    pub fps: f32,
    /// The cameras of each view.
    pub views: Vec<ViewCameras>,
    /// The body pose of every frame (y-up canonical frame, SMPL-X joints).
    pub poses: Vec<Pose>,
    /// The body shape.
    pub shape: ShapeParams,
    /// The garment description τ.
    pub description: GarmentDescription,
    /// The input photo: `(frame, view)`.
    pub input: (usize, usize),
    /// The layout-specific file information.
    pub source: Source,
}

impl Sequence {
    /// Number of views.
    pub fn num_views(&self) -> usize {
        self.views.len()
    }

    /// The camera of `view` at `frame`.
    pub fn camera(&self, view: usize, frame: usize) -> crate::Result<&Camera> {
        self.check_index(view, frame)?;
        self.views[view].at(frame).ok_or_else(|| {
            crate::TrainError::Invalid(format!(
                "sequence {}: no camera for view {view}, frame {frame}",
                self.id
            ))
        })
    }

    /// The file the camera of `view` at `frame` was read from (for messages).
    pub fn camera_file(&self, view: usize, frame: usize) -> PathBuf {
        match &self.source {
            Source::Synthetic(s) => synth::layout::camera_path(&s.dir, view),
            Source::RealVideo(r) => r.cameras.file(frame),
        }
    }

    /// The metadata file of the sequence (`subject.json` or `video.json`).
    pub fn meta_file(&self) -> PathBuf {
        match &self.source {
            Source::Synthetic(s) => s.dir.join("subject.json"),
            Source::RealVideo(_) => self.root.join(real::VIDEO_JSON),
        }
    }

    /// The file a frame's pose came from (the motion file, or its per-frame JSON).
    pub fn pose_file(&self, frame: usize) -> PathBuf {
        match &self.source {
            Source::Synthetic(s) => s.dir.join("motion.npz"),
            Source::RealVideo(r) => r.poses.file(frame),
        }
    }

    /// Whether every frame has a garment mask.
    pub fn has_garment_masks(&self) -> bool {
        match &self.source {
            Source::Synthetic(_) => true,
            Source::RealVideo(r) => r.garment_masks,
        }
    }

    /// The path of image `kind` of `frame` in `view` (`None` for garment masks the layout lacks).
    pub fn image_path(&self, view: usize, frame: usize, kind: ImageKind) -> Option<PathBuf> {
        if kind == ImageKind::Garment && !self.has_garment_masks() {
            return None;
        }
        Some(match &self.source {
            Source::Synthetic(s) => synth::layout::image_path(&s.dir, view, kind.name(), frame),
            Source::RealVideo(r) => r.image_path(&self.root, frame, kind),
        })
    }

    /// Every target `(frame, view)`: all frames of all views but the input.
    pub fn targets(&self) -> Vec<(usize, usize)> {
        (0..self.frames)
            .flat_map(|k| (0..self.views.len()).map(move |v| (k, v)))
            .filter(|&fv| fv != self.input)
            .collect()
    }

    /// Decodes the images of `frame` in `view` (RGB, person mask, garment mask where present),
    /// checking their sizes against the camera again.
    pub fn load_frame(&self, view: usize, frame: usize) -> crate::Result<FrameData> {
        let cam = self.camera(view, frame)?;
        let size = (cam.width, cam.height);
        let cam_file = rel(&self.root, &self.camera_file(view, frame));
        let rgb_path = self.path(view, frame, ImageKind::Rgb);
        let rgb = read_rgb(&rgb_path, size, &format!("its camera {cam_file}"))?;
        let against = format!("its frame {}", rel(&self.root, &rgb_path));
        let person = read_mask(&self.path(view, frame, ImageKind::Person), size, &against)?;
        let garment = match self.image_path(view, frame, ImageKind::Garment) {
            Some(p) => Some(read_mask(&p, size, &against)?),
            None => None,
        };
        Ok(FrameData {
            width: cam.width,
            height: cam.height,
            rgb,
            person,
            garment,
        })
    }

    /// Decodes the input photo's frame.
    pub fn load_input(&self) -> crate::Result<FrameData> {
        self.load_frame(self.input.1, self.input.0)
    }

    fn path(&self, view: usize, frame: usize, kind: ImageKind) -> PathBuf {
        self.image_path(view, frame, kind).unwrap_or_default()
    }

    fn check_index(&self, view: usize, frame: usize) -> crate::Result<()> {
        if view >= self.views.len() || frame >= self.frames {
            return Err(crate::TrainError::Invalid(format!(
                "sequence {}: view {view}, frame {frame} out of range ({} views, {} frames)",
                self.id,
                self.views.len(),
                self.frames
            )));
        }
        Ok(())
    }

    /// Checks the whole sequence without decoding images: counts, pose values, every image
    /// file present and every header's size equal to its camera's (masks to their frame's).
    pub(crate) fn verify(&self) -> crate::Result<()> {
        self.verify_counts()?;
        check_poses(&self.poses, &|k| self.pose_file(k))?;
        let kinds = [ImageKind::Rgb, ImageKind::Person, ImageKind::Garment];
        let mut paths = Vec::new();
        for v in 0..self.views.len() {
            for k in 0..self.frames {
                paths.extend(kinds.iter().filter_map(|&i| self.image_path(v, k, i)));
            }
        }
        require_files(&paths, "image")?;
        let pairs: Vec<(usize, usize)> = (0..self.views.len())
            .flat_map(|v| (0..self.frames).map(move |k| (v, k)))
            .collect();
        let results: Vec<crate::Result<()>> = pairs
            .par_iter()
            .map(|&(v, k)| self.verify_sizes(v, k))
            .collect();
        results.into_iter().collect()
    }

    fn verify_counts(&self) -> crate::Result<()> {
        let meta = self.meta_file();
        if self.frames == 0 {
            return Err(data_err(
                &meta,
                "the sequence has 0 frames, expected at least 1",
            ));
        }
        if self.poses.len() != self.frames {
            return Err(data_err(
                self.pose_file(0),
                format!(
                    "{} poses for {} frames (one pose per frame expected)",
                    self.poses.len(),
                    self.frames
                ),
            ));
        }
        if self.views.is_empty() {
            return Err(data_err(&meta, "the sequence has no camera"));
        }
        for (v, c) in self.views.iter().enumerate() {
            if let ViewCameras::PerFrame(list) = c {
                if list.len() != self.frames {
                    return Err(data_err(
                        self.camera_file(v, 0),
                        format!("{} cameras for {} frames", list.len(), self.frames),
                    ));
                }
            }
        }
        let (f, v) = self.input;
        if f >= self.frames || v >= self.views.len() {
            return Err(data_err(
                &meta,
                format!(
                    "input frame {f}, view {v} is out of range ({} frames, {} views)",
                    self.frames,
                    self.views.len()
                ),
            ));
        }
        Ok(())
    }

    fn verify_sizes(&self, v: usize, k: usize) -> crate::Result<()> {
        let rgb_path = self.path(v, k, ImageKind::Rgb);
        let frame = image_size(&rgb_path)?;
        for kind in [ImageKind::Person, ImageKind::Garment] {
            if let Some(p) = self.image_path(v, k, kind) {
                let m = image_size(&p)?;
                if m != frame {
                    return Err(data_err(
                        &p,
                        format!(
                            "{} mask is {}x{} but its frame {} is {}x{}",
                            kind.name(),
                            m.0,
                            m.1,
                            rel(&self.root, &rgb_path),
                            frame.0,
                            frame.1
                        ),
                    ));
                }
            }
        }
        let cam = self.camera(v, k)?;
        if frame != (cam.width, cam.height) {
            return Err(data_err(
                &rgb_path,
                format!(
                    "frame is {}x{} but its camera {} is {}x{}",
                    frame.0,
                    frame.1,
                    rel(&self.root, &self.camera_file(v, k)),
                    cam.width,
                    cam.height
                ),
            ));
        }
        Ok(())
    }
}
