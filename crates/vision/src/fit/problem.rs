//! The fitting objective: 2D reprojection of landmarks, the world landmarks
//! as a 3D prior, a pose prior with joint limits, focal and height priors.

use super::kin::fk;
use super::markers::MarkerDef;
use super::params::*;
use super::shape_grid::ShapeGrid;
use body::motion::limits::joint_limits;

/// One observed landmark in photo pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obs2 {
    /// (x, y) in photo pixels.
    pub xy: [f32; 2],
    /// Confidence weight in [0, 1] (0 = not seen).
    pub weight: f32,
}

/// What the fitter sees of the person.
#[derive(Debug, Clone)]
pub struct FitObservations {
    /// Photo width.
    pub width: u32,
    /// Photo height.
    pub height: u32,
    /// The 33 BlazePose landmarks (None = not seen).
    pub points: Vec<Option<Obs2>>,
    /// The 33 world landmarks in metres (photo axes: x right, y down, z away; origin between the hips), if any.
    pub world: Option<Vec<[f32; 3]>>,
}

/// Weights and priors of the objective.
#[derive(Debug, Clone, Copy)]
pub struct Priors {
    /// Prior vertical field of view in degrees (sets the focal prior).
    pub fov_deg: f64,
    /// Standard deviation of log focal.
    pub log_focal_sigma: f64,
    /// 2D landmark noise as a fraction of the person's pixel height.
    pub sigma_2d_rel: f64,
    /// World-landmark noise in metres (3D prior).
    pub sigma_3d: f64,
    /// Multiplier of the pose prior.
    pub pose_weight: f64,
    /// Height slider prior mean and standard deviation.
    pub height_prior: [f64; 2],
}

impl Default for Priors {
    fn default() -> Self {
        Priors {
            fov_deg: 50.0,
            log_focal_sigma: 0.3,
            sigma_2d_rel: 0.01,
            sigma_3d: 0.06,
            pose_weight: 1.0,
            height_prior: [0.5, 0.4],
        }
    }
}

/// Prior standard deviation (radians) of a fitted joint's rotation, per axis-angle component
/// (twists about a limb's own axis are held tighter than bends).
fn joint_sigma(j: usize) -> [f64; 3] {
    match j {
        3 | 6 | 9 => [0.3, 0.25, 0.25],
        12 | 15 => [0.5, 0.5, 0.3],
        13 | 14 => [0.2, 0.2, 0.2],
        16 | 17 => [1.0, 1.0, 1.2],
        18 | 19 => [0.3, 1.5, 0.3],
        1 | 2 => [1.0, 0.3, 0.5],
        4 | 5 => [1.5, 0.15, 0.1],
        7 | 8 => [0.5, 0.3, 0.3],
        _ => [1.0; 3],
    }
}

/// Prior mean of a fitted joint's rotation: arms down by the sides.
pub fn joint_mean(j: usize) -> [f64; 3] {
    match j {
        16 => [0.0, 0.0, -1.2],
        17 => [0.0, 0.0, 1.2],
        _ => [0.0; 3],
    }
}

/// The objective over [`NUM_PARAMS`] parameters.
pub struct Problem<'a> {
    /// Marker definitions, one per used landmark.
    pub defs: &'a [MarkerDef],
    /// Shape model.
    pub grid: &'a ShapeGrid,
    /// Observations.
    pub obs: &'a FitObservations,
    /// Priors.
    pub priors: Priors,
    /// Pixel sigma of the 2D term.
    pub sigma_px: f64,
    /// Scale applied to the world landmarks to match the body's proportions.
    pub world_scale: f64,
    /// Prior focal length in pixels.
    pub focal0: f64,
}

/// Camera coordinates of a world point (the camera at the origin looking down world -z, y up).
#[inline]
pub fn world_to_cam(p: [f64; 3]) -> [f64; 3] {
    [p[0], -p[1], -p[2]]
}

