//! Rebuilds the built-in body from the raw MakeHuman assets:
//!
//! ```text
//! cargo run --release -p body --example convert_makehuman -- \
//!     /work/shared/makehuman crates/body/assets/builtin_body.safetensors [--preview DIR]
//! ```
//!
//! Prints the SMPL-X <- MakeHuman mapping table and conversion numbers; with
//! `--preview DIR` also writes OBJs and front/side PNG renders of the T-pose,
//! a posed check (bent left knee, lifted right thigh, lowered left arm) and
//! the height-slider extremes.

use body::builtin::convert::convert_makehuman_with_report;
use body::builtin::file;
use body::builtin::repose::{skin_vertices, transforms};
use body::joints::{joint_index, JOINT_NAMES, NUM_JOINTS};
use body::{BodyModel, MacroSliders, ShapeParams};
use glam::{DMat3, DVec3};
use std::io::Write;
use std::path::{Path, PathBuf};

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        return Err(
            "usage: convert_makehuman MAKEHUMAN_DIR OUT.safetensors [--preview DIR]".into(),
        );
    }
    let preview = args
        .iter()
        .position(|a| a == "--preview")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from);
    let t0 = std::time::Instant::now();
    let (model, report) = convert_makehuman_with_report(Path::new(&args[0]))?;
    println!("SMPL-X joint <- MakeHuman bones   [position: mean of joint cubes]");
    print!("{}", report.mapping_table);
    println!(
        "vertices {} (body faces {}, parts {:?}), skin influences {}",
        model.num_vertices(),
        model.faces.len(),
        model
            .parts
            .iter()
            .map(|p| (p.name.as_str(), p.faces.len()))
            .collect::<Vec<_>>(),
        model.skin.weights.len()
    );
    let sv = &report.singular_values;
    println!(
        "targets {} -> components {} (sigma[0] {:.3e}, sigma[K-1] {:.3e}, sigma[K] {:.3e}); max per-target vertex error {:.3e} m",
        report.num_targets,
        report.num_components,
        sv[0],
        sv[report.num_components - 1],
        sv.get(report.num_components).copied().unwrap_or(0.0),
        report.max_target_error
    );
    println!(
        "max vertex error of the compressed shape over {} random slider settings: {:.3e} m",
        body::builtin::convert::NUM_ERROR_SLIDERS,
        report.max_slider_error
    );
    println!("neutral stature {:.4} m", report.neutral_height);
    for (j, a) in report.rotation_degrees.iter().enumerate() {
        if *a > 0.05 && JOINT_NAMES[j].starts_with("left_") {
            print!("{}={a:.1}deg ", JOINT_NAMES[j]);
        }
    }
    println!("\n(A -> T re-pose rotations, right side mirrored)");
    file::save(&model, Path::new(&args[1]))?;
    let size = std::fs::metadata(&args[1])?.len();
    println!(
        "wrote {} ({:.2} MB) in {:.1} s",
        args[1],
        size as f64 / 1e6,
        t0.elapsed().as_secs_f64()
    );
    let t1 = std::time::Instant::now();
    let loaded = file::load_file(Path::new(&args[1]))?;
    println!(
        "reload {:.1} ms, identical to the converted model: {}",
        t1.elapsed().as_secs_f64() * 1e3,
        loaded == model
    );
    if let Some(dir) = preview {
        write_previews(&model, &dir)?;
    }
    Ok(())
}

fn shaped(model: &BodyModel, s: MacroSliders) -> Result<Vec<DVec3>, Box<dyn std::error::Error>> {
    Ok(model
        .shaped_template(&ShapeParams::Macro(s))?
        .iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect())
}

/// A quick SMPL-style FK + LBS posing for the preview (local axis-angle per joint).
fn pose(model: &BodyModel, v: &[DVec3], aa: &[(usize, DVec3)]) -> Vec<DVec3> {
    let p32: Vec<[f32; 3]> = v.iter().map(|p| p.as_vec3().to_array()).collect();
    let j: Vec<DVec3> = model
        .regressor
        .regress(&p32)
        .iter()
        .map(|p| DVec3::from(p.map(|x| x as f64)))
        .collect();
    let mut world = vec![DMat3::IDENTITY; NUM_JOINTS];
    for k in 0..NUM_JOINTS {
        let local = aa
            .iter()
            .find(|(i, _)| *i == k)
            .map(|(_, r)| {
                if r.length() > 0.0 {
                    DMat3::from_axis_angle(r.normalize(), r.length())
                } else {
                    DMat3::IDENTITY
                }
            })
            .unwrap_or(DMat3::IDENTITY);
        let p = model.parents[k];
        world[k] = if p < 0 {
            local
        } else {
            world[p as usize] * local
        };
    }
    skin_vertices(v, &model.skin, &transforms(&j, &world))
}

