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
    /// Share of the Gaussians that form the pixel-aligned front ([`super::front`]); the rest
    /// are sampled on the body surface all round. 0 (the default, which the synthetic
    /// training and evaluation sets use): no front; the photo pipeline asks for 0.5.
    pub front_share: f32,
    /// Hidden Gaussians coloured from their region's seen neighbours
    /// ([`super::colour::ColourInput::regional_back`]); off by default (the synthetic sets),
    /// on in the photo pipeline.
    pub regional_back: bool,
    /// Drop the Gaussians in front on the person mask's border whose colour is the
    /// background's beside them ([`super::border::border_background`]) after each stage of
    /// the refinement; off by default (the synthetic sets), on in the photo pipeline.
    pub drop_border_background: bool,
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
            front_share: 0.0,
            regional_back: false,
            drop_border_background: false,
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
    if let Some(hair) = input.hair_mask.filter(|m| m.len() != (w * h) as usize) {
        return Err(AvatarError::Invalid(format!(
            "hair mask has {} values, the {w}x{h} photo needs {}",
            hair.len(),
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
        // The mask's border cleaned of background, for everything the photo colours.
        let photo = rgb_to_f32(input.photo);
        let (pw, ph) = (input.photo.width() as usize, input.photo.height() as usize);
        let band = (BORDER_BAND
            * person_height_px(
                &input
                    .person_mask
                    .iter()
                    .map(|&m| m >= 0.5)
                    .collect::<Vec<_>>(),
                pw,
            ))
        .max(2.0);
        let network_room = super::front::MaskRoom::new(input.person_mask, pw, ph);
        let cleaned = super::front::clean_border(&photo, input.person_mask, &network_room, band);
        let model = body.model;
        let mut timings = Vec::new();
        let mut lap = {
            let mut t = Instant::now();
            move |name: &str, timings: &mut Vec<(String, f64)>| {
                timings.push((name.to_string(), t.elapsed().as_secs_f64()));
                t = Instant::now();
            }
        };
        let front_count = if o.front_share > 0.0 {
            let share = o.front_share.clamp(0.0, 0.95);
            ((o.sample.count as f32 * share) as usize)
                .min(super::front::core_pixels(&cleaned))
                .min(o.sample.count.saturating_sub(1))
        } else {
            0
        };
        let mut g = sample_canonical(
            body,
            &SampleOptions {
                count: o.sample.count - front_count,
                ..o.sample.clone()
            },
        )?;
        let vgroups = vertex_groups(model);
        let mut groups = gaussian_groups(&g, model, &vgroups);
        let face_group: Vec<u8> = model.faces.iter().map(|f| vgroups[f[0] as usize]).collect();
        lap("sample", &mut timings);

        let transforms = body.transforms_to(input.pose0)?;
        let posed_mesh = body.posed_mesh(&transforms)?;
        let raster = render::rasterize_mesh(&posed_mesh, &model.faces, input.camera)?;
        lap("pose + z-buffer", &mut timings);

        let proj = Projector::new(input.camera);
        let person: Vec<bool> = cleaned.iter().map(|&m| m >= 0.5).collect();
        let mut canon_normals: Vec<[f32; 3]> = (0..g.len())
            .into_par_iter()
            .with_min_len(2048)
            .map(|i| body.normal(&g.anchor(i)))
            .collect();
        let mut offset_len = vec![0.0f32; g.len()];
        if o.fit_offsets {
            let (posed, rots) = g.posed_cloud(body, &transforms)?;
            let posed_normals = posed_normals(&rots, &canon_normals);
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
        let (posed, rots) = g.posed_cloud(body, &transforms)?;
        let uvz = project_all(&proj, &posed.means);
        let depth = depth_image(&posed, input.camera)?;
        let mut vis = visible(&raster, &uvz);
        super::visibility::occluded_by_avatar(&mut vis, &uvz, &depth, proj.width, proj.height);
        let posed_normals = posed_normals(&rots, &canon_normals);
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
            regional_back: o.regional_back,
            hair: input.hair_mask,
            normals: Some(&posed_normals),
        });
        for (i, c) in colours.iter().enumerate() {
            g.set_base_colour(i, *c);
        }
        let mut sources = sources;
        lap("visibility + colour", &mut timings);
        let mut front_count = front_count;
        let room = (front_count > 0)
            .then(|| super::front::MaskRoom::new(&cleaned, proj.width, proj.height));
        if let Some(room) = &room {
            // Carve what the photo shows empty (the front takes the carved Gaussians' share),
            // and sink the surface the photo sees face-on below the front: there the front
            // reproduces the photo, and the samples stay as its backing for the other views.
            let eye = Vec3::from(input.camera.centre());
            let faces_camera = |i: usize| {
                let n = rots[i] * Vec3::from(canon_normals[i]);
                let to_eye = (eye - Vec3::from(posed.means[i])).normalize_or_zero();
                n.dot(to_eye) > FACE_ON_COS
            };
            for i in 0..g.len() {
                if sources[i] == ColourSource::Seen && faces_camera(i) {
                    let n = canon_normals[i];
                    for (d, nc) in g.offsets[i].iter_mut().zip(n) {
                        *d -= nc * SINK_M;
                    }
                    offset_len[i] -= SINK_M;
                }
            }
            let keep = super::front::uncontradicted(&uvz, room);
            front_count += g.len() - keep.len();
            g = g.select(&keep);
            offset_len = pick(&offset_len, &keep);
            canon_normals = pick(&canon_normals, &keep);
            groups = pick(&groups, &keep);
            sources = pick(&sources, &keep);
            let mut kept_uvz = pick(&uvz, &keep);
            // Centres on the silhouette's edge move a pixel inside it, then the footprints
            // shrink to fit: the photo shows the background beyond the edge.
            let pulled = super::front::pull_inside_silhouette(
                &mut g,
                &mut kept_uvz,
                &super::front::PullInput {
                    body,
                    transforms: &transforms,
                    room,
                    proj: &proj,
                },
                PULL_MAX_PX,
            )?;
            // The samples shrink only so far: they are the avatar's sides and back.
            super::front::keep_inside_silhouette(
                &mut g,
                &kept_uvz,
                room,
                proj.focal(),
                2.0,
                SAMPLE_MIN_SHARE,
            );
            lap(&format!("silhouette pull ({pulled})"), &mut timings);
        }
        if let Some(room) = &room {
            let mut front = super::front::build_front(
                body,
                &super::front::FrontInput {
                    photo: &photo,
                    person: &cleaned,
                    depth: &depth,
                    raster: &raster,
                    proj: &proj,
                    transforms: &transforms,
                    max_offset: o.silhouette.max_offset,
                    max_offset_above_chest: o.silhouette.max_rim_offset,
                },
                front_count,
                g.sh_degree,
            )?;
            let (front_posed, _) = front.posed_cloud(body, &transforms)?;
            let front_uvz = project_all(&proj, &front_posed.means);
            super::front::keep_inside_silhouette(
                &mut front,
                &front_uvz,
                room,
                proj.focal(),
                1.0,
                0.1,
            );
            let normals: Vec<[f32; 3]> = (0..front.len())
                .map(|i| body.normal(&front.anchor(i)))
                .collect();
            offset_len.extend(
                front
                    .offsets
                    .iter()
                    .zip(&normals)
                    .map(|(d, n)| d[0] * n[0] + d[1] * n[1] + d[2] * n[2]),
            );
            canon_normals.extend(normals);
            groups.extend(gaussian_groups(&front, model, &vgroups));
            sources.extend(std::iter::repeat_n(ColourSource::Seen, front.len()));
            g.extend(&front)?;
            lap(
                &format!("pixel-aligned front ({})", front.len()),
                &mut timings,
            );
        }
        // The colour term reads the network's mask (its generous border shows the background,
        // which the render must show too); the alpha is pulled to the matte of its edge.
        let matte = super::matte::matte_border(&photo, input.person_mask, &network_room);
        let (coarse, fine) = o.refine.split_stages();
        let mut stage_notes = Vec::new();
        for stage in [coarse, fine] {
            if stage.steps > 0 {
                let freedom = refine_freedom(
                    &g,
                    &sources,
                    o.refine.seen_only,
                    &EdgeView {
                        body,
                        transforms: &transforms,
                        proj: &proj,
                        room: &network_room,
                    },
                )?;
                let rep = super::refine::refine_some(
                    body,
                    &mut g,
                    input,
                    &stage,
                    &freedom,
                    Some(&matte),
                )?;
                stage_notes.extend(rep.stages.iter().map(|s| {
                    format!(
                        "{} at 1/{}: {:.2} -> {:.2} dB",
                        s.steps, s.factor, s.first_psnr, s.best_psnr
                    )
                }));
            }
            if o.drop_border_background {
                // After each stage: the fine steps fill what the first drop leaves, and paint
                // some of the background again where the network's mask is generous.
                // A dropped Gaussian can uncover another behind it: a few passes.
                let mut dropped = 0;
                for _ in 0..DROP_PASSES {
                    let flagged = border_background_of(&g, body, &transforms, input, &photo)?;
                    if flagged.is_empty() {
                        break;
                    }
                    dropped += flagged.len();
                    let keep = complement(&flagged, g.len());
                    g = g.select(&keep);
                    offset_len = pick(&offset_len, &keep);
                    canon_normals = pick(&canon_normals, &keep);
                    groups = pick(&groups, &keep);
                    sources = pick(&sources, &keep);
                }
                stage_notes.push(format!("{dropped} background-coloured dropped"));
            }
        }
        if o.refine.steps > 0 || o.drop_border_background {
            lap(
                &format!(
                    "refine {} steps ({})",
                    o.refine.steps,
                    stage_notes.join(", ")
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

/// A surface sample the photo sees with its normal within this cosine of the view ray lies
/// under the pixel-aligned front (which reproduces it pixel for pixel) and is sunk [`SINK_M`]
/// below it, so it backs the front in the other views without showing through in the photo's.
const FACE_ON_COS: f32 = 0.5;

/// The farthest (pixels) a surface sample's centre moves to sit inside the silhouette
/// ([`super::front::pull_inside_silhouette`]); centres farther out are carved.
const PULL_MAX_PX: f32 = 3.0;

/// The least share of its scale a surface sample keeps while its footprint shrinks to fit the
/// silhouette: 0.1 rather than 0.6 raised the re-render of sweater_jeans from 21.5 to 23.6 dB
/// with the sides of its turntable unchanged to the eye (BENCHMARKS, "The silhouette's edge").
const SAMPLE_MIN_SHARE: f32 = 0.1;

/// How far (metres, along the normal) a face-on sample sinks below the front.
const SINK_M: f32 = 0.006;

/// The canonical normals turned by each Gaussian's posing rotation (unit, the rotations being
/// orthonormal).
fn posed_normals(rots: &[Mat3], canon: &[[f32; 3]]) -> Vec<[f32; 3]> {
    rots.iter()
        .zip(canon)
        .map(|(r, n)| (*r * Vec3::from(*n)).to_array())
        .collect()
}

/// The indices below `n` not in `dropped`.
fn complement(dropped: &[usize], n: usize) -> Vec<usize> {
    let mut gone = vec![false; n];
    dropped.iter().for_each(|&i| gone[i] = true);
    (0..n).filter(|&i| !gone[i]).collect()
}

/// The entries of `v` at `keep`, in that order.
fn pick<T: Copy>(v: &[T], keep: &[usize]) -> Vec<T> {
    keep.iter().map(|&i| v[i]).collect()
}

/// The depth `cloud` renders at each pixel of `cam`'s image.
fn depth_image(cloud: &render::GaussianCloud, cam: &render::Camera) -> Result<Vec<f32>> {
    let out = render::render(
        cloud,
        cam,
        &render::RenderOptions {
            want_depth: true,
            ..Default::default()
        },
    )?;
    out.depth
        .map(|d| d.data)
        .ok_or_else(|| AvatarError::Invalid("the renderer returned no depth".into()))
}

/// Most rounds of dropping the border's background-coloured Gaussians after a stage.
const DROP_PASSES: usize = 3;

/// The Gaussians of `g` in front on the person mask's border whose colour is the background's
/// beside them ([`super::border::border_background`]), seen from the photo's camera.
fn border_background_of(
    g: &crate::gaussians::AvatarGaussians,
    body: &CanonicalBody,
    transforms: &[body::kinematics::Rigid],
    input: &StaticInput,
    photo: &[f32],
) -> Result<Vec<usize>> {
    let (posed, _) = g.posed_cloud(body, transforms)?;
    let depth = depth_image(&posed, input.camera)?;
    let colours: Vec<[f32; 3]> = (0..g.len()).map(|i| g.base_colour(i)).collect();
    let mask: Vec<bool> = input.person_mask.iter().map(|&m| m >= 0.5).collect();
    let (_, flagged) =
        super::border::border_background(&posed, &colours, photo, &mask, &depth, input.camera);
    Ok(flagged)
}

/// Pixels from the person mask's edge (either side) within which a hidden Gaussian's centre
/// lets the refinement change its shape: there its footprint can spill over the silhouette.
const HIDDEN_EDGE_PX: f32 = 4.0;

/// Where the photo's person mask lies for [`refine_freedom`].
struct EdgeView<'a> {
    body: &'a CanonicalBody<'a>,
    transforms: &'a [body::kinematics::Rigid],
    proj: &'a Projector,
    room: &'a super::front::MaskRoom,
}

/// What the refinement may change of each Gaussian: the seen ones everything; with
/// `seen_only` a hidden one only its shape, and only where its centre projects within
/// [`HIDDEN_EDGE_PX`] of the mask's edge (elsewhere nothing: Adam would move a Gaussian the
/// photo barely reaches by whole steps, fading the insides of a flared skirt).
fn refine_freedom(
    g: &crate::gaussians::AvatarGaussians,
    sources: &[ColourSource],
    seen_only: bool,
    view: &EdgeView,
) -> Result<Vec<super::refine::Freedom>> {
    use super::refine::Freedom;
    let (posed, _) = g.posed_cloud(view.body, view.transforms)?;
    let uvz = project_all(view.proj, &posed.means);
    Ok(sources
        .iter()
        .zip(&uvz)
        .map(|(&s, &[x, y, z])| match s {
            ColourSource::Seen => Freedom::Free,
            _ if !seen_only => Freedom::Free,
            _ => match view.room.at(x, y).filter(|_| z > 0.0) {
                Some(d) if d < HIDDEN_EDGE_PX => Freedom::Shape,
                _ => Freedom::Fixed,
            },
        })
        .collect())
}

/// Width of the mask border checked for background ([`super::front::clean_border`]), as a
/// share of the person's height in pixels: about 6 px on a 1000 px person.
const BORDER_BAND: f32 = 0.006;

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
