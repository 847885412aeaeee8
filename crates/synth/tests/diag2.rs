//! Temporary parameter sweeps (not part of the suite).

use synth::canonical::SubjectBody;
use synth::check::MeshDistance;
use synth::garment::build_garment;
use synth::sim::{pose_body, recorded_poses, simulate, SimConfig};
use synth::{GarmentKind, SubjectSpec};

fn env(k: &str) -> Option<f32> {
    std::env::var(k).ok().and_then(|s| s.parse().ok())
}

fn case(seed: u64, kind: GarmentKind, motion: &str, frames: usize) {
    let mut spec = SubjectSpec::random(seed, Some(kind), Some(motion), 1);
    if let Some(e) = env("EASE") {
        spec.garment_params.ease = e;
    }
    let body = SubjectBody::new(spec.macro_sliders()).unwrap();
    let g = build_garment(&body, kind, &spec.garment_params).unwrap();
    let m = synth::subject::synth_motion(motion, 30.0).unwrap();
    let poses = recorded_poses(&m, frames, 10);
    let p = params(&spec);
    let mut cfg = SimConfig::default();
    if let Some(f) = env("SUBSTEPS") {
        cfg.substeps = f as usize;
    }
    let t0 = std::time::Instant::now();
    let out = simulate(&body, &g, p, &poses, &cfg, |_| {}).unwrap();
    let t = t0.elapsed().as_secs_f32();
    report(kind, motion, &body, &g, p, &poses, &out, t);
}

fn params(spec: &SubjectSpec) -> synth::cloth::ClothParams {
    let mut p = spec.cloth_params();
    if let Some(f) = env("FRICTION") {
        p.friction = f;
    }
    if let Some(f) = env("ITERS") {
        p.iterations = f as usize;
    }
    if let Some(f) = env("SKIN_TETHER") {
        p.skin_tether = if f > 0.0 { Some(f) } else { None };
    }
    if let Some(f) = env("ATTACH_TETHER") {
        p.attach_tether = if f > 0.0 { Some(f) } else { None };
    }
    if let Some(f) = env("THICK") {
        p.thickness = f;
    }
    p
}

#[allow(clippy::too_many_arguments)]
fn report(
    kind: GarmentKind,
    motion: &str,
    body: &SubjectBody,
    g: &synth::GarmentMesh,
    p: synth::cloth::ClothParams,
    poses: &[body::Pose],
    out: &synth::sim::SimOutput,
    t: f32,
) {
    let cloth = synth::cloth::Cloth::new(&g.vertices, &g.faces, &g.pinned, p);
    let mut c2 = cloth.clone();
    let (mut over, mut under, mut n) = (0usize, 0usize, 0usize);
    for f in &out.garment {
        c2.x.clone_from(f);
        for s in c2.strains() {
            n += 1;
            if s > 0.1 {
                over += 1;
            }
            if s < -0.1 {
                under += 1;
            }
        }
    }
    let (mut inside, mut total) = (0usize, 0usize);
    for k in (0..poses.len()).step_by(3) {
        let posed = pose_body(&body, &poses[k]).unwrap();
        let mesh = MeshDistance::new(&posed.vertices, &body.model.faces, 0.1);
        for (i, &q) in out.garment[k].iter().enumerate() {
            if g.pinned[i] {
                continue;
            }
            total += 1;
            if mesh.signed_distance(q).is_some_and(|d| d < -0.005) {
                inside += 1;
            }
        }
    }
    eprintln!(
        "{:>9}/{:6} ok {:7.3} % (over {:.3} under {:.3}) pen {:.3} % sim {t:.2} s V {}",
        format!("{kind:?}"),
        motion,
        100.0 * (n - over - under) as f64 / n as f64,
        100.0 * over as f64 / n as f64,
        100.0 * under as f64 / n as f64,
        100.0 * inside as f64 / total as f64,
        g.vertices.len()
    );
}

#[test]
fn sweep() {
    let which = std::env::var("CASES").unwrap_or_else(|_| "TS".into());
    for (c, seed, kind, motion) in [
        ('T', 12, GarmentKind::Trousers, "walk"),
        ('K', 11, GarmentKind::Skirt, "kick"),
        ('D', 13, GarmentKind::Dress, "twirl"),
        ('O', 14, GarmentKind::Top, "wave"),
        ('S', 15, GarmentKind::Shorts, "squat"),
        ('t', 3, GarmentKind::Trousers, "kick"),
        ('u', 4, GarmentKind::Trousers, "squat"),
        ('s', 5, GarmentKind::Shorts, "walk"),
        ('k', 6, GarmentKind::Shorts, "kick"),
    ] {
        if which.contains(c) {
            case(seed, kind, motion, 45);
        }
    }
}

fn dump(seed: u64, kind: GarmentKind, motion: &str, frames: usize, path: &str) {
    let mut spec = SubjectSpec::random(seed, Some(kind), Some(motion), 1);
    if let Some(e) = env("EASE") {
        spec.garment_params.ease = e;
    }
    let body = SubjectBody::new(spec.macro_sliders()).unwrap();
    let g = build_garment(&body, kind, &spec.garment_params).unwrap();
    let m = synth::subject::synth_motion(motion, 30.0).unwrap();
    let poses = recorded_poses(&m, frames, 10);
    let p = params(&spec);
    let out = simulate(&body, &g, p, &poses, &SimConfig::default(), |_| {}).unwrap();
    let cloth = synth::cloth::Cloth::new(&g.vertices, &g.faces, &g.pinned, p);
    let mut skinned = Vec::new();
    let mut bodyv = Vec::new();
    for (k, pose) in poses.iter().enumerate() {
        let posed = pose_body(&body, pose).unwrap();
        skinned.push(synth::sim::skin_garment(&body, &g, &posed.kin).unwrap());
        if k == frames - 1 || k == frames / 2 {
            bodyv.push(posed.vertices.clone());
        }
    }
    let j = serde_json::json!({
        "rest": g.vertices, "faces": g.faces, "pinned": g.pinned, "edges": cloth.edges,
        "cloth": out.garment, "skinned": skinned, "pelvis": body.da.joints[0],
        "body_last": bodyv, "body_faces": body.model.faces, "body_da": body.da.vertices, "body_vertex": g.body_vertex, "dominant": body.dominant,
    });
    std::fs::write(path, j.to_string()).unwrap();
}

#[test]
fn dumps() {
    if std::env::var("DUMP").is_err() {
        return;
    }
    dump(
        15,
        GarmentKind::Shorts,
        "squat",
        45,
        "/tmp/dump_shorts.json",
    );
    dump(
        12,
        GarmentKind::Trousers,
        "walk",
        45,
        "/tmp/dump_trousers.json",
    );
}
