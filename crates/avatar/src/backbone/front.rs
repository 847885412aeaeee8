//! The pixel-aligned front: one Gaussian per cell of a regular grid over the person's pixels,
//! placed where the cell's ray meets the avatar's surface (its depth as the silhouette-fitted
//! Gaussians render it), sized to the cell's footprint, facing the camera and coloured with the
//! cell's mean photo colour. Re-rendered from the photo's camera the front reproduces the photo;
//! each Gaussian is anchored at the body point under its pixel (or the nearest one where the
//! photo's silhouette leaves the fitted body), so the skinning follows the body while the
//! Gaussians follow the photo.
//!
//! The grid's cells lie inside the person mask eroded to its confident core (`mask >= 0.75`),
//! and only such pixels enter a cell's colour, so the mask's soft border (where the background
//! shows through) is not copied into the avatar.

use body::surface::SurfacePoint;
use glam::{Mat3, Quat, Vec3};
use rayon::prelude::*;

use crate::canonical::CanonicalBody;
use crate::error::{AvatarError, Result};
use crate::gaussians::{orthonormal, rgb_to_dc, AvatarGaussians};
use crate::imaging::Projector;
use body::kinematics::Rigid;

use super::border::BACKGROUND_DISTANCE;

/// Mask value from which a pixel counts as surely the person (front cells and their colours).
pub const CORE_MASK: f32 = 0.75;

/// Tangential standard deviation of a front Gaussian in grid cells: about half a cell, so
/// neighbours overlap enough to leave no gaps and little enough to keep the cell's detail.
const SIGMA_CELLS: f32 = 0.55;

/// Thickness (normal standard deviation) as a share of the tangential one.
const THICKNESS: f32 = 0.15;

/// How far in front of the surface (metres) the front sits, so it covers the surface-sampled
/// Gaussians in the photo's view without visibly leaving the body in any other.
const LIFT_M: f32 = 0.002;

/// Opacity of a front Gaussian.
const OPACITY: f32 = 0.99;

/// What the front is built from.
pub struct FrontInput<'a> {
    /// Photo as `[0, 1]` RGB (the stored values), row-major, `width * height * 3`.
    pub photo: &'a [f32],
    /// Soft person mask, `width * height`.
    pub person: &'a [f32],
    /// Depth (camera z) of the posed surface-sampled Gaussians; 0 or non-finite where empty.
    pub depth: &'a [f32],
    /// The fitted body mesh's z-buffer at the photo camera.
    pub raster: &'a render::MeshRaster,
    /// The photo's camera.
    pub proj: &'a Projector,
    /// Canonical to photo-pose joint transforms.
    pub transforms: &'a [Rigid],
    /// Longest offset (metres) of a front Gaussian from its anchor; a cell farther from the
    /// fitted body is left to the surface samples.
    pub max_offset: f32,
    /// The same above the upper chest (`spine3`), where a long offset would hang a Gaussian off
    /// the head or the shoulders (the silhouette fit's rim cap).
    pub max_offset_above_chest: f32,
}

/// The number of pixels of the person's confident core ([`CORE_MASK`]).
pub fn core_pixels(person: &[f32]) -> usize {
    person.iter().filter(|&&m| m >= CORE_MASK).count()
}

/// Luminance range (max - min, `[0, 1]`) from which a cell holds detail and is split in four.
const DETAIL_RANGE: f32 = 0.12;

/// What a cell holds.
#[derive(Clone, Copy, PartialEq, Eq)]
enum CellDetail {
    /// Nothing to resolve: one Gaussian.
    Flat,
    /// Colour detail: four Gaussians of half the side.
    Texture,
    /// The person mask's edge: split in four like texture.
    Edge,
}

/// What the square of side `step` centred at (x, y) holds: the person mask's edge, a luminance
/// range above [`DETAIL_RANGE`], or neither.
fn detail_of(
    inp_photo: &[f32],
    person: &[f32],
    w: usize,
    h: usize,
    (x, y): (f32, f32),
    step: f32,
) -> CellDetail {
    let half = step * 0.5;
    let (x0, x1) = (
        (x - half).max(0.0) as usize,
        ((x + half).ceil() as usize).min(w),
    );
    let (y0, y1) = (
        (y - half).max(0.0) as usize,
        ((y + half).ceil() as usize).min(h),
    );
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for yy in y0..y1 {
        for xx in x0..x1 {
            let q = yy * w + xx;
            if person[q] < CORE_MASK {
                return CellDetail::Edge;
            }
            let l = (inp_photo[q * 3] + inp_photo[q * 3 + 1] + inp_photo[q * 3 + 2]) / 3.0;
            lo = lo.min(l);
            hi = hi.max(l);
        }
    }
    if hi - lo > DETAIL_RANGE {
        CellDetail::Texture
    } else {
        CellDetail::Flat
    }
}

