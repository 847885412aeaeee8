//! Bridging copies for the seam closing: where Eq. 6's map stretches a garment Gaussian across
//! the gap between the legs by more than [`MAX_CHILD_STRETCH`], the one Gaussian is replaced by
//! a row of copies along x, each stretched at most that much, that together cover the stretched
//! footprint. Each copy lands at its own place between the legs, so the re-query gives it its
//! own skinning weights and a swinging leg no longer lays one long needle across the hem
//! (BENCHMARKS.md, "The closing's x-stretch and the streaks beside the hem").

/// Largest x-stretch any Gaussian gets from the closing (issue 21: at most 2x).
pub const MAX_CHILD_STRETCH: f32 = 2.0;
/// Longest x-sigma the stretch may give a copy (m); a Gaussian already wider keeps its width.
/// 4 cm is the length above which BENCHMARKS counts a moved Gaussian as a streak.
pub const MAX_CHILD_SIGMA_X: f32 = 0.04;
/// Most copies one Gaussian is split into.
pub const MAX_CHILDREN: usize = 8;

/// How one stretched Gaussian is covered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bridge {
    /// Number of copies (1: the Gaussian itself, stretched by `stretch`).
    pub count: usize,
    /// x-stretch of each copy.
    pub stretch: f32,
    /// Distance between neighbouring copies' centres along x (m).
    pub spacing: f32,
}

impl Bridge {
    /// x offset of copy `j` from the stretched Gaussian's centre (m); the row is centred.
    pub fn offset(&self, j: usize) -> f32 {
        (j as f32 - 0.5 * (self.count as f32 - 1.0)) * self.spacing
    }
}

/// The copies that cover a Gaussian of x-sigma `sigma_x` (m) which the seam map stretches by
/// `k` along x. Copies are two of their own x-sigmas apart (a copy's neighbour still gives
/// 0.61 of its peak opacity half-way), and the row's 2-sigma envelope is the stretched
/// Gaussian's: `(count - 1) s' + 2 s' = 2 k sigma_x` with `s' = stretch sigma_x` (more only
/// where the 8-copy cap or the 1x floor binds).
pub fn bridge(k: f32, sigma_x: f32) -> Bridge {
    if !(k > 1.0) || !sigma_x.is_finite() || sigma_x <= 0.0 {
        return Bridge {
            count: 1,
            stretch: k,
            spacing: 0.0,
        };
    }
    let length_cap = (MAX_CHILD_SIGMA_X / sigma_x).max(1.0);
    let most = k.min(MAX_CHILD_STRETCH).min(length_cap);
    let count = ((2.0 * k / most - 1.0 - 1e-4).ceil() as usize).clamp(1, MAX_CHILDREN);
    if count == 1 {
        return Bridge {
            count,
            stretch: k,
            spacing: 0.0,
        };
    }
    // The fewest copies that stay within `most`, each stretched just enough that the row's
    // envelope, (count + 1) stretch sigma_x, is the stretched Gaussian's 2 k sigma_x: no wider
    // (the copies would cover background the stretched Gaussian did not).
    let stretch = (2.0 * k / (count as f32 + 1.0)).max(1.0);
    Bridge {
        count,
        stretch,
        spacing: 2.0 * stretch * sigma_x,
    }
}

/// sqrt(Sigma_xx) of a Gaussian (rotation wxyz `quat`, `log_scale`): its extent along x.
pub fn sigma_x(quat: [f32; 4], log_scale: [f32; 3]) -> f32 {
    let q = glam::Quat::from_xyzw(quat[1], quat[2], quat[3], quat[0]).normalize();
    let r = glam::Mat3::from_quat(q);
    let row = r.row(0);
    let s = log_scale.map(|l| (2.0 * l).exp());
    (row.x * row.x * s[0] + row.y * row.y * s[1] + row.z * row.z * s[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_stretches_keep_one_gaussian() {
        for k in [0.25f32, 0.8, 1.0, 1.5, 2.0] {
            let b = bridge(k, 0.01);
            assert_eq!((b.count, b.stretch), (1, k), "k {k}");
        }
    }

    #[test]
    fn large_stretches_split_into_copies_that_cover_the_footprint() {
        for (k, s) in [
            (2.01f32, 0.01f32),
            (3.0, 0.012),
            (4.0, 0.02),
            (4.0, 0.032),
            (3.5, 0.05),
        ] {
            let b = bridge(k, s);
            assert!(b.count >= 2, "k {k} s {s}: {b:?}");
            assert!(b.stretch <= MAX_CHILD_STRETCH + 1e-6 && b.stretch >= 1.0);
            // No copy is stretched past 4 cm unless it was wider to start with.
            assert!(b.stretch * s <= MAX_CHILD_SIGMA_X.max(s) + 1e-6);
            // The row's 2-sigma envelope covers the stretched Gaussian's.
            let child = b.stretch * s;
            let reach = b.offset(b.count - 1) + 2.0 * child;
            assert!(
                reach >= 2.0 * k * s - 1e-6,
                "k {k} s {s}: {reach} < {}",
                2.0 * k * s
            );
            // Neighbours overlap: two child sigmas apart.
            assert!((b.offset(1) - b.offset(0) - 2.0 * child).abs() < 1e-6);
            assert!(
                (b.offset(0) + b.offset(b.count - 1)).abs() < 1e-6,
                "centred"
            );
        }
        // k = 4 at 2 cm: three copies stretched 2x, 8 cm apart.
        let b = bridge(4.0, 0.02);
        assert_eq!(b.count, 3);
        assert!((b.stretch - 2.0).abs() < 1e-6 && (b.spacing - 0.08).abs() < 1e-6);
    }

    #[test]
    fn sigma_x_reads_the_rotated_extent() {
        let ls = [0.03f32.ln(), 0.01f32.ln(), 0.005f32.ln()];
        assert!((sigma_x([1.0, 0.0, 0.0, 0.0], ls) - 0.03).abs() < 1e-6);
        // 90 degrees about z: the y axis now points along x.
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!((sigma_x([h, 0.0, 0.0, h], ls) - 0.01).abs() < 1e-6);
    }
}
