//! The forward pass of [`crate::GarmentDynamics`] in plain Rust from its exported weights, for
//! per-frame animation: the condition vector is computed once per frame, the per-Gaussian
//! input layer once per asset ([`Prepared`]), and the per-frame per-Gaussian work runs in
//! parallel chunks without burn's per-op overhead. It equals the burn forward to ~1e-6.

pub mod backward;
pub mod fast;
pub mod matmul;
pub mod ops;

use rayon::prelude::*;

use crate::config::DynamicsConfig;
use crate::features::{AssetFeatures, MotionWindow, SemanticCode, ASSET_DIM, SKIN_DIM, TOP_K};
use crate::model::{Bounds, RAW_DIM};
use crate::weights::NamedTensors;
use ops::{silu, softmax, BlockW, Dense, LayerNorm};

/// Gaussians per parallel work item.
const CHUNK: usize = 256;

/// The weights of the module as plain arrays.
#[derive(Clone, Debug)]
pub struct InferModel {
    motion_embed: Dense,
    motion_pos: Vec<f32>,
    motion_blocks: Vec<BlockW>,
    sem_embed: Dense,
    img_embed: Dense,
    fusion_tokens: Vec<f32>,
    fusion_blocks: Vec<BlockW>,
    fusion_norm: LayerNorm,
    film: Dense,
    gauss_in: Dense,
    gauss_mid: Dense,
    head_padded: Dense,
    skin_in: Dense,
    skin_mid: Dense,
    skin_out: Dense,
    bounds: Bounds,
    window: usize,
    d_model: usize,
    z_dim: usize,
    img_dim: usize,
    hidden: usize,
}

/// The time-independent per-Gaussian part of one asset (first MLP layer on [g_i, z_i]) and
/// what else the per-frame residual needs (SH count, image feature).
#[derive(Clone, Debug, PartialEq)]
pub struct Prepared {
    n: usize,
    hidden: usize,
    sh_k: usize,
    base: Vec<f32>,
    image: Option<Vec<f32>>,
}

impl Prepared {
    /// Number of garment Gaussians.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True without Gaussians.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
}

/// Raw residuals of one frame mapped through the bounds, row-major `[N, RAW_DIM]`: dx (3),
/// d_opacity, d_log_scale (3), d_rot (4), d_sh (3), gain.
pub type Bounded = Vec<f32>;

impl InferModel {
    /// Builds from exported weights (`names` as in [`crate::weights::export`]).
    pub fn from_tensors(cfg: &DynamicsConfig, t: &NamedTensors) -> Result<Self, String> {
        let get = |name: &str| -> Result<&crate::weights::NamedTensor, String> {
            t.get(name).ok_or_else(|| format!("missing tensor {name}"))
        };
        let dense = |name: &str| -> Result<Dense, String> {
            let w = get(&format!("{name}.weight"))?;
            let b = get(&format!("{name}.bias"))?;
            if w.shape.len() != 2 || b.shape != [w.shape[1]] {
                return Err(format!(
                    "{name}: weight {:?} and bias {:?} do not fit",
                    w.shape, b.shape
                ));
            }
            Ok(Dense {
                d_in: w.shape[0],
                d_out: w.shape[1],
                weight: w.values.clone(),
                bias: b.values.clone(),
            })
        };
        let norm = |name: &str| -> Result<LayerNorm, String> {
            Ok(LayerNorm {
                gamma: get(&format!("{name}.gamma"))?.values.clone(),
                beta: get(&format!("{name}.beta"))?.values.clone(),
            })
        };
        let block = |name: String| -> Result<BlockW, String> {
            Ok(BlockW {
                norm1: norm(&format!("{name}.norm1"))?,
                qkv: dense(&format!("{name}.qkv"))?,
                proj: dense(&format!("{name}.proj"))?,
                norm2: norm(&format!("{name}.norm2"))?,
                fc1: dense(&format!("{name}.fc1"))?,
                fc2: dense(&format!("{name}.fc2"))?,
                heads: cfg.heads,
            })
        };
        Ok(InferModel {
            motion_embed: dense("motion_embed")?,
            motion_pos: get("motion_pos")?.values.clone(),
            motion_blocks: (0..cfg.motion_layers)
                .map(|i| block(format!("motion_blocks.{i}")))
                .collect::<Result<_, _>>()?,
            sem_embed: dense("sem_embed")?,
            img_embed: dense("img_embed")?,
            fusion_tokens: get("fusion_tokens")?.values.clone(),
            fusion_blocks: (0..cfg.fusion_layers)
                .map(|i| block(format!("fusion_blocks.{i}")))
                .collect::<Result<_, _>>()?,
            fusion_norm: norm("fusion_norm")?,
            film: dense("film")?,
            gauss_in: dense("gauss_in")?,
            gauss_mid: dense("gauss_mid")?,
            head_padded: pad_columns(&dense("gauss_head")?, fast::HEAD_PAD),
            skin_in: dense("skin_in")?,
            skin_mid: dense("skin_mid")?,
            skin_out: dense("skin_out")?,
            bounds: Bounds::from_config(cfg),
            window: cfg.window,
            d_model: cfg.d_model,
            z_dim: cfg.z_dim,
            img_dim: cfg.img_dim,
            hidden: cfg.hidden,
        })
    }

