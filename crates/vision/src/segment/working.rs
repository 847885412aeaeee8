//! The reduced working resolution of segmentation and description: the person's bounding box
//! (with a margin), scaled so that its long side is about [`WORKING_LONG_SIDE`] pixels. Images,
//! masks and label maps are shrunk into the frame and labels are mapped back to full resolution.

use rayon::prelude::*;
use render::Camera;

use super::{SegLabel, Segmentation};
use crate::parts::{BodyPart, PartMap, NO_JOINT};

/// Long side (pixels) of the person's box at the working resolution.
pub const WORKING_LONG_SIDE: usize = 448;

/// Images whose person box needs less shrinking than this factor are processed as they are.
const MIN_SHRINK: f32 = 0.85;

/// A crop of the full-resolution image and a scale: working pixel (u, v) covers full-resolution
/// x in [x0 + u / scale, x0 + (u + 1) / scale) (and likewise for rows).
#[derive(Clone, Debug, PartialEq)]
pub struct WorkingFrame {
    /// Full-resolution image width.
    pub full_width: usize,
    /// Full-resolution image height.
    pub full_height: usize,
    /// First full-resolution column of the crop.
    pub x0: usize,
    /// First full-resolution row of the crop.
    pub y0: usize,
    /// Working width.
    pub width: usize,
    /// Working height.
    pub height: usize,
    /// Working pixels per full-resolution pixel (at most 1).
    pub scale: f32,
}

impl WorkingFrame {
    /// The frame of the pixels where `fg` is true (`w` x `h`, row-major), or `None` when there
    /// are none or the box is already small enough (then work at full resolution).
    pub fn from_mask(fg: &[bool], w: usize, h: usize, long_side: usize) -> Option<WorkingFrame> {
        let (mut xa, mut xb, mut ya, mut yb) = (w, 0usize, h, 0usize);
        for (y, row) in fg.chunks_exact(w).enumerate() {
            let (Some(a), Some(b)) = (row.iter().position(|&f| f), row.iter().rposition(|&f| f))
            else {
                continue;
            };
            xa = xa.min(a);
            xb = xb.max(b);
            ya = ya.min(y);
            yb = yb.max(y);
        }
        if xa > xb || ya > yb {
            return None;
        }
        let long = (xb - xa + 1).max(yb - ya + 1);
        let scale = long_side.max(16) as f32 / long as f32;
        if scale >= MIN_SHRINK {
            return None;
        }
        // A margin of 3 % of the long side keeps the morphology away from the crop border.
        let m = (long * 3).div_ceil(100) + 2;
        let (x0, y0) = (xa.saturating_sub(m), ya.saturating_sub(m));
        let (x1, y1) = ((xb + 1 + m).min(w), (yb + 1 + m).min(h));
        let width = (((x1 - x0) as f32 * scale).ceil() as usize).max(1);
        let height = (((y1 - y0) as f32 * scale).ceil() as usize).max(1);
        Some(WorkingFrame {
            full_width: w,
            full_height: h,
            x0,
            y0,
            width,
            height,
            scale,
        })
    }

    /// The frame of a soft person mask (thresholded at 0.5).
    pub fn from_soft_mask(
        mask: &[f32],
        w: usize,
        h: usize,
        long_side: usize,
    ) -> Option<WorkingFrame> {
        let fg: Vec<bool> = mask.iter().map(|&m| m >= 0.5).collect();
        WorkingFrame::from_mask(&fg, w, h, long_side)
    }

    /// Full-resolution column range of working column `u` (non-empty, clamped to the image).
    fn cols(&self, u: usize) -> (usize, usize) {
        span(self.x0, u, self.scale, self.full_width)
    }

    /// Full-resolution row range of working row `v`.
    fn rows(&self, v: usize) -> (usize, usize) {
        span(self.y0, v, self.scale, self.full_height)
    }

    /// Full-resolution pixel nearest to the centre of working pixel (u, v).
    fn centre(&self, u: usize, v: usize) -> usize {
        let x = (self.x0 as f32 + (u as f32 + 0.5) / self.scale) as usize;
        let y = (self.y0 as f32 + (v as f32 + 0.5) / self.scale) as usize;
        y.min(self.full_height - 1) * self.full_width + x.min(self.full_width - 1)
    }

