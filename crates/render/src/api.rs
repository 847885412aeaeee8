//! Public rendering entry points: forward ([`render`], [`render_colors`]) and [`backward`].

use std::mem::MaybeUninit;

use rayon::prelude::*;

use crate::backward::{blend_backward, BlendGrads, SlotGrad};
use crate::camera::Camera;
use crate::cloud::{sigmoid, GaussianCloud};
use crate::error::{RenderError, Result};
use crate::forward::{blend_composite, BlendOut};
use crate::grad8::{grads8, Grads8};
use crate::image::Image;
use crate::lanes::N;
use crate::pool;
use crate::project::{geometry, geometry_vjp, ProjCam};
use crate::sh;
use crate::splat::{prepare, ColorSource, Splat};
use crate::tiles::TileBins;
use crate::uninit;

/// Options of a forward render.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Background colour, added with the final transmittance.
    pub background: [f32; 3],
    /// Also output the expected depth.
    pub want_depth: bool,
    /// Also output the per-pixel number of blended splats.
    pub want_n_contrib: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            background: [0.0; 3],
            want_depth: false,
            want_n_contrib: false,
        }
    }
}

/// What the forward pass keeps for [`backward`], plus the projection results.
#[derive(Clone, Debug)]
pub struct ForwardState {
    width: usize,
    height: usize,
    n: usize,
    background: [f32; 3],
    source: ColorSource,
    splats: Vec<Splat>,
    radii: Vec<[i32; 2]>,
    bins: TileBins,
    t_final: Vec<f32>,
    last: Vec<u32>,
}

impl Drop for ForwardState {
    /// Hands the large buffers to the buffer pool, so the next render reuses mapped memory.
    fn drop(&mut self) {
        crate::splat::SPLATS.give(std::mem::take(&mut self.splats));
        crate::splat::RADII.give(std::mem::take(&mut self.radii));
        pool::F32.give(std::mem::take(&mut self.t_final));
        pool::U32.give(std::mem::take(&mut self.last));
        self.bins.recycle();
    }
}

impl ForwardState {
    /// Projected centres in pixels (meaningful where `radii` is non-zero).
    pub fn means2d(&self) -> Vec<[f32; 2]> {
        self.splats.iter().map(|s| s.xy).collect()
    }
    /// Conics (a, b, c) of the projected Gaussians.
    pub fn conics(&self) -> Vec<[f32; 3]> {
        self.splats.iter().map(|s| s.conic).collect()
    }
    /// Per-axis screen radii (0 when culled), gsplat's rule.
    pub fn radii(&self) -> &[[i32; 2]] {
        &self.radii
    }
    /// View depths (camera z; 0 when culled).
    pub fn depths(&self) -> Vec<f32> {
        self.splats.iter().map(|s| s.depth).collect()
    }
    /// Colours used for blending (zero when culled).
    pub fn colors(&self) -> Vec<[f32; 3]> {
        self.splats.iter().map(|s| s.color).collect()
    }
    /// Number of (tile, splat) intersections.
    pub fn n_intersections(&self) -> usize {
        self.bins.gids.len()
    }
}

/// Result of a forward render.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// RGB with the background composited, `[H, W, 3]`.
    pub rgb: Image,
    /// Accumulated opacity `1 - T_final`, `[H, W, 1]`.
    pub alpha: Image,
    /// Expected depth `sum(w_i z_i) / alpha` (0 where alpha is 0), when asked for.
    pub depth: Option<Image>,
    /// Blended splats per pixel, row-major, when asked for.
    pub n_contrib: Option<Vec<u32>>,
    /// Saved state for [`backward`].
    pub state: ForwardState,
}

/// Gradients of a loss with respect to the stored parameters.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Gradients {
    /// dL/dmeans, including the view-direction path into SH.
    pub means: Vec<[f32; 3]>,
    /// dL/dquats (raw wxyz, through normalisation).
    pub quats: Vec<[f32; 4]>,
    /// dL/dlog_scales.
    pub log_scales: Vec<[f32; 3]>,
    /// dL/dlogit_opacities.
    pub logit_opacities: Vec<f32>,
    /// dL/dsh `[N*K*3]`; empty for [`render_colors`] renders.
    pub sh: Vec<f32>,
    /// dL/dcolour `[N*3]` (the colours actually blended).
    pub colors: Vec<f32>,
}

/// Renders a cloud with SH colours.
pub fn render(
    cloud: &GaussianCloud,
    camera: &Camera,
    opts: &RenderOptions,
) -> Result<RenderOutput> {
    render_impl(cloud, None, camera, opts)
}

