//! Static backbones: anything that turns a photo (with its body fit) into canonical anchored
//! Gaussians. The projective backbone is the default; PLY import brings in a 3DGS avatar made
//! elsewhere (e.g. LHM) with the pose and shape it was made in.

pub mod border;
pub mod colour;
pub mod front;
pub mod hull;
pub mod import;
pub mod matte;
pub mod projective;
pub mod refine;
pub mod scales;
pub mod silhouette;
pub mod visibility;

use body::Pose;
use render::Camera;

use crate::canonical::CanonicalBody;
use crate::error::Result;
use crate::gaussians::AvatarGaussians;

/// What a backbone sees: the photo, its person mask and the body fit.
#[derive(Clone, Copy)]
pub struct StaticInput<'a> {
    /// The photo.
    pub photo: &'a image::RgbImage,
    /// Soft person mask in [0, 1], photo resolution, row-major.
    pub person_mask: &'a [f32],
    /// The fitted photo pose theta_0.
    pub pose0: &'a Pose,
    /// The fitted camera (photo resolution).
    pub camera: &'a Camera,
    /// The photo's hair pixels (photo resolution, row-major), when the front end segmented
    /// them: the hidden back of the head takes the colour of the hair the photo shows.
    pub hair_mask: Option<&'a [bool]>,
}

/// A static avatar with what was learned about it on the way.
#[derive(Clone, Debug)]
pub struct StaticAvatar {
    /// The canonical Gaussians.
    pub gaussians: AvatarGaussians,
    /// Per Gaussian: seen by the photo's camera (mesh z-buffer test, inside the person mask).
    pub visible: Vec<bool>,
    /// Per-stage timings in seconds (name, seconds).
    pub timings: Vec<(String, f64)>,
}

/// A static reconstruction model.
pub trait StaticBackbone {
    /// Builds the canonical avatar on `body` from `input`.
    fn build(&self, body: &CanonicalBody, input: &StaticInput) -> Result<StaticAvatar>;
}

/// Per-vertex group (body part x side) used to keep colour fills within one region.
pub fn vertex_groups(model: &body::BodyModel) -> Vec<u8> {
    let parts = vision::parts::vertex_parts(model);
    (0..model.num_vertices())
        .map(|v| {
            let j = model
                .skin
                .influences(v)
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(0, |x| x.0);
            let name = body::joints::JOINT_NAMES.get(j).copied().unwrap_or("");
            let side = if name.starts_with("left_") {
                1
            } else if name.starts_with("right_") {
                2
            } else {
                0
            };
            parts[v] as u8 * 3 + side
        })
        .collect()
}

/// The group of each Gaussian: that of its anchor face's vertex with the largest barycentric.
pub fn gaussian_groups(g: &AvatarGaussians, model: &body::BodyModel, vgroups: &[u8]) -> Vec<u8> {
    (0..g.len())
        .map(|i| vgroups[dominant_vertex(model, g.anchor_face[i], g.anchor_bary[i])])
        .collect()
}

/// The body part (`vision::parts::BodyPart` as u8) of each Gaussian's anchor: that of its
/// anchor face's vertex with the largest barycentric.
pub fn gaussian_parts(g: &AvatarGaussians, model: &body::BodyModel) -> Vec<u8> {
    let parts = vision::parts::vertex_parts(model);
    (0..g.len())
        .map(|i| parts[dominant_vertex(model, g.anchor_face[i], g.anchor_bary[i])] as u8)
        .collect()
}

/// The vertex of `face` with the largest barycentric weight.
pub fn dominant_vertex(model: &body::BodyModel, face: u32, b: [f32; 3]) -> usize {
    let k = if b[0] >= b[1] && b[0] >= b[2] {
        0
    } else if b[1] >= b[2] {
        1
    } else {
        2
    };
    model.faces[face as usize][k] as usize
}
