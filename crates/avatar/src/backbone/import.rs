//! The import backbone: a 3DGS PLY made elsewhere (e.g. LHM's export) plus the pose it was
//! made in. Each Gaussian is anchored at the nearest point of the body surface posed to that
//! pose, takes the skin weights of its anchor, and is brought into the Da-pose canonical by
//! the inverse of its own blended LBS transform (centre and rotation). Scales, opacity and SH
//! are kept (higher SH bands are not rotated with the pose: a small error for posed imports).

use std::path::Path;

use glam::{Mat3, Quat, Vec3};
use rayon::prelude::*;
use render::GaussianCloud;

use super::visibility::{project_all, visible};
use super::{StaticAvatar, StaticBackbone, StaticInput};
use crate::canonical::CanonicalBody;
use crate::error::{AvatarError, Result};
use crate::gaussians::{orthonormal, AvatarGaussians};
use crate::imaging::Projector;
use body::surface::SurfacePoint;
use common::grid::PointGrid;

/// An imported static avatar: its Gaussians (posed) and the pose they were made in.
#[derive(Clone, Debug)]
pub struct ImportBackbone {
    /// The 3DGS cloud as read.
    pub cloud: GaussianCloud,
    /// The pose the cloud was made in.
    pub pose: body::Pose,
    /// Gaussians farther than this from the posed body surface are refused (metres).
    pub max_distance: f32,
    /// Where the cloud came from (error messages).
    pub source: String,
}

impl ImportBackbone {
    /// Reads a 3DGS PLY (missing properties are reported by the PLY reader, naming the file).
    pub fn from_ply(path: &Path, pose: body::Pose) -> Result<Self> {
        let cloud = render::read_ply(path)?;
        if cloud.is_empty() {
            return Err(AvatarError::format(path, "the PLY holds no Gaussians"));
        }
        Ok(ImportBackbone {
            cloud,
            pose,
            max_distance: 0.3,
            source: path.display().to_string(),
        })
    }
}

/// Closest point of triangle (a, b, c) to p, as barycentrics (Ericson's region test).
pub fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [f32; 3] {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    [1.0 - v - w, v, w]
}

/// Anchors every point of `pts` at the nearest point of the mesh (`vertices`, `faces`);
/// returns the anchors and the distances.
pub fn nearest_surface(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    pts: &[[f32; 3]],
) -> Vec<(SurfacePoint, f32)> {
    let centroids: Vec<[f32; 3]> = faces
        .iter()
        .map(|f| {
            let s = f
                .iter()
                .fold(Vec3::ZERO, |acc, &v| acc + Vec3::from(vertices[v as usize]));
            (s / 3.0).to_array()
        })
        .collect();
    let cell = 0.03;
    let grid = PointGrid::new(&centroids, cell, |_| true);
    let tri = |f: usize| {
        let [a, b, c] = faces[f];
        (
            Vec3::from(vertices[a as usize]),
            Vec3::from(vertices[b as usize]),
            Vec3::from(vertices[c as usize]),
        )
    };
    pts.par_iter()
        .with_min_len(1024)
        .map(|&p| {
            let pv = Vec3::from(p);
            let mut best = (u32::MAX, [1.0, 0.0, 0.0], f32::INFINITY);
            let test = |best: &mut (u32, [f32; 3], f32), f: usize| {
                let (a, b, c) = tri(f);
                let bc = closest_on_triangle(pv, a, b, c);
                let q = a * bc[0] + b * bc[1] + c * bc[2];
                let d = q.distance_squared(pv);
                if d < best.2 || (d == best.2 && (f as u32) < best.0) {
                    *best = (f as u32, bc, d);
                }
            };
            grid.for_near(p, 1, |f| test(&mut best, f));
            if best.0 == u32::MAX {
                // Far from the body: the nearest centroid's neighbourhood.
                if let Some((f, _)) = grid.nearest(&centroids, p, 64, |_| true) {
                    let c = centroids[f];
                    grid.for_near(c, 1, |f| test(&mut best, f));
                }
            }
            (
                SurfacePoint {
                    face: best.0.min(faces.len().saturating_sub(1) as u32),
                    bary: best.1,
                },
                best.2.sqrt(),
            )
        })
        .collect()
}

