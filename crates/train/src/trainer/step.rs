//! One training iteration on one (subject, frame, view) sample: the module's forward, the
//! frame rendered by the project's rasterizer, the image and shading losses with their image
//! gradients, the rasterizer backward, the chain back to the residuals, and the chain through
//! the module to its parameters.
//!
//! The per-Gaussian networks (the FiLM-modulated MLP with its bounded heads and the skinning
//! adapter) run forward and backward in plain Rust ([`dynamics::infer::backward`]); burn's
//! autodiff holds only the condition vector and FiLM projection. The loss handed to burn is a
//! surrogate, sum(FiLM vector * its gradient) + sum over those networks' parameters of
//! (parameter * its gradient), whose backward gives every parameter exactly the gradient of
//! the image, shading and regularising losses. The regularisers and their gradients are plain
//! Rust too ([`crate::loss::regular_grad`]).

use avatar::imaging::Projector;
use avatar::GarmentResidual;
use burn::nn::Linear;
use burn::tensor::{Device, Tensor, TensorData};
use dynamics::features::asset::TOP_K;
use dynamics::infer::backward::DenseGrad;
use dynamics::infer::InferModel;
use dynamics::model::RAW_DIM;
use dynamics::{GarmentDynamics, MotionWindow};
use render::{Camera, RenderOptions};

use crate::data::FrameData;
use crate::error::{Result, TrainError};
use crate::loss::chamfer::{silhouette_chamfer, ChamferLoss};
use crate::loss::image::{image_loss, ImageTarget};
use crate::loss::regular_grad::{regularisers_with_grads, PlainInputs};
use crate::loss::shading::{shading_loss, ShadingMasks};
use crate::trainer::subject::PreparedSubject;
use crate::trainer::TrainOptions;
use avatar::animate::backward::{lbs_frames, residual_grads, skin_slot_grads, SlotTable};

fn tensor2(values: Vec<f32>, cols: usize, device: &Device) -> Tensor<2> {
    let rows = values.len() / cols.max(1);
    Tensor::from_data(TensorData::new(values, [rows, cols]), device)
}

/// sum(W * G_W) + sum(b * G_b): the surrogate term whose backward gives `layer` the
/// gradient `g`.
fn dense_surrogate(layer: &Linear, g: DenseGrad, device: &Device) -> Tensor<1> {
    let w = layer.weight.val();
    let cols = w.dims()[1];
    let mut s = (w * tensor2(g.weight, cols, device)).sum();
    if let Some(b) = &layer.bias {
        let gb = Tensor::<1>::from_data(TensorData::new(g.bias, [cols]), device);
        s = s + (b.val() * gb).sum();
    }
    s
}

/// The current weights of `model` as the plain-Rust module.
fn plain_weights(model: &GarmentDynamics, cfg: &dynamics::DynamicsConfig) -> Result<InferModel> {
    let tensors = dynamics::weights::export(model).map_err(TrainError::Invalid)?;
    InferModel::from_tensors(cfg, &tensors).map_err(TrainError::Invalid)
}

/// Columns `from..from + cols` of each `RAW_DIM` row.
fn columns(rows: &[f32], from: usize, cols: usize) -> Vec<f32> {
    rows.chunks_exact(RAW_DIM)
        .flat_map(|r| r[from..from + cols].iter().copied())
        .collect()
}

/// Weight of the penalty on negative shadow responses (see [`sample_loss`]).
pub const RHO_DRIFT: f32 = 1e-2;

/// What one iteration measured.
#[derive(Clone, Debug, Default)]
pub struct StepReport {
    /// Image loss (weighted sum of its terms).
    pub image: f64,
    /// Shading loss (weighted).
    pub shading: f64,
    /// Regularisers (weighted sum).
    pub regular: f64,
    /// Every named term.
    pub terms: Vec<(String, f64)>,
}

impl StepReport {
    /// The mean of several samples' reports (terms matched by name, in the first's order).
    pub fn mean(mut reports: Vec<StepReport>) -> StepReport {
        if reports.len() <= 1 {
            return reports.pop().unwrap_or_default();
        }
        let n = reports.len() as f64;
        let mut out = StepReport {
            terms: reports[0]
                .terms
                .iter()
                .map(|(k, _)| (k.clone(), 0.0))
                .collect(),
            ..Default::default()
        };
        for r in &reports {
            out.image += r.image / n;
            out.shading += r.shading / n;
            out.regular += r.regular / n;
            for (k, v) in &r.terms {
                match out.terms.iter_mut().find(|(name, _)| name == k) {
                    Some((_, acc)) => *acc += v / n,
                    None => out.terms.push((k.clone(), v / n)),
                }
            }
        }
        out
    }
}

