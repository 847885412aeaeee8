//! Image metrics: PSNR, SSIM (scikit-image conventions), LPIPS(alex), on the white-padded body-centred canvas.
//!
//! Paper Sec. 4.1: "all predictions and reference frames are transformed to the same
//! body-centered canvas using the fitted camera and SMPL-X parameters, resized to a fixed scale,
//! and white-padded". [`BodyCanvas`] is that transform, [`psnr`], [`ssim()`] and [`lpips::Lpips`]
//! are the metrics, and [`MetricRow`] accumulates them over frames for the full canvas and the
//! garment region.
//!
//! Images are row-major, channel-interleaved f32 with values in [0, 1]; masks are row-major
//! `bool`, one per pixel.

pub use common::metrics::lpips;

use rayon::prelude::*;
use serde::Serialize;

pub use common::metrics::{psnr, psnr_masked, ssim, ssim_map, ssim_masked};

use crate::{Result, TrainError};
use lpips::Lpips;

/// Axis-aligned pixel bounding box `[x0, y0, x1, y1]` of projected points (e.g. the fitted
/// SMPL-X vertices projected with the fitted camera). Non-finite points are skipped; `None`
/// when no finite point is left.
pub fn bbox_of_points(points: &[[f32; 2]]) -> Option<[f32; 4]> {
    let mut bb = [
        f32::INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NEG_INFINITY,
    ];
    let mut any = false;
    for p in points
        .iter()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
    {
        bb[0] = bb[0].min(p[0]);
        bb[1] = bb[1].min(p[1]);
        bb[2] = bb[2].max(p[0]);
        bb[3] = bb[3].max(p[1]);
        any = true;
    }
    any.then_some(bb)
}

/// Margin factor of the canvas box over the body bounding box's longer side.
pub const CANVAS_MARGIN: f32 = 1.1;

/// The body-centred evaluation canvas: a square box centred on the projected body's bounding
/// box, with side `CANVAS_MARGIN` times the box's longer side, resampled onto a
/// `size x size` canvas; what falls outside the source image is white.
///
/// Coordinates are continuous pixel coordinates (pixel `i` covers `[i, i + 1)`, its centre is
/// `i + 0.5`), in the source image for the box and on the canvas for its pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BodyCanvas {
    /// Left edge of the box in source pixels.
    pub x0: f32,
    /// Top edge of the box in source pixels.
    pub y0: f32,
    /// Side of the box in source pixels.
    pub side: f32,
    /// Canvas side in pixels.
    pub size: usize,
}

impl BodyCanvas {
    /// The canvas for a projected-body bounding box `[x0, y0, x1, y1]` (source pixels) and a
    /// canvas side `size`. Fails on a zero `size` or a non-finite or empty box.
    pub fn new(bbox: [f32; 4], size: usize) -> Result<Self> {
        if size == 0 {
            return Err(TrainError::Invalid("canvas: size must be positive".into()));
        }
        let [x0, y0, x1, y1] = bbox;
        if !bbox.iter().all(|v| v.is_finite()) || x1 < x0 || y1 < y0 {
            return Err(TrainError::Invalid(format!(
                "canvas: invalid body bounding box {bbox:?}"
            )));
        }
        let side = (x1 - x0).max(y1 - y0) * CANVAS_MARGIN;
        if side <= 0.0 {
            return Err(TrainError::Invalid(format!(
                "canvas: body bounding box {bbox:?} is empty"
            )));
        }
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        Ok(Self {
            x0: cx - 0.5 * side,
            y0: cy - 0.5 * side,
            side,
            size,
        })
    }

    /// Source-image coordinates of the centre of canvas pixel `(u, v)`.
    pub fn source_of(&self, u: usize, v: usize) -> (f32, f32) {
        let s = self.side / self.size as f32;
        (
            self.x0 + (u as f32 + 0.5) * s,
            self.y0 + (v as f32 + 0.5) * s,
        )
    }

    /// Canvas coordinates of source point `(x, y)` (the inverse of [`Self::source_of`]).
    pub fn canvas_of(&self, x: f32, y: f32) -> (f32, f32) {
        let s = self.size as f32 / self.side;
        ((x - self.x0) * s, (y - self.y0) * s)
    }

