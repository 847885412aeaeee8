//! The avatar file (`.fwr`) and the garment asset A^g = ({G^g_i}, tau) (Eq. 5-6): safetensors
//! with a JSON header (format, version, body model id, shape, tau, theta_0, camera, counts) and
//! one tensor group per Gaussian layer. Loading validates everything against the body model
//! and fails with the file name and the problem.

pub mod continuity_record;
mod tensors;

pub use continuity_record::{ContinuityOptions, ContinuityRecord};
use std::collections::HashMap;
use std::path::Path;

use body::{BodyModel, Pose};
use render::Camera;
use safetensors::SafeTensors;
use serde::{Deserialize, Serialize};
use vision::describe::GarmentDescription;

use crate::canonical::ShapeJson;
use crate::error::{AvatarError, Result};
use crate::gaussians::AvatarGaussians;

/// Format version this code writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// `format` value of an avatar file.
pub const AVATAR_FORMAT: &str = "forwardrobe.avatar";
/// `format` value of a garment asset file.
pub const GARMENT_FORMAT: &str = "forwardrobe.garment";
/// Safetensors metadata key holding the JSON header.
pub const HEADER_KEY: &str = "forwardrobe";

/// A garment asset: its Gaussians (anchors, garment offsets, base SH, skinning, z_i slot), its
/// description tau and a reference to its dynamic module.
#[derive(Clone, Debug, PartialEq)]
pub struct GarmentAsset {
    /// Layer name (unique within an avatar, e.g. `garment0`).
    pub name: String,
    /// The garment Gaussians G^g.
    pub gaussians: AvatarGaussians,
    /// The structured description tau.
    pub description: GarmentDescription,
    /// Reference (path or id) of the Garment Dynamic Module checkpoint, once trained.
    pub dynamics: Option<String>,
    /// What the continuity initialisation (Eq. 6-9) did, `None` until it has run.
    pub continuity: Option<ContinuityRecord>,
}

/// A garment-aware avatar: body layer G^b, garment assets, and the photo pose and camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Avatar {
    /// Id of the body model the anchors refer to.
    pub body_model: String,
    /// Body shape the avatar was made in.
    pub shape: ShapeJson,
    /// The photo's pose theta_0.
    pub pose0: Pose,
    /// The photo's camera.
    pub camera: Option<Camera>,
    /// The body layer G^b.
    pub body: AvatarGaussians,
    /// The garment assets.
    pub garments: Vec<GarmentAsset>,
}

/// One layer in the header.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LayerHeader {
    /// Tensor-name prefix.
    pub name: String,
    /// `body` or `garment`.
    pub kind: String,
    /// Number of Gaussians.
    pub count: usize,
    /// SH degree.
    pub sh_degree: u32,
    /// Length of z_i (0 = empty slot).
    pub feature_dim: usize,
    /// Garment description (garment layers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tau: Option<serde_json::Value>,
    /// Dynamic module reference (garment layers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<String>,
    /// Continuity initialisation record (garment layers, once it has run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continuity: Option<ContinuityRecord>,
}

/// theta_0 in the header.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PoseHeader {
    /// 165 numbers, axis-angle per SMPL-X joint.
    pub full_pose: Vec<f32>,
    /// Root translation.
    pub translation: [f32; 3],
}

/// The JSON header of an avatar or garment file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Header {
    /// [`AVATAR_FORMAT`] or [`GARMENT_FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub version: u32,
    /// Body model id the anchors refer to.
    pub body_model: String,
    /// Number of faces of that model (a cheap second check).
    pub body_faces: usize,
    /// Shape used.
    pub shape: ShapeJson,
    /// Always `metres`.
    pub units: String,
    /// Always `da-pose`.
    pub canonical_pose: String,
    /// theta_0 (avatar files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta0: Option<PoseHeader>,
    /// The photo's camera as DESIGN.md camera JSON (avatar files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<serde_json::Value>,
    /// The layers.
    pub layers: Vec<LayerHeader>,
    /// Checksum of every tensor's data ([`common::files::tensors_checksum`]), verified on load;
    /// files written before it existed have none and load unchecked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checksum: Option<String>,
}

