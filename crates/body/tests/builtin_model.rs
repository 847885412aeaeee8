//! Tests of the shipped built-in body (`assets/builtin_body.safetensors`).

use body::builtin::file::from_bytes;
use body::builtin::macros::{MacroValues, MacroVar};
use body::builtin::repose::{skin_vertices, transforms};
use body::builtin::{builtin, mirror, BUILTIN_ID, EMBEDDED};
use body::joints::{joint_index, mirror_joint, JOINT_NAMES, NUM_JOINTS};
use body::{BodyModel, MacroSliders, ShapeKind, ShapeParams};
use glam::{DMat3, DVec3};
use std::path::Path;

fn model() -> &'static BodyModel {
    builtin().unwrap()
}

fn j(name: &str) -> usize {
    joint_index(name).unwrap()
}

fn shaped(s: MacroSliders) -> Vec<[f32; 3]> {
    model().shaped_template(&ShapeParams::Macro(s)).unwrap()
}

fn joints_of(v: &[[f32; 3]]) -> Vec<[f32; 3]> {
    model().regressor.regress(v)
}

fn stature(v: &[[f32; 3]]) -> f32 {
    let m = model();
    let (lo, hi) = m
        .faces
        .iter()
        .flatten()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &i| {
            let y = v[i as usize][1];
            (lo.min(y), hi.max(y))
        });
    hi - lo
}

#[test]
fn loads_and_validates() {
    let m = model();
    m.validate().unwrap();
    assert_eq!(m.id, BUILTIN_ID);
    assert_eq!(m.num_joints(), NUM_JOINTS);
    assert_eq!(m.regressor.num_joints(), NUM_JOINTS);
    assert!(m.part("helper-skirt").is_some_and(|p| !p.faces.is_empty()));
    assert!(m.part("helper-tights").is_some_and(|p| !p.faces.is_empty()));
    let ShapeKind::Macro(b) = &m.shape_kind else {
        panic!("not a macro model")
    };
    assert_eq!(b.num_components, m.shape_dirs.count);
    assert!(m.shape_dirs.count > 0);
}

/// The embedded bytes parse to the model `builtin()` serves (its load time is measured by
/// `forwardrobe bench body`, not here).
#[test]
fn embedded_bytes_parse_to_the_served_model() {
    let m = from_bytes(EMBEDDED, Path::new("embedded")).unwrap();
    assert_eq!(&m, model());
}

#[test]
fn skin_weights_are_a_partition_of_unity() {
    let m = model();
    for v in 0..m.num_vertices() {
        let mut sum = 0.0f64;
        let mut count = 0;
        for (jn, w) in m.skin.influences(v) {
            assert!(jn < NUM_JOINTS);
            assert!(w > 0.0, "vertex {v} joint {jn} weight {w}");
            sum += w as f64;
            count += 1;
        }
        assert!(count > 0, "vertex {v} has no weight");
        // each weight is an f32 rounding of an f64 that sums to 1: <= ~20 ulps off.
        assert!((sum - 1.0).abs() < 1e-5, "vertex {v} weights sum to {sum}");
    }
}

#[test]
fn faces_wind_outward() {
    let m = model();
    let v = &m.template;
    let vol: f64 = m
        .faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| DVec3::from(v[i as usize].map(|x| x as f64)));
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    // a counter-clockwise-outward body of ~60 kg has ~0.06 m^3 (the open mouth/eye holes change little).
    assert!(vol > 0.03 && vol < 0.12, "signed volume {vol}");
}

#[test]
fn neutral_is_a_t_pose() {
    let v = model().shaped_template(&ShapeParams::Neutral).unwrap();
    let jt = joints_of(&v);
    let p = |n: &str| jt[j(n)];
    // pelvis at the origin: computed in f64 then rounded, so f32-rounding sized.
    assert!(
        p("pelvis").iter().all(|x| x.abs() < 1e-5),
        "pelvis {:?}",
        p("pelvis")
    );
    for side in ["left", "right"] {
        let s = |n: &str| p(&format!("{side}_{n}"));
        let sign = if side == "left" { 1.0 } else { -1.0 };
        assert!(
            (s("wrist")[1] - s("shoulder")[1]).abs() < 0.02,
            "{side} wrist/shoulder height"
        );
        assert!(
            (s("elbow")[1] - s("shoulder")[1]).abs() < 0.02,
            "{side} elbow/shoulder height"
        );
        assert!(
            sign * s("wrist")[0] > 0.6,
            "{side} wrist x {}",
            s("wrist")[0]
        );
        assert!(sign * s("middle3")[0] > sign * s("middle1")[0] + 0.03);
        assert!(
            (s("middle3")[1] - s("wrist")[1]).abs() < 0.02,
            "{side} fingers level"
        );
        assert!(s("knee")[1] < s("hip")[1] - 0.3);
        assert!(s("ankle")[1] < s("knee")[1] - 0.3);
        assert!(
            s("foot")[2] > s("ankle")[2] + 0.05,
            "{side} toes in front of ankle"
        );
        // legs straight down, slightly apart
        assert!((s("ankle")[0] - s("hip")[0]).abs() < 0.05);
        assert!(sign * s("ankle")[0] > 0.03);
        // thumb toward the front
        assert!(s("thumb3")[2] > s("wrist")[2] + 0.02);
    }
    for (k, name) in JOINT_NAMES.iter().enumerate() {
        if name.starts_with("left_") {
            assert!(jt[k][0] > 0.0, "{name} x {}", jt[k][0]);
        }
        if name.starts_with("right_") {
            assert!(jt[k][0] < 0.0, "{name} x {}", jt[k][0]);
        }
    }
    assert!(p("head")[1] > p("neck")[1] && p("neck")[1] > p("spine3")[1]);
    assert!(p("spine3")[1] > p("spine2")[1] && p("spine2")[1] > p("spine1")[1]);
    assert!(p("spine1")[1] > p("pelvis")[1]);
    let h = stature(&v);
    assert!((1.6..1.8).contains(&h), "neutral stature {h}");
}

