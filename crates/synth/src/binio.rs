//! Little-endian binary records: the simulated garment vertices and the per-point labels.

use crate::error::{Result, SynthError};
use crate::layout::{POINTS_MAGIC, SIM_MAGIC};
use std::path::Path;

/// Per-Gaussian records of a subject (`points.bin`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointRecords {
    /// 0 body, 1 garment.
    pub labels: Vec<u8>,
    /// Face on the body mesh (body points) or on the garment mesh (garment points).
    pub faces: Vec<u32>,
    /// Barycentrics on that face.
    pub bary: Vec<[f32; 3]>,
    /// Canonical (Da-pose) position.
    pub canonical: Vec<[f32; 3]>,
    /// Canonical position on the body surface.
    pub anchor: Vec<[f32; 3]>,
}

fn push_f32s<'a>(out: &mut Vec<u8>, v: impl IntoIterator<Item = &'a [f32; 3]>) {
    for p in v {
        for x in p {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
}

/// Bytes of `garment_sim.bin`: magic, u32 frames, u32 vertices, f32 xyz per vertex per frame.
pub fn sim_bytes(frames: &[Vec<[f32; 3]>]) -> Vec<u8> {
    let nv = frames.first().map_or(0, |f| f.len());
    let mut out = Vec::with_capacity(16 + frames.len() * nv * 12);
    out.extend_from_slice(SIM_MAGIC);
    out.extend_from_slice(&(frames.len() as u32).to_le_bytes());
    out.extend_from_slice(&(nv as u32).to_le_bytes());
    for f in frames {
        push_f32s(&mut out, f);
    }
    out
}

/// Bytes of `points.bin`: magic, u32 N, labels u8[N], faces u32[N], bary, canonical, anchor f32[3N] each.
pub fn points_bytes(p: &PointRecords) -> Vec<u8> {
    let n = p.labels.len();
    let mut out = Vec::with_capacity(12 + n * 41);
    out.extend_from_slice(POINTS_MAGIC);
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(&p.labels);
    for f in &p.faces {
        out.extend_from_slice(&f.to_le_bytes());
    }
    push_f32s(&mut out, &p.bary);
    push_f32s(&mut out, &p.canonical);
    push_f32s(&mut out, &p.anchor);
    out
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8]> {
        if self.at + n > self.b.len() {
            return Err(SynthError::format(
                self.path,
                format!(
                    "truncated: needs {} bytes, has {}",
                    self.at + n,
                    self.b.len()
                ),
            ));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32> {
        let s = self.take(4)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn vec3s(&mut self, n: usize) -> Result<Vec<[f32; 3]>> {
        let s = self.take(n * 12)?;
        Ok(s.chunks_exact(12)
            .map(|c| {
                let f = |k: usize| f32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
                [f(0), f(4), f(8)]
            })
            .collect())
    }
    fn magic(&mut self, m: &[u8; 8]) -> Result<()> {
        if self.take(8)? != m {
            return Err(SynthError::format(
                self.path,
                format!("not a {} file (bad magic)", String::from_utf8_lossy(m)),
            ));
        }
        Ok(())
    }
    fn end(&self) -> Result<()> {
        if self.at != self.b.len() {
            return Err(SynthError::format(
                self.path,
                "trailing bytes after the records",
            ));
        }
        Ok(())
    }
}

/// Parses `garment_sim.bin` bytes read from `path`.
pub fn parse_sim(path: &Path, bytes: &[u8]) -> Result<Vec<Vec<[f32; 3]>>> {
    let mut r = Reader {
        b: bytes,
        at: 0,
        path,
    };
    r.magic(SIM_MAGIC)?;
    let (nf, nv) = (r.u32()? as usize, r.u32()? as usize);
    let mut frames = Vec::with_capacity(nf);
    for _ in 0..nf {
        frames.push(r.vec3s(nv)?);
    }
    r.end()?;
    Ok(frames)
}

/// Parses `points.bin` bytes read from `path`.
pub fn parse_points(path: &Path, bytes: &[u8]) -> Result<PointRecords> {
    let mut r = Reader {
        b: bytes,
        at: 0,
        path,
    };
    r.magic(POINTS_MAGIC)?;
    let n = r.u32()? as usize;
    let labels = r.take(n)?.to_vec();
    let faces = r
        .take(n * 4)?
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let bary = r.vec3s(n)?;
    let canonical = r.vec3s(n)?;
    let anchor = r.vec3s(n)?;
    r.end()?;
    Ok(PointRecords {
        labels,
        faces,
        bary,
        canonical,
        anchor,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_and_truncation_is_an_error() {
        let p = PointRecords {
            labels: vec![0, 1],
            faces: vec![7, 9],
            bary: vec![[0.2, 0.3, 0.5], [1.0, 0.0, 0.0]],
            canonical: vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
            anchor: vec![[0.5; 3], [0.25; 3]],
        };
        let b = points_bytes(&p);
        let path = Path::new("points.bin");
        assert_eq!(parse_points(path, &b).unwrap(), p);
        assert!(parse_points(path, &b[..b.len() - 1]).is_err());
        let frames = vec![vec![[1.0, 2.0, 3.0]; 3]; 2];
        assert_eq!(parse_sim(path, &sim_bytes(&frames)).unwrap(), frames);
        assert!(parse_sim(path, &b).is_err());
    }
}
