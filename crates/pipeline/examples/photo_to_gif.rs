//! The pipeline as a library, whole: a photo to an avatar (`.fwr`), the avatar's garment
//! recoloured, and both kicking as GIFs.
//!
//! `cargo run --release -p pipeline --example photo_to_gif -- PHOTO OUT_DIR`; without
//! arguments (or an empty PHOTO) it makes a synthetic photo of a person in a skirt first (as
//! the demo does).

use pipeline::animate::{animate, AnimationKind, DriveOptions, FilmOptions};
use pipeline::photo::{reconstruct_photo, ReconstructOptions};
use pipeline::Models;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.get(1).map_or("target/photo_to_gif", String::as_str));
    std::fs::create_dir_all(&out)?;
    let photo = match args.first().filter(|p| !p.is_empty()) {
        Some(p) => PathBuf::from(p),
        None => {
            let p = out.join("photo.png");
            synthetic_photo(&p)?;
            p
        }
    };
    let models = Models::load()?;
    let opts = ReconstructOptions {
        gaussians: 12_000,
        ..Default::default()
    };
    let made = reconstruct_photo(&models, &photo, &opts, &|stage| eprintln!("{stage}"))?;
    let fwr = out.join("avatar.fwr");
    made.avatar().save(&fwr, models.body)?;
    println!(
        "{}: {} Gaussians, garment {}",
        fwr.display(),
        made.avatar().total(),
        made.analysis.garment_summary()
    );

    let drive = DriveOptions::new("kick");
    let film = FilmOptions {
        frames: Some(12),
        size: 256,
        ..Default::default()
    };
    let gif = out.join("kick.gif");
    animate(&models, made.avatar(), &drive, &film, &|_, _| {})?.write(&gif, AnimationKind::Gif)?;
    println!("{}", gif.display());

    let red = out.join("avatar_red.fwr");
    let how = avatar::recolor::Recolor::Target([0.54, 0.11, 0.24]);
    pipeline::edit::recolor_file(&models, &fwr, how, None, &red)?;
    let recoloured = avatar::Avatar::load(&red, models.body)?;
    let gif = out.join("kick_red.gif");
    animate(&models, &recoloured, &drive, &film, &|_, _| {})?.write(&gif, AnimationKind::Gif)?;
    println!("{}", gif.display());
    Ok(())
}

/// Frame 0 of a synthetic subject in a skirt, seen from the front, as a PNG.
fn synthetic_photo(path: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let opts = synth::MakeOptions {
        frames: 1,
        size: 384,
        ..Default::default()
    };
    let (_, frames) =
        synth::make_subject(11, Some(synth::GarmentKind::Skirt), Some("twirl"), &opts)?;
    let f = frames
        .iter()
        .find(|f| f.frame == 0 && f.view == 0)
        .ok_or("no front view")?;
    image::RgbImage::from_raw(384, 384, f.rgb.clone())
        .ok_or("bad frame size")?
        .save(path)?;
    Ok(())
}