    /// Resample a `w x h` image with `channels` interleaved channels onto the
    /// `size x size` canvas: bilinear between pixel centres (edge pixels extended up to the
    /// image border), white (1.0) where the canvas pixel's centre falls outside the image.
    ///
    /// # Panics
    ///
    /// When `img.len() != w * h * channels`.
    pub fn apply(&self, img: &[f32], w: usize, h: usize, channels: usize) -> Vec<f32> {
        assert_eq!(
            img.len(),
            w * h * channels,
            "canvas: image has the wrong size"
        );
        let n = self.size;
        let mut out = vec![1.0f32; n * n * channels];
        if w == 0 || h == 0 || channels == 0 {
            return out;
        }
        out.par_chunks_mut(n * channels)
            .enumerate()
            .for_each(|(v, row)| {
                for u in 0..n {
                    let (x, y) = self.source_of(u, v);
                    if !(x >= 0.0 && y >= 0.0 && x < w as f32 && y < h as f32) {
                        continue;
                    }
                    // Bilinear between pixel centres, clamped to the edge pixels.
                    let fx = (x - 0.5).clamp(0.0, (w - 1) as f32);
                    let fy = (y - 0.5).clamp(0.0, (h - 1) as f32);
                    let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
                    let (ix1, iy1) = ((ix + 1).min(w - 1), (iy + 1).min(h - 1));
                    let (tx, ty) = (fx - ix as f32, fy - iy as f32);
                    let px = &mut row[u * channels..(u + 1) * channels];
                    for (c, o) in px.iter_mut().enumerate() {
                        let at = |xx: usize, yy: usize| img[(yy * w + xx) * channels + c];
                        let top = at(ix, iy) * (1.0 - tx) + at(ix1, iy) * tx;
                        let bot = at(ix, iy1) * (1.0 - tx) + at(ix1, iy1) * tx;
                        *o = top * (1.0 - ty) + bot * ty;
                    }
                }
            });
        out
    }

    /// Resample a `w x h` mask onto the canvas with nearest-neighbour lookup; `false` outside
    /// the source image.
    ///
    /// # Panics
    ///
    /// When `mask.len() != w * h`.
    pub fn apply_mask(&self, mask: &[bool], w: usize, h: usize) -> Vec<bool> {
        assert_eq!(mask.len(), w * h, "canvas: mask has the wrong size");
        let n = self.size;
        let mut out = vec![false; n * n];
        out.par_chunks_mut(n).enumerate().for_each(|(v, row)| {
            for (u, o) in row.iter_mut().enumerate() {
                let (x, y) = self.source_of(u, v);
                if x >= 0.0 && y >= 0.0 && x < w as f32 && y < h as f32 {
                    let (ix, iy) = ((x as usize).min(w - 1), (y as usize).min(h - 1));
                    *o = mask[iy * w + ix];
                }
            }
        });
        out
    }
}

/// A running mean of finite-or-infinite values; NaN values (undefined metrics, e.g. an empty
/// garment mask) are skipped.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunningMean {
    sum: f64,
    n: usize,
}

impl RunningMean {
    /// Add a value (NaN is skipped).
    pub fn push(&mut self, v: f64) {
        if !v.is_nan() {
            self.sum += v;
            self.n += 1;
        }
    }

    /// Number of values added.
    pub fn count(&self) -> usize {
        self.n
    }

    /// The mean, `None` when nothing was added.
    pub fn mean(&self) -> Option<f64> {
        (self.n > 0).then(|| self.sum / self.n as f64)
    }
}

/// The metrics of one frame (already on the canvas).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameMetrics {
    /// PSNR (dB) over the full canvas.
    pub psnr: f64,
    /// SSIM over the full canvas.
    pub ssim: f64,
    /// LPIPS over the full canvas, when an LPIPS network was given.
    pub lpips: Option<f64>,
    /// PSNR over the garment mask (NaN when the mask is empty or absent).
    pub garment_psnr: f64,
    /// SSIM map averaged over the garment mask (NaN when empty or absent).
    pub garment_ssim: f64,
    /// LPIPS with the non-garment pixels of both images set white.
    pub garment_lpips: Option<f64>,
}

