//! An avatar written for other tools: glTF binary with its skin and motion ([`crate::gltf`]),
//! a 3DGS PLY (INRIA layout) or SPZ ([`crate::spz`]) of the canonical avatar or of one frame.

use crate::animate::{DriveOptions, Rig};
use crate::gltf::{glb_bytes, GltfSkeleton, SplatNames};
use crate::web::WebAvatar;
use crate::{Models, PipelineError, Result};
use avatar::Avatar;
use body::motion::Motion;
use body::Pose;
use render::GaussianCloud;
use std::path::Path;

/// What `forwardrobe export` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    /// glTF 2.0 binary: splats under `KHR_gaussian_splatting`, skin, animation.
    Glb,
    /// 3DGS PLY (INRIA layout).
    Ply,
    /// SPZ version 2.
    Spz,
}

impl ExportFormat {
    /// `glb`, `ply` or `spz`.
    pub fn parse(s: &str) -> Result<ExportFormat> {
        match s {
            "glb" => Ok(ExportFormat::Glb),
            "ply" => Ok(ExportFormat::Ply),
            "spz" => Ok(ExportFormat::Spz),
            other => Err(PipelineError::Invalid(format!(
                "--format {other:?}: not glb, ply or spz"
            ))),
        }
    }

    /// The file extension of the format.
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Glb => "glb",
            ExportFormat::Ply => "ply",
            ExportFormat::Spz => "spz",
        }
    }
}

/// What to export: the whole motion (glb) or one frame, or the canonical avatar.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportOptions {
    /// The format.
    pub format: ExportFormat,
    /// The drive (motion, fps, module); `None`: the avatar at rest, no animation.
    pub drive: Option<DriveOptions>,
    /// For PLY and SPZ with a drive: the frame to write (`None`: the canonical avatar).
    pub frame: Option<usize>,
    /// glb: the splat attribute names.
    pub gltf_names: SplatNames,
}

/// The rig of `avatar` on the drive's motion, or on its photo pose alone.
fn with_export_rig<T>(
    models: &Models,
    avatar: &Avatar,
    drive: Option<&DriveOptions>,
    f: impl FnOnce(&Rig) -> Result<T>,
) -> Result<T> {
    match drive {
        Some(d) => crate::animate::with_rig(models, avatar, d, f),
        None => {
            let still = Motion::new(30.0, vec![avatar.pose0.clone()])?;
            let mut d = DriveOptions::new("still");
            d.dynamics = crate::animate::DynamicsChoice::Off;
            let rig = Rig::new(models, avatar, &still, &d, None)?;
            f(&rig)
        }
    }
}

/// The bytes of `avatar` exported as `opts` says.
pub fn export_bytes(models: &Models, avatar: &Avatar, opts: &ExportOptions) -> Result<Vec<u8>> {
    Ok(export_counted(models, avatar, opts)?.0)
}

/// [`export_bytes`] and the number of Gaussians written: the animator's, so a skirt's bridging
/// copies (`avatar::continuity::bridge`) count, which the stored avatar does not hold yet.
fn export_counted(
    models: &Models,
    avatar: &Avatar,
    opts: &ExportOptions,
) -> Result<(Vec<u8>, usize)> {
    if opts.frame.is_some() && opts.drive.is_none() {
        return Err(PipelineError::Invalid(
            "--frame needs --motion (a frame of which motion?)".into(),
        ));
    }
    if opts.frame.is_some() && opts.format == ExportFormat::Glb {
        return Err(PipelineError::Invalid(
            "--frame is for ply and spz; a glb carries the whole motion".into(),
        ));
    }
    with_export_rig(models, avatar, opts.drive.as_ref(), |rig| {
        let count = rig.anim.len();
        let cloud = |rig: &Rig| -> Result<GaussianCloud> {
            match opts.frame {
                Some(k) if k >= rig.num_frames() => Err(PipelineError::Invalid(format!(
                    "--frame {k}: the motion has {} frames (0..={})",
                    rig.num_frames(),
                    rig.num_frames() - 1
                ))),
                Some(k) => rig.frame(k),
                None => Ok(rig.anim.canonical_cloud().clone()),
            }
        };
        let bytes = match opts.format {
            ExportFormat::Ply => render::ply::ply_bytes(&cloud(rig)?)?,
            ExportFormat::Spz => crate::spz::spz_bytes(&cloud(rig)?)?,
            ExportFormat::Glb => {
                let web = WebAvatar::from_rig(rig, avatar)?;
                let body = &rig.anim.body;
                let canonical_pose = Pose::da_pose();
                let frames: &[body::Pose] = if opts.drive.is_some() {
                    &rig.poses
                } else {
                    &[]
                };
                let name = opts
                    .drive
                    .as_ref()
                    .map(|d| d.motion.as_str())
                    .unwrap_or("rest");
                glb_bytes(
                    &web,
                    &GltfSkeleton {
                        rest_joints: &body.shaped.joints,
                        canonical_pose: &canonical_pose,
                        canonical_global: &body.da.kinematics.global,
                        frames,
                        fps: rig.fps,
                        name,
                        names: opts.gltf_names,
                    },
                )?
            }
        };
        Ok((bytes, count))
    })
}

/// Exports `avatar` to `path` (written atomically; the extension must match the format);
/// returns the number of Gaussians written.
pub fn export_file(
    models: &Models,
    avatar: &Avatar,
    opts: &ExportOptions,
    path: &Path,
) -> Result<usize> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if !ext.eq_ignore_ascii_case(opts.format.extension()) {
        return Err(PipelineError::Invalid(format!(
            "{}: the output's extension is not .{} (the --format)",
            path.display(),
            opts.format.extension()
        )));
    }
    let (bytes, count) = export_counted(models, avatar, opts)?;
    common::atomic::write_atomic(path, &bytes)
        .map_err(|e| PipelineError::Invalid(format!("{}: {e}", path.display())))?;
    Ok(count)
}
