//! Continuity init (seam closing, skin re-query), composition and the animator.

use avatar::animate::fixture::skirt_avatar;
use avatar::continuity::seam::SINK_M;
use avatar::continuity::{initialise_garment, skinning_field, ContinuityOptions, SeamGeometry};
use avatar::{Animator, AnimatorOptions, CanonicalBody, GarmentResidual};
use body::motion::resolve_motion;
use body::ShapeParams;

const N: usize = 12_000;

#[test]
fn seam_closing_moves_only_inner_thigh_gaussians_of_skirts() {
    let model = body::builtin::builtin().unwrap();
    let body = CanonicalBody::new(model, &ShapeParams::Neutral).unwrap();
    let av = skirt_avatar(model, N, true).unwrap();
    let before = av.garments[0].gaussians.canonical_means(&body);
    let geom = SeamGeometry::new(&body, &before);
    let mut g = av.garments[0].clone();
    let opts = ContinuityOptions {
        seam_closing: true,
        skin_requery: false,
    };
    let rec = initialise_garment(&body, &mut g, None, &opts).unwrap();
    assert!(rec.seam_closed && !rec.skin_requeried);
    let after = g.gaussians.canonical_means(&body);
    // The originals come first; bridging copies (of Gaussians the map would stretch past 2x)
    // are appended.
    assert_eq!(after.len(), before.len() + rec.bridged);
    assert!(rec.bridged > 50, "only {} bridging copies", rec.bridged);
    let g0 = &av.garments[0].gaussians;
    let mut moved = 0;
    for (i, (a, b)) in before.iter().zip(&after).enumerate() {
        let d = (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0f32, f32::max);
        if d > 0.0 {
            moved += 1;
            // y stays; z sinks up to 2 cm toward the leg centre line's depth, never past it;
            // x never crosses the mid-plane, and one not split into copies moves toward it.
            assert!((a[1] - b[1]).abs() < 1e-5);
            let side = if a[0] >= 0.0 { 0 } else { 1 };
            let zc = geom.centre_z(side, a[1]);
            let sank = (a[2] - b[2]).abs();
            assert!(sank <= SINK_M + 1e-5, "sank {sank}");
            assert!(
                (b[2] - zc).abs() <= (a[2] - zc).abs() + 1e-5 && (b[2] - zc) * (a[2] - zc) >= -1e-9
            );
            assert!(a[0] * b[0] >= 0.0);
            let k = geom.stretch(*a).clamp(0.25, 4.0);
            let sx = avatar::continuity::bridge::sigma_x(g0.quats[i], g0.log_scales[i]);
            if avatar::continuity::bridge::bridge(k, sx).count == 1 {
                assert!(b[0].abs() <= a[0].abs() + 1e-6);
            }
            // Inner-thigh: below the crotch and between the leg's centre line and the mid-plane.
            assert!(a[1] < geom.crotch_y, "moved a Gaussian above the crotch");
            let side = if a[0] >= 0.0 { 0 } else { 1 };
            assert!(a[0].abs() < geom.centre_x(side, a[1]));
            // Gaussians already in the gap (inside the leg's inner surface) are left alone.
            assert!(
                a[0].abs()
                    >= geom
                        .inner_x(side, a[1])
                        .min(0.95 * geom.centre_x(side, a[1]))
            );
        }
    }
    assert_eq!(moved, rec.moved);
    // Every copy sits beside a moved original at the same height and depth, on the same side.
    for c in &after[before.len()..] {
        assert!(
            before.iter().zip(&after).any(|(a, b)| a != b
                && (b[1] - c[1]).abs() < 1e-5
                && (b[2] - c[2]).abs() < 1e-5
                && b[0] * c[0] >= 0.0),
            "copy {c:?} has no moved parent"
        );
    }
    // The panels' moved Gaussians sink: some moved Gaussian 3 cm or more in front of its leg's
    // centre line lies the full 2 cm deeper than it was.
    let sunk = before.iter().zip(&after).filter(|(a, b)| {
        let zc = geom.centre_z(if a[0] >= 0.0 { 0 } else { 1 }, a[1]);
        a != b && a[2] - zc >= 0.03 && (a[2] - b[2] - SINK_M).abs() < 1e-5
    });
    assert!(sunk.count() > 20, "no front panel Gaussian sank");
    assert!(moved > 200, "only {moved} moved");
    assert!(rec.max_shift > 0.05, "max shift {}", rec.max_shift);
    // The gap closes: some garment Gaussian now lies within 1 cm of the mid-plane half-way
    // between crotch and hem.
    let y = geom.crotch_y - 0.12;
    assert!(after
        .iter()
        .any(|p| (p[1] - y).abs() < 0.02 && p[0].abs() < 0.01 && p[2] > 0.0));
    assert!(!before
        .iter()
        .any(|p| (p[1] - y).abs() < 0.02 && p[0].abs() < 0.03));

    // Identity for non-skirt garments and with the switches off.
    let shorts = skirt_avatar(model, N, false).unwrap();
    let mut s = shorts.garments[0].clone();
    let rec = initialise_garment(&body, &mut s, None, &ContinuityOptions::ALL).unwrap();
    assert!(!rec.seam_closed && !rec.skin_requeried && rec.moved == 0);
    assert_eq!(s.gaussians, shorts.garments[0].gaussians);
    let mut off = av.garments[0].clone();
    initialise_garment(&body, &mut off, None, &ContinuityOptions::NONE).unwrap();
    assert_eq!(off.gaussians, av.garments[0].gaussians);
    // Twice is an error.
    assert!(initialise_garment(&body, &mut off, None, &ContinuityOptions::ALL).is_err());
}

