//! The fit itself: initialisation, multi-start Levenberg-Marquardt, the
//! weight slider from the silhouette, and the result.

use super::lm::levenberg_marquardt;
use super::markers::{marker_defs, MarkerDef};
use super::params::*;
use super::problem::{joint_mean, world_to_cam, FitObservations, Obs2, Priors, Problem};
use super::shape_grid::ShapeGrid;
use super::silhouette::{downsample_mask, iou, mesh_silhouette, scaled_camera, SIL_SIDE};
use crate::error::VisionError;
use crate::landmarks::checks::is_seen;
use crate::landmarks::names::*;
use crate::landmarks::PersonParse;
use body::{BodyModel, MacroSliders, Pose, ShapeParams};
use rayon::prelude::*;
use render::Camera;

/// Knobs of [`fit_body`].
#[derive(Debug, Clone)]
pub struct FitOptions {
    /// Objective weights and priors.
    pub priors: Priors,
    /// Sliders other than height (and weight, when fitted) are kept from here.
    pub base: MacroSliders,
    /// Choose the weight slider from the silhouette (needs a mask).
    pub fit_weight: bool,
    /// Iterations of the main solve per start.
    pub max_iter: usize,
    /// Starting yaw angles (radians; 0 = facing the camera).
    pub yaw_starts: Vec<f64>,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            priors: Priors::default(),
            base: MacroSliders::default(),
            fit_weight: true,
            max_iter: 60,
            yaw_starts: vec![0.0, 0.8, -0.8, std::f64::consts::PI],
        }
    }
}

/// The fitted body and camera.
#[derive(Debug, Clone)]
pub struct BodyFit {
    /// The input pose theta_0 (55 joints, root translation), world frame y up.
    pub pose: Pose,
    /// Shape sliders.
    pub sliders: MacroSliders,
    /// The photo's camera (at the origin, looking down world -z).
    pub camera: Camera,
    /// Mean 2D error of the seen landmarks in pixels.
    pub reprojection_px: f32,
    /// The same as a fraction of the person's pixel height.
    pub reprojection_rel: f32,
    /// Person height in pixels (projected body).
    pub person_height_px: f32,
    /// Silhouette IoU of the fitted mesh against the mask (when a mask was given).
    pub silhouette_iou: Option<f32>,
    /// Final cost.
    pub cost: f64,
    /// Iterations of the winning start.
    pub iterations: usize,
    /// Warnings (parts not seen, poor agreement).
    pub warnings: Vec<String>,
}

impl FitObservations {
    /// Observations from a parse: landmarks seen inside the photo, weighted by visibility.
    pub fn from_parse(p: &PersonParse) -> FitObservations {
        FitObservations {
            width: p.width,
            height: p.height,
            points: p
                .landmarks
                .iter()
                .map(|l| {
                    is_seen(l, p.width, p.height).then_some(Obs2 {
                        xy: [l.x, l.y],
                        weight: l.visibility,
                    })
                })
                .collect(),
            world: Some(p.world.clone()),
        }
    }
}

/// The camera of a fit: principal point at the centre, square pixels, at the origin looking down -z.
pub fn fit_camera(width: u32, height: u32, focal: f32) -> Camera {
    Camera {
        width,
        height,
        fx: focal,
        fy: focal,
        cx: width as f32 * 0.5,
        cy: height as f32 * 0.5,
        viewmat: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, -1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ],
    }
}

fn seen(obs: &FitObservations, k: usize) -> Option<Obs2> {
    obs.points
        .get(k)
        .copied()
        .flatten()
        .filter(|o| o.weight > 0.0)
}

