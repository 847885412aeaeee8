//! The subject as Gaussians: flat splats on the body surface (posed by LBS)
//! and on the simulated garment mesh, with per-point albedo, garment/body
//! label and canonical positions; per frame they are shaded (Lambert from a
//! fixed light plus contact/occlusion darkening near the other layer).

use crate::canonical::SubjectBody;
use crate::error::Result;
use crate::garment::GarmentMesh;
use crate::spec::SubjectSpec;
use crate::vec3::{cross, dot, normalize, scale, sub, vertex_normals};
use body::kinematics::Kinematics;
use body::surface::{sample_surface, surface_position, surface_weights, SurfacePoint};
use body::SkinWeights;
use common::grid::PointGrid;
use glam::{Mat3, Quat, Vec3};
use rayon::prelude::*;
use render::GaussianCloud;

/// Direction toward the fixed light (world, unit).
pub const LIGHT: [f32; 3] = [0.38, 0.74, 0.55];
/// Ambient term of the shading.
pub const AMBIENT: f32 = 0.38;
/// Diffuse term of the shading.
pub const DIFFUSE: f32 = 0.72;

/// Number of body Gaussians.
pub const BODY_SPLATS: usize = 30_000;
/// Garment Gaussians per square metre of garment.
pub const GARMENT_DENSITY: f32 = 9_000.0;

/// Label of a body point.
pub const LABEL_BODY: u8 = 0;
/// Label of a garment point.
pub const LABEL_GARMENT: u8 = 1;

/// The subject's Gaussians in canonical form.
pub struct SubjectSplats {
    /// Body sample points on the body faces.
    pub body_points: Vec<SurfacePoint>,
    body_rest: Vec<[f32; 3]>,
    body_rest_normal: Vec<[f32; 3]>,
    body_rest_rot: Vec<Mat3>,
    body_weights: SkinWeights,
    body_log_scale: [f32; 3],
    /// Garment sample points on the garment faces.
    pub garment_points: Vec<SurfacePoint>,
    garment_log_scale: [f32; 3],
    /// Albedo of every point (body first, then garment).
    pub albedo: Vec<[f32; 3]>,
    /// Label of every point.
    pub labels: Vec<u8>,
    /// Canonical (Da-pose) position of every point.
    pub canonical: Vec<[f32; 3]>,
    /// Canonical position on the body surface of every point (a garment point's nearest body vertex).
    pub anchor: Vec<[f32; 3]>,
}