#[test]
fn requeried_weights_sum_to_one_and_are_symmetric_on_the_mid_plane() {
    let model = body::builtin::builtin().unwrap();
    let body = CanonicalBody::new(model, &ShapeParams::Neutral).unwrap();
    let field = skinning_field(&body).unwrap();
    let av = skirt_avatar(model, N, true).unwrap();
    let mut g = av.garments[0].clone();
    let rec = initialise_garment(&body, &mut g, Some(&field), &ContinuityOptions::ALL).unwrap();
    assert!(rec.skin_requeried);
    let sk = &g.gaussians.skin;
    assert_eq!(sk.num_points(), g.gaussians.len());
    for i in 0..sk.num_points() {
        let r = sk.offsets[i] as usize..sk.offsets[i + 1] as usize;
        let s: f32 = sk.weights[r.clone()].iter().sum();
        assert!((s - 1.0).abs() < 1e-4, "row {i} sums to {s}");
        assert!(sk.weights[r].iter().all(|&w| w >= 0.0));
    }
    // On the mid-plane between the legs, left and right hips/knees weigh the same.
    let geom = SeamGeometry::new(&body, &[]);
    let q = [1.0, 0.0, 0.0, 0.0];
    for dy in [0.05f32, 0.12, 0.2] {
        let p = [0.0, geom.crotch_y - dy, 0.0];
        let w = avatar::continuity::requery_weights(&field, &[p], &[q], &[[-4.0; 3]]).unwrap();
        let get = |j: u16| {
            (0..w.joints.len())
                .find(|&e| w.joints[e] == j)
                .map(|e| w.weights[e])
                .unwrap_or(0.0)
        };
        let (l, r) = (get(1) + get(4), get(2) + get(5));
        assert!(l + r > 0.2, "hips/knees weigh {l} + {r} at {p:?}");
        assert!(
            (l - r).abs() < 0.05 * (l + r),
            "left {l} vs right {r} at {p:?}"
        );
    }
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f32>().sqrt()
}

#[test]
fn composition_closes_the_junction_and_leaves_the_rest_alone() {
    let model = body::builtin::builtin().unwrap();
    let av = skirt_avatar(model, N, true).unwrap();
    let on = Animator::new(model, &av, &AnimatorOptions::full()).unwrap();
    let off = Animator::new(
        model,
        &av,
        &AnimatorOptions {
            composition: false,
            ..AnimatorOptions::full()
        },
    )
    .unwrap();
    let kick = resolve_motion("kick", 30.0).unwrap();
    let pose = kick.frame(kick.num_frames() / 2);
    let ng = on.num_garment();
    // A dynamic residual pushing the garment 3 cm outward (forward + down).
    let res = GarmentResidual {
        dx: vec![[0.0, -0.02, 0.02]; ng],
        ..Default::default()
    };
    let a = on.frame(&pose, Some(&res)).unwrap();
    let a0 = on.frame(&pose, None).unwrap();
    let b = off.frame(&pose, Some(&res)).unwrap();
    let comp = on.composition();
    assert!(comp.len() > 50, "{} junction body Gaussians", comp.len());
    let mut junction = vec![false; on.body_range().len()];
    comp.body.iter().for_each(|&i| junction[i as usize] = true);
    // Far from the garment, the body is untouched by composition and residual.
    for i in on.body_range() {
        if !junction[i] {
            assert_eq!(a.means[i], a0.means[i]);
            assert_eq!(a.means[i], b.means[i]);
        }
    }
    // At the junction: distance from each strongly attached body Gaussian to its nearest
    // garment neighbour, after the kick frame, with and without composition.
    let canon = on.canonical_means();
    let nb = on.body_range().len();
    let (mut worst_on, mut worst_off) = (0.0f32, 0.0f32);
    for k in 0..comp.len() {
        if comp.strength(k) < 0.8 {
            continue;
        }
        let bi = comp.body[k] as usize;
        let row = comp.offsets[k] as usize..comp.offsets[k + 1] as usize;
        let gi = nb + comp.garment[row.start] as usize;
        let d0 = dist(canon[bi], canon[gi]);
        worst_on = worst_on.max(dist(a.means[bi], a.means[gi]) - d0);
        worst_off = worst_off.max(dist(b.means[bi], b.means[gi]) - d0);
    }
    assert!(
        worst_on < 0.012,
        "junction opens by {worst_on} m with composition"
    );
    assert!(
        worst_off > 0.02,
        "junction opens by only {worst_off} m without composition"
    );
}

