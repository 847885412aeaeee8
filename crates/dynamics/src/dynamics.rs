//! The inference wrapper: a [`GarmentDynamics`] on the CPU (flex) device, its weights as plain
//! arrays for the per-frame path, checkpoints, and the animator-facing outputs.

use std::path::Path;

use burn::module::Module;
use burn::tensor::Device;

use crate::checkpoint;
use crate::config::DynamicsConfig;
use crate::error::{DynamicsError, Result};
use crate::features::{AssetFeatures, MotionWindow, SemanticCode};
use crate::infer::{InferModel, Prepared};
use crate::model::GarmentDynamics;
use crate::weights::{self, NamedTensors};

/// The shipped checkpoint's bytes.
const SHIPPED: &[u8] = include_bytes!("../assets/garment_dynamics.ckpt");
/// The shipped "w/o shading" ablation checkpoint's bytes.
const SHIPPED_NO_SHADING: &[u8] = include_bytes!("../assets/garment_dynamics_no_shading.ckpt");

/// The Garment Dynamic Module ready for animation on the CPU.
#[derive(Clone, Debug)]
pub struct Dynamics {
    cfg: DynamicsConfig,
    module: GarmentDynamics,
    tensors: NamedTensors,
    infer: InferModel,
}

impl Dynamics {
    /// A freshly initialised module of `cfg` (weights from `seed`; residual heads zero, so it
    /// animates exactly like plain LBS until trained).
    pub fn new(cfg: &DynamicsConfig, seed: u64) -> Result<Self> {
        let module = GarmentDynamics::new(cfg, seed, &Device::flex())?;
        Self::from_module(cfg, &module)
    }

    /// Wraps a (trained) module of `cfg` from any device; it is copied to the CPU.
    pub fn from_module(cfg: &DynamicsConfig, module: &GarmentDynamics) -> Result<Self> {
        cfg.validate()?;
        let tensors = weights::export(module).map_err(DynamicsError::Invalid)?;
        let module = module.clone().valid().to_device(&Device::flex());
        Self::from_parts(cfg.clone(), module, tensors)
    }

    /// A module of `cfg` with the given weights (same paths and shapes as
    /// [`crate::weights::export`] gives).
    pub fn from_tensors(cfg: &DynamicsConfig, tensors: &NamedTensors) -> Result<Self> {
        let fresh = GarmentDynamics::new(cfg, 0, &Device::flex())?;
        let module = weights::import(fresh, tensors).map_err(DynamicsError::Invalid)?;
        Self::from_parts(cfg.clone(), module, tensors.clone())
    }

    fn from_parts(
        cfg: DynamicsConfig,
        module: GarmentDynamics,
        tensors: NamedTensors,
    ) -> Result<Self> {
        let infer = InferModel::from_tensors(&cfg, &tensors).map_err(DynamicsError::Invalid)?;
        Ok(Dynamics {
            cfg,
            module,
            tensors,
            infer,
        })
    }

    /// Loads a checkpoint written by [`Dynamics::save`] or [`checkpoint::save_module`], with the
    /// configuration stored in it.
    pub fn load_bytes(bytes: &[u8], path: &Path) -> Result<Self> {
        let (module, cfg) = checkpoint::load_module_bytes(bytes, path, &Device::flex())?;
        let tensors = weights::export(&module).map_err(|msg| DynamicsError::Checkpoint {
            path: path.to_path_buf(),
            msg,
        })?;
        Self::from_parts(cfg, module, tensors)
    }

    /// The checkpoint shipped with the project (`crates/dynamics/assets/garment_dynamics.ckpt`,
    /// trained by `forwardrobe train` on the project's synthetic set; README gives the command).
    pub fn shipped() -> Result<Self> {
        Self::load_bytes(SHIPPED, Path::new("<shipped garment_dynamics.ckpt>"))
    }

