//! `forwardrobe demo`: the main job on the built-in default input (or `--input photo.jpg`).
//!
//! 1. The body layer: the built-in body sampled as 3D Gaussians coloured by skinning region,
//!    driven by procedural motions through LBS and rendered with the CPU rasterizer, plus
//!    posed OBJ meshes.
//! 2. Two built-in input photos: frame 0 of a synthetic subject in a skirt and of one in
//!    trousers (cloth simulated, rendered from the front camera); with `--input` the user's
//!    photo takes the skirt subject's place.
//! 3. Each photo reconstructed into a garment-aware avatar (`forwardrobe reconstruct`), each
//!    avatar animated, the garment recoloured, the garments swapped between the two people
//!    (`forwardrobe tryon`) and the swapped avatars animated, as GIFs with contact sheets.
//! 4. A small continuity evaluation (`forwardrobe eval continuity --json`, in a child process
//!    running alongside steps 1-3) and an `index.html` report linking all of it.

mod report;

use anyhow::{bail, Context, Result};
use body::surface::{sample_surface, surface_position, surface_weights, SurfacePoint};
use body::{BodyModel, Pose, ShapeParams, SkinWeights};
use glam::{Mat3, Quat, Vec3};
use render::{Camera, GaussianCloud, RenderOptions};
use report::{Animation, Person, Report, Step};
use std::path::{Path, PathBuf};
use std::time::Instant;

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

/// Reconstructs `photo` into `out/NAME.fwr` with debug pictures in `out/reconstruct_NAME/`.
fn reconstruct(a: &DemoArgs, photo: &Path, name: &str) -> Result<()> {
    crate::cmd_reconstruct::run(crate::cmd_reconstruct::ReconstructArgs {
        photo: photo.to_path_buf(),
        output: a.out.join(format!("{name}.fwr")),
        garment: None,
        debug_dir: Some(a.out.join(format!("reconstruct_{name}"))),
        gaussians: a.gaussians,
        seed: 0x5eed,
        label_weights: None,
        rule_labels: false,
        fov: 50.0,
        refine: 0,
        import_ply: None,
        import_pose: None,
        allow_multiple: false,
    })
    .with_context(|| format!("reconstructing {}", photo.display()))
}

