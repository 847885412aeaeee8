//! Diagnostics: where the over-strained edges of a tights-based garment are.
use synth::canonical::SubjectBody;
use synth::garment::build_garment;
use synth::sim::{recorded_poses, simulate, SimConfig};
use synth::{GarmentKind, SubjectSpec};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = GarmentKind::from_name(args.get(1).map(String::as_str).unwrap_or("shorts")).unwrap();
    let motion = args.get(2).map(String::as_str).unwrap_or("squat");
    let seed: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(15);
    let frames: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(45);
    let spec = SubjectSpec::random(seed, Some(kind), Some(motion), 1);
    let body = SubjectBody::new(spec.macro_sliders()).unwrap();
    let g = build_garment(&body, kind, &spec.garment_params).unwrap();
    let mut cloth = synth::cloth::Cloth::new(&g.vertices, &g.faces, &g.pinned, spec.cloth_params());
    let mut hist = [0usize; 8];
    for &r in &cloth.edge_rest {
        hist[((r * 1000.0 / 4.0) as usize).min(7)] += 1;
    }
    println!(
        "V {} F {} E {}; rest-length histogram (4 mm bins): {hist:?}",
        g.vertices.len(),
        g.faces.len(),
        cloth.edges.len()
    );
    if frames == 0 {
        return;
    }
    let m = synth::subject::synth_motion(motion, 30.0).unwrap();
    let poses = recorded_poses(&m, frames, 10);
    let mut params = spec.cloth_params();
    if let Some(f) = std::env::var("FRICTION").ok().and_then(|s| s.parse().ok()) {
        params.friction = f;
    }
    if let Some(f) = std::env::var("ITER").ok().and_then(|s| s.parse().ok()) {
        params.iterations = f;
    }
    if let Some(f) = std::env::var("TETHER").ok().and_then(|s| s.parse().ok()) {
        params.attach_tether = Some(f);
    }
    let out = simulate(&body, &g, params, &poses, &SimConfig::default(), |_| {}).unwrap();
    let ne = cloth.edges.len();
    let mut bad = vec![0usize; ne];
    let mut total = 0usize;
    let mut over = 0usize;
    let mut bylen = [[0usize; 2]; 8];
    let mut per_frame = Vec::new();
    for f in &out.garment {
        per_frame.push(total);
        cloth.x.clone_from(f);
        for (i, s) in cloth.strains().iter().enumerate() {
            let b = ((cloth.edge_rest[i] * 1000.0 / 4.0) as usize).min(7);
            bylen[b][0] += 1;
            if s.abs() > 0.1 {
                if *s > 0.0 {
                    over += 1
                }
                bad[i] += 1;
                total += 1;
                bylen[b][1] += 1;
            }
        }
    }
    println!(
        "bad fraction {:.3} %",
        100.0 * total as f64 / (ne * out.garment.len()) as f64
    );
    println!("over {over} of {total}");
    per_frame.push(total);
    println!(
        "per frame: {:?}",
        per_frame
            .windows(2)
            .map(|w| w[1] - w[0])
            .collect::<Vec<_>>()
    );
    let (mut sk_bad, mut sk_n) = (0usize, 0usize);
    let mut sk_short = 0usize;
    for p in &poses {
        let kin = synth::sim::pose_body(&body, p).unwrap().kin;
        cloth.x = synth::sim::skin_garment(&body, &g, &kin).unwrap();
        for (i, s) in cloth.strains().iter().enumerate() {
            sk_n += 1;
            if s.abs() > 0.1 {
                sk_bad += 1;
                if cloth.edge_rest[i] < 0.008 {
                    sk_short += 1
                }
            }
        }
    }
    println!(
        "skinned garment: bad {:.3} % ({sk_short} of {sk_bad} on edges < 8 mm)",
        100.0 * sk_bad as f64 / sk_n as f64
    );
    println!("by rest length (4 mm bins) [edge-frames, bad]: {bylen:?}");
    let mut idx: Vec<usize> = (0..ne).filter(|&i| bad[i] > 0).collect();
    idx.sort_by_key(|&i| std::cmp::Reverse(bad[i]));
    for &i in idx.iter().take(25) {
        let e = cloth.edges[i];
        let p = g.vertices[e[0] as usize];
        println!(
            "edge {e:?} rest {:.4} bad {} at ({:.3},{:.3},{:.3})",
            cloth.edge_rest[i], bad[i], p[0], p[1], p[2]
        );
    }
}
