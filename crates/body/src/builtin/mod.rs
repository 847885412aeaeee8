//! The built-in body: converted from the CC0 MakeHuman assets, rigged to the
//! SMPL-X joint set, T-posed, exactly mirror-symmetric, with MakeHuman's macro
//! sliders as (compressed) blend shapes. The converted model ships embedded in
//! the crate (`assets/builtin_body.safetensors`, rebuilt by the
//! `convert_makehuman` example).

pub mod compress;
pub mod convert;
pub mod file;
pub mod joint_map;
pub use crate::model::macros;
pub mod obj;
pub mod repose;
pub mod rig;
pub mod targets;

pub use macros::MacroBlend;

use crate::error::BodyError;
use crate::model::{BodyModel, ShapeKind};
use std::path::Path;
use std::sync::OnceLock;

/// Identifier of the built-in body model (written into assets made with it).
pub const BUILTIN_ID: &str = "builtin-makehuman-v1";

/// The shipped model file, embedded.
pub static EMBEDDED: &[u8] = include_bytes!("../../assets/builtin_body.safetensors");

/// The built-in body model, parsed from the embedded file on first use.
pub fn builtin() -> Result<&'static BodyModel, BodyError> {
    static MODEL: OnceLock<Result<BodyModel, String>> = OnceLock::new();
    MODEL
        .get_or_init(|| {
            file::from_bytes(EMBEDDED, Path::new("<embedded builtin_body.safetensors>"))
                .map_err(|e| e.to_string())
        })
        .as_ref()
        .map_err(|e| BodyError::Invalid(e.clone()))
}

/// Left/right mirror vertex of every vertex of the built-in body.
pub fn mirror() -> Result<&'static [u32], BodyError> {
    match &builtin()?.shape_kind {
        ShapeKind::Macro(b) => Ok(&b.mirror),
        ShapeKind::Linear { .. } => Err(BodyError::Invalid(
            "built-in body has no macro blend".into(),
        )),
    }
}
