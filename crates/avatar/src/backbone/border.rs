//! The background-coloured Gaussians on the person mask's border, seen from the photo's
//! camera: the background the network's generous mask lets into the avatar.

use render::GaussianCloud;

/// Width (pixels) of the mask border whose Gaussians [`border_background`] checks.
pub const BORDER_BAND_PX: usize = 3;

/// How far (metres) behind the rendered depth a border Gaussian still counts as in front.
pub const FRONT_TOLERANCE_M: f32 = 0.03;

/// RGB distance (`[0, 1]`) below which a border Gaussian's colour, or a border pixel's
/// ([`super::front::clean_border`]), is the background's.
pub const BACKGROUND_DISTANCE: f32 = 0.12;

/// Counts the Gaussians in front on the mask's border and finds the background-coloured ones
/// among them: `(border, background indices)`. A Gaussian is on the border when its centre
/// projects inside the `mask` within [`BORDER_BAND_PX`] of its outside, at most
/// [`FRONT_TOLERANCE_M`] behind the rendered `depth` there; it is background-coloured when its
/// base colour (`colours`) is within [`BACKGROUND_DISTANCE`] of the mean of the outside
/// pixels in its window and nearer it than the mean of the inside ones.
pub fn border_background(
    cloud: &GaussianCloud,
    colours: &[[f32; 3]],
    photo: &[f32],
    mask: &[bool],
    depth: &[f32],
    cam: &render::Camera,
) -> (usize, Vec<usize>) {
    let proj = crate::imaging::Projector::new(cam);
    let (w, h) = (proj.width, proj.height);
    let r = BORDER_BAND_PX as i64;
    let (mut border, mut background) = (0, Vec::new());
    for (i, col) in colours.iter().enumerate() {
        let Some([x, y, z]) = proj.project(cloud.means[i]) else {
            continue;
        };
        let Some(p) = proj.pixel(x, y) else { continue };
        if !mask[p] || !(z <= depth[p] + FRONT_TOLERANCE_M) {
            continue;
        }
        let (px, py) = ((p % w) as i64, (p / w) as i64);
        // Outside and inside pixels of the window: the background and the person beside it.
        let (mut out_sum, mut out_k, mut in_sum, mut in_k) = ([0.0f32; 3], 0, [0.0f32; 3], 0);
        for yy in (py - r).max(0)..=(py + r).min(h as i64 - 1) {
            for xx in (px - r).max(0)..=(px + r).min(w as i64 - 1) {
                let q = yy as usize * w + xx as usize;
                let (sum, k) = if mask[q] {
                    (&mut in_sum, &mut in_k)
                } else {
                    (&mut out_sum, &mut out_k)
                };
                (0..3).for_each(|c| sum[c] += photo[q * 3 + c]);
                *k += 1;
            }
        }
        if out_k == 0 {
            continue;
        }
        border += 1;
        let dist2 = |sum: &[f32; 3], k: usize| -> f32 {
            (0..3).map(|c| (col[c] - sum[c] / k as f32).powi(2)).sum()
        };
        let d_bg = dist2(&out_sum, out_k);
        // A dark garment beside a dark background is the garment: it must also be nearer the
        // background than the person's pixels beside it.
        let nearer_person = in_k > 0 && dist2(&in_sum, in_k) <= d_bg;
        if d_bg < BACKGROUND_DISTANCE * BACKGROUND_DISTANCE && !nearer_person {
            background.push(i);
        }
    }
    (border, background)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point at depth `z` in front of the test camera that projects onto pixel `(x, y)`.
    fn on_pixel(x: f32, y: f32, z: f32) -> [f32; 3] {
        [
            (x + 0.5 - 16.0) * z / 32.0,
            (y + 0.5 - 16.0) * z / 32.0,
            z - 2.0,
        ]
    }

    #[test]
    fn flags_only_background_colours_in_front_on_the_border() {
        let (w, h) = (32usize, 32usize);
        let cam = render::Camera::look_at(
            [0.0, 0.0, -2.0],
            [0.0; 3],
            [0.0, -1.0, 0.0],
            32,
            32,
            32.0,
            32.0,
        )
        .unwrap();
        // The left half is the person (dark blue), the right half a white background.
        let mask: Vec<bool> = (0..w * h).map(|i| i % w < 16).collect();
        let person = [0.1f32, 0.1, 0.4];
        let photo: Vec<f32> = mask
            .iter()
            .flat_map(|&m| if m { person } else { [1.0; 3] })
            .collect();
        let depth = vec![2.0f32; w * h];
        let mut cloud = GaussianCloud::new(0);
        cloud.means = vec![
            on_pixel(15.0, 16.0, 2.0), // on the border, white: flagged
            on_pixel(15.0, 16.0, 2.0), // on the border, the person's colour
            on_pixel(5.0, 16.0, 2.0),  // white, but far inside
            on_pixel(15.0, 16.0, 2.5), // white, on the border but behind the surface
        ];
        let colours = [[1.0f32; 3], person, [1.0; 3], [1.0; 3]];
        let (border, flagged) = border_background(&cloud, &colours, &photo, &mask, &depth, &cam);
        assert_eq!((border, flagged), (2, vec![0]));
    }
}
