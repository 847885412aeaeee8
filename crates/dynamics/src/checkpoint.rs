//! Checkpoints: safetensors with every float parameter under its module path (f32, little
//! endian) and a JSON header in the safetensors metadata under `"header"`:
//! `{"format": "forwardrobe-dynamics", "format_version": 1, "config": {...},
//! "fingerprint": "<16 hex>", "num_params": N}`.
//!
//! The fingerprint hashes the architecture fields of the config and the names and shapes of
//! all tensors, so a checkpoint of another architecture (or of a build whose layout changed)
//! is refused with a message saying what differs. Writes are atomic (temp file + rename).

use std::collections::HashMap;
use std::path::Path;

use burn::tensor::Device;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};

use crate::config::DynamicsConfig;
use crate::error::{DynamicsError, Result};
use crate::model::GarmentDynamics;
use crate::weights::{self, NamedTensor, NamedTensors};

/// Value of the header's `format`.
pub const FORMAT: &str = "forwardrobe-dynamics";
/// Version of the checkpoint layout.
pub const FORMAT_VERSION: u32 = 1;

/// The JSON header of a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// The module's configuration.
    pub config: DynamicsConfig,
    /// Architecture fingerprint ([`fingerprint`]).
    pub fingerprint: String,
    /// Number of scalar parameters.
    pub num_params: usize,
    /// Checksum of every tensor's data ([`common::files::tensors_checksum`]), verified on load;
    /// checkpoints written before it existed (the shipped pair) have none and load unchecked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checksum: Option<String>,
}

