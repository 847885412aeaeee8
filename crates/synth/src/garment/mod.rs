//! Garment templates: the kinds, their parameters and the canonical mesh
//! (on the subject's Da-pose body) that the simulator drives.

pub mod tights;
pub mod topology;
pub mod tube;

use crate::canonical::SubjectBody;
use crate::error::{Result, SynthError};
use body::SkinWeights;
use common::grid::PointGrid;
use serde::{Deserialize, Serialize};

/// The garment categories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GarmentKind {
    /// A skirt hanging from the waist, mini to ankle, straight to flared.
    Skirt,
    /// A strapless tube dress: a torso sleeve joined to a skirt, hanging from the chest.
    Dress,
    /// Loose trousers from the waist to the ankles.
    Trousers,
    /// Loose shorts cut above the knee.
    Shorts,
    /// A short-sleeved top from the neckline to the hips.
    Top,
}

impl GarmentKind {
    /// Every kind.
    pub const ALL: [GarmentKind; 5] = [
        GarmentKind::Skirt,
        GarmentKind::Dress,
        GarmentKind::Trousers,
        GarmentKind::Shorts,
        GarmentKind::Top,
    ];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            GarmentKind::Skirt => "skirt",
            GarmentKind::Dress => "dress",
            GarmentKind::Trousers => "trousers",
            GarmentKind::Shorts => "shorts",
            GarmentKind::Top => "top",
        }
    }

    /// The kind named `name` (case-insensitive); an unknown name is an error listing the kinds.
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(name.trim()))
            .ok_or_else(|| {
                SynthError::Invalid(format!(
                    "unknown garment type '{name}' (expected one of {})",
                    Self::ALL.map(|k| k.name()).join(", ")
                ))
            })
    }

    /// Whether the garment is one region bridging the legs (the paper's skirt-like τ).
    pub fn skirt_like(self) -> bool {
        matches!(self, GarmentKind::Skirt | GarmentKind::Dress)
    }
}

/// Shape parameters of a garment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GarmentParams {
    /// Hem position: 0 = mini (mid-thigh) to 1 = ankle (skirts, dresses).
    pub length: f32,
    /// Radius growth per metre below the hips (skirts, dresses): 0 straight, 0.6 wide.
    pub flare: f32,
    /// Offset outward from the body in metres (trousers, shorts, tops: 0.01-0.03;
    /// trousers and shorts add the cut's ease, [`tights::cut_ease`]).
    pub ease: f32,
}

/// A garment mesh in the canonical Da-pose of the subject's body.
#[derive(Debug, Clone)]
pub struct GarmentMesh {
    /// The category.
    pub kind: GarmentKind,
    /// Canonical (Da-pose) vertex positions.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles, normals pointing away from the body.
    pub faces: Vec<[u32; 3]>,
    /// Vertices attached to the skinned body (waistband, neckline, chest hem).
    pub pinned: Vec<bool>,
    /// Skinning weights of every vertex (rest space of the body model).
    pub skin: SkinWeights,
    /// Nearest canonical body-surface vertex of every garment vertex.
    pub body_vertex: Vec<u32>,
}

impl GarmentMesh {
    /// Checks sizes and indices; builders call this.
    pub fn validate(&self) -> Result<()> {
        let n = self.vertices.len();
        let bad = |m: String| Err(SynthError::Invalid(format!("garment mesh: {m}")));
        if n == 0 || self.faces.is_empty() {
            return bad("empty".into());
        }
        if self.pinned.len() != n || self.skin.num_points() != n || self.body_vertex.len() != n {
            return bad("per-vertex arrays disagree in length".into());
        }
        if self.faces.iter().flatten().any(|&v| v as usize >= n) {
            return bad("face index out of range".into());
        }
        if !self.pinned.iter().any(|&p| p) {
            return bad("no attached vertex".into());
        }
        Ok(())
    }
}

/// Builds the garment `kind` with `params` on `body`.
pub fn build_garment(
    body: &SubjectBody,
    kind: GarmentKind,
    params: &GarmentParams,
) -> Result<GarmentMesh> {
    let mut mesh = match kind {
        GarmentKind::Skirt | GarmentKind::Dress => tube::build(body, kind, params)?,
        _ => tights::build(body, kind, params)?,
    };
    rigid_attachment(&mut mesh);
    mesh.validate()?;
    Ok(mesh)
}

/// Gives the attached vertices near-rigid weights (waistbands ride the
/// pelvis and lower spine, chest and neckline hems the upper spine), so the
/// attachment ring is not stretched by the hip or shoulder influences the
/// body surface has there.
fn rigid_attachment(mesh: &mut GarmentMesh) {
    let rows: &[(u16, f32)] = match mesh.kind {
        GarmentKind::Dress | GarmentKind::Top => &[(9, 1.0)],
        _ => &[(0, 0.6), (3, 0.4)],
    };
    let mut out = SkinWeights {
        offsets: vec![0],
        joints: Vec::new(),
        weights: Vec::new(),
    };
    for v in 0..mesh.vertices.len() {
        if mesh.pinned[v] {
            for &(j, w) in rows {
                out.joints.push(j);
                out.weights.push(w);
            }
        } else {
            for (j, w) in mesh.skin.influences(v) {
                out.joints.push(j as u16);
                out.weights.push(w);
            }
        }
        out.offsets.push(out.joints.len() as u32);
    }
    mesh.skin = out;
}

/// Nearest canonical body-surface vertex of each point, and that vertex's skinning weights.
pub fn nearest_body(body: &SubjectBody, points: &[[f32; 3]]) -> (Vec<u32>, SkinWeights) {
    let verts = &body.da.vertices;
    let on_surface = index_mask(verts.len(), &body.surface);
    let grid = PointGrid::new(verts, 0.04, |i| on_surface[i]);
    let nearest: Vec<u32> = points
        .iter()
        .map(|&p| {
            let mut r = 0.08;
            loop {
                if let Some((i, _)) = grid.nearest_within(verts, p, r) {
                    break i as u32;
                }
                r *= 2.0;
                if r > 8.0 {
                    break body.surface[0];
                }
            }
        })
        .collect();
    (nearest.clone(), copy_weights(&body.model.skin, &nearest))
}

/// A mask of `n` entries, true at `indices`.
pub fn index_mask(n: usize, indices: &[u32]) -> Vec<bool> {
    let mut mask = vec![false; n];
    for &i in indices {
        if let Some(m) = mask.get_mut(i as usize) {
            *m = true;
        }
    }
    mask
}

/// The weights rows `rows` of `skin`, in order.
pub fn copy_weights(skin: &SkinWeights, rows: &[u32]) -> SkinWeights {
    let mut out = SkinWeights {
        offsets: vec![0],
        joints: Vec::new(),
        weights: Vec::new(),
    };
    for &r in rows {
        for (j, w) in skin.influences(r as usize) {
            out.joints.push(j as u16);
            out.weights.push(w);
        }
        out.offsets.push(out.joints.len() as u32);
    }
    out
}
