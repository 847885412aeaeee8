//! Synthetic clothed subjects with exact truth labels, made from the built-in body and the
//! mesh rasteriser: skin, hair, a top, a lower garment (skirt, trousers, shorts or dress) and
//! shoes, with shading, optional texture patterns and a plain background. Used by the tests
//! (segmentation IoU, the skirt-like rule) and for demos; a skirt is the image-space hull of
//! the legs between the waist and the hem, flared below the crotch.

use body::motion::detect::resolve_motion;
use body::{BodyModel, Pose, ShapeParams};
use render::mesh::NO_FACE;
use render::Camera;

use super::{SegLabel, Segmentation};
use crate::error::VisionError;
use crate::parts::{part_map_with_joints, vertex_parts, BodyPart, PartMap};

/// The kind of lower garment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LowerKind {
    /// A skirt (skirt-like).
    Skirt,
    /// Trousers down to the ankles.
    Trousers,
    /// Shorts (hem above the knee).
    Shorts,
    /// A dress: top and skirt in one colour (skirt-like).
    Dress,
}

impl LowerKind {
    /// True for the skirt-like kinds.
    pub fn skirt_like(self) -> bool {
        matches!(self, LowerKind::Skirt | LowerKind::Dress)
    }
}

/// Sleeve length of the top.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sleeves {
    /// Bare arms.
    None,
    /// Upper arms covered.
    Short,
    /// Whole arms covered.
    Long,
}

/// A texture pattern of the lower garment (image-space).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pattern {
    /// One colour.
    Solid,
    /// Horizontal stripes.
    Stripes,
    /// A checkerboard.
    Checks,
    /// Dots on a grid.
    Dots,
}

/// Everything that defines one synthetic subject.
#[derive(Clone, Debug, PartialEq)]
pub struct SubjectSpec {
    /// Lower garment kind.
    pub lower: LowerKind,
    /// Lower garment pattern.
    pub pattern: Pattern,
    /// Body pose.
    pub pose: Pose,
    /// Seen from behind instead of from the front.
    pub back_view: bool,
    /// Hem height: 0 at the crotch, 1 at the ankles (rest pose).
    pub hem: f32,
    /// Sleeves of the top.
    pub sleeves: Sleeves,
    /// Skirt flare: extra half-width per pixel below the crotch.
    pub flare: f32,
    /// Skin colour.
    pub skin: [u8; 3],
    /// Hair colour.
    pub hair: [u8; 3],
    /// Top colour.
    pub upper: [u8; 3],
    /// Lower garment colour.
    pub lower_rgb: [u8; 3],
    /// Second colour of the lower garment's pattern.
    pub lower_rgb2: [u8; 3],
    /// Shoe colour.
    pub shoes: [u8; 3],
    /// Background colour.
    pub background: [u8; 3],
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Noise seed.
    pub seed: u32,
}

/// A rendered subject with its truth.
#[derive(Clone, Debug)]
pub struct SyntheticSubject {
    /// The image.
    pub rgb: image::RgbImage,
    /// The exact person mask (0 or 1 per pixel).
    pub person_mask: Vec<f32>,
    /// Truth labels.
    pub truth: Segmentation,
    /// The part map of the posed body with the same camera.
    pub parts: PartMap,
    /// The camera.
    pub camera: Camera,
}

/// The rest pose with the arms lowered to the sides.
pub fn arms_down_pose() -> Pose {
    let mut p = Pose::rest();
    p.axis_angle[16] = [0.0, 0.0, -1.25];
    p.axis_angle[17] = [0.0, 0.0, 1.25];
    p
}

/// Frame `k` of the procedural walk at 30 fps.
pub fn walk_pose(k: usize) -> Result<Pose, VisionError> {
    Ok(resolve_motion("walk", 30.0)?.frame(k))
}

