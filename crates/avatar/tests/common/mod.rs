//! Shared test helpers: synthetic subjects (synth crate) and the truth labels of our Gaussians.

#![allow(dead_code)]

use ::common::grid::PointGrid;
use avatar::{AvatarGaussians, CanonicalBody};
use glam::Vec3;
use synth::{GarmentKind, MakeOptions, SubjectSpec};

/// A synthetic subject seen from the front (view 0, the input) and the back (view 1, unseen).
pub struct Synthetic {
    /// The generated subject.
    pub subject: synth::Subject,
    /// Photo of view 0.
    pub photo: image::RgbImage,
    /// Person mask of view 0 in [0, 1].
    pub person: Vec<f32>,
    /// Truth garment mask of view 0 in [0, 1].
    pub garment: Vec<f32>,
    /// Photo and person mask of the back view.
    pub back_photo: image::RgbImage,
    /// Person mask of the back view.
    pub back_person: Vec<bool>,
}

/// Generates subject `seed` wearing `kind`, `size` pixels square, standing (frame 0).
pub fn synthetic(seed: u64, kind: GarmentKind, size: u32) -> Synthetic {
    let mut spec = SubjectSpec::random(seed, Some(kind), Some("walk"), 2);
    spec.view_azimuths = vec![0.0, 180.0];
    let opts = MakeOptions {
        frames: 1,
        size,
        ..Default::default()
    };
    let mut frames = Vec::new();
    let subject = synth::generate_subject(
        &spec,
        &opts,
        |f| {
            frames.push(f);
            Ok(())
        },
        &|| {},
    )
    .unwrap();
    let img = |v: usize| image::RgbImage::from_raw(size, size, frames[v].rgb.clone()).unwrap();
    Synthetic {
        photo: img(0),
        person: frames[0].person.iter().map(|&v| v as f32 / 255.0).collect(),
        garment: frames[0]
            .garment
            .iter()
            .map(|&v| v as f32 / 255.0)
            .collect(),
        back_photo: img(1),
        back_person: frames[1].person.iter().map(|&v| v > 127).collect(),
        subject,
    }
}

/// Truth label of each of our Gaussians, in the photo pose: garment when, walking from its
/// anchor along the posed surface normal up to (offset + 5 cm), a simulated garment point
/// lies within 1.5 cm of the walk (the garment is the first thing over that body point).
pub fn truth_labels(s: &synth::Subject, body: &CanonicalBody, g: &AvatarGaussians) -> Vec<bool> {
    let frame = synth::sim::pose_body(&s.body, &s.poses[0]).unwrap();
    let (cloud, _) = s
        .splats
        .frame(
            &frame.kin,
            &frame.vertices,
            &s.body.surface,
            &s.garment,
            &s.sim.garment[0],
        )
        .unwrap();
    let gpts: Vec<[f32; 3]> = (0..cloud.len())
        .filter(|&i| s.splats.labels[i] == synth::splats::LABEL_GARMENT)
        .map(|i| cloud.means[i])
        .collect();
    let grid = PointGrid::new(&gpts, 0.015, |_| true);
    let tr = body.transforms_to(&s.poses[0]).unwrap();
    let mesh = body.posed_mesh(&tr).unwrap();
    let normals = avatar::canonical::vertex_normals(&mesh, &body.model.faces);
    (0..g.len())
        .map(|i| {
            let a = g.anchor(i);
            let p = Vec3::from(body::surface::surface_position(
                &mesh,
                &body.model.faces,
                &a,
            ));
            let f = body.model.faces[a.face as usize];
            let n = f
                .iter()
                .zip(a.bary)
                .fold(Vec3::ZERO, |acc, (&v, b)| {
                    acc + Vec3::from(normals[v as usize]) * b
                })
                .normalize_or_zero();
            let off = Vec3::from(g.offsets[i]).length();
            let reach = off + 0.05;
            let steps = (reach / 0.01).ceil() as usize;
            (0..=steps).any(|k| {
                let q = p + n * (k as f32 * 0.01);
                grid.nearest(&gpts, q.to_array(), 1, |_| true)
                    .is_some_and(|(_, d)| d <= 0.015 * 0.015)
            })
        })
        .collect()
}
