//! The diffused skinning field of the built-in body in its canonical Da-pose
//! at the default 128 resolution.

use body::joints::joint_index;
use body::skinning_field::{field_for_body, FieldOptions, SkinningField};
use body::{BodyModel, Pose, ShapeParams};
use std::sync::OnceLock;

struct Setup {
    model: &'static BodyModel,
    posed: Vec<[f32; 3]>,
    field: SkinningField,
}

fn setup() -> &'static Setup {
    static S: OnceLock<Setup> = OnceLock::new();
    S.get_or_init(|| {
        let model = body::builtin::builtin().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let (field, cached) = field_for_body(
            model,
            &ShapeParams::Neutral,
            &FieldOptions::default(),
            Some(dir.path()),
        )
        .unwrap();
        assert!(!cached);
        // A second call loads the cached file and answers identically.
        let (again, cached) = field_for_body(
            model,
            &ShapeParams::Neutral,
            &FieldOptions::default(),
            Some(dir.path()),
        )
        .unwrap();
        assert!(cached);
        assert_eq!(again, field);
        let posed = model
            .forward(&ShapeParams::Neutral, &Pose::da_pose())
            .unwrap()
            .vertices;
        Setup {
            model,
            posed,
            field,
        }
    })
}

const LEFT_LEG: [&str; 4] = ["left_hip", "left_knee", "left_ankle", "left_foot"];
const RIGHT_LEG: [&str; 4] = ["right_hip", "right_knee", "right_ankle", "right_foot"];

fn leg_sum(w: &[f32], names: &[&str]) -> f32 {
    names.iter().map(|n| w[joint_index(n).unwrap()]).sum()
}

#[test]
fn weights_are_non_negative_and_sum_to_one_everywhere() {
    let s = setup();
    let f = &s.field;
    let mut rng = body::surface::SplitMix64::new(3);
    for _ in 0..20000 {
        // Anywhere in (and a little beyond) the grid.
        let p: [f32; 3] = std::array::from_fn(|c| {
            let len = f.dims[c] as f32 * f.voxel;
            f.origin[c] - 0.05 + (len + 0.1) * rng.next_f64() as f32
        });
        let w = f.query(p);
        assert!(w.iter().all(|&x| x >= 0.0));
        // At most 64 non-zero f32 terms summed after one division: < 1e-5 from 1.
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }
}

#[test]
fn mid_plane_between_the_thighs_weights_legs_equally() {
    let s = setup();
    // The crotch: the lowest mid-line body vertex above the knees.
    let knee_y = s
        .model
        .forward(&ShapeParams::Neutral, &Pose::da_pose())
        .unwrap()
        .joints[joint_index("left_knee").unwrap()][1];
    let used: std::collections::BTreeSet<u32> = s.model.faces.iter().flatten().copied().collect();
    let crotch = used
        .iter()
        .map(|&i| s.posed[i as usize])
        .filter(|p| p[0] == 0.0 && p[1] > knee_y)
        .map(|p| p[1])
        .fold(f32::INFINITY, f32::min);
    assert!(crotch.is_finite());
    let mut checked = 0;
    for i in 0..40 {
        let y = crotch - 0.01 - (crotch - 0.01 - knee_y) * i as f32 / 40.0;
        for k in 0..9 {
            let z = -0.08 + 0.16 * k as f32 / 8.0;
            let w = s.field.query([0.0, y, z]);
            let (l, r) = (leg_sum(&w, &LEFT_LEG), leg_sum(&w, &RIGHT_LEG));
            assert!(
                (l - r).abs() <= 1e-3,
                "y {y:.3} z {z:.3}: left {l} right {r}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 360);
}

/// Joints whose surface features (fingers, toes, lips, eyelids) are smaller than a 1.5 cm voxel.
fn below_voxel_scale(j: usize) -> bool {
    j == joint_index("jaw").unwrap()
        || j == joint_index("head").unwrap()
        || j == joint_index("left_foot").unwrap()
        || j == joint_index("right_foot").unwrap()
        || j >= joint_index("left_eye_smplhf").unwrap()
}

#[test]
fn surface_points_get_their_surface_weights() {
    let s = setup();
    let nj = s.model.num_joints();
    let dense = s.model.skin.to_dense(nj);
    let used: std::collections::BTreeSet<u32> = s.model.faces.iter().flatten().copied().collect();
    let (mut body, mut small) = (Vec::new(), Vec::new());
    for &i in &used {
        let w = s.field.query(s.posed[i as usize]);
        let row = &dense[i as usize * nj..(i as usize + 1) * nj];
        // Total-variation distance between field and surface weights.
        let e = w.iter().zip(row).map(|(a, b)| (a - b).abs()).sum::<f32>() * 0.5;
        let j = (0..nj).max_by(|&a, &b| row[a].total_cmp(&row[b])).unwrap();
        if below_voxel_scale(j) {
            small.push(e)
        } else {
            body.push(e)
        }
    }
    let pct = |v: &mut Vec<f32>, q: f32| {
        v.sort_by(f32::total_cmp);
        v[((v.len() - 1) as f32 * q) as usize]
    };
    let (b50, b95, b99) = (
        pct(&mut body, 0.5),
        pct(&mut body, 0.95),
        pct(&mut body, 0.99),
    );
    let (s50, s90) = (pct(&mut small, 0.5), pct(&mut small, 0.9));
    println!(
        "surface weight error (TV): body n {} median {b50:.4} p95 {b95:.4} p99 {b99:.4}; hands/feet/face n {} median {s50:.4} p90 {s90:.4}",
        body.len(),
        small.len()
    );
    // Body and limbs: the cell is 1.5 cm. Where weights are smooth (most of the surface)
    // trilinear interpolation of snapped corners reproduces them to ~1 %; at ankles, wrists and
    // elbows the rig's weights go from 0 to 1 within 2-3 cm, so a cell straddling the change
    // is off by up to h * |grad w| ~ 0.2 at the worst 1 % of vertices.
    assert!(b50 < 0.02, "median {b50}");
    assert!(b95 < 0.08, "p95 {b95}");
    assert!(b99 < 0.2, "p99 {b99}");
    // Fingers, toes and lips are narrower than a voxel: neighbours blur (p90 ~0.2), the bulk is right.
    assert!(s50 < 0.03, "hands/feet/face median {s50}");
}