/// Errors unless the shoulders are seen; names what else is missing. Without the hips (a
/// half-body photo) the body is placed from the shoulders and the rest follows the pose prior.
fn check_observations(obs: &FitObservations) -> Result<Vec<String>, VisionError> {
    let need = [LEFT_SHOULDER, RIGHT_SHOULDER];
    let missing: Vec<&str> = need
        .iter()
        .filter(|&&k| seen(obs, k).is_none())
        .map(|&k| LANDMARK_NAMES[k])
        .collect();
    if !missing.is_empty() {
        return Err(VisionError::Fit(format!(
            "cannot fit a body: {} not seen",
            missing.join(", ")
        )));
    }
    let limbs = [
        LEFT_HIP,
        RIGHT_HIP,
        LEFT_KNEE,
        RIGHT_KNEE,
        LEFT_ANKLE,
        RIGHT_ANKLE,
        LEFT_WRIST,
        RIGHT_WRIST,
        NOSE,
    ];
    let lost: Vec<&str> = limbs
        .iter()
        .filter(|&&k| seen(obs, k).is_none())
        .map(|&k| LANDMARK_NAMES[k])
        .collect();
    Ok(if lost.is_empty() {
        Vec::new()
    } else {
        vec![format!(
            "fit: {} not seen; those parts follow the pose prior only",
            lost.join(", ")
        )]
    })
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn mid(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        0.5 * (a[0] + b[0]),
        0.5 * (a[1] + b[1]),
        0.5 * (a[2] + b[2]),
    ]
}

/// Scale that brings the world landmarks' torso to the body's rest torso.
fn world_scale(obs: &FitObservations, defs: &[MarkerDef], grid: &ShapeGrid) -> f64 {
    let Some(w) = &obs.world else { return 1.0 };
    let rest = grid.at(0.5);
    let find = |lm: usize| defs.iter().position(|d| d.landmark == lm);
    let (Some(ls), Some(rs), Some(lh), Some(rh)) = (
        find(LEFT_SHOULDER),
        find(RIGHT_SHOULDER),
        find(LEFT_HIP),
        find(RIGHT_HIP),
    ) else {
        return 1.0;
    };
    let body = dist(
        mid(rest.markers[ls], rest.markers[rs]),
        mid(rest.markers[lh], rest.markers[rh]),
    );
    let wv = |k: usize| w.get(k).map(|p| p.map(|x| x as f64));
    let (Some(a), Some(b), Some(c), Some(d)) = (
        wv(LEFT_SHOULDER),
        wv(RIGHT_SHOULDER),
        wv(LEFT_HIP),
        wv(RIGHT_HIP),
    ) else {
        return 1.0;
    };
    let wt = dist(mid(a, b), mid(c, d));
    if wt > 0.05 {
        (body / wt).clamp(0.5, 2.0)
    } else {
        1.0
    }
}

/// Pixel extent of the seen landmarks (the larger of width and height).
fn pixel_extent(obs: &FitObservations) -> f64 {
    let pts: Vec<[f32; 2]> = obs.points.iter().flatten().map(|o| o.xy).collect();
    let ext = |k: usize| {
        let lo = pts.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min);
        let hi = pts.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max);
        (hi - lo).max(0.0) as f64
    };
    ext(0).max(ext(1)).max(1.0)
}