/// What one person's avatar holds, for the report.
fn person(a: &DemoArgs, name: &str, photo: &str, caption: &str) -> Result<Person> {
    let model = body::builtin::builtin()?;
    let av = avatar::asset::Avatar::load(&a.out.join(format!("{name}.fwr")), model)?;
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

/// The continuity evaluation as a child process (this binary), its JSON to `continuity.json`
/// and its progress to `continuity_log.txt`.
fn spawn_eval(a: &DemoArgs) -> Result<Option<std::process::Child>> {
    if a.eval_subjects == 0 {
        return Ok(None);
    }
    let exe = std::env::current_exe().context("locating the forwardrobe binary")?;
    let file = |n: &str| {
        std::fs::File::create(a.out.join(n))
            .with_context(|| format!("creating {}", a.out.join(n).display()))
    };
    let child = std::process::Command::new(exe)
        .args(["eval", "continuity", "--json", "--motions", "kick"])
        .args(["--subjects", &a.eval_subjects.to_string()])
        .args(["--frames", &a.eval_frames.to_string()])
        .args(["--size", &a.eval_size.to_string()])
        .args(["--gaussians", &a.eval_gaussians.to_string()])
        .stdout(file("continuity.json")?)
        .stderr(file("continuity_log.txt")?)
        .spawn()
        .context("starting `forwardrobe eval continuity`")?;
    Ok(Some(child))
}

/// Renders the body layer coloured by skinning region under a few motion frames.
fn body_renders(a: &DemoArgs) -> Result<String> {
    let model = body::builtin::builtin().context("loading the built-in body")?;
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
    save_png(&rest.rgb, &a.out.join("body_rest_regions.png"))?;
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
            save_png(&img.rgb, &a.out.join(format!("{name}_{k:03}.png")))?;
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

/// Runs the demo.
pub fn run(args: DemoArgs) -> Result<()> {
    let t0 = Instant::now();
    if args.gaussians == 0 || args.frames == 0 || args.size < 32 {
        bail!("need --gaussians >= 1, --frames >= 1 and --size >= 32");
    }
    if let Some(p) = &args.input {
        if !p.is_file() {
            bail!("--input {}: no such file", p.display());
        }
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let a = &args;
    let mut steps = Vec::new();
    // The evaluation is mostly single-threaded and independent: it runs beside everything else.
    let eval_start = Instant::now();
    // A thread waits for it, so its own duration is known however long the other steps take.
    let eval = spawn_eval(a)?.map(|mut child| {
        std::thread::spawn(move || (child.wait(), eval_start.elapsed().as_secs_f64()))
    });
    let body_note = timed(
        &mut steps,
        "body layer renders (regions under walk, kick, wave)",
        || body_renders(a),
    )?;

    // The input photos: the user's (copied next to the report) or the built-in skirt subject,
    // and always the built-in trousers subject (the garment source for the try-on).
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
        reconstruct(a, &first_src, first)
    })?;
    timed(&mut steps, "reconstruct trousers", || {
        reconstruct(a, &a.out.join("input_trousers.png"), "trousers")
    })?;

    let out = |name: &str| a.out.join(name).to_string_lossy().to_string();
    let frames = a.frames.to_string();
    let size = a.size.to_string();
    let mut animations = Vec::new();
    let mut animate = |steps: &mut Vec<Step>,
                       avatar: &str,
                       motion: &str,
                       variant: Option<&str>,
                       caption: &str| {
        let name = match variant {
            Some(v) => format!("{avatar}_{motion}_{v}"),
            None => format!("{avatar}_{motion}"),
        };
        // A user's photo can be any size: its avatars are filmed by the front camera at --size.
        let camera = if avatar.starts_with("user") {
            "front"
        } else {
            "input"
        };
        let label = match variant {
            Some(v) => format!("animate {avatar} ({motion}, {v})"),
            None => format!("animate {avatar} ({motion})"),
        };
        timed(steps, &label, || {
            let avatar_path = out(&format!("{avatar}.fwr"));
            let gif = out(&format!("{name}.gif"));
            let sheet = out(&format!("{name}_sheet.png"));
            let mut words = vec![
                "animate",
                "--camera",
                camera,
                &avatar_path,
                "--motion",
                motion,
                "--frames",
                &frames,
                "--size",
                &size,
                "-o",
                &gif,
                "--sheet",
                &sheet,
            ];
            if let Some(v) = variant {
                words.push(match v {
                    "baseline" => "--baseline",
                    "no_dynamics" => "--no-dynamics",
                    other => other,
                });
            }
            crate::run_words(&words)
        })?;
        animations.push(Animation {
            gif: format!("{name}.gif"),
            sheet: format!("{name}_sheet.png"),
            caption: caption.into(),
        });
        anyhow::Ok(())
    };
    let first_caption = if a.input.is_some() {
        "The user's photo as an avatar, kicking (front camera at --size; the photo's own camera for the built-in people)."
    } else {
        "The skirt person, kicking: the skirt follows both legs without splitting."
    };
    animate(&mut steps, first, "kick", None, first_caption)?;
    animate(
        &mut steps,
        first,
        "kick",
        Some("baseline"),
        "The same avatar as the monolithic baseline (LHM's behaviour: one layer, nearest-vertex skinning, no seam closing), kicking: the skirt parts into two trouser legs.",
    )?;
    animate(
        &mut steps,
        "trousers",
        "walk",
        None,
        "The trousers person, walking: each trouser leg follows its leg.",
    )?;
    let red = format!("{first}_red");
    timed(&mut steps, &format!("recolour the {first} garment"), || {
        crate::run_words(&[
            "recolor",
            &out(&format!("{first}.fwr")),
            "--color",
            "#8a1c3d",
            "-o",
            &out(&format!("{red}.fwr")),
        ])
    })?;
    animate(
        &mut steps,
        &red,
        "twirl",
        None,
        "The garment recoloured to #8a1c3d (shading and pattern kept), twirling, driven by the Garment Dynamic Module (the shipped checkpoint).",
    )?;
    animate(
        &mut steps,
        &red,
        "twirl",
        Some("no_dynamics"),
        "The same twirl with the dynamic module switched off (--no-dynamics): the garment follows the body by LBS alone.",
    )?;
    let tryon = |steps: &mut Vec<Step>, target: &str, source: &str, name: &str| {
        timed(
            steps,
            &format!("try-on: the {source} person's garment onto the {target} person"),
            || {
                crate::run_words(&[
                    "tryon",
                    &out(&format!("{target}.fwr")),
                    "--garment",
                    &out(&format!("{source}.fwr")),
                    "-o",
                    &out(&format!("{name}.fwr")),
                ])
            },
        )
    };
    let mut swapped = Vec::new();
    if a.input.is_none() {
        tryon(&mut steps, "trousers", "skirt", "trousers_person_in_skirt")?;
        animate(
            &mut steps,
            "trousers_person_in_skirt",
            "kick",
            None,
            "The trousers person wearing the skirt person's skirt (garment swap), kicking.",
        )?;
        swapped.push("trousers_person_in_skirt".to_string());
    }
    tryon(
        &mut steps,
        first,
        "trousers",
        &format!("{first}_person_in_trousers"),
    )?;
    animate(
        &mut steps,
        &format!("{first}_person_in_trousers"),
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
    swapped.push(format!("{first}_person_in_trousers"));

    // The evaluation's result (waiting for it, if it is still running).
    let eval_result = match eval {
        None => None,
        Some(waiter) => {
            let t = Instant::now();
            let (status, secs) = waiter
                .join()
                .map_err(|_| anyhow::anyhow!("the evaluation's waiting thread panicked"))?;
            let status = status.context("waiting for the continuity evaluation")?;
            let waited = t.elapsed().as_secs_f64();
            eprintln!("demo: continuity evaluation: {secs:.1} s (waited {waited:.1} s for it)");
            steps.push(Step {
                name: format!(
                    "continuity evaluation (child process beside the steps above; \
                     waited {waited:.1} s for it at the end)"
                ),
                secs,
            });
            Some(if status.success() {
                let text = std::fs::read_to_string(a.out.join("continuity.json"))?;
                serde_json::from_str::<serde_json::Value>(&text)
                    .context("parsing continuity.json")
                    .map_err(|e| format!("{e:#}"))
            } else {
                Err(format!(
                    "the evaluation exited with {status}; see continuity_log.txt"
                ))
            })
        }
    };

    let mut people = vec![person(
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
        a,
        "trousers",
        "input_trousers.png",
        "Built-in photo: synthetic subject in trousers.",
    )?);
    for s in &swapped {
        people.push(person(a, s, "", "Garment swap (try-on) result.")?);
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
    println!("demo finished in {total:.1} s; report: {}", index.display());
    if let Some(Err(e)) = eval_result {
        bail!("continuity evaluation failed: {e}");
    }
    Ok(())
}