/// The grid cells `(x, y, side)` inside the core: a grid of spacing `step`, each cell with colour
/// detail or the mask's edge split into four of half the side ([`detail_of`]).
fn cells(photo: &[f32], person: &[f32], w: usize, h: usize, step: f32) -> Vec<(f32, f32, f32)> {
    let (nx, ny) = ((w as f32 / step) as usize, (h as f32 / step) as usize);
    let core = |x: f32, y: f32| {
        let (px, py) = (x as usize, y as usize);
        px < w && py < h && person[py * w + px] >= CORE_MASK
    };
    let mut out = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) = ((i as f32 + 0.5) * step, (j as f32 + 0.5) * step);
            let detail = if step >= 2.0 {
                detail_of(photo, person, w, h, (x, y), step)
            } else {
                CellDetail::Flat
            };
            match detail {
                CellDetail::Flat => {
                    if core(x, y) {
                        out.push((x, y, step));
                    }
                }
                CellDetail::Texture | CellDetail::Edge => {
                    let q = step * 0.25;
                    for (dx, dy) in [(-q, -q), (q, -q), (-q, q), (q, q)] {
                        if core(x + dx, y + dy) {
                            out.push((x + dx, y + dy, step * 0.5));
                        }
                    }
                }
            }
        }
    }
    out
}

/// For every pixel, the nearest pixel the body mesh covers (its index); `usize::MAX`
/// everywhere when the mesh covers none.
fn nearest_body_pixel(face_id: &[u32], w: usize, h: usize) -> Vec<usize> {
    let marked: Vec<bool> = face_id
        .iter()
        .map(|&f| f != render::mesh::NO_FACE)
        .collect();
    nearest_marked(&marked, w, h)
}

/// For every pixel, the nearest marked pixel (its index), by a two-pass chamfer propagation;
/// `usize::MAX` everywhere when none is marked.
fn nearest_marked(marked: &[bool], w: usize, h: usize) -> Vec<usize> {
    let mut near = vec![usize::MAX; w * h];
    let mut dist = vec![f32::INFINITY; w * h];
    for (i, _) in marked.iter().enumerate().filter(|(_, &m)| m) {
        near[i] = i;
        dist[i] = 0.0;
    }
    let relax = |near: &mut [usize], dist: &mut [f32], i: usize, j: usize| {
        if near[j] == usize::MAX {
            return;
        }
        let (xi, yi) = ((i % w) as f32, (i / w) as f32);
        let (xn, yn) = ((near[j] % w) as f32, (near[j] / w) as f32);
        let d = (xi - xn).powi(2) + (yi - yn).powi(2);
        if d < dist[i] {
            dist[i] = d;
            near[i] = near[j];
        }
    };
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if x > 0 {
                relax(&mut near, &mut dist, i, i - 1);
            }
            if y > 0 {
                relax(&mut near, &mut dist, i, i - w);
                if x > 0 {
                    relax(&mut near, &mut dist, i, i - w - 1);
                }
                if x + 1 < w {
                    relax(&mut near, &mut dist, i, i - w + 1);
                }
            }
        }
    }
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            let i = y * w + x;
            if x + 1 < w {
                relax(&mut near, &mut dist, i, i + 1);
            }
            if y + 1 < h {
                relax(&mut near, &mut dist, i, i + w);
                if x + 1 < w {
                    relax(&mut near, &mut dist, i, i + w + 1);
                }
                if x > 0 {
                    relax(&mut near, &mut dist, i, i + w - 1);
                }
            }
        }
    }
    near
}

