//! The project's own motion file: an `.npz` with `full_pose` [N, 165] f32
//! (SMPL-X order, axis-angle), `transl` [N, 3] f32, `fps` [1] f32, optional
//! `betas` [n] f32, optional `looping` [1] f32 (non-zero = the motion loops) and
//! optional `world_turn` [3] f32 (the axis-angle turn a converted AMASS or LHM motion
//! was read with, whose pelvis term each body adds: [`Motion::for_body`]).
//! It is already in the y-up canonical frame: nothing is converted on read.

use super::amass::{read_betas, read_rows, scalar_fps};
use super::{check_finite, fill_joints, rest_frames, Motion, MotionFormat};
use crate::error::BodyError;
use crate::joints::NUM_JOINTS;
use crate::npz::Npz;
use npyz::WriterBuilder;
use std::io::Cursor;
use std::path::Path;

/// Whether an archive's keys are the native layout.
pub fn is_native_layout(keys: &[String]) -> bool {
    keys.iter().any(|k| k == "full_pose")
}

/// Reads a native motion file.
pub fn load_native(path: &Path) -> Result<Motion, BodyError> {
    let mut npz = Npz::open(path)?;
    load_native_from(&mut npz)
}

/// Reads a native motion from an open archive.
pub fn load_native_from(npz: &mut Npz) -> Result<Motion, BodyError> {
    let path = npz.path().to_path_buf();
    let cols = NUM_JOINTS * 3;
    let (pose, n) = read_rows(npz, "full_pose", None, cols, true)?.unwrap_or_default();
    if n == 0 {
        return Err(BodyError::format(
            &path,
            format!("key 'full_pose' has 0 frames, expected [N, {cols}] with N >= 1"),
        ));
    }
    check_finite(&path, "full_pose", &pose, cols, Some(0))?;
    let mut poses = rest_frames(n);
    fill_joints(&mut poses, &pose, 0, NUM_JOINTS);
    let (t, _) = read_rows(npz, "transl", Some(n), 3, true)?.unwrap_or_default();
    check_finite(&path, "transl", &t, 3, None)?;
    for (p, c) in poses.iter_mut().zip(t.chunks_exact(3)) {
        p.translation = [c[0], c[1], c[2]];
    }
    let fps = match npz.get("fps")? {
        Some(a) => scalar_fps(&path, "fps", &a.shape, &a.data)?,
        None => {
            return Err(BodyError::format(
                &path,
                "missing key 'fps' (expected shape [1])",
            ))
        }
    };
    let looping = match npz.get("looping")? {
        Some(a) if a.data.len() == 1 => a.data[0] != 0.0,
        Some(a) => {
            return Err(BodyError::format(
                &path,
                format!("key 'looping' has shape {:?}, expected [1]", a.shape),
            ))
        }
        None => false,
    };
    let world_turn = match npz.get("world_turn")? {
        Some(a) if a.data.len() == 3 && a.data.iter().all(|x| x.is_finite()) => {
            Some([a.data[0] as f32, a.data[1] as f32, a.data[2] as f32])
        }
        Some(a) => {
            return Err(BodyError::format(
                &path,
                format!(
                "key 'world_turn' has shape {:?} or a non-finite value, expected 3 finite numbers",
                a.shape
            ),
            ))
        }
        None => None,
    };
    let m = Motion {
        fps,
        poses,
        betas: read_betas(npz)?,
        gender: None,
        format: MotionFormat::Native,
        looping,
        world_turn,
    };
    m.validate()
        .map_err(|e| BodyError::format(&path, e.to_string()))?;
    Ok(m)
}

/// Writes `motion` to `path` in the native format, atomically: the archive is
/// written to a temporary file beside `path`, synced, then renamed over it, so
/// a failure never leaves a half-written file. The gender is not stored.
pub fn write_native(motion: &Motion, path: &Path) -> Result<(), BodyError> {
    motion.validate()?;
    let bytes = encode_native(motion).map_err(|e| BodyError::io(path, e))?;
    common::write_atomic(path, &bytes).map_err(|e| crate::BodyError::io(path, e))
}

/// The native `.npz` bytes of a motion.
fn encode_native(motion: &Motion) -> std::io::Result<Vec<u8>> {
    let n = motion.poses.len() as u64;
    let mut npz = npyz::npz::NpzWriter::new(Cursor::new(Vec::new()));
    let pose = motion.poses.iter().flat_map(|p| p.full_pose());
    write_f32(&mut npz, "full_pose", &[n, (NUM_JOINTS * 3) as u64], pose)?;
    let transl = motion.poses.iter().flat_map(|p| p.translation);
    write_f32(&mut npz, "transl", &[n, 3], transl)?;
    write_f32(&mut npz, "fps", &[1], [motion.fps])?;
    if let Some(b) = &motion.betas {
        write_f32(&mut npz, "betas", &[b.len() as u64], b.iter().copied())?;
    }
    let looping = if motion.looping { 1.0 } else { 0.0 };
    write_f32(&mut npz, "looping", &[1], [looping])?;
    if let Some(r) = motion.world_turn {
        write_f32(&mut npz, "world_turn", &[3], r)?;
    }
    let cursor = npz
        .zip_writer()
        .finish()
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    Ok(cursor.into_inner())
}

fn write_f32<W: std::io::Write + std::io::Seek>(
    npz: &mut npyz::npz::NpzWriter<W>,
    name: &str,
    shape: &[u64],
    values: impl IntoIterator<Item = f32>,
) -> std::io::Result<()> {
    let mut w = npz
        .array::<f32>(name, Default::default())?
        .default_dtype()
        .shape(shape)
        .begin_nd()?;
    w.extend(values)?;
    w.finish()
}
