//! Sampling the canonical avatar: N Gaussians area-weighted on the Da-pose body surface,
//! denser on the head (LHM's 3:1 body:head split by count), deterministic for a seed.

use body::surface::{sample_surface, surface_weights, triangle_area};
use glam::Quat;
use rayon::prelude::*;

use crate::canonical::CanonicalBody;
use crate::error::{AvatarError, Result};
use crate::gaussians::{rgb_to_dc, AvatarGaussians};

/// Joints whose faces count as the head (head, jaw, eyes).
pub const HEAD_JOINTS: [usize; 4] = [15, 22, 23, 24];

/// How to sample the canonical avatar.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleOptions {
    /// Number of Gaussians (> 0).
    pub count: usize,
    /// Expected fraction of them on the head (0.25 = 3:1 body:head).
    pub head_fraction: f32,
    /// Random seed.
    pub seed: u64,
    /// SH degree of the colours (0-3).
    pub sh_degree: u32,
}

impl Default for SampleOptions {
    fn default() -> Self {
        SampleOptions {
            count: 40_000,
            head_fraction: 0.25,
            seed: 0x5eed,
            sh_degree: 0,
        }
    }
}

/// Per-face flag: true when the face's dominant joint (by summed vertex weight) is a head joint.
pub fn head_faces(body: &CanonicalBody) -> Vec<bool> {
    let skin = &body.model.skin;
    body.model
        .faces
        .iter()
        .map(|f| {
            let mut head = 0.0;
            let mut total = 0.0;
            for &v in f {
                for (j, w) in skin.influences(v as usize) {
                    total += w;
                    if HEAD_JOINTS.contains(&j) {
                        head += w;
                    }
                }
            }
            total > 0.0 && head > 0.5 * total
        })
        .collect()
}

/// Face sampling weights putting `head_fraction` of the samples on the head faces.
fn face_weights(body: &CanonicalBody, head: &[bool], head_fraction: f32) -> Vec<f32> {
    let v = &body.da.vertices;
    let (mut a_head, mut a_body) = (0.0f64, 0.0f64);
    for (f, &h) in body.model.faces.iter().zip(head) {
        let a = triangle_area(v[f[0] as usize], v[f[1] as usize], v[f[2] as usize]) as f64;
        if h {
            a_head += a;
        } else {
            a_body += a;
        }
    }
    let hf = head_fraction.clamp(0.0, 0.95) as f64;
    let wh = if a_head > 0.0 && hf > 0.0 {
        (hf / (1.0 - hf) * a_body / a_head) as f32
    } else {
        1.0
    };
    head.iter().map(|&h| if h { wh } else { 1.0 }).collect()
}

/// The most Gaussians an avatar may have: about 1 KB each across the avatar, its posed frame
/// and the rasterizer's per-Gaussian state, so 4 GB at the limit (this machine class has 24 GB).
pub const MAX_GAUSSIANS: usize = 4_000_000;

/// Refuses a Gaussian count of 0 or above [`MAX_GAUSSIANS`] before anything is allocated;
/// `what` names the option or field in the error.
pub fn check_gaussian_count(count: usize, what: &str) -> Result<()> {
    if count == 0 || count > MAX_GAUSSIANS {
        return Err(AvatarError::Invalid(format!(
            "{what} is {count}; expected 1..={MAX_GAUSSIANS} (about 1 KB of memory each, \
             {:.1} GB at the limit)",
            MAX_GAUSSIANS as f64 * 1e3 / 1e9
        )));
    }
    Ok(())
}
/// Samples the canonical avatar on `body`: anchors, zero offsets, rotations flat on the
/// surface (normal = third axis), scales from the local sample spacing, opacity 0.95, mid-grey
/// colour and surface (barycentric) skinning weights.
pub fn sample_canonical(body: &CanonicalBody, opts: &SampleOptions) -> Result<AvatarGaussians> {
    check_gaussian_count(opts.count, "sample_canonical: count")?;
    if opts.sh_degree > 3 {
        return Err(AvatarError::Invalid(format!(
            "sample_canonical: SH degree {} (expected 0..=3)",
            opts.sh_degree
        )));
    }
    let faces = &body.model.faces;
    let head = head_faces(body);
    let w = face_weights(body, &head, opts.head_fraction);
    let pts = sample_surface(&body.da.vertices, faces, |f| w[f], opts.count, opts.seed);
    if pts.len() != opts.count {
        return Err(AvatarError::Invalid(
            "sample_canonical: the body has no surface area".into(),
        ));
    }
    let v = &body.da.vertices;
    let weighted_area: f64 = faces
        .iter()
        .zip(&w)
        .map(|(f, &wf)| {
            (triangle_area(v[f[0] as usize], v[f[1] as usize], v[f[2] as usize]) * wf) as f64
        })
        .sum();
    let skin = surface_weights(&body.model.skin, faces, &pts);
    let k3 = ((opts.sh_degree + 1) * (opts.sh_degree + 1)) as usize * 3;
    let n = pts.len();
    let per: Vec<([f32; 4], [f32; 3])> = pts
        .par_iter()
        .with_min_len(2048)
        .map(|p| {
            let r = body.face_frame(p.face);
            let q = Quat::from_mat3(&r).normalize();
            // Expected spacing: sqrt(area per sample) on this face.
            let spacing = ((weighted_area / (n as f64 * w[p.face as usize] as f64)).sqrt()) as f32;
            let s = (0.6 * spacing).max(1e-4).ln();
            (
                [q.w, q.x, q.y, q.z],
                [s, s, (0.15 * spacing).max(1e-4).ln()],
            )
        })
        .collect();
    let mut sh = vec![0.0f32; n * k3];
    for c in sh.chunks_exact_mut(k3) {
        c[..3].fill(rgb_to_dc(0.5));
    }
    Ok(AvatarGaussians {
        anchor_face: pts.iter().map(|p| p.face).collect(),
        anchor_bary: pts.iter().map(|p| p.bary).collect(),
        offsets: vec![[0.0; 3]; n],
        quats: per.iter().map(|p| p.0).collect(),
        log_scales: per.iter().map(|p| p.1).collect(),
        logit_opacities: vec![render::logit(0.95); n],
        sh,
        sh_degree: opts.sh_degree,
        skin,
        features: Vec::new(),
        feature_dim: 0,
    })
}
