//! The one body-model type every source (built-in MakeHuman body, SMPL-X `.npz`)
//! produces: template mesh, SMPL-X joint set, joint regressor, skinning weights,
//! shape blend shapes and, where the source has them, pose correctives.

pub mod macros;

use crate::error::BodyError;
use crate::joints::{JOINT_PARENTS, NUM_JOINTS};

/// Sparse per-point skinning weights in CSR layout: the influences of point `v`
/// are `joints[offsets[v]..offsets[v + 1]]` with matching `weights`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SkinWeights {
    /// `num_points + 1` offsets into `joints` / `weights`.
    pub offsets: Vec<u32>,
    /// Joint index of each influence.
    pub joints: Vec<u16>,
    /// Weight of each influence.
    pub weights: Vec<f32>,
}

impl SkinWeights {
    /// Builds sparse weights from a dense row-major `[n, num_joints]` matrix,
    /// keeping entries with `|w| > eps` (use `eps = 0.0` to keep every non-zero).
    pub fn from_dense(dense: &[f32], num_joints: usize, eps: f32) -> Self {
        let n = dense.len() / num_joints.max(1);
        let mut out = SkinWeights {
            offsets: Vec::with_capacity(n + 1),
            joints: Vec::new(),
            weights: Vec::new(),
        };
        out.offsets.push(0);
        for row in dense.chunks_exact(num_joints) {
            for (j, &w) in row.iter().enumerate() {
                if w.abs() > eps {
                    out.joints.push(j as u16);
                    out.weights.push(w);
                }
            }
            out.offsets.push(out.joints.len() as u32);
        }
        out
    }

    /// Number of points.
    pub fn num_points(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The (joint, weight) influences of point `v`.
    pub fn influences(&self, v: usize) -> impl Iterator<Item = (usize, f32)> + '_ {
        let (a, b) = (self.offsets[v] as usize, self.offsets[v + 1] as usize);
        self.joints[a..b]
            .iter()
            .zip(&self.weights[a..b])
            .map(|(&j, &w)| (j as usize, w))
    }

    /// Dense row-major `[num_points, num_joints]` copy.
    pub fn to_dense(&self, num_joints: usize) -> Vec<f32> {
        let mut d = vec![0.0; self.num_points() * num_joints];
        for v in 0..self.num_points() {
            for (j, w) in self.influences(v) {
                d[v * num_joints + j] += w;
            }
        }
        d
    }
}

/// Sparse linear joint regressor in CSR layout over joints: joint `j` is
/// `sum_k weights[k] * vertex[vertices[k]]` for `k in offsets[j]..offsets[j+1]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointRegressor {
    /// `num_joints + 1` offsets.
    pub offsets: Vec<u32>,
    /// Vertex index of each term.
    pub vertices: Vec<u32>,
    /// Weight of each term.
    pub weights: Vec<f32>,
}

impl JointRegressor {
    /// Builds a sparse regressor from a dense row-major `[num_joints, num_vertices]` matrix.
    pub fn from_dense(dense: &[f64], num_vertices: usize) -> Self {
        let mut out = JointRegressor {
            offsets: vec![0],
            ..Default::default()
        };
        for row in dense.chunks_exact(num_vertices) {
            for (v, &w) in row.iter().enumerate() {
                if w != 0.0 {
                    out.vertices.push(v as u32);
                    out.weights.push(w as f32);
                }
            }
            out.offsets.push(out.vertices.len() as u32);
        }
        out
    }

    /// Number of joints regressed.
    pub fn num_joints(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Joint positions of a mesh (accumulated in f64 for accuracy).
    pub fn regress(&self, vertices: &[[f32; 3]]) -> Vec<[f32; 3]> {
        (0..self.num_joints())
            .map(|j| {
                let (a, b) = (self.offsets[j] as usize, self.offsets[j + 1] as usize);
                let mut acc = [0.0f64; 3];
                for k in a..b {
                    let p = vertices[self.vertices[k] as usize];
                    let w = self.weights[k] as f64;
                    for c in 0..3 {
                        acc[c] += w * p[c] as f64;
                    }
                }
                [acc[0] as f32, acc[1] as f32, acc[2] as f32]
            })
            .collect()
    }
}

/// Linear blend shapes stored coefficient-major: delta `k` is
/// `deltas[k * num_vertices * 3 .. (k + 1) * num_vertices * 3]` (x, y, z per vertex).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BlendShapes {
    /// Number of shapes.
    pub count: usize,
    /// Number of vertices each shape displaces.
    pub num_vertices: usize,
    /// The deltas, `count * num_vertices * 3` floats.
    pub deltas: Vec<f32>,
}

