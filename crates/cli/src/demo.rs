//! `forwardrobe demo`: the main job on the built-in default input.
//!
//! 1. The body layer: the built-in body sampled as 3D Gaussians coloured by
//!    skinning region, driven by procedural motions through LBS and rendered
//!    with the CPU rasterizer, plus posed OBJ meshes.
//! 2. The built-in input photo: frame 0 of a synthetic subject in a skirt
//!    (cloth simulated, rendered from the front camera), then the whole
//!    photo -> avatar path of `forwardrobe reconstruct` on it, with debug
//!    pictures.
//! 3. The avatar animated (kick), its garment recoloured and animated again
//!    (twirl), as GIFs with contact sheets.

use anyhow::{Context, Result};
use body::surface::{sample_surface, surface_position, surface_weights, SurfacePoint};
use body::{BodyModel, Pose, ShapeParams, SkinWeights};
use glam::{Mat3, Quat, Vec3};
use render::{Camera, GaussianCloud, RenderOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `demo`.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Number of Gaussians sampled on the body.
    #[arg(long, default_value_t = 40_000)]
    pub gaussians: usize,
    /// Image size in pixels (square).
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Seed of the built-in synthetic input subject.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
}

/// Writes the built-in input photo (frame 0, front view of a synthetic subject in a skirt).
fn builtin_photo(seed: u64, size: u32, path: &Path) -> Result<()> {
    let opts = synth::MakeOptions {
        frames: 1,
        size,
        ..Default::default()
    };
    let (_, frames) =
        synth::make_subject(seed, Some(synth::GarmentKind::Skirt), Some("twirl"), &opts)
            .context("generating the built-in synthetic subject")?;
    let f = frames
        .iter()
        .find(|f| f.frame == 0 && f.view == 0)
        .context("the synthetic subject has no front view of frame 0")?;
    let img = render::Image {
        width: size as usize,
        height: size as usize,
        channels: 3,
        data: f.rgb.iter().map(|&v| v as f32 / 255.0).collect(),
    };
    save_png(&img, path)
}

/// A colour per skinning region, for looking at the joint mapping.
fn region_colour(joint: usize) -> [f32; 3] {
    let name = body::joints::JOINT_NAMES[joint];
    let side = if name.starts_with("left_") {
        0.0
    } else if name.starts_with("right_") {
        1.0
    } else {
        0.5
    };
    let base: [f32; 3] = match name
        .trim_start_matches("left_")
        .trim_start_matches("right_")
    {
        "pelvis" => [0.55, 0.55, 0.55],
        "hip" => [0.85, 0.30, 0.25],
        "knee" => [0.95, 0.65, 0.20],
        "ankle" | "foot" => [0.95, 0.90, 0.35],
        "spine1" => [0.30, 0.55, 0.85],
        "spine2" => [0.35, 0.70, 0.80],
        "spine3" => [0.40, 0.80, 0.70],
        "neck" | "collar" => [0.60, 0.45, 0.80],
        "head" | "jaw" | "eye_smplhf" => [0.90, 0.75, 0.65],
        "shoulder" => [0.30, 0.75, 0.35],
        "elbow" => [0.55, 0.85, 0.30],
        "wrist" => [0.80, 0.90, 0.40],
        _ => [0.95, 0.55, 0.75], // fingers
    };
    // Left side lighter, right side darker, so left/right mix-ups show.
    let k = 1.15 - 0.3 * side;
    base.map(|c| (c * k).min(1.0))
}

/// Gaussians on the body surface in the rest pose: means, rest rotations, weights, colours.
struct BodySplats {
    means: Vec<[f32; 3]>,
    rotations: Vec<Mat3>,
    weights: SkinWeights,
    cloud: GaussianCloud,
}

fn body_splats(model: &BodyModel, rest: &[[f32; 3]], n: usize) -> Result<BodySplats> {
    let pts: Vec<SurfacePoint> = sample_surface(rest, &model.faces, |_| 1.0, n, 7);
    let weights = surface_weights(&model.skin, &model.faces, &pts);
    let area: f32 = model
        .faces
        .iter()
        .map(|f| {
            body::surface::triangle_area(
                rest[f[0] as usize],
                rest[f[1] as usize],
                rest[f[2] as usize],
            )
        })
        .sum();
    let spacing = (area / n.max(1) as f32).sqrt();
    let mut cloud = GaussianCloud::new(0);
    let mut means = Vec::with_capacity(n);
    let mut rotations = Vec::with_capacity(n);
    for (i, p) in pts.iter().enumerate() {
        let m = surface_position(rest, &model.faces, p);
        let [a, b, c] = model.faces[p.face as usize].map(|k| Vec3::from(rest[k as usize]));
        let nrm = (b - a).cross(c - a).normalize_or_zero();
        let t1 = (b - a).normalize_or_zero();
        let rot = Mat3::from_cols(t1, nrm.cross(t1), nrm);
        let dominant = weights
            .influences(i)
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .map_or(0, |(j, _)| j);
        let col = region_colour(dominant);
        let sh: Vec<f32> = col.iter().map(|&c| (c - 0.5) / 0.282_094_8).collect();
        let q = Quat::from_mat3(&rot).normalize();
        let s = (0.7 * spacing).ln();
        cloud
            .push(
                m,
                [q.w, q.x, q.y, q.z],
                [s, s, (0.2 * spacing).ln()],
                render::logit(0.95),
                &sh,
            )
            .context("building the body splats")?;
        means.push(m);
        rotations.push(rot);
    }
    Ok(BodySplats {
        means,
        rotations,
        weights,
        cloud,
    })
}