    /// Working pixel that contains full-resolution pixel (x, y), if inside the crop.
    fn working_of(&self, x: usize, y: usize) -> Option<usize> {
        if x < self.x0 || y < self.y0 {
            return None;
        }
        let u = ((x - self.x0) as f32 + 0.5) * self.scale;
        let v = ((y - self.y0) as f32 + 0.5) * self.scale;
        let (u, v) = (u as usize, v as usize);
        (u < self.width && v < self.height).then_some(v * self.width + u)
    }

    /// The camera of the working image: intrinsics scaled, principal point moved with the crop.
    pub fn camera(&self, cam: &Camera) -> Camera {
        let mut c = cam.clone();
        c.width = self.width as u32;
        c.height = self.height as u32;
        c.fx = cam.fx * self.scale;
        c.fy = cam.fy * self.scale;
        c.cx = (cam.cx - self.x0 as f32) * self.scale;
        c.cy = (cam.cy - self.y0 as f32) * self.scale;
        c
    }

    /// The image shrunk into the frame (area average).
    pub fn shrink_rgb(&self, rgb: &image::RgbImage) -> image::RgbImage {
        let raw = rgb.as_raw();
        let fw = self.full_width;
        let mut out = vec![0u8; self.width * self.height * 3];
        out.par_chunks_exact_mut(self.width * 3)
            .enumerate()
            .for_each(|(v, row)| {
                let (ya, yb) = self.rows(v);
                for (u, px) in row.chunks_exact_mut(3).enumerate() {
                    let (xa, xb) = self.cols(u);
                    let mut s = [0u32; 3];
                    for y in ya..yb {
                        for x in xa..xb {
                            let k = 3 * (y * fw + x);
                            s[0] += raw[k] as u32;
                            s[1] += raw[k + 1] as u32;
                            s[2] += raw[k + 2] as u32;
                        }
                    }
                    let n = ((yb - ya) * (xb - xa)) as u32;
                    for c in 0..3 {
                        px[c] = ((s[c] + n / 2) / n) as u8;
                    }
                }
            });
        image::RgbImage::from_raw(self.width as u32, self.height as u32, out)
            .unwrap_or_else(|| image::RgbImage::new(self.width as u32, self.height as u32))
    }

    /// A per-pixel value map shrunk into the frame (area average).
    pub fn shrink_mask(&self, mask: &[f32]) -> Vec<f32> {
        let fw = self.full_width;
        let mut out = vec![0.0f32; self.width * self.height];
        out.par_chunks_exact_mut(self.width)
            .enumerate()
            .for_each(|(v, row)| {
                let (ya, yb) = self.rows(v);
                for (u, o) in row.iter_mut().enumerate() {
                    let (xa, xb) = self.cols(u);
                    let mut s = 0.0f32;
                    for y in ya..yb {
                        s += mask[y * fw + xa..y * fw + xb].iter().sum::<f32>();
                    }
                    *o = s / ((yb - ya) * (xb - xa)) as f32;
                }
            });
        out
    }

    /// A full-resolution part map sampled (nearest) into the frame.
    pub fn shrink_parts(&self, parts: &PartMap) -> PartMap {
        let n = self.width * self.height;
        let mut labels = vec![BodyPart::Background; n];
        let mut joint = vec![NO_JOINT; n];
        let mut depth = vec![f32::INFINITY; n];
        for v in 0..self.height {
            for u in 0..self.width {
                let (i, s) = (v * self.width + u, self.centre(u, v));
                labels[i] = parts.labels[s];
                joint[i] = parts.joint[s];
                depth[i] = parts.depth[s];
            }
        }
        PartMap {
            width: self.width,
            height: self.height,
            labels,
            joint,
            depth,
            joints_2d: parts
                .joints_2d
                .iter()
                .map(|p| [self.map_x(p[0]), self.map_y(p[1]), p[2]])
                .collect(),
            crotch_y: self.map_y(parts.crotch_y),
            knee_y: self.map_y(parts.knee_y),
            ankle_y: self.map_y(parts.ankle_y),
        }
    }

