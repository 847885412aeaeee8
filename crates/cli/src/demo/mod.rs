//! `forwardrobe demo`: the main job on the built-in default input (or `--input photo.jpg`).
//!
//! 1. The body layer: the built-in body sampled as 3D Gaussians coloured by skinning region,
//!    driven by procedural motions through LBS and rendered with the CPU rasterizer, plus
//!    posed OBJ meshes.
//! 2. Two built-in input photos: frame 0 of a synthetic subject in a skirt and of one in
//!    trousers (cloth simulated, rendered from the front camera); with `--input` the user's
//!    photo takes the skirt subject's place.
//! 3. Each photo reconstructed into a garment-aware avatar, each avatar animated, the garment
//!    recoloured, the garments swapped between the two people and the swapped avatars
//!    animated, as GIFs with contact sheets: all through the `pipeline` library.
//! 4. A small continuity evaluation (`pipeline::continuity`, in a thread running alongside
//!    steps 1-3) and an `index.html` report linking all of it.

mod report;

use anyhow::{bail, Context, Result};
use avatar::tryon::TryOnOptions;
use body::surface::{sample_surface, surface_position, surface_weights, SurfacePoint};
use body::{BodyModel, Pose, ShapeParams, SkinWeights};
use glam::{Mat3, Quat, Vec3};
use pipeline::animate::{
    animate, AnimationKind, CameraSpec, DriveOptions, DynamicsChoice, FilmOptions,
};
use pipeline::continuity::{run_continuity, table_json, ContinuitySettings};
use pipeline::photo::{reconstruct_photo, ReconstructOptions};
use pipeline::Models;
use render::{Camera, GaussianCloud, RenderOptions};
use report::{Animation, Person, Report, Step};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The smallest `--size`: the built-in person, three quarters of the picture's height, is
/// then taller than the photo front end's minimum.
const MIN_SIZE: u32 = 320;

/// Arguments of `demo`.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Run the chain on this photo (PNG or JPEG) instead of the built-in skirt subject.
    #[arg(long)]
    pub input: Option<PathBuf>,
    /// Number of Gaussians on the body renders and in each avatar.
    #[arg(long, default_value_t = 40_000)]
    pub gaussians: usize,
    /// Image size in pixels (square) of the body renders and the built-in photos.
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Frames per animation.
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Seed of the built-in synthetic subjects (skirt: SEED, trousers: SEED + 1).
    #[arg(long, default_value_t = 11)]
    pub seed: u64,
    /// Subjects of the continuity evaluation (0: skip it).
    #[arg(long, default_value_t = 1)]
    pub eval_subjects: usize,
    /// Frames per subject of the continuity evaluation.
    #[arg(long, default_value_t = 24)]
    pub eval_frames: usize,
    /// Image size of the continuity evaluation.
    #[arg(long, default_value_t = 192)]
    pub eval_size: u32,
    /// Gaussians per avatar in the continuity evaluation.
    #[arg(long, default_value_t = 12_000)]
    pub eval_gaussians: usize,
}

