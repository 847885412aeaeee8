//! A synthetic avatar in a skirt for tests and benchmarks: Gaussians sampled on the neutral
//! canonical body, those between the knees and just above the hips split off as a skirt-like
//! garment lifted 1 cm off the surface.

use body::{BodyModel, Pose, ShapeParams};
use vision::describe::GarmentDescription;

use crate::asset::{Avatar, GarmentAsset};
use crate::canonical::{CanonicalBody, ShapeJson};
use crate::error::Result;
use crate::sample::{sample_canonical, SampleOptions};

/// The skirt description used by [`skirt_avatar`].
pub fn skirt_description() -> GarmentDescription {
    GarmentDescription {
        category: "skirt".into(),
        skirt_like: true,
        colour: "red".into(),
        colour_rgb: [200, 40, 40],
        texture: "solid".into(),
        material: "cotton".into(),
        length: Some("knee".into()),
        source: "fixed".into(),
    }
}

/// A `count`-Gaussian avatar of the neutral body wearing a knee-length skirt (red, body grey).
/// With `skirt_like = false` the same garment is described as shorts (for identity tests).
pub fn skirt_avatar(model: &BodyModel, count: usize, skirt_like: bool) -> Result<Avatar> {
    let body = CanonicalBody::new(model, &ShapeParams::Neutral)?;
    let mut g = sample_canonical(
        &body,
        &SampleOptions {
            count,
            ..Default::default()
        },
    )?;
    let j = &body.da.kinematics.joints;
    let hip_y = 0.5 * (j[1][1] + j[2][1]);
    let knee_y = 0.5 * (j[4][1] + j[5][1]);
    let top = hip_y + 0.12;
    let bottom = knee_y + 0.04;
    let means = g.canonical_means(&body);
    let mut gi = Vec::new();
    let mut bi = Vec::new();
    for (i, m) in means.iter().enumerate() {
        // Exclude the hands (arms hang at the side in the T-pose only above the hips).
        let arm = m[0].abs() > 0.25;
        if m[1] < top && m[1] > bottom && !arm {
            gi.push(i);
        } else {
            bi.push(i);
        }
    }
    for &i in &gi {
        let n = body.normal(&g.anchor(i));
        for (o, nc) in g.offsets[i].iter_mut().zip(n) {
            *o += 0.01 * nc;
        }
        g.set_base_colour(i, [0.8, 0.15, 0.15]);
    }
    for &i in &bi {
        g.set_base_colour(i, [0.75, 0.62, 0.55]);
    }
    let mut description = skirt_description();
    if !skirt_like {
        description.category = "shorts".into();
        description.skirt_like = false;
        description.length = Some("mini".into());
    }
    Ok(Avatar {
        body_model: model.id.clone(),
        shape: ShapeJson::Neutral,
        pose0: Pose::rest(),
        camera: None,
        body: g.select(&bi),
        garments: vec![GarmentAsset {
            name: "garment0".into(),
            gaussians: g.select(&gi),
            description,
            dynamics: None,
            continuity: None,
        }],
    })
}