/// The truth of one target frame as the losses want it.
pub struct Target<'a> {
    /// The decoded frame.
    pub frame: &'a FrameData,
    /// Its camera.
    pub camera: &'a Camera,
    /// Background colour of the frames.
    pub background: [f32; 3],
}

/// The module's FiLM vectors `[F, 4 hidden]` at the frames `frames` of `poses` for
/// `subject`, as one burn expression of the condition vectors' parameters.
fn films_at(
    model: &GarmentDynamics,
    subject: &PreparedSubject,
    poses: &[body::Pose],
    frames: &[usize],
    fps: f32,
    cfg: &dynamics::DynamicsConfig,
    device: &Device,
) -> Result<Tensor<2>> {
    let motions = frames
        .iter()
        .map(|&t| Ok(MotionWindow::new(poses, t, fps, cfg)?.to_tensor(device)))
        .collect::<Result<Vec<_>>>()?;
    let sem = subject.semantic.to_tensor(device);
    let img = subject
        .features
        .image_feature()
        .map(|v| tensor2(v.to_vec(), v.len(), device));
    Ok(model.film.forward(model.conditions(motions, sem, img)))
}

/// Losses and the surrogate of one sample: returns the scalar to backpropagate and the report.
#[allow(clippy::too_many_arguments)]
pub fn sample_loss(
    model: &GarmentDynamics,
    subject: &mut PreparedSubject,
    poses: &[body::Pose],
    t: usize,
    fps: f32,
    target: &Target,
    opts: &TrainOptions,
    cfg: &dynamics::DynamicsConfig,
    device: &Device,
) -> Result<(Tensor<1>, StepReport)> {
    let infer = plain_weights(model, cfg)?;
    // The skinning adapter (Eq. 14): adapted top-K weights become the garment's skinning for
    // this sample, and their gradient (see `skin_slot_grads`) reaches F_skin.
    let skin = if opts.train_skin {
        let sf = infer.skin_forward(&subject.features, cfg.skin_eps);
        subject
            .animator
            .set_garment_skin(subject.features.skin_from_slots(&sf.weights))?;
        Some(sf)
    } else {
        None
    };
    let subject = &*subject;
    let anim = &subject.animator;
    let k3 = anim.canonical_cloud().sh_k() * 3;
    let prep = infer
        .prepare(&subject.features, None)
        .map_err(TrainError::Invalid)?;
    let n = prep.len();
    // The frames the module runs at: t, and t-1 and t-2 for the temporal regularisers.
    let temporal = opts.regular.temporal > 0.0 && t >= 2;
    let frames: Vec<usize> = if temporal {
        vec![t, t - 1, t - 2]
    } else {
        vec![t]
    };
    let films = films_at(model, subject, poses, &frames, fps, cfg, device)?;
    let films_v = dynamics::tensors::to_vec(films.clone())?;
    let width = films_v.len() / frames.len();
    let film_v = &films_v[..width];
    let fwd = infer
        .mlp_forward(&prep, film_v)
        .map_err(TrainError::Invalid)?;
    let residual = dynamics::infer::to_residual(&fwd.bounded, n, k3 / 3);
    let pose = &poses[t];
    let cloud = anim.frame(pose, Some(&residual))?;
    let cam = target.camera;
    let (w, h) = (cam.width as usize, cam.height as usize);
    let f = target.frame;
    if f.width as usize != w || f.height as usize != h {
        return Err(TrainError::Invalid(format!(
            "target frame is {}x{} but its camera is {w}x{h}",
            f.width, f.height
        )));
    }
    let ropts = RenderOptions {
        background: target.background,
        ..Default::default()
    };
    let rendered = render::render(&cloud, cam, &ropts)?;
    let garment = f.garment.clone().unwrap_or_else(|| vec![0.0; w * h]);
    // The base render (no dynamics) anchors reliable regions and is the shading reference.
    let base = if opts.image.anchor > 0.0 || opts.shading_weight > 0.0 {
        let c0 = anim.frame(pose, None)?;
        Some(render::render(&c0, cam, &ropts)?.rgb.data)
    } else {
        None
    };
    let tgt = ImageTarget {
        width: w,
        height: h,
        rgb: &f.rgb,
        person_mask: &f.person,
        garment_mask: &garment,
        background: target.background,
        anchor: base.as_ref().map(|b| crate::loss::image::Anchor {
            base_rgb: b,
            reliable: None,
        }),
    };
    let il = image_loss(&rendered.rgb.data, &rendered.alpha.data, &tgt, &opts.image)?;
    let mut g = render::backward(&cloud, cam, &rendered.state, &il.dl_drgb, &il.dl_dalpha)?;
    let chamfer = chamfer_into(
        &cloud,
        anim.num_garment(),
        cam,
        f,
        &garment,
        &rendered.alpha.data,
        opts,
        &mut g,
    )?;
    let frames = lbs_frames(anim, pose)?;
    let mut rg = residual_grads(anim, &frames, &residual, &g)?;
    let mut report = StepReport {
        image: il.total,
        ..Default::default()
    };
    for (n, v) in &il.terms {
        report.terms.push((n.to_string(), *v));
    }
    if let Some(ch) = chamfer {
        report.image += ch.total;
        report.terms.push(("chamfer_outside".into(), ch.terms[0]));
        report.terms.push(("chamfer_uncovered".into(), ch.terms[1]));
    }
    push_diagnostics(&residual, &mut report);
    // Shading branch (Eq. 18-19): the gain rendered as a grey image against the darken-only
    // pseudo target of the true frame over the base render.
    if opts.shading_weight > 0.0 {
        if let Some(b) = &base {
            let nb = anim.len() - anim.num_garment();
            let mut colours = vec![1.0f32; anim.len() * 3];
            for (i, &gn) in residual.shading_gain.iter().enumerate() {
                colours[(nb + i) * 3..(nb + i) * 3 + 3].fill(gn);
            }
            let white = RenderOptions {
                background: [1.0; 3],
                ..Default::default()
            };
            let s_out = render::render_colors(&cloud, &colours, cam, &white)?;
            let s_hat: Vec<f32> = s_out.rgb.data.chunks(3).map(|c| c[0]).collect();
            let masks = ShadingMasks {
                garment: &garment,
                person: Some(&f.person),
            };
            let (sl, ds) = shading_loss(&s_hat, &f.rgb, b, masks, w, h, &opts.shading)?;
            let ds_rgb: Vec<f32> = ds
                .iter()
                .flat_map(|&d| {
                    let d = d * opts.shading_weight;
                    [d, 0.0, 0.0]
                })
                .collect();
            let zero_a = vec![0.0f32; w * h];
            let sg = render::backward(&cloud, cam, &s_out.state, &ds_rgb, &zero_a)?;
            for (i, gg) in rg.gain.iter_mut().enumerate() {
                *gg += sg.colors[(nb + i) * 3];
            }
            report.shading = sl * opts.shading_weight as f64;
            report.terms.push(("shading".into(), report.shading));
        }
    }
    // Regularisers on the outputs (the previous frames' positions for the temporal term),
    // with their gradients.
    let (dx_v, scale_v) = (columns(&fwd.bounded, 0, 3), columns(&fwd.bounded, 4, 3));
    let (sh_v, gain_v) = (
        columns(&fwd.bounded, 11, 3),
        columns(&fwd.bounded, RAW_DIM - 1, 1),
    );
    // The module at t-1 and t-2 from the current weights: the temporal regularisers pull
    // frame t towards the smooth continuation of the earlier frames and, through these
    // frames' own passes, the earlier frames towards frame t.
    let prev = if temporal {
        let at = |k: usize| {
            infer
                .mlp_forward(&prep, &films_v[k * width..(k + 1) * width])
                .map_err(TrainError::Invalid)
        };
        Some([at(1)?, at(2)?])
    } else {
        None
    };
    let prev_dx = prev.as_ref().map(|[p1, p2]| {
        (
            columns(&p1.bounded, 0, 3),
            columns(&p2.bounded, 0, 3),
            columns(&p1.bounded, RAW_DIM - 1, 1),
        )
    });
    let reg = regularisers_with_grads(
        &PlainInputs {
            dx: &dx_v,
            dx_prev: prev_dx.as_ref().map(|p| p.0.as_slice()),
            dx_prev2: prev_dx.as_ref().map(|p| p.1.as_slice()),
            d_log_scale: Some(&scale_v),
            d_sh: Some((&sh_v, 3)),
            gain: Some(&gain_v),
            gain_prev: prev_dx.as_ref().map(|p| p.2.as_slice()),
            skin_delta: skin.as_ref().map(|sf| (sf.delta.as_slice(), TOP_K)),
        },
        &subject.graph,
        Some(&subject.boundary),
        &opts.regular,
    )?;
    report.regular = reg.total;
    for (n, v) in &reg.terms {
        report.terms.push((n.to_string(), *v));
    }
    let (g_dx, g_scale, g_sh, g_gain) = (&reg.dx, &reg.d_log_scale, &reg.d_sh, &reg.gain);
    // Every output's gradient: the image's (through the rasterizer) plus the regularisers'.
    let mut g_out = vec![0.0f32; n * RAW_DIM];
    for (i, row) in g_out.chunks_exact_mut(RAW_DIM).enumerate() {
        for c in 0..3 {
            row[c] = rg.dx[i][c] + g_dx[i * 3 + c];
            row[4 + c] = rg.d_log_scale[i][c] + g_scale[i * 3 + c];
            row[11 + c] = rg.d_sh_dc[i][c] + g_sh[i * 3 + c];
        }
        row[3] = rg.d_logit_opacity[i];
        row[7..11].copy_from_slice(&rg.d_rotation[i]);
        row[RAW_DIM - 1] = rg.gain[i] + g_gain[i];
    }
    // Keep the shadow response near the clamp: below rho = 0 the gain is held at 1 and only the
    // straight-through gradient moves rho, which would otherwise drift without bound. The
    // penalty RHO_DRIFT * mean(min(rho, 0)^2) and its gradient.
    let nr = n.max(1) as f32;
    let g_rho: Vec<f32> = fwd
        .rho
        .iter()
        .map(|&r| RHO_DRIFT * 2.0 * r.min(0.0) / nr)
        .collect();
    let asset = subject.features.asset();
    let mut mg = infer
        .mlp_backward(&prep, asset, &fwd, &g_out, &g_rho)
        .map_err(TrainError::Invalid)?;
    let mut g_films = vec![0.0f32; films_v.len()];
    g_films[..width].copy_from_slice(&mg.film);
    // The temporal terms' gradients through the frames t-1 and t-2 (their own FiLM vectors).
    if let Some(earlier) = prev {
        let grads = [(&reg.dx_prev, Some(&reg.gain_prev)), (&reg.dx_prev2, None)];
        for (k, (fwd_k, (g_dx_prev, g_gain_prev))) in earlier.iter().zip(grads).enumerate() {
            let mut g_prev = vec![0.0f32; n * RAW_DIM];
            for (i, row) in g_prev.chunks_exact_mut(RAW_DIM).enumerate() {
                row[..3].copy_from_slice(&g_dx_prev[i * 3..i * 3 + 3]);
                if let Some(gg) = g_gain_prev {
                    row[RAW_DIM - 1] = gg[i];
                }
            }
            let gp = infer
                .mlp_backward(&prep, asset, fwd_k, &g_prev, &vec![0.0; n])
                .map_err(TrainError::Invalid)?;
            mg.add_parameters(&gp);
            g_films[(k + 1) * width..(k + 2) * width].copy_from_slice(&gp.film);
        }
    }
    let mut sur = (films * tensor2(g_films, width, device)).sum()
        + dense_surrogate(&model.gauss_in, mg.gauss_in, device)
        + dense_surrogate(&model.gauss_mid, mg.gauss_mid, device)
        + dense_surrogate(&model.gauss_head, mg.gauss_head, device);
    if let Some(sf) = &skin {
        let table = SlotTable {
            joints: subject.features.top_joints(),
            count: subject.features.top_count(),
            slots: TOP_K,
        };
        let gw = skin_slot_grads(anim, pose, &table, &residual, &g)?;
        let sg = infer
            .skin_backward(&subject.features, sf, &gw, &reg.skin_delta)
            .map_err(TrainError::Invalid)?;
        sur = sur
            + dense_surrogate(&model.skin_in, sg.skin_in, device)
            + dense_surrogate(&model.skin_mid, sg.skin_mid, device)
            + dense_surrogate(&model.skin_out, sg.skin_out, device);
    }
    Ok((sur, report))
}