/// A varied set of subjects: skirts, dresses, trousers and shorts, front and back views, a few
/// poses, colours and patterns, image `width` x `height`.
pub fn standard_set(width: u32, height: u32) -> Result<Vec<SubjectSpec>, VisionError> {
    let kinds = [
        LowerKind::Skirt,
        LowerKind::Trousers,
        LowerKind::Shorts,
        LowerKind::Dress,
    ];
    let patterns = [
        Pattern::Solid,
        Pattern::Stripes,
        Pattern::Checks,
        Pattern::Dots,
    ];
    let tops: [[u8; 3]; 5] = [
        [235, 235, 230],
        [30, 30, 35],
        [40, 140, 70],
        [200, 40, 50],
        [90, 60, 150],
    ];
    let bottoms: [[u8; 3]; 6] = [
        [25, 40, 110],
        [150, 30, 40],
        [60, 60, 60],
        [220, 200, 60],
        [240, 240, 240],
        [40, 110, 150],
    ];
    let skins: [[u8; 3]; 3] = [[224, 178, 150], [170, 120, 90], [110, 75, 55]];
    let hairs: [[u8; 3]; 3] = [[40, 28, 20], [150, 100, 50], [20, 20, 20]];
    let poses = [
        arms_down_pose(),
        walk_pose(0)?,
        walk_pose(8)?,
        da_pose_arms_down(),
    ];
    let mut out = Vec::new();
    for n in 0..24usize {
        let lower = kinds[n % 4];
        let pattern = patterns[(n / 4) % 4];
        let mut lower_rgb = bottoms[(n * 5 + 1) % 6];
        let mut upper = tops[(n * 3) % 5];
        if lab_close(upper, lower_rgb) {
            upper = tops[(n * 3 + 1) % 5];
        }
        if lower == LowerKind::Dress {
            upper = lower_rgb;
        }
        if lab_close(lower_rgb, skins[n % 3]) {
            lower_rgb = bottoms[(n * 5 + 2) % 6];
        }
        let hem = match lower {
            LowerKind::Skirt => [0.25, 0.45, 0.6][n % 3],
            LowerKind::Dress => [0.5, 0.3, 0.7][n % 3],
            LowerKind::Trousers => 1.0,
            LowerKind::Shorts => [0.2, 0.25, 0.12][n % 3],
        };
        let l2 = lower_rgb.map(|c| if c > 128 { c / 3 } else { 255 - (255 - c) / 4 });
        out.push(SubjectSpec {
            lower,
            pattern,
            pose: poses[(n / 2 + n / 8) % 4].clone(),
            back_view: n % 5 == 3,
            hem,
            sleeves: [Sleeves::Short, Sleeves::Long, Sleeves::None][n % 3],
            flare: [0.18, 0.3, 0.1][n % 3],
            skin: skins[n % 3],
            hair: hairs[(n + 1) % 3],
            upper,
            lower_rgb,
            lower_rgb2: l2,
            shoes: [[20, 20, 20], [240, 240, 240], [120, 70, 40]][n % 3],
            background: [[250, 250, 250], [200, 205, 210], [120, 160, 140]][(n / 3) % 3],
            width,
            height,
            seed: n as u32,
        });
    }
    Ok(out)
}

/// The Da-pose with the arms lowered.
pub fn da_pose_arms_down() -> Pose {
    let mut p = Pose::da_pose();
    p.axis_angle[16] = [0.0, 0.0, -1.2];
    p.axis_angle[17] = [0.0, 0.0, 1.2];
    p
}

/// True when two colours are too close in Lab to be told apart by colour alone.
fn lab_close(a: [u8; 3], b: [u8; 3]) -> bool {
    common::colour::delta_e(
        common::colour::rgb8_to_lab(a),
        common::colour::rgb8_to_lab(b),
    ) < 25.0
}

/// Rest-pose heights (y) used to place garment borders.
struct RestHeights {
    waist: f32,
    neck: f32,
    hem: f32,
    shoe: f32,
}

fn rest_heights(model: &BodyModel, hem: f32) -> RestHeights {
    let j = model.regressor.regress(&model.template);
    let pelvis = j[0];
    let ankle = j[7][1];
    let crotch =
        crate::parts::crotch_vertex(model).map_or(pelvis[1] - 0.08, |v| model.template[v][1]);
    RestHeights {
        waist: pelvis[1] + 0.07,
        neck: j[12][1] - 0.03,
        hem: crotch - hem.clamp(0.0, 1.05) * (crotch - ankle),
        shoe: ankle + 0.01,
    }
}

