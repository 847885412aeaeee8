//! The files the page reads for one avatar and one motion, and the static export.

use crate::assets::ASSETS;
use crate::{Result, ViewerError};
use avatar::Avatar;
use pipeline::animate::{with_rig, DriveOptions};
use pipeline::web::{
    layer_ply_name, layer_skin_name, manifest, motion_file_name, WebAvatar, WebMotion,
    MAX_WEB_FRAMES,
};
use pipeline::Models;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// The page's data files by name, and the manifest naming them.
#[derive(Clone, Debug)]
pub struct Bundle {
    /// `manifest.json`'s content.
    pub manifest: Value,
    /// File name to bytes (layer PLYs and skinning, the motion file).
    pub files: BTreeMap<String, Vec<u8>>,
}

/// The motion's display name: a procedural name as it is, a file by its stem.
pub fn motion_name(spec: &str) -> String {
    let p = Path::new(spec);
    if p.exists() {
        p.file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "motion".into())
    } else {
        spec.to_string()
    }
}

impl Bundle {
    /// The bundle of `avatar` driven as `drive` says (at most `max_frames` frames).
    pub fn build(
        models: &Models,
        avatar: &Avatar,
        drive: &DriveOptions,
        title: &str,
        max_frames: usize,
    ) -> Result<Bundle> {
        if max_frames == 0 || max_frames > MAX_WEB_FRAMES {
            return Err(ViewerError::Invalid(format!(
                "--frames {max_frames} is out of range 1..={MAX_WEB_FRAMES}"
            )));
        }
        let name = motion_name(&drive.motion);
        with_rig(models, avatar, drive, |rig| {
            let web = WebAvatar::from_rig(rig, avatar)?;
            let motion = WebMotion::from_rig(rig, &web, &name, max_frames)?;
            let mut files = BTreeMap::new();
            for (i, l) in web.layers.iter().enumerate() {
                if l.cloud.is_empty() {
                    continue;
                }
                files.insert(layer_ply_name(i), render::ply::ply_bytes(&l.cloud)?);
                files.insert(layer_skin_name(i), web.skin_bytes(i));
            }
            files.insert(motion_file_name(&motion.name), motion.to_bytes());
            Ok(Bundle {
                manifest: manifest(&web, &motion, title),
                files,
            })
        })
        .map_err(ViewerError::from)
    }
}

fn io(path: &Path, e: std::io::Error) -> ViewerError {
    ViewerError::Io {
        path: path.to_path_buf(),
        source: e,
    }
}

/// Writes the page, the vendored libraries and `bundle` into the folder `out`, all or nothing:
/// `out` must not exist, be empty, or hold an earlier export (its `manifest.json` and
/// `index.html`), which is replaced whole.
pub fn export_web(bundle: &Bundle, out: &Path) -> Result<()> {
    if out.exists() {
        if !out.is_dir() {
            return Err(ViewerError::Invalid(format!(
                "{}: exists and is not a folder",
                out.display()
            )));
        }
        let empty = std::fs::read_dir(out)
            .map_err(|e| io(out, e))?
            .next()
            .is_none();
        let earlier = out.join("manifest.json").is_file() && out.join("index.html").is_file();
        if !empty && !earlier {
            return Err(ViewerError::Invalid(format!(
                "{}: the folder is not empty and holds no earlier export; give a new folder",
                out.display()
            )));
        }
    }
    let staged = common::staging::StagedDir::beside(out).map_err(|e| io(out, e))?;
    fill(bundle, staged.path())?;
    staged.commit(true).map_err(|e| io(out, e))?;
    Ok(())
}

fn fill(bundle: &Bundle, dir: &Path) -> Result<()> {
    let write = |rel: &str, bytes: &[u8]| -> Result<()> {
        let p = dir.join(rel);
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).map_err(|e| io(d, e))?;
        }
        std::fs::write(&p, bytes).map_err(|e| io(&p, e))
    };
    for a in ASSETS {
        write(a.path, a.bytes)?;
    }
    for (name, bytes) in &bundle.files {
        write(name, bytes)?;
    }
    let text = serde_json::to_string_pretty(&bundle.manifest)
        .map_err(|e| ViewerError::Invalid(format!("manifest: {e}")))?;
    write("manifest.json", text.as_bytes())
}