/// Renders a cloud with precomputed per-Gaussian colours `colors` `[N*3]` (its SH is ignored).
pub fn render_colors(
    cloud: &GaussianCloud,
    colors: &[f32],
    camera: &Camera,
    opts: &RenderOptions,
) -> Result<RenderOutput> {
    if colors.len() != cloud.len() * 3 {
        return Err(RenderError::len(
            "render_colors colors (N*3)",
            cloud.len() * 3,
            colors.len(),
        ));
    }
    render_impl(cloud, Some(colors), camera, opts)
}

fn check_inputs(cloud: &GaussianCloud, colors: Option<&[f32]>, camera: &Camera) -> Result<()> {
    camera.validate()?;
    if colors.is_some() {
        // SH is not used: only the geometry arrays must agree.
        cloud.validate_geometry()
    } else {
        cloud.validate()
    }
}

fn render_impl(
    cloud: &GaussianCloud,
    colors: Option<&[f32]>,
    camera: &Camera,
    opts: &RenderOptions,
) -> Result<RenderOutput> {
    check_inputs(cloud, colors, camera)?;
    if opts.background.iter().any(|v| !v.is_finite()) {
        return Err(RenderError::Invalid(format!(
            "RenderOptions.background: expected finite values, got {:?}",
            opts.background
        )));
    }
    let (w, h) = (camera.width as usize, camera.height as usize);
    let pc = ProjCam::new(camera);
    let prep = prepare(cloud, &pc, colors);
    let bins = TileBins::build(&prep.splats, w, h);
    let bg = opts.background;
    // The tile tasks composite the background and write the alpha image as they finish.
    let (composite, alpha) = blend_composite(
        &prep.splats,
        &bins,
        w,
        h,
        opts.want_depth,
        opts.want_n_contrib,
        Some(bg),
    );
    let BlendOut {
        rgb: blended,
        t: t_final,
        depth: acc_depth,
        n,
        last,
    } = composite;
    let rgb = Image {
        width: w,
        height: h,
        channels: 3,
        data: blended,
    };
    let alpha = Image {
        width: w,
        height: h,
        channels: 1,
        // `blend_composite` returns the alpha image whenever it is given a background.
        data: alpha.unwrap_or_default(),
    };
    let depth = opts.want_depth.then(|| {
        let mut data = acc_depth;
        data.par_iter_mut()
            .zip(t_final.par_iter())
            .with_min_len(4096)
            .for_each(|(d, &t)| *d = if t < 1.0 { *d / (1.0 - t) } else { 0.0 });
        Image {
            width: w,
            height: h,
            channels: 1,
            data,
        }
    });
    let n_contrib = opts.want_n_contrib.then_some(n);
    Ok(RenderOutput {
        rgb,
        alpha,
        depth,
        n_contrib,
        state: ForwardState {
            width: w,
            height: h,
            n: cloud.len(),
            background: bg,
            source: if colors.is_some() {
                ColorSource::Precomputed
            } else {
                ColorSource::Sh
            },
            splats: prep.splats,
            radii: prep.radii,
            bins,
            t_final,
            last,
        },
    })
}

