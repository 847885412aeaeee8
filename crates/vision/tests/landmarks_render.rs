//! MediaPipe on a rendered person (the built-in body, skin with a shirt and
//! trousers, flat-shaded on a grey background) and the bad-input cases.

use body::{MacroSliders, Pose, ShapeParams};
use image::{Rgb, RgbImage};
use vision::fit::solve::fit_camera;
use vision::fit::{fit_body, FitObservations, FitOptions};
use vision::landmarks::{parse_file, parse_person, ParseOptions};
use vision::VisionError;

struct Render {
    img: RgbImage,
    joints_2d: Vec<[f32; 2]>,
    height_px: f32,
}

fn render_person(pose: &Pose, w: u32, h: u32, focal: f32) -> Render {
    let model = body::builtin::builtin().unwrap();
    let posed = model
        .forward(&ShapeParams::Macro(MacroSliders::default()), pose)
        .unwrap();
    let cam = fit_camera(w, h, focal);
    let r = render::rasterize_mesh(&posed.vertices, &model.faces, &cam).unwrap();
    // Dominant joint per vertex chooses the clothing colour.
    let n = model.num_vertices();
    let mut dom = vec![0usize; n];
    for (v, d) in dom.iter_mut().enumerate() {
        *d = model
            .skin
            .influences(v)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |x| x.0);
    }
    let colour = |j: usize| -> [f32; 3] {
        match j {
            0 | 1 | 2 | 4 | 5 => [0.15, 0.2, 0.45], // trousers
            3 | 6 | 9 | 13 | 14 | 16 | 17 => [0.8, 0.15, 0.15], // shirt
            7 | 8 | 10 | 11 => [0.1, 0.1, 0.1],     // shoes
            _ => [0.85, 0.64, 0.52],                // skin
        }
    };
    let mut img = RgbImage::from_pixel(w, h, Rgb([150, 155, 160]));
    for (k, &f) in r.face_id.iter().enumerate() {
        if f == render::mesh::NO_FACE {
            continue;
        }
        let face = model.faces[f as usize];
        let b = r.bary[k];
        let vi = face[(0..3).max_by(|&x, &y| b[x].total_cmp(&b[y])).unwrap()] as usize;
        let p: Vec<[f32; 3]> = face.iter().map(|&v| posed.vertices[v as usize]).collect();
        let e1 = [0, 1, 2].map(|c| p[1][c] - p[0][c]);
        let e2 = [0, 1, 2].map(|c| p[2][c] - p[0][c]);
        let nrm = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2])
            .sqrt()
            .max(1e-12);
        let shade = 0.35 + 0.65 * (nrm[2] / len).abs();
        let c = colour(dom[vi]);
        img.put_pixel(
            (k % w as usize) as u32,
            (k / w as usize) as u32,
            Rgb(c.map(|x| (x * shade * 255.0) as u8)),
        );
    }
    let joints_2d = posed
        .joints
        .iter()
        .map(|p| {
            let z = -p[2];
            [
                focal * p[0] / z + w as f32 * 0.5,
                focal * -p[1] / z + h as f32 * 0.5,
            ]
        })
        .collect();
    let height_px = vision::fit::solve::projected_height(&posed.vertices, &cam);
    Render {
        img,
        joints_2d,
        height_px,
    }
}

fn standing() -> Pose {
    let mut p = Pose::rest();
    p.axis_angle[16] = [0.0, 0.0, -1.2];
    p.axis_angle[17] = [0.0, 0.0, 1.2];
    p.axis_angle[18] = [0.0, -0.3, 0.0];
    p.axis_angle[19] = [0.0, 0.3, 0.0];
    p.translation = [0.0, 0.05, -3.2];
    p
}

