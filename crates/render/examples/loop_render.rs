//! Calls `render` (and optionally `backward`) in a loop, for profilers (perf, callgrind).
//! `cargo run --release -p render --example loop_render -- [N] [RES] [REPS] [fwd|bwd]`

use render::scene::{front_camera, procedural_humanoid, sample_surface_cloud};

fn main() -> render::Result<()> {
    let arg = |i: usize| std::env::args().nth(i);
    let n: usize = arg(1).and_then(|s| s.parse().ok()).unwrap_or(40_000);
    let res: u32 = arg(2).and_then(|s| s.parse().ok()).unwrap_or(512);
    let reps: usize = arg(3).and_then(|s| s.parse().ok()).unwrap_or(50);
    let bwd = arg(4).is_some_and(|s| s == "bwd");
    let (v, f) = procedural_humanoid();
    let cloud = sample_surface_cloud(&v, &f, n, 7)?;
    let cam = front_camera(res, res)?;
    let opts = render::RenderOptions::default();
    let out = render::render(&cloud, &cam, &opts)?;
    let npx = (res * res) as usize;
    let (wr, wa) = (vec![0.1f32; npx * 3], vec![0.1f32; npx]);
    let mut ms = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t = std::time::Instant::now();
        if bwd {
            std::hint::black_box(render::backward(&cloud, &cam, &out.state, &wr, &wa)?);
        } else {
            std::hint::black_box(render::render(&cloud, &cam, &opts)?);
        }
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    ms.sort_by(f64::total_cmp);
    // Bit hash of the image, alpha and gradients (for checking builds give the same output).
    let g = render::backward(&cloud, &cam, &out.state, &wr, &wa)?;
    let bits = out.rgb.data.iter().chain(&out.alpha.data);
    let bits = bits
        .chain(g.means.iter().flatten())
        .chain(&g.sh)
        .chain(&g.logit_opacities);
    let hash = bits.fold(0xcbf2_9ce4_8422_2325u64, |h, v| {
        (h ^ v.to_bits() as u64).wrapping_mul(0x100_0000_01b3)
    });
    println!(
        "{} n {n} res {res}: median {:.2} ms, min {:.2} ms, hash {hash:016x}",
        if bwd { "backward" } else { "forward" },
        ms[ms.len() / 2],
        ms[0]
    );
    Ok(())
}
