//! Gaussian clouds as SPZ version 2 (Niantic's compressed splat format, read by Spark and
//! other viewers): a gzip stream of a 16-byte header, then per attribute for all points:
//! positions (3 x 24-bit fixed point), alphas (u8), colours (u8, DC scaled by 0.15), scales
//! (u8, `(ln s + 10) * 16`), rotations (u8 x, y, z of the unit quaternion with w >= 0) and the
//! higher SH coefficients (u8, `c * 128 + 128`, coefficient-major, channel-minor).
//! Axes are kept as they are: the project's world is already right-up-back, SPZ's own frame.

use crate::{PipelineError, Result};
use flate2::write::GzEncoder;
use flate2::Compression;
use render::{sigmoid, GaussianCloud};
use std::io::Write;

/// Fractional bits of the fixed-point positions (1/4096 m steps, range +-2048 m).
pub const FRACTIONAL_BITS: u8 = 12;

fn byte(v: f32) -> u8 {
    v.round().clamp(0.0, 255.0) as u8
}

/// The SPZ bytes of `cloud`.
pub fn spz_bytes(cloud: &GaussianCloud) -> Result<Vec<u8>> {
    cloud.validate()?;
    let n = cloud.len();
    let k = cloud.sh_k();
    let scale = (1u32 << FRACTIONAL_BITS) as f32;
    let limit = (1i32 << 23) as f32 / scale;
    if let Some(i) = cloud
        .means
        .iter()
        .position(|m| m.iter().any(|v| v.abs() >= limit))
    {
        return Err(PipelineError::Invalid(format!(
            "SPZ export: Gaussian {i} lies beyond +-{limit} m, outside SPZ's fixed-point range"
        )));
    }
    let mut raw = Vec::with_capacity(16 + n * (9 + 1 + 3 + 3 + 3 + (k - 1) * 3));
    raw.extend_from_slice(&0x5053_474e_u32.to_le_bytes());
    raw.extend_from_slice(&2u32.to_le_bytes());
    raw.extend_from_slice(&(n as u32).to_le_bytes());
    raw.extend_from_slice(&[cloud.sh_degree as u8, FRACTIONAL_BITS, 0, 0]);
    for m in &cloud.means {
        for &v in m {
            let q = (v * scale).round() as i32;
            raw.extend_from_slice(&q.to_le_bytes()[..3]);
        }
    }
    for &o in &cloud.logit_opacities {
        raw.push(byte(sigmoid(o) * 255.0));
    }
    for i in 0..n {
        for c in 0..3 {
            raw.push(byte((cloud.sh[i * k * 3 + c] * 0.15 + 0.5) * 255.0));
        }
    }
    for s in &cloud.log_scales {
        for &v in s {
            raw.push(byte((v + 10.0) * 16.0));
        }
    }
    for q in &cloud.quats {
        let len = q.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-12);
        let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
        for &v in &q[1..] {
            raw.push(byte((sign * v / len) * 127.5 + 127.5));
        }
    }
    for i in 0..n {
        for kk in 1..k {
            for c in 0..3 {
                raw.push(byte(cloud.sh[(i * k + kk) * 3 + c] * 128.0 + 128.0));
            }
        }
    }
    let mut gz = GzEncoder::new(Vec::new(), Compression::default());
    gz.write_all(&raw)
        .map_err(|e| PipelineError::Invalid(format!("SPZ export: gzip: {e}")))?;
    gz.finish()
        .map_err(|e| PipelineError::Invalid(format!("SPZ export: gzip: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use flate2::read::GzDecoder;
    use std::io::Read;

    #[test]
    fn header_and_attribute_sizes() {
        let mut c = GaussianCloud::new(1);
        for i in 0..3 {
            c.push(
                [i as f32 * 0.5, -1.0, 2.0],
                [1.0, 0.0, 0.0, 0.0],
                [-3.0; 3],
                0.0,
                &[0.1; 12],
            )
            .unwrap();
        }
        let gz = spz_bytes(&c).unwrap();
        let mut raw = Vec::new();
        GzDecoder::new(&gz[..]).read_to_end(&mut raw).unwrap();
        assert_eq!(&raw[..4], &0x5053_474e_u32.to_le_bytes());
        assert_eq!(u32::from_le_bytes(raw[8..12].try_into().unwrap()), 3);
        assert_eq!(raw[12], 1);
        // header + positions + alphas + colours + scales + rotations + 3 SH coefficients x 3
        assert_eq!(raw.len(), 16 + 3 * (9 + 1 + 3 + 3 + 3 + 9));
        // x of Gaussian 1 = 0.5 m = 2048 steps of 1/4096.
        let x1 = i32::from_le_bytes([raw[16 + 9], raw[16 + 10], raw[16 + 11], 0]);
        assert_eq!(x1, 2048);
        // Opacity 0.5 and scale e^-3 -> (7 * 16) = 112.
        assert_eq!(raw[16 + 27], 128);
        assert_eq!(raw[16 + 27 + 3 + 9], 112);
    }
}