fn garment_layer(g: &GarmentAsset) -> LayerHeader {
    LayerHeader {
        name: g.name.clone(),
        kind: "garment".into(),
        count: g.gaussians.len(),
        sh_degree: g.gaussians.sh_degree,
        feature_dim: g.gaussians.feature_dim,
        tau: serde_json::to_value(&g.description).ok(),
        dynamics: g.dynamics.clone(),
        continuity: g.continuity.clone(),
    }
}

fn encode(header: &Header, layers: &[(&str, &AvatarGaussians)]) -> Result<Vec<u8>> {
    let mut t = Vec::new();
    for (name, g) in layers {
        g.validate()
            .map_err(|e| AvatarError::Invalid(format!("layer {name}: {e}")))?;
        tensors::layer_tensors(name, g, &mut t);
    }
    let blocks: Vec<(String, &[u8])> = t.iter().map(|(k, v)| (k.clone(), &v.bytes[..])).collect();
    let header = Header {
        checksum: Some(common::files::tensors_checksum(&blocks)),
        ..header.clone()
    };
    let json =
        serde_json::to_string(&header).map_err(|e| AvatarError::Invalid(format!("header: {e}")))?;
    let meta = HashMap::from([(HEADER_KEY.to_string(), json)]);
    tensors::serialize(&t, meta).map_err(AvatarError::Invalid)
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    render::write_atomic(path, bytes).map_err(AvatarError::from)
}

/// Largest `.fwr` / `.fwg` read, bytes (4M Gaussians of SH degree 3 with their features).
pub const MAX_ASSET_BYTES: u64 = 4 << 30;

fn read(path: &Path) -> Result<Vec<u8>> {
    common::files::read_regular(path, MAX_ASSET_BYTES).map_err(|e| AvatarError::io(path, e))
}

fn base_header(format: &str, model: &BodyModel, shape: &ShapeJson) -> Header {
    Header {
        format: format.into(),
        version: FORMAT_VERSION,
        body_model: model.id.clone(),
        body_faces: model.faces.len(),
        shape: shape.clone(),
        units: "metres".into(),
        canonical_pose: "da-pose".into(),
        theta0: None,
        camera: None,
        layers: Vec::new(),
        checksum: None,
    }
}

/// Parses the header and checks format, version and body model.
fn open<'a>(
    path: &Path,
    bytes: &'a [u8],
    format: &str,
    model: &BodyModel,
) -> Result<(Header, SafeTensors<'a>)> {
    let bad = |m: String| AvatarError::format(path, m);
    let st = SafeTensors::deserialize(bytes)
        .map_err(|e| bad(format!("not a safetensors file ({e})")))?;
    let (_, meta) = SafeTensors::read_metadata(bytes)
        .map_err(|e| bad(format!("not a safetensors file ({e})")))?;
    let json = meta
        .metadata()
        .as_ref()
        .and_then(|m| m.get(HEADER_KEY))
        .ok_or_else(|| {
            bad(format!(
                "no \"{HEADER_KEY}\" header: not a Forwardrobe file"
            ))
        })?;
    let h: Header = serde_json::from_str(json).map_err(|e| bad(format!("header JSON: {e}")))?;
    if let Some(stored) = &h.checksum {
        let views = st.tensors();
        let blocks: Vec<(String, &[u8])> =
            views.iter().map(|(k, v)| (k.clone(), v.data())).collect();
        common::files::verify_tensors_checksum(&blocks, stored).map_err(bad)?;
    }
    if h.format != format {
        return Err(bad(format!(
            "format is {:?}, expected {format:?}",
            h.format
        )));
    }
    if h.version != FORMAT_VERSION {
        return Err(bad(format!(
            "format version {}, this build reads version {FORMAT_VERSION}",
            h.version
        )));
    }
    if h.body_model != model.id || h.body_faces != model.faces.len() {
        return Err(bad(format!(
            "made for body model {:?} ({} faces), but the loaded model is {:?} ({} faces)",
            h.body_model,
            h.body_faces,
            model.id,
            model.faces.len()
        )));
    }
    if h.units != "metres" || h.canonical_pose != "da-pose" {
        return Err(bad(format!(
            "units {:?} / canonical pose {:?}, expected \"metres\" / \"da-pose\"",
            h.units, h.canonical_pose
        )));
    }
    if !h.shape.is_finite() {
        return Err(bad("shape holds NaN or infinite values".into()));
    }
    model
        .shape_coefficients(&h.shape.to_params())
        .map_err(|e| bad(format!("shape does not fit the body model: {e}")))?;
    Ok((h, st))
}

