//! The continuity metric (issue 7): a skirt-like garment animated under a motion, rendered
//! from the subject's camera and compared with the true frames: the skirt's split between the
//! legs (background pixels inside the true garment silhouette below the crotch, as a fraction
//! of those silhouette pixels) and garment-region PSNR/SSIM, for the monolithic baseline and
//! the ablations of the continuity initialisation and the composition.

use body::{BodyModel, Pose, ShapeParams};
use render::{Camera, RenderOptions};
use serde::Serialize;
use vision::describe::GarmentDescription;

use crate::asset::Avatar;
use crate::backbone::projective::{ProjectiveBackbone, ProjectiveOptions};
use crate::canonical::CanonicalBody;
use crate::compose::{ComposeOptions, Composition};
use crate::continuity::{initialise_garment, skinning_field, ContinuityOptions};
use crate::error::{AvatarError, Result};
use crate::eval::baseline::monolithic;
use crate::gaussians::AvatarGaussians;
use crate::label::rule::RuleClassifier;
use crate::pipeline::{reconstruct, PhotoInput};
use crate::SampleOptions;
use common::metrics::ssim_masked;

/// The variants of the table, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// One layer, nearest-vertex skinning, no seam closing (LHM's behaviour).
    Baseline,
    /// Full method without seam closing.
    NoSeamClosing,
    /// Full method without the skinning re-query.
    NoSkinRequery,
    /// Full method without the garment-body composition.
    NoComposition,
    /// The full method.
    Full,
}

impl Variant {
    /// All variants, table order.
    pub const ALL: [Variant; 5] = [
        Variant::Baseline,
        Variant::NoSeamClosing,
        Variant::NoSkinRequery,
        Variant::NoComposition,
        Variant::Full,
    ];

    /// The row key (`--json`).
    pub fn name(self) -> &'static str {
        match self {
            Variant::Baseline => "baseline",
            Variant::NoSeamClosing => "no_seam_closing",
            Variant::NoSkinRequery => "no_skin_requery",
            Variant::NoComposition => "no_composition",
            Variant::Full => "full",
        }
    }

    fn continuity(self) -> ContinuityOptions {
        ContinuityOptions {
            seam_closing: !matches!(self, Variant::NoSeamClosing),
            skin_requery: !matches!(self, Variant::NoSkinRequery),
        }
    }
}

/// One true frame.
pub struct TruthFrame {
    /// RGB in [0, 1], `[H, W, 3]` interleaved.
    pub rgb: Vec<f32>,
    /// True garment silhouette.
    pub garment: Vec<bool>,
}

/// One synthetic case: the photo (frame 0), the true fit, and the true frames of the motion.
pub struct Case {
    /// Label for reports (e.g. `skirt/kick/seed 3`).
    pub label: String,
    /// Motion name (rows are also split by motion).
    pub motion: String,
    /// Frame-0 photo.
    pub photo: image::RgbImage,
    /// Frame-0 person mask in [0, 1].
    pub person_mask: Vec<f32>,
    /// Frame-0 garment mask in [0, 1].
    pub garment_mask: Vec<f32>,
    /// True shape.
    pub shape: ShapeParams,
    /// True pose of every frame (frame 0 = the photo).
    pub poses: Vec<Pose>,
    /// The cameras: view 0 took the photo; every view is measured.
    pub cameras: Vec<Camera>,
    /// Truth frames per view, one per pose.
    pub truth: Vec<Vec<TruthFrame>>,
    /// Background colour of the truth frames.
    pub background: [f32; 3],
    /// Garment description (skirt-like).
    pub description: GarmentDescription,
}

/// Options of the measurement.
#[derive(Clone, Debug)]
pub struct ContinuityEvalOptions {
    /// Gaussians of each reconstructed avatar.
    pub gaussians: usize,
    /// Frames skipped at the start (frame 0 is the photo itself).
    pub skip: usize,
}

impl Default for ContinuityEvalOptions {
    fn default() -> Self {
        ContinuityEvalOptions {
            gaussians: 20_000,
            skip: 1,
        }
    }
}