/// Renders one subject.
pub fn render_subject(spec: &SubjectSpec) -> Result<SyntheticSubject, VisionError> {
    let model = body::builtin::builtin()?;
    let posed = model.forward(&ShapeParams::Neutral, &spec.pose)?;
    let camera = frame_camera(&posed.vertices, spec.back_view, spec.width, spec.height)?;
    let raster = render::rasterize_mesh(&posed.vertices, &model.faces, &camera)?;
    let parts = part_map_with_joints(model, &posed.vertices, &posed.joints, &camera)?;
    let vparts = vertex_parts(model);
    let heights = rest_heights(model, spec.hem);
    let (w, h) = (spec.width as usize, spec.height as usize);
    let mut truth = Segmentation::background(w, h);
    let mut shade = vec![1.0f32; w * h];
    let eye = camera.centre();
    for (i, &f) in raster.face_id.iter().enumerate() {
        if f == NO_FACE {
            continue;
        }
        let face = model.faces[f as usize];
        let b = raster.bary[i];
        let rest: [f32; 3] = std::array::from_fn(|c| {
            (0..3)
                .map(|k| b[k] * model.template[face[k] as usize][c])
                .sum()
        });
        let k = if b[0] >= b[1] && b[0] >= b[2] {
            0
        } else if b[1] >= b[2] {
            1
        } else {
            2
        };
        let v = face[k] as usize;
        let joint = body::joints::JOINT_NAMES
            .get(parts.joint[i] as usize)
            .copied()
            .unwrap_or("");
        truth.labels[i] = garment_class(spec, &heights, vparts[v], joint, rest);
        shade[i] = lambert(&posed.vertices, face, eye);
    }
    if spec.lower.skirt_like() {
        add_skirt(spec, &parts, &mut truth, &mut shade);
    }
    let mut rgb = image::RgbImage::new(spec.width, spec.height);
    let mut person_mask = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let l = truth.labels[i];
            let base = match l {
                SegLabel::Background => {
                    let g = 1.0 - 0.08 * y as f32 / h as f32;
                    spec.background.map(|c| c as f32 * g)
                }
                SegLabel::Skin => spec.skin.map(|c| c as f32 * shade[i]),
                SegLabel::Hair => spec.hair.map(|c| c as f32 * shade[i]),
                SegLabel::Upper => {
                    if spec.lower == LowerKind::Dress {
                        pattern_colour(spec, x, y).map(|c| c * shade[i])
                    } else {
                        spec.upper.map(|c| c as f32 * shade[i])
                    }
                }
                SegLabel::Lower => pattern_colour(spec, x, y).map(|c| c * shade[i]),
                SegLabel::Other => spec.shoes.map(|c| c as f32 * shade[i]),
            };
            if l != SegLabel::Background {
                person_mask[i] = 1.0;
            }
            let n = noise(x as u32, y as u32, spec.seed);
            rgb.put_pixel(
                x as u32,
                y as u32,
                image::Rgb(base.map(|c| (c + n).round().clamp(0.0, 255.0) as u8)),
            );
        }
    }
    Ok(SyntheticSubject {
        rgb,
        person_mask,
        truth,
        parts,
        camera,
    })
}

/// The class of a body pixel from its part, dominant joint and rest-pose position.
fn garment_class(
    spec: &SubjectSpec,
    heights: &RestHeights,
    part: BodyPart,
    joint: &str,
    rest: [f32; 3],
) -> SegLabel {
    match part {
        BodyPart::Face | BodyPart::Hands => SegLabel::Skin,
        BodyPart::HeadBack => SegLabel::Hair,
        BodyPart::Arms => {
            let upper_arm = joint.ends_with("shoulder");
            match spec.sleeves {
                Sleeves::Long => SegLabel::Upper,
                Sleeves::Short if upper_arm => SegLabel::Upper,
                _ => SegLabel::Skin,
            }
        }
        BodyPart::Torso => {
            if joint == "neck" && rest[1] > heights.neck {
                SegLabel::Skin
            } else if rest[1] > heights.waist {
                SegLabel::Upper
            } else {
                SegLabel::Lower
            }
        }
        BodyPart::Legs | BodyPart::Feet => {
            if rest[1] < heights.shoe {
                SegLabel::Other
            } else if rest[1] >= heights.hem {
                SegLabel::Lower
            } else {
                SegLabel::Skin
            }
        }
        BodyPart::Background => SegLabel::Background,
    }
}

