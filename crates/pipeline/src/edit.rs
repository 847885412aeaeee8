//! Garment edits on avatar files: recolouring a garment layer ([`avatar::recolor`]) and trying
//! a garment from another avatar or a garment file on ([`avatar::tryon`]).

use crate::{Models, PipelineError, Result};
use avatar::asset::GarmentAsset;
use avatar::recolor::{recolor_avatar_with_residue, Recolor, RecolorReport};
use avatar::tryon::{try_on, TryOnOptions, TryOnReport};
use avatar::{Avatar, ShapeJson};
use std::path::Path;

/// Recolours the garment layer `layer` (every garment layer when `None`) of the avatar at
/// `input` and writes the result to `output`.
pub fn recolor_file(
    models: &Models,
    input: &Path,
    how: Recolor,
    layer: Option<&str>,
    output: &Path,
) -> Result<Vec<RecolorReport>> {
    let mut av = Avatar::load(input, models.body)?;
    let body = avatar::CanonicalBody::new(models.body, &av.shape.to_params())?;
    let reports = recolor_avatar_with_residue(&body, &mut av, layer, how)
        .map_err(|e| PipelineError::from(e).in_file(input))?;
    av.save(output, models.body)
        .map_err(|e| PipelineError::from(e).in_file(output))?;
    Ok(reports)
}

/// A garment from an avatar (`.fwr`: its first garment layer, or `layer`) or a garment file
/// (`.fwg`), and the body shape it was made on.
pub fn load_garment(
    models: &Models,
    path: &Path,
    layer: Option<&str>,
) -> Result<(GarmentAsset, ShapeJson)> {
    let (g, shape) = find_garment(models, path, layer)?;
    if g.gaussians.is_empty() {
        return Err(PipelineError::Invalid(format!(
            "{}: garment layer {:?} has no Gaussians, so there is nothing to wear",
            path.display(),
            g.name
        )));
    }
    Ok((g, shape))
}

/// The garment layer `layer` of the garment or avatar file at `path`, empty or not.
fn find_garment(
    models: &Models,
    path: &Path,
    layer: Option<&str>,
) -> Result<(GarmentAsset, ShapeJson)> {
    if !path.is_file() {
        return Err(PipelineError::Invalid(format!(
            "{}: no such file",
            path.display()
        )));
    }
    // A garment file first; when the header says it is an avatar, take its layer.
    match GarmentAsset::load(path, models.body) {
        Ok(g) => match layer {
            Some(l) if l != g.0.name => Err(PipelineError::Invalid(format!(
                "{}: the garment file holds layer {:?}, not {l:?}",
                path.display(),
                g.0.name
            ))),
            _ => Ok(g),
        },
        Err(e) if e.to_string().contains("forwardrobe.avatar") => {
            let av = Avatar::load(path, models.body)?;
            let names: Vec<&str> = av.garments.iter().map(|g| g.name.as_str()).collect();
            let by_slot = |want: avatar::tryon::slot::Slot| {
                av.garments
                    .iter()
                    .find(|g| avatar::tryon::slot::slot_of(&g.description.category) == want)
            };
            let g = match layer {
                Some("lower") => by_slot(avatar::tryon::slot::Slot::Lower).ok_or_else(|| {
                    PipelineError::Invalid(format!(
                        "{}: no lower garment layer (it has {names:?})",
                        path.display()
                    ))
                })?,
                Some("upper") => by_slot(avatar::tryon::slot::Slot::Upper).ok_or_else(|| {
                    PipelineError::Invalid(format!(
                        "{}: no upper garment layer (it has {names:?})",
                        path.display()
                    ))
                })?,
                Some(l) => av.garments.iter().find(|g| g.name == l).ok_or_else(|| {
                    PipelineError::Invalid(format!(
                        "{}: no garment layer {l:?} (it has {names:?})",
                        path.display()
                    ))
                })?,
                None => av.garments.first().ok_or_else(|| {
                    PipelineError::Invalid(format!(
                        "{}: the avatar has no garment layer",
                        path.display()
                    ))
                })?,
            };
            Ok((g.clone(), av.shape.clone()))
        }
        Err(e) => Err(e.into()),
    }
}

/// Dresses the avatar at `target` in the garment at `garment` (see [`load_garment`]; `layer`
/// `all` takes every garment layer of a source avatar, one after the other) and writes the
/// result to `output`; returns the report and the garment of each try-on.
pub fn tryon_files(
    models: &Models,
    target: &Path,
    garment: &Path,
    layer: Option<&str>,
    opts: &TryOnOptions,
    output: &Path,
) -> Result<Vec<(TryOnReport, GarmentAsset)>> {
    let mut t = Avatar::load(target, models.body)?;
    let layers: Vec<Option<String>> = match layer {
        Some("all") => {
            let av = Avatar::load(garment, models.body).map_err(|e| {
                PipelineError::Invalid(format!(
                    "{}: --layer all needs a source avatar ({e})",
                    garment.display()
                ))
            })?;
            av.garments.iter().map(|g| Some(g.name.clone())).collect()
        }
        l => vec![l.map(str::to_string)],
    };
    let mut done = Vec::new();
    for l in &layers {
        let (g, shape) = load_garment(models, garment, l.as_deref())?;
        let (out, rep) = try_on(models.body, &t, &g, &shape, opts)?;
        t = out;
        done.push((rep, g));
    }
    if done.is_empty() {
        return Err(PipelineError::Invalid(format!(
            "{}: the avatar has no garment layer",
            garment.display()
        )));
    }
    t.save(output, models.body)
        .map_err(|e| PipelineError::from(e).in_file(output))?;
    Ok(done)
}
