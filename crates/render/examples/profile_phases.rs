//! Times the phases of a forward + backward render of the avatar-shaped bench scene.
//! `cargo run --release -p render --example profile_phases`

use std::time::Instant;

use render::project::ProjCam;
use render::scene::{front_camera, procedural_humanoid, sample_surface_cloud};
use render::tiles::TileBins;

/// Minimum of `reps` timings (least disturbed by other load), ms.
fn med(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[0]
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(40_000);
    let res: u32 = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(512);
    let (v, f) = procedural_humanoid();
    let cloud = sample_surface_cloud(&v, &f, n, 7).unwrap();
    let cam = front_camera(res, res).unwrap();
    let pc = ProjCam::new(&cam);
    let reps = 15;
    let prep = render::splat::prepare(&cloud, &pc, None);
    let t_prep = med(reps, || {
        std::hint::black_box(render::splat::prepare(&cloud, &pc, None));
    });
    let bins = TileBins::build(&prep.splats, res as usize, res as usize);
    let t_bin = med(reps, || {
        std::hint::black_box(TileBins::build(&prep.splats, res as usize, res as usize));
    });
    let px = render::forward::blend(&prep.splats, &bins, res as usize, res as usize, false, true);
    let t_blend = med(reps, || {
        std::hint::black_box(render::forward::blend(
            &prep.splats,
            &bins,
            res as usize,
            res as usize,
            false,
            false,
        ));
    });
    let opts = render::RenderOptions::default();
    let t_total = med(reps, || {
        std::hint::black_box(render::render(&cloud, &cam, &opts).unwrap());
    });
    let npx = (res * res) as usize;
    let wr = vec![0.1f32; npx * 3];
    let wa = vec![0.1f32; npx];
    let t_bblend = med(reps, || {
        std::hint::black_box(render::backward::blend_backward(
            &render::backward::BlendGrads {
                splats: &prep.splats,
                bins: &bins,
                t_final: &px.t,
                last: &px.last,
                width: res as usize,
                height: res as usize,
                background: [0.0; 3],
                dl_drgb: &wr,
                dl_dalpha: &wa,
            },
        ));
    });
    let out = render::render(&cloud, &cam, &opts).unwrap();
    let t_btotal = med(reps, || {
        std::hint::black_box(render::backward(&cloud, &cam, &out.state, &wr, &wa).unwrap());
    });
    let area: i64 = prep
        .splats
        .iter()
        .filter(|s| s.bbox[2] >= s.bbox[0])
        .map(|s| ((s.bbox[2] - s.bbox[0] + 1) * (s.bbox[3] - s.bbox[1] + 1)) as i64)
        .sum();
    let mut span_px = 0u64;
    let mut span_rows = 0u64;
    for t in 0..bins.n_tiles() {
        let (ox, oy) = ((t % bins.tiles_x) * 16, (t / bins.tiles_x) * 16);
        for &g in &bins.gids[bins.offsets[t] as usize..bins.offsets[t + 1] as usize] {
            let sp = &prep.splats[g as usize];
            if let Some(sps) = render::forward::Spans::new(sp, ox, oy) {
                for ly in sps.y0..=sps.y1 {
                    let dy = sp.xy[1] - ((oy + ly) as f32 + 0.5);
                    if let Some((a, b)) = sps.row(sp, dy) {
                        span_px += (b - a + 1) as u64;
                        span_rows += 1;
                    }
                }
            }
        }
    }
    let blended: u64 = px.n.iter().map(|&v| v as u64).sum();
    println!(
        "n {n} res {res}: prepare {t_prep:.2} ms, bin {t_bin:.2} ms, blend {t_blend:.2} ms, forward total {t_total:.2} ms; \
         backward blend {t_bblend:.2} ms, backward total {t_btotal:.2} ms; isects {}, bbox px {area}, span px {span_px}, span rows {span_rows}, blended {blended}",
        bins.gids.len()
    );
}
