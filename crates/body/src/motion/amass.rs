//! AMASS `.npz` motions: SMPL-X with split keys (`root_orient`, `pose_body`,
//! `pose_hand`, `pose_jaw`, `pose_eye`, `trans`, `mocap_frame_rate`, `betas`,
//! `gender`) or a flat `poses` [N, 165]; SMPL+H with `poses` [N, 156] and
//! `mocap_framerate`. The layout is detected from keys and shapes.
//!
//! AMASS is z-up; every posed body is turned rigidly into the y-up canonical
//! frame by the fixed rotation [`Z_UP_TO_Y_UP`] (-90 degrees about x,
//! `(x, y, z) -> (x, z, -y)`) about the origin: `R_root' = R * R_root` and
//! `t' = R (t + J0) - J0`, where `J0` is the pelvis rest position of the body
//! (SMPL-X's global orientation turns the body about `J0`, not the origin).
//! The loader applies `R * R_root` and `R * t` and records `R` as the motion's
//! `world_turn`; [`Motion::for_body`] adds the pelvis term `(R - I) J0` of the
//! body the motion drives. The other joints are relative to their parents and
//! unchanged.

use super::{check_finite, fill_joints, rest_frames, rotate_world, Motion, MotionFormat};
use crate::error::BodyError;
use crate::npz::Npz;
use crate::pose::Pose;
use std::path::Path;

/// The z-up to y-up rotation as an axis-angle vector: -90 degrees about x.
pub const Z_UP_TO_Y_UP: [f32; 3] = [-std::f32::consts::FRAC_PI_2, 0.0, 0.0];

/// Number of pose columns of an AMASS SMPL-X `poses` array (55 joints x 3).
pub const SMPLX_POSE_COLS: usize = 165;
/// Number of pose columns of an AMASS SMPL+H `poses` array (52 joints x 3).
pub const SMPLH_POSE_COLS: usize = 156;

/// Reads an AMASS `.npz` file (SMPL-X split keys, SMPL-X `poses` or SMPL+H `poses`).
pub fn load_amass(path: &Path) -> Result<Motion, BodyError> {
    let mut npz = Npz::open(path)?;
    load_amass_from(&mut npz)
}

/// Whether an archive's keys look like one of the AMASS layouts.
pub fn is_amass_layout(keys: &[String]) -> bool {
    keys.iter()
        .any(|k| k == "root_orient" || k == "pose_body" || k == "poses")
}

/// Reads an AMASS motion from an open archive.
pub fn load_amass_from(npz: &mut Npz) -> Result<Motion, BodyError> {
    let path = npz.path().to_path_buf();
    let keys = npz.keys();
    let (mut poses, format, betas) = if npz.has("root_orient") || npz.has("pose_body") {
        (read_split(npz)?, MotionFormat::AmassSmplx, read_betas(npz)?)
    } else if npz.has("poses") {
        read_poses(npz)?
    } else {
        return Err(BodyError::format(
            &path,
            format!(
                "unknown key layout: found keys [{}]; accepted: {}",
                keys.join(", "),
                super::detect::ACCEPTED_NPZ_LAYOUTS
            ),
        ));
    };
    let fps = read_fps(npz, format)?;
    rotate_world(&mut poses, Z_UP_TO_Y_UP);
    let m = Motion {
        fps,
        poses,
        betas,
        gender: read_gender(&path),
        format,
        looping: false,

        world_turn: Some(Z_UP_TO_Y_UP),
    };
    m.validate()
        .map_err(|e| BodyError::format(&path, e.to_string()))?;
    Ok(m)
}