impl BlendShapes {
    /// Adds `sum_k coeffs[k] * delta_k` to `vertices` (extra coefficients are an error).
    pub fn apply(&self, coeffs: &[f32], vertices: &mut [[f32; 3]]) -> Result<(), BodyError> {
        if coeffs.len() > self.count {
            return Err(BodyError::Invalid(format!(
                "{} blend coefficients given, the model has {}",
                coeffs.len(),
                self.count
            )));
        }
        let n3 = self.num_vertices * 3;
        let flat = vertices.as_flattened_mut();
        for (k, &c) in coeffs.iter().enumerate() {
            if c == 0.0 {
                continue;
            }
            let d = &self.deltas[k * n3..(k + 1) * n3];
            for (x, dx) in flat.iter_mut().zip(d) {
                *x += c * dx;
            }
        }
        Ok(())
    }
}

/// MakeHuman macro sliders, each in `[0, 1]` as in MakeHuman (0.5 is average).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MacroSliders {
    /// 0 female, 1 male.
    pub gender: f32,
    /// 0 baby (1 year), 0.1875 child (11), 0.5 young (25), 1 old (90).
    pub age: f32,
    /// Muscularity.
    pub muscle: f32,
    /// Body mass.
    pub weight: f32,
    /// Height.
    pub height: f32,
    /// Body proportions (0 uncommon, 1 ideal).
    pub proportions: f32,
}

impl MacroSliders {
    /// The sliders by name, in declaration order.
    pub fn named(&self) -> [(&'static str, f32); 6] {
        [
            ("gender", self.gender),
            ("age", self.age),
            ("muscle", self.muscle),
            ("weight", self.weight),
            ("height", self.height),
            ("proportions", self.proportions),
        ]
    }

    /// Refuses a slider outside MakeHuman's `[0, 1]`, naming it.
    pub fn validate(&self) -> Result<(), BodyError> {
        match self
            .named()
            .into_iter()
            .find(|(_, v)| !(0.0..=1.0).contains(v))
        {
            Some((name, v)) => Err(BodyError::Invalid(format!(
                "shape slider {name} = {v} is outside [0, 1]"
            ))),
            None => Ok(()),
        }
    }
}

/// The largest SMPL-X shape or expression coefficient accepted: the coefficients are in
/// standard deviations of the training bodies, and beyond 10 the mesh folds through itself.
pub const MAX_BETA: f32 = 10.0;

impl Default for MacroSliders {
    fn default() -> Self {
        MacroSliders {
            gender: 0.5,
            age: 0.5,
            muscle: 0.5,
            weight: 0.5,
            height: 0.5,
            proportions: 0.5,
        }
    }
}

/// Body shape parameters, in whichever space the model understands.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum ShapeParams {
    /// The template itself.
    #[default]
    Neutral,
    /// SMPL-X-style linear coefficients.
    Betas {
        /// Shape coefficients.
        betas: Vec<f32>,
        /// Expression coefficients.
        expression: Vec<f32>,
    },
    /// MakeHuman macro sliders (built-in model).
    Macro(MacroSliders),
}

/// How a model turns [`ShapeParams`] into blend-shape coefficients.
#[derive(Debug, Clone, PartialEq)]
pub enum ShapeKind {
    /// SMPL-X: `shape_dirs` columns are `num_betas` shape then `num_expression` expression.
    Linear {
        /// Shape columns.
        num_betas: usize,
        /// Expression columns after the shape columns.
        num_expression: usize,
    },
    /// Built-in body: coefficients from macro sliders by MakeHuman's blending rules.
    Macro(macros::MacroBlend),
}

/// A named sub-mesh sharing the model's vertex array (e.g. `helper-skirt`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshPart {
    /// Part name.
    pub name: String,
    /// Triangles indexing the model's vertex array.
    pub faces: Vec<[u32; 3]>,
}

/// A body model with the 55-joint SMPL-X skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModel {
    /// Identifier written into assets made with this model (e.g. `builtin-makehuman-v1`).
    pub id: String,
    /// Rest-pose (T-pose) template vertices, metres, y up.
    pub template: Vec<[f32; 3]>,
    /// Body surface triangles.
    pub faces: Vec<[u32; 3]>,
    /// Further named sub-meshes over the same vertices (garment templates).
    pub parts: Vec<MeshPart>,
    /// Joint parents (SMPL-X order, -1 for the root).
    pub parents: Vec<i32>,
    /// Joint regressor (55 rows).
    pub regressor: JointRegressor,
    /// Skinning weights of every template vertex.
    pub skin: SkinWeights,
    /// Shape (and expression) blend shapes.
    pub shape_dirs: BlendShapes,
    /// How shape parameters map to `shape_dirs` coefficients.
    pub shape_kind: ShapeKind,
    /// Pose correctives (486 = 54 x 9 columns) where the source has them.
    pub pose_dirs: Option<BlendShapes>,
}