/// The person mask (its [`MaskRoom`] `room`) with its border cleaned of background: a pixel
/// of the mask within `band` pixels of its outside whose colour is within
/// [`BACKGROUND_DISTANCE`] of the nearest outside pixel's (the same bound by which a border
/// Gaussian counts as background-coloured) is set to 0. The network's mask is soft and a few
/// pixels generous; copying those pixels would put background-coloured Gaussians along every
/// silhouette.
pub fn clean_border(photo: &[f32], person: &[f32], room: &MaskRoom, band: f32) -> Vec<f32> {
    let (near, w) = (&room.near, room.width);
    let band2 = band * band;
    person
        .par_iter()
        .enumerate()
        .with_min_len(4096)
        .map(|(i, &m)| {
            let o = near[i];
            if m < 0.5 || o == usize::MAX {
                return m;
            }
            let (dx, dy) = (
                (i % w) as f32 - (o % w) as f32,
                (i / w) as f32 - (o / w) as f32,
            );
            if dx * dx + dy * dy > band2 {
                return m;
            }
            let d2: f32 = (0..3)
                .map(|c| (photo[i * 3 + c] - photo[o * 3 + c]).powi(2))
                .sum();
            if d2 < BACKGROUND_DISTANCE * BACKGROUND_DISTANCE {
                0.0
            } else {
                m
            }
        })
        .collect()
}

/// How far (pixels) outside the person mask a Gaussian's centre may project before the photo
/// is taken to contradict it.
const CARVE_TOLERANCE_PX: f32 = 1.5;

/// The indices of the Gaussians (centres at `uvz` in the photo's view) that the photo does not
/// contradict: a centre that projects onto the background, farther than
/// [`CARVE_TOLERANCE_PX`] from the person mask of `room`, lies on a ray the photo shows empty
/// (a body fit wider than the person, the gap between an arm and the torso), and is carved away.
pub fn uncontradicted(uvz: &[[f32; 3]], room: &MaskRoom) -> Vec<usize> {
    let (w, h) = (room.width, room.height);
    let tol2 = CARVE_TOLERANCE_PX * CARVE_TOLERANCE_PX;
    (0..uvz.len())
        .filter(|&i| {
            let [x, y, z] = uvz[i];
            if !(x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h && z > 0.0) {
                return true;
            }
            let p = y as usize * w + x as usize;
            match room.near_inside[p] {
                usize::MAX => true,
                q => {
                    let (dx, dy) = (x - (q % w) as f32 - 0.5, y - (q / w) as f32 - 0.5);
                    !room.outside[p] || dx * dx + dy * dy <= tol2
                }
            }
        })
        .collect()
}

/// The distance from each pixel to the outside of a person mask, for
/// [`keep_inside_silhouette`] (computed once per mask).
pub struct MaskRoom {
    /// Per pixel: outside the mask.
    pub(super) outside: Vec<bool>,
    /// Per pixel the nearest outside pixel.
    pub(super) near: Vec<usize>,
    /// Per pixel the nearest inside pixel.
    pub(super) near_inside: Vec<usize>,
    pub(super) width: usize,
    pub(super) height: usize,
}

impl MaskRoom {
    /// The room of the mask `person` (`mask >= 0.5` is inside), `width` x `height`.
    pub fn new(person: &[f32], width: usize, height: usize) -> MaskRoom {
        let outside: Vec<bool> = person.iter().map(|&m| m < 0.5).collect();
        let inside: Vec<bool> = outside.iter().map(|&o| !o).collect();
        let (near, near_inside) = rayon::join(
            || nearest_marked(&outside, width, height),
            || nearest_marked(&inside, width, height),
        );
        MaskRoom {
            outside,
            near,
            near_inside,
            width,
            height,
        }
    }

    /// Pixels from image point (x, y) to the nearest outside pixel's centre: 0 outside the
    /// mask, `None` off the image or when the mask has no outside.
    pub(super) fn at(&self, x: f32, y: f32) -> Option<f32> {
        let w = self.width;
        if !(x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < self.height) {
            return None;
        }
        let i = y as usize * w + x as usize;
        match self.near[i] {
            usize::MAX => None,
            _ if self.outside[i] => Some(0.0),
            o => Some(
                ((x - (o % w) as f32 - 0.5).powi(2) + (y - (o / w) as f32 - 0.5).powi(2)).sqrt(),
            ),
        }
    }
}

