//! `--refine N`: N steps of photometric optimisation of a static avatar against its photo with
//! the differentiable rasterizer. Adam on the base colour (SH DC), the opacity, the log-scales,
//! the offset length along the canonical normal and a shift across the view ray (in pixels);
//! the loss is L1 inside the person mask plus a small L2 term pulling the rendered alpha to the
//! mask. The steps run in two stages: most at up to 0.4 MP, the last share at up to 1 MP,
//! where the silhouette's last pixel is resolved. Posing goes through the fixed LBS
//! transforms of theta_0: the posed centre is `A_i x_i + b_i` with the blended 3x3 frame `A_i`,
//! so the offset gradient is `dL/dmean . (A_i n_i)` and a posed shift `d` is the canonical
//! offset `A_i^-1 d`. Deterministic (the rasterizer's backward reduces in a fixed order;
//! everything here is sequential or per-Gaussian).

use glam::{Mat3, Vec3};
use rayon::prelude::*;

use super::StaticInput;
use crate::canonical::CanonicalBody;
use crate::error::{AvatarError, Result};
use crate::gaussians::AvatarGaussians;
use crate::imaging::rgb_to_f32;

/// Settings of the refinement.
#[derive(Clone, Debug, PartialEq)]
pub struct RefineOptions {
    /// Number of Adam steps.
    pub steps: usize,
    /// Learning rate of the SH DC coefficients.
    pub lr_colour: f32,
    /// Learning rate of the logit opacities.
    pub lr_opacity: f32,
    /// Learning rate of the log-scales (0.04: the silhouette's Gaussians shrink to its hard
    /// edge within the steps; 0.005 left the shared photos 0.2-1.1 dB lower, BENCHMARKS "The
    /// silhouette's edge").
    pub lr_scale: f32,
    /// Learning rate of the offset length along the normal (metres).
    pub lr_offset: f32,
    /// Learning rate of the shift across the view ray (pixels of the refined resolution): the
    /// Gaussians slide onto the photo's edges, which the fitted surface misses by a pixel or two
    /// (0.3: 0.1 left the shared photos 0.1-1.2 dB lower, 0.5 was no better; BENCHMARKS "The
    /// hidden Gaussians' shapes, the matte and the border").
    pub lr_shift: f32,
    /// Weight of the alpha-vs-mask L2 term.
    pub alpha_weight: f32,
    /// Offset lengths are kept in `[min, max]` metres.
    pub offset_range: [f32; 2],
    /// Log-scales are kept at most this.
    pub max_log_scale: f32,
    /// Render background; `None`: the photo's mean colour outside the person mask.
    pub background: Option<[f32; 3]>,
    /// Refine the colours of only the Gaussians the photo sees (the backbone's visibility);
    /// the hidden ones keep their colours and follow the photo in shape only.
    pub seen_only: bool,
    /// Photos with more pixels are refined at an integer box-downscaled resolution with at
    /// most this many pixels (0: always full resolution).
    pub max_pixels: usize,
    /// The share of the `steps` (rounded) run last at up to [`RefineOptions::fine_max_pixels`]:
    /// the silhouette's last pixel, where most of a re-render's error lies, is finer than the
    /// coarse resolution.
    pub fine_share: f32,
    /// The most pixels of the fine steps (0: full resolution).
    pub fine_max_pixels: usize,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            steps: 0,
            lr_colour: 0.02,
            lr_opacity: 0.05,
            lr_scale: 0.04,
            lr_offset: 2e-4,
            lr_shift: 0.3,
            alpha_weight: 0.2,
            offset_range: [-0.01, 0.2],
            max_log_scale: (0.05f32).ln(),
            background: None,
            seen_only: true,
            max_pixels: 400_000,
            fine_share: 0.2,
            fine_max_pixels: 1_000_000,
        }
    }
}

impl RefineOptions {
    /// How many of the steps run at the fine resolution ([`RefineOptions::fine_share`]).
    pub fn fine_steps(&self) -> usize {
        ((self.steps as f32 * self.fine_share.clamp(0.0, 1.0)).round() as usize).min(self.steps)
    }

    /// These settings split into the coarse stage's and the fine stage's, each run on its own
    /// (Adam restarts at each stage either way).
    pub fn split_stages(&self) -> (RefineOptions, RefineOptions) {
        let fine = self.fine_steps();
        (
            RefineOptions {
                steps: self.steps - fine,
                fine_share: 0.0,
                ..self.clone()
            },
            RefineOptions {
                steps: fine,
                fine_share: 1.0,
                ..self.clone()
            },
        )
    }
}

