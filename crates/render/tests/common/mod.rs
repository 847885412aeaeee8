//! Shared helpers of the integration tests: fixture loading and comparisons.
#![allow(dead_code)]

use std::path::PathBuf;

use render::{Camera, GaussianCloud};

/// Path of a fixture file.
pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// One reference case of `tests/fixtures/splat/*.npz` (float64 arrays, flattened).
pub struct Case {
    pub name: String,
    pub arrays: std::collections::HashMap<String, (Vec<u64>, Vec<f64>)>,
}

impl Case {
    pub fn load(name: &str) -> Case {
        let path = fixture(&format!("splat/{name}.npz"));
        let mut npz = npyz::npz::NpzArchive::open(&path).unwrap();
        let names: Vec<String> = npz.array_names().map(|s| s.to_string()).collect();
        let mut arrays = std::collections::HashMap::new();
        for n in names {
            let f = npz.by_name(&n).unwrap().unwrap();
            let shape = f.shape().to_vec();
            let data: Vec<f64> = match f.dtype().descr().trim_matches('\'') {
                "<f8" => f.into_vec::<f64>().unwrap(),
                "<i4" => f
                    .into_vec::<i32>()
                    .unwrap()
                    .into_iter()
                    .map(|v| v as f64)
                    .collect(),
                "<i8" => f
                    .into_vec::<i64>()
                    .unwrap()
                    .into_iter()
                    .map(|v| v as f64)
                    .collect(),
                d => panic!("{n}: dtype {d}"),
            };
            arrays.insert(n, (shape, data));
        }
        Case {
            name: name.to_string(),
            arrays,
        }
    }

    pub fn get(&self, k: &str) -> &[f64] {
        &self.arrays[k].1
    }

    pub fn shape(&self, k: &str) -> &[u64] {
        &self.arrays[k].0
    }

    pub fn cloud(&self) -> GaussianCloud {
        let n = self.shape("means")[0] as usize;
        let k = self.shape("sh")[1] as usize;
        let degree = (k as f64).sqrt() as u32 - 1;
        let f = |k: &str| self.get(k).iter().map(|&v| v as f32).collect::<Vec<f32>>();
        let m = f("means");
        let q = f("quats");
        let s = f("log_scales");
        GaussianCloud {
            means: (0..n)
                .map(|i| [m[i * 3], m[i * 3 + 1], m[i * 3 + 2]])
                .collect(),
            quats: (0..n)
                .map(|i| [q[i * 4], q[i * 4 + 1], q[i * 4 + 2], q[i * 4 + 3]])
                .collect(),
            log_scales: (0..n)
                .map(|i| [s[i * 3], s[i * 3 + 1], s[i * 3 + 2]])
                .collect(),
            logit_opacities: f("logit_opacities"),
            sh: f("sh"),
            sh_degree: degree,
        }
    }

    pub fn camera(&self) -> Camera {
        let sh = self.shape("alpha");
        let k = self.get("K");
        let v = self.get("viewmat");
        let mut viewmat = [[0.0f32; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                viewmat[i][j] = v[i * 4 + j] as f32;
            }
        }
        Camera {
            width: sh[1] as u32,
            height: sh[0] as u32,
            fx: k[0] as f32,
            fy: k[4] as f32,
            cx: k[2] as f32,
            cy: k[5] as f32,
            viewmat,
        }
    }

    pub fn background(&self) -> [f32; 3] {
        let b = self.get("background");
        [b[0] as f32, b[1] as f32, b[2] as f32]
    }
}

/// Max |a - b|.
pub fn max_abs(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Cosine similarity; 1 when both are zero.
pub fn cosine(a: &[f64], b: &[f64]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb: f64 = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    if na == 0.0 && nb == 0.0 {
        1.0
    } else {
        dot / (na * nb)
    }
}

/// Flattens arrays of f32 arrays into f64.
pub fn flat<const K: usize>(v: &[[f32; K]]) -> Vec<f64> {
    v.iter().flatten().map(|&x| x as f64).collect()
}

/// f32 slice to f64.
pub fn to64(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| x as f64).collect()
}

