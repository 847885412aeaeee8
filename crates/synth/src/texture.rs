//! Procedural garment textures evaluated at canonical garment positions
//! (solid 3D patterns in metres, so every garment template gets them alike).

use serde::{Deserialize, Serialize};

/// The texture patterns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TextureKind {
    /// One colour.
    Solid,
    /// Horizontal stripes.
    Stripes,
    /// A 3D checkerboard.
    Checks,
    /// Dots on a 3D lattice.
    Dots,
    /// Smooth value noise mixing the two colours.
    Noise,
}

impl TextureKind {
    /// Every kind.
    pub const ALL: [TextureKind; 5] = [
        TextureKind::Solid,
        TextureKind::Stripes,
        TextureKind::Checks,
        TextureKind::Dots,
        TextureKind::Noise,
    ];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            TextureKind::Solid => "solid",
            TextureKind::Stripes => "stripes",
            TextureKind::Checks => "checks",
            TextureKind::Dots => "dots",
            TextureKind::Noise => "noise",
        }
    }
}

/// A texture: pattern, two colours (linear RGB in [0, 1]), feature size and a noise seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Texture {
    /// Pattern.
    pub kind: TextureKind,
    /// Main colour.
    pub primary: [f32; 3],
    /// Pattern colour.
    pub secondary: [f32; 3],
    /// Feature size (stripe period, check size, dot spacing, noise cell), metres.
    pub scale: f32,
    /// Seed of the noise pattern.
    pub seed: u32,
}

fn hash3(x: i32, y: i32, z: i32, seed: u32) -> f32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ (z as u32).wrapping_mul(0xcb1a_b31f)
        ^ seed.wrapping_mul(0x9e37_79b9);
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h & 0xffff) as f32 / 65535.0
}

fn value_noise(p: [f32; 3], seed: u32) -> f32 {
    let f = p.map(|x| x.floor());
    let t = [p[0] - f[0], p[1] - f[1], p[2] - f[2]].map(|t| t * t * (3.0 - 2.0 * t));
    let i = f.map(|x| x as i32);
    let mut acc = 0.0;
    for c in 0..8 {
        let (dx, dy, dz) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
        let w = (if dx == 1 { t[0] } else { 1.0 - t[0] })
            * (if dy == 1 { t[1] } else { 1.0 - t[1] })
            * (if dz == 1 { t[2] } else { 1.0 - t[2] });
        acc += w * hash3(i[0] + dx, i[1] + dy, i[2] + dz, seed);
    }
    acc
}

impl Texture {
    /// Albedo at canonical position `p`.
    pub fn albedo(&self, p: [f32; 3]) -> [f32; 3] {
        let s = self.scale.max(1e-3);
        let mix = match self.kind {
            TextureKind::Solid => 0.0,
            TextureKind::Stripes => {
                if (p[1] / s).rem_euclid(1.0) < 0.45 {
                    1.0
                } else {
                    0.0
                }
            }
            TextureKind::Checks => {
                let k = (p[0] / s).floor() as i64
                    + (p[1] / s).floor() as i64
                    + (p[2] / s).floor() as i64;
                (k.rem_euclid(2)) as f32
            }
            TextureKind::Dots => {
                let q = p.map(|x| (x / s).rem_euclid(1.0) - 0.5);
                if q[0] * q[0] + q[1] * q[1] + q[2] * q[2] < 0.3 * 0.3 {
                    1.0
                } else {
                    0.0
                }
            }
            TextureKind::Noise => {
                let q = p.map(|x| x / s);
                let n = 0.65 * value_noise(q, self.seed)
                    + 0.35 * value_noise(q.map(|x| 2.3 * x), self.seed ^ 0x55);
                ((n - 0.5) * 3.0 + 0.5).clamp(0.0, 1.0)
            }
        };
        [0, 1, 2].map(|c| self.primary[c] + (self.secondary[c] - self.primary[c]) * mix)
    }
}

/// Named garment colours (sRGB-ish display values in [0, 1]).
pub const PALETTE: [(&str, [f32; 3]); 14] = [
    ("red", [0.78, 0.12, 0.14]),
    ("blue", [0.16, 0.32, 0.78]),
    ("navy", [0.10, 0.14, 0.36]),
    ("green", [0.18, 0.55, 0.26]),
    ("yellow", [0.93, 0.80, 0.20]),
    ("black", [0.08, 0.08, 0.09]),
    ("white", [0.93, 0.93, 0.91]),
    ("grey", [0.50, 0.50, 0.52]),
    ("pink", [0.93, 0.55, 0.68]),
    ("purple", [0.45, 0.22, 0.60]),
    ("orange", [0.93, 0.50, 0.15]),
    ("brown", [0.45, 0.28, 0.16]),
    ("beige", [0.84, 0.76, 0.60]),
    ("teal", [0.10, 0.52, 0.52]),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_use_both_colours() {
        for kind in TextureKind::ALL {
            let t = Texture {
                kind,
                primary: [1.0, 0.0, 0.0],
                secondary: [0.0, 0.0, 1.0],
                scale: 0.05,
                seed: 3,
            };
            let mut red = 0;
            let n = 4000;
            for i in 0..n {
                let p = [(i % 20) as f32 * 0.013, (i / 20) as f32 * 0.011, 0.125];
                if t.albedo(p)[0] > 0.5 {
                    red += 1;
                }
            }
            if kind == TextureKind::Solid {
                assert_eq!(red, n);
            } else {
                // Each pattern covers between 10 % and 90 % with its secondary colour.
                assert!(red > n / 10 && red < n * 9 / 10, "{kind:?}: {red}");
            }
        }
    }
}