fn write_previews(model: &BodyModel, dir: &Path) -> Result<(), Box<dyn std::error::Error>> {
    std::fs::create_dir_all(dir)?;
    let neutral = shaped(model, MacroSliders::default())?;
    let ji = |n: &str| joint_index(n).unwrap_or(0);
    let posed = pose(
        model,
        &neutral,
        &[
            (ji("left_knee"), DVec3::new(0.8, 0.0, 0.0)),
            (ji("right_hip"), DVec3::new(-0.6, 0.0, 0.0)),
            (ji("left_shoulder"), DVec3::new(0.0, 0.0, -0.6)),
            (ji("right_elbow"), DVec3::new(0.0, 0.8, 0.0)),
            (ji("left_index1"), DVec3::new(0.0, 0.0, -0.8)),
        ],
    );
    let short = shaped(
        model,
        MacroSliders {
            height: 0.0,
            ..Default::default()
        },
    )?;
    let tall = shaped(
        model,
        MacroSliders {
            height: 1.0,
            ..Default::default()
        },
    )?;
    let baby = shaped(
        model,
        MacroSliders {
            age: 0.0,
            ..Default::default()
        },
    )?;
    let male = shaped(
        model,
        MacroSliders {
            gender: 1.0,
            muscle: 0.8,
            weight: 0.7,
            ..Default::default()
        },
    )?;
    for (name, v) in [
        ("tpose", &neutral),
        ("posed", &posed),
        ("short", &short),
        ("tall", &tall),
        ("baby", &baby),
        ("male", &male),
    ] {
        write_obj(&dir.join(format!("{name}.obj")), v, &model.faces)?;
        for (view, axis) in [("front", 0usize), ("side", 2usize)] {
            let img = render(v, &model.faces, axis, 600);
            write_png(&dir.join(format!("{name}_{view}.png")), 600, 600, &img)?;
        }
    }
    let hand = render_zoom(&neutral, &model.faces, 600);
    write_png(&dir.join("tpose_lefthand_top.png"), 600, 600, &hand)?;
    println!("previews in {}", dir.display());
    Ok(())
}

fn write_obj(path: &Path, v: &[DVec3], faces: &[[u32; 3]]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    for p in v {
        writeln!(w, "v {:.5} {:.5} {:.5}", p.x, p.y, p.z)?;
    }
    for f in faces {
        writeln!(w, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
    }
    Ok(())
}

/// Orthographic z-buffered render, grey shading; `axis` 0 looks along -z (front), 2 along -x (side, left side).
fn render(v: &[DVec3], faces: &[[u32; 3]], axis: usize, size: usize) -> Vec<u8> {
    let proj = |p: DVec3| -> DVec3 {
        if axis == 0 {
            p
        } else {
            DVec3::new(-p.z, p.y, p.x)
        }
    };
    raster(v, faces, size, &proj, DVec3::new(0.0, 0.0, 0.0), 1.1)
}

fn render_zoom(v: &[DVec3], faces: &[[u32; 3]], size: usize) -> Vec<u8> {
    // Left hand seen from above: x right, -z down, camera looking along -y.
    let proj = |p: DVec3| DVec3::new(p.x, -p.z, p.y);
    raster(v, faces, size, &proj, DVec3::new(0.72, 0.0, 0.0), 0.15)
}

fn raster(
    v: &[DVec3],
    faces: &[[u32; 3]],
    size: usize,
    proj: &dyn Fn(DVec3) -> DVec3,
    centre: DVec3,
    half: f64,
) -> Vec<u8> {
    let mut depth = vec![f64::MIN; size * size];
    let mut img = vec![30u8; size * size * 3];
    let c2 = proj(centre);
    let to_px = |p: DVec3| {
        let q = proj(p) - c2;
        DVec3::new(
            (q.x / half + 1.0) * 0.5 * size as f64,
            (1.0 - q.y / half) * 0.5 * size as f64,
            q.z,
        )
    };
    let light = DVec3::new(0.3, 0.5, 1.0).normalize();
    for f in faces {
        let a = v[f[0] as usize];
        let b = v[f[1] as usize];
        let c = v[f[2] as usize];
        let n = (proj(b) - proj(a))
            .cross(proj(c) - proj(a))
            .normalize_or_zero();
        let shade = n.dot(light);
        let col = if shade > 0.0 {
            (60.0 + 190.0 * shade) as u8
        } else {
            (90.0 - 60.0 * shade.abs()) as u8
        };
        let (pa, pb, pc) = (to_px(a), to_px(b), to_px(c));
        let minx = pa.x.min(pb.x).min(pc.x).floor().max(0.0) as usize;
        let maxx = (pa.x.max(pb.x).max(pc.x).ceil() as isize).min(size as isize - 1);
        let miny = pa.y.min(pb.y).min(pc.y).floor().max(0.0) as usize;
        let maxy = (pa.y.max(pb.y).max(pc.y).ceil() as isize).min(size as isize - 1);
        let area = (pb.x - pa.x) * (pc.y - pa.y) - (pb.y - pa.y) * (pc.x - pa.x);
        if area.abs() < 1e-12 || maxx < 0 || maxy < 0 {
            continue;
        }
        for y in miny..=maxy as usize {
            for x in minx..=maxx as usize {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let w0 = ((pb.x - px) * (pc.y - py) - (pb.y - py) * (pc.x - px)) / area;
                let w1 = ((pc.x - px) * (pa.y - py) - (pc.y - py) * (pa.x - px)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * pa.z + w1 * pb.z + w2 * pc.z;
                let i = y * size + x;
                if z > depth[i] {
                    depth[i] = z;
                    // front faces (counter-clockwise toward the viewer) grey, back faces red
                    let back = area > 0.0;
                    img[i * 3] = col;
                    img[i * 3 + 1] = if back { col / 3 } else { col };
                    img[i * 3 + 2] = if back { col / 3 } else { col };
                }
            }
        }
    }
    img
}

fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Minimal RGB8 PNG writer (zlib via flate2).
fn write_png(path: &Path, w: usize, h: usize, rgb: &[u8]) -> std::io::Result<()> {
    let mut raw = Vec::with_capacity((w * 3 + 1) * h);
    for row in rgb.chunks_exact(w * 3) {
        raw.push(0);
        raw.extend_from_slice(row);
    }
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(&raw)?;
    let idat = z.finish()?;
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |ty: &[u8], data: &[u8]| {
        out.extend((data.len() as u32).to_be_bytes());
        let mut body = ty.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend(crc32(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend((w as u32).to_be_bytes());
    ihdr.extend((h as u32).to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]);
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &idat);
    chunk(b"IEND", &[]);
    std::fs::write(path, out)
}