/// Largest image-plane shift (pixels of the refined resolution) of a Gaussian.
const MAX_SHIFT_PX: f32 = 3.0;

/// One Adam state over a flat parameter vector.
struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
    lr: f32,
}

impl Adam {
    fn new(n: usize, lr: f32) -> Self {
        Adam {
            m: vec![0.0; n],
            v: vec![0.0; n],
            lr,
        }
    }

    /// One step at time `t` (1-based).
    fn step(&mut self, x: &mut [f32], g: &[f32], t: usize) {
        const B1: f32 = 0.9;
        const B2: f32 = 0.999;
        let c1 = 1.0 - B1.powi(t as i32);
        let c2 = 1.0 - B2.powi(t as i32);
        let lr = self.lr;
        x.par_iter_mut()
            .zip(self.m.par_iter_mut())
            .zip(self.v.par_iter_mut())
            .zip(g.par_iter())
            .with_min_len(4096)
            .for_each(|(((x, m), v), &g)| {
                *m = B1 * *m + (1.0 - B1) * g;
                *v = B2 * *v + (1.0 - B2) * g * g;
                *x -= lr * (*m / c1) / ((*v / c2).sqrt() + 1e-15);
            });
    }
}

/// Result of a refinement.
#[derive(Clone, Debug, Default)]
pub struct RefineReport {
    /// PSNR inside the person mask before each step of a stage and after its last one, the
    /// stages one after the other (each at its own resolution); each stage keeps the parameters
    /// of its best.
    pub psnr: Vec<f32>,
    /// Per stage: its steps, its downscale factor, and its PSNR before the first step and at
    /// its best.
    pub stages: Vec<StageSummary>,
    /// Loss before each step.
    pub loss: Vec<f32>,
    /// Seconds in all.
    pub seconds: f64,
}

/// What one stage of a refinement did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageSummary {
    /// Adam steps.
    pub steps: usize,
    /// The integer box-downscale factor of its resolution.
    pub factor: usize,
    /// PSNR inside the person mask before the first step.
    pub first_psnr: f32,
    /// The best PSNR, whose parameters the stage kept.
    pub best_psnr: f32,
}

/// Refines `g` in place against the photo of `input` (posed by `input.pose0` on `body`).
pub fn refine(
    body: &CanonicalBody,
    g: &mut AvatarGaussians,
    input: &StaticInput,
    opts: &RefineOptions,
) -> Result<RefineReport> {
    refine_some(body, g, input, opts, &vec![Freedom::Free; g.len()], None)
}

/// What the refinement may change of one Gaussian.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Freedom {
    /// Nothing: every parameter stays.
    Fixed,
    /// Everything but the colour: a side or back Gaussian that the photo shows only at the
    /// silhouette, where its footprint must end at the photo's edge. The photo says nothing
    /// about its colour, and a gradient from the input view alone would paint the front's
    /// silhouette colours onto the sides it does not show.
    Shape,
    /// Every parameter.
    Free,
}

/// As [`refine`], changing each Gaussian as far as its `freedom` allows.
///
/// The colour term reads the pixels of `input.person_mask`; the rendered alpha is pulled to
/// `coverage` (the same size) when given, else to that mask: a mask whose border was cleaned
/// of the background the network's mask takes in ([`super::front::clean_border`]) lets the
/// colour term see those pixels as the background they are while the alpha term empties them.
pub fn refine_some(
    body: &CanonicalBody,
    g: &mut AvatarGaussians,
    input: &StaticInput,
    opts: &RefineOptions,
    freedom: &[Freedom],
    coverage: Option<&[f32]>,
) -> Result<RefineReport> {
    let t0 = std::time::Instant::now();
    super::projective::check_input(input)?;
    let n = g.len();
    if freedom.len() != n {
        return Err(AvatarError::Invalid(format!(
            "refine: {n} Gaussians but {} freedom flags",
            freedom.len()
        )));
    }
    if let Some(c) = coverage.filter(|c| c.len() != input.person_mask.len()) {
        return Err(AvatarError::Invalid(format!(
            "refine: the coverage mask has {} pixels, the person mask {}",
            c.len(),
            input.person_mask.len()
        )));
    }
    let mut report = RefineReport::default();
    if opts.steps == 0 || n == 0 {
        return Ok(report);
    }
    let fine = opts.fine_steps();
    let stages = [
        (opts.steps - fine, opts.max_pixels),
        (fine, opts.fine_max_pixels),
    ];
    for (steps, max_pixels) in stages.into_iter().filter(|s| s.0 > 0) {
        let r = refine_stage(
            body,
            g,
            input,
            &Stage {
                opts,
                steps,
                max_pixels,
            },
            freedom,
            coverage,
        )?;
        report.psnr.extend(r.psnr);
        report.loss.extend(r.loss);
        report.stages.extend(r.stages);
    }
    report.seconds = t0.elapsed().as_secs_f64();
    Ok(report)
}

