//! Seam closing (Eq. 6-7): x~ = x + gamma (Pi_mid(x) - x) with Pi_mid the projection onto the
//! canonical mid-plane x = 0 (the body is mirror-symmetric), for inner-thigh garment Gaussians.
//!
//! Geometry: in the Da-pose the legs are spread by +/-pi/9, so below the crotch each leg's
//! garment Gaussians sit on a tube around the leg's centre line c(y) (hip -> knee -> ankle
//! joints). Inner-thigh Gaussians are those between that centre line and the mid-plane. At each
//! height the leg's inner surface i(y) is measured on the mesh; |x| in [i, c] is mapped linearly
//! onto [0.015 c, c], so the inner surface lands next to the mid-plane, the centre line stays,
//! and the map is monotone on each leg's inner half. Gaussians the backbone already put in the
//! gap (|x| < i, covering it from the photo's silhouette) stay where they are: squeezing them
//! onto [0, 0.015 c] as well (an earlier version) crushed exactly the Gaussians that cover the
//! gap into a sliver at the mid-plane, and the kick tore holes there (`forwardrobe eval
//! continuity`: kick split +38 % vs the baseline, -91 % with them kept; BENCHMARKS.md).
//! That is gamma = 1 - target / |x|,
//! 1 at the seam and falling to 0 at the leg's centre line, times a smooth ramp that is 0 above
//! the crotch and 1 a few centimetres below it. Every Gaussian the map moves also sinks
//! [`SINK_M`] toward the leg centre line's depth ([`SeamGeometry::sink`]).

use crate::canonical::CanonicalBody;

/// SMPL-X joint indices used here (left = +x).
const LEG_JOINTS: [[usize; 3]; 2] = [[1, 4, 7], [2, 5, 8]];
/// Height bin for the inner-extent profile (m).
const BIN: f32 = 0.02;
/// Vertical ramp below the crotch (m).
const RAMP: f32 = 0.04;
/// Where the leg's inner surface lands, as a fraction of the centre line's |x|.
const EPS: f32 = 0.015;
/// How far (m) the closing sinks a moved Gaussian toward the leg centre line's depth. The
/// closing lands the flared skirts' front and back panel Gaussians on the panel nearer the
/// mid-plane, where they blended with its own and smeared its texture; 2 cm behind it they
/// are hidden until the legs part. Measured (BENCHMARKS, "the closing's sink"): Table 3 full
/// PSNR A 19.2594 / 19.3028 / 19.3109 and B 17.4093 / 17.4722 / 17.4846 at 0 / 2 / 3 cm, the
/// kick's split 9.1 / 9.3 / 10.0 % of the baseline's (5 cm: 10.2 %).
pub const SINK_M: f32 = 0.02;

/// The seam geometry of one body and garment.
#[derive(Clone, Debug, PartialEq)]
pub struct SeamGeometry {
    /// Crotch height: the lowest Da-pose vertex on the mid-plane (m).
    pub crotch_y: f32,
    /// Hip, knee, ankle joint positions of the left (+x) and right leg, Da-pose.
    pub legs: [[[f32; 3]; 3]; 2],
    /// Lowest height of the profile bins.
    pub y0: f32,
    /// Inner surface |x| of each leg per height bin (Da-pose mesh; infinite where none).
    pub inner: [Vec<f32>; 2],
}

