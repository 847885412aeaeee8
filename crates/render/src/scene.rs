//! Test and benchmark scenes: a procedural humanoid mesh, area-weighted surface
//! sampling of any triangle mesh into Gaussians, and a camera framing a standing body.

use glam::{Mat3, Quat, Vec3};

use crate::camera::Camera;
use crate::cloud::{logit, GaussianCloud};
use crate::error::{RenderError, Result};

pub use common::SplitMix64;

/// Appends a UV ellipsoid with centre `c`, semi-axes `r` along the columns of `rot`.
fn add_ellipsoid(v: &mut Vec<[f32; 3]>, f: &mut Vec<[u32; 3]>, c: Vec3, r: Vec3, rot: Mat3) {
    let (nu, nv) = (24u32, 16u32);
    let base = v.len() as u32;
    for j in 0..=nv {
        let th = std::f32::consts::PI * j as f32 / nv as f32;
        for i in 0..nu {
            let ph = 2.0 * std::f32::consts::PI * i as f32 / nu as f32;
            let p = Vec3::new(
                th.sin() * ph.cos() * r.x,
                th.cos() * r.y,
                th.sin() * ph.sin() * r.z,
            );
            v.push((c + rot * p).to_array());
        }
    }
    for j in 0..nv {
        for i in 0..nu {
            let a = base + j * nu + i;
            let b = base + j * nu + (i + 1) % nu;
            let c2 = a + nu;
            let d = b + nu;
            f.push([a, c2, b]);
            f.push([b, c2, d]);
        }
    }
}

/// Ellipsoid whose long (y) axis spans `a` to `b`, with radius `rad` across.
fn add_limb(v: &mut Vec<[f32; 3]>, f: &mut Vec<[u32; 3]>, a: Vec3, b: Vec3, rad: f32) {
    let axis = b - a;
    let len = axis.length();
    let y = axis / len;
    let rot = Mat3::from_quat(Quat::from_rotation_arc(Vec3::Y, y));
    add_ellipsoid(
        v,
        f,
        (a + b) * 0.5,
        Vec3::new(rad, len * 0.5 + rad * 0.6, rad),
        rot,
    );
}

/// A crude 1.7 m humanoid (y up, feet at y = 0, facing +z, x = body's left) made of ellipsoids.
pub fn procedural_humanoid() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let (mut v, mut f) = (Vec::new(), Vec::new());
    let e = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    add_ellipsoid(
        &mut v,
        &mut f,
        e(0.0, 1.58, 0.0),
        e(0.085, 0.115, 0.1),
        Mat3::IDENTITY,
    );
    add_limb(&mut v, &mut f, e(0.0, 1.40, 0.0), e(0.0, 1.50, 0.0), 0.05);
    add_ellipsoid(
        &mut v,
        &mut f,
        e(0.0, 1.18, 0.0),
        e(0.17, 0.26, 0.11),
        Mat3::IDENTITY,
    );
    add_ellipsoid(
        &mut v,
        &mut f,
        e(0.0, 0.93, 0.0),
        e(0.16, 0.12, 0.11),
        Mat3::IDENTITY,
    );
    for s in [-1.0f32, 1.0] {
        add_limb(
            &mut v,
            &mut f,
            e(s * 0.19, 1.38, 0.0),
            e(s * 0.30, 1.12, 0.0),
            0.05,
        );
        add_limb(
            &mut v,
            &mut f,
            e(s * 0.30, 1.12, 0.0),
            e(s * 0.37, 0.88, 0.02),
            0.04,
        );
        add_ellipsoid(
            &mut v,
            &mut f,
            e(s * 0.385, 0.80, 0.02),
            e(0.03, 0.07, 0.045),
            Mat3::IDENTITY,
        );
        add_limb(
            &mut v,
            &mut f,
            e(s * 0.095, 0.88, 0.0),
            e(s * 0.105, 0.48, 0.0),
            0.075,
        );
        add_limb(
            &mut v,
            &mut f,
            e(s * 0.105, 0.48, 0.0),
            e(s * 0.11, 0.09, -0.01),
            0.055,
        );
        add_ellipsoid(
            &mut v,
            &mut f,
            e(s * 0.11, 0.04, 0.05),
            e(0.045, 0.04, 0.12),
            Mat3::IDENTITY,
        );
    }
    (v, f)
}