/// A random small scene in front of a `w` x `h` camera at the origin looking down +z.
pub fn random_scene(n: usize, degree: u32, seed: u64, w: u32, h: u32) -> (GaussianCloud, Camera) {
    let mut rng = ::common::SplitMix64(seed);
    let mut cloud = GaussianCloud::new(degree);
    let k3 = cloud.sh_k() * 3;
    for _ in 0..n {
        let mean = [
            rng.range(-0.35, 0.35),
            rng.range(-0.3, 0.3),
            rng.range(2.5, 3.5),
        ];
        let quat = [
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ];
        let ls = [
            rng.range(-3.5, -2.5),
            rng.range(-3.5, -2.5),
            rng.range(-3.5, -2.5),
        ];
        let sh: Vec<f32> = (0..k3)
            .map(|j| {
                if j < 3 {
                    rng.range(-1.0, 1.0)
                } else {
                    rng.range(-0.3, 0.3)
                }
            })
            .collect();
        cloud
            .push(mean, quat, ls, rng.range(-1.0, 2.0), &sh)
            .unwrap();
    }
    let f = w as f32 * 1.6;
    let cam = Camera {
        width: w,
        height: h,
        fx: f,
        fy: f,
        cx: w as f32 * 0.5 - 0.3,
        cy: h as f32 * 0.5 + 0.2,
        viewmat: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ],
    };
    (cloud, cam)
}

/// Fixed pseudo-random loss weights for rgb `[npx*3]` and alpha `[npx]`.
pub fn loss_weights(npx: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut rng = ::common::SplitMix64(seed);
    let wr = (0..npx * 3).map(|_| rng.range(-1.0, 1.0)).collect();
    let wa = (0..npx).map(|_| rng.range(-1.0, 1.0)).collect();
    (wr, wa)
}

/// Four separated stacks of three overlapping Gaussians on a 48x48 camera, and loss weights that
/// are non-zero only within ~1.5 sigma of each stack centre, far from the alpha = 1/255 border
/// where the blend is discontinuous: the loss is smooth in every parameter there.
pub fn smooth_scene(degree: u32, seed: u64) -> (GaussianCloud, Camera, Vec<f32>, Vec<f32>) {
    let mut rng = ::common::SplitMix64(seed);
    let mut cloud = GaussianCloud::new(degree);
    let k3 = cloud.sh_k() * 3;
    let f = 77.0f32;
    let cam = Camera {
        width: 48,
        height: 48,
        fx: f,
        fy: f,
        cx: 23.7,
        cy: 24.2,
        viewmat: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ],
    };
    let centres = [
        [-12.0f32, -11.0],
        [11.0, -12.0],
        [-11.0, 12.0],
        [12.0, 11.0],
    ];
    let mut px_centres = Vec::new();
    for c in centres {
        let z0 = rng.range(2.6, 3.2);
        let mx = c[0] / f * z0;
        let my = c[1] / f * z0;
        px_centres.push([c[0] + 23.7, c[1] + 24.2]);
        for layer in 0..3 {
            let z = z0 + 0.15 * layer as f32;
            // Offsets of a few hundredths of a sigma-sized shift keep the stack concentric.
            let mean = [
                mx * z / z0 + rng.range(-0.01, 0.01),
                my * z / z0 + rng.range(-0.01, 0.01),
                z,
            ];
            let quat = [
                rng.range(0.5, 1.0),
                rng.range(-0.4, 0.4),
                rng.range(-0.4, 0.4),
                rng.range(-0.4, 0.4),
            ];
            let ls = [
                rng.range(-2.2, -1.9),
                rng.range(-2.2, -1.9),
                rng.range(-2.2, -1.9),
            ];
            let sh: Vec<f32> = (0..k3)
                .map(|j| {
                    if j < 3 {
                        rng.range(-1.0, 1.0)
                    } else {
                        rng.range(-0.3, 0.3)
                    }
                })
                .collect();
            cloud
                .push(mean, quat, ls, rng.range(-1.0, 1.0), &sh)
                .unwrap();
        }
    }
    let (mut wr, mut wa) = loss_weights(48 * 48, seed + 1);
    for y in 0..48 {
        for x in 0..48 {
            let p = [x as f32 + 0.5, y as f32 + 0.5];
            let near = px_centres
                .iter()
                .any(|c| (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) <= 9.0);
            if !near {
                let i = y * 48 + x;
                wa[i] = 0.0;
                wr[i * 3..i * 3 + 3].fill(0.0);
            }
        }
    }
    (cloud, cam, wr, wa)
}
