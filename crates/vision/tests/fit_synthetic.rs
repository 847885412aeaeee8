//! The fitter on synthetic landmarks with known truth: the built-in body in
//! frames of the procedural motions, random yaw within +/-45 degrees and
//! random height/weight, projected with a known camera, pixel noise added.

use body::motion::procedural::{procedural, ProceduralKind};
use body::{MacroSliders, Pose, ShapeParams};
use vision::fit::markers::{marker_defs, Anchor, HIP_OFFSET};
use vision::fit::procrustes::pa_mean_error;
use vision::fit::solve::fit_camera;
use vision::fit::{fit_body, FitObservations, FitOptions, Obs2};

/// Deterministic xorshift generator.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform().max(1e-12), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

struct Case {
    obs: FitObservations,
    truth_joints: Vec<[f64; 3]>,
    mask: Vec<f32>,
}

/// Rotates `pose`'s root by `yaw` about the vertical and places it `depth` in front of the camera.
fn place(mut pose: Pose, yaw: f32, depth: f32) -> Pose {
    let q = glam::Quat::from_rotation_y(yaw)
        * glam::Quat::from_scaled_axis(glam::Vec3::from(pose.axis_angle[0]));
    pose.axis_angle[0] = q.to_scaled_axis().into();
    pose.translation = [0.05, 0.1, -depth];
    pose
}

fn make_case(pose: Pose, sliders: MacroSliders, focal: f32, rng: &mut Rng, noise_px: f64) -> Case {
    let model = body::builtin::builtin().unwrap();
    let posed = model.forward(&ShapeParams::Macro(sliders), &pose).unwrap();
    let (w, h) = (720u32, 1080u32);
    let cam = fit_camera(w, h, focal);
    let proj = |p: [f32; 3]| {
        let z = -p[2] as f64;
        [
            focal as f64 * p[0] as f64 / z + w as f64 * 0.5,
            focal as f64 * -p[1] as f64 / z + h as f64 * 0.5,
        ]
    };
    let defs = marker_defs(model).unwrap();
    let mut points = vec![None; 33];
    let mut world = vec![[0.0f32; 3]; 33];
    let mut pos3 = vec![[0.0f32; 3]; 33];
    let stature = 1.66 * (0.9 + 0.2 * sliders.height);
    for d in &defs {
        let p = match d.anchor {
            Anchor::Joint => posed.joints[d.joint],
            Anchor::Vertex(v) => posed.vertices[v as usize],
            Anchor::Offset(o) => {
                let g = posed.kinematics.global[d.joint];
                let side = if d.joint == 1 { 1.0 } else { -1.0 };
                let off =
                    [side * o[0] as f32, o[1] as f32, o[2] as f32].map(|x| x * stature / 1.66);
                let r = g.rot;
                [0, 1, 2].map(|k| {
                    g.trans[k] + r[3 * k] * off[0] + r[3 * k + 1] * off[1] + r[3 * k + 2] * off[2]
                })
            }
        };
        pos3[d.landmark] = p;
        let uv = proj(p);
        points[d.landmark] = Some(Obs2 {
            xy: [
                (uv[0] + noise_px * rng.normal()) as f32,
                (uv[1] + noise_px * rng.normal()) as f32,
            ],
            weight: 0.95,
        });
    }
    let _ = HIP_OFFSET;
    let hip = [0, 1, 2].map(|k| 0.5 * (pos3[23][k] + pos3[24][k]));
    for d in &defs {
        let p = pos3[d.landmark];
        // Camera axes: x right, y down, z away; 2 cm noise.
        world[d.landmark] = [
            p[0] - hip[0] + 0.02 * rng.normal() as f32,
            -(p[1] - hip[1]) + 0.02 * rng.normal() as f32,
            -(p[2] - hip[2]) + 0.02 * rng.normal() as f32,
        ];
    }
    let raster = render::rasterize_mesh(&posed.vertices, &model.faces, &cam).unwrap();
    let mask = raster
        .face_id
        .iter()
        .map(|&f| if f == u32::MAX { 0.0 } else { 1.0 })
        .collect();
    Case {
        obs: FitObservations {
            width: w,
            height: h,
            points,
            world: Some(world),
        },
        truth_joints: posed.joints[..22]
            .iter()
            .map(|p| p.map(|x| x as f64))
            .collect(),
        mask,
    }
}

#[test]
fn fit_recovers_known_poses() {
    let model = body::builtin::builtin().unwrap();
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let mut worst_3d = 0.0f64;
    let mut worst_2d = 0.0f32;
    let (mut sum3, mut n) = (0.0, 0);
    for (ci, kind) in ProceduralKind::ALL.iter().enumerate() {
        if *kind == ProceduralKind::Twirl {
            continue;
        }
        let motion = procedural(*kind, 10.0, None).unwrap();
        for k in 0..2 {
            let frame =
                (k * motion.num_frames() / 2 + motion.num_frames() / 4) % motion.num_frames();
            let yaw = ((rng.uniform() * 2.0 - 1.0) * 45f64.to_radians()) as f32;
            let sliders = MacroSliders {
                height: (0.2 + 0.6 * rng.uniform()) as f32,
                weight: (0.3 + 0.4 * rng.uniform()) as f32,
                ..Default::default()
            };
            let focal = (1000.0 + 400.0 * rng.uniform()) as f32;
            let depth = (3.0 + 1.5 * rng.uniform()) as f32;
            let pose = place(motion.frame(frame), yaw, depth);
            let case = make_case(pose, sliders, focal, &mut rng, 2.0);
            let t = std::time::Instant::now();
            let fit = fit_body(model, &case.obs, Some(&case.mask), &FitOptions::default()).unwrap();
            let dt = t.elapsed().as_secs_f32();
            let posed = model
                .forward(&ShapeParams::Macro(fit.sliders), &fit.pose)
                .unwrap();
            let pred: Vec<[f64; 3]> = posed.joints[..22]
                .iter()
                .map(|p| p.map(|x| x as f64))
                .collect();
            let e3 = pa_mean_error(&pred, &case.truth_joints);
            eprintln!(
                "{} frame {frame} yaw {:.0}: PA-MPJPE {:.1} cm, 2D {:.2} % ({:.1} px), iou {:?}, focal {:.0} vs {focal:.0}, h {:.2} vs {:.2}, w {:.2} vs {:.2}, {dt:.2}s",
                kind.name(),
                yaw.to_degrees(),
                e3 * 100.0,
                fit.reprojection_rel * 100.0,
                fit.reprojection_px,
                fit.silhouette_iou,
                fit.camera.fx,
                fit.sliders.height,
                sliders.height,
                fit.sliders.weight,
                sliders.weight,
            );
            let _ = ci;
            worst_3d = worst_3d.max(e3);
            worst_2d = worst_2d.max(fit.reprojection_rel);
            sum3 += e3;
            n += 1;
        }
    }
    eprintln!(
        "mean PA-MPJPE {:.2} cm, worst {:.2} cm, worst 2D {:.2} %",
        100.0 * sum3 / n as f64,
        100.0 * worst_3d,
        100.0 * worst_2d
    );
    assert!(
        sum3 / n as f64 <= 0.04,
        "mean PA-MPJPE {:.3} m",
        sum3 / n as f64
    );
    assert!(worst_2d <= 0.03, "worst 2D error {worst_2d}");
}