/// Accumulated numbers of one variant.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Row {
    /// Background pixels inside the true garment silhouette below the crotch and between the
    /// projected leg centrelines, over those silhouette pixels.
    pub split_fraction: f64,
    /// PSNR (dB) over the true garment silhouette.
    pub garment_psnr: f64,
    /// Mean SSIM over the true garment silhouette (frame mean).
    pub garment_ssim: f64,
    /// Frames measured.
    pub frames: usize,
    /// Needles: garment Gaussians the continuity initialisation left wider than 4 cm
    /// (x-sigma) along x, having widened them (BENCHMARKS' streak measure; a bridging copy
    /// wider than that counts too), summed over the cases.
    pub needles: usize,
    /// Garment Gaussians after the initialisation, summed over the cases.
    pub garment_gaussians: usize,
    #[serde(skip)]
    split_hits: u64,
    #[serde(skip)]
    split_total: u64,
    #[serde(skip)]
    sq_err: f64,
    #[serde(skip)]
    n_values: u64,
    #[serde(skip)]
    ssim_sum: f64,
    #[serde(skip)]
    ssim_n: usize,
}

impl Row {
    fn add(&mut self, o: &Row) {
        self.split_hits += o.split_hits;
        self.split_total += o.split_total;
        self.sq_err += o.sq_err;
        self.n_values += o.n_values;
        self.ssim_sum += o.ssim_sum;
        self.ssim_n += o.ssim_n;
        self.frames += o.frames;
        self.needles += o.needles;
        self.garment_gaussians += o.garment_gaussians;
        self.finish();
    }

    fn finish(&mut self) {
        self.split_fraction = self.split_hits as f64 / self.split_total.max(1) as f64;
        let mse = self.sq_err / self.n_values.max(1) as f64;
        self.garment_psnr = 10.0 * (1.0 / mse.max(1e-12)).log10();
        self.garment_ssim = self.ssim_sum / self.ssim_n.max(1) as f64;
    }
}

/// x-sigma above which a Gaussian the initialisation widened counts as a needle (m).
pub const NEEDLE_SIGMA_X: f32 = 0.04;

/// The renderable layers of one variant: one merged set of Gaussians (body + garment).
pub fn variant_gaussians(
    body: &CanonicalBody,
    avatar: &Avatar,
    field: &body::skinning_field::SkinningField,
    v: Variant,
) -> Result<AvatarGaussians> {
    Ok(variant_layers(body, avatar, field, v)?.0)
}

/// [`variant_gaussians`] with the row's geometry counts (needles and garment Gaussians;
/// only `needles` and `garment_gaussians` are set).
fn variant_layers(
    body: &CanonicalBody,
    avatar: &Avatar,
    field: &body::skinning_field::SkinningField,
    v: Variant,
) -> Result<(AvatarGaussians, Row)> {
    let mut counts = Row::default();
    if v == Variant::Baseline {
        counts.garment_gaussians = avatar.garments.iter().map(|g| g.gaussians.len()).sum();
        return Ok((monolithic(body, avatar)?, counts));
    }
    let mut layer = avatar.body.clone();
    let mut garments = AvatarGaussians::default();
    for g in &avatar.garments {
        let before = x_sigmas(&g.gaussians);
        let mut g = g.clone();
        initialise_garment(body, &mut g, Some(field), &v.continuity())?;
        counts.needles += count_needles(&before, &x_sigmas(&g.gaussians));
        counts.garment_gaussians += g.gaussians.len();
        garments.extend(&g.gaussians)?;
    }
    if v != Variant::NoComposition && !garments.is_empty() {
        let comp = Composition::build(
            &layer.canonical_means(body),
            &garments.canonical_means(body),
            &ComposeOptions::default(),
        );
        layer.skin = comp.blend_skin(&layer.skin, &garments.skin, body.model.num_joints());
    }
    layer.extend(&garments)?;
    Ok((layer, counts))
}

/// Relative rounding of an x-sigma that went through the covariance re-factorisation
/// (`continuity::stretch_gaussian_x` returns f32 rotations and log-scales, ~1e-6 relative);
/// a copy stretched to exactly [`NEEDLE_SIGMA_X`] is not a needle.
const F32_SHAPE_ROUNDING: f32 = 1e-4;

/// Every Gaussian's x-sigma.
fn x_sigmas(g: &AvatarGaussians) -> Vec<f32> {
    g.quats
        .iter()
        .zip(&g.log_scales)
        .map(|(&q, &s)| crate::continuity::bridge::sigma_x(q, s))
        .collect()
}