/// A `[N, cols]` array read as f32 (any shape `[N, ...]` whose trailing sizes multiply to `cols`).
pub(crate) fn read_rows(
    npz: &mut Npz,
    key: &str,
    frames: Option<usize>,
    cols: usize,
    required: bool,
) -> Result<Option<(Vec<f32>, usize)>, BodyError> {
    let path = npz.path().to_path_buf();
    let n_txt = frames.map_or("N".to_string(), |n| n.to_string());
    let Some(a) = npz.get(key)? else {
        if required {
            return Err(BodyError::format(
                &path,
                format!("missing key '{key}' (expected shape [{n_txt}, {cols}])"),
            ));
        }
        return Ok(None);
    };
    let n = a.shape.first().copied().unwrap_or(0) as usize;
    super::check_frames(n, &format!("{}: key '{key}'", path.display()))?;
    let rest: u64 = a.shape.iter().skip(1).product();
    let ok = a.shape.len() >= 2 && rest as usize == cols && frames.is_none_or(|f| f == n);
    if !ok {
        return Err(BodyError::format(
            &path,
            format!(
                "key '{key}' has shape {:?}, expected [{n_txt}, {cols}]",
                a.shape
            ),
        ));
    }
    let data: Vec<f32> = a.data.iter().map(|&x| x as f32).collect();
    Ok(Some((data, n)))
}

/// The columns `range` of a row-major `[N, cols]` array.
fn columns(data: &[f32], cols: usize, range: std::ops::Range<usize>) -> Vec<f32> {
    data.chunks_exact(cols)
        .flat_map(|row| row[range.clone()].iter().copied())
        .collect()
}

fn read_split(npz: &mut Npz) -> Result<Vec<Pose>, BodyError> {
    let path = npz.path().to_path_buf();
    let (root, n) = read_rows(npz, "root_orient", None, 3, true)?.unwrap_or_default();
    if n == 0 {
        return Err(BodyError::format(
            &path,
            "key 'root_orient' has 0 frames, expected [N, 3] with N >= 1",
        ));
    }
    check_finite(&path, "root_orient", &root, 3, Some(0))?;
    let mut poses = rest_frames(n);
    fill_joints(&mut poses, &root, 0, 1);
    // (key, first joint, joint count, required)
    let blocks: [(&str, usize, usize, bool); 4] = [
        ("pose_body", 1, 21, true),
        ("pose_jaw", 22, 1, false),
        ("pose_eye", 23, 2, false),
        ("pose_hand", 25, 30, false),
    ];
    for (key, first, count, required) in blocks {
        if let Some((d, _)) = read_rows(npz, key, Some(n), 3 * count, required)? {
            check_finite(&path, key, &d, 3 * count, Some(first))?;
            fill_joints(&mut poses, &d, first, count);
        }
    }
    read_trans(npz, &mut poses)?;
    Ok(poses)
}

type PosesLayout = (Vec<Pose>, MotionFormat, Option<Vec<f32>>);

fn read_poses(npz: &mut Npz) -> Result<PosesLayout, BodyError> {
    let path = npz.path().to_path_buf();
    let a = npz.get("poses")?.unwrap_or_else(|| crate::npz::Array {
        shape: Vec::new(),
        data: Vec::new(),
    });
    let cols: u64 = a.shape.iter().skip(1).product();
    let (format, cols) = match (a.shape.len(), cols as usize) {
        (2, SMPLX_POSE_COLS) => (MotionFormat::AmassSmplxPoses, SMPLX_POSE_COLS),
        (2, SMPLH_POSE_COLS) => (MotionFormat::AmassSmplh, SMPLH_POSE_COLS),
        _ => {
            return Err(BodyError::format(
                &path,
                format!(
                    "key 'poses' has shape {:?}, expected [N, {SMPLX_POSE_COLS}] (SMPL-X) \
                     or [N, {SMPLH_POSE_COLS}] (SMPL+H)",
                    a.shape
                ),
            ))
        }
    };
    let n = a.shape[0] as usize;
    if n == 0 {
        return Err(BodyError::format(
            &path,
            format!("key 'poses' has 0 frames, expected [N, {cols}] with N >= 1"),
        ));
    }
    let data: Vec<f32> = a.data.iter().map(|&x| x as f32).collect();
    let mut poses = rest_frames(n);
    if format == MotionFormat::AmassSmplxPoses {
        check_finite(&path, "poses", &data, cols, Some(0))?;
        fill_joints(&mut poses, &data, 0, 55);
    } else {
        // SMPL+H: 22 body joints (same indices as SMPL-X), then 15 left-hand and
        // 15 right-hand joints in MANO order, which is SMPL-X's hand order.
        // Jaw (22) and eyes (23, 24) stay zero.
        for (range, first) in [(0..66, 0), (66..111, 25), (111..156, 40)] {
            let block = columns(&data, cols, range.clone());
            check_finite(&path, "poses", &block, range.len(), Some(first))?;
            fill_joints(&mut poses, &block, first, range.len() / 3);
        }
    }
    read_trans(npz, &mut poses)?;
    // SMPL+H betas live in a different shape space than SMPL-X's: not carried.
    let betas = if format == MotionFormat::AmassSmplxPoses {
        read_betas(npz)?
    } else {
        None
    };
    Ok((poses, format, betas))
}