impl BodyModel {
    /// Number of template vertices.
    pub fn num_vertices(&self) -> usize {
        self.template.len()
    }

    /// Number of joints (55).
    pub fn num_joints(&self) -> usize {
        self.parents.len()
    }

    /// The named sub-mesh `name`, if present.
    pub fn part(&self, name: &str) -> Option<&MeshPart> {
        self.parts.iter().find(|p| p.name == name)
    }

    /// Blend-shape coefficients for `shape`.
    pub fn shape_coefficients(&self, shape: &ShapeParams) -> Result<Vec<f32>, BodyError> {
        match (&self.shape_kind, shape) {
            (_, ShapeParams::Neutral) => Ok(match &self.shape_kind {
                ShapeKind::Macro(m) => m.coefficients(&MacroSliders::default()),
                ShapeKind::Linear { .. } => Vec::new(),
            }),
            (
                ShapeKind::Linear {
                    num_betas,
                    num_expression,
                },
                ShapeParams::Betas { betas, expression },
            ) => {
                if betas.len() > *num_betas || expression.len() > *num_expression {
                    return Err(BodyError::Invalid(format!(
                        "model has {num_betas} betas and {num_expression} expression coefficients, got {} and {}",
                        betas.len(),
                        expression.len()
                    )));
                }
                if let Some((k, b)) = betas
                    .iter()
                    .chain(expression)
                    .enumerate()
                    .find(|(_, b)| !(-MAX_BETA..=MAX_BETA).contains(*b))
                {
                    return Err(BodyError::Invalid(format!(
                        "shape coefficient {k} = {b} is outside [-{MAX_BETA}, {MAX_BETA}]"
                    )));
                }
                let mut c = vec![0.0; num_betas + num_expression];
                c[..betas.len()].copy_from_slice(betas);
                c[*num_betas..num_betas + expression.len()].copy_from_slice(expression);
                Ok(c)
            }
            (ShapeKind::Macro(m), ShapeParams::Macro(s)) => {
                s.validate()?;
                Ok(m.coefficients(s))
            }
            (ShapeKind::Macro(_), ShapeParams::Betas { .. }) => Err(BodyError::Invalid(
                "the built-in body takes macro sliders, not SMPL-X betas".into(),
            )),
            (ShapeKind::Linear { .. }, ShapeParams::Macro(_)) => Err(BodyError::Invalid(
                "an SMPL-X model takes betas, not MakeHuman macro sliders".into(),
            )),
        }
    }

    /// Template with shape blend shapes applied (rest pose).
    pub fn shaped_template(&self, shape: &ShapeParams) -> Result<Vec<[f32; 3]>, BodyError> {
        let coeffs = self.shape_coefficients(shape)?;
        let mut v = self.template.clone();
        self.shape_dirs.apply(&coeffs, &mut v)?;
        Ok(v)
    }

    /// Checks internal consistency (sizes, joint set, weights); loaders call this.
    pub fn validate(&self) -> Result<(), BodyError> {
        let n = self.num_vertices();
        let bad = |m: String| Err(BodyError::Invalid(format!("body model {}: {m}", self.id)));
        if self.parents.as_slice() != JOINT_PARENTS.as_slice() {
            return bad(format!(
                "joint parents are not the {NUM_JOINTS} SMPL-X parents"
            ));
        }
        if self.regressor.num_joints() != NUM_JOINTS {
            return bad(format!(
                "regressor has {} rows",
                self.regressor.num_joints()
            ));
        }
        if self.regressor.vertices.iter().any(|&v| v as usize >= n) {
            return bad("regressor indexes a vertex out of range".into());
        }
        if self.skin.num_points() != n {
            return bad(format!(
                "{} skinning rows for {n} vertices",
                self.skin.num_points()
            ));
        }
        if self.skin.joints.iter().any(|&j| j as usize >= NUM_JOINTS) {
            return bad("skinning weight on a joint out of range".into());
        }
        let all_faces = self
            .faces
            .iter()
            .chain(self.parts.iter().flat_map(|p| &p.faces));
        if all_faces.flatten().any(|&i| i as usize >= n) {
            return bad("a face indexes a vertex out of range".into());
        }
        if self.shape_dirs.count > 0 && self.shape_dirs.num_vertices != n {
            return bad("shape blend shapes cover a different vertex count".into());
        }
        if let Some(p) = &self.pose_dirs {
            if p.num_vertices != n || p.count != (NUM_JOINTS - 1) * 9 {
                return bad(format!(
                    "pose correctives are {} x {} vertices",
                    p.count, p.num_vertices
                ));
            }
        }
        if self.template.iter().flatten().any(|x| !x.is_finite()) {
            return bad("template has non-finite coordinates".into());
        }
        Ok(())
    }
}