    /// A working-resolution part map expanded (nearest) to full resolution.
    pub fn expand_parts(&self, work: &PartMap) -> PartMap {
        let (fw, fh) = (self.full_width, self.full_height);
        let mut labels = vec![BodyPart::Background; fw * fh];
        let mut joint = vec![NO_JOINT; fw * fh];
        let mut depth = vec![f32::INFINITY; fw * fh];
        for y in 0..fh {
            for x in 0..fw {
                if let Some(s) = self.working_of(x, y) {
                    let i = y * fw + x;
                    labels[i] = work.labels[s];
                    joint[i] = work.joint[s];
                    depth[i] = work.depth[s];
                }
            }
        }
        let inv_x = |u: f32| u / self.scale + self.x0 as f32;
        let inv_y = |v: f32| v / self.scale + self.y0 as f32;
        PartMap {
            width: fw,
            height: fh,
            labels,
            joint,
            depth,
            joints_2d: work
                .joints_2d
                .iter()
                .map(|p| [inv_x(p[0]), inv_y(p[1]), p[2]])
                .collect(),
            crotch_y: inv_y(work.crotch_y),
            knee_y: inv_y(work.knee_y),
            ankle_y: inv_y(work.ankle_y),
        }
    }

    /// A full-resolution segmentation sampled (nearest) into the frame.
    pub fn shrink_labels(&self, seg: &Segmentation) -> Segmentation {
        let mut out = Segmentation::background(self.width, self.height);
        for v in 0..self.height {
            for u in 0..self.width {
                out.labels[v * self.width + u] = seg.labels[self.centre(u, v)];
            }
        }
        out
    }

    /// Working-resolution labels mapped back to full resolution: every full-resolution pixel
    /// of the person (`fg`) takes the label of its working pixel, or of the nearest labelled
    /// working pixel where that one is background; everything else is background.
    pub fn expand_labels(&self, work: &Segmentation, fg: &[bool]) -> Segmentation {
        let labelled: Vec<bool> = work
            .labels
            .iter()
            .map(|&l| l != SegLabel::Background)
            .collect();
        let (nearest, _) = super::prior::nearest_source(&labelled, self.width, self.height);
        let fw = self.full_width;
        let mut out = Segmentation::background(fw, self.full_height);
        out.labels
            .par_chunks_exact_mut(fw)
            .enumerate()
            .for_each(|(y, row)| {
                for (x, l) in row.iter_mut().enumerate() {
                    if !fg[y * fw + x] {
                        continue;
                    }
                    let Some(s) = self.working_of(x, y) else {
                        continue;
                    };
                    let src = nearest[s];
                    if src != u32::MAX {
                        *l = work.labels[src as usize];
                    }
                }
            });
        out
    }

    fn map_x(&self, x: f32) -> f32 {
        (x - self.x0 as f32) * self.scale
    }

    fn map_y(&self, y: f32) -> f32 {
        (y - self.y0 as f32) * self.scale
    }
}

/// Full-resolution index range [a, b) covered by working index `u` (origin `o`, size `n`).
fn span(o: usize, u: usize, scale: f32, n: usize) -> (usize, usize) {
    let a = (o as f32 + u as f32 / scale).floor() as usize;
    let b = (o as f32 + (u + 1) as f32 / scale).ceil() as usize;
    let a = a.min(n - 1);
    (a, b.clamp(a + 1, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_round_trip() {
        let (w, h) = (300, 1000);
        let mut fg = vec![false; w * h];
        for y in 100..900 {
            for x in 100..200 {
                fg[y * w + x] = true;
            }
        }
        let f = WorkingFrame::from_mask(&fg, w, h, 200).expect("frame");
        assert!((f.scale - 0.25).abs() < 1e-6);
        assert!(f.height <= 230 && f.width < 60, "{f:?}");
        let mut seg = Segmentation::background(w, h);
        for (l, &m) in seg.labels.iter_mut().zip(&fg) {
            if m {
                *l = SegLabel::Upper;
            }
        }
        let small = f.shrink_labels(&seg);
        let back = f.expand_labels(&small, &fg);
        assert_eq!(back, seg);
        let mask: Vec<f32> = fg.iter().map(|&m| m as u8 as f32).collect();
        let sm = f.shrink_mask(&mask);
        assert_eq!(sm.len(), f.width * f.height);
        assert!(sm.iter().all(|&m| (0.0..=1.0).contains(&m)));
        assert!(WorkingFrame::from_mask(&fg, w, h, 2000).is_none());
    }
}
