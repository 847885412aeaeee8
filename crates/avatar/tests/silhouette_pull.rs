//! `front::pull_inside_silhouette`: surface samples whose centres project onto the person
//! mask's edge (or just beyond it) end a pixel inside it, at the same depth, and the rest do
//! not move.

mod common;

use avatar::backbone::front::{pull_inside_silhouette, MaskRoom, PullInput};
use avatar::backbone::visibility::project_all;
use avatar::imaging::Projector;
use avatar::{sample_canonical, CanonicalBody, SampleOptions};
use body::ShapeParams;
use synth::GarmentKind;

#[test]
fn centres_on_the_edge_move_a_pixel_inside_and_the_others_stay() {
    let syn = common::synthetic(200, GarmentKind::Trousers, 256);
    let s = &syn.subject;
    let model = body::builtin::builtin().unwrap();
    let cb = CanonicalBody::new(model, &ShapeParams::Macro(s.spec.macro_sliders())).unwrap();
    let mut g = sample_canonical(
        &cb,
        &SampleOptions {
            count: 6000,
            ..Default::default()
        },
    )
    .unwrap();
    let transforms = cb.transforms_to(&s.poses[0]).unwrap();
    let cam = &s.cameras[0];
    let proj = Projector::new(cam);
    let (posed, _) = g.posed_cloud(&cb, &transforms).unwrap();
    let before = project_all(&proj, &posed.means);
    // The mask: the fitted body's own silhouette, so its rim samples sit on the edge.
    let mesh = cb.posed_mesh(&transforms).unwrap();
    let raster = render::rasterize_mesh(&mesh, &model.faces, cam).unwrap();
    let mask: Vec<f32> = raster
        .face_id
        .iter()
        .map(|&f| (f != render::mesh::NO_FACE) as u8 as f32)
        .collect();
    let room = MaskRoom::new(&mask, proj.width, proj.height);
    let mut uvz = before.clone();
    let max_shift = 3.0;
    let moved = pull_inside_silhouette(
        &mut g,
        &mut uvz,
        &PullInput {
            body: &cb,
            transforms: &transforms,
            room: &room,
            proj: &proj,
        },
        max_shift,
    )
    .unwrap();
    assert!(moved > 50, "only {moved} of {} moved", g.len());
    // The reported positions are where the posed Gaussians now project.
    let (posed, _) = g.posed_cloud(&cb, &transforms).unwrap();
    let after = project_all(&proj, &posed.means);
    let inside = |[x, y, _]: [f32; 3]| proj.pixel(x, y).is_some_and(|p| mask[p] >= 0.5);
    let (mut changed, mut outside_after) = (0, 0);
    for i in 0..g.len() {
        let d =
            ((after[i][0] - before[i][0]).powi(2) + (after[i][1] - before[i][1]).powi(2)).sqrt();
        // Reprojection agrees with the reported position to float32 rounding of a
        // metres-to-pixels round trip (well under a hundredth of a pixel).
        assert!(
            (after[i][0] - uvz[i][0]).abs() < 0.01 && (after[i][1] - uvz[i][1]).abs() < 0.01,
            "{i}: reprojected {:?}, reported {:?}",
            after[i],
            uvz[i]
        );
        assert!(
            (after[i][2] - before[i][2]).abs() < 1e-4,
            "{i}: depth changed"
        );
        if d > 1e-3 {
            changed += 1;
            assert!(d <= max_shift + 0.01, "{i}: moved {d} px");
            if !inside(after[i]) {
                outside_after += 1;
            }
        }
    }
    // A centre just under the margin moves by less than the thousandth of a pixel counted.
    assert!(
        changed <= moved && moved - changed <= moved / 100,
        "{changed} of {moved}"
    );
    assert_eq!(outside_after, 0, "moved Gaussians left outside the mask");
}