/// Covariance R diag(exp(2 log s)) R^T of a stored Gaussian.
fn covariance(q: [f32; 4], ls: [f32; 3]) -> glam::Mat3 {
    let r = glam::Mat3::from_quat(glam::Quat::from_xyzw(q[1], q[2], q[3], q[0]).normalize());
    r * glam::Mat3::from_diagonal(glam::Vec3::from(ls.map(|x| (2.0 * x).exp()))) * r.transpose()
}

#[test]
fn seam_closing_stretches_the_moved_gaussians_and_requery_keeps_surface_weights_on_the_body() {
    // The x-stretch is the covariance pushed through diag(k, 1, 1).
    let q = glam::Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1);
    let (quat, ls) = ([q.w, q.x, q.y, q.z], [-4.0f32, -4.5, -6.0]);
    let (q2, ls2) = avatar::continuity::stretch_gaussian_x(quat, ls, 2.5);
    let j = glam::Mat3::from_diagonal(glam::Vec3::new(2.5, 1.0, 1.0));
    let d = j * covariance(quat, ls) * j - covariance(q2, ls2);
    assert!(d.abs().to_cols_array().iter().all(|&e| e < 1e-8), "{d:?}");

    let model = body::builtin::builtin().unwrap();
    let body = CanonicalBody::new(model, &ShapeParams::Neutral).unwrap();
    let field = skinning_field(&body).unwrap();
    let av = skirt_avatar(model, N, true).unwrap();
    let g0 = &av.garments[0].gaussians;
    let means = g0.canonical_means(&body);
    let geom = SeamGeometry::new(&body, &means);
    let mut g = av.garments[0].clone();
    initialise_garment(&body, &mut g, Some(&field), &ContinuityOptions::ALL).unwrap();
    let closed = g.gaussians.canonical_means(&body);
    // Which Gaussians lie on the body, found here independently of the production code: brute
    // force distance to the nearest Da-pose body vertex, before and after closing.
    let verts = &body.da.vertices;
    let to_body = |p: [f32; 3]| {
        verts
            .iter()
            .map(|v| ((v[0] - p[0]).powi(2) + (v[1] - p[1]).powi(2) + (v[2] - p[2]).powi(2)).sqrt())
            .fold(f32::INFINITY, f32::min)
    };
    // The documented rule (`continuity::field_share`): within 1 cm of the surface and not moved
    // by the seam keeps the surface weights exactly; 4 cm or more off the body takes the field's.
    const ON_BODY: f32 = 0.01;
    const OFF_BODY: f32 = 0.04;
    let (mut widened, mut kept, mut to_field) = (0, 0, 0);
    let mut split = 0;
    for i in 0..means.len() {
        let k = geom.stretch(means[i]).clamp(0.25, 4.0);
        let (a, b) = (
            covariance(g0.quats[i], g0.log_scales[i]),
            covariance(g.gaussians.quats[i], g.gaussians.log_scales[i]),
        );
        if geom.gamma(means[i]) == 0.0 {
            assert_eq!(g.gaussians.quats[i], g0.quats[i]);
            assert_eq!(g.gaussians.log_scales[i], g0.log_scales[i]);
        } else {
            // Only the x extent changes: by the slope of the seam map, or, where that would
            // pass 2x (or 4 cm), by the bridging copies' share of it.
            let plan = avatar::continuity::bridge::bridge(k, a.x_axis.x.sqrt());
            let kx = plan.stretch;
            assert!(kx <= 2.0 + 1e-6 || plan.count == 1 && k <= 2.0 + 1e-6);
            assert!((b.x_axis.x - kx * kx * a.x_axis.x).abs() <= 1e-3 * a.x_axis.x + 1e-9);
            assert!((b.y_axis.y - a.y_axis.y).abs() <= 1e-3 * a.y_axis.y + 1e-9);
            // Issue 21: no Gaussian is stretched beyond 2x, nor widened past 4 cm.
            assert!(
                b.x_axis.x <= 4.0 * a.x_axis.x * (1.0 + 1e-3),
                "row {i}: {k}"
            );
            assert!(b.x_axis.x.sqrt() <= 0.04f32.max(a.x_axis.x.sqrt()) * (1.0 + 1e-3));
            widened += (kx > 1.2) as usize;
            split += (plan.count > 1) as usize;
        }
        let row = |s: &body::SkinWeights| {
            let r = s.offsets[i] as usize..s.offsets[i + 1] as usize;
            s.joints[r.clone()]
                .iter()
                .copied()
                .zip(s.weights[r].iter().copied())
                .collect::<Vec<_>>()
        };
        let unmoved = closed[i] == means[i];
        let d = to_body(closed[i]);
        if unmoved && d <= ON_BODY * 0.99 {
            // On the body and untouched by the seam: exactly the surface weights.
            let (a, b) = (row(&g0.skin), row(&g.gaussians.skin));
            assert_eq!(a.len(), b.len());
            for (x, y) in a.iter().zip(&b) {
                assert!(
                    x.0 == y.0 && (x.1 - y.1).abs() < 1e-5,
                    "row {i}: {a:?} vs {b:?}"
                );
            }
            kept += 1;
        } else if d >= OFF_BODY * 1.01 {
            // Off the body: the field's weights, so not the surface row it started with.
            to_field += (row(&g0.skin) != row(&g.gaussians.skin)) as usize;
        }
    }
    assert!(
        widened > 100 && split > 20,
        "only {widened} Gaussians widened across the legs, {split} split into copies"
    );
    assert!(
        kept > 500 && to_field > 100,
        "kept {kept}, field {to_field}"
    );
}

