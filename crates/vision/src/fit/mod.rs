//! Body fit: the built-in body's pose (root orientation and 17 body joints),
//! root translation, focal length and height/weight sliders from BlazePose
//! landmarks, world landmarks and the person silhouette, by
//! Levenberg-Marquardt on the joints with pose priors and joint limits.

// `!(x >= y)` is used on purpose: it also rejects NaN. Index loops mirror the maths.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod kin;
pub mod lm;
pub mod markers;
pub mod output;
pub mod params;
pub mod problem;
pub mod procrustes;
pub mod shape_grid;
pub mod silhouette;
pub mod solve;

pub use problem::{FitObservations, Obs2, Priors};
pub use solve::{fit_body, BodyFit, FitOptions};