/// Initial parameters: facing the camera (turned by `yaw`), arms down, placed from the hips and the pixel extent.
fn initial_params(prob: &Problem, yaw: f64) -> Vec<f64> {
    let mut p = vec![0.0; NUM_PARAMS];
    p[1] = yaw;
    for &j in FIT_BODY.iter() {
        set_joint(&mut p, j, joint_mean(j));
    }
    p[LOG_FOCAL] = prob.focal0.ln();
    p[HEIGHT] = prob.priors.height_prior[0];
    let obs = prob.obs;
    let rest = prob.grid.at(p[HEIGHT]);
    // Depth from the shoulder-to-hip pixel length against the rest torso (robust to missing legs).
    let (ls, rs, lh, rh) = (
        seen(obs, LEFT_SHOULDER),
        seen(obs, RIGHT_SHOULDER),
        seen(obs, LEFT_HIP),
        seen(obs, RIGHT_HIP),
    );
    let (Some(ls), Some(rs)) = (ls, rs) else {
        return p;
    };
    let m2 = |a: Obs2, b: Obs2| {
        [
            0.5 * (a.xy[0] + b.xy[0]) as f64,
            0.5 * (a.xy[1] + b.xy[1]) as f64,
        ]
    };
    let len = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let sh = m2(ls, rs);
    let find = |lm: usize| prob.defs.iter().position(|d| d.landmark == lm).unwrap_or(0);
    let torso_m = dist(
        mid(
            rest.markers[find(LEFT_SHOULDER)],
            rest.markers[find(RIGHT_SHOULDER)],
        ),
        mid(rest.markers[find(LEFT_HIP)], rest.markers[find(RIGHT_HIP)]),
    );
    let (z, hp) = match (lh, rh) {
        (Some(lh), Some(rh)) => {
            let hp = m2(lh, rh);
            (prob.focal0 * torso_m / len(sh, hp).max(1.0), hp)
        }
        _ => {
            // A half-body photo: depth from the shoulder width, the hips a rest torso below.
            let width_m = dist(
                rest.markers[find(LEFT_SHOULDER)],
                rest.markers[find(RIGHT_SHOULDER)],
            );
            let z =
                prob.focal0 * width_m / len(ls.xy.map(f64::from), rs.xy.map(f64::from)).max(1.0);
            (z, [sh[0], sh[1] + torso_m * prob.focal0 / z])
        }
    };
    let (cx, cy) = (obs.width as f64 * 0.5, obs.height as f64 * 0.5);
    let hip_cam = [
        (hp[0] - cx) * z / prob.focal0,
        (hp[1] - cy) * z / prob.focal0,
        z,
    ];
    // Camera to world is its own inverse here; the pelvis sits near the hip markers.
    let hip_rest = mid(rest.markers[find(LEFT_HIP)], rest.markers[find(RIGHT_HIP)]);
    let w = world_to_cam(hip_cam);
    p[TRANS] = w[0] - hip_rest[0];
    p[TRANS + 1] = w[1] - hip_rest[1];
    p[TRANS + 2] = w[2] - hip_rest[2];
    p
}

/// One start: a stiff stage (strong pose prior) then the full solve.
fn solve_from(prob: &Problem, p0: Vec<f64>, max_iter: usize) -> (Vec<f64>, f64, usize) {
    let mut stiff = Problem {
        priors: Priors {
            pose_weight: prob.priors.pose_weight * 6.0,
            ..prob.priors
        },
        ..*prob
    };
    let a = levenberg_marquardt(&p0, 15, |p, r| stiff.residuals(p, r));
    stiff.priors = prob.priors;
    let b = levenberg_marquardt(&a.params, max_iter, |p, r| stiff.residuals(p, r));
    (b.params, b.cost, a.iterations + b.iterations)
}

