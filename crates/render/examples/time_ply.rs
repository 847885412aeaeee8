//! Times forward and backward renders of a PLY from a camera JSON (median and min of N).
//! `cargo run --release -p render --example time_ply -- scene.ply camera.json [reps]`

use std::time::Instant;

fn stats(reps: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[0])
}

fn main() -> render::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: time_ply SCENE.ply CAMERA.json [reps]");
        std::process::exit(2);
    }
    let cloud = render::read_ply(std::path::Path::new(&args[1]))?;
    let cam = render::Camera::load(std::path::Path::new(&args[2]))?;
    let reps: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(31);
    let opts = render::RenderOptions::default();
    let out = render::render(&cloud, &cam, &opts)?;
    let npx = (cam.width * cam.height) as usize;
    let wr: Vec<f32> = (0..npx * 3)
        .map(|i| ((i * 7919) % 101) as f32 / 101.0 - 0.5)
        .collect();
    let wa: Vec<f32> = (0..npx)
        .map(|i| ((i * 104729) % 97) as f32 / 97.0 - 0.5)
        .collect();
    let (fm, fmin) = stats(reps, || {
        let _ = std::hint::black_box(render::render(&cloud, &cam, &opts));
    });
    let (bm, bmin) = stats(reps, || {
        let _ = std::hint::black_box(render::backward(&cloud, &cam, &out.state, &wr, &wa));
    });
    println!(
        "{} gaussians {}x{}: forward median {fm:.2} ms (min {fmin:.2}), backward median {bm:.2} ms (min {bmin:.2}), threads {}, intersections {}",
        cloud.len(),
        cam.width,
        cam.height,
        rayon::current_num_threads(),
        out.state.n_intersections()
    );
    Ok(())
}