/// Shrinks the tangential scales of `g` (posed to the photo's view, centres at `uvz`) so that
/// each Gaussian's footprint in the photo (`sigmas` standard deviations) stays inside the
/// person mask of `room`: the surface samples along a silhouette are centimetres wide and
/// would otherwise spill over the background around the whole person. Each Gaussian keeps at
/// least `min_share` of its scale. Returns how many shrank.
pub fn keep_inside_silhouette(
    g: &mut AvatarGaussians,
    uvz: &[[f32; 3]],
    room: &MaskRoom,
    focal: f32,
    sigmas: f32,
    min_share: f32,
) -> usize {
    let mut shrunk = 0;
    for (s, &[x, y, z]) in g.log_scales.iter_mut().zip(uvz) {
        let Some(room) = room.at(x, y).filter(|_| z > 0.0) else {
            continue;
        };
        let sigma_px = s[0].max(s[1]).exp() * focal / z;
        if sigmas * sigma_px > room {
            let k = (room / (sigmas * sigma_px)).max(min_share).ln();
            s[0] += k;
            s[1] += k;
            shrunk += 1;
        }
    }
    shrunk
}

/// What [`pull_inside_silhouette`] needs besides the Gaussians.
pub struct PullInput<'a> {
    /// The canonical body the Gaussians are anchored on.
    pub body: &'a CanonicalBody<'a>,
    /// Canonical to photo-pose joint transforms.
    pub transforms: &'a [Rigid],
    /// The room of the cleaned person mask.
    pub room: &'a MaskRoom,
    /// The photo's camera.
    pub proj: &'a Projector,
}

/// Pixels inside the silhouette a pulled Gaussian's centre ends at.
const PULL_MARGIN_PX: f32 = 1.0;

/// Moves every Gaussian of `g` (posed to the photo's view, centres at `uvz`, updated) whose
/// centre projects outside the person mask or within [`PULL_MARGIN_PX`] of its edge onto a
/// point that margin inside, at the same depth, when the move is at most `max_shift_px`: the
/// photo shows the background there, and a sample of the side or the back whose centre sits
/// on the silhouette would cover it with the garment's colour whatever its size. The move is a
/// few millimetres, invisible from any other side. Returns how many moved.
pub fn pull_inside_silhouette(
    g: &mut AvatarGaussians,
    uvz: &mut [[f32; 3]],
    inp: &PullInput,
    max_shift_px: f32,
) -> Result<usize> {
    let w = inp.room.width;
    let centre = |q: usize| ((q % w) as f32 + 0.5, (q / w) as f32 + 0.5);
    let moves: Vec<Option<(f32, f32)>> = uvz
        .par_iter()
        .with_min_len(4096)
        .map(|&[x, y, z]| {
            let room = inp.room.at(x, y).filter(|_| z > 0.0)?;
            if room >= PULL_MARGIN_PX {
                return None;
            }
            let p = y as usize * w + x as usize;
            let (tx, ty) = if !inp.room.outside[p] {
                // Away from the nearest outside pixel.
                let o = inp.room.near[p];
                let (ox, oy) = centre(o);
                let (dx, dy) = (x - ox, y - oy);
                let d = (dx * dx + dy * dy).sqrt().max(1e-3);
                let k = (PULL_MARGIN_PX - room) / d;
                (x + dx * k, y + dy * k)
            } else {
                // To the nearest inside pixel, then the margin on.
                let q = inp.room.near_inside[p];
                if q == usize::MAX {
                    return None;
                }
                let (qx, qy) = centre(q);
                let (dx, dy) = (qx - x, qy - y);
                let d = (dx * dx + dy * dy).sqrt().max(1e-3);
                (qx + dx / d * PULL_MARGIN_PX, qy + dy / d * PULL_MARGIN_PX)
            };
            let shift = ((tx - x).powi(2) + (ty - y).powi(2)).sqrt();
            // Across a structure thinner than the margin (a finger) the move can land beyond
            // its far edge: only a move that gains room is made.
            let gains = inp.room.at(tx, ty).is_some_and(|r| r > room);
            (shift <= max_shift_px && gains).then_some((tx, ty))
        })
        .collect();
    let canon = g.canonical_means(inp.body);
    let mut posed = vec![[0.0f32; 3]; g.len()];
    let mut frames = vec![[0.0f32; 9]; g.len()];
    body::lbs::skin_points_and_frames(inp.transforms, &canon, &g.skin, &mut posed, &mut frames)
        .map_err(AvatarError::from)?;
    let mut moved = 0;
    for (i, m) in moves.iter().enumerate() {
        let Some((tx, ty)) = *m else { continue };
        let [x, y, z] = uvz[i];
        let blend = Mat3::from_cols_array(&frames[i]).transpose();
        if blend.determinant().abs() < 1e-8 {
            continue;
        }
        let delta =
            Vec3::from(inp.proj.unproject(tx, ty, z)) - Vec3::from(inp.proj.unproject(x, y, z));
        let off = Vec3::from(g.offsets[i]) + blend.inverse() * delta;
        g.offsets[i] = off.to_array();
        uvz[i] = [tx, ty, z];
        moved += 1;
    }
    Ok(moved)
}

