//! LPIPS (Zhang et al. 2018), the AlexNet v0.1 variant, as a differentiable burn graph.
//!
//! The network is the `lpips` package's `LPIPS(net="alex", version="0.1")` called with
//! `normalize=True`: images in [0, 1] are mapped to [-1, 1], passed through the fixed scaling
//! layer `(x - shift) / scale`, then through torchvision's AlexNet `features` trunk
//! (conv 11x11/4 pad 2, ReLU, max-pool 3/2, conv 5x5 pad 2, ReLU, max-pool 3/2, three conv 3x3
//! pad 1 each followed by a ReLU). The five ReLU outputs are the taps; each tap is
//! unit-normalised over its channels, the two images' taps are differenced and squared, a 1x1
//! linear head without bias (`lin0..lin4`) reduces the channels, and the spatial means of the
//! five heads are summed.
//!
//! Weights are read from a safetensors file with the package's state-dict key names
//! (`net.slice1.0.weight`, ..., `lin4.model.1.weight`). Everything runs on burn's `flex` CPU
//! backend; [`Lpips::distance_and_grad`] differentiates through the graph with burn's autodiff
//! so LPIPS can serve as a training loss for the project's rasterizer backward.

use std::path::{Path, PathBuf};

use burn::tensor::activation::relu;
use burn::tensor::module::{conv2d, max_pool2d};
use burn::tensor::ops::{ConvOptions, MaxPoolOptions};
use burn::tensor::{Device, Tensor, TensorData};
use safetensors::{Dtype, SafeTensors};

/// Errors of loading the LPIPS weights and of calling the network.
#[derive(Debug, thiserror::Error)]
pub enum LpipsError {
    /// The weight file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// The weight file is not safetensors, or a key is missing or has the wrong shape or dtype.
    #[error("{path}: {msg}")]
    Weights {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
    /// Images that do not fit the network (sizes, lengths), or a failed tensor read.
    #[error("{0}")]
    Invalid(String),
}

/// Result of the LPIPS calls.
pub type Result<T> = std::result::Result<T, LpipsError>;

/// The scaling layer's per-channel shift (applied to images already mapped to [-1, 1]).
pub const SHIFT: [f32; 3] = [-0.030, -0.088, -0.188];
/// The scaling layer's per-channel scale.
pub const SCALE: [f32; 3] = [0.458, 0.448, 0.450];
/// Stabiliser of the channel unit-normalisation, as in the `lpips` package.
pub const NORM_EPS: f32 = 1e-10;
/// The smallest image side the trunk accepts (the second max-pool needs a 3x3 input).
pub const MIN_SIDE: usize = 31;

/// Channels of the five taps.
const TAP_CHANNELS: [usize; 5] = [64, 192, 384, 256, 256];

/// One AlexNet conv layer of the trunk.
struct ConvSpec {
    /// safetensors key stem (`<stem>.weight`, `<stem>.bias`).
    stem: &'static str,
    /// `[out, in, k, k]`.
    shape: [usize; 4],
    stride: usize,
    pad: usize,
    /// Whether a 3/2 max-pool precedes this conv.
    pool_before: bool,
}

const CONVS: [ConvSpec; 5] = [
    ConvSpec {
        stem: "net.slice1.0",
        shape: [64, 3, 11, 11],
        stride: 4,
        pad: 2,
        pool_before: false,
    },
    ConvSpec {
        stem: "net.slice2.3",
        shape: [192, 64, 5, 5],
        stride: 1,
        pad: 2,
        pool_before: true,
    },
    ConvSpec {
        stem: "net.slice3.6",
        shape: [384, 192, 3, 3],
        stride: 1,
        pad: 1,
        pool_before: true,
    },
    ConvSpec {
        stem: "net.slice4.8",
        shape: [256, 384, 3, 3],
        stride: 1,
        pad: 1,
        pool_before: false,
    },
    ConvSpec {
        stem: "net.slice5.10",
        shape: [256, 256, 3, 3],
        stride: 1,
        pad: 1,
        pool_before: false,
    },
];

/// LPIPS(alex, v0.1) with loaded weights, evaluated on burn's `flex` CPU backend.
pub struct Lpips {
    device: Device,
    /// Conv weights `[out, in, k, k]` and biases `[out]` of the five trunk layers.
    convs: Vec<(Tensor<4>, Tensor<1>)>,
    /// Linear heads `[1, c, 1, 1]`.
    lins: Vec<Tensor<4>>,
    /// The file the weights came from (for messages).
    path: PathBuf,
}

impl std::fmt::Debug for Lpips {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Not the weights themselves (10 MB of numbers).
        f.debug_struct("Lpips")
            .field("path", &self.path)
            .field("device", &self.device)
            .finish_non_exhaustive()
    }
}