/// One run of Adam steps at one resolution.
struct Stage<'a> {
    opts: &'a RefineOptions,
    steps: usize,
    max_pixels: usize,
}

/// [`refine_some`]'s steps at one resolution (the stage's pixels at most); the best step's
/// parameters are kept.
fn refine_stage(
    body: &CanonicalBody,
    g: &mut AvatarGaussians,
    input: &StaticInput,
    stage: &Stage,
    freedom: &[Freedom],
    coverage: Option<&[f32]>,
) -> Result<RefineReport> {
    let opts = stage.opts;
    let n = g.len();
    let mut report = RefineReport::default();
    let (w0, h0) = (input.camera.width as usize, input.camera.height as usize);
    let max_pixels = stage.max_pixels;
    let f = if max_pixels > 0 && w0 * h0 > max_pixels {
        ((w0 * h0) as f64 / max_pixels as f64).sqrt().ceil() as usize
    } else {
        1
    };
    let (photo, soft, cam_small) =
        downscale(&rgb_to_f32(input.photo), input.person_mask, input.camera, f);
    let cam = &cam_small;
    let (w, h) = (cam.width as usize, cam.height as usize);
    let mask: Vec<bool> = soft.iter().map(|&m| m >= 0.5).collect();
    let alpha_target: Vec<f32> = match coverage {
        Some(c) => box_mask(c, w0, h0, f),
        None => soft.clone(),
    };
    let n_mask = mask.iter().filter(|&&m| m).count();
    if n_mask == 0 {
        return Err(AvatarError::Invalid(
            "refine: the person mask is empty".into(),
        ));
    }

    // Fixed posing: posed centre of the current state and d(posed)/d(offset length).
    let transforms = body.transforms_to(input.pose0)?;
    let (mut cloud, _) = g.posed_cloud(body, &transforms)?;
    let canon = g.canonical_means(body);
    let mut frames = vec![[0.0f32; 9]; n];
    let mut posed0 = vec![[0.0f32; 3]; n];
    body::lbs::skin_points_and_frames(&transforms, &canon, &g.skin, &mut posed0, &mut frames)?;
    let normals: Vec<Vec3> = (0..n)
        .into_par_iter()
        .with_min_len(2048)
        .map(|i| Vec3::from(body.normal(&g.anchor(i))))
        .collect();
    let dirs: Vec<Vec3> = frames
        .par_iter()
        .zip(&normals)
        .with_min_len(2048)
        .map(|(f, nrm)| Mat3::from_cols_array(f).transpose() * *nrm)
        .collect();
    let len0: Vec<f32> = g
        .offsets
        .iter()
        .zip(&normals)
        .map(|(d, nrm)| Vec3::from(*d).dot(*nrm))
        .collect();
    // Any tangential part of the offsets is kept as it is.
    let tangential: Vec<Vec3> = g
        .offsets
        .iter()
        .zip(&normals)
        .zip(&len0)
        .map(|((d, nrm), l)| Vec3::from(*d) - *nrm * *l)
        .collect();

    let k3 = g.sh_k() * 3;
    let mut dc: Vec<f32> = (0..n)
        .flat_map(|i| [g.sh[i * k3], g.sh[i * k3 + 1], g.sh[i * k3 + 2]])
        .collect();
    let mut op = g.logit_opacities.clone();
    let mut sc: Vec<f32> = g.log_scales.iter().flatten().copied().collect();
    let mut len = len0.clone();
    // Image-plane shift (pixels of this resolution) and its world axes per Gaussian.
    let lr_shift = opts.lr_shift;
    let proj = crate::imaging::Projector::new(cam);
    let c2w = proj.camera_to_world();
    let px_world: Vec<f32> = posed0
        .iter()
        .map(|&p| proj.to_camera(p)[2].max(0.01) / proj.focal())
        .collect();
    let (right, down) = (c2w.col(0), c2w.col(1));
    let mut shift = vec![0.0f32; 2 * n];
    let mut g_shift = vec![0.0f32; 2 * n];
    let mut a_shift = Adam::new(2 * n, lr_shift);
    let mut a_dc = Adam::new(3 * n, opts.lr_colour);
    let mut a_op = Adam::new(n, opts.lr_opacity);
    let mut a_sc = Adam::new(3 * n, opts.lr_scale);
    let mut a_len = Adam::new(n, opts.lr_offset);
    let ro = render::RenderOptions {
        background: opts
            .background
            .unwrap_or_else(|| crate::imaging::mean_background(input.photo, input.person_mask)),
        ..Default::default()
    };
    let inv = 1.0 / (3.0 * n_mask as f32);
    let inv_a = opts.alpha_weight / (w * h) as f32;
    let mut g_dc = vec![0.0f32; 3 * n];
    let mut g_sc = vec![0.0f32; 3 * n];
    let mut g_len = vec![0.0f32; n];
    // The parameters of the step whose render matched the photo best (the first steps of Adam
    // can overshoot; a short refinement never leaves the avatar worse than it found it).
    type Params = (f32, Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>);
    let mut best: Option<Params> = None;
    for t in 0..=stage.steps {
        // Write the parameters into the posed cloud.
        for i in 0..n {
            let s = &mut cloud.sh[i * k3..i * k3 + 3];
            s.copy_from_slice(&dc[i * 3..i * 3 + 3]);
            cloud.log_scales[i] = [sc[i * 3], sc[i * 3 + 1], sc[i * 3 + 2]];
            let p = Vec3::from(posed0[i])
                + dirs[i] * (len[i] - len0[i])
                + (right * shift[2 * i] + down * shift[2 * i + 1]) * px_world[i];
            cloud.means[i] = p.to_array();
        }
        cloud.logit_opacities.copy_from_slice(&op);
        let out = render::render(&cloud, cam, &ro)?;
        let rgb = &out.rgb.data;
        let alpha = &out.alpha.data;
        let mut dl_rgb = vec![0.0f32; w * h * 3];
        let mut dl_a = vec![0.0f32; w * h];
        let (mut l1, mut la, mut se) = (0.0f64, 0.0f64, 0.0f64);
        for p in 0..w * h {
            let target = alpha_target[p];
            let da = alpha[p] - target;
            la += (da * da) as f64;
            dl_a[p] = 2.0 * inv_a * da;
            if mask[p] {
                for c in 0..3 {
                    let d = rgb[p * 3 + c] - photo[p * 3 + c];
                    l1 += d.abs() as f64;
                    se += (d * d) as f64;
                    dl_rgb[p * 3 + c] = inv * d.signum();
                }
            }
        }
        let mse = se / (3 * n_mask) as f64;
        let psnr = (10.0 * (1.0 / mse.max(1e-12)).log10()) as f32;
        report.psnr.push(psnr);
        if best.as_ref().is_none_or(|b| psnr > b.0) {
            best = Some((
                psnr,
                dc.clone(),
                op.clone(),
                sc.clone(),
                len.clone(),
                shift.clone(),
            ));
        }
        report
            .loss
            .push((l1 * inv as f64 + la * inv_a as f64) as f32);
        if t == stage.steps {
            break;
        }
        let mut gr = render::backward(&cloud, cam, &out.state, &dl_rgb, &dl_a)?;
        for i in 0..n {
            if freedom[i] == Freedom::Fixed {
                g_dc[i * 3..i * 3 + 3].fill(0.0);
                g_sc[i * 3..i * 3 + 3].fill(0.0);
                g_len[i] = 0.0;
                g_shift[2 * i] = 0.0;
                g_shift[2 * i + 1] = 0.0;
                gr.logit_opacities[i] = 0.0;
                continue;
            }
            let dm = Vec3::from(gr.means[i]);
            g_shift[2 * i] = dm.dot(right) * px_world[i];
            g_shift[2 * i + 1] = dm.dot(down) * px_world[i];
            g_dc[i * 3..i * 3 + 3].copy_from_slice(&gr.sh[i * k3..i * k3 + 3]);
            g_sc[i * 3..i * 3 + 3].copy_from_slice(&gr.log_scales[i]);
            g_len[i] = Vec3::from(gr.means[i]).dot(dirs[i]);
            if freedom[i] == Freedom::Shape {
                g_dc[i * 3..i * 3 + 3].fill(0.0);
            }
        }
        let step = t + 1;
        a_dc.step(&mut dc, &g_dc, step);
        a_op.step(&mut op, &gr.logit_opacities, step);
        a_sc.step(&mut sc, &g_sc, step);
        a_len.step(&mut len, &g_len, step);
        if lr_shift > 0.0 {
            a_shift.step(&mut shift, &g_shift, step);
        }
        for i in (0..n).filter(|&i| freedom[i] != Freedom::Fixed) {
            sc[i * 3..i * 3 + 3]
                .iter_mut()
                .for_each(|s| *s = s.min(opts.max_log_scale));
            op[i] = op[i].clamp(-8.0, 8.0);
            len[i] = len[i].clamp(opts.offset_range[0], opts.offset_range[1]);
            shift[2 * i] = shift[2 * i].clamp(-MAX_SHIFT_PX, MAX_SHIFT_PX);
            shift[2 * i + 1] = shift[2 * i + 1].clamp(-MAX_SHIFT_PX, MAX_SHIFT_PX);
        }
    }
    if let Some((_, b_dc, b_op, b_sc, b_len, b_shift)) = best {
        (dc, op, sc, len, shift) = (b_dc, b_op, b_sc, b_len, b_shift);
    }
    for i in 0..n {
        g.sh[i * k3..i * k3 + 3].copy_from_slice(&dc[i * 3..i * 3 + 3]);
        g.log_scales[i] = [sc[i * 3], sc[i * 3 + 1], sc[i * 3 + 2]];
        let mut off = tangential[i] + normals[i] * len[i];
        if shift[2 * i] != 0.0 || shift[2 * i + 1] != 0.0 {
            let blend = Mat3::from_cols_array(&frames[i]).transpose();
            if blend.determinant().abs() > 1e-8 {
                let d = (right * shift[2 * i] + down * shift[2 * i + 1]) * px_world[i];
                off += blend.inverse() * d;
            }
        }
        g.offsets[i] = off.to_array();
    }
    g.logit_opacities.copy_from_slice(&op);
    report.stages.push(StageSummary {
        steps: stage.steps,
        factor: f,
        first_psnr: report.psnr.first().copied().unwrap_or(f32::NAN),
        best_psnr: report.psnr.iter().copied().fold(f32::NAN, f32::max),
    });
    Ok(report)
}

