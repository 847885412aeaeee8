//! One training iteration on one (subject, frame, view) sample: the module's forward on the
//! autodiff device, the frame rendered by the project's rasterizer, the image and shading
//! losses with their image gradients, the rasterizer backward, the chain back to the
//! residuals, and a surrogate loss sum(residual * dL/d residual) plus the regularisers, whose
//! backward gives the network exactly the gradient of the image loss.

use avatar::imaging::Projector;
use avatar::GarmentResidual;
use burn::tensor::{Device, Tensor, TensorData};
use dynamics::tensors::AssetTensors;
use dynamics::{DynamicsOutputs, GarmentDynamics, MotionWindow};
use render::{Camera, RenderOptions};

use crate::data::FrameData;
use crate::error::{Result, TrainError};
use crate::loss::chamfer::{silhouette_chamfer, ChamferLoss};
use crate::loss::image::{image_loss, ImageTarget};
use crate::loss::regular::{regularisers, RegularInputs};
use crate::loss::shading::{shading_loss, ShadingMasks};
use crate::trainer::subject::PreparedSubject;
use crate::trainer::TrainOptions;
use avatar::animate::backward::{
    lbs_frames, residual_grads, skin_slot_grads, ResidualGrads, SlotTable,
};

/// The residual of a forward pass, read back into the animator's layout (d_sh in the DC slot
/// of each Gaussian's `k3` coefficients).
pub fn to_residual(out: &DynamicsOutputs, k3: usize) -> Result<GarmentResidual> {
    let v = |t: &Tensor<2>| dynamics::tensors::to_vec(t.clone()).map_err(TrainError::from);
    let dx = v(&out.dx)?;
    let n = dx.len() / 3;
    let three = |x: Vec<f32>| x.chunks(3).map(|c| [c[0], c[1], c[2]]).collect::<Vec<_>>();
    let dsh = v(&out.d_sh)?;
    let mut d_sh = vec![0.0f32; n * k3];
    for i in 0..n {
        d_sh[i * k3..i * k3 + 3].copy_from_slice(&dsh[i * 3..i * 3 + 3]);
    }
    Ok(GarmentResidual {
        dx: three(dx),
        d_logit_opacity: v(&out.d_opacity)?,
        d_log_scale: three(v(&out.d_log_scale)?),
        d_rotation: v(&out.d_rot)?
            .chunks(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect(),
        d_sh,
        shading_gain: v(&out.gain)?,
    })
}

fn grads_tensor(values: Vec<f32>, cols: usize, device: &Device) -> Tensor<2> {
    let rows = values.len() / cols;
    Tensor::from_data(TensorData::new(values, [rows, cols]), device)
}

/// The surrogate whose gradient with respect to the network is the image loss's: the sum over
/// Gaussians of each output times its (constant) image-loss gradient.
pub fn surrogate(out: &DynamicsOutputs, g: &ResidualGrads, device: &Device) -> Tensor<1> {
    let flat3 = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
    let flat4 = |v: &[[f32; 4]]| v.iter().flatten().copied().collect::<Vec<f32>>();
    let terms = [
        (out.dx.clone(), grads_tensor(flat3(&g.dx), 3, device)),
        (
            out.d_opacity.clone(),
            grads_tensor(g.d_logit_opacity.clone(), 1, device),
        ),
        (
            out.d_log_scale.clone(),
            grads_tensor(flat3(&g.d_log_scale), 3, device),
        ),
        (
            out.d_rot.clone(),
            grads_tensor(flat4(&g.d_rotation), 4, device),
        ),
        (out.d_sh.clone(), grads_tensor(flat3(&g.d_sh_dc), 3, device)),
        (out.gain.clone(), grads_tensor(g.gain.clone(), 1, device)),
    ];
    let mut total: Option<Tensor<1>> = None;
    for (o, gr) in terms {
        let s = (o * gr).sum();
        total = Some(match total {
            Some(t) => t + s,
            None => s,
        });
    }
    total.unwrap_or_else(|| Tensor::zeros([1], device))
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

/// The module's outputs at frame `t` of `poses` for `subject`, whose asset features are
/// `inputs` (built once per sample, on the device the forward runs on).
pub fn forward_at(
    model: &GarmentDynamics,
    subject: &PreparedSubject,
    inputs: &AssetTensors,
    poses: &[body::Pose],
    t: usize,
    fps: f32,
    cfg: &dynamics::DynamicsConfig,
) -> Result<DynamicsOutputs> {
    let device = &inputs.asset.device();
    let z = dynamics::tensors::z_tensor(None, subject.num_garment(), cfg.z_dim, device)?;
    let motion = MotionWindow::new(poses, t, fps, cfg)?.to_tensor(device);
    let sem = subject.semantic.to_tensor(device);
    Ok(model.forward(inputs.asset.clone(), z, motion, sem, inputs.image.clone()))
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
    // The skinning adapter (Eq. 14): adapted top-K weights become the garment's skinning for
    // this sample, and their gradient (see `skin_slot_grads`) reaches F_skin.
    let inputs = subject.features.to_tensors(cfg.skin_eps, device);
    let skin = if opts.train_skin {
        let delta = model.skin_logit_delta(inputs.skin_in.clone());
        let w = burn::tensor::activation::softmax(inputs.log_w_hat.clone() + delta.clone(), 1);
        let wv = dynamics::tensors::to_vec(w.clone())?;
        subject
            .animator
            .set_garment_skin(subject.features.skin_from_slots(&wv))?;
        Some((w, delta))
    } else {
        None
    };
    let subject = &*subject;
    let anim = &subject.animator;
    let k3 = anim.canonical_cloud().sh_k() * 3;
    let out = forward_at(model, subject, &inputs, poses, t, fps, cfg)?;
    let residual = to_residual(&out, k3)?;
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
    // What the module currently does (diagnostics, not losses).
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
    let mut sur = surrogate(&out, &rg, device);
    if let Some((w, _)) = &skin {
        let slots = dynamics::features::asset::TOP_K;
        let table = SlotTable {
            joints: subject.features.top_joints(),
            count: subject.features.top_count(),
            slots,
        };
        let gw = skin_slot_grads(anim, pose, &table, &residual, &g)?;
        sur = sur + (w.clone() * grads_tensor(gw, slots, device)).sum();
    }
    // Regularisers on the residuals (the previous frames' positions for the temporal term).
    let mut reg_in = RegularInputs::from_dx(out.dx.clone());
    if opts.regular.temporal > 0.0 && t >= 2 {
        let p1 = forward_at(model, subject, &inputs, poses, t - 1, fps, cfg)?;
        let p2 = forward_at(model, subject, &inputs, poses, t - 2, fps, cfg)?;
        reg_in.dx_prev = Some(p1.dx);
        reg_in.dx_prev2 = Some(p2.dx);
        reg_in.gain_prev = Some(p1.gain);
    }
    reg_in.d_log_scale = Some(out.d_log_scale.clone());
    reg_in.d_sh = Some(out.d_sh.clone());
    reg_in.gain = Some(out.gain.clone());
    reg_in.skin_delta = skin.map(|(_, delta)| delta);
    let (reg, reg_terms) = regularisers(
        &reg_in,
        &subject.graph,
        Some(&subject.boundary),
        &opts.regular,
    )?;
    let reg_value = scalar(&reg)?;
    report.regular = reg_value;
    for (n, v) in reg_terms {
        report.terms.push((n.to_string(), scalar(&v)?));
    }
    // Keep the shadow response near the clamp: below rho = 0 the gain is held at 1 and only the
    // straight-through gradient moves rho, which would otherwise drift without bound.
    let rho_drift = out.rho.clone().neg().clamp_min(0.0).powf_scalar(2.0).mean() * RHO_DRIFT;
    Ok((sur + reg + rho_drift, report))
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

/// The value of a one-element tensor.
pub fn scalar(t: &Tensor<1>) -> Result<f64> {
    let v = t
        .clone()
        .into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .map_err(|e| TrainError::Invalid(format!("could not read a loss value: {e:?}")))?;
    Ok(v.first().copied().unwrap_or(0.0) as f64)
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
