//! Colours from the photo: visible Gaussians sample it (bilinear); hidden ones take the photo
//! at their image position when the surface in front there is the same body region (the back
//! of a leg looks like its front), else the colour of the nearest seen Gaussian of that region;
//! then the hidden copies are shaded by the light the seen side shows ([`ShadingFit`]).

use rayon::prelude::*;
use render::mesh::NO_FACE;

use crate::imaging::bilinear3;
use common::grid::PointGrid;
use vision::parts::BodyPart;

/// Inputs of the colouring.
pub struct ColourInput<'a> {
    /// Photo as floats `[h*w*3]`.
    pub photo: &'a [f32],
    /// Photo width.
    pub width: usize,
    /// Photo height.
    pub height: usize,
    /// Person mask (true = person).
    pub person: &'a [bool],
    /// Projected image position and depth per Gaussian.
    pub uvz: &'a [[f32; 3]],
    /// Visibility per Gaussian.
    pub visible: &'a [bool],
    /// Face id of the z-buffer per pixel.
    pub face_id: &'a [u32],
    /// Group of every mesh face.
    pub face_group: &'a [u8],
    /// Group of every Gaussian.
    pub group: &'a [u8],
    /// Canonical centres.
    pub canon: &'a [[f32; 3]],
    /// Offset length per Gaussian (hull Gaussians of a loose garment copy the front).
    pub offset_len: &'a [f32],
    /// Hidden Gaussians take the median colour of the nearest seen Gaussians of their region
    /// ([`REGIONAL_NEIGHBOURS`] within [`REGIONAL_RADIUS_M`]) instead of the photo at their
    /// image position, so a print, a face or a button line in front is not copied onto the back.
    pub regional_back: bool,
    /// The photo's hair pixels, if known: with [`ColourInput::regional_back`], a hidden
    /// Gaussian of the back of the head takes the median colour of the seen head Gaussians on
    /// hair pixels (the back of a short-haired head is hair, not the face's skin beside it).
    pub hair: Option<&'a [bool]>,
    /// Posed (photo-pose, world) unit normals per Gaussian, when known: the hidden Gaussians'
    /// colours are then shaded by the light the seen side shows ([`ShadingFit`]).
    pub normals: Option<&'a [[f32; 3]]>,
}

/// Fewest seen head Gaussians on hair pixels for the back of the head to take the hair's
/// colour; with fewer (a bald head, a hood) the region's usual median applies.
pub const MIN_HAIR_NEIGHBOURS: usize = 4;

/// Seen neighbours whose median colours a hidden Gaussian with [`ColourInput::regional_back`].
pub const REGIONAL_NEIGHBOURS: usize = 24;

/// How far (metres, canonical) those neighbours are looked for.
pub const REGIONAL_RADIUS_M: f32 = 0.25;

/// The per-channel median of the photo colours of the seen Gaussians of `i`'s group nearest to
/// it (see [`ColourInput::regional_back`]; for the back of the head, of the seen head
/// Gaussians on hair pixels when there are enough, see [`ColourInput::hair`]); `None` when
/// there are none within reach.
fn regional_colour(
    inp: &ColourInput,
    grid: &PointGrid,
    seen: &[bool],
    i: usize,
    sample: &dyn Fn(usize) -> [f32; 3],
) -> Option<[f32; 3]> {
    let g = inp.group[i];
    if let Some(hair) = inp.hair.filter(|_| is_part(g, BodyPart::HeadBack)) {
        // The back of the head: hair the photo shows, wherever on the head it is.
        let on_hair = |j: usize| pixel_index(inp, inp.uvz[j]).is_some_and(|k| hair[k]);
        let head = |j: usize| {
            is_part(inp.group[j], BodyPart::HeadBack) || is_part(inp.group[j], BodyPart::Face)
        };
        if let Some(c) = median_of_nearest(inp, grid, seen, i, sample, |j| head(j) && on_hair(j))
            .filter(|(n, _)| *n >= MIN_HAIR_NEIGHBOURS)
        {
            return Some(c.1);
        }
    }
    median_of_nearest(inp, grid, seen, i, sample, |j| inp.group[j] == g).map(|(_, c)| c)
}