/// PSNR, SSIM and (optionally) LPIPS accumulated over frames, for the full canvas and for the
/// garment region. Serialises as the means over frames ([`MetricMeans`]).
#[derive(Debug, Clone, Default, Serialize)]
#[serde(into = "MetricMeans")]
pub struct MetricRow {
    /// Row label (method, ablation, subject...).
    pub label: String,
    frames: usize,
    psnr: RunningMean,
    ssim: RunningMean,
    lpips: RunningMean,
    garment_psnr: RunningMean,
    garment_ssim: RunningMean,
    garment_lpips: RunningMean,
}

/// Means over frames of a [`MetricRow`]; `None` where no frame contributed a value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricMeans {
    /// Row label.
    pub label: String,
    /// Frames accumulated.
    pub frames: usize,
    /// Mean full-canvas PSNR (dB).
    pub psnr: Option<f64>,
    /// Mean full-canvas SSIM.
    pub ssim: Option<f64>,
    /// Mean full-canvas LPIPS.
    pub lpips: Option<f64>,
    /// Mean garment-region PSNR (dB), over frames with a non-empty garment mask.
    pub garment_psnr: Option<f64>,
    /// Mean garment-region SSIM.
    pub garment_ssim: Option<f64>,
    /// Mean garment-region LPIPS.
    pub garment_lpips: Option<f64>,
}

impl From<MetricRow> for MetricMeans {
    fn from(r: MetricRow) -> Self {
        r.means()
    }
}

impl MetricRow {
    /// An empty row with a label.
    pub fn new(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            ..Self::default()
        }
    }

    /// Compute one frame's metrics on the `size x size` canvas and add them.
    ///
    /// `pred` and `gt` are `size x size x 3` canvases (see [`BodyCanvas::apply`]);
    /// `garment` is the garment mask on the canvas (`size * size`), typically the reference
    /// frame's garment segmentation; without it the garment metrics are NaN / skipped. LPIPS is
    /// computed when `lpips` is given.
    pub fn push_frame(
        &mut self,
        pred: &[f32],
        gt: &[f32],
        size: usize,
        garment: Option<&[bool]>,
        lpips: Option<&Lpips>,
    ) -> Result<FrameMetrics> {
        let m = frame_metrics(pred, gt, size, garment, lpips)?;
        self.push(&m);
        Ok(m)
    }

    /// Add precomputed frame metrics.
    pub fn push(&mut self, m: &FrameMetrics) {
        self.frames += 1;
        self.psnr.push(m.psnr);
        self.ssim.push(m.ssim);
        if let Some(v) = m.lpips {
            self.lpips.push(v);
        }
        self.garment_psnr.push(m.garment_psnr);
        self.garment_ssim.push(m.garment_ssim);
        if let Some(v) = m.garment_lpips {
            self.garment_lpips.push(v);
        }
    }

    /// Frames added so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The means over frames.
    pub fn means(&self) -> MetricMeans {
        MetricMeans {
            label: self.label.clone(),
            frames: self.frames,
            psnr: self.psnr.mean(),
            ssim: self.ssim.mean(),
            lpips: self.lpips.mean(),
            garment_psnr: self.garment_psnr.mean(),
            garment_ssim: self.garment_ssim.mean(),
            garment_lpips: self.garment_lpips.mean(),
        }
    }
}

