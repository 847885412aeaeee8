//! Garment recolouring that keeps texture and shading: each garment Gaussian's DC colour goes
//! to CIE Lab (D65, sRGB), the garment's robust base colour (per-channel median of L, a, b) is
//! found, and every Gaussian is moved by the difference between the target and that base. Each
//! Gaussian keeps its own lightness and chroma offset from the base, so stripes, prints and the
//! baked-in shading stay; only the base moves. Lightness offsets are compressed where the target
//! is near black or white so they do not clip. Higher SH bands (view-dependent colour) are
//! scaled per channel by the ratio of new to old DC colour, so their relative strength stays.

use common::colour::{lab_to_srgb, srgb_to_lab};
use vision::describe::GarmentDescription;

use crate::asset::Avatar;
use crate::error::{AvatarError, Result};
use crate::gaussians::AvatarGaussians;

/// What to change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Recolor {
    /// Move the garment's base colour to this sRGB colour (components in [0, 1]).
    Target([f32; 3]),
    /// Rotate every Gaussian's hue by this many degrees around the Lab a-b plane.
    HueShift(f32),
}

/// What a recolouring did.
#[derive(Clone, Debug, PartialEq)]
pub struct RecolorReport {
    /// The garment's base colour before (sRGB).
    pub base_before: [f32; 3],
    /// The base colour after (sRGB).
    pub base_after: [f32; 3],
    /// Gaussians changed.
    pub count: usize,
}

/// Parses `#rrggbb` (or `rrggbb`, or `#rgb`) into sRGB in [0, 1].
pub fn parse_hex_colour(s: &str) -> Result<[f32; 3]> {
    let h = s.trim().trim_start_matches('#');
    let bad = || {
        AvatarError::Invalid(format!(
            "colour {s:?}: expected #rrggbb (six hex digits) or #rgb"
        ))
    };
    if !h.chars().all(|c| c.is_ascii_hexdigit()) {
        return Err(bad());
    }
    let v: Vec<u8> = match h.len() {
        6 => (0..3)
            .map(|i| u8::from_str_radix(&h[2 * i..2 * i + 2], 16).map_err(|_| bad()))
            .collect::<Result<_>>()?,
        3 => h
            .chars()
            .map(|c| {
                let d = c.to_digit(16).ok_or_else(bad)? as u8;
                Ok(d * 17)
            })
            .collect::<Result<_>>()?,
        _ => return Err(bad()),
    };
    Ok([v[0], v[1], v[2]].map(|x| x as f32 / 255.0))
}

fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let m = v.len() / 2;
    v.select_nth_unstable_by(m, |a, b| a.total_cmp(b));
    v[m]
}

/// The robust base colour of `g` in Lab: the per-channel median over its Gaussians.
pub fn base_lab(g: &AvatarGaussians) -> [f32; 3] {
    let labs: Vec<[f32; 3]> = (0..g.len())
        .map(|i| srgb_to_lab(g.base_colour(i)))
        .collect();
    [0, 1, 2].map(|c| median(labs.iter().map(|l| l[c]).collect()))
}

/// The new Lab colour of one Gaussian with colour `lab`, given the base and target.
fn move_lab(lab: [f32; 3], base: [f32; 3], target: [f32; 3]) -> [f32; 3] {
    // Lightness: keep the offset from the base, compressed where it would leave [0, 100].
    let dl = lab[0] - base[0];
    let room = if dl >= 0.0 {
        (100.0 - target[0]) / (100.0 - base[0]).max(1.0)
    } else {
        target[0] / base[0].max(1.0)
    };
    let l = (target[0] + dl * room.clamp(0.0, 1.0)).clamp(0.0, 100.0);
    // Chroma: keep the a-b offset from the base (pattern colours stay distinct).
    [
        l,
        target[1] + lab[1] - base[1],
        target[2] + lab[2] - base[2],
    ]
}

fn hue_rotate(lab: [f32; 3], deg: f32) -> [f32; 3] {
    let (s, c) = deg.to_radians().sin_cos();
    [lab[0], c * lab[1] - s * lab[2], s * lab[1] + c * lab[2]]
}

/// Recolours the Gaussians `g` in place (see the module notes).
pub fn recolor_gaussians(g: &mut AvatarGaussians, how: Recolor) -> Result<RecolorReport> {
    if g.is_empty() {
        return Err(AvatarError::Invalid(
            "recolour: the garment layer has no Gaussians".into(),
        ));
    }
    let base = base_lab(g);
    let all: Vec<usize> = (0..g.len()).collect();
    recolor_selected(g, &all, base, how)?;
    let target_rgb = match how {
        Recolor::Target(c) => c,
        Recolor::HueShift(d) => lab_to_srgb(hue_rotate(base, d)),
    };
    Ok(RecolorReport {
        base_before: lab_to_srgb(base),
        base_after: target_rgb,
        count: g.len(),
    })
}

