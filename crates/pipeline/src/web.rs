//! An avatar as a skinning renderer takes it (the browser viewer, glTF): each layer's
//! canonical (Da-pose) Gaussians with its top-4 skinning weights, and a motion as per-frame
//! joint matrices plus, for the Gaussians the dynamic module or the composition moves, their
//! per-frame canonical state. Skinning the canonical state with the joint matrices gives the
//! CPU frame of [`crate::animate::Rig`] up to the top-4 truncation of the weights.
//!
//! The byte layouts (little-endian) are stated on [`WebAvatar::skin_bytes`] and
//! [`WebMotion::to_bytes`]; `manifest.json` ([`manifest`]) names the files.

use crate::animate::{camera_path, framing, CameraSpec, Rig};
use crate::{PipelineError, Result};
use avatar::Avatar;
use body::joints::NUM_JOINTS;
use render::{sigmoid, Camera, GaussianCloud, SH_C0};
use serde_json::{json, Value};
use std::ops::Range;

/// Influences per Gaussian a skinning renderer takes (Spark's and glTF's 4).
pub const INFLUENCES: usize = 4;

/// Floats per moved Gaussian per frame in a motion file: centre (3), rotation wxyz (4),
/// scales (3, linear), opacity (1, linear), base colour (3, `SH_C0 * dc + 0.5`).
pub const STATE_FLOATS: usize = 14;

/// Image size the manifest's front camera is given at (the page scales it to its size).
pub const CAMERA_BASE_SIZE: u32 = 512;

/// Which part of the avatar a layer is.
#[derive(Clone, Debug, PartialEq)]
pub enum LayerKind {
    /// The body layer G^b.
    Body,
    /// A garment asset, with its category.
    Garment {
        /// The description's category (skirt, trousers, top, ...).
        category: String,
    },
}

/// One layer: its canonical Gaussians and top-4 skinning.
#[derive(Clone, Debug)]
pub struct WebLayer {
    /// Layer name (`body`, `garment0`, ...).
    pub name: String,
    /// Body or garment.
    pub kind: LayerKind,
    /// Index range in the rig's concatenated cloud.
    pub range: Range<usize>,
    /// The canonical cloud (continuity-initialised garments, no residual).
    pub cloud: GaussianCloud,
    /// Per Gaussian the 4 strongest joints.
    pub joints: Vec<[u8; INFLUENCES]>,
    /// Their weights, renormalised to sum 1 (zero for unused slots).
    pub weights: Vec<[f32; INFLUENCES]>,
}

/// An avatar ready for a skinning renderer.
#[derive(Clone, Debug)]
pub struct WebAvatar {
    /// Body first, then the garments in avatar order.
    pub layers: Vec<WebLayer>,
    /// The front camera of `animate --camera front` at [`CAMERA_BASE_SIZE`].
    pub front_camera: Camera,
    /// The point the front camera looks at (the first frame's bounding-box centre).
    pub front_target: [f32; 3],
    /// The photo's camera, when the avatar has one.
    pub input_camera: Option<Camera>,
}

/// The 4 strongest influences of each row of `skin`, renormalised.
pub fn top_influences(
    skin: &body::SkinWeights,
    rows: Range<usize>,
) -> (Vec<[u8; INFLUENCES]>, Vec<[f32; INFLUENCES]>) {
    let mut joints = Vec::with_capacity(rows.len());
    let mut weights = Vec::with_capacity(rows.len());
    for r in rows {
        let (a, b) = (skin.offsets[r] as usize, skin.offsets[r + 1] as usize);
        let mut inf: Vec<(u16, f32)> = (a..b)
            .map(|k| (skin.joints[k], skin.weights[k].max(0.0)))
            .collect();
        // Heaviest first; ties by joint index so the choice is deterministic.
        inf.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
        inf.truncate(INFLUENCES);
        let total: f32 = inf.iter().map(|x| x.1).sum();
        let mut j = [0u8; INFLUENCES];
        let mut w = [0f32; INFLUENCES];
        if total > 0.0 {
            for (s, (joint, weight)) in inf.iter().enumerate() {
                j[s] = (*joint).min(255) as u8;
                w[s] = weight / total;
            }
        } else {
            // No influence at all: the root carries the Gaussian.
            w[0] = 1.0;
        }
        joints.push(j);
        weights.push(w);
    }
    (joints, weights)
}

