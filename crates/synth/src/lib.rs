//! Synthetic clothed people: garments from templates, XPBD cloth simulation
//! on the posed body, ground-truth renders (RGB, person and garment masks),
//! poses, cameras and per-point garment labels, written to a documented
//! folder layout and read back by [`dataset`].

pub mod binio;
pub mod canonical;
pub mod check;
pub mod cloth;
pub mod collide;
pub mod dataset;
pub mod error;
pub mod garment;
pub mod layout;
pub mod preview;
pub mod rng;
pub mod sim;
pub mod spec;
pub mod splats;
pub mod subject;
pub mod texture;
pub mod vec3;
pub mod write;

pub use error::{Result, SynthError};
pub use garment::{GarmentKind, GarmentMesh, GarmentParams};
pub use spec::{GarmentDescription, SubjectSpec};
pub use subject::{generate_subject, make_subject, FrameImages, MakeOptions, Subject};
pub use write::{write_dataset, DatasetOptions};