impl Problem<'_> {
    /// Posed marker positions (world frame) of a parameter vector.
    pub fn markers(&self, p: &[f64]) -> Vec<[f64; 3]> {
        let shape = self.grid.at(p[HEIGHT]);
        let frames = fk(
            &shape.joints,
            &axis_angles(p),
            [p[TRANS], p[TRANS + 1], p[TRANS + 2]],
        );
        self.defs
            .iter()
            .zip(&shape.markers)
            .map(|(d, &rp)| frames.attach(&shape.joints, d.joint, rp))
            .collect()
    }

    /// Pixel position of a world point (None behind the camera).
    pub fn project(&self, p: [f64; 3], focal: f64) -> Option<[f64; 2]> {
        let c = world_to_cam(p);
        if c[2] < 0.05 {
            return None;
        }
        Some([
            focal * c[0] / c[2] + self.obs.width as f64 * 0.5,
            focal * c[1] / c[2] + self.obs.height as f64 * 0.5,
        ])
    }

    /// Writes the residual vector of `p` into `r`.
    pub fn residuals(&self, p: &[f64], r: &mut Vec<f64>) {
        r.clear();
        let focal = p[LOG_FOCAL].exp();
        let pts = self.markers(p);
        for (d, &m) in self.defs.iter().zip(&pts) {
            let Some(o) = self.obs.points.get(d.landmark).copied().flatten() else {
                r.extend([0.0, 0.0]);
                continue;
            };
            let w = (o.weight as f64).sqrt() / self.sigma_px;
            match self.project(m, focal) {
                Some(uv) => r.extend([w * (uv[0] - o.xy[0] as f64), w * (uv[1] - o.xy[1] as f64)]),
                None => r.extend([w * 1e4, w * 1e4]),
            }
        }
        self.world_residuals(&pts, r);
        self.prior_residuals(p, r);
    }

    fn hip_mid(&self, pts: &[[f64; 3]]) -> Option<[f64; 3]> {
        use crate::landmarks::names::{LEFT_HIP, RIGHT_HIP};
        let l = self.defs.iter().position(|d| d.landmark == LEFT_HIP)?;
        let rr = self.defs.iter().position(|d| d.landmark == RIGHT_HIP)?;
        let c = [0, 1, 2].map(|k| 0.5 * (pts[l][k] + pts[rr][k]));
        Some(world_to_cam(c))
    }

    fn world_residuals(&self, pts: &[[f64; 3]], r: &mut Vec<f64>) {
        let Some(world) = &self.obs.world else {
            return;
        };
        let Some(origin) = self.hip_mid(pts) else {
            return;
        };
        for (d, &m) in self.defs.iter().zip(pts) {
            let (Some(wl), Some(o)) = (world.get(d.landmark), self.obs.points.get(d.landmark))
            else {
                r.extend([0.0; 3]);
                continue;
            };
            let w = o.map_or(0.3, |o| 0.3 + 0.7 * o.weight as f64).sqrt() / self.priors.sigma_3d;
            let c = world_to_cam(m);
            for k in 0..3 {
                r.push(w * ((c[k] - origin[k]) - self.world_scale * wl[k] as f64));
            }
        }
    }

    fn prior_residuals(&self, p: &[f64], r: &mut Vec<f64>) {
        let aa = axis_angles(p);
        let pw = self.priors.pose_weight;
        for &j in FIT_BODY.iter() {
            let mean = joint_mean(j);
            let s = joint_sigma(j);
            let lim = joint_limits(j);
            for k in 0..3 {
                r.push(pw * (aa[j][k] - mean[k]) / s[k]);
                let v = aa[j][k];
                let (lo, hi) = (lim[k][0] as f64, lim[k][1] as f64);
                r.push(if v > hi {
                    (v - hi) / 0.02
                } else if v < lo {
                    (lo - v) / 0.02
                } else {
                    0.0
                });
            }
        }
        r.push((p[LOG_FOCAL] - self.focal0.ln()) / self.priors.log_focal_sigma);
        let [hm, hs] = self.priors.height_prior;
        r.push((p[HEIGHT] - hm) / hs);
        let h = p[HEIGHT];
        r.push(if h > 1.0 {
            (h - 1.0) / 0.01
        } else if h < 0.0 {
            -h / 0.01
        } else {
            0.0
        });
    }
}
