//! Physical sanity of the cloth on short runs, measured against the actual
//! posed body mesh: penetration, edge strain, energy at idle, swing.

use synth::canonical::SubjectBody;
use synth::check::{fraction_within, MeshDistance};
use synth::garment::build_garment;
use synth::sim::{pose_body, recorded_poses, simulate, SimConfig, SimOutput};
use synth::{GarmentKind, SubjectSpec};

struct Run {
    body: SubjectBody,
    poses: Vec<body::Pose>,
    out: SimOutput,
    garment: synth::GarmentMesh,
}

fn run(seed: u64, kind: GarmentKind, motion: &str, frames: usize) -> Run {
    let spec = SubjectSpec::random(seed, Some(kind), Some(motion), 1);
    let body = SubjectBody::new(spec.macro_sliders()).unwrap();
    let garment = build_garment(&body, kind, &spec.garment_params).unwrap();
    let m = synth::subject::synth_motion(motion, 30.0).unwrap();
    let poses = recorded_poses(&m, frames, 10);
    let out = simulate(
        &body,
        &garment,
        spec.cloth_params(),
        &poses,
        &SimConfig::default(),
        |_| {},
    )
    .unwrap();
    Run {
        body,
        poses,
        out,
        garment,
    }
}

/// Fraction of garment vertex-frames more than 5 mm inside the posed body mesh.
fn penetration(r: &Run, every: usize) -> f64 {
    let (mut inside, mut total) = (0usize, 0usize);
    for k in (0..r.poses.len()).step_by(every) {
        let posed = pose_body(&r.body, &r.poses[k]).unwrap();
        let mesh = MeshDistance::new(&posed.vertices, &r.body.model.faces, 0.1);
        for (i, &p) in r.out.garment[k].iter().enumerate() {
            if r.garment.pinned[i] {
                continue;
            }
            total += 1;
            if mesh.signed_distance(p).is_some_and(|d| d < -0.005) {
                inside += 1;
            }
        }
    }
    inside as f64 / total as f64
}

fn strain_ok(r: &Run) -> f64 {
    let mut strains = Vec::new();
    let mut cloth = synth::cloth::Cloth::new(
        &r.garment.vertices,
        &r.garment.faces,
        &r.garment.pinned,
        SubjectSpec::random(0, Some(r.garment.kind), None, 1).cloth_params(),
    );
    for f in &r.out.garment {
        cloth.x.clone_from(f);
        strains.extend(cloth.strains());
    }
    let over = strains.iter().filter(|&&x| x > 0.1).count() as f64 / strains.len() as f64;
    let under = strains.iter().filter(|&&x| x < -0.1).count() as f64 / strains.len() as f64;
    eprintln!(
        "  strain > +10 %: {:.3} %, < -10 %: {:.3} %",
        over * 100.0,
        under * 100.0
    );
    fraction_within(&strains, 0.10)
}

#[test]
fn skirt_kick_and_trousers_walk_stay_outside_the_body_and_unstretched() {
    // The bounds: < 1 % of vertex-frames deeper than 5 mm, 99 % of edges within 10 %.
    let mut results = Vec::new();
    for (seed, kind, motion) in [
        (12, GarmentKind::Trousers, "walk"),
        (11, GarmentKind::Skirt, "kick"),
        (13, GarmentKind::Dress, "twirl"),
        (14, GarmentKind::Top, "wave"),
        (15, GarmentKind::Shorts, "squat"),
    ] {
        let r = run(seed, kind, motion, 45);
        let pen = penetration(&r, 3);
        let st = strain_ok(&r);
        eprintln!(
            "{kind:?}/{motion}: penetration {:.4} %, strain-ok {:.4} %",
            pen * 100.0,
            st * 100.0
        );
        results.push((kind, motion, pen, st));
    }
    for (kind, motion, pen, st) in results {
        assert!(pen < 0.01, "{kind:?}/{motion}: {:.3} % inside", pen * 100.0);
        assert!(
            st >= 0.99,
            "{kind:?}/{motion}: only {:.3} % of edges within 10 %",
            st * 100.0
        );
    }
}