/// Moves the Gaussians `idx` of `g` as [`recolor_gaussians`] moves a garment whose base colour
/// is `base` (Lab): each keeps its lightness and chroma offset from that base. For Gaussians
/// of another layer that carry the garment's look (its residue in the body layer).
pub fn recolor_selected(
    g: &mut AvatarGaussians,
    idx: &[usize],
    base: [f32; 3],
    how: Recolor,
) -> Result<()> {
    let target_lab = match how {
        Recolor::Target(c) => {
            if c.iter().any(|v| !v.is_finite() || !(0.0..=1.0).contains(v)) {
                return Err(AvatarError::Invalid(format!(
                    "recolour: target colour {c:?} outside [0, 1]"
                )));
            }
            srgb_to_lab(c)
        }
        Recolor::HueShift(d) => {
            if !d.is_finite() {
                return Err(AvatarError::Invalid(
                    "recolour: hue shift is not finite".into(),
                ));
            }
            hue_rotate(base, d)
        }
    };
    let k = g.sh_k();
    let k3 = k * 3;
    let n = g.len();
    for &i in idx.iter().filter(|&&i| i < n) {
        let old = g.base_colour(i);
        let lab = srgb_to_lab(old);
        let new_lab = match how {
            Recolor::Target(_) => move_lab(lab, base, target_lab),
            Recolor::HueShift(d) => hue_rotate(lab, d),
        };
        let new = lab_to_srgb(new_lab);
        g.set_base_colour(i, new);
        for c in 0..3 {
            let ratio = ((new[c] + 0.02) / (old[c] + 0.02)).clamp(0.0, 4.0);
            for j in 1..k {
                g.sh[i * k3 + j * 3 + c] *= ratio;
            }
        }
    }
    Ok(())
}

/// Recolours garment layer `layer` (None: all garment layers) of `avatar` and updates each
/// description's colour. Errors when the avatar has no garment or no layer of that name.
pub fn recolor_avatar(
    avatar: &mut Avatar,
    layer: Option<&str>,
    how: Recolor,
) -> Result<Vec<RecolorReport>> {
    if avatar.garments.is_empty() {
        return Err(AvatarError::Invalid(
            "recolour: the avatar has no garment layer (nothing to recolour)".into(),
        ));
    }
    let names: Vec<String> = avatar.garments.iter().map(|g| g.name.clone()).collect();
    let mut out = Vec::new();
    for g in avatar.garments.iter_mut() {
        if layer.is_some_and(|l| l != g.name) {
            continue;
        }
        let r = recolor_gaussians(&mut g.gaussians, how)?;
        set_description_colour(&mut g.description, r.base_after);
        out.push(r);
    }
    if out.is_empty() {
        return Err(AvatarError::Invalid(format!(
            "recolour: no garment layer named {:?} (the avatar has {names:?})",
            layer.unwrap_or_default()
        )));
    }
    Ok(out)
}

/// As [`recolor_avatar`], and the body-layer Gaussians that carry a recoloured garment's look
/// (its residue, [`crate::tryon::garment_residue`]: a waistband's edge, the body under a loose
/// garment that the photo coloured with it) move with it, keeping their shading; `body` is the
/// avatar's canonical body. The reports count them with their garment.
pub fn recolor_avatar_with_residue(
    body: &crate::canonical::CanonicalBody,
    avatar: &mut Avatar,
    layer: Option<&str>,
    how: Recolor,
) -> Result<Vec<RecolorReport>> {
    let chosen: Vec<usize> = (0..avatar.garments.len())
        .filter(|&k| layer.is_none_or(|l| l == avatar.garments[k].name))
        .collect();
    // Residue and base colours from the garments as they were before the recolouring.
    let before: Vec<(Vec<usize>, [f32; 3])> = chosen
        .iter()
        .map(|&k| {
            (
                crate::tryon::garment_residue(body, avatar, k),
                base_lab(&avatar.garments[k].gaussians),
            )
        })
        .collect();
    let mut reports = recolor_avatar(avatar, layer, how)?;
    let mut done = vec![false; avatar.body.len()];
    for ((idx, base), rep) in before.into_iter().zip(reports.iter_mut()) {
        let fresh: Vec<usize> = idx.into_iter().filter(|&i| !done[i]).collect();
        fresh.iter().for_each(|&i| done[i] = true);
        recolor_selected(&mut avatar.body, &fresh, base, how)?;
        rep.count += fresh.len();
    }
    Ok(reports)
}

/// Sets the description's representative colour (and a hex colour name).
pub fn set_description_colour(d: &mut GarmentDescription, rgb: [f32; 3]) {
    let u = rgb.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
    d.colour_rgb = u;
    d.colour = format!("#{:02x}{:02x}{:02x}", u[0], u[1], u[2]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex() {
        let c = parse_hex_colour("#8a1c3d").unwrap();
        assert_eq!(c.map(|v| (v * 255.0).round() as u8), [0x8a, 0x1c, 0x3d]);
        assert_eq!(parse_hex_colour("fff").unwrap(), [1.0; 3]);
        assert!(parse_hex_colour("#12345").is_err());
        assert!(parse_hex_colour("#gg0000").is_err());
    }
}
