//! The avatar as glTF 2.0 binary (`.glb`): each layer a POINTS primitive under
//! `KHR_gaussian_splatting` (position, rotation, linear scale, linear opacity, SH by degree),
//! skinned to the 55 SMPL-X joints (JOINTS_0 / WEIGHTS_0, the top 4 weights), each layer its
//! own node, and the motion as a glTF animation of the joint nodes (linear, one key a frame).
//!
//! The joint nodes rest at the canonical (Da) pose and the inverse bind matrices undo it, so
//! a glTF skinning of the canonical Gaussians at frame k is the rig's LBS of frame k. The dynamic
//! module's per-frame residuals have no place in core glTF and are left out (the browser viewer
//! carries them).

use crate::web::{WebAvatar, INFLUENCES};
use crate::{PipelineError, Result};
use body::joints::{JOINT_NAMES, JOINT_PARENTS, NUM_JOINTS};
use body::kinematics::Rigid;
use body::Pose;
use glam::{Mat3, Quat};
use serde_json::{json, Value};

const FLOAT: u32 = 5126;
const UNSIGNED_BYTE: u32 = 5121;
const ARRAY_BUFFER: u32 = 34962;

/// Which attribute names the splat primitives use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SplatNames {
    /// The extension's draft names, application-specific in core glTF (`_ROTATION`, `_SCALE`,
    /// `_OPACITY`, `_SH_DEGREE_l_COEF_n`, plus `COLOR_0` = base colour and opacity): what the
    /// Khronos glTF-Validator (2.0.0-dev.3.10) accepts with zero errors. The default.
    #[default]
    Draft,
    /// The release candidate's namespaced names (`KHR_gaussian_splatting:ROTATION`, ...), which
    /// newer loaders read and that validator reports as invalid attribute names.
    ReleaseCandidate,
}

impl SplatNames {
    /// The attribute name of `base` (ROTATION, SCALE, OPACITY, SH_DEGREE_l_COEF_n).
    fn attribute(self, base: &str) -> String {
        match self {
            SplatNames::Draft => format!("_{base}"),
            SplatNames::ReleaseCandidate => format!("KHR_gaussian_splatting:{base}"),
        }
    }
}

/// The skeleton and motion a glb animates with.
pub struct GltfSkeleton<'a> {
    /// Rest joint positions of the avatar's shaped body (T-pose).
    pub rest_joints: &'a [[f32; 3]],
    /// The canonical (Da) pose the Gaussians are in.
    pub canonical_pose: &'a Pose,
    /// Global joint frames at the canonical pose (for the inverse bind matrices).
    pub canonical_global: &'a [Rigid],
    /// Poses of the animation, one per frame (empty: no animation).
    pub frames: &'a [Pose],
    /// Frames per second of `frames`.
    pub fps: f32,
    /// Animation name.
    pub name: &'a str,
    /// Attribute naming of the splat primitives.
    pub names: SplatNames,
}

