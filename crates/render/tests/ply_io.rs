//! PLY reading/writing in the INRIA 3DGS layout.

mod common;

use common::random_scene;
use render::ply::{parse_ply, ply_bytes};
use render::{read_ply, render, write_ply, RenderOptions};
use std::path::Path;

#[test]
fn round_trip_renders_identically_for_all_degrees() {
    let dir = tempfile::tempdir().unwrap();
    for degree in 0..=3 {
        let (cloud, cam) = random_scene(60, degree, 30 + degree as u64, 48, 40);
        let path = dir.path().join(format!("c{degree}.ply"));
        write_ply(&path, &cloud).unwrap();
        let back = read_ply(&path).unwrap();
        assert_eq!(back, cloud, "degree {degree}");
        let a = render(&cloud, &cam, &RenderOptions::default()).unwrap();
        let b = render(&back, &cam, &RenderOptions::default()).unwrap();
        assert_eq!(a.rgb.data, b.rgb.data);
    }
    // No temp file is left behind by the atomic write.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 4, "{names:?}");
}

#[test]
fn header_lists_inria_properties() {
    let (cloud, _) = random_scene(2, 3, 1, 8, 8);
    let bytes = ply_bytes(&cloud).unwrap();
    let text = String::from_utf8_lossy(
        &bytes[..bytes.windows(10).position(|w| w == b"end_header").unwrap()],
    )
    .to_string();
    let props: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("property float "))
        .collect();
    assert_eq!(props.len(), 62);
    assert_eq!(
        &props[..9],
        &["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"]
    );
    assert_eq!(props[9], "f_rest_0");
    assert_eq!(props[53], "f_rest_44");
    assert_eq!(
        &props[54..],
        &["opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"]
    );
    // f_rest is channel-major: f_rest_0 is coefficient 1 of red, f_rest_15 coefficient 1 of green.
    let body = &bytes[text.len() + "end_header\n".len()..];
    let f = |j: usize| f32::from_le_bytes(body[j * 4..j * 4 + 4].try_into().unwrap());
    assert_eq!(f(9), cloud.sh[3]);
    assert_eq!(f(9 + 15), cloud.sh[4]);
    assert_eq!(f(9 + 1), cloud.sh[6]);
}

/// A PLY with reordered, extra (uchar, double) properties and a leading element with a list.
#[test]
fn reads_reordered_extra_and_double_properties() {
    let mut h = String::from("ply\nformat binary_little_endian 1.0\ncomment test\n");
    h += "element camera 1\nproperty list uchar int ids\n";
    h += "element vertex 2\n";
    let props = [
        ("double", "opacity"),
        ("float", "rot_3"),
        ("float", "rot_2"),
        ("float", "rot_1"),
        ("float", "rot_0"),
        ("uchar", "red"),
        ("float", "scale_2"),
        ("float", "scale_1"),
        ("float", "scale_0"),
        ("float", "f_dc_2"),
        ("float", "f_dc_1"),
        ("float", "f_dc_0"),
        ("double", "z"),
        ("float", "y"),
        ("float", "x"),
    ];
    for (t, n) in props {
        h += &format!("property {t} {n}\n");
    }
    h += "end_header\n";
    let mut b = h.into_bytes();
    b.push(2);
    b.extend_from_slice(&7i32.to_le_bytes());
    b.extend_from_slice(&8i32.to_le_bytes());
    for v in 0..2 {
        let base = v as f32 * 100.0;
        b.extend_from_slice(&((base + 1.0) as f64).to_le_bytes());
        for j in 0..4 {
            b.extend_from_slice(&(base + 10.0 + j as f32).to_le_bytes());
        }
        b.push(255);
        for j in 0..3 {
            b.extend_from_slice(&(base + 20.0 + j as f32).to_le_bytes());
        }
        for j in 0..3 {
            b.extend_from_slice(&(base + 30.0 + j as f32).to_le_bytes());
        }
        b.extend_from_slice(&((base + 42.0) as f64).to_le_bytes());
        b.extend_from_slice(&(base + 41.0).to_le_bytes());
        b.extend_from_slice(&(base + 40.0).to_le_bytes());
    }
    let c = parse_ply(Path::new("mem.ply"), &b).unwrap();
    assert_eq!(c.len(), 2);
    assert_eq!(c.sh_degree, 0);
    assert_eq!(c.means[1], [140.0, 141.0, 142.0]);
    assert_eq!(c.quats[0], [13.0, 12.0, 11.0, 10.0]);
    assert_eq!(c.log_scales[0], [22.0, 21.0, 20.0]);
    assert_eq!(&c.sh[0..3], &[32.0, 31.0, 30.0]);
    assert_eq!(c.logit_opacities, vec![1.0, 101.0]);
}

fn err_of(bytes: &[u8]) -> String {
    parse_ply(Path::new("bad.ply"), bytes)
        .unwrap_err()
        .to_string()
}

#[test]
fn malformed_files_give_clear_errors() {
    let (cloud, _) = random_scene(3, 1, 1, 8, 8);
    let good = ply_bytes(&cloud).unwrap();
    let e = err_of(&good[..good.len() - 5]);
    assert!(e.contains("bad.ply") && e.contains("truncated"), "{e}");
    let e = err_of(b"hello\nend_header\n");
    assert!(e.contains("first line must be 'ply'"), "{e}");
    let e = err_of(b"ply\nformat ascii 1.0\nelement vertex 0\nend_header\n");
    assert!(e.contains("ASCII"), "{e}");
    let e = err_of(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nend_header\n",
    );
    assert!(e.contains("'y' is missing"), "{e}");
    let text = String::from_utf8_lossy(&good).replace("property float x\n", "property uchar x\n");
    let e = err_of(text.as_bytes());
    assert!(e.contains("'x' has type U8"), "{e}");
    let text = String::from_utf8_lossy(&good).replace("property float f_rest_8\n", "");
    let e = err_of(text.as_bytes());
    assert!(e.contains("f_rest"), "{e}");
    let e = err_of(b"ply\nformat binary_little_endian 1.0\nelement vertex x\nend_header\n");
    assert!(e.contains("count"), "{e}");
    let e = err_of(b"no header at all");
    assert!(e.contains("end_header"), "{e}");
    let e = read_ply(Path::new("/nonexistent/x.ply"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/x.ply"), "{e}");
}
