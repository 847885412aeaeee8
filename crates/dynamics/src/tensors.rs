//! The plain-Rust inputs as burn tensors, for training and for the burn forward.

use burn::tensor::{Device, Tensor, TensorData};

use crate::error::{DynamicsError, Result};
use crate::features::{
    AssetFeatures, MotionWindow, SemanticCode, ASSET_DIM, MOTION_DIM, SEMANTIC_DIM, SKIN_DIM, TOP_K,
};

/// One asset's inputs as tensors.
#[derive(Clone, Debug)]
pub struct AssetTensors {
    /// g_i `[N, ASSET_DIM]`.
    pub asset: Tensor<2>,
    /// F_skin inputs `[N, SKIN_DIM]`.
    pub skin_in: Tensor<2>,
    /// log(w_hat + eps) with padded slots at [`crate::features::asset::PAD_LOGIT`], `[N, TOP_K]`.
    pub log_w_hat: Tensor<2>,
    /// f_img `[1, img_dim]` when the asset has one.
    pub image: Option<Tensor<2>>,
}

fn tensor2(values: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values, [rows, cols]), device)
}

impl AssetFeatures {
    /// The features as tensors on `device` (`eps`: the config's `skin_eps`).
    pub fn to_tensors(&self, eps: f32, device: &Device) -> AssetTensors {
        let n = self.len();
        AssetTensors {
            asset: tensor2(self.asset().to_vec(), n, ASSET_DIM, device),
            skin_in: tensor2(self.skin_input().to_vec(), n, SKIN_DIM, device),
            log_w_hat: tensor2(self.log_w_hat(eps), n, TOP_K, device),
            image: self
                .image_feature()
                .map(|v| tensor2(v.to_vec(), 1, v.len(), device)),
        }
    }
}

impl MotionWindow {
    /// The tokens `[T, MOTION_DIM]` on `device`.
    pub fn to_tensor(&self, device: &Device) -> Tensor<2> {
        tensor2(self.tokens().to_vec(), self.window(), MOTION_DIM, device)
    }
}

impl SemanticCode {
    /// The multi-hot code `[1, SEMANTIC_DIM]` on `device`.
    pub fn to_tensor(&self, device: &Device) -> Tensor<2> {
        tensor2(self.to_vector(), 1, SEMANTIC_DIM, device)
    }
}

/// The local features z `[n, z_dim]` (zeros for `None`); errors on a wrong length or NaN.
pub fn z_tensor(z: Option<&[f32]>, n: usize, z_dim: usize, device: &Device) -> Result<Tensor<2>> {
    match z {
        None => Ok(Tensor::zeros([n, z_dim], device)),
        Some(z) if z.len() != n * z_dim => Err(DynamicsError::Invalid(format!(
            "local features z have {} values, expected {n} x {z_dim}",
            z.len()
        ))),
        Some(z) if z.iter().any(|v| !v.is_finite()) => Err(DynamicsError::Invalid(
            "local features z contain a non-finite value".into(),
        )),
        Some(z) => Ok(tensor2(z.to_vec(), n, z_dim, device)),
    }
}

/// A `[rows, cols]` tensor's values (f32, row-major).
pub fn to_vec(t: Tensor<2>) -> Result<Vec<f32>> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .map_err(|e| DynamicsError::Invalid(format!("could not read a tensor: {e:?}")))
}
