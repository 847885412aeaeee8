//! A subject's random specification: body shape, skin and hair colours, the
//! garment (kind, shape, texture, material) and the motion; plus the paper's
//! structured garment description derived from it.

use crate::cloth::ClothParams;
use crate::error::Result;
use crate::garment::{GarmentKind, GarmentParams};
use crate::rng::Rng;
use crate::texture::{Texture, TextureKind, PALETTE};
use body::MacroSliders;
use serde::{Deserialize, Serialize};

/// Garment materials.
pub const MATERIALS: [&str; 5] = ["cotton", "denim", "silk", "wool", "linen"];

/// Procedural motions a subject may get.
pub const MOTIONS: [&str; 6] = ["walk", "twirl", "sway", "kick", "squat", "wave"];

/// The paper's structured garment description τ.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GarmentDescription {
    /// Category (`skirt`, `dress`, `trousers`, `shorts`, `top`).
    pub category: GarmentKind,
    /// Whether the garment is one region bridging the legs.
    pub skirt_like: bool,
    /// Main colour name.
    pub colour: String,
    /// Main colour RGB in [0, 1].
    pub colour_rgb: [f32; 3],
    /// Pattern colour name.
    pub secondary_colour: String,
    /// Pattern colour RGB.
    pub secondary_rgb: [f32; 3],
    /// Pattern.
    pub texture: TextureKind,
    /// Material.
    pub material: String,
    /// Length class (`mini`, `knee`, `midi`, `ankle`; `full`/`short` for trousers/shorts, `hip` for tops).
    pub length: String,
}

/// Everything random about one subject.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubjectSpec {
    /// Seed it was drawn from.
    pub seed: u64,
    /// Body shape.
    pub sliders: [f32; 6],
    /// Skin albedo.
    pub skin: [f32; 3],
    /// Hair albedo.
    pub hair: [f32; 3],
    /// Shoe albedo.
    pub shoes: [f32; 3],
    /// Garment kind.
    pub garment: GarmentKind,
    /// Garment shape.
    pub garment_params: GarmentParams,
    /// Garment texture.
    pub texture: Texture,
    /// Colour names of the texture's colours.
    pub colour_names: [String; 2],
    /// Material.
    pub material: String,
    /// Motion: a procedural name or a file path.
    pub motion: String,
    /// Azimuths (degrees, 0 = front) of the cameras.
    pub view_azimuths: Vec<f32>,
}

impl SubjectSpec {
    /// A random subject for `seed`; `garment` and `motion` fix those choices.
    pub fn random(
        seed: u64,
        garment: Option<GarmentKind>,
        motion: Option<&str>,
        views: usize,
    ) -> Self {
        let mut r = Rng::new(seed, 0x5b);
        let sliders = [
            r.unit(),
            r.range(0.35, 0.75),
            r.range(0.25, 0.75),
            r.range(0.25, 0.75),
            r.range(0.32, 0.68),
            r.range(0.3, 0.9),
        ];
        let t = r.unit();
        let (light, dark) = ([0.93, 0.76, 0.65], [0.36, 0.22, 0.14]);
        let skin = [0, 1, 2].map(|c| light[c] + (dark[c] - light[c]) * t);
        let hairs = [
            [0.06, 0.05, 0.05],
            [0.25, 0.15, 0.08],
            [0.45, 0.30, 0.15],
            [0.80, 0.66, 0.40],
            [0.55, 0.22, 0.10],
            [0.62, 0.62, 0.62],
        ];
        let hair = hairs[r.index(hairs.len())];
        let shoes = [[0.1, 0.1, 0.1], [0.9, 0.9, 0.88], [0.35, 0.22, 0.12]][r.index(3)];
        let kind = garment.unwrap_or(GarmentKind::ALL[r.index(GarmentKind::ALL.len())]);
        let garment_params = GarmentParams {
            length: r.unit(),
            flare: r.range(0.05, 0.65),
            ease: r.range(0.012, 0.028),
        };
        let c1 = r.index(PALETTE.len());
        let mut c2 = r.index(PALETTE.len() - 1);
        if c2 >= c1 {
            c2 += 1;
        }
        let tex_kind = TextureKind::ALL[r.index(TextureKind::ALL.len())];
        let texture = Texture {
            kind: tex_kind,
            primary: PALETTE[c1].1,
            secondary: PALETTE[c2].1,
            scale: r.range(0.04, 0.1),
            seed: (r.seed() & 0xffff_ffff) as u32,
        };
        let materials: &[&str] = match kind {
            GarmentKind::Trousers | GarmentKind::Shorts => &["cotton", "denim", "wool", "linen"],
            GarmentKind::Skirt => &MATERIALS,
            _ => &["cotton", "silk", "wool", "linen"],
        };
        let material = materials[r.index(materials.len())].to_string();
        let motion = motion
            .map(str::to_string)
            .unwrap_or_else(|| MOTIONS[r.index(MOTIONS.len())].to_string());
        let second = r.range(60.0, 150.0) * if r.unit() < 0.5 { 1.0 } else { -1.0 };
        let view_azimuths = (0..views.max(1))
            .map(|v| match v {
                0 => 0.0,
                1 => second,
                _ => 360.0 * v as f32 / views as f32,
            })
            .collect();
        SubjectSpec {
            seed,
            sliders,
            skin,
            hair,
            shoes,
            garment: kind,
            garment_params,
            texture,
            colour_names: [PALETTE[c1].0.to_string(), PALETTE[c2].0.to_string()],
            material,
            motion,
            view_azimuths,
        }
    }

