//! Colours from the photo: visible Gaussians sample it (bilinear); hidden ones take the photo
//! at their image position when the surface in front there is the same body region (the back
//! of a leg looks like its front), else the colour of the nearest seen Gaussian of that region.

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
        std::array::from_fn(|c| {
            let mut v: Vec<f32> = cols.iter().map(|col| col[c]).collect();
            v.sort_by(f32::total_cmp);
            v[v.len() / 2]
        }),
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

/// Colours and their sources.
pub fn colour_gaussians(inp: &ColourInput) -> (Vec<[f32; 3]>, Vec<ColourSource>) {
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
    (0..n)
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
        .unzip()
}