/// Gradients of `L` given dL/drgb `[H*W*3]` and dL/dalpha `[H*W]` (row-major) for the render
/// that produced `state`. For a [`render_colors`] render `Gradients::sh` is empty and the mean
/// gradient has no view-direction term.
pub fn backward(
    cloud: &GaussianCloud,
    camera: &Camera,
    state: &ForwardState,
    dl_drgb: &[f32],
    dl_dalpha: &[f32],
) -> Result<Gradients> {
    let (w, h) = (camera.width as usize, camera.height as usize);
    if (w, h) != (state.width, state.height) {
        return Err(RenderError::Invalid(format!(
            "backward: camera is {w}x{h} but the forward state is {}x{}",
            state.width, state.height
        )));
    }
    if cloud.len() != state.n {
        return Err(RenderError::len(
            "backward cloud (Gaussians)",
            state.n,
            cloud.len(),
        ));
    }
    if state.source == ColorSource::Sh {
        cloud.validate()?;
    }
    if dl_drgb.len() != w * h * 3 {
        return Err(RenderError::len(
            "backward dl_drgb (H*W*3)",
            w * h * 3,
            dl_drgb.len(),
        ));
    }
    if dl_dalpha.len() != w * h {
        return Err(RenderError::len(
            "backward dl_dalpha (H*W)",
            w * h,
            dl_dalpha.len(),
        ));
    }
    let slots = blend_backward(&BlendGrads {
        splats: &state.splats,
        bins: &state.bins,
        t_final: &state.t_final,
        last: &state.last,
        width: w,
        height: h,
        background: state.background,
        dl_drgb,
        dl_dalpha,
    });
    let pc = ProjCam::new(camera);
    let n = cloud.len();
    let k = cloud.sh_k();
    let with_sh = state.source == ColorSource::Sh;
    // `GradCtx::run` writes every element of every output, so they start uninitialised.
    let mut means = uninit::vec::<[f32; 3]>(n);
    let mut quats = uninit::vec::<[f32; 4]>(n);
    let mut log_scales = uninit::vec::<[f32; 3]>(n);
    let mut logit_opacities = uninit::vec::<f32>(n);
    let mut colors = uninit::vec::<f32>(n * 3);
    let mut shv = uninit::vec::<f32>(if with_sh { n * k * 3 } else { 0 });
    let ctx = GradCtx {
        cloud,
        pc: &pc,
        state,
        slots: &slots,
        k,
    };
    // Blocks of `N` Gaussians in lanes (`grad8`), the tail one at a time; both give the same
    // bits for a Gaussian.
    let ksh = if with_sh { k * 3 } else { 0 };
    let mut shv_blocks: Vec<&mut [MaybeUninit<f32>]> = if with_sh {
        shv.chunks_mut(N * ksh).collect()
    } else {
        (0..n.div_ceil(N))
            .map(|_| <&mut [MaybeUninit<f32>]>::default())
            .collect()
    };
    means
        .par_chunks_mut(N)
        .zip(quats.par_chunks_mut(N))
        .zip(log_scales.par_chunks_mut(N))
        .zip(logit_opacities.par_chunks_mut(N))
        .zip(colors.par_chunks_mut(N * 3))
        .zip(shv_blocks.par_iter_mut())
        .enumerate()
        .with_min_len(16)
        .for_each(|(bi, (((((m, q), s), o), c), shg))| {
            let i0 = bi * N;
            if m.len() < N {
                for l in 0..m.len() {
                    let shl = with_sh.then(|| &mut shg[l * ksh..(l + 1) * ksh]);
                    ctx.run(
                        i0 + l,
                        &mut m[l],
                        &mut q[l],
                        &mut s[l],
                        &mut o[l],
                        &mut c[l * 3..l * 3 + 3],
                        shl,
                    );
                }
                return;
            }
            let g = ctx.dispatch8(i0, with_sh);
            for l in 0..N {
                m[l].write(g.means[l]);
                q[l].write(g.quats[l]);
                s[l].write(g.log_scales[l]);
                o[l].write(g.opacities[l]);
                for j in 0..3 {
                    c[l * 3 + j].write(g.colors[l * 3 + j]);
                }
                if with_sh {
                    for (d, &v) in shg[l * ksh..(l + 1) * ksh].iter_mut().zip(&g.sh[l][..ksh]) {
                        d.write(v);
                    }
                }
            }
        });
    crate::backward::SLOTS.give(slots);
    // SAFETY: every Gaussian's outputs were written by `GradCtx::run` above.
    unsafe {
        Ok(Gradients {
            means: uninit::assume_init(means),
            quats: uninit::assume_init(quats),
            log_scales: uninit::assume_init(log_scales),
            logit_opacities: uninit::assume_init(logit_opacities),
            sh: uninit::assume_init(shv),
            colors: uninit::assume_init(colors),
        })
    }
}

struct GradCtx<'a> {
    cloud: &'a GaussianCloud,
    pc: &'a ProjCam,
    state: &'a ForwardState,
    slots: &'a [SlotGrad],
    k: usize,
}

