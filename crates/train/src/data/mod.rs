//! Training and evaluation datasets: the synthetic layout (`forwardrobe synth`) and the documented real-video layout, validated on open.
//!
//! [`TrainSet::open`] detects the layout, opens every [`Sequence`] and checks it whole (every
//! image present, header sizes against the cameras, poses finite and one per frame), so
//! training never fails halfway; [`Sequence::load_frame`] then decodes one frame of one view
//! on demand. The real-video layout is described in `crates/train/DATA.md`.

mod check;
pub mod frame;
pub mod real;
pub mod sequence;
pub mod set;
pub mod synthetic;

pub use frame::FrameData;
pub use sequence::{ImageKind, Sequence, Source, ViewCameras};
pub use set::{Layout, Split, TrainSet};