/// Writes a built-in input photo: frame 0, front view of a synthetic subject in `kind`.
fn builtin_photo(seed: u64, kind: synth::GarmentKind, size: u32, path: &Path) -> Result<()> {
    let opts = synth::MakeOptions {
        frames: 1,
        size,
        ..Default::default()
    };
    let (_, frames) = synth::make_subject(seed, Some(kind), Some("twirl"), &opts)
        .with_context(|| format!("generating the built-in synthetic subject ({kind:?})"))?;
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
    Ok(pipeline::images::save_png(path, &img)?)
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
        let sh: Vec<f32> = col.iter().map(|&c| (c - 0.5) / render::SH_C0).collect();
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

/// Reconstructs `photo` into `out/NAME.fwr` with debug pictures in `out/reconstruct_NAME/`.
fn reconstruct(models: &Models, a: &DemoArgs, photo: &Path, name: &str) -> Result<()> {
    let opts = ReconstructOptions {
        gaussians: a.gaussians,
        ..Default::default()
    };
    let made = reconstruct_photo(models, photo, &opts, &|s| eprintln!("  {name}: {s}"))
        .with_context(|| format!("reconstructing {}", photo.display()))?;
    let fwr = a.out.join(format!("{name}.fwr"));
    made.avatar()
        .save(&fwr, models.body)
        .with_context(|| format!("writing {}", fwr.display()))?;
    let n = made.write_debug(&a.out.join(format!("reconstruct_{name}")))?;
    eprintln!(
        "  {name}: re-render from the input camera: PSNR {:.2} dB inside the person mask, silhouette IoU {:.3}",
        n.psnr_in_mask, n.silhouette_iou
    );
    Ok(())
}

/// What one person's avatar holds, for the report.
fn person(models: &Models, a: &DemoArgs, name: &str, photo: &str, caption: &str) -> Result<Person> {
    let av = avatar::asset::Avatar::load(&a.out.join(format!("{name}.fwr")), models.body)?;
    Ok(Person {
        name: name.into(),
        caption: caption.into(),
        photo: photo.into(),
        body: av.body.len(),
        garments: av
            .garments
            .iter()
            .map(|g| (g.description.category.clone(), g.gaussians.len()))
            .collect(),
    })
}

/// The continuity evaluation's settings of the demo (kick only).
fn eval_settings(a: &DemoArgs) -> ContinuitySettings {
    ContinuitySettings {
        subjects: a.eval_subjects,
        frames: a.eval_frames,
        size: a.eval_size,
        gaussians: a.eval_gaussians,
        seed: 1,
        motions: vec!["kick".into()],
    }
}

/// Runs the continuity evaluation, its progress to `continuity_log.txt`; the table as JSON.
fn run_eval(a: &DemoArgs) -> Result<serde_json::Value> {
    let models = Models::load()?;
    let log_path = a.out.join("continuity_log.txt");
    let log = std::sync::Mutex::new(
        std::fs::File::create(&log_path)
            .with_context(|| format!("creating {}", log_path.display()))?,
    );
    let t0 = Instant::now();
    let (_, table) = run_continuity(
        &models,
        &eval_settings(a),
        &|s| {
            if let Ok(mut f) = log.lock() {
                use std::io::Write as _;
                let _ = writeln!(f, "[{:6.1} s] {s}", t0.elapsed().as_secs_f64());
            }
        },
        &mut |_, _, _, _, _, _| {},
    )?;
    let json = table_json(&table);
    let path = a.out.join("continuity.json");
    render::write_atomic(&path, serde_json::to_string_pretty(&json)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(json)
}

/// Renders the body layer coloured by skinning region under a few motion frames.
fn body_renders(models: &Models, a: &DemoArgs) -> Result<String> {
    let model = models.body;
    print!("{}", crate::cmd_body::summary(model)?);
    let shaped = model.shape(&ShapeParams::Neutral)?;
    let splats = body_splats(model, &shaped.vertices, a.gaussians)?;
    let size = a.size;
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
    pipeline::images::save_png(&a.out.join("body_rest_regions.png"), &rest.rgb)?;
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
            pipeline::images::save_png(&a.out.join(format!("{name}_{k:03}.png")), &img.rgb)?;
            if k == 16 || name == "kick" {
                let mesh = model.pose_shaped(&shaped, &pose)?;
                let obj = crate::cmd_body::to_obj(&mesh.vertices, &model.faces, &model.id);
                render::write_atomic(&a.out.join(format!("{name}_{k:03}.obj")), obj.as_bytes())?;
            }
        }
    }
    timings.sort_by(f64::total_cmp);
    let note = format!(
        "{} frames of {} Gaussians at {size}x{size}: median {:.1} ms per frame (FK + LBS + rasterize)",
        timings.len(),
        splats.means.len(),
        timings[timings.len() / 2]
    );
    println!("rendered {note}");
    Ok(note)
}

/// Times one step and records it.
fn timed<T>(steps: &mut Vec<Step>, name: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
    let t = Instant::now();
    let r = f()?;
    let secs = t.elapsed().as_secs_f64();
    eprintln!("demo: {name}: {secs:.1} s");
    steps.push(Step {
        name: name.into(),
        secs,
    });
    Ok(r)
}

/// One animation of the demo: `avatar` (a `.fwr` in the output folder) under `motion`.
struct Shot<'a> {
    avatar: &'a str,
    motion: &'a str,
    variant: Option<&'a str>,
    caption: String,
}

