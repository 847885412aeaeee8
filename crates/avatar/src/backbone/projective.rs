//! The projective backbone (default): samples posed to theta_0, visibility from a mesh
//! z-buffer, colours from the photo (hidden ones filled), offsets along the normal fitted to
//! the person silhouette, scales from the local spacing, rotations flat on the surface.

use std::time::Instant;

use glam::{Mat3, Vec3};
use rayon::prelude::*;

use super::colour::{colour_gaussians, ColourInput, ColourSource};
use super::scales::knn_spacing;
use super::silhouette::{fit_offsets, RimInput, SilhouetteOptions};
use super::visibility::{project_all, visible};
use super::{gaussian_groups, vertex_groups, StaticAvatar, StaticBackbone, StaticInput};
use crate::canonical::CanonicalBody;
use crate::error::{AvatarError, Result};
use crate::imaging::{rgb_to_f32, Projector};
use crate::sample::{sample_canonical, SampleOptions};
use vision::parts::BodyPart;

/// Settings of the projective backbone.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectiveOptions {
    /// Sampling (count, head share, seed, SH degree).
    pub sample: SampleOptions,
    /// Silhouette fit.
    pub silhouette: SilhouetteOptions,
    /// Fit offsets at all (off: every Gaussian stays on the body surface).
    pub fit_offsets: bool,
    /// Opacity of every Gaussian.
    pub opacity: f32,
    /// Tangential standard deviation as a fraction of the neighbour spacing.
    pub scale_factor: f32,
    /// Photometric refinement after the colouring (`--refine N`; 0 steps: none).
    pub refine: super::refine::RefineOptions,
}

impl Default for ProjectiveOptions {
    fn default() -> Self {
        ProjectiveOptions {
            sample: SampleOptions::default(),
            silhouette: SilhouetteOptions::default(),
            fit_offsets: true,
            opacity: 0.97,
            scale_factor: 0.85,
            refine: Default::default(),
        }
    }
}

/// The projective backbone.
#[derive(Clone, Debug, Default)]
pub struct ProjectiveBackbone {
    /// Its settings.
    pub opts: ProjectiveOptions,
}

/// Per-Gaussian details of a projective build, for debug pictures and labelling.
#[derive(Clone, Debug)]
pub struct ProjectiveDetails {
    /// How each Gaussian got its colour.
    pub sources: Vec<ColourSource>,
    /// Offset length along the normal (metres).
    pub offset_len: Vec<f32>,
    /// Group (body part x side) of each Gaussian.
    pub groups: Vec<u8>,
}

/// Checks that photo, mask and camera agree.
pub fn check_input(input: &StaticInput) -> Result<()> {
    let (w, h) = (input.photo.width(), input.photo.height());
    if w == 0 || h == 0 {
        return Err(AvatarError::Invalid("the photo is empty".into()));
    }
    if input.person_mask.len() != (w * h) as usize {
        return Err(AvatarError::Invalid(format!(
            "person mask has {} values, the {w}x{h} photo needs {}",
            input.person_mask.len(),
            w * h
        )));
    }
    if (input.camera.width, input.camera.height) != (w, h) {
        return Err(AvatarError::Invalid(format!(
            "camera is {}x{}, the photo {w}x{h}",
            input.camera.width, input.camera.height
        )));
    }
    input.camera.validate()?;
    crate::canonical::check_pose(input.pose0)
}