/// Weights quantised to bytes that sum to exactly 255 (largest remainder).
pub fn quantise_weights(w: &[f32; INFLUENCES]) -> [u8; INFLUENCES] {
    let scaled = w.map(|x| x.clamp(0.0, 1.0) * 255.0);
    let mut q = scaled.map(|x| x.floor() as u8);
    let mut left = 255i32 - q.iter().map(|&x| x as i32).sum::<i32>();
    let mut order: Vec<usize> = (0..INFLUENCES).collect();
    order.sort_by(|&a, &b| {
        let (ra, rb) = (scaled[a] - q[a] as f32, scaled[b] - q[b] as f32);
        rb.total_cmp(&ra).then(a.cmp(&b))
    });
    for &s in order.iter().cycle().take(INFLUENCES * 4) {
        if left <= 0 {
            break;
        }
        if w[s] > 0.0 && q[s] < 255 {
            q[s] += 1;
            left -= 1;
        }
    }
    q
}

impl WebAvatar {
    /// The layers of `rig` (built from `avatar`), its front camera and its photo camera.
    pub fn from_rig(rig: &Rig, avatar: &Avatar) -> Result<WebAvatar> {
        let anim = &rig.anim;
        let template = anim.canonical_cloud();
        let mut specs = vec![("body".to_string(), LayerKind::Body, anim.body_range())];
        if anim.garment_ranges().len() != avatar.garments.len() {
            return Err(PipelineError::Invalid(format!(
                "the rig has {} garment layers, the avatar {}",
                anim.garment_ranges().len(),
                avatar.garments.len()
            )));
        }
        for (g, r) in avatar.garments.iter().zip(anim.garment_ranges()) {
            specs.push((
                g.name.clone(),
                LayerKind::Garment {
                    category: g.description.category.clone(),
                },
                r.clone(),
            ));
        }
        let layers = specs
            .into_iter()
            .map(|(name, kind, range)| {
                let idx: Vec<usize> = range.clone().collect();
                let (joints, weights) = top_influences(anim.skin(), range.clone());
                WebLayer {
                    name,
                    kind,
                    cloud: template.subset(&idx),
                    joints,
                    weights,
                    range,
                }
            })
            .collect();
        let first = anim.frame(&rig.poses[0], None)?;
        // The camera `animate --camera front` films with, from the same first frame.
        let (centre, _) = framing(&first);
        let front_camera =
            camera_path(Some(&CameraSpec::Front), CAMERA_BASE_SIZE, anim, &first)?.camera(0, 1)?;
        Ok(WebAvatar {
            layers,
            front_camera,
            front_target: centre,
            input_camera: anim.camera.clone(),
        })
    }

    /// Total Gaussians.
    pub fn len(&self) -> usize {
        self.layers.iter().map(|l| l.cloud.len()).sum()
    }

