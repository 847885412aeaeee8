//! Canonical-view cues (Eq. 4 analogue): the canonical avatar rendered from a camera in front of
//! and one behind the Da-pose body, segmented with the photo's segmenter (person mask = render
//! alpha, part map from the canonical mesh), and the garment masks sampled per Gaussian.

use render::{Camera, GaussianCloud, RenderOptions};
use vision::segment::{GarmentSegmenter, Segmentation};

use crate::backbone::visibility::{occluded_by_avatar, project_all, visible};
use crate::canonical::CanonicalBody;
use crate::error::{AvatarError, Result};
use crate::imaging::{bilinear1, image_to_rgb, Projector};

/// Background of the canonical renders (light grey, unlike most garments and skin).
pub const VIEW_BACKGROUND: [f32; 3] = [0.93, 0.93, 0.93];

/// One canonical view: its camera, render, segmentation and per-Gaussian samples.
#[derive(Clone, Debug)]
pub struct ViewCue {
    /// The camera.
    pub camera: Camera,
    /// The render (8-bit).
    pub rgb: image::RgbImage,
    /// Its segmentation.
    pub segmentation: Segmentation,
    /// Garment-mask value at each Gaussian (bilinear).
    pub mask: Vec<f32>,
    /// Whether each Gaussian is seen by this camera.
    pub visible: Vec<bool>,
}

/// A camera on the canonical body's front (`back = false`) or back, framing its height.
pub fn canonical_camera(body: &CanonicalBody, back: bool, height_px: u32) -> Result<Camera> {
    let v = &body.da.vertices;
    let used = body.model.faces.iter().flatten();
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for &k in used {
        let p = v[k as usize];
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    if !(hi[1] > lo[1]) {
        return Err(AvatarError::Invalid("canonical body has no extent".into()));
    }
    let centre: [f32; 3] = std::array::from_fn(|c| 0.5 * (lo[c] + hi[c]));
    let dist = 4.0;
    let eye = [
        centre[0],
        centre[1],
        centre[2] + if back { -dist } else { dist },
    ];
    let f = 0.9 * height_px as f32 * dist / (hi[1] - lo[1]);
    let w = ((hi[0] - lo[0] + 0.5) * f / dist) as u32;
    Ok(Camera::look_at(
        eye,
        centre,
        [0.0, 1.0, 0.0],
        w.max(16),
        height_px,
        f,
        f,
    )?)
}

/// Renders `cloud` (canonical) from `camera`, segments it and samples the garment mask.
pub fn view_cue(
    body: &CanonicalBody,
    cloud: &GaussianCloud,
    camera: Camera,
    segmenter: &dyn GarmentSegmenter,
) -> Result<ViewCue> {
    let out = render::render(
        cloud,
        &camera,
        &RenderOptions {
            background: VIEW_BACKGROUND,
            want_depth: true,
            ..Default::default()
        },
    )?;
    let rgb = image_to_rgb(&out.rgb);
    let parts = vision::parts::part_map(body.model, &body.da.vertices, &camera)?;
    let seg = segmenter.segment(&rgb, &out.alpha.data, &parts)?;
    let (w, h) = (camera.width as usize, camera.height as usize);
    let gmask: Vec<f32> = seg
        .labels
        .iter()
        .map(|l| l.is_garment() as u8 as f32)
        .collect();
    let proj = Projector::new(&camera);
    let uvz = project_all(&proj, &cloud.means);
    let raster = render::rasterize_mesh(&body.da.vertices, &body.model.faces, &camera)?;
    let mut vis = visible(&raster, &uvz);
    if let Some(d) = &out.depth {
        occluded_by_avatar(&mut vis, &uvz, &d.data, w, h);
    }
    let mask = uvz
        .iter()
        .map(|p| {
            if p[0].is_finite() {
                bilinear1(&gmask, w, h, p[0], p[1])
            } else {
                0.0
            }
        })
        .collect();
    Ok(ViewCue {
        camera,
        rgb,
        segmentation: seg,
        mask,
        visible: vis,
    })
}
