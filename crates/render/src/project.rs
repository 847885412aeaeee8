//! EWA projection of one Gaussian (forward) and its vector-Jacobian product (backward).
//!
//! Conventions (gsplat 1.5 `_fully_fused_projection`): cov3d = R S S R^T with R from the
//! normalised quaternion; cov2d = J W cov3d W^T J^T with J at tx/tz, ty/tz clamped to the
//! enlarged field of view; 0.3 px^2 added to the diagonal; radius per axis
//! ceil(3.33 sqrt(cov2d_ii)); culled when z < 0.01, det <= 0 or the box is off-screen.

use crate::camera::Camera;
use crate::fastmath::exp_f;
use crate::lanes::Real;

/// Near-plane depth below which a Gaussian is culled.
pub const NEAR: f32 = 0.01;
/// Low-pass filter added to the 2D covariance diagonal (px^2).
pub const EPS2D: f32 = 0.3;
/// Alpha below which a splat is skipped at a pixel.
pub const ALPHA_MIN: f32 = 1.0 / 255.0;
/// Alpha clamp.
pub const ALPHA_MAX: f32 = 0.99;
/// A pixel stops when its transmittance would fall to this value or below.
pub const T_MIN: f32 = 1e-4;

/// Per-camera constants of the projection.
#[derive(Clone, Copy, Debug)]
pub struct ProjCam {
    /// World-to-camera rotation, row-major.
    pub rv: [[f32; 3]; 3],
    /// World-to-camera translation.
    pub tv: [f32; 3],
    /// Intrinsics.
    pub fx: f32,
    /// Intrinsics.
    pub fy: f32,
    /// Intrinsics.
    pub cx: f32,
    /// Intrinsics.
    pub cy: f32,
    /// Image size as floats.
    pub w: f32,
    /// Image size as floats.
    pub h: f32,
    /// Clamp limits of tx/tz (negative side, positive side) and ty/tz.
    pub lim: [f32; 4],
    /// Camera centre in world space.
    pub centre: [f32; 3],
}

impl ProjCam {
    /// Precomputes the per-camera constants.
    pub fn new(cam: &Camera) -> ProjCam {
        let (w, h) = (cam.width as f32, cam.height as f32);
        let tfx = 0.5 * w / cam.fx;
        let tfy = 0.5 * h / cam.fy;
        ProjCam {
            rv: cam.rotation(),
            tv: cam.translation(),
            fx: cam.fx,
            fy: cam.fy,
            cx: cam.cx,
            cy: cam.cy,
            w,
            h,
            lim: [
                cam.cx / cam.fx + 0.3 * tfx,
                (w - cam.cx) / cam.fx + 0.3 * tfx,
                cam.cy / cam.fy + 0.3 * tfy,
                (h - cam.cy) / cam.fy + 0.3 * tfy,
            ],
            centre: cam.centre(),
        }
    }
}

type M3<T = f32> = [[T; 3]; 3];

#[inline(always)]
fn mat_rot<T: Real>(q: [T; 4]) -> M3<T> {
    let [w, x, y, z] = q;
    let (one, two) = (T::splat(1.0), T::splat(2.0));
    [
        [
            one - two * (y * y + z * z),
            two * (x * y - w * z),
            two * (x * z + w * y),
        ],
        [
            two * (x * y + w * z),
            one - two * (x * x + z * z),
            two * (y * z - w * x),
        ],
        [
            two * (x * z - w * y),
            two * (y * z + w * x),
            one - two * (x * x + y * y),
        ],
    ]
}