    /// True when there are no Gaussians.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Layer `i`'s skinning as Spark's `SplatSkinning.skinData` takes it: per Gaussian 4
    /// little-endian u16, each `weight_u8 | joint << 8`, the 4 weights summing to 255.
    pub fn skin_bytes(&self, i: usize) -> Vec<u8> {
        let l = &self.layers[i];
        let mut out = Vec::with_capacity(l.joints.len() * INFLUENCES * 2);
        for (j, w) in l.joints.iter().zip(&l.weights) {
            let q = quantise_weights(w);
            for s in 0..INFLUENCES {
                let v = q[s] as u16 | ((j[s] as u16) << 8);
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out
    }
}

/// A motion as joint matrices and moved Gaussians' canonical states per frame.
#[derive(Clone, Debug)]
pub struct WebMotion {
    /// Motion name (a procedural name or the file's stem).
    pub name: String,
    /// Frames per second.
    pub fps: f32,
    /// Number of frames.
    pub frames: usize,
    /// Per frame, per joint: row-major 3x4 `[R | t]` from the canonical body to the pose.
    pub bones: Vec<[f32; 12]>,
    /// Per layer: indices (within the layer) whose canonical state changes over the motion.
    pub moved: Vec<Vec<u32>>,
    /// Per frame, per layer, per moved Gaussian: [`STATE_FLOATS`] floats.
    pub states: Vec<f32>,
    /// Whether the dynamic module drives the garments.
    pub dynamics: bool,
}

/// Where two canonical clouds differ, per Gaussian.
fn differs(a: &GaussianCloud, b: &GaussianCloud, i: usize) -> bool {
    let k3 = a.sh_k() * 3;
    a.means[i] != b.means[i]
        || a.quats[i] != b.quats[i]
        || a.log_scales[i] != b.log_scales[i]
        || a.logit_opacities[i] != b.logit_opacities[i]
        || a.sh[i * k3..i * k3 + 3] != b.sh[i * k3..i * k3 + 3]
}

/// The state floats of Gaussian `i` of `c`.
fn state_of(c: &GaussianCloud, i: usize) -> [f32; STATE_FLOATS] {
    let k3 = c.sh_k() * 3;
    let (m, q, s) = (c.means[i], c.quats[i], c.log_scales[i]);
    let dc = &c.sh[i * k3..i * k3 + 3];
    [
        m[0],
        m[1],
        m[2],
        q[0],
        q[1],
        q[2],
        q[3],
        s[0].exp(),
        s[1].exp(),
        s[2].exp(),
        sigmoid(c.logit_opacities[i]),
        SH_C0 * dc[0] + 0.5,
        SH_C0 * dc[1] + 0.5,
        SH_C0 * dc[2] + 0.5,
    ]
}

/// Most frames a motion is exported with (at 30 fps, 20 s).
pub const MAX_WEB_FRAMES: usize = 600;

impl WebMotion {
    /// The motion of `rig` (at most `max_frames` frames) against the layers of `web`.
    pub fn from_rig(
        rig: &Rig,
        web: &WebAvatar,
        name: &str,
        max_frames: usize,
    ) -> Result<WebMotion> {
        let n = rig.num_frames().min(max_frames).clamp(1, MAX_WEB_FRAMES);
        let template = rig.anim.canonical_cloud();
        let mut bones = Vec::with_capacity(n * NUM_JOINTS);
        let mut canon = Vec::with_capacity(n);
        for k in 0..n {
            let t = rig.anim.joint_transforms(&rig.poses[k])?;
            if t.len() != NUM_JOINTS {
                return Err(PipelineError::Invalid(format!(
                    "the body has {} joints, a skinning renderer takes {NUM_JOINTS}",
                    t.len()
                )));
            }
            for r in &t {
                let m = &r.rot;
                bones.push([
                    m[0], m[1], m[2], r.trans[0], m[3], m[4], m[5], r.trans[1], m[6], m[7], m[8],
                    r.trans[2],
                ]);
            }
            canon.push(rig.canonical_frame(k)?);
        }
        let moved: Vec<Vec<u32>> = web
            .layers
            .iter()
            .map(|l| {
                l.range
                    .clone()
                    .filter(|&i| canon.iter().any(|c| differs(c, template, i)))
                    .map(|i| (i - l.range.start) as u32)
                    .collect()
            })
            .collect();
        let per_frame: usize = moved.iter().map(Vec::len).sum::<usize>() * STATE_FLOATS;
        let mut states = Vec::with_capacity(per_frame * n);
        for c in &canon {
            for (l, m) in web.layers.iter().zip(&moved) {
                for &i in m {
                    states.extend_from_slice(&state_of(c, l.range.start + i as usize));
                }
            }
        }
        Ok(WebMotion {
            name: name.to_string(),
            fps: rig.fps,
            frames: n,
            bones,
            moved,
            states,
            dynamics: rig.has_dynamics(),
        })
    }

    /// The motion file: `FWM1`, u32 frames, u32 joints, u32 layers, f32 fps; per layer u32
    /// count and that many u32 indices; then per frame `joints x 12` f32 (row-major 3x4) and,
    /// per layer, `count x 14` IEEE half-precision states ([`STATE_FLOATS`]; canonical
    /// centres within a metre of the origin keep about 0.5 mm), padded to 4 bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(b"FWM1");
        for v in [self.frames, NUM_JOINTS, self.moved.len()] {
            out.extend_from_slice(&(v as u32).to_le_bytes());
        }
        out.extend_from_slice(&self.fps.to_le_bytes());
        for m in &self.moved {
            out.extend_from_slice(&(m.len() as u32).to_le_bytes());
            for i in m {
                out.extend_from_slice(&i.to_le_bytes());
            }
        }
        let per_frame: usize = self.moved.iter().map(Vec::len).sum::<usize>() * STATE_FLOATS;
        for k in 0..self.frames {
            for b in &self.bones[k * NUM_JOINTS..(k + 1) * NUM_JOINTS] {
                for v in b {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
            for v in &self.states[k * per_frame..(k + 1) * per_frame] {
                out.extend_from_slice(&half::f16::from_f32(*v).to_le_bytes());
            }
            if per_frame % 2 == 1 {
                out.extend_from_slice(&[0, 0]);
            }
        }
        out
    }
}

/// A camera as the page takes it.
pub fn camera_json(c: &Camera) -> Value {
    json!({
        "width": c.width, "height": c.height,
        "fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy,
        "viewmat": c.viewmat,
    })
}

/// The Spark settings that match the project's rasterizer (gsplat's 0.3 px dilation without
/// its opacity compensation, depth sorting): measured 32.6 dB on a 40K avatar at 256 px.
pub fn spark_settings() -> Value {
    json!({ "preBlurAmount": 0.3, "sortRadial": false })
}

/// File name of layer `i`'s PLY in a bundle.
pub fn layer_ply_name(i: usize) -> String {
    format!("layer{i}.ply")
}

/// File name of layer `i`'s skinning in a bundle.
pub fn layer_skin_name(i: usize) -> String {
    format!("layer{i}.skin")
}

/// File name of a motion in a bundle.
pub fn motion_file_name(name: &str) -> String {
    let safe: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    format!("motion-{safe}.bin")
}

/// `manifest.json`: the layers, the motion, the cameras and the renderer settings.
pub fn manifest(web: &WebAvatar, motion: &WebMotion, title: &str) -> Value {
    let layers: Vec<Value> = web
        .layers
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let (kind, category) = match &l.kind {
                LayerKind::Body => ("body", Value::Null),
                LayerKind::Garment { category } => ("garment", json!(category)),
            };
            json!({
                "name": l.name, "kind": kind, "category": category,
                "count": l.cloud.len(), "ply": layer_ply_name(i), "skin": layer_skin_name(i),
            })
        })
        .collect();
    json!({
        "format": "forwardrobe-web",
        "version": 1,
        "title": title,
        "joints": NUM_JOINTS,
        "gaussians": web.len(),
        "layers": layers,
        "motion": {
            "name": motion.name, "fps": motion.fps, "frames": motion.frames,
            "file": motion_file_name(&motion.name), "dynamics": motion.dynamics,
            "moved": motion.moved.iter().map(Vec::len).collect::<Vec<_>>(),
        },
        "cameras": {
            "base_size": CAMERA_BASE_SIZE,
            "target": web.front_target,
            "front": camera_json(&web.front_camera),
            "input": web.input_camera.as_ref().map(camera_json),
        },
        "spark": spark_settings(),
        "background": [1.0, 1.0, 1.0],
        "server": false,
        "version_tag": 0,
        "layers_tag": 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantised_weights_sum_to_255() {
        for w in [
            [1.0, 0.0, 0.0, 0.0],
            [0.5, 0.5, 0.0, 0.0],
            [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 0.0],
            [0.7, 0.1, 0.1, 0.1],
            [0.25, 0.25, 0.25, 0.25],
        ] {
            let q = quantise_weights(&w);
            assert_eq!(
                q.iter().map(|&x| x as u32).sum::<u32>(),
                255,
                "{w:?} -> {q:?}"
            );
            for s in 0..INFLUENCES {
                assert!((q[s] as f32 - w[s] * 255.0).abs() <= 1.0, "{w:?} -> {q:?}");
                if w[s] == 0.0 {
                    assert_eq!(q[s], 0, "{w:?} -> {q:?}");
                }
            }
        }
    }

    #[test]
    fn top_influences_keep_the_heaviest_four_renormalised() {
        let skin = body::SkinWeights {
            offsets: vec![0, 6, 6],
            joints: vec![3, 1, 7, 2, 9, 4],
            weights: vec![0.05, 0.4, 0.2, 0.15, 0.1, 0.1],
        };
        let (j, w) = top_influences(&skin, 0..2);
        assert_eq!(j[0], [1, 7, 2, 4]);
        let total = 0.4 + 0.2 + 0.15 + 0.1;
        for (got, want) in w[0].iter().zip([0.4, 0.2, 0.15, 0.1]) {
            assert!((got - want / total).abs() < 1e-6);
        }
        // A row without influences hangs on the root with weight 1.
        assert_eq!((j[1], w[1]), ([0; 4], [1.0, 0.0, 0.0, 0.0]));
    }
}
