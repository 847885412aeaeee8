//! Body models with the SMPL-X joint set: the built-in CC0 MakeHuman-derived
//! body and users' own SMPL-X `.npz` files, forward kinematics, linear blend
//! skinning, the diffused skinning field and motions.

pub mod error;
pub mod joints;
pub mod builtin;
pub mod model;

pub use error::BodyError;
pub use model::{
    BlendShapes, BodyModel, JointRegressor, MacroSliders, MeshPart, ShapeKind, ShapeParams,
    SkinWeights,
};