/// Fits the body `model` to `obs` (and, for the weight slider, the person `mask` at photo resolution).
pub fn fit_body(
    model: &BodyModel,
    obs: &FitObservations,
    mask: Option<&[f32]>,
    opts: &FitOptions,
) -> Result<BodyFit, VisionError> {
    if obs.points.len() != NUM_LANDMARKS {
        return Err(VisionError::Invalid(format!(
            "fit needs {NUM_LANDMARKS} landmarks, got {}",
            obs.points.len()
        )));
    }
    let mut warnings = check_observations(obs)?;
    let defs = marker_defs(model)?;
    let grid = ShapeGrid::new(model, &opts.base, &defs)?;
    let extent = pixel_extent(obs);
    let fov = opts.priors.fov_deg.clamp(5.0, 150.0).to_radians();
    let focal0 = 0.5 * obs.height as f64 / (0.5 * fov).tan();
    let prob = Problem {
        defs: &defs,
        grid: &grid,
        obs,
        priors: opts.priors,
        sigma_px: opts.priors.sigma_2d_rel * extent,
        world_scale: world_scale(obs, &defs, &grid),
        focal0,
    };
    let starts: Vec<f64> = if opts.yaw_starts.is_empty() {
        vec![0.0]
    } else {
        opts.yaw_starts.clone()
    };
    let results: Vec<(Vec<f64>, f64, usize)> = starts
        .par_iter()
        .map(|&yaw| solve_from(&prob, initial_params(&prob, yaw), opts.max_iter))
        .collect();
    let (params, cost, iterations) = results
        .into_iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(|| VisionError::Fit("no start converged".into()))?;
    if !params.iter().all(|x| x.is_finite()) {
        return Err(VisionError::Fit(
            "the solve diverged (non-finite parameters)".into(),
        ));
    }
    let focal = params[LOG_FOCAL].exp() as f32;
    let camera = fit_camera(obs.width, obs.height, focal);
    let pose = to_pose(&params);
    let mut sliders = MacroSliders {
        height: params[HEIGHT].clamp(0.0, 1.0) as f32,
        ..opts.base
    };
    let mut silhouette_iou = None;
    if let (Some(mask), true) = (mask, opts.fit_weight) {
        if mask.len() != (obs.width * obs.height) as usize {
            return Err(VisionError::Invalid(format!(
                "mask has {} values for a {}x{} photo",
                mask.len(),
                obs.width,
                obs.height
            )));
        }
        let (w, iou) = fit_weight(model, &sliders, &pose, &camera, mask)?;
        sliders.weight = w;
        silhouette_iou = Some(iou);
    }
    // Scores on the final body.
    let pts = prob.markers(&params);
    let mut errs = Vec::new();
    for (d, &m) in defs.iter().zip(&pts) {
        if let (Some(o), Some(uv)) = (seen(obs, d.landmark), prob.project(m, focal as f64)) {
            if o.weight >= 0.5 {
                errs.push(
                    ((uv[0] - o.xy[0] as f64).powi(2) + (uv[1] - o.xy[1] as f64).powi(2)).sqrt(),
                );
            }
        }
    }
    let reprojection_px = (errs.iter().sum::<f64>() / errs.len().max(1) as f64) as f32;
    let posed = model.forward(&ShapeParams::Macro(sliders), &pose)?;
    let person_height_px = projected_height(&posed.vertices, &camera);
    let reprojection_rel = reprojection_px / person_height_px.max(1.0);
    if reprojection_rel > 0.05 {
        warnings.push(format!(
            "fit: landmarks agree poorly with the body ({:.1} % of the person's height)",
            100.0 * reprojection_rel
        ));
    }
    if let Some(i) = silhouette_iou {
        if i < 0.5 {
            warnings.push(format!(
                "fit: the body overlaps the person mask poorly (IoU {i:.2})"
            ));
        }
    }
    Ok(BodyFit {
        pose,
        sliders,
        camera,
        reprojection_px,
        reprojection_rel,
        person_height_px,
        silhouette_iou,
        cost,
        iterations,
        warnings,
    })
}

/// Vertical pixel extent of projected points.
pub fn projected_height(vertices: &[[f32; 3]], camera: &Camera) -> f32 {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for v in vertices {
        let z = -v[2];
        if z > 0.05 {
            let y = camera.fy * (-v[1]) / z + camera.cy;
            lo = lo.min(y);
            hi = hi.max(y);
        }
    }
    (hi - lo).max(0.0)
}

/// The weight slider whose mesh silhouette best matches `mask` (IoU), and that IoU.
fn fit_weight(
    model: &BodyModel,
    sliders: &MacroSliders,
    pose: &Pose,
    camera: &Camera,
    mask: &[f32],
) -> Result<(f32, f32), VisionError> {
    let small = scaled_camera(camera, SIL_SIDE);
    let target = downsample_mask(mask, camera, &small);
    let cands = [0.1f32, 0.3, 0.5, 0.7, 0.9];
    let scores: Vec<Result<(f32, f32), VisionError>> = cands
        .par_iter()
        .map(|&w| {
            let s = MacroSliders {
                weight: w,
                ..*sliders
            };
            let posed = model.forward(&ShapeParams::Macro(s), pose)?;
            let sil = mesh_silhouette(model, &posed.vertices, &small)?;
            Ok((w, iou(&sil, &target)))
        })
        .collect();
    let mut best = (sliders.weight, -1.0f32);
    for s in scores {
        let (w, i) = s?;
        if i > best.1 + 1e-4 {
            best = (w, i);
        }
    }
    Ok(best)
}
