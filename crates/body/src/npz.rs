//! Reading numeric arrays from `.npz` archives with errors that name the file,
//! the key and the expected shape. Accepts float32/float64 and integer arrays.

use crate::error::BodyError;
use npyz::npz::NpzArchive;
use std::io::BufReader;
use std::path::{Path, PathBuf};

/// The most values one array may hold: 64 Mi (512 MB as f64). The largest SMPL-X tensors
/// (pose correctives, 10475 x 3 x 486) hold 15.3 M; a motion of the most frames
/// (`motion::MAX_FRAMES`) x 165 values, 16.5 M.
pub const MAX_ARRAY_ELEMENTS: u64 = 64 * 1024 * 1024;

/// An open `.npz` archive remembering its path for error messages.
pub struct Npz {
    path: PathBuf,
    archive: NpzArchive<BufReader<std::fs::File>>,
}

/// A numeric array read as f64 with its shape.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// Shape as stored.
    pub shape: Vec<u64>,
    /// Values in row-major order.
    pub data: Vec<f64>,
}

impl Npz {
    /// Opens `path`.
    pub fn open(path: &Path) -> Result<Self, BodyError> {
        let archive = NpzArchive::open(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                BodyError::io(path, e)
            } else {
                BodyError::format(path, format!("not a readable .npz archive ({e})"))
            }
        })?;
        Ok(Npz {
            path: path.to_path_buf(),
            archive,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Names of the arrays in the archive, sorted.
    pub fn keys(&self) -> Vec<String> {
        let mut k: Vec<String> = self.archive.array_names().map(str::to_string).collect();
        k.sort();
        k
    }

    /// Whether the archive has `key`.
    pub fn has(&self, key: &str) -> bool {
        self.archive.array_names().any(|k| k == key)
    }

    /// Reads `key` as f64, or `None` if absent.
    pub fn get(&mut self, key: &str) -> Result<Option<Array>, BodyError> {
        let path = self.path.clone();
        let err = |m: String| BodyError::format(&path, format!("key '{key}': {m}"));
        let Some(npy) = self
            .archive
            .by_name(key)
            .map_err(|e| err(format!("unreadable ({e})")))?
        else {
            return Ok(None);
        };
        let shape = npy.shape().to_vec();
        let fortran = npy.order() == npyz::Order::Fortran;
        let elements = shape
            .iter()
            .try_fold(1u64, |a, &d| a.checked_mul(d))
            .unwrap_or(u64::MAX);
        if elements > MAX_ARRAY_ELEMENTS {
            return Err(err(format!(
                "shape {shape:?} holds {elements} values, more than the {MAX_ARRAY_ELEMENTS} an \
                 array may hold here (refused before reading it)"
            )));
        }
        let descr = match npy.dtype() {
            npyz::DType::Plain(ts) => ts.to_string(),
            other => return Err(err(format!("unsupported dtype {:?}", other))),
        };
        let data: Vec<f64> = match descr.trim_start_matches(['<', '|', '=']) {
            "f8" => npy
                .into_vec::<f64>()
                .map_err(|e| err(format!("truncated or corrupt ({e})")))?,
            "f4" => npy
                .into_vec::<f32>()
                .map_err(|e| err(format!("truncated or corrupt ({e})")))?
                .into_iter()
                .map(f64::from)
                .collect(),
            "i8" => npy
                .into_vec::<i64>()
                .map_err(|e| err(format!("truncated or corrupt ({e})")))?
                .into_iter()
                .map(|x| x as f64)
                .collect(),
            "i4" => npy
                .into_vec::<i32>()
                .map_err(|e| err(format!("truncated or corrupt ({e})")))?
                .into_iter()
                .map(f64::from)
                .collect(),
            "u4" => npy
                .into_vec::<u32>()
                .map_err(|e| err(format!("truncated or corrupt ({e})")))?
                .into_iter()
                .map(f64::from)
                .collect(),
            "u8" => npy
                .into_vec::<u64>()
                .map_err(|e| err(format!("truncated or corrupt ({e})")))?
                .into_iter()
                .map(|x| x as f64)
                .collect(),
            other => {
                return Err(err(format!(
                    "dtype {other} is not supported (expected float32/float64 or integers)"
                )))
            }
        };
        let expected: u64 = shape.iter().product();
        if data.len() as u64 != expected {
            return Err(err(format!(
                "holds {} values for shape {:?}",
                data.len(),
                shape
            )));
        }
        let data = if fortran {
            fortran_to_row_major(&data, &shape)
        } else {
            data
        };
        Ok(Some(Array { shape, data }))
    }

    /// Reads `key`, which must exist and have `shape` (`None` entries match any size).
    pub fn require(&mut self, key: &str, shape: &[Option<u64>]) -> Result<Array, BodyError> {
        let a = self.get(key)?.ok_or_else(|| {
            BodyError::format(
                &self.path,
                format!("missing key '{key}' (expected shape {})", fmt_shape(shape)),
            )
        })?;
        let ok = a.shape.len() == shape.len()
            && a.shape
                .iter()
                .zip(shape)
                .all(|(s, e)| e.is_none_or(|e| e == *s));
        if !ok {
            return Err(BodyError::format(
                &self.path,
                format!(
                    "key '{key}' has shape {:?}, expected {}",
                    a.shape,
                    fmt_shape(shape)
                ),
            ));
        }
        // f64 values past f32's range are as unusable as NaN once converted.
        if let Some(bad) = common::files::non_finite(a.data.iter().map(|&x| x as f32)) {
            return Err(BodyError::format(
                &self.path,
                format!(
                    "key '{key}' holds {} NaN or infinite values (the first at flat index {})",
                    bad.count, bad.first
                ),
            ));
        }
        Ok(a)
    }
}

/// Reorders `data`, stored column-major (`fortran_order: True`, the first index fastest), into
/// row-major order for `shape`.
pub fn fortran_to_row_major(data: &[f64], shape: &[u64]) -> Vec<f64> {
    if shape.len() < 2 {
        return data.to_vec();
    }
    let dims: Vec<usize> = shape.iter().map(|&d| d as usize).collect();
    // Column-major strides: the first axis is contiguous.
    let mut strides = vec![1usize; dims.len()];
    for a in 1..dims.len() {
        strides[a] = strides[a - 1] * dims[a - 1];
    }
    let mut out = Vec::with_capacity(data.len());
    let mut idx = vec![0usize; dims.len()];
    for _ in 0..data.len() {
        let src: usize = idx.iter().zip(&strides).map(|(i, s)| i * s).sum();
        out.push(data[src]);
        // Advance the row-major multi-index (the last axis fastest).
        for a in (0..dims.len()).rev() {
            idx[a] += 1;
            if idx[a] < dims[a] {
                break;
            }
            idx[a] = 0;
        }
    }
    out
}

/// Formats an expected shape, `None` as `N`.
pub fn fmt_shape(shape: &[Option<u64>]) -> String {
    let parts: Vec<String> = shape
        .iter()
        .map(|s| s.map_or("N".to_string(), |v| v.to_string()))
        .collect();
    format!("[{}]", parts.join(", "))
}