impl ImportBackbone {
    /// The canonical Gaussians (no visibility).
    pub fn canonical(&self, body: &CanonicalBody) -> Result<AvatarGaussians> {
        self.cloud.validate()?;
        crate::canonical::check_pose(&self.pose)?;
        let n = self.cloud.len();
        if n == 0 {
            return Err(AvatarError::Invalid(format!(
                "{}: the cloud holds no Gaussians",
                self.source
            )));
        }
        let model = body.model;
        let transforms = body.transforms_to(&self.pose)?;
        let posed_mesh = body.posed_mesh(&transforms)?;
        let anchors = nearest_surface(&posed_mesh, &model.faces, &self.cloud.means);
        let far = anchors
            .iter()
            .filter(|a| !(a.1 <= self.max_distance))
            .count();
        if far * 2 > n {
            return Err(AvatarError::Invalid(format!(
                "{}: {far} of {n} Gaussians lie more than {} m from the body posed to the given \
                 pose; are the PLY and the pose/shape from the same reconstruction (same units \
                 and world frame)?",
                self.source, self.max_distance
            )));
        }
        let pts: Vec<SurfacePoint> = anchors.iter().map(|a| a.0).collect();
        let skin = body::surface::surface_weights(&model.skin, &model.faces, &pts);
        // Blended transform per Gaussian: frames A_i and translations b_i = LBS(0).
        let zeros = vec![[0.0f32; 3]; n];
        let mut b = vec![[0.0f32; 3]; n];
        let mut frames = vec![[0.0f32; 9]; n];
        body::lbs::skin_points_and_frames(&transforms, &zeros, &skin, &mut b, &mut frames)?;
        let per: Vec<([f32; 3], [f32; 4])> = (0..n)
            .into_par_iter()
            .with_min_len(1024)
            .map(|i| {
                let a = Mat3::from_cols_array(&frames[i]).transpose();
                let inv = if a.determinant().abs() > 1e-8 {
                    a.inverse()
                } else {
                    Mat3::IDENTITY
                };
                let xc = inv * (Vec3::from(self.cloud.means[i]) - Vec3::from(b[i]));
                let q = Vec3::from(body.position(&pts[i]));
                let r = Quat::from_mat3(&orthonormal(&frames[i]));
                let qp = self.cloud.quats[i];
                let qp = Quat::from_xyzw(qp[1], qp[2], qp[3], qp[0]).normalize();
                let qc = (r.inverse() * qp).normalize();
                ((xc - q).to_array(), [qc.w, qc.x, qc.y, qc.z])
            })
            .collect();
        let g = AvatarGaussians {
            anchor_face: pts.iter().map(|p| p.face).collect(),
            anchor_bary: pts.iter().map(|p| p.bary).collect(),
            offsets: per.iter().map(|p| p.0).collect(),
            quats: per.iter().map(|p| p.1).collect(),
            log_scales: self.cloud.log_scales.clone(),
            logit_opacities: self.cloud.logit_opacities.clone(),
            sh: self.cloud.sh.clone(),
            sh_degree: self.cloud.sh_degree,
            skin,
            features: Vec::new(),
            feature_dim: 0,
        };
        g.validate()
            .map_err(|e| AvatarError::Invalid(format!("{}: {e}", self.source)))?;
        Ok(g)
    }
}

