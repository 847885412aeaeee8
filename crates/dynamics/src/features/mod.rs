//! Input builders (plain Rust, f32): per-Gaussian asset features, the motion window tokens and
//! the semantic code of the garment description.

pub mod asset;
pub mod motion;
pub mod semantic;

pub use asset::{AssetFeatures, ASSET_DIM, POS_FREQS, SKIN_DIM, TOP_K};
pub use motion::{MotionWindow, MOTION_DIM, NUM_MOTION_JOINTS};
pub use semantic::{SemanticCode, SEMANTIC_DIM};

/// The feature sizes as `name=value` pairs: with `DynamicsConfig::architecture`, what a
/// checkpoint's network must match.
pub fn feature_sizes() -> [(&'static str, usize); 5] {
    [
        ("asset_dim", ASSET_DIM),
        ("skin_dim", SKIN_DIM),
        ("motion_dim", MOTION_DIM),
        ("semantic_dim", SEMANTIC_DIM),
        ("top_k", TOP_K),
    ]
}