/// Box-downscales photo `[h*w*3]` and mask by the integer factor `f` (edge pixels dropped)
/// and scales the camera to match: pixel (i', j') covers source pixels [f i', f i' + f).
pub fn downscale(
    photo: &[f32],
    mask: &[f32],
    cam: &render::Camera,
    f: usize,
) -> (Vec<f32>, Vec<f32>, render::Camera) {
    if f <= 1 {
        return (photo.to_vec(), mask.to_vec(), cam.clone());
    }
    let (w, h) = (cam.width as usize, cam.height as usize);
    let (ws, hs) = ((w / f).max(1), (h / f).max(1));
    let s = 1.0 / f as f32;
    let c = render::Camera {
        width: ws as u32,
        height: hs as u32,
        fx: cam.fx * s,
        fy: cam.fy * s,
        cx: cam.cx * s,
        cy: cam.cy * s,
        viewmat: cam.viewmat,
    };
    (box_down(photo, w, h, 3, f), box_mask(mask, w, h, f), c)
}

/// Box-downscales a one-channel `w x h` mask by the integer factor `f` as [`downscale`] does.
pub fn box_mask(mask: &[f32], w: usize, h: usize, f: usize) -> Vec<f32> {
    box_down(mask, w, h, 1, f)
}

/// Box-downscales an interleaved `w x h` image of `channels` channels by the integer factor
/// `f` (edge pixels dropped).
fn box_down(src: &[f32], w: usize, h: usize, channels: usize, f: usize) -> Vec<f32> {
    if f <= 1 {
        return src.to_vec();
    }
    let (ws, hs) = ((w / f).max(1), (h / f).max(1));
    let mut out = vec![0.0f32; ws * hs * channels];
    let inv = 1.0 / (f * f) as f32;
    for i in 0..hs {
        for j in 0..ws {
            let o = (i * ws + j) * channels;
            for y in i * f..((i + 1) * f).min(h) {
                for x in j * f..((j + 1) * f).min(w) {
                    let k = (y * w + x) * channels;
                    for c in 0..channels {
                        out[o + c] += src[k + c] * inv;
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_split_the_steps() {
        let o = RefineOptions {
            steps: 50,
            ..Default::default()
        };
        let (coarse, fine) = o.split_stages();
        assert_eq!((coarse.steps, fine.steps), (40, 10));
        assert_eq!((coarse.fine_steps(), fine.fine_steps()), (0, 10));
        let none = RefineOptions::default().split_stages();
        assert_eq!((none.0.steps, none.1.steps), (0, 0));
    }
}
