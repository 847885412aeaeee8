//! One Gaussian layer <-> named little-endian safetensors tensors (`{layer}.{field}`).

use std::collections::HashMap;

use body::SkinWeights;
use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};

use crate::gaussians::AvatarGaussians;

/// An owned tensor ready to serialise: dtype, shape, bytes.
pub struct OwnedTensor {
    /// Element type.
    pub dtype: Dtype,
    /// Shape.
    pub shape: Vec<usize>,
    /// Little-endian bytes.
    pub bytes: Vec<u8>,
}

fn f32s(v: impl IntoIterator<Item = f32>) -> Vec<u8> {
    v.into_iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn u32s(v: impl IntoIterator<Item = u32>) -> Vec<u8> {
    v.into_iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The tensors of layer `name`.
pub fn layer_tensors(name: &str, g: &AvatarGaussians, out: &mut Vec<(String, OwnedTensor)>) {
    let n = g.len();
    let mut put = |field: &str, dtype, shape: Vec<usize>, bytes| {
        out.push((
            format!("{name}.{field}"),
            OwnedTensor {
                dtype,
                shape,
                bytes,
            },
        ));
    };
    put(
        "anchor_face",
        Dtype::U32,
        vec![n],
        u32s(g.anchor_face.iter().copied()),
    );
    put(
        "anchor_bary",
        Dtype::F32,
        vec![n, 3],
        f32s(g.anchor_bary.iter().flatten().copied()),
    );
    put(
        "offsets",
        Dtype::F32,
        vec![n, 3],
        f32s(g.offsets.iter().flatten().copied()),
    );
    put(
        "quats",
        Dtype::F32,
        vec![n, 4],
        f32s(g.quats.iter().flatten().copied()),
    );
    put(
        "log_scales",
        Dtype::F32,
        vec![n, 3],
        f32s(g.log_scales.iter().flatten().copied()),
    );
    put(
        "logit_opacities",
        Dtype::F32,
        vec![n],
        f32s(g.logit_opacities.iter().copied()),
    );
    put(
        "sh",
        Dtype::F32,
        vec![n, g.sh_k(), 3],
        f32s(g.sh.iter().copied()),
    );
    put(
        "skin_offsets",
        Dtype::U32,
        vec![n + 1],
        u32s(g.skin.offsets.iter().copied()),
    );
    put(
        "skin_joints",
        Dtype::U16,
        vec![g.skin.joints.len()],
        g.skin.joints.iter().flat_map(|x| x.to_le_bytes()).collect(),
    );
    put(
        "skin_weights",
        Dtype::F32,
        vec![g.skin.weights.len()],
        f32s(g.skin.weights.iter().copied()),
    );
    if g.feature_dim > 0 {
        put(
            "features",
            Dtype::F32,
            vec![n, g.feature_dim],
            f32s(g.features.iter().copied()),
        );
    }
}

/// Serialises named tensors with a string metadata map.
pub fn serialize(
    tensors: &[(String, OwnedTensor)],
    meta: HashMap<String, String>,
) -> Result<Vec<u8>, String> {
    let views: Vec<(String, TensorView)> = tensors
        .iter()
        .map(|(k, t)| {
            TensorView::new(t.dtype, t.shape.clone(), &t.bytes)
                .map(|v| (k.clone(), v))
                .map_err(|e| format!("tensor {k}: {e}"))
        })
        .collect::<Result<_, _>>()?;
    safetensors::serialize(views, &Some(meta)).map_err(|e| e.to_string())
}

fn get<'a>(
    st: &'a SafeTensors,
    key: &str,
    dtype: Dtype,
    shape: &[usize],
) -> Result<TensorView<'a>, String> {
    let t = st
        .tensor(key)
        .map_err(|_| format!("tensor {key} is missing"))?;
    if t.dtype() != dtype {
        return Err(format!(
            "tensor {key} is {:?}, expected {dtype:?}",
            t.dtype()
        ));
    }
    if t.shape() != shape {
        return Err(format!(
            "tensor {key} has shape {:?}, expected {shape:?}",
            t.shape()
        ));
    }
    Ok(t)
}

fn read_f32(t: &TensorView) -> Vec<f32> {
    t.data()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn read_u32(t: &TensorView) -> Vec<u32> {
    t.data()
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn triples(v: Vec<f32>) -> Vec<[f32; 3]> {
    v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// Reads layer `name` with `n` Gaussians of SH degree `sh_degree` and feature size `dim`;
/// errors name the tensor and what is wrong.
pub fn read_layer(
    st: &SafeTensors,
    name: &str,
    n: usize,
    sh_degree: u32,
    dim: usize,
) -> Result<AvatarGaussians, String> {
    if sh_degree > 3 {
        return Err(format!(
            "layer {name}: SH degree {sh_degree} (expected 0..=3)"
        ));
    }
    let k = ((sh_degree + 1) * (sh_degree + 1)) as usize;
    let key = |f: &str| format!("{name}.{f}");
    let faces = read_u32(&get(st, &key("anchor_face"), Dtype::U32, &[n])?);
    let bary = triples(read_f32(&get(
        st,
        &key("anchor_bary"),
        Dtype::F32,
        &[n, 3],
    )?));
    let offsets = triples(read_f32(&get(st, &key("offsets"), Dtype::F32, &[n, 3])?));
    let quats = read_f32(&get(st, &key("quats"), Dtype::F32, &[n, 4])?)
        .chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect();
    let log_scales = triples(read_f32(&get(st, &key("log_scales"), Dtype::F32, &[n, 3])?));
    let logit_opacities = read_f32(&get(st, &key("logit_opacities"), Dtype::F32, &[n])?);
    let sh = read_f32(&get(st, &key("sh"), Dtype::F32, &[n, k, 3])?);
    let offs = read_u32(&get(st, &key("skin_offsets"), Dtype::U32, &[n + 1])?);
    let nnz = offs.last().copied().unwrap_or(0) as usize;
    let joints = get(st, &key("skin_joints"), Dtype::U16, &[nnz])?
        .data()
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    let weights = read_f32(&get(st, &key("skin_weights"), Dtype::F32, &[nnz])?);
    let features = if dim > 0 {
        read_f32(&get(st, &key("features"), Dtype::F32, &[n, dim])?)
    } else {
        Vec::new()
    };
    Ok(AvatarGaussians {
        anchor_face: faces,
        anchor_bary: bary,
        offsets,
        quats,
        log_scales,
        logit_opacities,
        sh,
        sh_degree,
        skin: SkinWeights {
            offsets: offs,
            joints,
            weights,
        },
        features,
        feature_dim: dim,
    })
}
