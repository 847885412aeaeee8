//! Body models with the SMPL-X joint set: the built-in CC0 MakeHuman-derived
//! body and users' own SMPL-X `.npz` files, forward kinematics, linear blend
//! skinning, the diffused skinning field and motions.

pub mod builtin;
pub mod error;
pub mod forward;
pub mod joints;
pub mod kinematics;
pub mod lbs;
pub mod model;
pub mod motion;
pub mod npz;
pub mod pose;
pub mod skinning_field;
pub mod smplx;
pub mod surface;

pub use error::BodyError;
pub use model::{
    BlendShapes, BodyModel, JointRegressor, MacroSliders, MeshPart, ShapeKind, ShapeParams,
    SkinWeights,
};
pub use pose::Pose;
