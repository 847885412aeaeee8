//! Rest joints and marker positions of the body at a few height-slider
//! values, linearly interpolated: the fitter's shape model (a full shape
//! evaluation per step would be far too slow).

use super::kin::NUM_FIT_JOINTS;
use super::markers::{rest_position, MarkerDef};
use crate::error::VisionError;
use body::{BodyModel, MacroSliders, ShapeParams};

/// Height-slider values the grid is built at.
pub const HEIGHTS: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];

/// Rest skeleton and marker points at one shape.
#[derive(Debug, Clone)]
pub struct RestShape {
    /// Rest joints of the fitted joints.
    pub joints: [[f64; 3]; NUM_FIT_JOINTS],
    /// Rest positions of the markers (in `MarkerDef` order).
    pub markers: Vec<[f64; 3]>,
    /// Standing height (top of head to soles) in metres.
    pub stature: f64,
}

/// [`RestShape`]s at [`HEIGHTS`] for fixed other sliders.
#[derive(Debug, Clone)]
pub struct ShapeGrid {
    /// One rest shape per grid height.
    pub shapes: Vec<RestShape>,
}

/// The rest shape of `model` at `sliders`.
pub fn rest_shape(
    model: &BodyModel,
    sliders: &MacroSliders,
    defs: &[MarkerDef],
) -> Result<RestShape, VisionError> {
    let shaped = model.shape(&ShapeParams::Macro(*sliders))?;
    let (lo, hi) = shaped
        .vertices
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[1]), hi.max(p[1]))
        });
    let stature = (hi - lo) as f64;
    let mut joints = [[0.0; 3]; NUM_FIT_JOINTS];
    for (j, o) in joints.iter_mut().enumerate() {
        *o = shaped.joints[j].map(|x| x as f64);
    }
    let markers = defs
        .iter()
        .map(|d| rest_position(d, &shaped.vertices, &shaped.joints, stature / 1.66))
        .collect();
    Ok(RestShape {
        joints,
        markers,
        stature,
    })
}

impl ShapeGrid {
    /// Builds the grid (one full shape evaluation per height value).
    pub fn new(
        model: &BodyModel,
        base: &MacroSliders,
        defs: &[MarkerDef],
    ) -> Result<ShapeGrid, VisionError> {
        let shapes = HEIGHTS
            .iter()
            .map(|&h| {
                let s = MacroSliders {
                    height: h as f32,
                    ..*base
                };
                rest_shape(model, &s, defs)
            })
            .collect::<Result<_, _>>()?;
        Ok(ShapeGrid { shapes })
    }

    /// The rest shape at height slider `h` (clamped to [0, 1]).
    pub fn at(&self, h: f64) -> RestShape {
        let h = h.clamp(0.0, 1.0);
        let n = HEIGHTS.len() - 1;
        let k = ((h * n as f64).floor() as usize).min(n - 1);
        let t = (h - HEIGHTS[k]) / (HEIGHTS[k + 1] - HEIGHTS[k]);
        let (a, b) = (&self.shapes[k], &self.shapes[k + 1]);
        let lerp = |x: [f64; 3], y: [f64; 3]| {
            [
                x[0] + t * (y[0] - x[0]),
                x[1] + t * (y[1] - x[1]),
                x[2] + t * (y[2] - x[2]),
            ]
        };
        let mut joints = [[0.0; 3]; NUM_FIT_JOINTS];
        for (j, o) in joints.iter_mut().enumerate() {
            *o = lerp(a.joints[j], b.joints[j]);
        }
        RestShape {
            joints,
            markers: a
                .markers
                .iter()
                .zip(&b.markers)
                .map(|(&x, &y)| lerp(x, y))
                .collect(),
            stature: a.stature + t * (b.stature - a.stature),
        }
    }
}
