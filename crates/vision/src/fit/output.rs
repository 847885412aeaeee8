//! The JSON form of a fit (`fit.json`) and the overlay of the fitted body on the photo.

use super::solve::BodyFit;
use crate::error::VisionError;
use crate::landmarks::overlay::draw_line;
use body::{BodyModel, MacroSliders, ShapeParams};
use image::RgbImage;
use serde::Serialize;

/// `fit.json`.
#[derive(Debug, Serialize)]
pub struct FitJson<'a> {
    /// Body model id.
    pub body_model: &'a str,
    /// Shape sliders.
    pub sliders: MacroSliders,
    /// Focal length in pixels.
    pub focal: f32,
    /// Root translation in metres (camera at the origin looking down -z, y up).
    pub translation: [f32; 3],
    /// The 165-number full pose (axis-angle per SMPL-X joint).
    pub full_pose: Vec<f32>,
    /// Mean 2D error of seen landmarks in pixels.
    pub reprojection_px: f32,
    /// The same relative to the person's pixel height.
    pub reprojection_rel: f32,
    /// Person height in pixels.
    pub person_height_px: f32,
    /// Silhouette IoU.
    pub silhouette_iou: Option<f32>,
    /// Final cost.
    pub cost: f64,
    /// Warnings.
    pub warnings: &'a [String],
}

impl BodyFit {
    /// The `fit.json` document.
    pub fn to_json(&self, model: &BodyModel) -> String {
        let j = FitJson {
            body_model: &model.id,
            sliders: self.sliders,
            focal: self.camera.fx,
            translation: self.pose.translation,
            full_pose: self.pose.full_pose(),
            reprojection_px: self.reprojection_px,
            reprojection_rel: self.reprojection_rel,
            person_height_px: self.person_height_px,
            silhouette_iou: self.silhouette_iou,
            cost: self.cost,
            warnings: &self.warnings,
        };
        serde_json::to_string_pretty(&j).unwrap_or_else(|_| "{}".into())
    }

    /// Posed vertices of the fitted body.
    pub fn posed_vertices(&self, model: &BodyModel) -> Result<Vec<[f32; 3]>, VisionError> {
        Ok(model
            .forward(&ShapeParams::Macro(self.sliders), &self.pose)?
            .vertices)
    }

    /// The photo with the fitted body's silhouette tinted and its outline and skeleton drawn.
    pub fn overlay(&self, model: &BodyModel, photo: &RgbImage) -> Result<RgbImage, VisionError> {
        let posed = model.forward(&ShapeParams::Macro(self.sliders), &self.pose)?;
        let raster = render::rasterize_mesh(&posed.vertices, &model.faces, &self.camera)?;
        let mut img = photo.clone();
        let (w, h) = (img.width() as usize, img.height() as usize);
        let inside = |i: usize, j: usize| raster.face_id[i * w + j] != render::mesh::NO_FACE;
        for i in 0..h {
            for j in 0..w {
                if !inside(i, j) {
                    continue;
                }
                let edge = i == 0
                    || j == 0
                    || i + 1 == h
                    || j + 1 == w
                    || !inside(i - 1, j)
                    || !inside(i + 1, j)
                    || !inside(i, j - 1)
                    || !inside(i, j + 1);
                let p = img.get_pixel_mut(j as u32, i as u32);
                if edge {
                    p.0 = [255, 40, 200];
                } else {
                    for c in 0..3 {
                        p.0[c] = (p.0[c] as f32 * 0.6 + [90.0, 160.0, 255.0][c] * 0.4) as u8;
                    }
                }
            }
        }
        let proj = |p: [f32; 3]| -> Option<[f32; 2]> {
            let z = -p[2];
            (z > 0.05).then(|| {
                [
                    self.camera.fx * p[0] / z + self.camera.cx,
                    self.camera.fy * (-p[1]) / z + self.camera.cy,
                ]
            })
        };
        let thick = ((w.max(h) / 400) as i32).max(2);
        for j in 1..22 {
            let parent = body::joints::JOINT_PARENTS[j] as usize;
            if let (Some(a), Some(b)) = (proj(posed.joints[j]), proj(posed.joints[parent])) {
                draw_line(&mut img, a, b, [255, 255, 255], thick);
            }
        }
        Ok(img)
    }
}