impl GradCtx<'_> {
    /// [`GradCtx::one`] (through the AVX2 + FMA build where the CPU has it) into locals, then
    /// written to every element of the uninitialised outputs.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn run(
        &self,
        i: usize,
        m: &mut MaybeUninit<[f32; 3]>,
        q: &mut MaybeUninit<[f32; 4]>,
        s: &mut MaybeUninit<[f32; 3]>,
        o: &mut MaybeUninit<f32>,
        c: &mut [MaybeUninit<f32>],
        shg: Option<&mut [MaybeUninit<f32>]>,
    ) {
        let (mut mm, mut qq, mut ss, mut oo, mut cc) =
            ([0.0; 3], [0.0; 4], [0.0; 3], 0.0, [0.0; 3]);
        // SH degree <= 3: at most 16 coefficients per channel.
        let mut sh = [0.0f32; 48];
        let ks = shg.as_ref().map_or(0, |g| g.len());
        let shl = shg.is_some().then_some(&mut sh[..ks]);
        self.dispatch(i, &mut mm, &mut qq, &mut ss, &mut oo, &mut cc, shl);
        m.write(mm);
        q.write(qq);
        s.write(ss);
        o.write(oo);
        for (d, v) in c.iter_mut().zip(cc) {
            d.write(v);
        }
        if let Some(shg) = shg {
            for (d, &v) in shg.iter_mut().zip(&sh[..ks]) {
                d.write(v);
            }
        }
    }

    /// [`grads8`] for Gaussians `i0..i0 + N`, through the AVX2 + FMA build where the CPU has it.
    #[inline]
    fn dispatch8(&self, i0: usize, with_sh: bool) -> Grads8 {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            return unsafe { self.grads8_avx2(i0, with_sh) };
        }
        self.grads8(i0, with_sh)
    }

    /// [`GradCtx::grads8`] compiled for AVX2 + FMA (Rust does not contract `a * b + c`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn grads8_avx2(&self, i0: usize, with_sh: bool) -> Grads8 {
        self.grads8(i0, with_sh)
    }

    /// [`grads8`] with this context's inputs.
    #[inline(always)]
    fn grads8(&self, i0: usize, with_sh: bool) -> Grads8 {
        let bins = &self.state.bins;
        grads8(self.cloud, self.pc, bins, self.slots, self.k, with_sh, i0)
    }

    /// [`GradCtx::one`] through the AVX2 + FMA build where the CPU has it.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn dispatch(
        &self,
        i: usize,
        m: &mut [f32; 3],
        q: &mut [f32; 4],
        s: &mut [f32; 3],
        o: &mut f32,
        c: &mut [f32],
        shg: Option<&mut [f32]>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { self.one_avx2(i, m, q, s, o, c, shg) };
            return;
        }
        self.one(i, m, q, s, o, c, shg);
    }

    /// [`GradCtx::one`] compiled for AVX2 + FMA (Rust does not contract `a * b + c`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn one_avx2(
        &self,
        i: usize,
        m: &mut [f32; 3],
        q: &mut [f32; 4],
        s: &mut [f32; 3],
        o: &mut f32,
        c: &mut [f32],
        shg: Option<&mut [f32]>,
    ) {
        self.one(i, m, q, s, o, c, shg);
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn one(
        &self,
        i: usize,
        m: &mut [f32; 3],
        q: &mut [f32; 4],
        s: &mut [f32; 3],
        o: &mut f32,
        c: &mut [f32],
        shg: Option<&mut [f32]>,
    ) {
        let bins = &self.state.bins;
        let (lo, hi) = (bins.g_off[i] as usize, bins.g_off[i + 1] as usize);
        if lo == hi {
            return;
        }
        let mut acc = SlotGrad::default();
        for &slot in &bins.g_slots[lo..hi] {
            let sg = &self.slots[slot as usize];
            acc.xy[0] += sg.xy[0];
            acc.xy[1] += sg.xy[1];
            for j in 0..3 {
                acc.conic[j] += sg.conic[j];
                acc.color[j] += sg.color[j];
            }
            acc.opacity += sg.opacity;
        }
        let cloud = self.cloud;
        let Some(geo) = geometry(self.pc, cloud.means[i], cloud.quats[i], cloud.log_scales[i])
        else {
            return;
        };
        let gg = geometry_vjp(self.pc, &geo, acc.xy, acc.conic);
        let op = sigmoid(cloud.logit_opacities[i]);
        *o = acc.opacity * op * (1.0 - op);
        c.copy_from_slice(&acc.color);
        *m = gg.mean;
        *q = gg.quat;
        *s = gg.log_scale;
        if let Some(shg) = shg {
            let k = self.k;
            let (d, len) = sh::view_dir(cloud.means[i], self.pc.centre);
            let mut b = [0.0f32; 16];
            sh::basis(d, k, &mut b);
            let coeffs = &cloud.sh[i * k * 3..(i + 1) * k * 3];
            let raw = sh::eval_raw(&b, k, coeffs);
            let mut vraw = [0.0f32; 3];
            for j in 0..3 {
                vraw[j] = if raw[j] + 0.5 >= 0.0 {
                    acc.color[j]
                } else {
                    0.0
                };
            }
            let mut gb = [0.0f32; 16];
            for kk in 0..k {
                shg[kk * 3] = b[kk] * vraw[0];
                shg[kk * 3 + 1] = b[kk] * vraw[1];
                shg[kk * 3 + 2] = b[kk] * vraw[2];
                gb[kk] = coeffs[kk * 3] * vraw[0]
                    + coeffs[kk * 3 + 1] * vraw[1]
                    + coeffs[kk * 3 + 2] * vraw[2];
            }
            if len > 0.0 {
                let vd = sh::basis_vjp(d, k, &gb);
                let dot = vd[0] * d[0] + vd[1] * d[1] + vd[2] * d[2];
                for j in 0..3 {
                    m[j] += (vd[j] - d[j] * dot) / len;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{front_camera, procedural_humanoid, sample_surface_cloud};

    /// The 8-lane gradient blocks give the same bits as the one-at-a-time step, for every SH
    /// degree and for given colours.
    #[test]
    fn gradient_blocks_match_one_at_a_time() {
        let (v, f) = procedural_humanoid();
        let full = sample_surface_cloud(&v, &f, 203, 3).unwrap();
        let cam = front_camera(64, 64).unwrap();
        let pc = ProjCam::new(&cam);
        for degree in 0..=3u32 {
            let mut cloud = GaussianCloud::new(degree);
            let k = cloud.sh_k();
            for i in 0..full.len() {
                let sh = &full.sh[i * 48..i * 48 + k * 3];
                let (m, q, s, o) = (
                    full.means[i],
                    full.quats[i],
                    full.log_scales[i],
                    full.logit_opacities[i],
                );
                cloud.push(m, q, s, o, sh).unwrap();
            }
            let colors: Vec<f32> = (0..cloud.len() * 3).map(|i| (i % 7) as f32 / 7.0).collect();
            for given in [false, true] {
                let opts = RenderOptions::default();
                let out = if given {
                    render_colors(&cloud, &colors, &cam, &opts).unwrap()
                } else {
                    render(&cloud, &cam, &opts).unwrap()
                };
                let state = &out.state;
                let npx = 64 * 64;
                let dl_drgb: Vec<f32> = (0..npx * 3)
                    .map(|i| ((i % 11) as f32 - 5.0) * 0.1)
                    .collect();
                let dl_dalpha: Vec<f32> = (0..npx).map(|i| ((i % 5) as f32 - 2.0) * 0.1).collect();
                let slots = blend_backward(&BlendGrads {
                    splats: &state.splats,
                    bins: &state.bins,
                    t_final: &state.t_final,
                    last: &state.last,
                    width: 64,
                    height: 64,
                    background: state.background,
                    dl_drgb: &dl_drgb,
                    dl_dalpha: &dl_dalpha,
                });
                let ctx = GradCtx {
                    cloud: &cloud,
                    pc: &pc,
                    state,
                    slots: &slots,
                    k,
                };
                let with_sh = !given;
                let mut nonzero = 0;
                for b in 0..cloud.len() / N {
                    let g = ctx.dispatch8(b * N, with_sh);
                    for l in 0..N {
                        let i = b * N + l;
                        let (mut m, mut q, mut s, mut o, mut c) =
                            ([0.0; 3], [0.0; 4], [0.0; 3], 0.0, [0.0; 3]);
                        let mut sh = [0.0f32; 48];
                        let shl = with_sh.then_some(&mut sh[..k * 3]);
                        ctx.one(i, &mut m, &mut q, &mut s, &mut o, &mut c, shl);
                        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        let tag = format!("degree {degree} given {given} gaussian {i}");
                        assert_eq!(bits(&g.means[l]), bits(&m), "{tag}");
                        assert_eq!(bits(&g.quats[l]), bits(&q), "{tag}");
                        assert_eq!(bits(&g.log_scales[l]), bits(&s), "{tag}");
                        assert_eq!(g.opacities[l].to_bits(), o.to_bits(), "{tag}");
                        assert_eq!(bits(&g.colors[l * 3..l * 3 + 3]), bits(&c), "{tag}");
                        if with_sh {
                            assert_eq!(bits(&g.sh[l][..k * 3]), bits(&sh[..k * 3]), "{tag}");
                        }
                        nonzero += (m != [0.0; 3]) as usize;
                    }
                }
                assert!(
                    nonzero >= 20,
                    "degree {degree}: only {nonzero} Gaussians with gradients"
                );
            }
        }
    }
}
