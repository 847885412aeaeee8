//! Training losses (paper Sec. 3.4): image-space terms with their gradients for the rasterizer backward, and residual regularisers as burn tensors.
//!
//! - [`image`]: the reconstruction terms of `L_rec` (full-image, foreground and garment L1,
//!   image-gradient, SSIM, silhouette and the weak image-space anchor) as plain Rust returning
//!   `dL/d(rgb)` and `dL/d(alpha)` for `render::backward`. LPIPS is not a training term: it is
//!   an evaluation metric (`eval --lpips`); its gradient exists (`Lpips::distance_and_grad`)
//!   but no run has used it.
//! - [`graph`]: the K = 8 nearest-neighbour graph over the canonical garment centres
//!   (garment-garment edges, rest vectors) and the outer-boundary normals.
//! - [`regular`]: the residual regularisers of `L_reg` and the SH / shading terms of `L_app` as
//!   burn tensor functions.
//! - [`regular_grad`]: the same regularisers in plain Rust with their gradients (what a
//!   training step runs; the tensor functions are their reference).
//! - [`chamfer`]: the silhouette chamfer of the projected garment centres (outside the person,
//!   uncovered garment pixels), a geometric pull beyond a splat's footprint.
//! - [`shading`]: the darken-only pseudo target and the reliability-masked shading loss
//!   (Eq. 18-19).

pub mod chamfer;
pub mod graph;
pub mod image;
pub mod regular;
pub mod regular_grad;
pub mod shading;

pub use graph::{BoundaryInfo, BoundaryParams, GarmentGraph, K_NEIGHBOURS};
pub use image::{image_loss, Anchor, ImageLoss, ImageLossWeights, ImageTarget, Silhouette};
pub use regular::{regularisers, RegularInputs, RegularWeights};
pub use shading::{
    background_band, luminance, reliability_mask, shading_loss, shading_target, ShadingMasks,
    ShadingParams,
};