impl ProjectiveBackbone {
    /// Builds the avatar and returns the per-Gaussian details too.
    pub fn build_detailed(
        &self,
        body: &CanonicalBody,
        input: &StaticInput,
    ) -> Result<(StaticAvatar, ProjectiveDetails)> {
        check_input(input)?;
        let o = &self.opts;
        let model = body.model;
        let mut timings = Vec::new();
        let mut lap = {
            let mut t = Instant::now();
            move |name: &str, timings: &mut Vec<(String, f64)>| {
                timings.push((name.to_string(), t.elapsed().as_secs_f64()));
                t = Instant::now();
            }
        };
        let mut g = sample_canonical(body, &o.sample)?;
        let vgroups = vertex_groups(model);
        let groups = gaussian_groups(&g, model, &vgroups);
        let face_group: Vec<u8> = model.faces.iter().map(|f| vgroups[f[0] as usize]).collect();
        lap("sample", &mut timings);

        let transforms = body.transforms_to(input.pose0)?;
        let posed_mesh = body.posed_mesh(&transforms)?;
        let raster = render::rasterize_mesh(&posed_mesh, &model.faces, input.camera)?;
        lap("pose + z-buffer", &mut timings);

        let proj = Projector::new(input.camera);
        let person: Vec<bool> = input.person_mask.iter().map(|&m| m >= 0.5).collect();
        let canon_normals: Vec<[f32; 3]> = (0..g.len())
            .into_par_iter()
            .with_min_len(2048)
            .map(|i| body.normal(&g.anchor(i)))
            .collect();
        let mut offset_len = vec![0.0f32; g.len()];
        if o.fit_offsets {
            let (posed, rots) = g.posed_cloud(body, &transforms)?;
            let posed_normals: Vec<[f32; 3]> = rots
                .iter()
                .zip(&canon_normals)
                .map(|(r, n)| (*r * Vec3::from(*n)).to_array())
                .collect();
            let canon = g.canonical_means(body);
            let runs = super::hull::RowRuns::new(&person, &raster.face_id, proj.width, proj.height);
            let hull_ok = hull_eligible(&groups, &canon, body);
            let root = body.kinematics(input.pose0)?.joints[0];
            offset_len = fit_offsets(
                &proj,
                input.camera.centre(),
                &RimInput {
                    posed: &posed.means,
                    posed_normals: &posed_normals,
                    canon: &canon,
                    face_id: &raster.face_id,
                    person: &person,
                    face_group: &face_group,
                    group: &groups,
                    hull_ok: &hull_ok,
                    runs: &runs,
                    person_px: person_height_px(&person, proj.width),
                    root_depth: proj.to_camera(root)[2],
                },
                &o.silhouette,
            );
            for ((d, n), l) in g.offsets.iter_mut().zip(&canon_normals).zip(&offset_len) {
                *d = n.map(|c| c * l);
            }
        }
        lap("silhouette offsets", &mut timings);

        let nominal: Vec<f32> = g.log_scales.iter().map(|s| s[0].exp() / 0.6).collect();
        let cell = nominal.iter().copied().fold(0.0f32, f32::max) * 2.5;
        let canon = g.canonical_means(body);
        let spacing = knn_spacing(&canon, cell, &nominal);
        for ((s, &sp), &nom) in g.log_scales.iter_mut().zip(&spacing).zip(&nominal) {
            let t = (o.scale_factor * sp.clamp(0.5 * nom, 4.0 * nom)).ln();
            *s = [t, t, (0.15 * nom).ln()];
        }
        let op = render::logit(o.opacity.clamp(0.01, 0.999));
        g.logit_opacities.iter_mut().for_each(|x| *x = op);
        lap("scales", &mut timings);
        let (posed, _) = g.posed_cloud(body, &transforms)?;
        let uvz = project_all(&proj, &posed.means);
        let depth = render::render(
            &posed,
            input.camera,
            &render::RenderOptions {
                want_depth: true,
                ..Default::default()
            },
        )?
        .depth
        .map(|d| d.data)
        .unwrap_or_default();
        let mut vis = visible(&raster, &uvz);
        super::visibility::occluded_by_avatar(&mut vis, &uvz, &depth, proj.width, proj.height);
        let photo = rgb_to_f32(input.photo);
        let (colours, sources) = colour_gaussians(&ColourInput {
            photo: &photo,
            width: proj.width,
            height: proj.height,
            person: &person,
            uvz: &uvz,
            visible: &vis,
            face_id: &raster.face_id,
            face_group: &face_group,
            group: &groups,
            canon: &canon,
            offset_len: &offset_len,
        });
        for (i, c) in colours.iter().enumerate() {
            g.set_base_colour(i, *c);
        }
        lap("visibility + colour", &mut timings);
        if o.refine.steps > 0 {
            let rep = super::refine::refine(body, &mut g, input, &o.refine)?;
            let first = rep.psnr.first().copied().unwrap_or(f32::NAN);
            let last = rep.psnr.last().copied().unwrap_or(f32::NAN);
            lap(
                &format!(
                    "refine {} steps ({first:.2} -> {last:.2} dB)",
                    o.refine.steps
                ),
                &mut timings,
            );
            for ((l, d), n) in offset_len.iter_mut().zip(&g.offsets).zip(&canon_normals) {
                *l = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];
            }
        }

        let seen = sources.iter().map(|s| *s == ColourSource::Seen).collect();
        Ok((
            StaticAvatar {
                gaussians: g,
                visible: seen,
                timings,
            },
            ProjectiveDetails {
                sources,
                offset_len,
                groups,
            },
        ))
    }
}

impl StaticBackbone for ProjectiveBackbone {
    fn build(&self, body: &CanonicalBody, input: &StaticInput) -> Result<StaticAvatar> {
        Ok(self.build_detailed(body, input)?.0)
    }
}

/// Rows between the first and the last person pixel.
pub fn person_height_px(person: &[bool], w: usize) -> f32 {
    let first = person.iter().position(|&p| p).map(|i| i / w);
    let last = person.iter().rposition(|&p| p).map(|i| i / w);
    match (first, last) {
        (Some(a), Some(b)) => (b - a + 1) as f32,
        _ => 0.0,
    }
}

/// A rotation's action on a vector (kept for callers posing normals).
pub fn rotate(r: &Mat3, v: [f32; 3]) -> [f32; 3] {
    (*r * Vec3::from(v)).to_array()
}

/// Whether each Gaussian may take part in the loose-garment hull: the legs, and the torso below
/// the `spine3` joint (the upper chest: skirts and dresses flare below it, and a dress's bodice
/// takes the hull when the fit is narrower than the photo). The hull's cross-sections are
/// centred at the root's depth, so on the shoulders and the neck a loose mask row would push
/// the back's Gaussians tens of centimetres behind the head.
fn hull_eligible(groups: &[u8], canon: &[[f32; 3]], body: &CanonicalBody) -> Vec<bool> {
    let chest = body::joints::JOINT_NAMES
        .iter()
        .position(|&n| n == "spine3")
        .and_then(|j| body.da.joints.get(j))
        .map_or(f32::INFINITY, |j| j[1]);
    groups
        .iter()
        .zip(canon)
        .map(|(&gr, c)| {
            // A group is its body part times 3 plus its side (`vertex_groups`).
            let part = gr / 3;
            part == BodyPart::Legs as u8 || (part == BodyPart::Torso as u8 && c[1] < chest)
        })
        .collect()
}