/// The binary chunk being built and the JSON arrays that index into it.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    /// Appends `bytes` as a buffer view (4-byte aligned) and returns its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    /// A float accessor of `kind` (SCALAR, VEC3, ...) over `values`; `bounds` adds min/max.
    fn floats(
        &mut self,
        values: &[f32],
        kind: &str,
        width: usize,
        bounds: bool,
        target: Option<u32>,
    ) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let count = values.len() / width;
        let mut a =
            json!({ "bufferView": view, "componentType": FLOAT, "count": count, "type": kind });
        if bounds && count > 0 {
            let mut lo = vec![f32::INFINITY; width];
            let mut hi = vec![f32::NEG_INFINITY; width];
            for c in values.chunks_exact(width) {
                for (k, &v) in c.iter().enumerate() {
                    lo[k] = lo[k].min(v);
                    hi[k] = hi[k].max(v);
                }
            }
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// An unsigned-byte VEC4 accessor (joint indices, or normalised colours).
    fn bytes4(&mut self, values: &[u8], normalized: bool) -> usize {
        let view = self.view(values, Some(ARRAY_BUFFER));
        let mut a = json!({
            "bufferView": view, "componentType": UNSIGNED_BYTE, "count": values.len() / 4, "type": "VEC4",
        });
        if normalized {
            a["normalized"] = json!(true);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }
}

/// Row-major rotation to a unit quaternion, glTF order `[x, y, z, w]`.
fn quat_xyzw(rot: &[f32; 9]) -> [f32; 4] {
    let q = Quat::from_mat3(&Mat3::from_cols_array(rot).transpose()).normalize();
    [q.x, q.y, q.z, q.w]
}

/// The inverse of a rigid frame as a column-major 4x4.
fn inverse_column_major(g: &Rigid) -> [f32; 16] {
    let inv = g.inverse();
    let r = &inv.rot;
    let t = &inv.trans;
    [
        r[0], r[3], r[6], 0.0, r[1], r[4], r[7], 0.0, r[2], r[5], r[8], 0.0, t[0], t[1], t[2], 1.0,
    ]
}

/// Local joint rotations (xyzw) of `pose`, one per joint.
fn local_rotations(pose: &Pose) -> Vec<[f32; 4]> {
    pose.axis_angle
        .iter()
        .map(|aa| {
            let r = body::kinematics::rodrigues(aa.map(|v| v as f64)).map(|v| v as f32);
            quat_xyzw(&r)
        })
        .collect()
}

/// The glb bytes of `web` skinned to `skeleton`.
pub fn glb_bytes(web: &WebAvatar, skeleton: &GltfSkeleton) -> Result<Vec<u8>> {
    if skeleton.rest_joints.len() != NUM_JOINTS
        || skeleton.canonical_global.len() != NUM_JOINTS
        || skeleton.canonical_pose.axis_angle.len() != NUM_JOINTS
    {
        return Err(PipelineError::Invalid(format!(
            "glTF export: the skeleton needs {NUM_JOINTS} joints"
        )));
    }
    let mut b = Builder::default();
    // Joint nodes at the canonical pose: local rotation from the pose, local translation the
    // rest offset from the parent (the root's: its rest position plus the pose translation).
    let rest = skeleton.rest_joints;
    let canon_rot = local_rotations(skeleton.canonical_pose);
    let mut nodes: Vec<Value> = (0..NUM_JOINTS)
        .map(|j| {
            let p = JOINT_PARENTS[j];
            let t: [f32; 3] = if p < 0 {
                std::array::from_fn(|c| rest[j][c] + skeleton.canonical_pose.translation[c])
            } else {
                std::array::from_fn(|c| rest[j][c] - rest[p as usize][c])
            };
            json!({ "name": JOINT_NAMES[j], "translation": t, "rotation": canon_rot[j] })
        })
        .collect();
    for (j, node) in nodes.iter_mut().enumerate() {
        let children: Vec<usize> = (0..NUM_JOINTS)
            .filter(|&c| JOINT_PARENTS[c] == j as i32)
            .collect();
        if !children.is_empty() {
            node["children"] = json!(children);
        }
    }
    let ibm: Vec<f32> = skeleton
        .canonical_global
        .iter()
        .flat_map(inverse_column_major)
        .collect();
    let ibm_accessor = b.floats(&ibm, "MAT4", 16, false, None);
    let mut meshes = Vec::new();
    let mut scene_nodes: Vec<usize> = vec![0];
    for l in web.layers.iter().filter(|l| !l.cloud.is_empty()) {
        let c = &l.cloud;
        let n = c.len();
        let pos: Vec<f32> = c.means.iter().flatten().copied().collect();
        let rot: Vec<f32> = c
            .quats
            .iter()
            .flat_map(|q| {
                let len = q.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-12);
                [q[1] / len, q[2] / len, q[3] / len, q[0] / len]
            })
            .collect();
        let scale: Vec<f32> = c.log_scales.iter().flatten().map(|s| s.exp()).collect();
        let opacity: Vec<f32> = c
            .logit_opacities
            .iter()
            .map(|&o| render::sigmoid(o))
            .collect();
        let k = c.sh_k();
        let mut attributes = serde_json::Map::new();
        attributes.insert(
            "POSITION".into(),
            json!(b.floats(&pos, "VEC3", 3, true, Some(ARRAY_BUFFER))),
        );
        let names = skeleton.names;
        attributes.insert(
            names.attribute("ROTATION"),
            json!(b.floats(&rot, "VEC4", 4, false, Some(ARRAY_BUFFER))),
        );
        attributes.insert(
            names.attribute("SCALE"),
            json!(b.floats(&scale, "VEC3", 3, false, Some(ARRAY_BUFFER))),
        );
        attributes.insert(
            names.attribute("OPACITY"),
            json!(b.floats(&opacity, "SCALAR", 1, false, Some(ARRAY_BUFFER))),
        );
        if names == SplatNames::Draft {
            // The draft's COLOR_0: base colour (SH_C0 dc + 0.5) and opacity, as bytes.
            let rgba: Vec<u8> = (0..n)
                .flat_map(|i| {
                    let dc = &c.sh[i * k * 3..i * k * 3 + 3];
                    let u = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                    [
                        u(render::SH_C0 * dc[0] + 0.5),
                        u(render::SH_C0 * dc[1] + 0.5),
                        u(render::SH_C0 * dc[2] + 0.5),
                        u(opacity[i]),
                    ]
                })
                .collect();
            attributes.insert("COLOR_0".into(), json!(b.bytes4(&rgba, true)));
        }
        // SH coefficient kk of degree d sits at flat index d^2 + n.
        for kk in 0..k {
            let degree = (kk as f32).sqrt().floor() as usize;
            let coef = kk - degree * degree;
            let vals: Vec<f32> = (0..n)
                .flat_map(|i| {
                    let s = &c.sh[(i * k + kk) * 3..(i * k + kk) * 3 + 3];
                    [s[0], s[1], s[2]]
                })
                .collect();
            attributes.insert(
                names.attribute(&format!("SH_DEGREE_{degree}_COEF_{coef}")),
                json!(b.floats(&vals, "VEC3", 3, false, Some(ARRAY_BUFFER))),
            );
        }
        let joints: Vec<u8> = l.joints.iter().flatten().copied().collect();
        let weights: Vec<f32> = l.weights.iter().flatten().copied().collect();
        debug_assert_eq!(joints.len(), n * INFLUENCES);
        attributes.insert("JOINTS_0".into(), json!(b.bytes4(&joints, false)));
        attributes.insert(
            "WEIGHTS_0".into(),
            json!(b.floats(&weights, "VEC4", 4, false, Some(ARRAY_BUFFER))),
        );
        meshes.push(json!({
            "name": l.name,
            "primitives": [{
                "mode": 0,
                "attributes": attributes,
                "extensions": { "KHR_gaussian_splatting": {
                    "kernel": "ellipse", "colorSpace": "srgb_rec709_display",
                } },
            }],
        }));
        nodes.push(json!({ "name": l.name, "mesh": meshes.len() - 1, "skin": 0 }));
        scene_nodes.push(nodes.len() - 1);
    }
    let mut doc = json!({
        "asset": { "version": "2.0", "generator": concat!("forwardrobe ", env!("CARGO_PKG_VERSION")) },
        "extensionsUsed": ["KHR_gaussian_splatting"],
        "scene": 0,
        "scenes": [{ "name": "avatar", "nodes": scene_nodes }],
        "nodes": nodes,
        "meshes": meshes,
        "skins": [{ "name": "smplx", "joints": (0..NUM_JOINTS).collect::<Vec<_>>(),
                    "inverseBindMatrices": ibm_accessor, "skeleton": 0 }],
    });
    if !skeleton.frames.is_empty() {
        doc["animations"] = json!([animation(&mut b, skeleton)?]);
    }
    doc["accessors"] = json!(b.accessors);
    doc["bufferViews"] = json!(b.views);
    while !b.bin.len().is_multiple_of(4) {
        b.bin.push(0);
    }
    doc["buffers"] = json!([{ "byteLength": b.bin.len() }]);
    Ok(container(&doc, &b.bin))
}