/// One frame's metrics on the `size x size` canvas (see [`MetricRow::push_frame`]).
pub fn frame_metrics(
    pred: &[f32],
    gt: &[f32],
    size: usize,
    garment: Option<&[bool]>,
    lpips: Option<&Lpips>,
) -> Result<FrameMetrics> {
    let npx = size
        .checked_mul(size)
        .ok_or_else(|| TrainError::Invalid(format!("metrics: canvas size {size} overflows")))?;
    if pred.len() != npx * 3 || gt.len() != npx * 3 {
        return Err(TrainError::Invalid(format!(
            "metrics: canvases must be {size}x{size}x3 = {} values, got {} and {}",
            npx * 3,
            pred.len(),
            gt.len()
        )));
    }
    if let Some(g) = garment {
        if g.len() != npx {
            return Err(TrainError::Invalid(format!(
                "metrics: garment mask must be {size}x{size} = {npx} values, got {}",
                g.len()
            )));
        }
    }
    let full_psnr = psnr(pred, gt);
    let full_ssim = f64::from(ssim(pred, gt, size, size, 3));
    let full_lpips = match lpips {
        Some(l) => Some(f64::from(l.distance(pred, gt, size, size)?)),
        None => None,
    };
    let nonempty = garment.filter(|g| g.iter().any(|&k| k));
    let (g_psnr, g_ssim, g_lpips) = match nonempty {
        Some(g) => {
            let gp = psnr_masked(pred, gt, g);
            let gs = f64::from(ssim_masked(pred, gt, size, size, 3, g));
            let gl = match lpips {
                Some(l) => {
                    let pw = whiten_outside(pred, g);
                    let gw = whiten_outside(gt, g);
                    Some(f64::from(l.distance(&pw, &gw, size, size)?))
                }
                None => None,
            };
            (gp, gs, gl)
        }
        None => (f64::NAN, f64::NAN, None),
    };
    Ok(FrameMetrics {
        psnr: full_psnr,
        ssim: full_ssim,
        lpips: full_lpips,
        garment_psnr: g_psnr,
        garment_ssim: g_ssim,
        garment_lpips: g_lpips,
    })
}