/// Needles among `after` (x-sigmas after the initialisation; `before` holds the original
/// Gaussians', which come first in `after`, any bridging copies after them): wider than
/// [`NEEDLE_SIGMA_X`] and widened. A bridging copy has its parent's shape, so it is a needle
/// when a needle among the originals has its x-sigma.
fn count_needles(before: &[f32], after: &[f32]) -> usize {
    let n = before.len().min(after.len());
    let needles: Vec<usize> = (0..n)
        .filter(|&i| {
            after[i] > NEEDLE_SIGMA_X * (1.0 + F32_SHAPE_ROUNDING) && after[i] > 1.001 * before[i]
        })
        .collect();
    let shapes: std::collections::HashSet<u32> =
        needles.iter().map(|&i| after[i].to_bits()).collect();
    let copies = after[n..]
        .iter()
        .filter(|s| shapes.contains(&s.to_bits()))
        .count();
    needles.len() + copies
}

/// The region between the legs in one view: the crotch row and, per image row below it, the
/// x of the left and right leg centrelines (projected hip-knee-ankle polylines).
struct LegGap {
    crotch_y: f32,
    legs: [Vec<[f32; 2]>; 2],
}

impl LegGap {
    fn new(body: &CanonicalBody, pose: &Pose, cam: &Camera, crotch: usize) -> Result<LegGap> {
        let tr = body.transforms_to(pose)?;
        let mesh = body.posed_mesh(&tr)?;
        let kin = body.kinematics(pose)?;
        let proj = crate::imaging::Projector::new(cam);
        let behind = || AvatarError::Invalid("the body is behind the camera".into());
        let c = proj.project(mesh[crotch]).ok_or_else(behind)?;
        let leg = |side: &str| -> Result<Vec<[f32; 2]>> {
            ["hip", "knee", "ankle", "foot"]
                .iter()
                .map(|j| {
                    let k = body::joints::joint_index(&format!("{side}_{j}"))
                        .ok_or_else(|| AvatarError::Invalid(format!("no joint {side}_{j}")))?;
                    let p = proj.project(kin.joints[k]).ok_or_else(behind)?;
                    Ok([p[0], p[1]])
                })
                .collect()
        };
        Ok(LegGap {
            crotch_y: c[1],
            legs: [leg("left")?, leg("right")?],
        })
    }

    /// x of a leg polyline at row `y` (the first segment spanning it), if any.
    fn leg_x(poly: &[[f32; 2]], y: f32) -> Option<f32> {
        poly.windows(2).find_map(|s| {
            let (a, b) = (s[0], s[1]);
            let (lo, hi) = (a[1].min(b[1]), a[1].max(b[1]));
            if y < lo || y > hi || hi - lo < 1e-6 {
                return None;
            }
            Some(a[0] + (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]))
        })
    }

    /// The open x interval between the legs at row `y` (None above the crotch or where a leg
    /// does not reach the row).
    fn span(&self, y: f32) -> Option<(f32, f32)> {
        if y <= self.crotch_y {
            return None;
        }
        let l = Self::leg_x(&self.legs[0], y)?;
        let r = Self::leg_x(&self.legs[1], y)?;
        Some((l.min(r), l.max(r)))
    }
}

/// Measures one rendered frame against the truth.
fn measure(rgb: &[f32], alpha: &[f32], t: &TruthFrame, w: usize, h: usize, gap: &LegGap) -> Row {
    let mut r = Row {
        frames: 1,
        ..Default::default()
    };
    for y in 0..h {
        let span = gap.span(y as f32 + 0.5);
        for x in 0..w {
            let i = y * w + x;
            if !t.garment[i] {
                continue;
            }
            let xc = x as f32 + 0.5;
            if span.is_some_and(|(a, b)| xc > a && xc < b) {
                r.split_total += 1;
                r.split_hits += (alpha[i] < 0.5) as u64;
            }
            for c in 0..3 {
                let d = (rgb[i * 3 + c] - t.rgb[i * 3 + c]) as f64;
                r.sq_err += d * d;
            }
            r.n_values += 3;
        }
    }
    let s = ssim_masked(rgb, &t.rgb, w, h, 3, &t.garment);
    if s.is_finite() {
        r.ssim_sum = s as f64;
        r.ssim_n = 1;
    }
    r
}

/// The avatar of a case: the projective backbone and the rule labeller on the true fit.
pub fn case_avatar<'m>(
    model: &'m BodyModel,
    case: &Case,
    opts: &ContinuityEvalOptions,
) -> Result<(CanonicalBody<'m>, Avatar)> {
    let backbone = ProjectiveBackbone {
        opts: ProjectiveOptions {
            sample: SampleOptions {
                count: opts.gaussians,
                ..Default::default()
            },
            ..Default::default()
        },
    };
    let seg = vision::segment::ColorModelSegmenter::default();
    let rec = reconstruct(
        model,
        &PhotoInput {
            photo: &case.photo,
            person_mask: &case.person_mask,
            garment_mask: &case.garment_mask,
            hair_mask: None,
            shape: case.shape.clone(),
            pose0: &case.poses[0],
            camera: &case.cameras[0],
            description: Some(&case.description),
        },
        &backbone,
        &seg,
        &RuleClassifier::default(),
        &|_| {},
    )?;
    Ok((rec.body, rec.avatar))
}

