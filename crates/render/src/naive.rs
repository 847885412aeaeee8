//! Straightforward reference renderer: every pixel walks the whole depth-sorted list, no tiles.
//! Used as the speed baseline and as an oracle for the tiled forward pass.

use rayon::prelude::*;

use crate::camera::Camera;
use crate::cloud::GaussianCloud;
use crate::error::Result;
use crate::forward::splat_alpha;
use crate::image::Image;
use crate::project::{ProjCam, T_MIN};
use crate::splat::prepare;

/// Renders RGB and alpha with the same rules as [`crate::render`], one pixel at a time.
pub fn render_naive(
    cloud: &GaussianCloud,
    camera: &Camera,
    background: [f32; 3],
) -> Result<(Image, Image)> {
    cloud.validate()?;
    camera.validate()?;
    let (w, h) = (camera.width as usize, camera.height as usize);
    let pc = ProjCam::new(camera);
    let prep = prepare(cloud, &pc, None);
    let mut order: Vec<usize> = (0..cloud.len())
        .filter(|&i| prep.splats[i].bbox[2] >= prep.splats[i].bbox[0])
        .collect();
    order.sort_by(|&a, &b| {
        prep.splats[a]
            .depth
            .total_cmp(&prep.splats[b].depth)
            .then(a.cmp(&b))
    });
    let sorted: Vec<_> = order.iter().map(|&i| prep.splats[i]).collect();
    let mut rgb = Image::filled(w, h, 3, 0.0);
    let mut alpha = Image::filled(w, h, 1, 0.0);
    rgb.data
        .par_chunks_mut(w * 3)
        .zip(alpha.data.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, (row, arow))| {
            for x in 0..w {
                let mut t = 1.0f32;
                let mut c = [0.0f32; 3];
                for sp in &sorted {
                    let (xi, yi) = (x as i32, y as i32);
                    if xi < sp.bbox[0] || xi > sp.bbox[2] || yi < sp.bbox[1] || yi > sp.bbox[3] {
                        continue;
                    }
                    let dx = sp.xy[0] - (x as f32 + 0.5);
                    let dy = sp.xy[1] - (y as f32 + 0.5);
                    let Some((a, _)) = splat_alpha(sp, dx, dy) else {
                        continue;
                    };
                    let next_t = t * (1.0 - a);
                    if next_t <= T_MIN {
                        break;
                    }
                    let wgt = a * t;
                    for (cj, col) in c.iter_mut().zip(sp.color) {
                        *cj += wgt * col;
                    }
                    t = next_t;
                }
                for j in 0..3 {
                    row[x * 3 + j] = c[j] + t * background[j];
                }
                arow[x] = 1.0 - t;
            }
        });
    Ok((rgb, alpha))
}