#[test]
fn model_is_mirror_symmetric() {
    let m = model();
    let mir = mirror().unwrap();
    assert_eq!(mir.len(), m.num_vertices());
    let shapes = [
        m.template.clone(),
        shaped(MacroSliders::default()),
        shaped(MacroSliders {
            gender: 0.9,
            age: 0.2,
            muscle: 0.7,
            weight: 0.1,
            height: 0.8,
            proportions: 0.3,
        }),
    ];
    for v in &shapes {
        for (i, &mi) in mir.iter().enumerate() {
            let (a, b) = (v[i], v[mi as usize]);
            // the basis and template are mirrored bit-exactly; the blend sum adds f32 round-off.
            assert!(
                (a[0] + b[0]).abs() < 1e-6
                    && (a[1] - b[1]).abs() < 1e-6
                    && (a[2] - b[2]).abs() < 1e-6,
                "vertex {i}: {a:?} vs {b:?}"
            );
            if mi as usize == i {
                assert_eq!(a[0], 0.0, "mid-line vertex {i} off x = 0");
            }
        }
        let jt = joints_of(v);
        for k in 0..NUM_JOINTS {
            let (a, b) = (jt[k], jt[mirror_joint(k)]);
            // regressor rows are mirrored exactly; f64 accumulation then f32 rounding.
            assert!(
                (a[0] + b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6,
                "{}",
                JOINT_NAMES[k]
            );
        }
    }
    let dense = m.skin.to_dense(NUM_JOINTS);
    let (lh, rh) = (j("left_hip"), j("right_hip"));
    for (i, &mi) in mir.iter().enumerate() {
        for k in 0..NUM_JOINTS {
            assert_eq!(
                dense[i * NUM_JOINTS + k],
                dense[mi as usize * NUM_JOINTS + mirror_joint(k)],
                "vertex {i} joint {k}"
            );
        }
        if mi as usize == i {
            assert_eq!(dense[i * NUM_JOINTS + lh], dense[i * NUM_JOINTS + rh]);
        }
    }
}

#[test]
fn macro_weights_sum_per_group() {
    let mut seed = 12345u32;
    let mut rnd = || {
        seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
        (seed >> 8) as f32 / (1u32 << 24) as f32
    };
    use MacroVar::*;
    let groups: [&[MacroVar]; 4] = [
        &[Female, Male],
        &[Baby, Child, Young, Old],
        &[MinMuscle, AverageMuscle, MaxMuscle],
        &[MinWeight, AverageWeight, MaxWeight],
    ];
    for _ in 0..200 {
        let s = MacroSliders {
            gender: rnd(),
            age: rnd(),
            muscle: rnd(),
            weight: rnd(),
            height: rnd(),
            proportions: rnd(),
        };
        let v = MacroValues::new(&s);
        for g in groups {
            let sum: f32 = g.iter().map(|&x| v.weight(x)).sum();
            // piecewise-linear weights in f32: a few ulps.
            assert!((sum - 1.0).abs() < 1e-5, "{g:?} sums to {sum}");
            assert!(g.iter().all(|&x| v.weight(x) >= 0.0));
        }
        let hs = v.weight(MinHeight) + v.weight(MaxHeight);
        assert!((hs - (2.0 * s.height - 1.0).abs()).abs() < 1e-5);
        // the universal targets' weights are products over the four groups: they sum to 1 too.
        let ShapeKind::Macro(b) = &model().shape_kind else {
            unreachable!()
        };
        let w = b.target_weights(&s);
        let uni: f32 = b
            .targets
            .iter()
            .zip(&w)
            .filter(|(t, _)| t.starts_with("universal/"))
            .map(|(_, w)| w)
            .sum();
        // the all-average universal targets are empty and not kept, so at most 1.
        assert!(uni <= 1.0 + 1e-5);
    }
    let v = MacroValues::new(&MacroSliders::default());
    assert_eq!(v.weight(Young), 1.0);
    assert_eq!(v.weight(AverageMuscle), 1.0);
    assert_eq!(v.weight(MaxHeight), 0.0);
    let v = MacroValues::new(&MacroSliders {
        age: 0.1875,
        ..Default::default()
    });
    assert_eq!(v.weight(Child), 1.0);
}

#[test]
fn height_slider_moves_joints_and_stature() {
    let hs = [0.0, 0.25, 0.5, 0.75, 1.0];
    let mut last: Option<(f32, f32, f32)> = None;
    for h in hs {
        let v = shaped(MacroSliders {
            height: h,
            ..Default::default()
        });
        let jt = joints_of(&v);
        let st = stature(&v);
        // joint heights relative to the pelvis (shapes move the whole body too)
        let pel = jt[j("pelvis")][1];
        let (knee, neck) = (jt[j("left_knee")][1] - pel, jt[j("neck")][1] - pel);
        println!("height {h}: stature {st:.4} knee {knee:.4} neck {neck:.4}");
        if let Some((s0, k0, n0)) = last {
            assert!(
                st > s0 + 0.01,
                "stature not increasing at height {h}: {st} vs {s0}"
            );
            assert!(
                neck > n0 && knee < k0,
                "joints do not follow shape at height {h}"
            );
        }
        last = Some((st, knee, neck));
    }
    let lo = stature(&shaped(MacroSliders {
        height: 0.0,
        ..Default::default()
    }));
    let hi = stature(&shaped(MacroSliders {
        height: 1.0,
        ..Default::default()
    }));
    println!("stature: height 0 -> {lo:.3} m, 1 -> {hi:.3} m");
    assert!(hi - lo > 0.15, "height slider range {lo}..{hi}");
}

/// SMPL FK + LBS with local axis-angle rotations (a test-local helper).
fn pose(v: &[[f32; 3]], aa: &[(&str, [f64; 3])]) -> Vec<[f32; 3]> {
    let m = model();
    let jt: Vec<DVec3> = joints_of(v)
        .iter()
        .map(|p| DVec3::from(p.map(|x| x as f64)))
        .collect();
    let mut world = vec![DMat3::IDENTITY; NUM_JOINTS];
    for k in 0..NUM_JOINTS {
        let r = aa
            .iter()
            .find(|(n, _)| j(n) == k)
            .map(|(_, r)| DVec3::from(*r));
        let local = r.map_or(DMat3::IDENTITY, |r| {
            DMat3::from_axis_angle(r.normalize(), r.length())
        });
        let p = m.parents[k];
        world[k] = if p < 0 {
            local
        } else {
            world[p as usize] * local
        };
    }
    let vd: Vec<DVec3> = v.iter().map(|p| DVec3::from(p.map(|x| x as f64))).collect();
    skin_vertices(&vd, &m.skin, &transforms(&jt, &world))
        .iter()
        .map(|p| p.as_vec3().to_array())
        .collect()
}

#[test]
fn smplx_axis_angles_mean_what_they_mean_on_smplx() {
    let v = model().shaped_template(&ShapeParams::Neutral).unwrap();
    let rest = joints_of(&v);
    let knee = joints_of(&pose(&v, &[("left_knee", [0.5, 0.0, 0.0])]));
    assert!(
        knee[j("left_ankle")][2] < rest[j("left_ankle")][2] - 0.1,
        "shin goes backward"
    );
    let hip = joints_of(&pose(&v, &[("left_hip", [-0.5, 0.0, 0.0])]));
    assert!(
        hip[j("left_knee")][2] > rest[j("left_knee")][2] + 0.1,
        "thigh lifts forward"
    );
    let arm = joints_of(&pose(&v, &[("left_shoulder", [0.0, 0.0, -0.5])]));
    assert!(
        arm[j("left_wrist")][1] < rest[j("left_wrist")][1] - 0.15,
        "left arm lowers"
    );
    let arm = joints_of(&pose(&v, &[("right_shoulder", [0.0, 0.0, 0.5])]));
    assert!(
        arm[j("right_wrist")][1] < rest[j("right_wrist")][1] - 0.15,
        "right arm lowers"
    );
    let fist = joints_of(&pose(&v, &[("left_index1", [0.0, 0.0, -0.8])]));
    assert!(
        fist[j("left_index3")][1] < rest[j("left_index3")][1] - 0.01,
        "index curls down (palm down)"
    );
}