/// Reads and validates one layer: tensors, sizes, finiteness, anchors and skin joints.
fn load_layer(
    path: &Path,
    st: &SafeTensors,
    l: &LayerHeader,
    model: &BodyModel,
) -> Result<AvatarGaussians> {
    let bad = |m: String| AvatarError::format(path, format!("layer {}: {m}", l.name));
    let g = tensors::read_layer(st, &l.name, l.count, l.sh_degree, l.feature_dim).map_err(bad)?;
    g.validate().map_err(bad)?;
    let nf = model.faces.len() as u32;
    if let Some(i) = g.anchor_face.iter().position(|&f| f >= nf) {
        return Err(bad(format!(
            "Gaussian {i} is anchored on face {}, the body model has {nf}",
            g.anchor_face[i]
        )));
    }
    if let Some(i) = g
        .anchor_bary
        .iter()
        .position(|b| b.iter().any(|&x| x < -1e-3) || (b.iter().sum::<f32>() - 1.0).abs() > 1e-3)
    {
        return Err(bad(format!(
            "Gaussian {i} has barycentrics {:?} (expected non-negative, sum 1)",
            g.anchor_bary[i]
        )));
    }
    let nj = model.num_joints() as u16;
    if g.skin.joints.iter().any(|&j| j >= nj) {
        return Err(bad(format!("a skinning weight refers to a joint >= {nj}")));
    }
    Ok(g)
}

fn load_garment_layer(
    path: &Path,
    st: &SafeTensors,
    l: &LayerHeader,
    model: &BodyModel,
) -> Result<GarmentAsset> {
    let gaussians = load_layer(path, st, l, model)?;
    let tau = l.tau.as_ref().ok_or_else(|| {
        AvatarError::format(path, format!("layer {}: garment layer without tau", l.name))
    })?;
    let description = GarmentDescription::from_json_value(tau, "file").map_err(|e| {
        AvatarError::format(path, format!("layer {}: garment description: {e}", l.name))
    })?;
    Ok(GarmentAsset {
        name: l.name.clone(),
        gaussians,
        description,
        dynamics: l.dynamics.clone(),
        continuity: l.continuity.clone(),
    })
}

impl GarmentAsset {
    /// The asset file bytes for `model` and `shape`.
    pub fn to_bytes(&self, model: &BodyModel, shape: &ShapeJson) -> Result<Vec<u8>> {
        let mut h = base_header(GARMENT_FORMAT, model, shape);
        h.layers.push(garment_layer(self));
        encode(&h, &[(&self.name, &self.gaussians)])
    }

    /// Writes the asset atomically.
    pub fn save(&self, path: &Path, model: &BodyModel, shape: &ShapeJson) -> Result<()> {
        write(path, &self.to_bytes(model, shape)?)
    }

    /// Reads and validates an asset file made for `model`; returns it and the shape it was made in.
    pub fn load(path: &Path, model: &BodyModel) -> Result<(GarmentAsset, ShapeJson)> {
        let bytes = read(path)?;
        Self::from_bytes(path, &bytes, model)
    }

    /// As [`GarmentAsset::load`] from bytes (`path` names the source in errors).
    pub fn from_bytes(
        path: &Path,
        bytes: &[u8],
        model: &BodyModel,
    ) -> Result<(GarmentAsset, ShapeJson)> {
        let (h, st) = open(path, bytes, GARMENT_FORMAT, model)?;
        if h.layers.len() != 1 || h.layers[0].kind != "garment" {
            return Err(AvatarError::format(
                path,
                format!(
                    "a garment file holds exactly one garment layer, found {}",
                    h.layers.len()
                ),
            ));
        }
        check_tensor_count(path, &st, &h)?;
        Ok((load_garment_layer(path, &st, &h.layers[0], model)?, h.shape))
    }
}

fn check_tensor_count(path: &Path, st: &SafeTensors, h: &Header) -> Result<()> {
    let want: usize = h
        .layers
        .iter()
        .map(|l| 10 + (l.feature_dim > 0) as usize)
        .sum();
    if st.len() != want {
        return Err(AvatarError::format(
            path,
            format!("{} tensors, the header's layers need {want}", st.len()),
        ));
    }
    Ok(())
}