fn read_trans(npz: &mut Npz, poses: &mut [Pose]) -> Result<(), BodyError> {
    let path = npz.path().to_path_buf();
    let (t, _) = read_rows(npz, "trans", Some(poses.len()), 3, true)?.unwrap_or_default();
    check_finite(&path, "trans", &t, 3, None)?;
    for (p, c) in poses.iter_mut().zip(t.chunks_exact(3)) {
        p.translation = [c[0], c[1], c[2]];
    }
    Ok(())
}

/// Reads the frame rate: `mocap_frame_rate` (SMPL-X) or `mocap_framerate` (SMPL+H).
fn read_fps(npz: &mut Npz, format: MotionFormat) -> Result<f32, BodyError> {
    let path = npz.path().to_path_buf();
    let preferred = if format == MotionFormat::AmassSmplh {
        ["mocap_framerate", "mocap_frame_rate"]
    } else {
        ["mocap_frame_rate", "mocap_framerate"]
    };
    for key in preferred {
        if let Some(a) = npz.get(key)? {
            return scalar_fps(&path, key, &a.shape, &a.data);
        }
    }
    Err(BodyError::format(
        &path,
        format!(
            "missing key '{}' (expected a scalar frame rate, shape [] or [1])",
            preferred[0]
        ),
    ))
}

/// A frame rate from a one-value array: finite and > 0.
pub(crate) fn scalar_fps(
    path: &Path,
    key: &str,
    shape: &[u64],
    data: &[f64],
) -> Result<f32, BodyError> {
    if data.len() != 1 {
        return Err(BodyError::format(
            path,
            format!("key '{key}' has shape {shape:?}, expected a scalar (shape [] or [1])"),
        ));
    }
    let fps = data[0] as f32;
    if !(fps.is_finite() && fps > 0.0) {
        return Err(BodyError::format(
            path,
            format!("key '{key}' is {}, expected a frame rate > 0", data[0]),
        ));
    }
    Ok(fps)
}

/// Optional `betas`: any shape with at least one value, flattened.
pub(crate) fn read_betas(npz: &mut Npz) -> Result<Option<Vec<f32>>, BodyError> {
    let path = npz.path().to_path_buf();
    let Some(a) = npz.get("betas")? else {
        return Ok(None);
    };
    if a.data.is_empty() {
        return Ok(None);
    }
    let b: Vec<f32> = a.data.iter().map(|&x| x as f32).collect();
    if let Some(i) = b.iter().position(|x| !x.is_finite()) {
        return Err(BodyError::format(
            &path,
            format!(
                "key 'betas' value {i} is {}, expected a finite number",
                b[i]
            ),
        ));
    }
    Ok(Some(b))
}

/// The optional `gender` string (numpy `U` or `S` dtype); anything unreadable is ignored.
fn read_gender(path: &Path) -> Option<String> {
    let mut archive = npyz::npz::NpzArchive::open(path).ok()?;
    let npy = archive.by_name("gender").ok()??;
    let v: Vec<String> = npy.into_vec().ok()?;
    let g = v
        .first()?
        .trim_matches(|c: char| c == '\0' || c.is_whitespace());
    (!g.is_empty()).then(|| g.to_string())
}