/// The per-channel median of the photo colours of the seen Gaussians accepted by `accept`
/// nearest to `i` (at most [`REGIONAL_NEIGHBOURS`] within [`REGIONAL_RADIUS_M`]), with how
/// many there were; `None` when there are none.
fn median_of_nearest(
    inp: &ColourInput,
    grid: &PointGrid,
    seen: &[bool],
    i: usize,
    sample: &dyn Fn(usize) -> [f32; 3],
    accept: impl Fn(usize) -> bool,
) -> Option<(usize, [f32; 3])> {
    let mut near: Vec<(f32, usize)> = Vec::new();
    grid.for_near_radius(inp.canon[i], REGIONAL_RADIUS_M, |j| {
        let d2 = common::grid::dist2(inp.canon[j], inp.canon[i]);
        // The grid clamps a query beyond its box into its border cells: check the distance.
        if seen[j] && accept(j) && d2 <= REGIONAL_RADIUS_M * REGIONAL_RADIUS_M {
            near.push((d2, j));
        }
    });
    if near.is_empty() {
        return None;
    }
    near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    near.truncate(REGIONAL_NEIGHBOURS);
    let cols: Vec<[f32; 3]> = near.iter().map(|&(_, j)| sample(j)).collect();
    Some((
        cols.len(),
        std::array::from_fn(|c| median(cols.iter().map(|col| col[c]).collect())),
    ))
}

/// How a Gaussian got its colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum ColourSource {
    /// Seen: sampled from the photo.
    Seen = 0,
    /// Hidden: the photo at the same image position (same region in front).
    Front = 1,
    /// Hidden: the nearest seen Gaussian of its region.
    Nearest = 2,
    /// Nothing to copy from: grey.
    Fallback = 3,
    /// Outside the photo's frame (a half-body photo's legs) and far from any seen Gaussian of
    /// its region: the body model's shape with the [`NEUTRAL_FILL`].
    OutsidePhoto = 4,
}

/// How far (metres, canonical) a Gaussian outside the photo continues the colour of the seen
/// part of its own region before the [`NEUTRAL_FILL`] takes over.
pub const OWN_REACH_M: f32 = 0.24;

/// The colour of the parts a photo does not show at all (below or beside its frame) and that no
/// seen part of their own region reaches: a neutral mid grey, not a neighbour's colour guessed.
pub const NEUTRAL_FILL: [f32; 3] = [0.55, 0.55, 0.55];

/// Whether Gaussian group `g` (body part x 3 + side, see `vertex_groups`) lies on `part`.
fn is_part(g: u8, part: BodyPart) -> bool {
    g / 3 == part as u8
}

/// The photo pixel under image position `p` (`None` outside the photo's frame).
fn pixel_index(inp: &ColourInput, p: [f32; 3]) -> Option<usize> {
    let [x, y, _] = p;
    (x >= 0.0 && y >= 0.0 && (x as usize) < inp.width && (y as usize) < inp.height)
        .then(|| y as usize * inp.width + x as usize)
}

fn in_person(inp: &ColourInput, p: [f32; 3]) -> Option<usize> {
    pixel_index(inp, p).filter(|&i| inp.person[i])
}

/// True when (x, y) and the pixels `r` away in the four directions are person pixels: colour
/// samples there do not mix in the background.
fn deep_in_person(inp: &ColourInput, p: [f32; 3], r: f32) -> bool {
    [(0.0, 0.0), (r, 0.0), (-r, 0.0), (0.0, r), (0.0, -r)]
        .iter()
        .all(|(dx, dy)| in_person(inp, [p[0] + dx, p[1] + dy, 0.0]).is_some())
}