    /// The shipped checkpoint's ablation without the shading branch
    /// (`crates/dynamics/assets/garment_dynamics_no_shading.ckpt`: the same data and options,
    /// trained with `forwardrobe train --no-shading`, so its gain is 1), for Table 3's
    /// "w/o shading" row.
    pub fn shipped_no_shading() -> Result<Self> {
        Self::load_bytes(
            SHIPPED_NO_SHADING,
            Path::new("<shipped garment_dynamics_no_shading.ckpt>"),
        )
    }

    /// Loads the checkpoint at `path` (any architecture; its header carries the config).
    pub fn load(path: &Path) -> Result<Self> {
        let (module, cfg) = checkpoint::load_module(path, &Device::flex())?;
        let tensors = weights::export(&module).map_err(|msg| DynamicsError::Checkpoint {
            path: path.to_path_buf(),
            msg,
        })?;
        Self::from_parts(cfg, module, tensors)
    }

    /// As [`Dynamics::load`], refusing a checkpoint whose architecture is not `expected`'s.
    pub fn load_expecting(path: &Path, expected: &DynamicsConfig) -> Result<Self> {
        let (module, cfg) = checkpoint::load_module_expecting(path, expected, &Device::flex())?;
        let tensors = weights::export(&module).map_err(|msg| DynamicsError::Checkpoint {
            path: path.to_path_buf(),
            msg,
        })?;
        Self::from_parts(cfg, module, tensors)
    }

    /// Writes a checkpoint (atomically).
    pub fn save(&self, path: &Path) -> Result<()> {
        checkpoint::save_tensors(&self.cfg, &self.tensors, path)
    }

    /// The configuration.
    pub fn config(&self) -> &DynamicsConfig {
        &self.cfg
    }

    /// The burn module (CPU, no autodiff).
    pub fn module(&self) -> &GarmentDynamics {
        &self.module
    }

    /// The weights by module path.
    pub fn tensors(&self) -> &NamedTensors {
        &self.tensors
    }

    /// Number of scalar parameters.
    pub fn num_params(&self) -> usize {
        self.tensors.values().map(|t| t.values.len()).sum()
    }

    /// Caches the time-independent per-Gaussian part of an asset (`z`: the learned local
    /// features `[N, z_dim]`, zeros when `None`).
    pub fn prepare(&self, inputs: &AssetFeatures, z: Option<&[f32]>) -> Result<Prepared> {
        self.infer
            .prepare(inputs, z)
            .map_err(DynamicsError::Invalid)
    }

    /// The residual of one frame for a prepared asset.
    pub fn residual_prepared(
        &self,
        prep: &Prepared,
        motion: &MotionWindow,
        sem: &SemanticCode,
    ) -> Result<avatar::GarmentResidual> {
        self.infer
            .residual(prep, motion, sem)
            .map_err(DynamicsError::Invalid)
    }

    /// The residual of one frame ([`Dynamics::prepare`] + [`Dynamics::residual_prepared`];
    /// prepare once per asset when animating many frames).
    pub fn residual(
        &self,
        inputs: &AssetFeatures,
        z: Option<&[f32]>,
        motion: &MotionWindow,
        sem: &SemanticCode,
    ) -> Result<avatar::GarmentResidual> {
        let prep = self.prepare(inputs, z)?;
        self.residual_prepared(&prep, motion, sem)
    }

    /// The condition vector c_t of a frame (for inspection and tests).
    pub fn condition(
        &self,
        motion: &MotionWindow,
        sem: &SemanticCode,
        img: Option<&[f32]>,
    ) -> Result<Vec<f32>> {
        self.infer
            .condition(motion, sem, img)
            .map_err(DynamicsError::Invalid)
    }

    /// Adapted skinning weights (Eq. 14) of the asset's Gaussians over their top-K joints.
    pub fn adapted_skin(&self, inputs: &AssetFeatures) -> Result<body::SkinWeights> {
        let w = self.infer.skin_slots(inputs, self.cfg.skin_eps);
        Ok(inputs.skin_from_slots(&w))
    }
}