    /// The condition vector c_t (`d_model`) of a motion window, semantic code and optional
    /// image feature.
    pub fn condition(
        &self,
        motion: &MotionWindow,
        sem: &SemanticCode,
        img: Option<&[f32]>,
    ) -> Result<Vec<f32>, String> {
        if motion.window() != self.window {
            return Err(format!(
                "motion window has {} frames, the module was built for {}",
                motion.window(),
                self.window
            ));
        }
        let d = self.d_model;
        let mut x = self.motion_embed.apply(motion.tokens());
        x.iter_mut()
            .zip(&self.motion_pos)
            .for_each(|(a, b)| *a += b);
        for b in &self.motion_blocks {
            b.apply(&mut x);
        }
        let zeros;
        let img = match img {
            Some(v) if v.len() != self.img_dim => {
                return Err(format!(
                    "image feature has {} values, the module expects {}",
                    v.len(),
                    self.img_dim
                ))
            }
            Some(v) => v,
            None => {
                zeros = vec![0.0; self.img_dim];
                &zeros
            }
        };
        let mut f_sem = self.sem_embed.apply(&sem.to_vector());
        f_sem
            .iter_mut()
            .zip(&self.fusion_tokens[d..2 * d])
            .for_each(|(a, b)| *a += b);
        let mut f_img = self.img_embed.apply(img);
        f_img
            .iter_mut()
            .zip(&self.fusion_tokens[2 * d..3 * d])
            .for_each(|(a, b)| *a += b);
        let mut tokens = Vec::with_capacity((self.window + 3) * d);
        tokens.extend_from_slice(&self.fusion_tokens[..d]);
        tokens.extend_from_slice(&x);
        tokens.extend_from_slice(&f_sem);
        tokens.extend_from_slice(&f_img);
        for b in &self.fusion_blocks {
            b.apply(&mut tokens);
        }
        Ok(self.fusion_norm.apply(&tokens[..d]))
    }

    /// The per-asset cache: first per-Gaussian layer on [g_i, z_i] (`z`: `[N, z_dim]` or
    /// zeros).
    pub fn prepare(&self, inputs: &AssetFeatures, z: Option<&[f32]>) -> Result<Prepared, String> {
        let n = inputs.len();
        if let Some(z) = z {
            if z.len() != n * self.z_dim {
                return Err(format!(
                    "local features z have {} values, expected {n} x {} = {}",
                    z.len(),
                    self.z_dim,
                    n * self.z_dim
                ));
            }
            if let Some(i) = z.iter().position(|v| !v.is_finite()) {
                return Err(format!("local feature z[{i}] is not finite"));
            }
        }
        if let Some(img) = inputs.image_feature() {
            if img.len() != self.img_dim {
                return Err(format!(
                    "image feature has {} values, the module expects {}",
                    img.len(),
                    self.img_dim
                ));
            }
        }
        let h = self.hidden;
        let zd = self.z_dim;
        let mut base = vec![0.0f32; n * h];
        let asset = inputs.asset();
        base.par_chunks_mut(CHUNK * h)
            .enumerate()
            .for_each(|(c, out)| {
                let first = c * CHUNK;
                let rows = first..first + out.len() / h;
                let chunk = fast::BaseChunk {
                    asset: &asset[rows.start * ASSET_DIM..rows.end * ASSET_DIM],
                    z: z.map(|z| &z[rows.start * zd..rows.end * zd]),
                    z_dim: zd,
                };
                fast::base_rows(&self.gauss_in, &chunk, out);
            });
        Ok(Prepared {
            n,
            hidden: h,
            sh_k: inputs.sh_k(),
            base,
            image: inputs.image_feature().map(<[f32]>::to_vec),
        })
    }