fn tangent_frame(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> ([f32; 3], Mat3) {
    let n = normalize(cross(sub(b, a), sub(c, a)));
    let t1 = normalize(sub(b, a));
    let t2 = cross(n, t1);
    (
        n,
        Mat3::from_cols(Vec3::from(t1), Vec3::from(t2), Vec3::from(n)),
    )
}

fn body_albedo(body: &SubjectBody, spec: &SubjectSpec, v: usize, rest: [f32; 3]) -> [f32; 3] {
    let j = body.dominant[v] as usize;
    let head = body.rest_joint(15);
    let ankle = body.rest_joint(7)[1];
    if (j == 15 || (22..=24).contains(&j))
        && (rest[1] > head[1] + 0.075 || (rest[2] < head[2] - 0.03 && rest[1] > head[1] - 0.07))
    {
        return spec.hair;
    }
    if j == 10 || j == 11 || ((j == 7 || j == 8) && rest[1] < ankle + 0.02) {
        return spec.shoes;
    }
    spec.skin
}

impl SubjectSplats {
    /// Samples the body and garment of a subject (deterministic for the spec's seed).
    pub fn new(body: &SubjectBody, garment: &GarmentMesh, spec: &SubjectSpec) -> Result<Self> {
        let model = body.model;
        let rest = &body.shaped.vertices;
        let body_points =
            sample_surface(rest, &model.faces, |_| 1.0, BODY_SPLATS, spec.seed ^ 0xb0d1);
        let body_weights = surface_weights(&model.skin, &model.faces, &body_points);
        let rest_normals = vertex_normals(rest, &model.faces);
        let area: f32 = model
            .faces
            .iter()
            .map(|f| {
                body::surface::triangle_area(
                    rest[f[0] as usize],
                    rest[f[1] as usize],
                    rest[f[2] as usize],
                )
            })
            .sum();
        let spacing = (area / BODY_SPLATS as f32).sqrt();
        let body_log_scale = [
            (0.75 * spacing).ln(),
            (0.75 * spacing).ln(),
            (0.15 * spacing).ln(),
        ];
        let mut body_rest = Vec::with_capacity(body_points.len());
        let mut body_rest_normal = Vec::with_capacity(body_points.len());
        let mut body_rest_rot = Vec::with_capacity(body_points.len());
        let mut albedo = Vec::new();
        let mut labels = Vec::new();
        for p in &body_points {
            let f = model.faces[p.face as usize];
            let m = surface_position(rest, &model.faces, p);
            let [a, b, c] = f.map(|k| rest[k as usize]);
            let (_, rot) = tangent_frame(a, b, c);
            let mut n = [0.0f32; 3];
            for (k, &vi) in f.iter().enumerate() {
                n = crate::vec3::add(n, scale(rest_normals[vi as usize], p.bary[k]));
            }
            body_rest.push(m);
            body_rest_normal.push(normalize(n));
            body_rest_rot.push(rot);
            let vmax = (0..3)
                .max_by(|&x, &y| p.bary[x].total_cmp(&p.bary[y]))
                .unwrap_or(0);
            albedo.push(body_albedo(body, spec, f[vmax] as usize, m));
            labels.push(LABEL_BODY);
        }
        let mut canonical = vec![[0.0f32; 3]; body_rest.len()];
        body::lbs::skin_points(
            &body.da.kinematics.skinning,
            &body_rest,
            &body_weights,
            &mut canonical,
        )?;
        let mut anchor = canonical.clone();

        let gv = &garment.vertices;
        let garea: f32 = garment
            .faces
            .iter()
            .map(|f| {
                body::surface::triangle_area(
                    gv[f[0] as usize],
                    gv[f[1] as usize],
                    gv[f[2] as usize],
                )
            })
            .sum();
        let ng = ((garea * GARMENT_DENSITY) as usize).clamp(2_000, 20_000);
        let gspacing = (garea / ng as f32).sqrt();
        let garment_log_scale = [
            (0.8 * gspacing).ln(),
            (0.8 * gspacing).ln(),
            (0.12 * gspacing).ln(),
        ];
        let garment_points = sample_surface(gv, &garment.faces, |_| 1.0, ng, spec.seed ^ 0x6a2e);
        for p in &garment_points {
            let m = surface_position(gv, &garment.faces, p);
            albedo.push(spec.texture.albedo(m));
            labels.push(LABEL_GARMENT);
            canonical.push(m);
            let f = garment.faces[p.face as usize];
            let vmax = (0..3)
                .max_by(|&x, &y| p.bary[x].total_cmp(&p.bary[y]))
                .unwrap_or(0);
            anchor.push(body.da.vertices[garment.body_vertex[f[vmax] as usize] as usize]);
        }
        Ok(SubjectSplats {
            body_points,
            body_rest,
            body_rest_normal,
            body_rest_rot,
            body_weights,
            body_log_scale,
            garment_points,
            garment_log_scale,
            albedo,
            labels,
            canonical,
            anchor,
        })
    }

    /// Number of Gaussians.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// True when there are no Gaussians.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// The posed, shaded cloud of one frame: the body posed by `kin`, the
    /// garment at the simulated vertex positions `garment_x`. Returns the
    /// cloud (SH degree 0, unused) and the shaded colours `[N*3]`.
    pub fn frame(
        &self,
        kin: &Kinematics,
        body_vertices: &[[f32; 3]],
        body_surface: &[u32],
        garment: &GarmentMesh,
        garment_x: &[[f32; 3]],
    ) -> Result<(GaussianCloud, Vec<f32>)> {
        let nb = self.body_rest.len();
        let mut means = vec![[0.0f32; 3]; nb];
        let mut frames = vec![[0.0f32; 9]; nb];
        body::lbs::skin_points_and_frames(
            &kin.skinning,
            &self.body_rest,
            &self.body_weights,
            &mut means,
            &mut frames,
        )?;
        let mut normals = Vec::with_capacity(self.len());
        let mut quats = Vec::with_capacity(self.len());
        for (i, fr) in frames.iter().enumerate() {
            let m = Mat3::from_cols_array(fr).transpose();
            let x = m.x_axis.normalize_or_zero();
            let y = (m.y_axis - x * x.dot(m.y_axis)).normalize_or_zero();
            let r = Mat3::from_cols(x, y, x.cross(y));
            let q = Quat::from_mat3(&(r * self.body_rest_rot[i])).normalize();
            quats.push([q.w, q.x, q.y, q.z]);
            normals.push((r * Vec3::from(self.body_rest_normal[i])).to_array());
        }
        let gn = vertex_normals(garment_x, &garment.faces);
        for p in &self.garment_points {
            let f = garment.faces[p.face as usize];
            let [a, b, c] = f.map(|k| garment_x[k as usize]);
            means.push(surface_position(garment_x, &garment.faces, p));
            let (_, rot) = tangent_frame(a, b, c);
            let q = Quat::from_mat3(&rot).normalize();
            quats.push([q.w, q.x, q.y, q.z]);
            let mut n = [0.0f32; 3];
            for (k, &vi) in f.iter().enumerate() {
                n = crate::vec3::add(n, scale(gn[vi as usize], p.bary[k]));
            }
            normals.push(normalize(n));
        }
        // Occlusion: body points near the garment, garment points near the body.
        let on_surface = crate::garment::index_mask(body_vertices.len(), body_surface);
        let body_grid = PointGrid::new(body_vertices, 0.04, |i| on_surface[i]);
        let garment_grid = PointGrid::new(garment_x, 0.05, |_| true);
        let light = normalize(LIGHT);
        let colors: Vec<f32> = (0..self.len())
            .into_par_iter()
            .flat_map_iter(|i| {
                let p = means[i];
                let ao = if self.labels[i] == LABEL_BODY {
                    garment_grid
                        .nearest_within(garment_x, p, 0.1)
                        .map_or(1.0, |(_, d2)| 1.0 - 0.45 * (-d2.sqrt() / 0.05).exp())
                } else {
                    body_grid
                        .nearest_within(body_vertices, p, 0.06)
                        .map_or(1.0, |(_, d2)| 1.0 - 0.4 * (-d2.sqrt() / 0.02).exp())
                };
                let lambert = dot(normals[i], light).max(0.0);
                let k = (AMBIENT + DIFFUSE * lambert) * ao;
                self.albedo[i].map(|c| (c * k).clamp(0.0, 1.0))
            })
            .collect();
        let n = self.len();
        let mut log_scales = vec![self.body_log_scale; nb];
        log_scales.resize(n, self.garment_log_scale);
        let cloud = GaussianCloud {
            means,
            quats,
            log_scales,
            logit_opacities: vec![render::logit(0.98); n],
            sh: vec![0.0; n * 3],
            sh_degree: 0,
        };
        Ok((cloud, colors))
    }
}