/// Builds `count` front Gaussians of SH degree `sh_degree` (fewer when the core has fewer
/// pixels, or most cells lie beyond the offset caps).
pub fn build_front(
    body: &CanonicalBody,
    inp: &FrontInput,
    count: usize,
    sh_degree: u32,
) -> Result<AvatarGaussians> {
    if count == 0 {
        return Ok(AvatarGaussians {
            sh_degree,
            skin: body::SkinWeights {
                offsets: vec![0],
                joints: Vec::new(),
                weights: Vec::new(),
            },
            ..Default::default()
        });
    }
    // A grid of more cells than `count`, for the cells the offset caps leave out; finer when
    // too many were, then the cells beyond `count` left out evenly.
    let mut target = count + count / 8 + 16;
    let mut g = front_cells(body, inp, target, sh_degree)?;
    for _ in 0..3 {
        if g.len() >= count || target >= 8 * count {
            break;
        }
        target = (target as f32 * 1.1 * count as f32 / g.len().max(1) as f32) as usize;
        g = front_cells(body, inp, target.min(8 * count), sh_degree)?;
    }
    if g.len() > count {
        let n = g.len();
        let pick: Vec<usize> = (0..count).map(|k| k * n / count).collect();
        g = g.select(&pick);
    }
    Ok(g)
}

