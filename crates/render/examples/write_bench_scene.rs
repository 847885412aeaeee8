//! Writes the bench scene as PLY plus its camera JSON (for `forwardrobe render`).
//! `cargo run --release -p render --example write_bench_scene -- OUT_DIR`

use std::path::PathBuf;

use render::scene::{front_camera, procedural_humanoid, sample_surface_cloud};

fn main() -> render::Result<()> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    let (v, f) = procedural_humanoid();
    let cloud = sample_surface_cloud(&v, &f, 40_000, 7)?;
    render::write_ply(&dir.join("bench.ply"), &cloud)?;
    front_camera(512, 512)?.save(&dir.join("bench_cam.json"))?;
    Ok(())
}
