//! CPU 3D Gaussian splatting: cloud types, camera, rasterizer forward/backward, PLY I/O, mesh raster.
//!
//! Conventions follow DESIGN.md: OpenCV cameras, INRIA 3DGS parameters, pixel (i, j) sampled at
//! (j + 0.5, i + 0.5). The blend rules are gsplat's (see `tests/fixtures/splat/meta.json`).

// `!(x >= y)` is used on purpose throughout: it also rejects NaN, which `x < y` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod api;
pub mod backward;
pub mod camera;
pub mod cloud;
mod cpu;
pub mod error;
pub mod fastmath;
pub mod forward;
mod grad8;
pub mod image;
mod lanes;
pub mod mesh;
pub mod naive;
pub mod ply;
mod pool;
mod prepare8;
pub mod project;
mod record;

pub mod scene;
pub mod sh;
pub mod sort;
pub mod splat;
pub mod tiles;
mod uninit;

pub use api::{
    backward, render, render_colors, ForwardState, Gradients, RenderOptions, RenderOutput,
};
pub use camera::Camera;
pub use cloud::{logit, sigmoid, GaussianCloud};
pub use error::{RenderError, Result};
pub use image::Image;

/// Writes `bytes` to `path` atomically ([`common::write_atomic`]), the error naming the path.
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    common::write_atomic(path, bytes).map_err(|source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    })
}
pub use mesh::{rasterize_mesh, MeshRaster};
pub use ply::{read_ply, write_ply};
pub use sh::SH_C0;