    /// The body shape.
    pub fn macro_sliders(&self) -> MacroSliders {
        let s = self.sliders;
        MacroSliders {
            gender: s[0],
            age: s[1],
            muscle: s[2],
            weight: s[3],
            height: s[4],
            proportions: s[5],
        }
    }

    /// Cloth parameters of the garment's material and kind.
    pub fn cloth_params(&self) -> ClothParams {
        let (density, bend) = match self.material.as_str() {
            "silk" => (0.10, 40.0),
            "denim" => (0.40, 1.5),
            "wool" => (0.30, 4.0),
            "linen" => (0.20, 6.0),
            _ => (0.20, 10.0),
        };
        let base = ClothParams {
            density,
            stretch_compliance: 1e-7,
            bend_compliance: bend,
            damping: 0.8,
            friction: 0.3,
            thickness: 0.006,
            skin_tether: None,
            attach_tether: Some(1.04),
            // Skirts and dresses carry the twirl's centrifugal load: 4 passes
            // leave 1.2 % of a dress's edges over 10 % at 3.9 rad/s, 6 passes 0.4 %.
            iterations: 6,
            attach_compliance: 0.0,
            attach_leash: 0.0,
        };
        match self.garment {
            GarmentKind::Skirt | GarmentKind::Dress => base,
            GarmentKind::Top => ClothParams {
                friction: 0.6,
                skin_tether: Some(0.08),
                attach_tether: Some(1.06),
                iterations: 4,
                ..base
            },
            // Trousers and shorts cover the joints that bend the most: in a
            // squat the skinned seat, crotch and groin stretch by 30-300 %
            // while the front folds, so the cloth must slide over the body to
            // where it is needed, and the hems ride up the thighs by 6 cm and
            // more. Strong friction (0.6), an 8 cm leash to the skinned
            // position and straight-line tethers to the waistband (at 1.06
            // times their standing lengths) held it in place: 3 % of the edges
            // of shorts in a squat were over 10 %. The waistband gives up to
            // 1 cm where the flexed thighs push into the belly, and 8 passes
            // spread the pull of the body over the cloth.
            GarmentKind::Trousers | GarmentKind::Shorts => ClothParams {
                friction: 0.2,
                attach_tether: None,
                iterations: 8,
                attach_compliance: 1e-3,
                attach_leash: 0.01,
                ..base
            },
        }
    }

    /// The structured description τ.
    pub fn description(&self) -> GarmentDescription {
        let l = self.garment_params.length;
        let length = match self.garment {
            GarmentKind::Skirt | GarmentKind::Dress => match l {
                x if x < 0.25 => "mini",
                x if x < 0.5 => "knee",
                x if x < 0.8 => "midi",
                _ => "ankle",
            },
            GarmentKind::Trousers => "full",
            GarmentKind::Shorts => "short",
            GarmentKind::Top => "hip",
        };
        GarmentDescription {
            category: self.garment,
            skirt_like: self.garment.skirt_like(),
            colour: self.colour_names[0].clone(),
            colour_rgb: self.texture.primary,
            secondary_colour: self.colour_names[1].clone(),
            secondary_rgb: self.texture.secondary,
            texture: self.texture.kind,
            material: self.material.clone(),
            length: length.to_string(),
        }
    }

    /// Checks the spec's values (sliders in [0, 1], at least one view).
    pub fn validate(&self) -> Result<()> {
        if self.sliders.iter().any(|s| !(0.0..=1.0).contains(s)) {
            return Err(crate::SynthError::Invalid(format!(
                "body sliders {:?} must be within [0, 1]",
                self.sliders
            )));
        }
        if self.view_azimuths.is_empty() {
            return Err(crate::SynthError::Invalid(
                "a subject needs at least one view".into(),
            ));
        }
        Ok(())
    }
}