/// A 3-channel image with the pixels outside `mask` set white.
pub fn whiten_outside(img: &[f32], mask: &[bool]) -> Vec<f32> {
    img.chunks_exact(3)
        .zip(mask)
        .flat_map(|(px, &k)| if k { [px[0], px[1], px[2]] } else { [1.0; 3] })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canvas_box_geometry() {
        // A 100 x 200 body box centred at (150, 200): side 220, box from (40, 90).
        let c = BodyCanvas::new([100.0, 100.0, 200.0, 300.0], 220).unwrap();
        assert!((c.side - 220.0).abs() < 1e-4);
        assert!((c.x0 - 40.0).abs() < 1e-4 && (c.y0 - 90.0).abs() < 1e-4);
        // Canvas pixel (110, 110) sits at the body centre (+ half a pixel).
        let (x, y) = c.source_of(110, 110);
        assert!((x - 150.5).abs() < 1e-4 && (y - 200.5).abs() < 1e-4);
        let (u, v) = c.canvas_of(150.5, 200.5);
        assert!((u - 110.5).abs() < 1e-4 && (v - 110.5).abs() < 1e-4);
        assert!(BodyCanvas::new([0.0, 0.0, 0.0, 0.0], 10).is_err());
        assert!(BodyCanvas::new([0.0, f32::NAN, 1.0, 1.0], 10).is_err());
        assert!(BodyCanvas::new([0.0, 0.0, 1.0, 1.0], 0).is_err());
    }

    #[test]
    fn canvas_pixel_maps_and_outside_is_white() {
        // 1:1 scale: a 10x10 box at (5, 5) in a 20x20 image, canvas side 11 -> box side 11.
        let (w, h) = (20usize, 20usize);
        let img: Vec<f32> = (0..w * h)
            .flat_map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                [x / 100.0, y / 100.0, 0.5]
            })
            .collect();
        let c = BodyCanvas::new([5.5, 5.5, 15.5, 15.5], 11).unwrap();
        // Box: centre 10.5, side 11, x0 = 5: canvas pixel u samples source x = 5 + u + 0.5,
        // the centre of source pixel 5 + u.
        let out = c.apply(&img, w, h, 3);
        assert_eq!(out.len(), 11 * 11 * 3);
        // Canvas (3, 7) -> source pixel (8, 12)'s centre exactly: pixel value (8/100, 12/100, .5).
        let p = &out[(7 * 11 + 3) * 3..(7 * 11 + 4) * 3];
        assert!(
            (p[0] - 0.08).abs() < 1e-6 && (p[1] - 0.12).abs() < 1e-6,
            "{p:?}"
        );
        assert!((p[2] - 0.5).abs() < 1e-6);

        // A box partly outside the image: left part is white.
        let c = BodyCanvas::new([-9.5, 5.5, 0.5, 15.5], 11).unwrap();
        let out = c.apply(&img, w, h, 3);
        // x0 = -10, y0 = 5: canvas u = 0 samples x = -9.5 (< 0): white.
        assert_eq!(&out[0..3], &[1.0, 1.0, 1.0]);
        // Canvas u = 10 samples x = 0.5 (inside): pixel 0's value.
        let p = &out[(7 * 11 + 10) * 3..(7 * 11 + 11) * 3];
        assert!(p[0].abs() < 1e-6 && (p[1] - 0.12).abs() < 1e-6, "{p:?}");
        // Bilinear halfway between pixel centres.
        let c = BodyCanvas {
            x0: 1.0,
            y0: 1.0,
            side: 2.0,
            size: 2,
        };
        // Canvas (0, 0) samples source (1.5, 1.5) = pixel (1, 1) centre; scale 1.
        let out = c.apply(&img, w, h, 3);
        assert!((out[0] - 0.01).abs() < 1e-6);
        let c = BodyCanvas {
            x0: 1.5,
            y0: 1.0,
            side: 2.0,
            size: 2,
        };
        // Canvas (0, 0) samples source (2.0, 1.5): halfway between x = 1 and 2.
        let out = c.apply(&img, w, h, 3);
        assert!((out[0] - 0.015).abs() < 1e-6, "{}", out[0]);
    }

    #[test]
    fn canvas_mask_nearest_and_outside_false() {
        let (w, h) = (4usize, 4usize);
        let mut mask = vec![false; w * h];
        mask[2 * w + 1] = true; // pixel (1, 2)
        let c = BodyCanvas {
            x0: -2.0,
            y0: 0.0,
            side: 8.0,
            size: 8,
        };
        let out = c.apply_mask(&mask, w, h);
        // Canvas u samples x = u - 1.5: u = 3 -> x = 1.5 (pixel 1); v = 2 -> y = 2.5.
        assert!(out[2 * 8 + 3]);
        assert_eq!(out.iter().filter(|&&k| k).count(), 1);
        // Everything sampled from outside is false.
        let all = vec![true; w * h];
        let out = c.apply_mask(&all, w, h);
        assert!(!out[0] && !out[1]); // x = -1.5, -0.5
        assert!(out[2]); // x = 0.5
        assert!(!out[5 * 8 + 6] && !out[4 * 8 + 3]); // x = 4.5; y = 4.5
    }

    #[test]
    fn metric_row_means() {
        let size = 16;
        let gt = vec![0.5f32; size * size * 3];
        let pred = vec![0.6f32; size * size * 3];
        let mut garment = vec![false; size * size];
        garment[..size * 4].iter_mut().for_each(|k| *k = true);
        let mut row = MetricRow::new("test");
        let m = row
            .push_frame(&pred, &gt, size, Some(&garment), None)
            .unwrap();
        assert!((m.psnr - 20.0).abs() < 1e-4);
        assert!((m.garment_psnr - 20.0).abs() < 1e-4);
        assert!(m.lpips.is_none());
        row.push_frame(&gt, &gt, size, None, None).unwrap();
        let means = row.means();
        assert_eq!(means.frames, 2);
        assert_eq!(means.psnr, Some(f64::INFINITY));
        // Only the first frame had a garment mask.
        assert!((means.garment_psnr.unwrap() - 20.0).abs() < 1e-4);
        assert!(means.lpips.is_none());
        let json = serde_json::to_value(&row).unwrap();
        assert_eq!(json["label"], "test");
        assert_eq!(json["frames"], 2);
        assert!(row.push_frame(&pred, &gt, size + 1, None, None).is_err());
        let short = vec![true; 3];
        assert!(row
            .push_frame(&pred, &gt, size, Some(&short), None)
            .is_err());
    }

    #[test]
    fn whiten_outside_sets_white() {
        let img = vec![0.2f32; 6];
        assert_eq!(
            whiten_outside(&img, &[true, false]),
            vec![0.2, 0.2, 0.2, 1.0, 1.0, 1.0]
        );
    }
}
