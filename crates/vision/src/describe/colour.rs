//! The dominant colour of a region and its name from a small palette (nearest in CIE Lab).

use common::colour::{delta_e, rgb8_to_lab};

/// Named colours (sRGB).
pub const PALETTE: [(&str, [u8; 3]); 26] = [
    ("black", [20, 20, 22]),
    ("white", [245, 245, 245]),
    ("cream", [240, 230, 200]),
    ("light grey", [195, 195, 195]),
    ("grey", [128, 128, 128]),
    ("dark grey", [70, 70, 72]),
    ("red", [200, 30, 40]),
    ("burgundy", [115, 20, 40]),
    ("pink", [240, 150, 180]),
    ("orange", [240, 130, 30]),
    ("yellow", [235, 215, 50]),
    ("beige", [215, 195, 160]),
    ("brown", [115, 70, 40]),
    ("khaki", [165, 155, 105]),
    ("olive", [105, 105, 40]),
    ("green", [40, 150, 60]),
    ("dark green", [25, 80, 45]),
    ("teal", [20, 125, 130]),
    ("light blue", [140, 190, 230]),
    ("blue", [40, 80, 200]),
    ("navy blue", [25, 35, 95]),
    ("denim blue", [70, 100, 145]),
    ("purple", [110, 50, 150]),
    ("lavender", [180, 160, 220]),
    ("gold", [200, 160, 50]),
    ("magenta", [200, 40, 150]),
];

/// The palette name nearest to `rgb` in Lab.
pub fn colour_name(rgb: [u8; 3]) -> &'static str {
    let lab = rgb8_to_lab(rgb);
    PALETTE
        .iter()
        .min_by(|a, b| delta_e(lab, rgb8_to_lab(a.1)).total_cmp(&delta_e(lab, rgb8_to_lab(b.1))))
        .map_or("unknown", |p| p.0)
}

/// The dominant colour of the pixels `idx` of `rgb`: k-means (k = 3, deterministic lightness
/// initialisation) in Lab, the mean sRGB of the largest cluster. `None` for no pixels.
pub fn dominant_colour(rgb: &image::RgbImage, idx: &[usize]) -> Option<[u8; 3]> {
    if idx.is_empty() {
        return None;
    }
    let raw = rgb.as_raw();
    let step = idx.len().div_ceil(20_000).max(1);
    let px: Vec<[u8; 3]> = idx
        .iter()
        .step_by(step)
        .map(|&i| [raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]])
        .collect();
    let lab: Vec<[f32; 3]> = px.iter().map(|&c| rgb8_to_lab(c)).collect();
    let k = 3.min(lab.len());
    let mut ls: Vec<f32> = lab.iter().map(|l| l[0]).collect();
    ls.sort_by(f32::total_cmp);
    let mut centres: Vec<[f32; 3]> = (0..k)
        .map(|c| {
            let q = ls[((2 * c + 1) * (ls.len() - 1)) / (2 * k)];
            let near = lab
                .iter()
                .min_by(|a, b| (a[0] - q).abs().total_cmp(&(b[0] - q).abs()))
                .copied();
            near.unwrap_or([q, 0.0, 0.0])
        })
        .collect();
    let mut assign = vec![0usize; lab.len()];
    for _ in 0..10 {
        for (a, l) in assign.iter_mut().zip(&lab) {
            *a = (0..k)
                .min_by(|&x, &y| delta_e(*l, centres[x]).total_cmp(&delta_e(*l, centres[y])))
                .unwrap_or(0);
        }
        for (c, centre) in centres.iter_mut().enumerate() {
            let mut s = [0.0f64; 3];
            let mut n = 0usize;
            for (l, _) in lab.iter().zip(&assign).filter(|(_, &a)| a == c) {
                for d in 0..3 {
                    s[d] += l[d] as f64;
                }
                n += 1;
            }
            if n > 0 {
                *centre = s.map(|v| (v / n as f64) as f32);
            }
        }
    }
    let mut counts = vec![0usize; k];
    for &a in &assign {
        counts[a] += 1;
    }
    let best = (0..k).max_by_key(|&c| (counts[c], std::cmp::Reverse(c)))?;
    let mut s = [0u64; 3];
    let mut n = 0u64;
    for (p, _) in px.iter().zip(&assign).filter(|(_, &a)| a == best) {
        for d in 0..3 {
            s[d] += p[d] as u64;
        }
        n += 1;
    }
    Some(s.map(|v| (v / n.max(1)) as u8))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert_eq!(colour_name([22, 33, 100]), "navy blue");
        assert_eq!(colour_name([250, 250, 250]), "white");
        assert_eq!(colour_name([190, 30, 40]), "red");
        let mut img = image::RgbImage::new(10, 1);
        for x in 0..10 {
            img.put_pixel(
                x,
                0,
                image::Rgb(if x < 7 { [200, 30, 40] } else { [0, 0, 0] }),
            );
        }
        let idx: Vec<usize> = (0..10).collect();
        assert_eq!(dominant_colour(&img, &idx), Some([200, 30, 40]));
        assert_eq!(dominant_colour(&img, &[]), None);
    }
}