/// The motion as one glTF animation: every joint's rotation and the root's translation.
fn animation(b: &mut Builder, sk: &GltfSkeleton) -> Result<Value> {
    if !(sk.fps > 0.0 && sk.fps.is_finite()) {
        return Err(PipelineError::Invalid(format!(
            "glTF export: fps {} is not positive",
            sk.fps
        )));
    }
    let times: Vec<f32> = (0..sk.frames.len()).map(|k| k as f32 / sk.fps).collect();
    let input = b.floats(&times, "SCALAR", 1, true, None);
    let per_frame: Vec<Vec<[f32; 4]>> = sk.frames.iter().map(local_rotations).collect();
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for j in 0..NUM_JOINTS {
        let vals: Vec<f32> = per_frame.iter().flat_map(|r| r[j]).collect();
        let out = b.floats(&vals, "VEC4", 4, false, None);
        samplers.push(json!({ "input": input, "output": out, "interpolation": "LINEAR" }));
        channels.push(
            json!({ "sampler": samplers.len() - 1, "target": { "node": j, "path": "rotation" } }),
        );
    }
    let root: Vec<f32> = sk
        .frames
        .iter()
        .flat_map(|p| std::array::from_fn::<f32, 3, _>(|c| sk.rest_joints[0][c] + p.translation[c]))
        .collect();
    let out = b.floats(&root, "VEC3", 3, false, None);
    samplers.push(json!({ "input": input, "output": out, "interpolation": "LINEAR" }));
    channels.push(
        json!({ "sampler": samplers.len() - 1, "target": { "node": 0, "path": "translation" } }),
    );
    Ok(json!({ "name": sk.name, "samplers": samplers, "channels": channels }))
}

/// The GLB container: 12-byte header, the JSON chunk (space-padded), the BIN chunk.
fn container(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut text = doc.to_string().into_bytes();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

/// The JSON and binary chunks of a glb (for tests and readers).
pub fn parse_glb(bytes: &[u8]) -> Result<(Value, Vec<u8>)> {
    let bad = |m: &str| PipelineError::Invalid(format!("glb: {m}"));
    let u32_at = |o: usize| -> Result<u32> {
        bytes
            .get(o..o + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .ok_or_else(|| bad("truncated"))
    };
    if bytes.get(..4) != Some(b"glTF") || u32_at(4)? != 2 || u32_at(8)? as usize != bytes.len() {
        return Err(bad("not a glTF 2.0 binary of this length"));
    }
    let jlen = u32_at(12)? as usize;
    let json_end = 20 + jlen;
    let text = bytes
        .get(20..json_end)
        .ok_or_else(|| bad("truncated JSON chunk"))?;
    let doc: Value = serde_json::from_slice(text).map_err(|e| bad(&format!("JSON chunk: {e}")))?;
    let blen = u32_at(json_end)? as usize;
    let bin = bytes
        .get(json_end + 8..json_end + 8 + blen)
        .ok_or_else(|| bad("truncated BIN chunk"))?;
    Ok((doc, bin.to_vec()))
}