impl StaticBackbone for ImportBackbone {
    /// Anchors the cloud; visibility is that of the posed (theta_0) centres in the photo's
    /// mesh z-buffer and person mask.
    fn build(&self, body: &CanonicalBody, input: &StaticInput) -> Result<StaticAvatar> {
        let t = std::time::Instant::now();
        super::projective::check_input(input)?;
        let g = self.canonical(body)?;
        let t_anchor = t.elapsed().as_secs_f64();
        let transforms = body.transforms_to(input.pose0)?;
        let (posed, _) = g.posed_cloud(body, &transforms)?;
        let mesh = body.posed_mesh(&transforms)?;
        let raster = render::rasterize_mesh(&mesh, &body.model.faces, input.camera)?;
        let proj = Projector::new(input.camera);
        let uvz = project_all(&proj, &posed.means);
        let mut vis = visible(&raster, &uvz);
        for (v, p) in vis.iter_mut().zip(&uvz) {
            *v = *v
                && proj
                    .pixel(p[0], p[1])
                    .is_some_and(|k| input.person_mask[k] >= 0.5);
        }
        Ok(StaticAvatar {
            gaussians: g,
            visible: vis,
            timings: vec![
                ("anchor + LBS inverse".into(), t_anchor),
                ("visibility".into(), t.elapsed().as_secs_f64() - t_anchor),
            ],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::{sample_canonical, SampleOptions};

    fn pose() -> body::Pose {
        let mut p = body::Pose::rest();
        // Bend the left elbow and turn the body a little, with a root translation.
        p.axis_angle[18] = [0.0, -0.8, 0.0];
        p.axis_angle[0] = [0.0, 0.4, 0.0];
        p.translation = [0.1, 0.0, 2.0];
        p
    }

    #[test]
    fn posed_ply_comes_back_to_the_canonical() {
        let model = body::builtin::builtin().unwrap();
        let body = CanonicalBody::new(model, &body::ShapeParams::default()).unwrap();
        let mut g = sample_canonical(
            &body,
            &SampleOptions {
                count: 3000,
                ..Default::default()
            },
        )
        .unwrap();
        // Small offsets along the normal, as a backbone would fit.
        for i in 0..g.len() {
            let n = body.normal(&g.anchor(i));
            let l = 0.01 * (i % 3) as f32;
            g.offsets[i] = n.map(|c| c * l);
        }
        let p = pose();
        let (cloud, _) = g
            .posed_cloud(&body, &body.transforms_to(&p).unwrap())
            .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lhm.ply");
        render::write_ply(&path, &cloud).unwrap();
        let imp = ImportBackbone::from_ply(&path, p.clone()).unwrap();
        let back = imp.canonical(&body).unwrap();
        let (a, b) = (g.canonical_means(&body), back.canonical_means(&body));
        let err: Vec<f32> = a
            .iter()
            .zip(&b)
            .map(|(x, y)| Vec3::from(*x).distance(Vec3::from(*y)))
            .collect();
        let mean = err.iter().sum::<f32>() / err.len() as f32;
        let within = err.iter().filter(|&&e| e < 0.01).count() as f32 / err.len() as f32;
        eprintln!("import: mean {mean} m, within 1 cm {within}");
        assert!(
            mean < 0.002 && within > 0.99,
            "mean {mean}, within 1 cm {within}"
        );
        // Posing the import again gives the PLY back.
        let (again, _) = back
            .posed_cloud(&body, &body.transforms_to(&p).unwrap())
            .unwrap();
        let worst = again
            .means
            .iter()
            .zip(&cloud.means)
            .map(|(x, y)| Vec3::from(*x).distance(Vec3::from(*y)))
            .fold(0.0f32, f32::max);
        assert!(worst < 0.02, "re-posed centres off by {worst} m");
        assert_eq!(back.sh, cloud.sh);
    }

    #[test]
    fn ply_without_gaussian_properties_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("points.ply");
        let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 1\n\
property float x\nproperty float y\nproperty float z\nend_header\n"
            .to_vec();
        bytes.extend_from_slice(&[0u8; 12]);
        std::fs::write(&path, bytes).unwrap();
        let e = ImportBackbone::from_ply(&path, pose())
            .unwrap_err()
            .to_string();
        assert!(e.contains("points.ply"), "{e}");
        assert!(
            e.contains("opacity") || e.contains("scale") || e.contains("f_dc"),
            "{e}"
        );
        // A cloud far from the body (wrong units or frame) is refused too.
        let mut c = GaussianCloud {
            means: vec![[100.0, 0.0, 0.0]; 4],
            quats: vec![[1.0, 0.0, 0.0, 0.0]; 4],
            log_scales: vec![[-4.0; 3]; 4],
            logit_opacities: vec![0.0; 4],
            sh: vec![0.0; 12],
            sh_degree: 0,
        };
        let far = dir.path().join("far.ply");
        render::write_ply(&far, &c).unwrap();
        let model = body::builtin::builtin().unwrap();
        let body = CanonicalBody::new(model, &body::ShapeParams::default()).unwrap();
        let e = ImportBackbone::from_ply(&far, pose())
            .unwrap()
            .canonical(&body)
            .unwrap_err()
            .to_string();
        assert!(e.contains("far.ply") && e.contains("from the body"), "{e}");
        c.means.clear();
    }
}
