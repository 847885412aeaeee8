//! `forwardrobe render`: renders a 3DGS PLY from a camera JSON to a PNG.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};

/// Arguments of `render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// Gaussian cloud in the INRIA 3DGS PLY layout.
    pub ply: PathBuf,
    /// Camera JSON (DESIGN.md format).
    #[arg(long)]
    pub camera: PathBuf,
    /// Background colour as r,g,b in [0, 1].
    #[arg(long, default_value = "0,0,0")]
    pub background: String,
    /// Output PNG.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// Parses "r,g,b" into three finite floats.
pub fn parse_rgb(s: &str) -> Result<[f32; 3]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("--background: expected r,g,b (three numbers), got '{s}'");
    }
    let mut c = [0.0f32; 3];
    for (dst, p) in c.iter_mut().zip(&parts) {
        let v: f32 = p
            .parse()
            .with_context(|| format!("--background: '{p}' is not a number"))?;
        if !v.is_finite() {
            bail!("--background: '{p}' is not finite");
        }
        *dst = v;
    }
    Ok(c)
}

/// Runs `render`.
pub fn run(a: RenderArgs) -> Result<()> {
    let background = parse_rgb(&a.background)?;
    let cloud = render::read_ply(&a.ply)?;
    let cam = render::Camera::load(&a.camera)?;
    let opts = render::RenderOptions {
        background,
        ..Default::default()
    };
    let out = render::render(&cloud, &cam, &opts)?;
    pipeline::images::save_png(&a.output, &out.rgb)?;
    println!(
        "rendered {} Gaussians at {}x{} to {}",
        cloud.len(),
        cam.width,
        cam.height,
        a.output.display()
    );
    Ok(())
}