/// The front Gaussians of a grid of about `count` cells that the offset caps leave.
fn front_cells(
    body: &CanonicalBody,
    inp: &FrontInput,
    count: usize,
    sh_degree: u32,
) -> Result<AvatarGaussians> {
    let (w, h) = (inp.proj.width, inp.proj.height);
    let core = core_pixels(inp.person);
    let mut step = ((core as f32 / count as f32).sqrt()).max(1.0);
    let mut grid = cells(inp.photo, inp.person, w, h, step);
    // Detail cells count four times: widen the grid until the cells are about `count`, then
    // narrow it until there are at least `count`.
    for _ in 0..4 {
        if grid.len() <= count {
            break;
        }
        step *= (grid.len() as f32 / count as f32).sqrt();
        grid = cells(inp.photo, inp.person, w, h, step);
    }
    while grid.len() < count && step > 1.0 {
        step = (step * 0.97).max(1.0);
        grid = cells(inp.photo, inp.person, w, h, step);
    }
    let near = nearest_body_pixel(&inp.raster.face_id, w, h);
    let faces = &body.model.faces;
    // Per cell: the anchor, the point its ray meets, the cell's colour and the depth.
    struct Cell {
        anchor: SurfacePoint,
        target: [f32; 3],
        colour: [f32; 3],
        depth: f32,
        side: f32,
    }
    let made: Vec<Option<Cell>> = grid
        .par_iter()
        .with_min_len(1024)
        .map(|&(x, y, side)| {
            let half = (side * 0.5).max(0.5);
            let pix = (y as usize) * w + x as usize;
            let body_pix = near[pix];
            if body_pix == usize::MAX {
                return None;
            }
            let anchor = SurfacePoint {
                face: inp.raster.face_id[body_pix],
                bary: inp.raster.bary[body_pix],
            };
            let d = inp.depth[pix];
            let depth = if d.is_finite() && d > 0.0 {
                d
            } else {
                inp.raster.depth[body_pix]
            } - LIFT_M;
            if !(depth.is_finite() && depth > 0.0) {
                return None;
            }
            // The cell's mean colour over its core pixels.
            let (x0, x1) = (
                (x - half).max(0.0) as usize,
                ((x + half) as usize).min(w - 1),
            );
            let (y0, y1) = (
                (y - half).max(0.0) as usize,
                ((y + half) as usize).min(h - 1),
            );
            let mut sum = [0.0f32; 3];
            let mut k = 0.0f32;
            for yy in y0..=y1 {
                for xx in x0..=x1 {
                    let q = yy * w + xx;
                    if inp.person[q] >= CORE_MASK {
                        for (c, v) in sum.iter_mut().enumerate() {
                            *v += inp.photo[q * 3 + c];
                        }
                        k += 1.0;
                    }
                }
            }
            if k == 0.0 {
                return None;
            }
            Some(Cell {
                anchor,
                target: inp.proj.unproject(x, y, depth),
                colour: sum.map(|s| s / k),
                depth,
                side,
            })
        })
        .collect();
    let made: Vec<Cell> = made.into_iter().flatten().collect();
    let points: Vec<SurfacePoint> = made.iter().map(|c| c.anchor).collect();
    let skin = body::surface::surface_weights(&body.model.skin, faces, &points);
    let anchors: Vec<[f32; 3]> = points.iter().map(|p| body.position(p)).collect();
    let m = made.len();
    let mut posed = vec![[0.0f32; 3]; m];
    let mut frames = vec![[0.0f32; 9]; m];
    body::lbs::skin_points_and_frames(inp.transforms, &anchors, &skin, &mut posed, &mut frames)
        .map_err(AvatarError::from)?;
    let chest = body::joints::JOINT_NAMES
        .iter()
        .position(|&n| n == "spine3")
        .and_then(|j| body.da.joints.get(j))
        .map_or(f32::INFINITY, |j| j[1]);
    let to_world = inp.proj.camera_to_world();
    let mut kept = Vec::with_capacity(m);
    let focal = inp.proj.focal();
    let k3 = ((sh_degree + 1) * (sh_degree + 1)) as usize * 3;
    let mut g = AvatarGaussians {
        sh_degree,
        skin,
        ..Default::default()
    };
    for (k, c) in made.iter().enumerate() {
        let blend = Mat3::from_cols_array(&frames[k]).transpose();
        if blend.determinant().abs() < 1e-8 {
            return Err(AvatarError::Invalid(
                "pixel-aligned front: a degenerate skinning frame".into(),
            ));
        }
        let delta = Vec3::from(c.target) - Vec3::from(posed[k]);
        let offset = blend.inverse() * delta;
        let cap = if anchors[k][1] > chest {
            inp.max_offset_above_chest
        } else {
            inp.max_offset
        };
        if offset.length() <= cap {
            kept.push(k);
        }
        // Facing the camera in the photo's pose; the posing rotates canonical by `rot`.
        let rot = orthonormal(&frames[k]);
        let q = Quat::from_mat3(&(rot.transpose() * to_world)).normalize();
        let sigma = SIGMA_CELLS * c.side * c.depth / focal;
        g.anchor_face.push(c.anchor.face);
        g.anchor_bary.push(c.anchor.bary);
        g.offsets.push(offset.to_array());
        g.quats.push([q.w, q.x, q.y, q.z]);
        let s = sigma.max(1e-5).ln();
        g.log_scales
            .push([s, s, (THICKNESS * sigma).max(1e-6).ln()]);
        g.logit_opacities.push(render::logit(OPACITY));
        let mut sh = vec![0.0f32; k3];
        for (v, &col) in sh.iter_mut().zip(&c.colour) {
            *v = rgb_to_dc(col);
        }
        g.sh.extend_from_slice(&sh);
    }
    Ok(g.select(&kept))
}

#[cfg(test)]
mod tests {
    use super::nearest_body_pixel;

    #[test]
    fn the_nearest_body_pixel_is_found_across_the_image() {
        let (w, h) = (7, 5);
        let mut face = vec![render::mesh::NO_FACE; w * h];
        face[2 * w + 1] = 3;
        face[4 * w + 6] = 9;
        let near = nearest_body_pixel(&face, w, h);
        assert_eq!(near[0], 2 * w + 1);
        assert_eq!(near[2 * w + 3], 2 * w + 1);
        assert_eq!(near[3 * w + 6], 4 * w + 6);
        assert!(nearest_body_pixel(&[render::mesh::NO_FACE; 4], 2, 2)
            .iter()
            .all(|&n| n == usize::MAX));
    }
}
