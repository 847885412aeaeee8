//! MakeHuman macro-slider blending: from six sliders to per-target weights and
//! from those to the coefficients of the built-in model's compressed shape basis.
//!
//! Each macro target is named by the slider values it was sculpted at (e.g.
//! `universal/female-young-maxmuscle-minweight`); its weight is the product of
//! the piecewise-linear weights of those values, as MakeHuman computes them
//! (`targets/macrodetails/macro.json`): gender blends female/male linearly,
//! age blends baby (0) / child (0.1875) / young (0.5) / old (1), muscle and
//! weight blend min (0) / average (0.5) / max (1), height and proportions
//! blend min/uncommon (0) / none (0.5) / max/ideal (1).

use crate::error::BodyError;
use crate::model::MacroSliders;

/// Slider value at which MakeHuman's age "child" target is at full weight.
pub const AGE_CHILD: f32 = 0.1875;
/// Slider value at which the "young" / "average" / no-target value is at full weight.
pub const MIDDLE: f32 = 0.5;

/// One named slider value a macro target is sculpted at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MacroVar {
    /// gender 0.
    Female,
    /// gender 1.
    Male,
    /// age 0 (1 year).
    Baby,
    /// age 0.1875 (11 years).
    Child,
    /// age 0.5 (25 years).
    Young,
    /// age 1 (90 years).
    Old,
    /// muscle 0.
    MinMuscle,
    /// muscle 0.5.
    AverageMuscle,
    /// muscle 1.
    MaxMuscle,
    /// weight 0.
    MinWeight,
    /// weight 0.5.
    AverageWeight,
    /// weight 1.
    MaxWeight,
    /// height 0.
    MinHeight,
    /// height 1.
    MaxHeight,
    /// proportions 0.
    UncommonProportions,
    /// proportions 1.
    IdealProportions,
}

impl MacroVar {
    /// The token of this value in MakeHuman target file names.
    pub fn token(self) -> &'static str {
        use MacroVar::*;
        match self {
            Female => "female",
            Male => "male",
            Baby => "baby",
            Child => "child",
            Young => "young",
            Old => "old",
            MinMuscle => "minmuscle",
            AverageMuscle => "averagemuscle",
            MaxMuscle => "maxmuscle",
            MinWeight => "minweight",
            AverageWeight => "averageweight",
            MaxWeight => "maxweight",
            MinHeight => "minheight",
            MaxHeight => "maxheight",
            UncommonProportions => "uncommonproportions",
            IdealProportions => "idealproportions",
        }
    }

    /// Every value, in declaration order.
    pub const ALL: [MacroVar; 16] = {
        use MacroVar::*;
        [
            Female,
            Male,
            Baby,
            Child,
            Young,
            Old,
            MinMuscle,
            AverageMuscle,
            MaxMuscle,
            MinWeight,
            AverageWeight,
            MaxWeight,
            MinHeight,
            MaxHeight,
            UncommonProportions,
            IdealProportions,
        ]
    };

    /// Parses a file-name token (`None` for an unknown token).
    pub fn from_token(t: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.token() == t)
    }

    /// The slider group this value belongs to (0 gender, 1 age, 2 muscle,
    /// 3 weight, 4 height, 5 proportions).
    pub fn group(self) -> usize {
        use MacroVar::*;
        match self {
            Female | Male => 0,
            Baby | Child | Young | Old => 1,
            MinMuscle | AverageMuscle | MaxMuscle => 2,
            MinWeight | AverageWeight | MaxWeight => 3,
            MinHeight | MaxHeight => 4,
            UncommonProportions | IdealProportions => 5,
        }
    }
}

/// Weights of every slider value for `sliders` (clamped to `[0, 1]`; a
/// non-finite slider counts as 0.5). Within the gender, age, muscle and weight
/// groups the weights sum to 1; height and proportions have a weightless
/// middle value (no target), so theirs sum to `|2 s - 1|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MacroValues {
    sliders: [f32; 6],
}

fn clamp01(x: f32) -> f32 {
    if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        MIDDLE
    }
}

/// Weight of the low and high ends of a three-point ramp `0 - mid - 1`
/// (the middle weight is `1 - low - high`).
fn ramp3(x: f32, mid: f32) -> (f32, f32) {
    if x < mid {
        ((mid - x) / mid, 0.0)
    } else {
        (0.0, (x - mid) / (1.0 - mid))
    }
}

impl MacroValues {
    /// Values for `sliders`.
    pub fn new(sliders: &MacroSliders) -> Self {
        let s = sliders;
        MacroValues {
            sliders: [
                clamp01(s.gender),
                clamp01(s.age),
                clamp01(s.muscle),
                clamp01(s.weight),
                clamp01(s.height),
                clamp01(s.proportions),
            ],
        }
    }

