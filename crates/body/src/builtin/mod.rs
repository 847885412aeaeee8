//! The built-in body: converted from the CC0 MakeHuman assets, rigged to the
//! SMPL-X joint set. (Conversion and loading are being written; see issue 2.)

pub mod macros;
pub use macros::MacroBlend;
