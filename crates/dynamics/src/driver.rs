//! The garment driver: the Garment Dynamic Module attached to one animator. Attaching applies
//! the module's skinning adapter (Eq. 14) to the animator's garment weights and caches the
//! asset's time-independent part; then each frame's residual comes from the motion window
//! around it. Training, evaluation, `animate`, `export-ply` and the benches all drive garments
//! through this one type.

use crate::{AssetFeatures, Dynamics, MotionWindow, Prepared, Result, SemanticCode};
use avatar::{Animator, GarmentResidual};
use body::Pose;
use vision::describe::GarmentDescription;

/// The dynamic module driving one animator's garments.
pub struct GarmentDriver<'d> {
    dynamics: &'d Dynamics,
    prepared: Prepared,
    semantic: SemanticCode,
    hold_gain: bool,
}

impl<'d> GarmentDriver<'d> {
    /// Attaches `dynamics` to `anim`, whose garment is described by `description`: the asset
    /// features are taken as the animator has them (before adaptation, as in training), the
    /// garment weights are replaced by the adapted ones and the features are prepared once.
    pub fn attach(
        dynamics: &'d Dynamics,
        anim: &mut Animator,
        description: &GarmentDescription,
    ) -> Result<Self> {
        let features = AssetFeatures::from_animator(anim)?;
        anim.set_garment_skin(dynamics.adapted_skin(&features)?)?;
        let prepared = dynamics.prepare(&features, None)?;
        Ok(GarmentDriver {
            dynamics,
            prepared,
            semantic: SemanticCode::from_description(description),
            hold_gain: false,
        })
    }

    /// The same driver with the shading gain held at 1 (the "w/o shading" evaluation row).
    pub fn holding_gain(mut self) -> Self {
        self.hold_gain = true;
        self
    }

    /// The module driving.
    pub fn dynamics(&self) -> &Dynamics {
        self.dynamics
    }

    /// The garment residual at frame `k` of `poses` (sampled at `fps`).
    pub fn residual(&self, poses: &[Pose], k: usize, fps: f32) -> Result<GarmentResidual> {
        let w = MotionWindow::new(poses, k, fps, self.dynamics.config())?;
        let mut r = self
            .dynamics
            .residual_prepared(&self.prepared, &w, &self.semantic)?;
        if self.hold_gain {
            r.shading_gain.iter_mut().for_each(|g| *g = 1.0);
        }
        Ok(r)
    }
}