#[test]
fn rendered_person_is_found_and_fitted() {
    let r = render_person(&standing(), 480, 720, 900.0);
    let parse = parse_person(&r.img, &ParseOptions::default()).unwrap();
    assert!(parse.presence > 0.5, "presence {}", parse.presence);
    // BlazePose shoulders, hips, knees, ankles near the SMPL-X joints (body left = image right).
    let pairs = [
        (11, 16),
        (12, 17),
        (23, 1),
        (24, 2),
        (25, 4),
        (26, 5),
        (27, 7),
        (28, 8),
    ];
    let mut worst: f32 = 0.0;
    for (lm, j) in pairs {
        let l = parse.landmarks[lm];
        let p = r.joints_2d[j];
        worst = worst.max((l.x - p[0]).hypot(l.y - p[1]) / r.height_px);
    }
    eprintln!("worst landmark offset {:.1} % of height", 100.0 * worst);
    assert!(worst < 0.08, "worst landmark offset {worst}");
    let mask_px = parse.mask.iter().filter(|&&m| m > 0.5).count();
    assert!(mask_px > 5000, "mask {mask_px}");
    // The fitter on the network's output reprojects within 3 % of the height.
    let model = body::builtin::builtin().unwrap();
    let fit = fit_body(
        model,
        &FitObservations::from_parse(&parse),
        Some(&parse.mask),
        &FitOptions::default(),
    )
    .unwrap();
    eprintln!(
        "fit 2D {:.2} %, iou {:?}",
        100.0 * fit.reprojection_rel,
        fit.silhouette_iou
    );
    assert!(fit.reprojection_rel < 0.03);
    assert!(fit.silhouette_iou.unwrap() > 0.6);
}

#[test]
fn grayscale_is_accepted() {
    let r = render_person(&standing(), 480, 720, 900.0);
    let gray = image::DynamicImage::ImageRgb8(r.img).to_luma8();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gray.png");
    gray.save(&path).unwrap();
    let (_, parse) = parse_file(&path, &ParseOptions::default()).unwrap();
    assert!(parse.presence > 0.5);
}

#[test]
fn cut_at_the_knees_warns() {
    let mut p = standing();
    p.translation = [0.0, -0.75, -2.2];
    let r = render_person(&p, 480, 720, 900.0);
    let parse = parse_person(&r.img, &ParseOptions::default()).unwrap();
    eprintln!("warnings {:?}", parse.warnings);
    let w = parse.warnings.join("; ");
    assert!(w.contains("partial body") && w.contains("ankle"), "{w}");
}

#[test]
fn empty_scene_has_no_person() {
    let img = RgbImage::from_pixel(400, 600, Rgb([120, 130, 140]));
    match parse_person(&img, &ParseOptions::default()) {
        Err(VisionError::NoPerson(m)) => eprintln!("{m}"),
        other => panic!("expected NoPerson, got {other:?}"),
    }
}

#[test]
fn of_two_people_the_larger_is_parsed_and_person_1_is_the_other() {
    // A near person on the left and a smaller, farther one on the right.
    let near = render_person(&standing(), 480, 720, 900.0);
    let mut far_pose = standing();
    far_pose.translation[2] -= 1.5;
    let far = render_person(&far_pose, 480, 720, 900.0);
    let mut img = RgbImage::from_pixel(960, 720, Rgb([150, 155, 160]));
    image::imageops::overlay(&mut img, &near.img, 0, 0);
    image::imageops::overlay(&mut img, &far.img, 480, 0);
    let centre_x = |p: &vision::landmarks::PersonParse| {
        let hips = [p.landmarks[23].x, p.landmarks[24].x];
        (hips[0] + hips[1]) / 2.0
    };
    let largest = parse_person(&img, &ParseOptions::default()).unwrap();
    eprintln!("warnings {:?}", largest.warnings);
    assert_eq!(largest.people, 2, "{:?}", largest.warnings);
    assert!(
        centre_x(&largest) < 480.0,
        "the larger person is on the left"
    );
    assert!(largest.warnings.iter().any(|w| w.contains("2 people")));
    let other = parse_person(
        &img,
        &ParseOptions {
            person: 1,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(centre_x(&other) > 480.0, "person 1 is the one on the right");
    let e = parse_person(
        &img,
        &ParseOptions {
            person: 2,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--person 2") && e.contains("2 people"), "{e}");
}

#[test]
fn one_person_is_one_person() {
    let r = render_person(&standing(), 480, 720, 900.0);
    let p = parse_person(&r.img, &ParseOptions::default()).unwrap();
    assert_eq!(p.people, 1, "{:?}", p.warnings);
}

#[test]
fn tiny_and_corrupt_images_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let tiny = dir.path().join("tiny.png");
    RgbImage::new(40, 70).save(&tiny).unwrap();
    let e = parse_file(&tiny, &ParseOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("tiny.png") && e.contains("40x70"), "{e}");
    let bad = dir.path().join("bad.jpg");
    std::fs::write(&bad, b"\xff\xd8\xff\xe0 not really a jpeg").unwrap();
    let e = parse_file(&bad, &ParseOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.jpg"), "{e}");
    let missing = dir.path().join("missing.png");
    let e = parse_file(&missing, &ParseOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.png"), "{e}");
}
