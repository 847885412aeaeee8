//! Rasterising the posed body into a [`PartMap`].

use body::joints::joint_index;
use body::BodyModel;
use render::mesh::NO_FACE;
use render::Camera;

use super::label::{vertex_parts, BodyPart};
use crate::error::VisionError;

/// Marker of "no joint" in [`PartMap::joint`].
pub const NO_JOINT: u8 = u8::MAX;

/// Per-pixel body parts of a posed body seen by a camera, plus the image heights the
/// garment describer needs.
#[derive(Clone, Debug, PartialEq)]
pub struct PartMap {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Body part per pixel, row-major.
    pub labels: Vec<BodyPart>,
    /// Dominant skinning joint of the visible vertex per pixel ([`NO_JOINT`] off the body).
    pub joint: Vec<u8>,
    /// View depth of the body surface per pixel (`f32::INFINITY` off the body).
    pub depth: Vec<f32>,
    /// Every posed joint projected: image x, image y (pixels) and view depth.
    pub joints_2d: Vec<[f32; 3]>,
    /// Image row (y, pixels) of the crotch.
    pub crotch_y: f32,
    /// Image row of the knees (mean of both).
    pub knee_y: f32,
    /// Image row of the ankles (mean of both).
    pub ankle_y: f32,
}

impl PartMap {
    /// The part at pixel (row `i`, column `j`).
    pub fn at(&self, i: usize, j: usize) -> BodyPart {
        self.labels[i * self.width + j]
    }

    /// Number of pixels labelled `part`.
    pub fn count(&self, part: BodyPart) -> usize {
        self.labels.iter().filter(|&&p| p == part).count()
    }

    /// The part map as an RGB debug image (colours from [`BodyPart::colour`]).
    pub fn to_rgb_image(&self) -> image::RgbImage {
        let mut img = image::RgbImage::new(self.width as u32, self.height as u32);
        for (px, part) in img.pixels_mut().zip(&self.labels) {
            *px = image::Rgb(part.colour());
        }
        img
    }

    /// True when the pixel's dominant joint is on the body's left side (`left_*` joints).
    pub fn is_left(&self, idx: usize) -> Option<bool> {
        let j = self.joint[idx];
        let name = body::joints::JOINT_NAMES.get(j as usize)?;
        if name.starts_with("left_") {
            Some(true)
        } else if name.starts_with("right_") {
            Some(false)
        } else {
            None
        }
    }
}

/// Rasterises `posed_vertices` (the posed mesh of `model`, world space) with `camera` and labels
/// each pixel by body part. Joints are regressed from the posed vertices.
pub fn part_map(
    model: &BodyModel,
    posed_vertices: &[[f32; 3]],
    camera: &Camera,
) -> Result<PartMap, VisionError> {
    check_vertex_count(model, posed_vertices)?;
    let joints = model.regressor.regress(posed_vertices);
    part_map_with_joints(model, posed_vertices, &joints, camera)
}

/// As [`part_map`] with the posed joints given (e.g. `PosedBody::joints`).
pub fn part_map_with_joints(
    model: &BodyModel,
    posed_vertices: &[[f32; 3]],
    posed_joints: &[[f32; 3]],
    camera: &Camera,
) -> Result<PartMap, VisionError> {
    check_vertex_count(model, posed_vertices)?;
    let raster = render::rasterize_mesh(posed_vertices, &model.faces, camera)?;
    let vparts = vertex_parts(model);
    let vjoint = dominant_joints(model);
    let n = raster.width * raster.height;
    let mut labels = vec![BodyPart::Background; n];
    let mut joint = vec![NO_JOINT; n];
    for p in 0..n {
        let f = raster.face_id[p];
        if f == NO_FACE {
            continue;
        }
        let face = model.faces[f as usize];
        let b = raster.bary[p];
        let k = if b[0] >= b[1] && b[0] >= b[2] {
            0
        } else if b[1] >= b[2] {
            1
        } else {
            2
        };
        let v = face[k] as usize;
        labels[p] = vparts[v];
        joint[p] = vjoint[v];
    }
    let joints_2d: Vec<[f32; 3]> = posed_joints.iter().map(|&p| project(camera, p)).collect();
    let crotch = crotch_vertex(model).map(|v| project(camera, posed_vertices[v]));
    let mean_y = |a: &str, b: &str| -> f32 {
        let ys: Vec<f32> = [a, b]
            .iter()
            .filter_map(|n| joint_index(n).and_then(|j| joints_2d.get(j)).map(|p| p[1]))
            .collect();
        ys.iter().sum::<f32>() / ys.len().max(1) as f32
    };
    let knee_y = mean_y("left_knee", "right_knee");
    let ankle_y = mean_y("left_ankle", "right_ankle");
    let crotch_y = crotch.map_or(mean_y("left_hip", "right_hip"), |c| c[1]);
    Ok(PartMap {
        width: raster.width,
        height: raster.height,
        labels,
        joint,
        depth: raster.depth,
        joints_2d,
        crotch_y,
        knee_y,
        ankle_y,
    })
}

fn check_vertex_count(model: &BodyModel, posed_vertices: &[[f32; 3]]) -> Result<(), VisionError> {
    if posed_vertices.len() != model.num_vertices() {
        return Err(VisionError::Invalid(format!(
            "part_map: {} posed vertices for a model with {}",
            posed_vertices.len(),
            model.num_vertices()
        )));
    }
    Ok(())
}

/// Image x, y and view depth of a world point.
fn project(camera: &Camera, p: [f32; 3]) -> [f32; 3] {
    let r = camera.rotation();
    let t = camera.translation();
    let c: [f32; 3] =
        std::array::from_fn(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i]);
    let z = if c[2].abs() > 1e-9 { c[2] } else { 1e-9 };
    [
        camera.fx * c[0] / z + camera.cx,
        camera.fy * c[1] / z + camera.cy,
        c[2],
    ]
}

/// Dominant skinning joint of every vertex.
fn dominant_joints(model: &BodyModel) -> Vec<u8> {
    (0..model.num_vertices())
        .map(|v| {
            let mut best = (NO_JOINT as usize, f32::NEG_INFINITY);
            for (j, w) in model.skin.influences(v) {
                if w > best.1 {
                    best = (j, w);
                }
            }
            best.0.min(NO_JOINT as usize) as u8
        })
        .collect()
}

/// The crotch: the lowest rest-pose vertex near the mid-plane whose dominant joint is the
/// pelvis (the inner thighs and knees, which may also touch the mid-plane, belong to the legs).
pub fn crotch_vertex(model: &BodyModel) -> Option<usize> {
    let rest = model.regressor.regress(&model.template);
    let pj = joint_index("pelvis")?;
    let pelvis = rest.get(pj)?;
    let dominant = dominant_joints(model);
    let mut best: Option<(usize, f32)> = None;
    for (v, p) in model.template.iter().enumerate() {
        let mid = (p[0] - pelvis[0]).abs() < 0.03;
        if mid && dominant[v] as usize == pj && p[1] < pelvis[1] && best.is_none_or(|b| p[1] < b.1)
        {
            best = Some((v, p[1]));
        }
    }
    best.map(|b| b.0)
}
