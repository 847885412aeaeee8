//! Temporary diagnostics of edge strain (not part of the suite).

use synth::canonical::SubjectBody;
use synth::garment::build_garment;
use synth::sim::{pose_body, recorded_poses, simulate, skin_garment, SimConfig};
use synth::{GarmentKind, SubjectSpec};

fn strains(x: &[[f32; 3]], edges: &[[u32; 2]], rest: &[f32]) -> Vec<f32> {
    edges
        .iter()
        .zip(rest)
        .map(|(e, &r)| {
            let a = x[e[0] as usize];
            let b = x[e[1] as usize];
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            d / r - 1.0
        })
        .collect()
}

fn diag(seed: u64, kind: GarmentKind, motion: &str, frames: usize) {
    let spec = SubjectSpec::random(seed, Some(kind), Some(motion), 1);
    let body = SubjectBody::new(spec.macro_sliders()).unwrap();
    let g = build_garment(&body, kind, &spec.garment_params).unwrap();
    let m = synth::subject::synth_motion(motion, 30.0).unwrap();
    let poses = recorded_poses(&m, frames, 10);
    let t0 = std::time::Instant::now();
    let out = simulate(
        &body,
        &g,
        spec.cloth_params(),
        &poses,
        &SimConfig::default(),
        |_| {},
    )
    .unwrap();
    eprintln!(
        "{kind:?}/{motion}: sim {:.2} s, {} verts, ease {:.4}, material {}",
        t0.elapsed().as_secs_f32(),
        g.vertices.len(),
        spec.garment_params.ease,
        spec.material
    );
    let cloth = synth::cloth::Cloth::new(&g.vertices, &g.faces, &g.pinned, spec.cloth_params());
    let edges = cloth.edges.clone();
    let rest = cloth.edge_rest.clone();
    let pelvis = body.da.joints[0];
    let knee = body.da.joints[4][1];
    // bins
    let mut by_frame = vec![(0usize, 0usize); frames];
    let mut region = std::collections::BTreeMap::<String, (usize, usize, usize)>::new();
    let mut skin_over = 0usize;
    let mut skin_over_total = 0usize;
    let mut total = 0usize;
    let mut per_edge = vec![0usize; edges.len()];
    let mut skin_all_over = 0usize;
    let mut contact_over = 0usize;
    for k in 0..frames {
        let posed = pose_body(&body, &poses[k]).unwrap();
        let sk = skin_garment(&body, &g, &posed.kin).unwrap();
        let ss = strains(&sk, &edges, &rest);
        let cs = strains(&out.garment[k], &edges, &rest);
        let coll = synth::collide::BodyCollider::new(
            posed.vertices.clone(),
            posed.vertices.clone(),
            &body.model.faces,
            &body.surface,
        );
        for (i, e) in edges.iter().enumerate() {
            total += 1;
            if ss[i] > 0.1 {
                skin_all_over += 1;
            }
            let (a, b) = (e[0] as usize, e[1] as usize);
            let mid = [
                (g.vertices[a][0] + g.vertices[b][0]) / 2.0,
                (g.vertices[a][1] + g.vertices[b][1]) / 2.0,
                (g.vertices[a][2] + g.vertices[b][2]) / 2.0,
            ];
            let dy = (g.vertices[a][1] - g.vertices[b][1]).abs() / rest[i];
            let yrel = mid[1] - pelvis[1];
            let ybin = if yrel > 0.0 {
                "above-pelvis"
            } else if yrel > -0.12 {
                "hip(0..-12cm)"
            } else if mid[1] > knee + 0.1 {
                "thigh"
            } else if mid[1] > knee - 0.1 {
                "knee"
            } else {
                "shin"
            };
            let side = if (mid[0] - pelvis[0]).abs() < 0.04 {
                "centre"
            } else {
                "leg"
            };
            let fb = if mid[2] - pelvis[2] > 0.0 {
                "front"
            } else {
                "back"
            };
            let dir = if dy > 0.7 {
                "vert"
            } else if dy < 0.3 {
                "horiz"
            } else {
                "diag"
            };
            let key = format!("{ybin:14} {side:6} {fb:5} {dir:5}");
            let ent = region.entry(key).or_default();
            ent.2 += 1;
            if cs[i] > 0.1 {
                by_frame[k].0 += 1;
                ent.0 += 1;
                per_edge[i] += 1;
                if ss[i] > 0.1 {
                    skin_over += 1;
                }
                skin_over_total += 1;
                let c = coll
                    .clearance(out.garment[k][a])
                    .min(coll.clearance(out.garment[k][b]));
                if c < 0.012 {
                    contact_over += 1;
                }
            }
            if cs[i] < -0.1 {
                by_frame[k].1 += 1;
                ent.1 += 1;
            }
        }
    }
    eprintln!("  total edge-frames {total}; over {} ({:.3} %), of which skinned also over {skin_over}, near body {contact_over}; skinned over overall {:.3} %", skin_over_total, 100.0 * skin_over_total as f64 / total as f64, 100.0 * skin_all_over as f64 / total as f64);
    let fr: Vec<String> = by_frame
        .iter()
        .enumerate()
        .map(|(k, (o, u))| format!("{k}:{o}/{u}"))
        .collect();
    eprintln!("  per frame over/under: {}", fr.join(" "));
    eprintln!("  region                        over  under  edges*frames  over%");
    for (k, (o, u, t)) in &region {
        if *o + *u > 0 {
            eprintln!(
                "  {k}  {o:6} {u:6} {t:8} {:6.2}",
                100.0 * *o as f64 / *t as f64
            );
        }
    }
    let mut worst: Vec<usize> = (0..edges.len()).filter(|&i| per_edge[i] > 0).collect();
    worst.sort_by_key(|&i| std::cmp::Reverse(per_edge[i]));
    eprintln!("  distinct over edges {} of {}", worst.len(), edges.len());
    for &i in worst.iter().take(15) {
        let e = edges[i];
        let (a, b) = (g.vertices[e[0] as usize], g.vertices[e[1] as usize]);
        eprintln!("   edge {:?} frames {} rest {:.4} a ({:.3},{:.3},{:.3}) b ({:.3},{:.3},{:.3}) pinned {} {}", e, per_edge[i], rest[i], a[0] - pelvis[0], a[1] - pelvis[1], a[2] - pelvis[2], b[0] - pelvis[0], b[1] - pelvis[1], b[2] - pelvis[2], g.pinned[e[0] as usize], g.pinned[e[1] as usize]);
    }
    let mut rl: Vec<f32> = rest.clone();
    rl.sort_by(|a, b| a.total_cmp(b));
    eprintln!(
        "  rest length p1 {:.4} p10 {:.4} p50 {:.4} p90 {:.4}",
        rl[rl.len() / 100],
        rl[rl.len() / 10],
        rl[rl.len() / 2],
        rl[rl.len() * 9 / 10]
    );
}

#[test]
fn diag_trousers_walk() {
    diag(12, GarmentKind::Trousers, "walk", 45);
}

#[test]
fn diag_shorts_squat() {
    diag(15, GarmentKind::Shorts, "squat", 45);
}
