//! The models every step needs, loaded once: the body model, the pose network (warmed up),
//! the shipped garment-labelling weights and the shipped Garment Dynamic Module. A front end
//! (the CLI, the viewer's server, a batch job) makes one [`Models`] and passes it to each step.

use crate::Result;
use avatar::label::logistic::LogisticClassifier;
use body::BodyModel;
use dynamics::Dynamics;
use std::path::Path;
use std::sync::OnceLock;

/// The loaded models; the labelling weights and the dynamic module load on first use.
pub struct Models {
    /// The built-in body model.
    pub body: &'static BodyModel,
    classifier: OnceLock<LogisticClassifier>,
    dynamics: OnceLock<Dynamics>,
}

impl Models {
    /// The built-in body model; the pose network is loaded by [`Models::warm_up_photo`].
    pub fn load() -> Result<Models> {
        Ok(Models {
            body: body::builtin::builtin()?,
            classifier: OnceLock::new(),
            dynamics: OnceLock::new(),
        })
    }

    /// Loads and optimises the pose network now (otherwise the first photo does).
    pub fn warm_up_photo(&self) -> Result<()> {
        Ok(vision::landmarks::model::warm_up()?)
    }

    /// The shipped garment-labelling weights.
    pub fn classifier(&self) -> Result<&LogisticClassifier> {
        if let Some(c) = self.classifier.get() {
            return Ok(c);
        }
        let c = LogisticClassifier::shipped()?;
        Ok(self.classifier.get_or_init(|| c))
    }

    /// The shipped Garment Dynamic Module.
    pub fn shipped_dynamics(&self) -> Result<&Dynamics> {
        if let Some(d) = self.dynamics.get() {
            return Ok(d);
        }
        let d = Dynamics::shipped()?;
        Ok(self.dynamics.get_or_init(|| d))
    }

    /// A dynamic-module checkpoint from a file (not cached: each call reads it).
    pub fn dynamics_from(path: &Path) -> Result<Dynamics> {
        Ok(Dynamics::load(path)?)
    }
}