fn smoothstep(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl SeamGeometry {
    /// Measures the seam geometry of `body` (`means`, the garment centres, are not needed by
    /// the current construction but kept for garment-aware variants).
    pub fn new(body: &CanonicalBody, means: &[[f32; 3]]) -> SeamGeometry {
        let verts = &body.da.vertices;
        let joints = &body.da.kinematics.joints;
        let legs = LEG_JOINTS.map(|js| js.map(|j| joints[j]));
        let hip_y = 0.5 * (legs[0][0][1] + legs[1][0][1]);
        let half_gap = 0.25 * (legs[0][0][0] - legs[1][0][0]).abs().max(0.02);
        // Only vertices the faces use (the model may carry helper vertices).
        let crotch_y = body
            .model
            .faces
            .iter()
            .flatten()
            .map(|&k| verts[k as usize])
            .filter(|v| v[0].abs() < half_gap.min(0.015) && v[1] < hip_y + 0.05)
            .map(|v| v[1])
            .fold(f32::INFINITY, f32::min);
        let crotch_y = if crotch_y.is_finite() {
            crotch_y
        } else {
            hip_y - 0.08
        };
        let y0 = legs[0][2][1].min(legs[1][2][1]) - 0.1;
        let nb = (((crotch_y - y0) / BIN).ceil().max(1.0)) as usize;
        let mut g = SeamGeometry {
            crotch_y,
            legs,
            y0,
            inner: [vec![f32::INFINITY; nb], vec![f32::INFINITY; nb]],
        };
        // Inner surface of each leg per height: the smallest |x| of the leg's mesh vertices.
        for f in &body.model.faces {
            for &k in f {
                let p = verts[k as usize];
                if p[1] >= crotch_y || p[1] < y0 || p[0] == 0.0 {
                    continue;
                }
                let side = if p[0] > 0.0 { 0 } else { 1 };
                let b = (((p[1] - y0) / BIN) as usize).min(nb - 1);
                if p[0].abs() < g.centre_x(side, p[1]) {
                    g.inner[side][b] = g.inner[side][b].min(p[0].abs());
                }
            }
        }
        let _ = means;
        g
    }

    /// The point of the leg centre line on `side` (0 left, 1 right) at height `y` (hip ->
    /// knee -> ankle polyline, clamped to its ends).
    fn centre_point(&self, side: usize, y: f32) -> [f32; 3] {
        let [h, k, a] = self.legs[side];
        let seg = |p: [f32; 3], q: [f32; 3]| {
            let t = if (q[1] - p[1]).abs() > 1e-6 {
                ((y - p[1]) / (q[1] - p[1])).clamp(0.0, 1.0)
            } else {
                0.0
            };
            [0, 1, 2].map(|c| p[c] + t * (q[c] - p[c]))
        };
        if y >= k[1] {
            seg(h, k)
        } else {
            seg(k, a)
        }
    }

    /// |x| of the leg centre line on `side` (0 left, 1 right) at height `y`.
    pub fn centre_x(&self, side: usize, y: f32) -> f32 {
        self.centre_point(side, y)[0].abs()
    }

    /// z (depth) of the leg centre line on `side` (0 left, 1 right) at height `y`.
    pub fn centre_z(&self, side: usize, y: f32) -> f32 {
        self.centre_point(side, y)[2]
    }

    /// `p` moved [`SINK_M`] along z toward the leg centre line's depth (no farther than that
    /// depth): where the closing lands a front or back panel Gaussian, it lies behind the
    /// panel instead of on it.
    pub fn sink(&self, p: [f32; 3]) -> [f32; 3] {
        let side = if p[0] >= 0.0 { 0 } else { 1 };
        let dz = p[2] - self.centre_z(side, p[1]);
        [p[0], p[1], p[2] - dz.signum() * SINK_M.min(dz.abs())]
    }

    /// Inner extent of the garment on `side` at height `y` (infinite where none was seen).
    pub fn inner_x(&self, side: usize, y: f32) -> f32 {
        let nb = self.inner[side].len();
        if y < self.y0 || nb == 0 {
            return f32::INFINITY;
        }
        self.inner[side][(((y - self.y0) / BIN) as usize).min(nb - 1)]
    }

    /// gamma of Eq. 6 for a garment Gaussian at `p` (0 for everything but inner-thigh ones).
    pub fn gamma(&self, p: [f32; 3]) -> f32 {
        self.gamma_and_stretch(p).0
    }

    /// d|x~|/d|x| of the seam map at `p`: how much Eq. 6 stretches the garment across the
    /// legs there (1 where nothing moves). Closing maps the band [i, c] of each leg onto
    /// [EPS c, c], so the inner-thigh Gaussians spread over a wider band (up to ~3x below the
    /// knee); their extent along x must follow or the closed skirt is full of holes.
    pub fn stretch(&self, p: [f32; 3]) -> f32 {
        self.gamma_and_stretch(p).1
    }

    fn gamma_and_stretch(&self, p: [f32; 3]) -> (f32, f32) {
        let ramp = smoothstep((self.crotch_y - p[1]) / RAMP);
        if ramp <= 0.0 || p[1] < self.y0 {
            return (0.0, 1.0);
        }
        let side = if p[0] >= 0.0 { 0 } else { 1 };
        let ax = p[0].abs();
        let c = self.centre_x(side, p[1]);
        let i = self.inner_x(side, p[1]).min(0.95 * c);
        if !(ax < c) || !i.is_finite() || ax <= 0.0 {
            return (0.0, 1.0);
        }
        if ax < i {
            // Already in the gap (the backbone covered it from the photo): left where it is.
            return (0.0, 1.0);
        }
        // [i, c] -> [EPS c, c], linear: monotone and continuous on each leg's inner half.
        let k = (1.0 - EPS) * c / (c - i);
        let (target, slope) = (c * EPS + k * (ax - i), k);
        let g = (1.0 - target / ax).clamp(0.0, 1.0);
        // x~ = (1 - ramp g) x = (1 - ramp) x + ramp target (where g is not clamped).
        let stretch = if g > 0.0 && g < 1.0 {
            (1.0 - ramp) + ramp * slope
        } else {
            1.0 - ramp * g
        };
        (ramp * g, stretch)
    }
}

/// Eq. 6 over all garment centres: the closed centres x~ (others unchanged).
pub fn close_seam(geom: &SeamGeometry, means: &[[f32; 3]]) -> Vec<[f32; 3]> {
    means
        .iter()
        .map(|&p| {
            let g = geom.gamma(p);
            // Pi_mid(p) = (0, y, z).
            [p[0] - g * p[0], p[1], p[2]]
        })
        .collect()
}

/// The Gaussian (rotation wxyz `quat`, `log_scale`) stretched by `k` along the canonical x axis:
/// covariance J Sigma J with J = diag(k, 1, 1), re-factored into a rotation and log-scales
/// (Jacobi eigen-decomposition of the 3x3 covariance). `k = 1` returns the input unchanged.
pub fn stretch_gaussian_x(quat: [f32; 4], log_scale: [f32; 3], k: f32) -> ([f32; 4], [f32; 3]) {
    if k == 1.0 || !k.is_finite() || k <= 0.0 {
        return (quat, log_scale);
    }
    use glam::{DMat3, DQuat, DVec3};
    let q = DQuat::from_xyzw(
        quat[1] as f64,
        quat[2] as f64,
        quat[3] as f64,
        quat[0] as f64,
    )
    .normalize();
    let r = DMat3::from_quat(q);
    let s = DVec3::new(
        (2.0 * log_scale[0] as f64).exp(),
        (2.0 * log_scale[1] as f64).exp(),
        (2.0 * log_scale[2] as f64).exp(),
    );
    let j = DMat3::from_diagonal(DVec3::new(k as f64, 1.0, 1.0));
    let cov = j * r * DMat3::from_diagonal(s) * r.transpose() * j;
    let mut a = [[0.0f64; 3]; 3];
    for (c, row) in a.iter_mut().enumerate() {
        for (l, v) in row.iter_mut().enumerate() {
            *v = cov.col(l)[c];
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0f64]];
    for _ in 0..32 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off < 1e-18 {
            break;
        }
        for (p, qq) in [(0usize, 1usize), (0, 2), (1, 2)] {
            if a[p][qq].abs() < 1e-30 {
                continue;
            }
            let theta = (a[qq][qq] - a[p][p]) / (2.0 * a[p][qq]);
            let sign = if theta >= 0.0 { 1.0 } else { -1.0 };
            let t = sign / (theta.abs() + (theta * theta + 1.0).sqrt());
            let cs = 1.0 / (t * t + 1.0).sqrt();
            let sn = t * cs;
            for row in a.iter_mut() {
                let (x, y) = (row[p], row[qq]);
                row[p] = cs * x - sn * y;
                row[qq] = sn * x + cs * y;
            }
            let (rp, rq) = (a[p], a[qq]);
            for l in 0..3 {
                a[p][l] = cs * rp[l] - sn * rq[l];
                a[qq][l] = sn * rp[l] + cs * rq[l];
            }
            for row in v.iter_mut() {
                let (x, y) = (row[p], row[qq]);
                row[p] = cs * x - sn * y;
                row[qq] = sn * x + cs * y;
            }
        }
    }
    // Columns of v are the eigenvectors; make it a proper rotation.
    let mut m = DMat3::from_cols(
        DVec3::new(v[0][0], v[1][0], v[2][0]),
        DVec3::new(v[0][1], v[1][1], v[2][1]),
        DVec3::new(v[0][2], v[1][2], v[2][2]),
    );
    if m.determinant() < 0.0 {
        m = DMat3::from_cols(m.x_axis, m.y_axis, -m.z_axis);
    }
    let nq = DQuat::from_mat3(&m).normalize();
    let ls = [0, 1, 2].map(|c| (0.5 * a[c][c].max(1e-24).ln()) as f32);
    ([nq.w as f32, nq.x as f32, nq.y as f32, nq.z as f32], ls)
}