/// New garment weights (the skinning adapter's) re-blend the junction body rows when
/// composition blends skinning: the garment's own weights give back the same skin, a changed
/// garment row changes the junction body rows near it, and the rows far from the garment stay.
#[test]
fn set_garment_skin_reblends_the_junction_body_rows() {
    let model = body::builtin::builtin().unwrap();
    let av = skirt_avatar(model, 6000, true).unwrap();
    let mut anim = Animator::new(model, &av, &AnimatorOptions::full()).unwrap();
    assert!(!anim.composition().is_empty());
    let before = anim.skin().clone();
    let nb = anim.len() - anim.num_garment();
    let own = rows_from(&before, nb);
    anim.set_garment_skin(own.clone()).unwrap();
    assert_eq!(
        anim.skin(),
        &before,
        "the garment's own rows must be a no-op"
    );
    // Every garment Gaussian follows the pelvis only: the junction rows move toward it.
    let pelvis = body::SkinWeights {
        offsets: (0..=own.num_points() as u32).collect(),
        joints: vec![0; own.num_points()],
        weights: vec![1.0; own.num_points()],
    };
    anim.set_garment_skin(pelvis).unwrap();
    let after = anim.skin().clone();
    let junction: std::collections::HashSet<u32> =
        anim.composition().body.iter().copied().collect();
    let row = |s: &body::SkinWeights, i: usize| {
        let (a, b) = (s.offsets[i] as usize, s.offsets[i + 1] as usize);
        (s.joints[a..b].to_vec(), s.weights[a..b].to_vec())
    };
    let mut changed = 0;
    for i in 0..nb {
        if junction.contains(&(i as u32)) {
            changed += usize::from(row(&before, i) != row(&after, i));
        } else {
            assert_eq!(
                row(&before, i),
                row(&after, i),
                "body row {i} is no junction"
            );
        }
    }
    assert!(
        changed > 0,
        "no junction row followed the new garment weights"
    );
}

/// Rows `start..` of `skin` as their own weights.
fn rows_from(skin: &body::SkinWeights, start: usize) -> body::SkinWeights {
    let base = skin.offsets[start];
    body::SkinWeights {
        offsets: skin.offsets[start..].iter().map(|o| o - base).collect(),
        joints: skin.joints[base as usize..].to_vec(),
        weights: skin.weights[base as usize..].to_vec(),
    }
}