/// Read one f32 tensor of the expected shape from a safetensors archive.
fn read_tensor(st: &SafeTensors<'_>, key: &str, shape: &[usize], path: &Path) -> Result<Vec<f32>> {
    let weights_err = |msg: String| LpipsError::Weights {
        path: path.to_path_buf(),
        msg,
    };
    let view = st.tensor(key).map_err(|_| {
        weights_err(format!(
            "missing LPIPS key `{key}` (expected shape {shape:?})"
        ))
    })?;
    if view.shape() != shape {
        return Err(weights_err(format!(
            "LPIPS key `{key}` has shape {:?}, expected {shape:?}",
            view.shape()
        )));
    }
    if view.dtype() != Dtype::F32 {
        return Err(weights_err(format!(
            "LPIPS key `{key}` has dtype {:?}, expected F32",
            view.dtype()
        )));
    }
    let bytes = view.data();
    let n: usize = shape.iter().product();
    if bytes.len() != n * 4 {
        return Err(weights_err(format!(
            "LPIPS key `{key}` holds {} bytes, expected {}",
            bytes.len(),
            n * 4
        )));
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

impl Lpips {
    /// Load the weights from a safetensors file with the `lpips` package's key names.
    ///
    /// Fails with [`LpipsError::Io`] when the file cannot be read and [`LpipsError::Weights`]
    /// (naming the file and the key) when a key is missing or has the wrong shape or dtype.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| LpipsError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Build from the bytes of a safetensors file; `path` only names the source in errors.
    pub fn from_bytes(bytes: &[u8], path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let st = SafeTensors::deserialize(bytes).map_err(|e| LpipsError::Weights {
            path: path.to_path_buf(),
            msg: format!("not a safetensors file: {e}"),
        })?;
        let device = Device::flex();
        let mut convs = Vec::with_capacity(CONVS.len());
        for spec in &CONVS {
            let w = read_tensor(&st, &format!("{}.weight", spec.stem), &spec.shape, path)?;
            let b = read_tensor(&st, &format!("{}.bias", spec.stem), &spec.shape[..1], path)?;
            convs.push((
                Tensor::<4>::from_data(TensorData::new(w, spec.shape), &device),
                Tensor::<1>::from_data(TensorData::new(b, [spec.shape[0]]), &device),
            ));
        }
        let mut lins = Vec::with_capacity(TAP_CHANNELS.len());
        for (i, &c) in TAP_CHANNELS.iter().enumerate() {
            let shape = [1, c, 1, 1];
            let w = read_tensor(&st, &format!("lin{i}.model.1.weight"), &shape, path)?;
            lins.push(Tensor::<4>::from_data(TensorData::new(w, shape), &device));
        }
        Ok(Self {
            device,
            convs,
            lins,
            path: path.to_path_buf(),
        })
    }

    /// The file the weights were loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Check the sizes of a pair of `h x w x 3` images.
    fn check(&self, a: &[f32], b: &[f32], w: usize, h: usize) -> Result<()> {
        let n = w
            .checked_mul(h)
            .and_then(|n| n.checked_mul(3))
            .ok_or_else(|| LpipsError::Invalid(format!("lpips: image size {w}x{h} overflows")))?;
        if a.len() != n || b.len() != n {
            return Err(LpipsError::Invalid(format!(
                "lpips: images must be {w}x{h}x3 = {n} values, got {} and {}",
                a.len(),
                b.len()
            )));
        }
        if w < MIN_SIDE || h < MIN_SIDE {
            return Err(LpipsError::Invalid(format!(
                "lpips: images must be at least {MIN_SIDE}x{MIN_SIDE}, got {w}x{h}"
            )));
        }
        Ok(())
    }

    /// An `h x w x 3` interleaved image as a `[1, 3, h, w]` tensor on `device`.
    fn to_nchw(img: &[f32], w: usize, h: usize, device: &Device) -> Tensor<4> {
        let n = w * h;
        let mut planar = vec![0.0f32; 3 * n];
        for (i, px) in img.chunks_exact(3).enumerate() {
            planar[i] = px[0];
            planar[n + i] = px[1];
            planar[2 * n + i] = px[2];
        }
        Tensor::<4>::from_data(TensorData::new(planar, [1, 3, h, w]), device)
    }

    /// The scaling layer on `[n, 3, h, w]` images in [0, 1]: `(2x - 1 - shift) / scale`.
    fn scale_input(&self, x: Tensor<4>) -> Tensor<4> {
        let mul: Vec<f32> = SCALE.iter().map(|s| 2.0 / s).collect();
        let add: Vec<f32> = SHIFT
            .iter()
            .zip(SCALE)
            .map(|(sh, sc)| (-1.0 - sh) / sc)
            .collect();
        let mul = Tensor::<4>::from_data(TensorData::new(mul, [1, 3, 1, 1]), &self.device);
        let add = Tensor::<4>::from_data(TensorData::new(add, [1, 3, 1, 1]), &self.device);
        x * mul + add
    }

    /// The five ReLU taps of the trunk for a batch `[n, 3, h, w]` of scaled images.
    fn taps(&self, x: Tensor<4>) -> Vec<Tensor<4>> {
        let mut taps = Vec::with_capacity(CONVS.len());
        let mut x = x;
        for (spec, (wt, bias)) in CONVS.iter().zip(&self.convs) {
            if spec.pool_before {
                x = max_pool2d(x, MaxPoolOptions::new([3, 3]).with_stride([2, 2]));
            }
            x = relu(conv2d(
                x,
                wt.clone(),
                Some(bias.clone()),
                ConvOptions::new([spec.stride; 2], [spec.pad; 2], [1, 1], 1),
            ));
            taps.push(x.clone());
        }
        taps
    }

    /// Channel unit-normalisation `x / (|x|_c + eps)`. The norm is taken as
    /// `sqrt(sum x^2 + eps^2)`, which equals the package's `sqrt(sum x^2)` to far below f32
    /// resolution wherever the tap is non-zero, but keeps the gradient finite (instead of
    /// `0 * inf = NaN`) at pixels whose channels are all zero after the ReLU.
    fn unit_normalise(x: Tensor<4>) -> Tensor<4> {
        let norm = (x.clone().square().sum_dim(1) + NORM_EPS * NORM_EPS).sqrt() + NORM_EPS;
        x / norm
    }

    /// The LPIPS graph for a pair of `[1, 3, h, w]` tensors in [0, 1]: a `[1]` tensor.
    fn forward(&self, a: Tensor<4>, b: Tensor<4>) -> Tensor<1> {
        let x = self.scale_input(Tensor::cat(vec![a, b], 0));
        let mut total: Option<Tensor<1>> = None;
        for (tap, lin) in self.taps(x).into_iter().zip(&self.lins) {
            let tap = Self::unit_normalise(tap);
            let fa = tap.clone().narrow(0, 0, 1);
            let fb = tap.narrow(0, 1, 1);
            let d = (fa - fb).square();
            let head = conv2d(
                d,
                lin.clone(),
                None,
                ConvOptions::new([1, 1], [0, 0], [1, 1], 1),
            );
            let term = head.mean().reshape([1]);
            total = Some(match total {
                Some(t) => t + term,
                None => term,
            });
        }
        // Five taps always exist.
        total.unwrap_or_else(|| Tensor::<1>::zeros([1], &self.device))
    }

    /// Read a scalar `[1]` tensor.
    fn scalar(&self, t: Tensor<1>) -> Result<f32> {
        let v = t
            .try_into_vec_as::<f32>()
            .map_err(|e| LpipsError::Invalid(format!("lpips: reading the result failed: {e:?}")))?;
        v.first()
            .copied()
            .ok_or_else(|| LpipsError::Invalid("lpips: empty result".into()))
    }

    /// LPIPS distance between two `h x w x 3` interleaved images with values in [0, 1].
    pub fn distance(&self, a: &[f32], b: &[f32], w: usize, h: usize) -> Result<f32> {
        self.check(a, b, w, h)?;
        let ta = Self::to_nchw(a, w, h, &self.device);
        let tb = Self::to_nchw(b, w, h, &self.device);
        self.scalar(self.forward(ta, tb))
    }

    /// LPIPS distance and its gradient with respect to `a` (`h x w x 3`, interleaved like the
    /// input), through burn's autodiff; `b` is held constant.
    pub fn distance_and_grad(
        &self,
        a: &[f32],
        b: &[f32],
        w: usize,
        h: usize,
    ) -> Result<(f32, Vec<f32>)> {
        self.check(a, b, w, h)?;
        let ta = Self::to_nchw(a, w, h, &self.device)
            .autodiff()
            .require_grad();
        let tb = Self::to_nchw(b, w, h, &self.device);
        let loss = self.forward(ta.clone(), tb);
        let grads = loss.backward();
        let value = self.scalar(loss.without_autodiff())?;
        let n = w * h;
        let planar = match ta.grad(&grads) {
            Some(g) => g
                .try_into_vec_as::<f32>()
                .map_err(|e| LpipsError::Invalid(format!("lpips: reading the gradient: {e:?}")))?,
            // No path from `a` to the loss (cannot happen with this graph): a zero gradient.
            None => vec![0.0; 3 * n],
        };
        if planar.len() != 3 * n {
            return Err(LpipsError::Invalid(format!(
                "lpips: gradient has {} values, expected {}",
                planar.len(),
                3 * n
            )));
        }
        let mut grad = vec![0.0f32; 3 * n];
        for (i, px) in grad.chunks_exact_mut(3).enumerate() {
            px[0] = planar[i];
            px[1] = planar[n + i];
            px[2] = planar[2 * n + i];
        }
        Ok((value, grad))
    }
}
