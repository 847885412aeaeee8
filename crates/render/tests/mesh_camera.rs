//! Mesh raster and camera JSON.

use render::mesh::NO_FACE;
use render::{rasterize_mesh, Camera};
use std::path::Path;

fn identity_cam(w: u32, h: u32, f: f32) -> Camera {
    Camera {
        width: w,
        height: h,
        fx: f,
        fy: f,
        cx: w as f32 / 2.0,
        cy: h as f32 / 2.0,
        viewmat: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ],
    }
}

#[test]
fn triangle_depth_face_and_barycentrics() {
    let cam = identity_cam(40, 30, 20.0);
    // A tilted triangle (depth varies) in front and a larger one behind it.
    let v = vec![
        [-0.5, -0.5, 2.0],
        [0.5, -0.5, 3.0],
        [0.0, 0.5, 2.5],
        [-3.0, -3.0, 5.0],
        [3.0, -3.0, 5.0],
        [0.0, 3.0, 5.0],
    ];
    let f = vec![[3, 4, 5], [0, 1, 2]];
    let r = rasterize_mesh(&v, &f, &cam).unwrap();
    let mut front = 0;
    for y in 0..30 {
        for x in 0..40 {
            let i = y * 40 + x;
            if r.face_id[i] == 1 {
                front += 1;
                let b = r.bary[i];
                // The barycentric point must re-project to the pixel centre and have the stored depth.
                let p: Vec<f32> = (0..3)
                    .map(|k| b[0] * v[0][k] + b[1] * v[1][k] + b[2] * v[2][k])
                    .collect();
                let u = 20.0 * p[0] / p[2] + 20.0;
                let w = 20.0 * p[1] / p[2] + 15.0;
                // f32 edge functions and 1/z interpolation on pixel-sized values: ~1e-5 px; 1e-3 is safe.
                assert!(
                    (u - (x as f32 + 0.5)).abs() < 1e-3 && (w - (y as f32 + 0.5)).abs() < 1e-3,
                    "{x},{y}: {u},{w}"
                );
                assert!((p[2] - r.depth[i]).abs() < 1e-4);
                assert!((b[0] + b[1] + b[2] - 1.0).abs() < 1e-5);
            } else if r.face_id[i] == 0 {
                assert!((r.depth[i] - 5.0).abs() < 1e-5);
            } else {
                assert_eq!(r.face_id[i], NO_FACE);
                assert!(r.depth[i].is_infinite());
            }
        }
    }
    assert!(front > 20, "front triangle covers {front} pixels");
    // Out-of-range indices are an error, not a panic.
    let e = rasterize_mesh(&v, &[[0, 1, 9]], &cam)
        .unwrap_err()
        .to_string();
    assert!(e.contains("vertex 9"), "{e}");
}

#[test]
fn camera_json_round_trip_and_errors() {
    let cam = Camera::look_at(
        [0.3, 1.0, 3.0],
        [0.0, 0.9, 0.0],
        [0.0, 1.0, 0.0],
        64,
        48,
        70.0,
        71.0,
    )
    .unwrap();
    let c = cam.centre();
    assert!((c[0] - 0.3).abs() < 1e-5 && (c[1] - 1.0).abs() < 1e-5 && (c[2] - 3.0).abs() < 1e-5);
    // The target projects to the principal point.
    let r = cam.rotation();
    let t = cam.translation();
    let p = [0.0f32, 0.9, 0.0];
    let pc: Vec<f32> = (0..3)
        .map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i])
        .collect();
    assert!(pc[0].abs() < 1e-5 && pc[1].abs() < 1e-5 && pc[2] > 0.0);
    // World up maps to image up (negative camera y).
    let up: f32 = r[1][1];
    assert!(up < 0.0);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cam.json");
    cam.save(&path).unwrap();
    let back = Camera::load(&path).unwrap();
    assert_eq!(back, cam);
    let bad = |s: &str| {
        Camera::from_json_str(s, Path::new("cam.json"))
            .unwrap_err()
            .to_string()
    };
    let e = bad(
        r#"{"width": 4, "height": 4, "K": [[1,0,2],[0,1,2]], "viewmat": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}"#,
    );
    assert!(e.contains("cam.json") && e.contains("K"), "{e}");
    let e = bad(
        r#"{"width": 4, "height": 4, "K": [[1,0,2],[0,1,2],[0,0,1]], "viewmat": [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}"#,
    );
    assert!(e.contains("viewmat"), "{e}");
    let e = bad(
        r#"{"width": 4, "K": [[1,0,2],[0,1,2],[0,0,1]], "viewmat": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}"#,
    );
    assert!(e.contains("height"), "{e}");
    let e = bad(
        r#"{"width": 4, "height": 4, "K": [[-1,0,2],[0,1,2],[0,0,1]], "viewmat": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}"#,
    );
    assert!(e.contains("fx"), "{e}");
}