    /// Weight of one slider value.
    pub fn weight(&self, v: MacroVar) -> f32 {
        use MacroVar::*;
        let [g, a, m, w, h, p] = self.sliders;
        match v {
            Female => 1.0 - g,
            Male => g,
            Baby => {
                if a < AGE_CHILD {
                    (AGE_CHILD - a) / AGE_CHILD
                } else {
                    0.0
                }
            }
            Child => {
                if a < AGE_CHILD {
                    a / AGE_CHILD
                } else if a < MIDDLE {
                    (MIDDLE - a) / (MIDDLE - AGE_CHILD)
                } else {
                    0.0
                }
            }
            Young => {
                if a < AGE_CHILD {
                    0.0
                } else if a < MIDDLE {
                    (a - AGE_CHILD) / (MIDDLE - AGE_CHILD)
                } else {
                    (1.0 - a) / (1.0 - MIDDLE)
                }
            }
            Old => ramp3(a, MIDDLE).1,
            MinMuscle => ramp3(m, MIDDLE).0,
            MaxMuscle => ramp3(m, MIDDLE).1,
            AverageMuscle => {
                let (lo, hi) = ramp3(m, MIDDLE);
                1.0 - lo - hi
            }
            MinWeight => ramp3(w, MIDDLE).0,
            MaxWeight => ramp3(w, MIDDLE).1,
            AverageWeight => {
                let (lo, hi) = ramp3(w, MIDDLE);
                1.0 - lo - hi
            }
            MinHeight => ramp3(h, MIDDLE).0,
            MaxHeight => ramp3(h, MIDDLE).1,
            UncommonProportions => ramp3(p, MIDDLE).0,
            IdealProportions => ramp3(p, MIDDLE).1,
        }
    }
}

/// Parses a macro target name `family/tok-tok-...` into its slider values.
/// Families: `universal` (gender-age-muscle-weight), `race` (gender-age, the
/// three MakeHuman races pre-combined at 1/3 each), `height` and
/// `proportions` (gender-age-muscle-weight plus one more value).
pub fn parse_target_name(name: &str) -> Result<Vec<MacroVar>, BodyError> {
    let (family, rest) = name.split_once('/').ok_or_else(|| {
        BodyError::Invalid(format!("macro target {name:?}: expected family/values"))
    })?;
    let expected = match family {
        "universal" => 4,
        "race" => 2,
        "height" | "proportions" => 5,
        _ => {
            return Err(BodyError::Invalid(format!(
                "macro target {name:?}: unknown family {family:?} (universal, race, height, proportions)"
            )))
        }
    };
    let vars = rest
        .split('-')
        .map(|t| {
            MacroVar::from_token(t).ok_or_else(|| {
                BodyError::Invalid(format!("macro target {name:?}: unknown value {t:?}"))
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut groups: Vec<usize> = vars.iter().map(|v| v.group()).collect();
    groups.dedup();
    if vars.len() != expected || groups.len() != vars.len() {
        return Err(BodyError::Invalid(format!(
            "macro target {name:?}: expected {expected} values of distinct sliders"
        )));
    }
    Ok(vars)
}

/// The macro targets of the built-in model and how sliders weight them.
///
/// The model's `shape_dirs` hold `num_components` basis vectors (an SVD of the
/// T-posed target deltas); target `t`'s delta is
/// `sum_k mixing[t * num_components + k] * shape_dirs[k]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MacroBlend {
    /// Target names (`family/values`, see [`parse_target_name`]).
    pub targets: Vec<String>,
    /// Parsed slider values of each target.
    pub factors: Vec<Vec<MacroVar>>,
    /// Row-major `[targets.len(), num_components]` mixing matrix.
    pub mixing: Vec<f32>,
    /// Number of basis vectors in `shape_dirs`.
    pub num_components: usize,
    /// Left/right mirror vertex of every model vertex (the built-in body is
    /// exactly mirror-symmetric through `x = 0`); empty when unknown.
    pub mirror: Vec<u32>,
}

impl MacroBlend {
    /// Builds the blend from target names and a `[targets, num_components]` mixing matrix.
    pub fn new(
        targets: Vec<String>,
        mixing: Vec<f32>,
        num_components: usize,
    ) -> Result<Self, BodyError> {
        if mixing.len() != targets.len() * num_components {
            return Err(BodyError::Invalid(format!(
                "macro mixing matrix has {} entries, expected {} targets x {num_components}",
                mixing.len(),
                targets.len()
            )));
        }
        let factors = targets
            .iter()
            .map(|t| parse_target_name(t))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(MacroBlend {
            targets,
            factors,
            mixing,
            num_components,
            mirror: Vec::new(),
        })
    }

    /// Weight of every target for `sliders`, in `targets` order.
    pub fn target_weights(&self, sliders: &MacroSliders) -> Vec<f32> {
        let vals = MacroValues::new(sliders);
        self.factors
            .iter()
            .map(|f| f.iter().map(|&v| vals.weight(v)).product())
            .collect()
    }

    /// Coefficients of the `num_components` shape basis vectors for `sliders`.
    pub fn coefficients(&self, sliders: &MacroSliders) -> Vec<f32> {
        let w = self.target_weights(sliders);
        let k = self.num_components;
        let mut c = vec![0.0f64; k];
        for (t, &wt) in w.iter().enumerate() {
            if wt == 0.0 {
                continue;
            }
            for (ci, &m) in c.iter_mut().zip(&self.mixing[t * k..(t + 1) * k]) {
                *ci += wt as f64 * m as f64;
            }
        }
        c.into_iter().map(|x| x as f32).collect()
    }
}