impl Avatar {
    /// Total Gaussians over all layers.
    pub fn total(&self) -> usize {
        self.body.len()
            + self
                .garments
                .iter()
                .map(|g| g.gaussians.len())
                .sum::<usize>()
    }

    /// The header of this avatar for `model`.
    pub fn header(&self, model: &BodyModel) -> Header {
        let mut h = base_header(AVATAR_FORMAT, model, &self.shape);
        h.theta0 = Some(PoseHeader {
            full_pose: self.pose0.full_pose(),
            translation: self.pose0.translation,
        });
        h.camera = self
            .camera
            .as_ref()
            .and_then(|c| serde_json::from_str(&c.to_json_string()).ok());
        h.layers.push(LayerHeader {
            name: "body".into(),
            kind: "body".into(),
            count: self.body.len(),
            sh_degree: self.body.sh_degree,
            feature_dim: self.body.feature_dim,
            tau: None,
            dynamics: None,
            continuity: None,
        });
        h.layers.extend(self.garments.iter().map(garment_layer));
        h
    }

    /// The `.fwr` bytes; `model` must be the one the anchors refer to.
    pub fn to_bytes(&self, model: &BodyModel) -> Result<Vec<u8>> {
        if model.id != self.body_model {
            return Err(AvatarError::Invalid(format!(
                "avatar made for body model {:?}, saving with {:?}",
                self.body_model, model.id
            )));
        }
        let mut names = vec!["body"];
        for g in &self.garments {
            if names.contains(&g.name.as_str()) || g.name.is_empty() || g.name.contains('.') {
                return Err(AvatarError::Invalid(format!(
                    "garment layer name {:?} is empty, has a dot or is used twice",
                    g.name
                )));
            }
            names.push(&g.name);
        }
        let mut layers: Vec<(&str, &AvatarGaussians)> = vec![("body", &self.body)];
        layers.extend(
            self.garments
                .iter()
                .map(|g| (g.name.as_str(), &g.gaussians)),
        );
        encode(&self.header(model), &layers)
    }

    /// Writes the avatar atomically.
    pub fn save(&self, path: &Path, model: &BodyModel) -> Result<()> {
        write(path, &self.to_bytes(model)?)
    }

    /// Reads and validates an avatar file made for `model`.
    pub fn load(path: &Path, model: &BodyModel) -> Result<Avatar> {
        let bytes = read(path)?;
        Self::from_bytes(path, &bytes, model)
    }

    /// As [`Avatar::load`] from bytes (`path` names the source in errors).
    pub fn from_bytes(path: &Path, bytes: &[u8], model: &BodyModel) -> Result<Avatar> {
        let (h, st) = open(path, bytes, AVATAR_FORMAT, model)?;
        let bad = |m: String| AvatarError::format(path, m);
        check_tensor_count(path, &st, &h)?;
        let t0 = h
            .theta0
            .as_ref()
            .ok_or_else(|| bad("no theta0 in the header".into()))?;
        let pose0 = Pose::from_full_pose(&t0.full_pose, t0.translation)
            .map_err(|e| bad(format!("theta0: {e}")))?;
        let camera = match &h.camera {
            None => None,
            Some(v) => Some(
                Camera::from_json_str(&v.to_string(), path)
                    .map_err(|e| bad(format!("camera: {e}")))?,
            ),
        };
        let Some((first, rest)) = h.layers.split_first() else {
            return Err(bad("no layers".into()));
        };
        if first.kind != "body" || first.name != "body" {
            return Err(bad(format!(
                "the first layer must be the body layer, found {:?} ({})",
                first.name, first.kind
            )));
        }
        let body = load_layer(path, &st, first, model)?;
        let mut garments = Vec::new();
        for l in rest {
            if l.kind != "garment" {
                return Err(bad(format!(
                    "layer {}: kind {:?}, expected \"garment\"",
                    l.name, l.kind
                )));
            }
            garments.push(load_garment_layer(path, &st, l, model)?);
        }
        Ok(Avatar {
            body_model: h.body_model,
            shape: h.shape,
            pose0,
            camera,
            body,
            garments,
        })
    }
}
