//! Motion format detection: reads any supported motion file or folder by its
//! content (zip magic, JSON, keys and shapes), never by its file name.

use super::procedural::{procedural, ProceduralKind};
use super::{amass, lhm, native, Motion};
use crate::error::BodyError;
use crate::npz::Npz;
use std::io::Read;
use std::path::Path;

/// Frame rate given to LHM JSON folders, which do not store one.
pub const DEFAULT_FOLDER_FPS: f32 = 30.0;

/// The `.npz` key layouts accepted, for error messages.
pub const ACCEPTED_NPZ_LAYOUTS: &str = "AMASS SMPL-X split keys (root_orient [N,3], \
pose_body [N,63], trans [N,3], mocap_frame_rate; optional pose_hand [N,90], pose_jaw [N,3], \
pose_eye [N,6], betas, gender); AMASS SMPL-X poses [N,165] + trans [N,3] + mocap_frame_rate; \
AMASS SMPL+H poses [N,156] + trans [N,3] + mocap_framerate; forwardrobe full_pose [N,165] + \
transl [N,3] + fps [1]";

/// Reads a motion file or LHM folder (folders get [`DEFAULT_FOLDER_FPS`]).
pub fn load_motion(path: &Path) -> Result<Motion, BodyError> {
    load_motion_with_fps(path, DEFAULT_FOLDER_FPS)
}

/// Reads a motion file or folder; `folder_fps` is the frame rate of LHM JSON
/// input (which stores none). Files that store a frame rate keep theirs.
pub fn load_motion_with_fps(path: &Path, folder_fps: f32) -> Result<Motion, BodyError> {
    let meta = std::fs::metadata(path).map_err(|e| BodyError::io(path, e))?;
    if meta.is_dir() {
        return lhm::load_lhm_folder(path, folder_fps);
    }
    let mut head = [0u8; 64];
    let len = {
        let mut f = std::fs::File::open(path).map_err(|e| BodyError::io(path, e))?;
        read_head(&mut f, &mut head).map_err(|e| BodyError::io(path, e))?
    };
    let head = &head[..len];
    if head.starts_with(b"PK") {
        let mut npz = Npz::open(path)?;
        let keys = npz.keys();
        if native::is_native_layout(&keys) {
            native::load_native_from(&mut npz)
        } else {
            // Also produces the "unknown key layout" error listing the keys.
            amass::load_amass_from(&mut npz)
        }
    } else if head
        .iter()
        .find(|b| !b.is_ascii_whitespace())
        .is_some_and(|&b| b == b'{')
    {
        lhm::load_lhm_file(path, folder_fps)
    } else if head.is_empty() {
        Err(BodyError::format(
            path,
            "file is empty (expected an .npz motion archive or an LHM JSON frame)",
        ))
    } else {
        Err(BodyError::format(
            path,
            "not a motion file: expected an .npz (zip) archive, an LHM JSON frame file \
             or a folder of them",
        ))
    }
}

fn read_head(f: &mut std::fs::File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        let k = f.read(&mut buf[n..])?;
        if k == 0 {
            break;
        }
        n += k;
    }
    Ok(n)
}

/// A motion named on a command line: an existing file or folder (read with
/// [`load_motion_with_fps`]), or else a procedural motion name (`walk`,
/// `twirl`, `sway`, `kick`, `squat`, `wave`) generated at `fps` for one loop.
pub fn resolve_motion(spec: &str, fps: f32) -> Result<Motion, BodyError> {
    let path = Path::new(spec);
    if path.exists() {
        return load_motion_with_fps(path, fps);
    }
    match ProceduralKind::from_name(spec) {
        Some(kind) => procedural(kind, fps, None),
        None => Err(BodyError::format(
            path,
            format!(
                "no such file or folder, and not a procedural motion name (one of {})",
                ProceduralKind::ALL.map(|k| k.name()).join(", ")
            ),
        )),
    }
}
