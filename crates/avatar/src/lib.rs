//! The paper's avatar: canonical Gaussian avatar on the body surface, static backbones
//! (projective, PLY import), the Garment Labeling Module and the garment asset format.

// `!(x >= y)` is used on purpose: it also rejects NaN, which `x < y` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod animate;
pub mod asset;
pub mod backbone;
pub mod canonical;
pub mod compose;
pub mod continuity;
pub mod debug;
pub mod error;
pub mod eval;
pub mod gaussians;
pub mod imaging;
pub mod label;
pub mod pipeline;
pub mod recolor;
pub mod sample;
pub mod tryon;

pub use animate::{Animator, AnimatorOptions, GarmentResidual};
pub use asset::{Avatar, GarmentAsset};
pub use canonical::{CanonicalBody, ShapeJson};
pub use compose::{ComposeOptions, Composition};
pub use continuity::{ContinuityOptions, ContinuityRecord};
pub use error::{AvatarError, Result};
pub use gaussians::AvatarGaussians;
pub use sample::{check_gaussian_count, sample_canonical, SampleOptions, MAX_GAUSSIANS};