/// Animates a shot to `NAME.gif` and `NAME_sheet.png` and records it for the report.
fn animate_shot(
    models: &Models,
    a: &DemoArgs,
    steps: &mut Vec<Step>,
    animations: &mut Vec<Animation>,
    shot: Shot,
) -> Result<()> {
    let name = match shot.variant {
        Some(v) => format!("{}_{}_{v}", shot.avatar, shot.motion),
        None => format!("{}_{}", shot.avatar, shot.motion),
    };
    let label = match shot.variant {
        Some(v) => format!("animate {} ({}, {v})", shot.avatar, shot.motion),
        None => format!("animate {} ({})", shot.avatar, shot.motion),
    };
    let mut drive = DriveOptions::new(shot.motion);
    match shot.variant {
        Some("baseline") => drive.baseline = true,
        Some("no_dynamics") => drive.dynamics = DynamicsChoice::Off,
        Some(other) => bail!("unknown demo variant {other}"),
        None => {}
    }
    // A user's photo can be any size: its avatars are filmed by the front camera at --size.
    let film = FilmOptions {
        camera: Some(if shot.avatar.starts_with("user") {
            CameraSpec::Front
        } else {
            CameraSpec::Input
        }),
        size: a.size,
        frames: Some(a.frames),
        ..Default::default()
    };
    timed(steps, &label, || {
        let path = a.out.join(format!("{}.fwr", shot.avatar));
        let av = avatar::Avatar::load(&path, models.body)?;
        let anim = animate(models, &av, &drive, &film, &|_, _| {})
            .with_context(|| format!("animating {}", path.display()))?;
        anim.write(&a.out.join(format!("{name}.gif")), AnimationKind::Gif)?;
        pipeline::images::save_png(
            &a.out.join(format!("{name}_sheet.png")),
            &anim.contact_sheet(6),
        )?;
        Ok(())
    })?;
    animations.push(Animation {
        gif: format!("{name}.gif"),
        sheet: format!("{name}_sheet.png"),
        caption: shot.caption,
    });
    Ok(())
}

/// Tries the garment of `source` on `target` into `NAME.fwr`.
fn tryon_step(
    models: &Models,
    a: &DemoArgs,
    steps: &mut Vec<Step>,
    target: &str,
    source: &str,
    name: &str,
) -> Result<()> {
    timed(
        steps,
        &format!("try-on: the {source} person's garment onto the {target} person"),
        || {
            let done = pipeline::edit::tryon_files(
                models,
                &a.out.join(format!("{target}.fwr")),
                &a.out.join(format!("{source}.fwr")),
                None,
                &TryOnOptions::default(),
                &a.out.join(format!("{name}.fwr")),
            )?;
            for (rep, _) in &done {
                eprintln!(
                    "  removed {:?} ({} Gaussians), inserted {}",
                    rep.removed_layers, rep.removed_gaussians, rep.inserted
                );
            }
            Ok(())
        },
    )
}

/// Runs the demo.
pub fn run(args: DemoArgs) -> Result<()> {
    let t0 = Instant::now();
    if args.gaussians == 0 || args.frames == 0 || !(MIN_SIZE..=4096).contains(&args.size) {
        bail!(
            "need --gaussians >= 1, --frames >= 1 and --size in {MIN_SIZE}..=4096 (the built-in \
             person fills three quarters of the picture and must be at least {} pixels tall)",
            vision::landmarks::MIN_PERSON_HEIGHT_PX
        );
    }
    avatar::check_gaussian_count(args.gaussians, "--gaussians")?;
    if args.eval_subjects > 0 {
        if args.eval_frames < 2 || args.eval_size < 32 {
            bail!("need --eval-frames >= 2 and --eval-size >= 32 (or --eval-subjects 0)");
        }
        avatar::check_gaussian_count(args.eval_gaussians, "--eval-gaussians")?;
    }
    if let Some(p) = &args.input {
        if !p.is_file() {
            bail!("--input {}: no such file", p.display());
        }
        // Decoded once up front, so a photo that cannot be read fails before any work.
        vision::landmarks::image_io::load_rgb(p)
            .with_context(|| format!("--input {}", p.display()))?;
    }
    if args.eval_subjects > 0 {
        eval_settings(&args).validate()?;
    }
    check_output(&args.out)?;
    // Everything is written into a staging folder beside --out and moved into place at the
    // end, so a failed or interrupted demo leaves no files behind (and an earlier demo intact).
    let staged = common::staging::StagedDir::beside(&args.out)
        .with_context(|| format!("creating a staging folder beside {}", args.out.display()))?;
    let final_out = args.out.clone();
    let mut args = args;
    args.out = staged.path().to_path_buf();
    let (total, eval_failure) = run_staged(&args, t0)?;
    staged
        .commit(true)
        .with_context(|| format!("moving the demo into {}", final_out.display()))?;
    println!(
        "demo finished in {total:.1} s; report: {}",
        final_out.join("index.html").display()
    );
    if let Some(e) = eval_failure {
        bail!("continuity evaluation failed: {e}");
    }
    Ok(())
}

