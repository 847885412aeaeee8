//! MakeHuman macro-slider blending: from six sliders to per-target weights.

use crate::model::MacroSliders;

/// The macro targets of the built-in model and how sliders weight them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MacroBlend {
    /// Target names in the order of the model's `shape_dirs`.
    pub targets: Vec<String>,
}

impl MacroBlend {
    /// Weight of every target for `sliders`, in `targets` order.
    pub fn coefficients(&self, _sliders: &MacroSliders) -> Vec<f32> {
        vec![0.0; self.targets.len()]
    }
}