#[inline(always)]
fn mm<T: Real>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    let mut c = [[T::splat(0.0); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

#[inline(always)]
fn mt<T: Real>(a: &M3<T>) -> M3<T> {
    let mut c = [[T::splat(0.0); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[j][i];
        }
    }
    c
}

#[inline(always)]
fn mv<T: Real>(a: &M3<T>, v: [T; 3]) -> [T; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// Intermediates of the projection of one Gaussian, shared by forward and backward.
#[derive(Clone, Copy, Debug)]
pub struct Geo {
    qn: [f32; 4],
    qlen: f32,
    r: M3,
    s: [f32; 3],
    /// Camera-space centre.
    pub t: [f32; 3],
    txc: f32,
    tyc: f32,
    clamped: [bool; 2],
    wcov: M3,
    /// 2D covariance (c00, c01, c11) including the low-pass term.
    pub cov2d: [f32; 3],
    det: f32,
    /// Projected centre in pixels.
    pub xy: [f32; 2],
    /// Inverse 2D covariance (a, b, c).
    pub conic: [f32; 3],
    /// Screen radius per axis (3.33 sigma, rounded up).
    pub radii: [i32; 2],
}

/// Projects one Gaussian. `None` when it is culled or its parameters are not usable
/// (non-finite values, zero quaternion, overflowing scales).
#[inline]
pub fn geometry(pc: &ProjCam, mean: [f32; 3], quat: [f32; 4], log_scale: [f32; 3]) -> Option<Geo> {
    let s = [
        exp_f(log_scale[0]),
        exp_f(log_scale[1]),
        exp_f(log_scale[2]),
    ];
    let (g, ok) = geometry_core(pc, mean, quat, s);
    ok.then_some(g)
}

/// [`geometry`] from the scales `s = exp(log_scale)`, without branches ([`geometry_lanes`] on
/// one lane); the flag says whether the Gaussian is kept.
#[inline(always)]
pub(crate) fn geometry_core(
    pc: &ProjCam,
    mean: [f32; 3],
    quat: [f32; 4],
    s: [f32; 3],
) -> (Geo, bool) {
    let g = geometry_lanes(pc, mean, quat, s);
    let geo = Geo {
        qn: g.qn,
        qlen: g.qlen,
        r: g.r,
        s,
        t: g.t,
        txc: g.txc,
        tyc: g.tyc,
        clamped: g.clamped,
        wcov: g.wcov,
        cov2d: g.cov2d,
        det: g.det,
        xy: g.xy,
        conic: g.conic,
        radii: [g.rx.min(1e9) as i32, g.ry.min(1e9) as i32],
    };
    (geo, g.ok)
}

/// [`Geo`] over [`Real`] lanes, with the radii still as floats and the keep flag.
#[derive(Clone, Copy)]
pub(crate) struct GeoLanes<T: Real> {
    qn: [T; 4],
    qlen: T,
    r: M3<T>,
    /// Camera-space centre.
    pub t: [T; 3],
    txc: T,
    tyc: T,
    clamped: [T::Mask; 2],
    wcov: M3<T>,
    /// 2D covariance (c00, c01, c11) including the low-pass term.
    pub cov2d: [T; 3],
    det: T,
    /// Projected centre in pixels.
    pub xy: [T; 2],
    /// Inverse 2D covariance (a, b, c).
    pub conic: [T; 3],
    /// Unrounded-to-integer radii ceil(3.33 sigma).
    pub rx: T,
    /// See `rx`.
    pub ry: T,
    /// Kept (not culled, all values usable).
    pub ok: T::Mask,
}

/// The projection of [`geometry`] as straight-line code over `T` (one Gaussian for `f32`,
/// eight for [`crate::lanes::F8`]; the same operations either way).
#[inline(always)]
pub(crate) fn geometry_lanes<T: Real>(
    pc: &ProjCam,
    mean: [T; 3],
    quat: [T; 4],
    s: [T; 3],
) -> GeoLanes<T> {
    let c = T::splat;
    let rv: M3<T> = pc.rv.map(|row| row.map(c));
    let t = mv(&rv, mean);
    let t = [t[0] + c(pc.tv[0]), t[1] + c(pc.tv[1]), t[2] + c(pc.tv[2])];
    let tz = t[2];
    // `x >= y` is false for NaN, so NaN never passes.
    let mut ok = tz.ge(c(NEAR)) & t[0].finite() & t[1].finite() & tz.finite();
    let qlen =
        (quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3]).sqrt();
    ok = ok & qlen.gt(c(1e-12)) & qlen.finite();
    let qn = [
        quat[0] / qlen,
        quat[1] / qlen,
        quat[2] / qlen,
        quat[3] / qlen,
    ];
    ok = ok & s[0].finite() & s[1].finite() & s[2].finite();
    let r = mat_rot(qn);
    let mut m = r;
    for row in m.iter_mut() {
        for j in 0..3 {
            row[j] = row[j] * s[j];
        }
    }
    let cov = mm(&m, &mt(&m));
    let wcov = mm(&mm(&rv, &cov), &mt(&rv));
    let ux = t[0] / tz;
    let uy = t[1] / tz;
    // `f32::clamp`'s operations (NaN passes through).
    let clamp = |v: T, lo: f32, hi: f32| {
        let v = T::select(v.lt(c(lo)), c(lo), v);
        T::select(v.gt(c(hi)), c(hi), v)
    };
    let cux = clamp(ux, -pc.lim[0], pc.lim[1]);
    let cuy = clamp(uy, -pc.lim[2], pc.lim[3]);
    let clamped = [cux.ne(ux), cuy.ne(uy)];
    let txc = tz * cux;
    let tyc = tz * cuy;
    let j0 = [c(pc.fx) / tz, c(0.0), c(-pc.fx) * txc / (tz * tz)];
    let j1 = [c(0.0), c(pc.fy) / tz, c(-pc.fy) * tyc / (tz * tz)];
    let wj0 = mv(&wcov, j0);
    let wj1 = mv(&wcov, j1);
    let dot = |a: [T; 3], b: [T; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let c00 = dot(j0, wj0) + c(EPS2D);
    let c01 = dot(j0, wj1);
    let c11 = dot(j1, wj1) + c(EPS2D);
    let det = c00 * c11 - c01 * c01;
    ok = ok & det.gt(c(0.0)) & det.finite();
    let xy = [
        c(pc.fx) * t[0] / tz + c(pc.cx),
        c(pc.fy) * t[1] / tz + c(pc.cy),
    ];
    let conic = [c11 / det, -c01 / det, c00 / det];
    let rx = (c(3.33) * c00.sqrt()).ceil();
    let ry = (c(3.33) * c11.sqrt()).ceil();
    ok = ok & xy[0].finite() & xy[1].finite() & rx.finite() & ry.finite();
    ok = ok & conic[0].finite() & conic[1].finite() & conic[2].finite();
    ok = ok & (xy[0] + rx).gt(c(0.0)) & (xy[0] - rx).lt(c(pc.w));
    ok = ok & (xy[1] + ry).gt(c(0.0)) & (xy[1] - ry).lt(c(pc.h));
    GeoLanes {
        qn,
        qlen,
        r,
        t,
        txc,
        tyc,
        clamped,
        wcov,
        cov2d: [c00, c01, c11],
        det,
        xy,
        conic,
        rx,
        ry,
        ok,
    }
}

/// Gradients of one Gaussian's stored geometry parameters.
#[derive(Clone, Copy, Debug, Default)]
pub struct GeoGrad {
    /// dL/dmean (through projection only).
    pub mean: [f32; 3],
    /// dL/dquat (raw, through normalisation).
    pub quat: [f32; 4],
    /// dL/dlog_scale.
    pub log_scale: [f32; 3],
}

/// Vector-Jacobian product of [`geometry`]: from dL/dxy and dL/dconic to the stored parameters.
#[inline]
pub fn geometry_vjp(pc: &ProjCam, g: &Geo, v_xy: [f32; 2], v_conic: [f32; 3]) -> GeoGrad {
    let gl = GeoLanes {
        qn: g.qn,
        qlen: g.qlen,
        r: g.r,
        t: g.t,
        txc: g.txc,
        tyc: g.tyc,
        clamped: g.clamped,
        wcov: g.wcov,
        cov2d: g.cov2d,
        det: g.det,
        xy: g.xy,
        conic: g.conic,
        rx: 0.0,
        ry: 0.0,
        ok: true,
    };
    let (mean, quat, log_scale) = geometry_vjp_lanes(pc, &gl, g.s, v_xy, v_conic);
    GeoGrad {
        mean,
        quat,
        log_scale,
    }
}

/// [`geometry_vjp`] over [`Real`] lanes (the same operations, in the same order), from the
/// projection's intermediates and the scales `s`: dL/dmean, dL/dquat, dL/dlog_scale.
#[allow(clippy::needless_range_loop)] // index loops mirror the matrix formulas
#[allow(clippy::type_complexity)]
#[inline(always)]
pub(crate) fn geometry_vjp_lanes<T: Real>(
    pc: &ProjCam,
    g: &GeoLanes<T>,
    s: [T; 3],
    v_xy: [T; 2],
    v_conic: [T; 3],
) -> ([T; 3], [T; 4], [T; 3]) {
    let c = T::splat;
    let [c00, c01, c11] = g.cov2d;
    let id = c(1.0) / g.det;
    let id2 = id * id;
    let [va, vb, vc] = v_conic;
    // conic = (c11, -c01, c00) / det
    let v00 = va * (-c11 * c11 * id2) + vb * (c01 * c11 * id2) + vc * (id - c00 * c11 * id2);
    let v11 = va * (id - c11 * c00 * id2) + vb * (c01 * c00 * id2) + vc * (-c00 * c00 * id2);
    let v01 = va * (c(2.0) * c11 * c01 * id2)
        + vb * (-id - c(2.0) * c01 * c01 * id2)
        + vc * (c(2.0) * c00 * c01 * id2);
    let tz = g.t[2];
    let (fx, fy) = (pc.fx, pc.fy);
    let j0 = [c(fx) / tz, c(0.0), c(-fx) * g.txc / (tz * tz)];
    let j1 = [c(0.0), c(fy) / tz, c(-fy) * g.tyc / (tz * tz)];
    let wj0 = mv(&g.wcov, j0);
    let wj1 = mv(&g.wcov, j1);
    // c00 = j0 W j0, c01 = j0 W j1, c11 = j1 W j1
    let mut vj0 = [c(0.0); 3];
    let mut vj1 = [c(0.0); 3];
    for i in 0..3 {
        vj0[i] = c(2.0) * v00 * wj0[i] + v01 * wj1[i];
        vj1[i] = v01 * wj0[i] + c(2.0) * v11 * wj1[i];
    }
    let mut vw = [[c(0.0); 3]; 3];
    for (i, row) in vw.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = v00 * j0[i] * j0[k] + v01 * j0[i] * j1[k] + v11 * j1[i] * j1[k];
        }
    }
    // camera-space mean
    let mut vt = [c(0.0); 3];
    vt[0] = vt[0] + c(fx) / tz * v_xy[0];
    vt[1] = vt[1] + c(fy) / tz * v_xy[1];
    vt[2] = vt[2] + -(c(fx) * g.t[0] * v_xy[0] + c(fy) * g.t[1] * v_xy[1]) / (tz * tz);
    let tz2 = tz * tz;
    let tz3 = tz2 * tz;
    vt[2] = vt[2]
        + (c(-fx) / tz2 * vj0[0] - c(fy) / tz2 * vj1[1]
            + c(2.0 * fx) * g.txc / tz3 * vj0[2]
            + c(2.0 * fy) * g.tyc / tz3 * vj1[2]);
    let v_txc = c(-fx) / tz2 * vj0[2];
    let v_tyc = c(-fy) / tz2 * vj1[2];
    // Clamped: through tz; else through tx (selects keep the untouched sum as it was).
    vt[2] = T::select(g.clamped[0], vt[2] + v_txc * (g.txc / tz), vt[2]);
    vt[0] = T::select(g.clamped[0], vt[0], vt[0] + v_txc);
    vt[2] = T::select(g.clamped[1], vt[2] + v_tyc * (g.tyc / tz), vt[2]);
    vt[1] = T::select(g.clamped[1], vt[1], vt[1] + v_tyc);
    let rv: M3<T> = pc.rv.map(|row| row.map(c));
    let rvt = mt(&rv);
    let v_mean = mv(&rvt, vt);
    // W = Rv cov Rv^T  =>  v_cov = Rv^T vW Rv
    let vcov = mm(&mm(&rvt, &vw), &rv);
    // cov = M M^T, M = R diag(s)  =>  v_M = (vcov + vcov^T) M
    let mut vr = [[c(0.0); 3]; 3];
    let mut vs = [c(0.0); 3];
    for i in 0..3 {
        for j in 0..3 {
            let mut acc = c(0.0);
            for k in 0..3 {
                acc = acc + (vcov[i][k] + vcov[k][i]) * g.r[k][j] * s[j];
            }
            // acc = v_M[i][j]
            vr[i][j] = acc * s[j];
            vs[j] = vs[j] + acc * g.r[i][j];
        }
    }
    let [w, x, y, z] = g.qn;
    let two = c(2.0);
    let gq = [
        two * (-z * vr[0][1] + y * vr[0][2] + z * vr[1][0] - x * vr[1][2] - y * vr[2][0]
            + x * vr[2][1]),
        two * (y * vr[0][1] + z * vr[0][2] + y * vr[1][0] - two * x * vr[1][1] - w * vr[1][2]
            + z * vr[2][0]
            + w * vr[2][1]
            - two * x * vr[2][2]),
        two * (-two * y * vr[0][0] + x * vr[0][1] + w * vr[0][2] + x * vr[1][0] + z * vr[1][2]
            - w * vr[2][0]
            + z * vr[2][1]
            - two * y * vr[2][2]),
        two * (-two * z * vr[0][0] - w * vr[0][1] + x * vr[0][2] + w * vr[1][0]
            - two * z * vr[1][1]
            + y * vr[1][2]
            + x * vr[2][0]
            + y * vr[2][1]),
    ];
    let dq = gq[0] * w + gq[1] * x + gq[2] * y + gq[3] * z;
    let il = c(1.0) / g.qlen;
    let quat = [
        (gq[0] - w * dq) * il,
        (gq[1] - x * dq) * il,
        (gq[2] - y * dq) * il,
        (gq[3] - z * dq) * il,
    ];
    (v_mean, quat, [vs[0] * s[0], vs[1] * s[1], vs[2] * s[2]])
}