#[test]
fn energy_does_not_grow_at_idle() {
    // 10 s standing still after the pre-roll: the cloth is a passive damped
    // system with fixed attachments, so its energy must not rise. Tolerance:
    // 1e-6 J per vertex for float rounding of the potential (y ~ 1 m, f32).
    let spec = SubjectSpec::random(21, Some(GarmentKind::Skirt), Some("walk"), 1);
    let body = SubjectBody::new(spec.macro_sliders()).unwrap();
    let garment = build_garment(&body, GarmentKind::Skirt, &spec.garment_params).unwrap();
    let poses = vec![synth::sim::stand_pose(); 300];
    let out = simulate(
        &body,
        &garment,
        spec.cloth_params(),
        &poses,
        &SimConfig::default(),
        |_| {},
    )
    .unwrap();
    let e = &out.energy[out.preroll..];
    let tol = 1e-6 * garment.vertices.len() as f64;
    let start = e[0];
    for (k, &x) in e.iter().enumerate() {
        assert!(
            x <= start + tol,
            "frame {k}: energy {x} J > start {start} J"
        );
    }
    // Each later second's peak is no higher than the previous second's.
    for s in 1..10 {
        let peak = |w: usize| {
            e[w * 30..(w + 1) * 30]
                .iter()
                .cloned()
                .fold(f64::MIN, f64::max)
        };
        assert!(
            peak(s) <= peak(s - 1) + tol,
            "second {s}: {} > {}",
            peak(s),
            peak(s - 1)
        );
    }
    let ke = out.kinetic[out.kinetic.len() - 1];
    eprintln!(
        "idle: energy {start} -> {} J, final kinetic {ke:e} J",
        e[e.len() - 1]
    );
    assert!(ke < 1e-4, "still moving after 10 s idle: {ke} J");
}

/// A knee-length skirt (length 0.4) of subject `seed` in the twirl.
fn knee_skirt_twirl(seed: u64, frames: usize) -> Run {
    let mut spec = SubjectSpec::random(seed, Some(GarmentKind::Skirt), Some("twirl"), 1);
    spec.garment_params.length = 0.4;
    let body = SubjectBody::new(spec.macro_sliders()).unwrap();
    let garment = build_garment(&body, GarmentKind::Skirt, &spec.garment_params).unwrap();
    let m = synth::subject::synth_motion("twirl", 30.0).unwrap();
    let poses = recorded_poses(&m, frames, 10);
    let out = simulate(
        &body,
        &garment,
        spec.cloth_params(),
        &poses,
        &SimConfig::default(),
        |_| {},
    )
    .unwrap();
    Run {
        body,
        poses,
        out,
        garment,
    }
}

/// Mean over the hem ring of frame `k`: (tangential offset from the skinned,
/// rigidly co-rotating hem about +y, hem radius about the root joint's axis).
fn hem_lag_and_radius(r: &Run, k: usize) -> (f32, f32) {
    use synth::vec3::{cross, dot, normalize, sub};
    let n = synth::garment::tube::COLUMNS;
    let kin = pose_body(&r.body, &r.poses[k]).unwrap().kin;
    let skinned = synth::sim::skin_garment(&r.body, &r.garment, &kin).unwrap();
    let root = kin.joints[0];
    let x = &r.out.garment[k];
    let (mut lag, mut rad) = (0.0f32, 0.0f32);
    for i in x.len() - n..x.len() {
        let rs = [skinned[i][0] - root[0], 0.0, skinned[i][2] - root[2]];
        let t = normalize(cross([0.0, 1.0, 0.0], rs));
        lag += dot(sub(x[i], skinned[i]), t);
        rad += ((x[i][0] - root[0]).powi(2) + (x[i][2] - root[2]).powi(2)).sqrt();
    }
    (lag / n as f32, rad / n as f32)
}

#[test]
fn skirt_swings_out_in_a_twirl_and_is_pushed_forward_by_a_kick() {
    // The synthetic twirl turns at 3.9 rad/s (synth::subject::TWIRL_SPEEDUP
    // times the body crate's 1.6 rad/s), steadily once the 10-frame ramp is
    // over; the spin is about +y, so trailing is a negative tangential offset.
    let twirl = knee_skirt_twirl(31, 60);
    let (_, r0) = hem_lag_and_radius(&twirl, 0);
    let (mut lag, mut rad) = (0.0f32, 0.0f32);
    for k in 30..60 {
        let (l, r) = hem_lag_and_radius(&twirl, k);
        lag += l / 30.0;
        rad += r / 30.0;
    }
    eprintln!(
        "twirl (knee-length): mean tangential hem offset {lag:.4} m, hem radius {r0:.3} -> {rad:.3} m"
    );
    // A skinned (rigidly co-rotating) skirt has offset 0 and a leading one a
    // positive offset: the hem must trail by a clearly visible 2 cm and swing
    // out (flare) by 2 cm.
    assert!(lag < -0.02, "hem does not lag by 2 cm: {lag}");
    assert!(rad > r0 + 0.02, "hem does not flare by 2 cm: {r0} -> {rad}");
    // Kick: the right leg (-x) goes forward at the kick's top (t = 1 s); the
    // hem's front-most point must move forward by at least 5 cm.
    let kick = run(32, GarmentKind::Skirt, "kick", 31);
    let front = |k: usize| {
        kick.out.garment[k]
            .iter()
            .map(|p| p[2])
            .fold(f32::MIN, f32::max)
    };
    eprintln!("kick front {:.3} -> {:.3} m", front(0), front(30));
    assert!(front(30) > front(0) + 0.05);
}

#[test]
fn simulation_is_deterministic_across_thread_counts() {
    let go = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(41, GarmentKind::Dress, "kick", 4).out.garment)
    };
    assert_eq!(go(1), go(2));
}
