//! The body-part map of the built-in body: parts where they belong, crotch above the knees
//! above the ankles, depth finite exactly on the body.

use body::ShapeParams;
use vision::parts::{part_map, BodyPart};
use vision::segment::synthetic::{arms_down_pose, frame_camera};

#[test]
fn parts_are_where_they_belong() {
    let model = body::builtin::builtin().expect("model");
    let posed = model
        .forward(&ShapeParams::Neutral, &arms_down_pose())
        .expect("pose");
    let cam = frame_camera(&posed.vertices, false, 200, 320).expect("camera");
    let pm = part_map(model, &posed.vertices, &cam).expect("part map");
    if let Some(dir) = std::env::var_os("VISION_DEBUG_DIR") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).expect("dir");
        pm.to_rgb_image()
            .save(dir.join("parts_front.png"))
            .expect("png");
    }
    println!(
        "crotch {} knee {} ankle {}",
        pm.crotch_y, pm.knee_y, pm.ankle_y
    );
    let hip_y = pm.joints_2d[1][1];
    assert!(hip_y < pm.crotch_y && pm.crotch_y < pm.knee_y && pm.knee_y < pm.ankle_y);
    // The crotch is a little below the hip joints (a few % of the body height).
    assert!(
        pm.crotch_y - hip_y < 0.06 * 0.86 * 320.0,
        "crotch {} hip {hip_y}",
        pm.crotch_y
    );
    // Mean row of each part: head parts on top, feet at the bottom.
    let mean_row = |p: BodyPart| {
        let (mut s, mut n) = (0.0, 0.0);
        for (i, &l) in pm.labels.iter().enumerate() {
            if l == p {
                s += (i / pm.width) as f64;
                n += 1.0;
            }
        }
        assert!(n > 0.0, "no {p:?} pixels");
        s / n
    };
    let order = [
        BodyPart::Face,
        BodyPart::Torso,
        BodyPart::Legs,
        BodyPart::Feet,
    ];
    for pair in order.windows(2) {
        assert!(mean_row(pair[0]) < mean_row(pair[1]), "{pair:?}");
    }
    assert!(mean_row(BodyPart::HeadBack) < mean_row(BodyPart::Face));
    // In a front view the face shows more than the head top; from the back the reverse.
    let back_cam = frame_camera(&posed.vertices, true, 200, 320).expect("camera");
    let back = part_map(model, &posed.vertices, &back_cam).expect("part map");
    assert!(pm.count(BodyPart::Face) > pm.count(BodyPart::HeadBack));
    assert!(back.count(BodyPart::Face) < back.count(BodyPart::HeadBack) / 4);
    for (d, l) in pm.depth.iter().zip(&pm.labels) {
        assert_eq!(d.is_finite(), *l != BodyPart::Background);
    }
    // The image-left leg of a front view is the body's right leg.
    let row = pm.knee_y as usize;
    let first_leg = (0..pm.width)
        .map(|x| row * pm.width + x)
        .find(|&i| pm.labels[i] == BodyPart::Legs)
        .expect("leg pixels in the knee row");
    assert_eq!(pm.is_left(first_leg), Some(false));
}

#[test]
fn wrong_vertex_count_is_an_error() {
    let model = body::builtin::builtin().expect("model");
    let posed = model
        .forward(&ShapeParams::Neutral, &arms_down_pose())
        .expect("pose");
    let cam = frame_camera(&posed.vertices, false, 64, 64).expect("camera");
    let err = part_map(model, &posed.vertices[..10], &cam).expect_err("short");
    assert!(err.to_string().contains("10 posed vertices"), "{err}");
}