/// The marker of a demo's report, so an earlier demo folder can be told from other folders.
const REPORT_TITLE: &str = "<title>forwardrobe demo</title>";

/// Refuses an output that is not absent, an empty folder, or an earlier demo (replaced whole).
fn check_output(out: &Path) -> Result<()> {
    if !out.exists() {
        return Ok(());
    }
    if !out.is_dir() {
        bail!("--out {}: exists and is not a folder", out.display());
    }
    let empty = std::fs::read_dir(out)
        .with_context(|| format!("reading {}", out.display()))?
        .next()
        .is_none();
    let earlier = std::fs::read_to_string(out.join("index.html"))
        .is_ok_and(|html| html.contains(REPORT_TITLE));
    if !empty && !earlier {
        bail!(
            "--out {}: the folder is not empty and holds no earlier demo; give a new folder",
            out.display()
        );
    }
    Ok(())
}

/// Runs every step into `args.out` (the staging folder); returns the total time and the
/// continuity evaluation's failure, if it failed (the report is complete either way).
fn run_staged(args: &DemoArgs, t0: Instant) -> Result<(f64, Option<String>)> {
    let a = args;
    let models = Models::load()?;
    let mut steps = Vec::new();
    std::thread::scope(|scope| -> Result<(f64, Option<String>)> {
        // The evaluation is mostly single-threaded and independent: it runs beside everything
        // else, and a thread waits for it so its own duration is known.
        let eval = (a.eval_subjects > 0).then(|| {
            scope.spawn(|| {
                let t = Instant::now();
                (run_eval(a), t.elapsed().as_secs_f64())
            })
        });
        let body_note = timed(
            &mut steps,
            "body layer renders (regions under walk, kick, wave)",
            || body_renders(&models, a),
        )?;

        // The input photos: the user's (copied next to the report) or the built-in skirt
        // subject, and always the built-in trousers subject (the garment source for the try-on).
        let first = if a.input.is_some() { "user" } else { "skirt" };
        let first_photo = match &a.input {
            Some(p) => {
                let ext = p
                    .extension()
                    .and_then(|e| e.to_str())
                    .unwrap_or("png")
                    .to_lowercase();
                format!("input_user.{ext}")
            }
            None => "input_skirt.png".into(),
        };
        let photo_step = if a.input.is_some() {
            "built-in photo: synthetic subject in trousers (cloth simulated)"
        } else {
            "built-in photos: synthetic subjects in a skirt and in trousers (cloth simulated)"
        };
        timed(&mut steps, photo_step, || {
            std::thread::scope(|s| {
                let skirt = s.spawn(|| -> Result<()> {
                    match &a.input {
                        Some(p) => {
                            std::fs::copy(p, a.out.join(&first_photo))
                                .with_context(|| format!("copying {}", p.display()))?;
                            Ok(())
                        }
                        None => builtin_photo(
                            a.seed,
                            synth::GarmentKind::Skirt,
                            a.size,
                            &a.out.join(&first_photo),
                        ),
                    }
                });
                let trousers = builtin_photo(
                    a.seed + 1,
                    synth::GarmentKind::Trousers,
                    a.size,
                    &a.out.join("input_trousers.png"),
                );
                skirt
                    .join()
                    .map_err(|_| anyhow::anyhow!("the photo thread panicked"))??;
                trousers
            })
        })?;
        let first_src = a.input.clone().unwrap_or(a.out.join(&first_photo));
        timed(&mut steps, &format!("reconstruct {first}"), || {
            reconstruct(&models, a, &first_src, first)
        })?;
        timed(&mut steps, "reconstruct trousers", || {
            reconstruct(&models, a, &a.out.join("input_trousers.png"), "trousers")
        })?;

        let mut animations = Vec::new();
        let mut shoot =
            |steps: &mut Vec<Step>, avatar: &str, motion: &str, variant, caption: &str| {
                animate_shot(
                    &models,
                    a,
                    steps,
                    &mut animations,
                    Shot {
                        avatar,
                        motion,
                        variant,
                        caption: caption.into(),
                    },
                )
            };
        let first_caption = if a.input.is_some() {
            "The user's photo as an avatar, kicking (front camera at --size; the photo's own camera for the built-in people)."
        } else {
            "The skirt person, kicking: the skirt follows both legs without splitting."
        };
        shoot(&mut steps, first, "kick", None, first_caption)?;
        shoot(
            &mut steps,
            first,
            "kick",
            Some("baseline"),
            "The same avatar as the monolithic baseline (LHM's behaviour: one layer, nearest-vertex skinning, no seam closing), kicking: the skirt parts into two trouser legs.",
        )?;
        shoot(
            &mut steps,
            "trousers",
            "walk",
            None,
            "The trousers person, walking: each trouser leg follows its leg.",
        )?;
        let red = format!("{first}_red");
        timed(&mut steps, &format!("recolour the {first} garment"), || {
            let how =
                avatar::recolor::Recolor::Target(avatar::recolor::parse_hex_colour("#8a1c3d")?);
            pipeline::edit::recolor_file(
                &models,
                &a.out.join(format!("{first}.fwr")),
                how,
                None,
                &a.out.join(format!("{red}.fwr")),
            )?;
            Ok(())
        })?;
        shoot(
            &mut steps,
            &red,
            "twirl",
            None,
            "The garment recoloured to #8a1c3d (shading and pattern kept), twirling, driven by the Garment Dynamic Module (the shipped checkpoint).",
        )?;
        shoot(
            &mut steps,
            &red,
            "twirl",
            Some("no_dynamics"),
            "The same twirl with the dynamic module switched off (--no-dynamics): the garment follows the body by LBS alone.",
        )?;
        let mut swapped = Vec::new();
        if a.input.is_none() {
            tryon_step(
                &models,
                a,
                &mut steps,
                "trousers",
                "skirt",
                "trousers_person_in_skirt",
            )?;
            shoot(
                &mut steps,
                "trousers_person_in_skirt",
                "kick",
                None,
                "The trousers person wearing the skirt person's skirt (garment swap), kicking.",
            )?;
            swapped.push("trousers_person_in_skirt".to_string());
        }
        let swapped_first = format!("{first}_person_in_trousers");
        tryon_step(&models, a, &mut steps, first, "trousers", &swapped_first)?;
        shoot(
            &mut steps,
            &swapped_first,
            "walk",
            None,
            &format!(
                "The {} wearing the trousers person's trousers (garment swap), walking.",
                if a.input.is_some() {
                    "user"
                } else {
                    "skirt person"
                }
            ),
        )?;
        swapped.push(swapped_first);

        // The evaluation's result (waiting for it, if it is still running).
        let eval_result = match eval {
            None => None,
            Some(handle) => {
                let t = Instant::now();
                let (res, secs) = handle
                    .join()
                    .map_err(|_| anyhow::anyhow!("the continuity evaluation panicked"))?;
                let waited = t.elapsed().as_secs_f64();
                eprintln!("demo: continuity evaluation: {secs:.1} s (waited {waited:.1} s for it)");
                steps.push(Step {
                    name: format!(
                        "continuity evaluation (a thread beside the steps above; \
                         waited {waited:.1} s for it at the end)"
                    ),
                    secs,
                });
                Some(res.map_err(|e| format!("{e:#}")))
            }
        };

        let mut people = vec![person(
            &models,
            a,
            first,
            &first_photo,
            if a.input.is_some() {
                "The user's photo."
            } else {
                "Built-in photo: synthetic subject in a skirt."
            },
        )?];
        people.push(person(
            &models,
            a,
            "trousers",
            "input_trousers.png",
            "Built-in photo: synthetic subject in trousers.",
        )?);
        for s in &swapped {
            people.push(person(&models, a, s, "", "Garment swap (try-on) result.")?);
        }
        let total = t0.elapsed().as_secs_f64();
        let rep = Report {
            input: a.input.as_ref().map(|p| p.display().to_string()),
            people,
            animations,
            body_note,
            eval: eval_result.clone(),
            eval_settings: format!(
                "{} subject(s), kick, {} frames, {} px, {} Gaussians",
                a.eval_subjects, a.eval_frames, a.eval_size, a.eval_gaussians
            ),
            steps,
            total,
        };
        let index = a.out.join("index.html");
        render::write_atomic(&index, report::html(&rep).as_bytes())
            .with_context(|| format!("writing {}", index.display()))?;
        Ok((total, eval_result.and_then(|r| r.err())))
    })
}