    /// Bounded residuals `[N, RAW_DIM]` (see [`Bounded`]) of a prepared asset for condition c.
    pub fn bounded(&self, prep: &Prepared, cond: &[f32]) -> Result<Bounded, String> {
        if prep.hidden != self.hidden {
            return Err(format!(
                "prepared with hidden width {}, the module has {}",
                prep.hidden, self.hidden
            ));
        }
        let h = self.hidden;
        let film = self.film.apply(cond);
        let (g1, rest) = film.split_at(h);
        let (b1, rest) = rest.split_at(h);
        let (g2, b2) = rest.split_at(h);
        let kernel = fast::Kernel {
            film: [g1, b1, g2, b2],
            mid: &self.gauss_mid,
            head: &self.head_padded,
            bounds: &self.bounds,
        };
        let mut out = vec![0.0f32; prep.n * RAW_DIM];
        out.par_chunks_mut(CHUNK * RAW_DIM)
            .zip(prep.base.par_chunks(CHUNK * h))
            .for_each(|(o, base)| fast::rows(&kernel, base, o));
        Ok(out)
    }

    /// The per-frame residual of a prepared asset in the animator's layout.
    pub fn residual(
        &self,
        prep: &Prepared,
        motion: &MotionWindow,
        sem: &SemanticCode,
    ) -> Result<avatar::GarmentResidual, String> {
        let cond = self.condition(motion, sem, prep.image.as_deref())?;
        let bounded = self.bounded(prep, &cond)?;
        Ok(to_residual(&bounded, prep.n, prep.sh_k))
    }

    /// Adapted skinning weights `[N, TOP_K]` over each Gaussian's top-K slots (Eq. 14).
    pub fn skin_slots(&self, inputs: &AssetFeatures, eps: f32) -> Vec<f32> {
        let n = inputs.len();
        let x = inputs.skin_input();
        let logw = inputs.log_w_hat(eps);
        let mut out = vec![0.0f32; n * TOP_K];
        let lw = self.bounds.lambda_w;
        out.par_chunks_mut(CHUNK * TOP_K)
            .enumerate()
            .for_each(|(c, o)| {
                let mut h1 = vec![0.0f32; self.skin_in.d_out];
                let mut h2 = vec![0.0f32; self.skin_mid.d_out];
                let mut dl = [0.0f32; TOP_K];
                for (k, orow) in o.chunks_exact_mut(TOP_K).enumerate() {
                    let i = c * CHUNK + k;
                    self.skin_in
                        .row(&x[i * SKIN_DIM..(i + 1) * SKIN_DIM], &mut h1);
                    h1.iter_mut().for_each(|v| *v = silu(*v));
                    self.skin_mid.row(&h1, &mut h2);
                    h2.iter_mut().for_each(|v| *v = silu(*v));
                    self.skin_out.row(&h2, &mut dl);
                    for s in 0..TOP_K {
                        orow[s] = logw[i * TOP_K + s] + lw * dl[s].tanh();
                    }
                    softmax(orow);
                }
            });
        out
    }
}

/// `l` with zero output columns appended up to `width`.
fn pad_columns(l: &Dense, width: usize) -> Dense {
    let w = width.max(l.d_out);
    let mut weight = vec![0.0; l.d_in * w];
    for (dst, src) in weight
        .chunks_exact_mut(w)
        .zip(l.weight.chunks_exact(l.d_out))
    {
        dst[..l.d_out].copy_from_slice(src);
    }
    let mut bias = vec![0.0; w];
    bias[..l.d_out].copy_from_slice(&l.bias);
    Dense {
        d_in: l.d_in,
        d_out: w,
        weight,
        bias,
    }
}

/// Splits bounded outputs into the animator's [`avatar::GarmentResidual`] (SH change in the DC
/// slot of `sh_k` coefficients).
pub fn to_residual(bounded: &[f32], n: usize, sh_k: usize) -> avatar::GarmentResidual {
    let mut r = avatar::GarmentResidual {
        dx: Vec::with_capacity(n),
        d_logit_opacity: Vec::with_capacity(n),
        d_log_scale: Vec::with_capacity(n),
        d_rotation: Vec::with_capacity(n),
        d_sh: vec![0.0; n * sh_k * 3],
        shading_gain: Vec::with_capacity(n),
    };
    for (i, o) in bounded.chunks_exact(RAW_DIM).enumerate() {
        r.dx.push([o[0], o[1], o[2]]);
        r.d_logit_opacity.push(o[3]);
        r.d_log_scale.push([o[4], o[5], o[6]]);
        r.d_rotation.push([o[7], o[8], o[9], o[10]]);
        r.d_sh[i * sh_k * 3..i * sh_k * 3 + 3].copy_from_slice(&o[11..14]);
        r.shading_gain.push(o[14]);
    }
    r
}
