//! Diagnostics: strain distribution and hem radius of a skirt over a motion.
use synth::canonical::SubjectBody;
use synth::garment::build_garment;
use synth::sim::{pose_body, recorded_poses, simulate, SimConfig};
use synth::{GarmentKind, SubjectSpec};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let motion = args.get(1).map(String::as_str).unwrap_or("twirl");
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(31);
    let spec = SubjectSpec::random(seed, Some(GarmentKind::Skirt), Some(motion), 1);
    println!("{:?}", spec.garment_params);
    let body = SubjectBody::new(spec.macro_sliders()).unwrap();
    let g = build_garment(&body, GarmentKind::Skirt, &spec.garment_params).unwrap();
    let m = synth::subject::synth_motion(motion, 30.0).unwrap();
    let poses = recorded_poses(&m, 90, 10);
    let out = simulate(
        &body,
        &g,
        spec.cloth_params(),
        &poses,
        &SimConfig::default(),
        |_| {},
    )
    .unwrap();
    let mut cloth = synth::cloth::Cloth::new(&g.vertices, &g.faces, &g.pinned, spec.cloth_params());
    let n = synth::garment::tube::COLUMNS;
    for k in (0..90).step_by(10) {
        cloth.x.clone_from(&out.garment[k]);
        let s = cloth.strains();
        let pos = s.iter().filter(|&&x| x > 0.1).count() as f32 / s.len() as f32;
        let neg = s.iter().filter(|&&x| x < -0.1).count() as f32 / s.len() as f32;
        let root = pose_body(&body, &poses[k]).unwrap().kin.joints[0];
        let x = &out.garment[k];
        let r: f32 = x[x.len() - n..]
            .iter()
            .map(|p| ((p[0] - root[0]).powi(2) + (p[2] - root[2]).powi(2)).sqrt())
            .sum::<f32>()
            / n as f32;
        println!(
            "frame {k}: strain>10% {:.3} <-10% {:.3} hem r {r:.3} energy {:.4}",
            pos,
            neg,
            out.energy[out.preroll + k]
        );
    }
    for k in (0..out.preroll).step_by(6) {
        println!(
            "preroll {k}: energy {:.4} ke {:.5}",
            out.energy[k], out.kinetic[k]
        );
    }
}
