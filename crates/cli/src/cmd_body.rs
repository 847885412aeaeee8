//! `forwardrobe body ...`: inspect, pose and export body models, rebuild the built-in one.

use anyhow::{bail, Context, Result};
use body::{BodyModel, Pose, ShapeParams};
use std::borrow::Cow;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// `body` subcommands.
#[derive(clap::Subcommand)]
pub enum BodyCommand {
    /// Print a summary of a body model.
    Info {
        /// `builtin` or the path of an SMPL-X `.npz` model file.
        #[arg(long, default_value = "builtin")]
        model: String,
    },
    /// Pose a body with a motion frame and write the mesh as OBJ.
    ExportObj {
        /// `builtin` or the path of an SMPL-X `.npz` model file.
        #[arg(long, default_value = "builtin")]
        model: String,
        /// A procedural motion (walk, twirl, sway, kick, squat, wave) or a motion file/folder.
        #[arg(long, default_value = "walk")]
        motion: String,
        /// Frame index within the motion.
        #[arg(long, default_value_t = 0)]
        frame: usize,
        /// Output `.obj`.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Rebuild the built-in body model from the raw MakeHuman assets.
    ConvertMakehuman {
        /// The MakeHuman assets folder (e.g. ../shared/makehuman).
        #[arg(long)]
        makehuman: PathBuf,
        /// Output `.safetensors`.
        #[arg(short, long)]
        output: PathBuf,
    },
}

/// Loads `builtin` or an SMPL-X `.npz`.
pub fn load_model(spec: &str) -> Result<Cow<'static, BodyModel>> {
    if spec == "builtin" {
        Ok(Cow::Borrowed(
            body::builtin::builtin().context("loading the built-in body model")?,
        ))
    } else {
        let path = Path::new(spec);
        Ok(Cow::Owned(body::smplx::load_smplx(path).with_context(
            || format!("loading SMPL-X model {}", path.display()),
        )?))
    }
}

/// Runs a `body` subcommand.
pub fn run(cmd: BodyCommand) -> Result<()> {
    match cmd {
        BodyCommand::Info { model } => {
            let m = load_model(&model)?;
            print!("{}", summary(&m)?);
            Ok(())
        }
        BodyCommand::ExportObj {
            model,
            motion,
            frame,
            output,
        } => export_obj(&model, &motion, frame, &output),
        BodyCommand::ConvertMakehuman { makehuman, output } => {
            let m = body::builtin::convert::convert_makehuman(&makehuman).with_context(|| {
                format!("converting MakeHuman assets in {}", makehuman.display())
            })?;
            body::builtin::file::save(&m, &output)
                .with_context(|| format!("writing {}", output.display()))?;
            println!(
                "wrote {} ({} vertices, {} faces)",
                output.display(),
                m.num_vertices(),
                m.faces.len()
            );
            Ok(())
        }
    }
}

/// A human-readable summary of a model.
pub fn summary(m: &BodyModel) -> Result<String> {
    let shaped = m.shape(&ShapeParams::Neutral)?;
    let used: std::collections::BTreeSet<u32> = m.faces.iter().flatten().copied().collect();
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &i in &used {
        lo = lo.min(shaped.vertices[i as usize][1]);
        hi = hi.max(shaped.vertices[i as usize][1]);
    }
    let mut s = String::new();
    writeln!(s, "model:            {}", m.id)?;
    writeln!(
        s,
        "vertices:         {} ({} on the body surface)",
        m.num_vertices(),
        used.len()
    )?;
    writeln!(s, "faces:            {}", m.faces.len())?;
    for p in &m.parts {
        writeln!(s, "part:             {} ({} faces)", p.name, p.faces.len())?;
    }
    writeln!(s, "joints:           {} (SMPL-X order)", m.num_joints())?;
    let shape = match &m.shape_kind {
        body::ShapeKind::Linear {
            num_betas,
            num_expression,
        } => format!("{num_betas} betas + {num_expression} expression (linear)"),
        body::ShapeKind::Macro(_) => format!(
            "MakeHuman macro sliders -> {} blend shapes",
            m.shape_dirs.count
        ),
    };
    writeln!(s, "shape space:      {shape}")?;
    writeln!(
        s,
        "pose correctives: {}",
        if m.pose_dirs.is_some() {
            "yes (486)"
        } else {
            "no"
        }
    )?;
    writeln!(s, "height (neutral): {:.3} m", hi - lo)?;
    for name in [
        "pelvis",
        "left_hip",
        "left_knee",
        "left_ankle",
        "neck",
        "left_shoulder",
        "left_wrist",
    ] {
        let j = body::joints::joint_index(name).unwrap_or(0);
        let p = shaped.joints[j];
        writeln!(s, "  {name:<14} ({:+.3}, {:+.3}, {:+.3})", p[0], p[1], p[2])?;
    }
    Ok(s)
}

/// The shape a motion file asks for on this model (betas only mean something to SMPL-X models).
fn motion_shape(m: &BodyModel, motion: &body::motion::Motion) -> ShapeParams {
    match (&m.shape_kind, &motion.betas) {
        (body::ShapeKind::Linear { num_betas, .. }, Some(b)) => ShapeParams::Betas {
            betas: b.iter().take(*num_betas).copied().collect(),
            expression: Vec::new(),
        },
        (body::ShapeKind::Macro(_), Some(_)) => {
            eprintln!("note: the motion's SMPL-X betas do not apply to the built-in body; using its neutral shape");
            ShapeParams::Neutral
        }
        _ => ShapeParams::Neutral,
    }
}

fn export_obj(model: &str, motion: &str, frame: usize, output: &Path) -> Result<()> {
    let m = load_model(model)?;
    let mo = body::motion::resolve_motion(motion, 30.0)
        .with_context(|| format!("loading motion {motion}"))?;
    if frame >= mo.num_frames() {
        bail!(
            "motion {motion} has {} frames; frame {frame} does not exist",
            mo.num_frames()
        );
    }
    let shape = motion_shape(&m, &mo);
    let shaped = m.shape(&shape)?;
    // The file's world turn, made rigid about this body's own pelvis.
    let pose: Pose = mo.for_body(shaped.joints[0]).frame(frame);
    let posed = m.pose_shaped(&shaped, &pose)?;
    let obj = to_obj(&posed.vertices, &m.faces, &m.id);
    render::write_atomic(output, obj.as_bytes())?;
    println!(
        "wrote {} (motion {motion}, frame {frame}/{}, {} vertices)",
        output.display(),
        mo.num_frames(),
        posed.vertices.len()
    );
    Ok(())
}

/// A Wavefront OBJ of a triangle mesh.
pub fn to_obj(vertices: &[[f32; 3]], faces: &[[u32; 3]], name: &str) -> String {
    let mut s = String::with_capacity(vertices.len() * 32 + faces.len() * 24);
    let _ = writeln!(s, "# forwardrobe posed body ({name}), metres, y up");
    for v in vertices {
        let _ = writeln!(s, "v {:.6} {:.6} {:.6}", v[0], v[1], v[2]);
    }
    let _ = writeln!(s, "g body");
    for f in faces {
        let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    s
}