/// Fills the skirt in image space: per row from the crotch to the hem, the span of the lower
/// garment widened by the flare covers the background and the legs (not arms or hands).
fn add_skirt(spec: &SubjectSpec, parts: &PartMap, truth: &mut Segmentation, shade: &mut [f32]) {
    let (w, h) = (truth.width, truth.height);
    let mut hem_row = 0usize;
    let mut top_row = h;
    for y in 0..h {
        if truth.labels[y * w..(y + 1) * w].contains(&SegLabel::Lower) {
            hem_row = hem_row.max(y);
            top_row = top_row.min(y);
        }
    }
    if top_row >= hem_row {
        return;
    }
    let crotch = parts.crotch_y.max(top_row as f32);
    for y in top_row..=hem_row {
        let row = &truth.labels[y * w..(y + 1) * w];
        let (Some(x0), Some(x1)) = (
            row.iter().position(|&l| l == SegLabel::Lower),
            row.iter().rposition(|&l| l == SegLabel::Lower),
        ) else {
            continue;
        };
        let ext = (spec.flare * (y as f32 + 0.5 - crotch)).max(0.0);
        let a = (x0 as f32 - ext).max(0.0) as usize;
        let b = ((x1 as f32 + ext) as usize).min(w - 1);
        for x in a..=b {
            let i = y * w + x;
            let covered = matches!(
                parts.labels[i],
                BodyPart::Background | BodyPart::Legs | BodyPart::Feet
            );
            if covered {
                if parts.labels[i] == BodyPart::Background || truth.labels[i] != SegLabel::Lower {
                    shade[i] = 0.82 + 0.06 * (x as f32 * 0.5).sin();
                }
                truth.labels[i] = SegLabel::Lower;
            }
        }
    }
}

/// The lower garment's colour (with its pattern) at pixel (x, y).
fn pattern_colour(spec: &SubjectSpec, x: usize, y: usize) -> [f32; 3] {
    let second = match spec.pattern {
        Pattern::Solid => false,
        Pattern::Stripes => (y / 6) % 2 == 1,
        Pattern::Checks => ((x / 8) + (y / 8)) % 2 == 1,
        Pattern::Dots => {
            let (dx, dy) = ((x % 12) as f32 - 5.5, (y % 12) as f32 - 5.5);
            dx * dx + dy * dy < 10.0
        }
    };
    let c = if second {
        spec.lower_rgb2
    } else {
        spec.lower_rgb
    };
    c.map(|v| v as f32)
}

/// Lambert-like shade of a face seen from `eye`: 0.55 + 0.45 |cos|.
fn lambert(v: &[[f32; 3]], f: [u32; 3], eye: [f32; 3]) -> f32 {
    let p: [glam::Vec3; 3] = f.map(|k| glam::Vec3::from(v[k as usize]));
    let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
    let d = (glam::Vec3::from(eye) - p[0]).normalize_or_zero();
    0.55 + 0.45 * n.dot(d).abs()
}

/// Deterministic pixel noise in about [-4, 4].
fn noise(x: u32, y: u32, seed: u32) -> f32 {
    let mut s =
        x.wrapping_mul(0x9E37_79B9) ^ y.wrapping_mul(0x85EB_CA6B) ^ seed.wrapping_mul(0xC2B2_AE35);
    s ^= s >> 15;
    s = s.wrapping_mul(0x2C1B_3C6D);
    s ^= s >> 12;
    (s % 9) as f32 - 4.0
}

/// A camera framing the posed body (front or back view), the body filling ~86 % of the height.
pub fn frame_camera(
    vertices: &[[f32; 3]],
    back_view: bool,
    width: u32,
    height: u32,
) -> Result<Camera, VisionError> {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in vertices {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    if hi[1].is_nan() || lo[1].is_nan() || hi[1] <= lo[1] {
        return Err(VisionError::Invalid("frame_camera: empty body".into()));
    }
    let centre: [f32; 3] = std::array::from_fn(|c| 0.5 * (lo[c] + hi[c]));
    let dist = 4.0;
    let eye = [
        centre[0],
        centre[1],
        centre[2] + if back_view { -dist } else { dist },
    ];
    let f = 0.86 * height as f32 * dist / (hi[1] - lo[1]);
    Ok(Camera::look_at(
        eye,
        centre,
        [0.0, 1.0, 0.0],
        width,
        height,
        f,
        f,
    )?)
}