/// Margin (pixels) a seen Gaussian must keep from the mask border to sample the photo.
pub const BORDER_PX: f32 = 2.0;

/// The photo's light as the seen Gaussians show it: their luminance relative to the median of
/// their own region, fitted as a Lambertian light, `a + d max(0, n . l)` (an ambient term and
/// one distant light). A hidden Gaussian copies colours lit as the seen side of its region is
/// on average; it takes the shading its own normal would get, so the side a light does not
/// reach is darker, as far as the photo's own light says. A flat-lit photo fits `d ~ 0` and
/// changes nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadingFit {
    /// The ambient term.
    pub a: f32,
    /// The light's strength.
    pub d: f32,
    /// Unit direction toward the light (world).
    pub l: [f32; 3],
}

/// Fewest seen Gaussians for a [`ShadingFit`].
const MIN_SHADING_SAMPLES: usize = 64;

/// Light directions tried by [`ShadingFit::fit`] (a Fibonacci sphere).
const LIGHT_DIRECTIONS: usize = 256;

/// The range a hidden Gaussian's shading factor is kept in.
const SHADING_FACTOR_RANGE: [f32; 2] = [0.5, 1.25];

fn luminance(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

impl ShadingFit {
    /// Least squares over the seen Gaussians (`seen`, colours `cols`, groups `group`, normals
    /// `normals`) of their luminance over their group's median: for each of
    /// [`LIGHT_DIRECTIONS`] directions the best `a` and `d >= 0`, the direction with the least
    /// residual kept; `None` with too few samples.
    pub fn fit(
        cols: &[[f32; 3]],
        seen: &[bool],
        group: &[u8],
        normals: &[[f32; 3]],
    ) -> Option<ShadingFit> {
        let medians = group_medians(cols, seen, group);
        let samples: Vec<([f32; 3], f64)> = (0..cols.len())
            .filter(|&i| seen[i])
            .filter_map(|i| {
                let m = medians[group[i] as usize];
                (m > 0.02).then(|| (normals[i], (luminance(cols[i]) / m) as f64))
            })
            .collect();
        if samples.len() < MIN_SHADING_SAMPLES {
            return None;
        }
        let n = samples.len() as f64;
        let mean_r = samples.iter().map(|s| s.1).sum::<f64>() / n;
        let fits: Vec<(f64, ShadingFit)> = (0..LIGHT_DIRECTIONS)
            .into_par_iter()
            .map(|k| {
                // Fibonacci sphere.
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / LIGHT_DIRECTIONS as f64;
                let r = (1.0 - z * z).sqrt();
                let phi = k as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
                let l = [r * phi.cos(), r * phi.sin(), z];
                let (mut ss, mut s, mut sr, mut rr) = (0.0, 0.0, 0.0, 0.0);
                for (nrm, v) in &samples {
                    let x = (nrm[0] as f64 * l[0] + nrm[1] as f64 * l[1] + nrm[2] as f64 * l[2])
                        .max(0.0);
                    ss += x * x;
                    s += x;
                    sr += x * v;
                    rr += v * v;
                }
                let var = ss - s * s / n;
                let d = if var > 1e-9 {
                    ((sr - s * mean_r) / var).max(0.0)
                } else {
                    0.0
                };
                let a = mean_r - d * s / n;
                // Residual sum of squares of r - (a + d x).
                let res = rr - 2.0 * a * mean_r * n - 2.0 * d * sr
                    + n * a * a
                    + 2.0 * a * d * s
                    + d * d * ss;
                (
                    res,
                    ShadingFit {
                        a: a as f32,
                        d: d as f32,
                        l: l.map(|c| c as f32),
                    },
                )
            })
            .collect();
        fits.into_iter()
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .map(|(_, f)| f)
    }

    /// The fitted relative luminance at normal `n`.
    pub fn at(&self, n: [f32; 3]) -> f32 {
        self.a + self.d * (n[0] * self.l[0] + n[1] * self.l[1] + n[2] * self.l[2]).max(0.0)
    }
}

/// Per group (index = group id), the median luminance of its seen Gaussians (0 for none).
fn group_medians(cols: &[[f32; 3]], seen: &[bool], group: &[u8]) -> Vec<f32> {
    let mut per: Vec<Vec<f32>> = vec![Vec::new(); 256];
    for i in (0..cols.len()).filter(|&i| seen[i]) {
        per[group[i] as usize].push(luminance(cols[i]));
    }
    per.into_iter()
        .map(|v| if v.is_empty() { 0.0 } else { median(v) })
        .collect()
}

/// The upper median of a non-empty list.
fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

/// Shades the hidden copies (sources [`ColourSource::Front`] and [`ColourSource::Nearest`]) of
/// `cols` by `fit` at their own normals, relative to the mean fitted shading of the seen
/// Gaussians of their group.
fn shade_hidden(
    cols: &mut [[f32; 3]],
    sources: &[ColourSource],
    seen: &[bool],
    group: &[u8],
    normals: &[[f32; 3]],
    fit: &ShadingFit,
) {
    let mut sum = vec![(0.0f64, 0usize); 256];
    for i in (0..cols.len()).filter(|&i| seen[i]) {
        let e = &mut sum[group[i] as usize];
        e.0 += fit.at(normals[i]) as f64;
        e.1 += 1;
    }
    for i in 0..cols.len() {
        if !matches!(sources[i], ColourSource::Front | ColourSource::Nearest) {
            continue;
        }
        let (s, k) = sum[group[i] as usize];
        if k == 0 || !(s > 0.0) {
            continue;
        }
        let reference = (s / k as f64) as f32;
        let f = (fit.at(normals[i]) / reference)
            .clamp(SHADING_FACTOR_RANGE[0], SHADING_FACTOR_RANGE[1]);
        cols[i] = cols[i].map(|c| (c * f).clamp(0.0, 1.0));
    }
}

/// Colours and their sources.
pub fn colour_gaussians(inp: &ColourInput) -> (Vec<[f32; 3]>, Vec<ColourSource>) {
    let (mut cols, sources, seen) = colour_unshaded(inp);
    if let Some(normals) = inp.normals {
        if let Some(fit) = ShadingFit::fit(&cols, &seen, inp.group, normals) {
            shade_hidden(&mut cols, &sources, &seen, inp.group, normals, &fit);
        }
    }
    (cols, sources)
}

/// [`colour_gaussians`] before the hidden Gaussians' shading, with the seen flags.
fn colour_unshaded(inp: &ColourInput) -> (Vec<[f32; 3]>, Vec<ColourSource>, Vec<bool>) {
    let n = inp.uvz.len();
    let seen: Vec<bool> = (0..n)
        .map(|i| inp.visible[i] && deep_in_person(inp, inp.uvz[i], BORDER_PX))
        .collect();
    let sample = |i: usize| {
        let [x, y, _] = inp.uvz[i];
        bilinear3(inp.photo, inp.width, inp.height, x, y)
    };
    let grid = PointGrid::new(inp.canon, 0.04, |i| seen[i]);
    let coarse = inp
        .regional_back
        .then(|| PointGrid::new(inp.canon, REGIONAL_RADIUS_M / 3.0, |i| seen[i]));
    let (cols, sources): (Vec<[f32; 3]>, Vec<ColourSource>) = (0..n)
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            if seen[i] {
                return (sample(i), ColourSource::Seen);
            }
            if let Some(coarse) = &coarse {
                if let Some(c) = regional_colour(inp, coarse, &seen, i, &sample) {
                    return (c, ColourSource::Nearest);
                }
            }
            if let Some(px) =
                in_person(inp, inp.uvz[i]).filter(|_| deep_in_person(inp, inp.uvz[i], BORDER_PX))
            {
                let f = inp.face_id[px];
                let same = f != NO_FACE && inp.face_group[f as usize] == inp.group[i];
                if same || inp.offset_len[i] > 0.02 {
                    return (sample(i), ColourSource::Front);
                }
            }
            let g = inp.group[i];
            let own = grid.nearest(inp.canon, inp.canon[i], 6, |j| inp.group[j] == g);
            // The grid clamps queries beyond the seen points' box into its border cells, so a
            // leg below a half-body photo finds the thigh's last seen row: check the distance.
            let own_within = own.is_some_and(|(_, d2)| d2 <= OWN_REACH_M * OWN_REACH_M);
            // Hands outside the photo continue the arm's skin or sleeve: a grey hand would read
            // as a glove (and spoil the skin seeds the labelling's canonical views use).
            if !own_within && pixel_index(inp, inp.uvz[i]).is_none() && !is_part(g, BodyPart::Hands)
            {
                // A part the photo does not show: another region's colour would be a guess.
                return (NEUTRAL_FILL, ColourSource::OutsidePhoto);
            }
            let near = own.or_else(|| grid.nearest(inp.canon, inp.canon[i], 16, |_| true));
            match near {
                Some((j, _)) => (sample(j), ColourSource::Nearest),
                None => ([0.5; 3], ColourSource::Fallback),
            }
        })
        .unzip();
    (cols, sources, seen)
}