/// Samples `n` Gaussians on a triangle mesh (area-weighted, seeded): flat along the surface with
/// tangent scales 3-15 mm, SH degree 3 with a colour by height (skin, shirt, trousers, shoes).
pub fn sample_surface_cloud(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    n: usize,
    seed: u64,
) -> Result<GaussianCloud> {
    let mut cdf = Vec::with_capacity(faces.len());
    let mut total = 0.0f64;
    for (fi, f) in faces.iter().enumerate() {
        let p = f.map(|i| vertices.get(i as usize).map(|v| Vec3::from(*v)));
        let [Some(a), Some(b), Some(c)] = p else {
            return Err(RenderError::Invalid(format!(
                "sample_surface_cloud: face {fi} has a vertex index >= {}",
                vertices.len()
            )));
        };
        total += 0.5 * (b - a).cross(c - a).length() as f64;
        cdf.push(total);
    }
    if !(total > 0.0) {
        return Err(RenderError::Invalid(
            "sample_surface_cloud: mesh has zero area".into(),
        ));
    }
    let mut rng = SplitMix64(seed);
    let mut cloud = GaussianCloud::new(3);
    let mut sh = [0.0f32; 48];
    for _ in 0..n {
        let u = rng.next_f32() as f64 * total;
        let fi = cdf.partition_point(|&c| c < u).min(faces.len() - 1);
        let [a, b, c] = faces[fi].map(|i| Vec3::from(vertices[i as usize]));
        let (mut r1, mut r2) = (rng.next_f32(), rng.next_f32());
        if r1 + r2 > 1.0 {
            r1 = 1.0 - r1;
            r2 = 1.0 - r2;
        }
        let p = a + (b - a) * r1 + (c - a) * r2;
        let nrm = (b - a).cross(c - a).normalize_or_zero();
        let t1 = (b - a).normalize_or_zero();
        let ang = rng.range(0.0, std::f32::consts::TAU);
        let t2 = nrm.cross(t1);
        let (u1, u2) = (
            t1 * ang.cos() + t2 * ang.sin(),
            -t1 * ang.sin() + t2 * ang.cos(),
        );
        let q = Quat::from_mat3(&Mat3::from_cols(u1, u2, nrm)).normalize();
        let s1 = rng.range(0.003, 0.015);
        let s2 = rng.range(0.003, 0.015);
        let base = if p.y > 1.47 {
            [0.85, 0.65, 0.52]
        } else if p.y > 0.9 && p.x.abs() < 0.33 {
            [0.2, 0.35, 0.75]
        } else if p.y > 0.9 {
            [0.85, 0.65, 0.52]
        } else if p.y > 0.1 {
            [0.25, 0.22, 0.2]
        } else {
            [0.55, 0.1, 0.1]
        };
        for (j, v) in sh.iter_mut().enumerate() {
            *v = if j < 3 {
                (base[j] + 0.04 * rng.irwin_hall_normal() - 0.5) / crate::SH_C0
            } else {
                0.02 * rng.irwin_hall_normal()
            };
        }
        cloud.push(
            p.to_array(),
            [q.w, q.x, q.y, q.z],
            [s1.ln(), s2.ln(), 0.001f32.ln()],
            logit(rng.range(0.75, 0.98)),
            &sh,
        )?;
    }
    Ok(cloud)
}

/// A camera on +z looking at a standing 1.7 m body (feet at y = 0) and framing all of it.
pub fn front_camera(width: u32, height: u32) -> Result<Camera> {
    let dist = 3.0f32;
    // 2.0 m of vertical field at the body's distance.
    let f = height as f32 * dist / 2.0;
    Camera::look_at(
        [0.0, 0.85, dist],
        [0.0, 0.85, 0.0],
        [0.0, 1.0, 0.0],
        width,
        height,
        f,
        f,
    )
}
