//! What the garment continuity initialisation (the `continuity` module) ran with and did,
//! as stored in a garment's header.

use serde::{Deserialize, Serialize};

/// Which continuity steps to run (ablation switches; both on by default).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ContinuityOptions {
    /// Seam closing (Eq. 6-7) for skirt-like garments.
    pub seam_closing: bool,
    /// Skinning re-query from the diffused field (Eq. 9) for skirt-like garments.
    pub skin_requery: bool,
}

impl ContinuityOptions {
    /// Both steps (the paper's method).
    pub const ALL: ContinuityOptions = ContinuityOptions {
        seam_closing: true,
        skin_requery: true,
    };
    /// Neither step ("w/o continuity init").
    pub const NONE: ContinuityOptions = ContinuityOptions {
        seam_closing: false,
        skin_requery: false,
    };
}

impl Default for ContinuityOptions {
    fn default() -> Self {
        Self::ALL
    }
}

/// What the continuity initialisation did to one garment (stored in the asset header).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContinuityRecord {
    /// The switches it ran with.
    pub options: ContinuityOptions,
    /// Whether the garment was skirt-like (tau) when it ran.
    pub skirt_like: bool,
    /// Seam closing was applied (skirt-like and switched on).
    pub seam_closed: bool,
    /// Skinning weights were re-queried (skirt-like and switched on).
    pub skin_requeried: bool,
    /// Garment Gaussians that seam closing moved (gamma > 0).
    pub moved: usize,
    /// Largest seam-closing displacement in metres.
    pub max_shift: f32,
    /// Bridging copies the closing added (Gaussians its map would have stretched past 2x
    /// along x are split into rows of copies; `continuity::bridge`). 0 in files written before
    /// the copies existed.
    #[serde(default)]
    pub bridged: usize,
}
