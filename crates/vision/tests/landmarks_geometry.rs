//! The crop geometry: ROI affine and its inverse, MediaPipe's ROI rule, and
//! sampling/warping on a letterbox ROI that is the identity.

use image::{Rgb, RgbImage};
use vision::landmarks::sample::{crop_input, warp_to_image};
use vision::landmarks::{Roi, CROP};

#[test]
fn affine_round_trips() {
    let roi = Roi {
        centre: [400.0, 610.5],
        size: 900.0,
        rotation: 0.37,
    };
    for &(u, v) in &[
        (0.0f32, 0.0f32),
        (128.0, 128.0),
        (10.5, 250.25),
        (256.0, 3.0),
    ] {
        let p = roi.crop_to_image(u, v);
        let c = roi.image_to_crop(p[0], p[1]);
        assert!(
            (c[0] - u).abs() < 1e-3 && (c[1] - v).abs() < 1e-3,
            "{u},{v} -> {c:?}"
        );
    }
    // The crop centre is the ROI centre; its side length is the ROI size.
    let c = roi.crop_to_image(128.0, 128.0);
    assert!((c[0] - 400.0).abs() < 1e-4 && (c[1] - 610.5).abs() < 1e-4);
    let a = roi.crop_to_image(0.0, 0.0);
    let b = roi.crop_to_image(256.0, 0.0);
    assert!(((b[0] - a[0]).hypot(b[1] - a[1]) - 900.0).abs() < 1e-2);
}

#[test]
fn mediapipe_roi_rule() {
    // Size point straight above the centre: no rotation, side 2 * 100 * 1.25.
    let r = Roi::from_aux([300.0, 400.0], [300.0, 300.0], 1.25);
    assert!(r.rotation.abs() < 1e-6);
    assert!((r.size - 250.0).abs() < 1e-4);
    // The crop's top-centre lies above the centre at half the side.
    let t = r.crop_to_image(128.0, 0.0);
    assert!((t[0] - 300.0).abs() < 1e-3 && (t[1] - 275.0).abs() < 1e-3);
    // Size point to the right: the person lies on its side, rotation +90 degrees,
    // and the crop's up axis points along +x in the photo.
    let r = Roi::from_aux([300.0, 400.0], [380.0, 400.0], 1.25);
    assert!((r.rotation - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    let t = r.crop_to_image(128.0, 0.0);
    assert!((t[0] - 400.0).abs() < 1e-3 && (t[1] - 400.0).abs() < 1e-3);
    // Crop axes in the photo for vectors (world landmark rotation).
    let v = r.rotate_to_image([0.0, -1.0]);
    assert!((v[0] - 1.0).abs() < 1e-6 && v[1].abs() < 1e-6);
}

#[test]
fn letterbox_of_a_crop_sized_image_is_the_identity() {
    let mut img = RgbImage::new(CROP as u32, CROP as u32);
    for (x, y, p) in img.enumerate_pixels_mut() {
        *p = Rgb([
            (x * 7 % 256) as u8,
            (y * 3 % 256) as u8,
            ((x + y) % 256) as u8,
        ]);
    }
    let roi = Roi::letterbox(CROP as u32, CROP as u32);
    let input = crop_input(&img, &roi);
    for (k, p) in img.pixels().enumerate() {
        for c in 0..3 {
            assert!((input[k * 3 + c] - p.0[c] as f32 / 255.0).abs() < 1e-5);
        }
    }
    let map: Vec<f32> = (0..CROP * CROP).map(|k| (k % 97) as f32).collect();
    let back = warp_to_image(&map, &roi, CROP as u32, CROP as u32, -1.0, |x| x);
    for (a, b) in map.iter().zip(&back) {
        assert!((a - b).abs() < 1e-4);
    }
}

#[test]
fn letterbox_pads_the_short_side() {
    // A 100x200 image: the square is 200 wide, the image occupies crop columns 64..192.
    let img = RgbImage::from_pixel(100, 200, Rgb([255, 255, 255]));
    let roi = Roi::letterbox(100, 200);
    let input = crop_input(&img, &roi);
    let at = |i: usize, j: usize| input[(i * CROP + j) * 3];
    assert_eq!(at(128, 10), 0.0);
    assert!((at(128, 128) - 1.0).abs() < 1e-6);
    assert_eq!(at(128, 250), 0.0);
    let p = roi.crop_to_image(64.0, 0.0);
    assert!(p[0].abs() < 1e-4 && p[1].abs() < 1e-4);
}