/// FNV-1a 64 of the architecture fields and the tensor layout, as 16 hex digits.
pub fn fingerprint(cfg: &DynamicsConfig, layout: &[(String, Vec<usize>)]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |s: &str| {
        for b in s.bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    eat(&format!("v{FORMAT_VERSION};"));
    for (k, v) in cfg
        .architecture()
        .into_iter()
        .chain(crate::features::feature_sizes())
    {
        eat(&format!("{k}={v};"));
    }
    for (name, shape) in layout {
        eat(&format!("{name}:{shape:?};"));
    }
    format!("{h:016x}")
}

fn ck(path: &Path, msg: impl Into<String>) -> DynamicsError {
    DynamicsError::Checkpoint {
        path: path.to_path_buf(),
        msg: msg.into(),
    }
}

/// Writes `bytes` to `path` atomically ([`common::write_atomic`]).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    common::write_atomic(path, bytes).map_err(|source| DynamicsError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Serialises exported tensors with their header.
pub fn to_bytes(
    cfg: &DynamicsConfig,
    tensors: &NamedTensors,
) -> std::result::Result<Vec<u8>, String> {
    let layout: Vec<(String, Vec<usize>)> = tensors
        .iter()
        .map(|(k, t)| (k.clone(), t.shape.clone()))
        .collect();
    let header = Header {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        config: cfg.clone(),
        fingerprint: fingerprint(cfg, &layout),
        num_params: tensors.values().map(|t| t.values.len()).sum(),
        checksum: None,
    };
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .iter()
        .map(|(k, t)| {
            (
                k.clone(),
                t.shape.clone(),
                t.values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            )
        })
        .collect();
    let views = bytes
        .iter()
        .map(|(k, s, b)| {
            TensorView::new(Dtype::F32, s.clone(), b)
                .map(|v| (k.clone(), v))
                .map_err(|e| format!("{k}: {e}"))
        })
        .collect::<std::result::Result<Vec<_>, String>>()?;
    let mut meta = HashMap::new();
    meta.insert("format".to_string(), FORMAT.to_string());
    let blocks: Vec<(String, &[u8])> = bytes.iter().map(|(k, _, b)| (k.clone(), &b[..])).collect();
    let header = Header {
        checksum: Some(common::files::tensors_checksum(&blocks)),
        ..header
    };
    meta.insert(
        "header".to_string(),
        serde_json::to_string(&header).map_err(|e| e.to_string())?,
    );
    let bytes = safetensors::serialize(views, &Some(meta)).map_err(|e| e.to_string())?;
    with_sorted_header(bytes)
}

/// safetensors writes its metadata from a `HashMap`, so the key order, and with it the file's
/// bytes, would change from run to run; the JSON header is rewritten with sorted keys (the same
/// compact JSON in another order, so the same length, re-padded with spaces).
fn with_sorted_header(bytes: Vec<u8>) -> std::result::Result<Vec<u8>, String> {
    let len = bytes
        .get(..8)
        .and_then(|b| <[u8; 8]>::try_from(b).ok())
        .map(u64::from_le_bytes)
        .ok_or("safetensors output without a header")? as usize;
    let head = bytes
        .get(8..8 + len)
        .ok_or("safetensors header longer than the output")?;
    let value: serde_json::Value = serde_json::from_slice(head).map_err(|e| e.to_string())?;
    let mut text = serde_json::to_string(&value)
        .map_err(|e| e.to_string())?
        .into_bytes();
    if text.len() > len {
        return Err("sorted safetensors header came out longer".into());
    }
    text.resize(len, b' ');
    let mut out = Vec::with_capacity(bytes.len());
    out.extend_from_slice(&bytes[..8]);
    out.extend_from_slice(&text);
    out.extend_from_slice(&bytes[8 + len..]);
    Ok(out)
}

/// Saves `module` (any device) with its configuration to `path`.
pub fn save_module(module: &GarmentDynamics, cfg: &DynamicsConfig, path: &Path) -> Result<()> {
    let tensors = weights::export(module).map_err(|m| ck(path, m))?;
    save_tensors(cfg, &tensors, path)
}

/// Saves exported tensors with their configuration to `path`.
pub fn save_tensors(cfg: &DynamicsConfig, tensors: &NamedTensors, path: &Path) -> Result<()> {
    let bytes = to_bytes(cfg, tensors).map_err(|m| ck(path, m))?;
    write_atomic(path, &bytes)
}

/// Reads a checkpoint's header and tensors (no architecture check yet).
pub fn read(path: &Path) -> Result<(Header, NamedTensors)> {
    // A checkpoint of the module is under a megabyte; 256 MB leaves room for larger configs.
    let bytes =
        common::files::read_regular(path, 256 << 20).map_err(|source| DynamicsError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    read_bytes(&bytes, path)
}

/// As [`read`] from bytes in memory; `path` names them in errors.
pub fn read_bytes(bytes: &[u8], path: &Path) -> Result<(Header, NamedTensors)> {
    let (_, meta) = SafeTensors::read_metadata(bytes).map_err(|e| {
        ck(
            path,
            format!("not a readable safetensors file (truncated?): {e}"),
        )
    })?;
    let meta = meta.metadata().clone().unwrap_or_default();
    if meta.get("format").map(String::as_str) != Some(FORMAT) {
        return Err(ck(
            path,
            format!(
                "not a Garment Dynamic Module checkpoint (format {:?})",
                meta.get("format")
            ),
        ));
    }
    let header_json = meta
        .get("header")
        .ok_or_else(|| ck(path, "missing the JSON header"))?;
    let header: Header =
        serde_json::from_str(header_json).map_err(|e| ck(path, format!("bad JSON header: {e}")))?;
    if let Some(stored) = &header.checksum {
        let st = SafeTensors::deserialize(bytes).map_err(|e| {
            ck(
                path,
                format!("not a readable safetensors file (truncated?): {e}"),
            )
        })?;
        let views = st.tensors();
        let blocks: Vec<(String, &[u8])> =
            views.iter().map(|(k, v)| (k.clone(), v.data())).collect();
        common::files::verify_tensors_checksum(&blocks, stored).map_err(|m| ck(path, m))?;
    }
    if header.format_version != FORMAT_VERSION {
        return Err(ck(
            path,
            format!(
                "format version {} (this build reads {FORMAT_VERSION})",
                header.format_version
            ),
        ));
    }
    header
        .config
        .validate()
        .map_err(|e| ck(path, format!("config in the header: {e}")))?;
    let st = SafeTensors::deserialize(bytes).map_err(|e| {
        ck(
            path,
            format!("not a readable safetensors file (truncated?): {e}"),
        )
    })?;
    let mut tensors = NamedTensors::new();
    for (name, view) in st.tensors() {
        if view.dtype() != Dtype::F32 {
            return Err(ck(
                path,
                format!("tensor {name} is {:?}, expected F32", view.dtype()),
            ));
        }
        let values: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        if let Some(nf) = common::files::non_finite(values.iter().copied()) {
            return Err(ck(
                path,
                format!(
                    "tensor {name} holds {} NaN or infinite values (the first at index {})",
                    nf.count, nf.first
                ),
            ));
        }
        tensors.insert(
            name,
            NamedTensor {
                shape: view.shape().to_vec(),
                values,
            },
        );
    }
    Ok((header, tensors))
}

/// Checks that `tensors` fit a module of `header.config` on this build: same layout and
/// fingerprint. Returns the module built from them on `device`.
fn build(
    path: &Path,
    header: &Header,
    tensors: &NamedTensors,
    device: &Device,
) -> Result<GarmentDynamics> {
    let fresh = GarmentDynamics::new(&header.config, 0, device)
        .map_err(|e| ck(path, format!("config in the header: {e}")))?;
    let layout = weights::layout(&fresh);
    let ours = fingerprint(&header.config, &layout);
    let module = weights::import(fresh, tensors).map_err(|m| ck(path, m))?;
    if ours != header.fingerprint {
        return Err(ck(
            path,
            format!(
                "architecture fingerprint {} differs from this build's {ours} for the same \
                 config (the module layout changed)",
                header.fingerprint
            ),
        ));
    }
    Ok(module)
}

/// Loads a checkpoint into a module on `device` (an autodiff device to continue training),
/// with the configuration it was saved with.
pub fn load_module(path: &Path, device: &Device) -> Result<(GarmentDynamics, DynamicsConfig)> {
    let (header, tensors) = read(path)?;
    let module = build(path, &header, &tensors, device)?;
    Ok((module, header.config))
}

/// As [`load_module`] from bytes in memory; `path` names them in errors.
pub fn load_module_bytes(
    bytes: &[u8],
    path: &Path,
    device: &Device,
) -> Result<(GarmentDynamics, DynamicsConfig)> {
    let (header, tensors) = read_bytes(bytes, path)?;
    let module = build(path, &header, &tensors, device)?;
    Ok((module, header.config))
}

/// The architecture fields in which `found` differs from `expected`, as text.
pub fn architecture_diff(found: &DynamicsConfig, expected: &DynamicsConfig) -> Vec<String> {
    found
        .architecture()
        .into_iter()
        .zip(expected.architecture())
        .filter(|(a, b)| a.1 != b.1)
        .map(|(a, b)| format!("{} is {} in the file, {} expected", a.0, a.1, b.1))
        .collect()
}

/// As [`load_module`], erroring unless the checkpoint's architecture equals `expected`'s.
pub fn load_module_expecting(
    path: &Path,
    expected: &DynamicsConfig,
    device: &Device,
) -> Result<(GarmentDynamics, DynamicsConfig)> {
    let (header, tensors) = read(path)?;
    let diff = architecture_diff(&header.config, expected);
    if !diff.is_empty() {
        return Err(ck(
            path,
            format!("checkpoint of another architecture: {}", diff.join(", ")),
        ));
    }
    let module = build(path, &header, &tensors, device)?;
    Ok((module, header.config))
}
