//! Criterion benchmarks of the body layer: LBS of 40K avatar-like points and
//! the full forward pass of the built-in body.

use body::kinematics::forward_kinematics;
use body::lbs::skin_points_and_frames;
use body::surface::{sample_surface, surface_position, surface_weights};
use body::{MacroSliders, Pose, ShapeParams};
use criterion::{criterion_group, criterion_main, Criterion};

fn walk_pose() -> Pose {
    let m = body::motion::resolve_motion("walk", 30.0).unwrap();
    m.frame(m.num_frames() / 3)
}

fn bench(c: &mut Criterion) {
    let model = body::builtin::builtin().unwrap();
    let shape = ShapeParams::Macro(MacroSliders {
        height: 0.6,
        ..Default::default()
    });
    let pose = walk_pose();
    c.bench_function("forward_builtin", |b| {
        b.iter(|| model.forward(&shape, &pose).unwrap())
    });

    let shaped = model.shape(&shape).unwrap();
    let samples = sample_surface(&shaped.vertices, &model.faces, |_| 1.0, 40_000, 1);
    let pts: Vec<[f32; 3]> = samples
        .iter()
        .map(|s| surface_position(&shaped.vertices, &model.faces, s))
        .collect();
    let weights = surface_weights(&model.skin, &model.faces, &samples);
    let kin = forward_kinematics(&shaped.joints, &model.parents, &pose).unwrap();
    let mut out = vec![[0.0f32; 3]; pts.len()];
    let mut frames = vec![[0.0f32; 9]; pts.len()];
    c.bench_function("lbs_40k_points_and_frames", |b| {
        b.iter(|| {
            skin_points_and_frames(&kin.skinning, &pts, &weights, &mut out, &mut frames).unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