#[cfg(test)]
mod tests {
    use super::ShadingFit;

    /// Normals over the hemisphere facing +z (what a camera on +z sees), deterministic.
    fn front_normals(n: usize) -> Vec<[f32; 3]> {
        (0..n)
            .map(|k| {
                let z = 0.05 + 0.95 * (k as f32 + 0.5) / n as f32;
                let r = (1.0 - z * z).sqrt();
                let phi = k as f32 * 2.399_963;
                [r * phi.cos(), r * phi.sin(), z]
            })
            .collect()
    }

    #[test]
    fn the_light_of_a_lambertian_front_is_recovered_and_a_flat_one_changes_nothing() {
        let light = [0.38f32, 0.74, 0.55];
        let norm = light.iter().map(|c| c * c).sum::<f32>().sqrt();
        let light = light.map(|c| c / norm);
        let normals = front_normals(2000);
        // Two regions of different albedo under one light (ambient 0.38, diffuse 0.62).
        let group: Vec<u8> = (0..normals.len()).map(|i| (i % 2) as u8).collect();
        let cols: Vec<[f32; 3]> = normals
            .iter()
            .zip(&group)
            .map(|(n, g)| {
                let s =
                    0.38 + 0.62 * (n[0] * light[0] + n[1] * light[1] + n[2] * light[2]).max(0.0);
                let albedo = if *g == 0 { 0.8 } else { 0.4 };
                [albedo * s; 3]
            })
            .collect();
        let seen = vec![true; cols.len()];
        let fit = ShadingFit::fit(&cols, &seen, &group, &normals).unwrap();
        let cos = fit.l[0] * light[0] + fit.l[1] * light[1] + fit.l[2] * light[2];
        // The directions tried are 256 points of a sphere, about 13 degrees apart.
        assert!(cos > 0.97, "light {:?} vs {light:?}", fit.l);
        // The side facing away from the light gets the ambient share of the lit average.
        let back = fit.at([-light[0], -light[1], -light[2]]);
        let lit = fit.at(light);
        assert!((back / lit - 0.38).abs() < 0.05, "back {back} lit {lit}");

        let flat: Vec<[f32; 3]> = group
            .iter()
            .map(|g| if *g == 0 { [0.8; 3] } else { [0.4; 3] })
            .collect();
        let fit = ShadingFit::fit(&flat, &seen, &group, &normals).unwrap();
        assert!(fit.d.abs() < 1e-4, "flat light fitted {fit:?}");
        assert!(ShadingFit::fit(&flat[..10], &seen[..10], &group[..10], &normals[..10]).is_none());
    }
}