/// Poses the splats with skinning transforms: means by LBS, rotations by the
/// orthonormalised blended frame.
fn pose_splats(s: &BodySplats, skinning: &[body::kinematics::Rigid]) -> Result<GaussianCloud> {
    let mut out = s.cloud.clone();
    let mut frames = vec![[0.0f32; 9]; s.means.len()];
    body::lbs::skin_points_and_frames(skinning, &s.means, &s.weights, &mut out.means, &mut frames)?;
    for ((q, f), r0) in out.quats.iter_mut().zip(&frames).zip(&s.rotations) {
        let m = Mat3::from_cols_array(f).transpose();
        let x = m.x_axis.normalize_or_zero();
        let y = (m.y_axis - x * x.dot(m.y_axis)).normalize_or_zero();
        let r = Mat3::from_cols(x, y, x.cross(y)) * *r0;
        let qq = Quat::from_mat3(&r).normalize();
        *q = [qq.w, qq.x, qq.y, qq.z];
    }
    Ok(out)
}

fn save_png(img: &render::Image, path: &Path) -> Result<()> {
    let bytes = img.to_u8();
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf)
        .write_image(
            &bytes,
            img.width as u32,
            img.height as u32,
            image::ExtendedColorType::Rgb8,
        )
        .with_context(|| format!("encoding {}", path.display()))?;
    render::write_atomic(path, &buf).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

use image::ImageEncoder as _;

/// Runs the demo.
pub fn run(args: DemoArgs) -> Result<()> {
    let t0 = Instant::now();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let model = body::builtin::builtin().context("loading the built-in body")?;
    print!("{}", crate::cmd_body::summary(model)?);
    let shaped = model.shape(&ShapeParams::Neutral)?;
    let splats = body_splats(model, &shaped.vertices, args.gaussians)?;
    let size = args.size;
    let dist = 3.2f32;
    let f = size as f32 * dist / 2.1;
    let camera = Camera::look_at(
        [0.0, -0.05, dist],
        [0.0, -0.05, 0.0],
        [0.0, 1.0, 0.0],
        size,
        size,
        f,
        f,
    )?;
    let opts = RenderOptions {
        background: [1.0, 1.0, 1.0],
        ..Default::default()
    };
    let rest = render::render(&splats.cloud, &camera, &opts)?;
    save_png(&rest.rgb, &args.out.join("body_rest_regions.png"))?;

    let mut timings = Vec::new();
    for (name, frames) in [
        ("walk", vec![0usize, 8, 16, 24]),
        ("kick", vec![30]),
        ("wave", vec![15]),
    ] {
        let motion = body::motion::resolve_motion(name, 30.0)?;
        for k in frames {
            let k = k.min(motion.num_frames() - 1);
            let pose: Pose = motion.frame(k);
            let t = Instant::now();
            let kin = body::kinematics::forward_kinematics(&shaped.joints, &model.parents, &pose)?;
            let posed = pose_splats(&splats, &kin.skinning)?;
            let img = render::render(&posed, &camera, &opts)?;
            timings.push(t.elapsed().as_secs_f64() * 1e3);
            save_png(&img.rgb, &args.out.join(format!("{name}_{k:03}.png")))?;
            if k == 16 || name == "kick" {
                let mesh = model.pose_shaped(&shaped, &pose)?;
                let obj = crate::cmd_body::to_obj(&mesh.vertices, &model.faces, &model.id);
                render::write_atomic(&args.out.join(format!("{name}_{k:03}.obj")), obj.as_bytes())?;
            }
        }
    }
    timings.sort_by(f64::total_cmp);
    println!(
        "rendered {} frames of {} Gaussians at {size}x{size}: median {:.1} ms per frame (FK + LBS + rasterize)",
        timings.len(),
        splats.means.len(),
        timings[timings.len() / 2]
    );

    let photo = args.out.join("input_photo.png");
    let t1 = Instant::now();
    builtin_photo(args.seed, args.size, &photo)?;
    println!(
        "built-in input photo: {} ({:.1} s: synthetic subject in a skirt, cloth simulated)",
        photo.display(),
        t1.elapsed().as_secs_f64()
    );
    crate::cmd_reconstruct::run(crate::cmd_reconstruct::ReconstructArgs {
        photo,
        output: args.out.join("avatar.fwr"),
        garment: None,
        debug_dir: Some(args.out.join("reconstruct")),
        gaussians: args.gaussians,
        seed: 0x5eed,
        label_weights: None,
        fov: 50.0,
        refine: 0,
        import_ply: None,
        import_pose: None,
        allow_multiple: false,
    })?;
    let out = |name: &str| args.out.join(name).to_string_lossy().to_string();
    let t2 = Instant::now();
    crate::run_words(&[
        "animate",
        &out("avatar.fwr"),
        "--motion",
        "kick",
        "--frames",
        "30",
        "--size",
        "384",
        "-o",
        &out("avatar_kick.gif"),
        "--sheet",
        &out("avatar_kick_sheet.png"),
    ])?;
    crate::run_words(&[
        "recolor",
        &out("avatar.fwr"),
        "--color",
        "#8a1c3d",
        "-o",
        &out("avatar_red.fwr"),
    ])?;
    crate::run_words(&[
        "animate",
        &out("avatar_red.fwr"),
        "--motion",
        "twirl",
        "--frames",
        "30",
        "--size",
        "384",
        "-o",
        &out("avatar_red_twirl.gif"),
        "--sheet",
        &out("avatar_red_twirl_sheet.png"),
    ])?;
    println!(
        "animated and recoloured the avatar ({:.1} s): avatar_kick.gif, avatar_red_twirl.gif",
        t2.elapsed().as_secs_f64()
    );
    println!(
        "outputs in {} ({:.1} s)",
        args.out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