/// What the module currently does (diagnostics, not losses).
fn push_diagnostics(residual: &GarmentResidual, report: &mut StepReport) {
    let ng = residual.dx.len().max(1) as f64;
    let dx_mm = residual
        .dx
        .iter()
        .map(|d| ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) as f64).sqrt())
        .sum::<f64>()
        / ng
        * 1e3;
    let gain_mean = residual.shading_gain.iter().map(|&g| g as f64).sum::<f64>() / ng;
    let gain_min = residual.shading_gain.iter().fold(1.0f32, |a, &g| a.min(g)) as f64;
    report.terms.push(("diag_dx_mean_mm".into(), dx_mm));
    report.terms.push(("diag_gain_mean".into(), gain_mean));
    report.terms.push(("diag_gain_min".into(), gain_min));
}

/// Step of the numerical projection Jacobian, metres (the projection is smooth at this scale).
const PROJECTION_STEP: f32 = 1e-3;

/// The silhouette chamfer of the posed garment centres (see [`crate::loss::chamfer`]), its
/// gradient chained through the camera projection into `g.means`; `None` when both of its
/// weights are 0.
#[allow(clippy::too_many_arguments)]
fn chamfer_into(
    cloud: &render::GaussianCloud,
    num_garment: usize,
    cam: &Camera,
    f: &FrameData,
    garment: &[f32],
    alpha: &[f32],
    opts: &TrainOptions,
    g: &mut render::Gradients,
) -> Result<Option<ChamferLoss>> {
    let p = &opts.chamfer;
    if !(p.outside > 0.0 || p.uncovered > 0.0) {
        return Ok(None);
    }
    let (w, h) = (cam.width as usize, cam.height as usize);
    let proj = Projector::new(cam);
    let nb = cloud.means.len() - num_garment;
    let means = &cloud.means[nb..];
    let centres: Vec<Option<[f32; 2]>> = means
        .iter()
        .map(|&x| proj.project(x).map(|q| [q[0], q[1]]))
        .collect();
    let person: Vec<bool> = f.person.iter().map(|&m| m > 0.5).collect();
    let gmask: Vec<bool> = garment.iter().map(|&m| m > 0.5).collect();
    let ch = silhouette_chamfer(&centres, &person, &gmask, alpha, w, h, p)?;
    for (i, gu) in ch.grad.iter().enumerate() {
        let (Some(u0), true) = (centres[i], gu[0] != 0.0 || gu[1] != 0.0) else {
            continue;
        };
        for axis in 0..3 {
            let mut x = means[i];
            x[axis] += PROJECTION_STEP;
            if let Some(u1) = proj.project(x) {
                g.means[nb + i][axis] +=
                    (gu[0] * (u1[0] - u0[0]) + gu[1] * (u1[1] - u0[1])) / PROJECTION_STEP;
            }
        }
    }
    Ok(Some(ch))
}

#[cfg(test)]
mod tests {
    use super::StepReport;

    #[test]
    fn mean_report_averages_totals_and_terms_by_name() {
        let r = |img: f64, terms: &[(&str, f64)]| StepReport {
            image: img,
            shading: 2.0 * img,
            regular: 1.0,
            terms: terms.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        };
        let m = StepReport::mean(vec![
            r(1.0, &[("l1", 1.0), ("ssim", 4.0)]),
            r(3.0, &[("ssim", 2.0), ("l1", 3.0), ("temporal", 6.0)]),
        ]);
        assert_eq!((m.image, m.shading, m.regular), (2.0, 4.0, 1.0));
        let names: Vec<&str> = m.terms.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(names, ["l1", "ssim", "temporal"]);
        // A term only one sample has counts as 0 in the others.
        let values: Vec<f64> = m.terms.iter().map(|(_, v)| *v).collect();
        assert_eq!(values, [2.0, 3.0, 3.0]);
        let one = StepReport::mean(vec![r(5.0, &[("l1", 7.0)])]);
        assert_eq!((one.image, one.terms[0].1), (5.0, 7.0));
        assert_eq!(StepReport::mean(Vec::new()).image, 0.0);
    }
}
