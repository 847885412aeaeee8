//! Bilinear sampling: the network crop from a photo, and crop-resolution maps back to photo resolution.

use super::roi::{Roi, CROP};
use image::RgbImage;
use rayon::prelude::*;

/// Bilinear sample of an RGB image at continuous pixel coordinates (x, y)
/// (pixel centres at +0.5), in [0, 1]; black outside the image.
pub fn bilinear_rgb(img: &RgbImage, x: f32, y: f32) -> [f32; 3] {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let xs = x - 0.5;
    let ys = y - 0.5;
    let x0 = xs.floor();
    let y0 = ys.floor();
    let fx = xs - x0;
    let fy = ys - y0;
    let (x0, y0) = (x0 as i64, y0 as i64);
    let raw = img.as_raw();
    let mut out = [0.0f32; 3];
    for (dy, wy) in [(0i64, 1.0 - fy), (1, fy)] {
        for (dx, wx) in [(0i64, 1.0 - fx), (1, fx)] {
            let (px, py) = (x0 + dx, y0 + dy);
            if px < 0 || py < 0 || px >= w || py >= h {
                continue;
            }
            let k = ((py * w + px) * 3) as usize;
            let wt = wx * wy / 255.0;
            for c in 0..3 {
                out[c] += wt * raw[k + c] as f32;
            }
        }
    }
    out
}

/// Bilinear sample of a `CROP` x `CROP` single-channel map at crop coordinates
/// (u, v), clamping to the border; `None` outside the crop.
pub fn bilinear_crop_map(map: &[f32], u: f32, v: f32) -> Option<f32> {
    let n = CROP as f32;
    if !(u >= 0.0 && v >= 0.0 && u <= n && v <= n) {
        return None;
    }
    let last = (CROP - 1) as f32;
    let us = (u - 0.5).clamp(0.0, last);
    let vs = (v - 0.5).clamp(0.0, last);
    let (u0, v0) = (us.floor() as usize, vs.floor() as usize);
    let (u1, v1) = ((u0 + 1).min(CROP - 1), (v0 + 1).min(CROP - 1));
    let (fu, fv) = (us - u0 as f32, vs - v0 as f32);
    let at = |r: usize, c: usize| map[r * CROP + c];
    let top = at(v0, u0) * (1.0 - fu) + at(v0, u1) * fu;
    let bot = at(v1, u0) * (1.0 - fu) + at(v1, u1) * fu;
    Some(top * (1.0 - fv) + bot * fv)
}

/// The network input: a `CROP` x `CROP` RGB crop of `img` over `roi` (in the
/// coordinates of `img`), NHWC f32 in [0, 1], black outside the image.
pub fn crop_input(img: &RgbImage, roi: &Roi) -> Vec<f32> {
    let mut out = vec![0.0f32; CROP * CROP * 3];
    out.par_chunks_mut(CROP * 3)
        .enumerate()
        .for_each(|(i, row)| {
            for j in 0..CROP {
                let p = roi.crop_to_image(j as f32 + 0.5, i as f32 + 0.5);
                let c = bilinear_rgb(img, p[0], p[1]);
                row[j * 3..j * 3 + 3].copy_from_slice(&c);
            }
        });
    out
}

/// Warps a crop-resolution map (e.g. segmentation logits) back to a
/// `width` x `height` photo through `roi`, filling `outside` beyond the crop;
/// `f` is applied to every warped value (e.g. a sigmoid).
pub fn warp_to_image(
    map: &[f32],
    roi: &Roi,
    width: u32,
    height: u32,
    outside: f32,
    f: impl Fn(f32) -> f32 + Sync,
) -> Vec<f32> {
    let (w, h) = (width as usize, height as usize);
    let mut out = vec![outside; w * h];
    // Only the ROI's bounding box can receive values.
    let n = CROP as f32;
    let corners = [(0.0, 0.0), (n, 0.0), (n, n), (0.0, n)].map(|(u, v)| roi.crop_to_image(u, v));
    let lo = |k: usize| corners.iter().map(|c| c[k]).fold(f32::INFINITY, f32::min);
    let hi = |k: usize| {
        corners
            .iter()
            .map(|c| c[k])
            .fold(f32::NEG_INFINITY, f32::max)
    };
    let (j0, j1) = (
        lo(0).floor().clamp(0.0, w as f32) as usize,
        hi(0).ceil().clamp(0.0, w as f32) as usize,
    );
    let (i0, i1) = (
        lo(1).floor().clamp(0.0, h as f32) as usize,
        hi(1).ceil().clamp(0.0, h as f32) as usize,
    );
    if j0 >= j1 || i0 >= i1 {
        return out;
    }
    out[i0 * w..i1 * w]
        .par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(di, row)| {
            let i = i0 + di;
            for (j, o) in row.iter_mut().enumerate().take(j1).skip(j0) {
                let c = roi.image_to_crop(j as f32 + 0.5, i as f32 + 0.5);
                if let Some(v) = bilinear_crop_map(map, c[0], c[1]) {
                    *o = f(v);
                }
            }
        });
    out
}

/// Box-downscales an image by an integer factor `k` (each output pixel the mean of a k x k block).
pub fn box_downscale(img: &RgbImage, k: u32) -> RgbImage {
    if k <= 1 {
        return img.clone();
    }
    let (w, h) = ((img.width() / k).max(1), (img.height() / k).max(1));
    let mut out = RgbImage::new(w, h);
    let src = img.as_raw();
    let sw = img.width() as usize;
    out.par_chunks_mut(w as usize * 3)
        .enumerate()
        .for_each(|(i, row)| {
            for j in 0..w as usize {
                let mut acc = [0u32; 3];
                for di in 0..k as usize {
                    let r = i * k as usize + di;
                    for dj in 0..k as usize {
                        let c = j * k as usize + dj;
                        let p = (r * sw + c) * 3;
                        for ch in 0..3 {
                            acc[ch] += src[p + ch] as u32;
                        }
                    }
                }
                let n = k * k;
                for ch in 0..3 {
                    row[j * 3 + ch] = ((acc[ch] + n / 2) / n) as u8;
                }
            }
        });
    out
}