/// Renders variant `v` of a case's avatar for every frame and view; calls `frame` with (view,
/// frame index, RGB, alpha) and returns the accumulated row.
pub fn run_variant(
    body: &CanonicalBody,
    avatar: &Avatar,
    field: &body::skinning_field::SkinningField,
    case: &Case,
    v: Variant,
    opts: &ContinuityEvalOptions,
    frame: &mut ViewFrameSink,
) -> Result<Row> {
    let (g, counts) = variant_layers(body, avatar, field, v)?;
    let crotch = vision::parts::crotch_vertex(body.model)
        .ok_or_else(|| AvatarError::Invalid("body model has no crotch vertex".into()))?;
    let ropts = RenderOptions {
        background: case.background,
        ..Default::default()
    };
    let mut row = counts;
    for (k, pose) in case.poses.iter().enumerate().skip(opts.skip) {
        let tr = body.transforms_to(pose)?;
        let (cloud, _) = g.posed_cloud(body, &tr)?;
        for (vi, cam) in case.cameras.iter().enumerate() {
            let (w, h) = (cam.width as usize, cam.height as usize);
            let out = render::render(&cloud, cam, &ropts)?;
            let gap = LegGap::new(body, pose, cam, crotch)?;
            row.add(&measure(
                &out.rgb.data,
                &out.alpha.data,
                &case.truth[vi][k],
                w,
                h,
                &gap,
            ));
            frame(vi, k, &out.rgb.data, &out.alpha.data);
        }
    }
    Ok(row)
}

/// Sees each render of one variant: (view, frame index, RGB, alpha).
pub type ViewFrameSink<'a> = dyn FnMut(usize, usize, &[f32], &[f32]) + 'a;

/// Sees each render: (case index, variant, view, frame index, RGB, alpha).
pub type FrameSink<'a> = dyn FnMut(usize, Variant, usize, usize, &[f32], &[f32]) + 'a;

/// The table: for each motion present (and `all`), one row per variant.
pub type Table = Vec<(String, Vec<(Variant, Row)>)>;

/// Runs every variant on every case; `progress` is told what runs; `frame` sees each render
/// (case index, variant, view, frame index, RGB, alpha).
pub fn evaluate(
    model: &BodyModel,
    cases: &[Case],
    opts: &ContinuityEvalOptions,
    progress: &dyn Fn(&str),
    frame: &mut FrameSink,
) -> Result<Table> {
    let mut motions: Vec<String> = Vec::new();
    for c in cases {
        if c.poses.is_empty()
            || c.cameras.is_empty()
            || c.truth.len() != c.cameras.len()
            || c.truth.iter().any(|t| t.len() != c.poses.len())
        {
            return Err(AvatarError::Invalid(format!(
                "{}: truth frames do not match {} poses x {} views",
                c.label,
                c.poses.len(),
                c.cameras.len()
            )));
        }
        if !motions.contains(&c.motion) {
            motions.push(c.motion.clone());
        }
    }
    motions.push("all".into());
    let mut table: Table = motions
        .iter()
        .map(|m| {
            (
                m.clone(),
                Variant::ALL.iter().map(|&v| (v, Row::default())).collect(),
            )
        })
        .collect();
    for (ci, case) in cases.iter().enumerate() {
        progress(&format!("{}: reconstructing", case.label));
        let (body, avatar) = case_avatar(model, case, opts)?;
        let field = skinning_field(&body)?;
        for &v in &Variant::ALL {
            progress(&format!("{}: {}", case.label, v.name()));
            let row = run_variant(
                &body,
                &avatar,
                &field,
                case,
                v,
                opts,
                &mut |vi, k, rgb, a| frame(ci, v, vi, k, rgb, a),
            )?;
            for (m, rows) in table.iter_mut() {
                if *m == case.motion || m == "all" {
                    rows.iter_mut()
                        .find(|r| r.0 == v)
                        .expect("every variant has a row")
                        .1
                        .add(&row);
                }
            }
        }
    }
    Ok(table)
}
