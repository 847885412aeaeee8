//! Frame rates and frame counts are bounded before anything is allocated for them: a huge
//! resample, a huge procedural fps and an `.npz` whose header declares millions of frames are
//! each refused at once, naming the option or key.

use body::motion::{procedural, resolve_motion, ProceduralKind, MAX_FRAMES};
use std::io::Write;

#[test]
fn a_resample_past_the_frame_limit_is_refused() {
    let mut m = procedural(ProceduralKind::Walk, 30.0, None).unwrap();
    m.fps = 1e-6; // a file claiming one frame per 11.6 days
    let err = m.resample(30.0).unwrap_err().to_string();
    assert!(
        err.contains("more than the") && err.contains(&MAX_FRAMES.to_string()),
        "{err}"
    );
    let err = m.resample(1e9).unwrap_err().to_string();
    assert!(err.contains("resample fps") && err.contains("240"), "{err}");
}

#[test]
fn a_procedural_fps_past_the_limit_is_refused() {
    let err = procedural(ProceduralKind::Kick, 1e9, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("kick") && err.contains("240"), "{err}");
    let err = resolve_motion("walk", 0.0).unwrap_err().to_string();
    assert!(err.contains("walk"), "{err}");
    let err = procedural(ProceduralKind::Walk, 30.0, Some(MAX_FRAMES + 1))
        .unwrap_err()
        .to_string();
    assert!(err.contains("more than the"), "{err}");
}

/// An `.npz` whose `poses` header declares 3,000,000 x 165 values (4 GB as f64) but holds a
/// few bytes: refused from the header, before any of it is read.
#[test]
fn an_npz_declaring_millions_of_frames_is_refused_from_its_header() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.npz");
    let npy = npy_bytes(
        "{'descr': '<f8', 'fortran_order': False, 'shape': (3000000, 165), }",
        &[0.0; 8],
    );
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let opts =
        zip::write::FileOptions::default().compression_method(zip::CompressionMethod::Stored);
    zip.start_file("poses.npy", opts).unwrap();
    zip.write_all(&npy).unwrap();
    zip.finish().unwrap();
    let err = body::motion::load_motion(&path).unwrap_err().to_string();
    assert!(
        err.contains("huge.npz") && err.contains("poses") && err.contains("3000000"),
        "{err}"
    );
}

/// An `.npy` member holding `values` (f64, stored in that order) under `header`'s shape and
/// order.
fn npy_bytes(header: &str, values: &[f64]) -> Vec<u8> {
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    let pad = 64 - (10 + header.len() + 1) % 64;
    let hlen = header.len() + pad + 1;
    npy.extend_from_slice(&(hlen as u16).to_le_bytes());
    npy.extend_from_slice(header.as_bytes());
    npy.extend(std::iter::repeat_n(b' ', pad));
    npy.push(b'\n');
    for v in values {
        npy.extend_from_slice(&v.to_le_bytes());
    }
    npy
}

/// `fortran_order: True` arrays are read in their own order: the same 2 x 3 matrix stored
/// column-major and row-major reads back equal.
#[test]
fn fortran_ordered_arrays_are_read_in_their_order() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("orders.npz");
    // [[0, 1, 2], [10, 11, 12]]
    let c = npy_bytes(
        "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }",
        &[0.0, 1.0, 2.0, 10.0, 11.0, 12.0],
    );
    let f = npy_bytes(
        "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }",
        &[0.0, 10.0, 1.0, 11.0, 2.0, 12.0],
    );
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let opts =
        zip::write::FileOptions::default().compression_method(zip::CompressionMethod::Stored);
    zip.start_file("c.npy", opts).unwrap();
    zip.write_all(&c).unwrap();
    zip.start_file("f.npy", opts).unwrap();
    zip.write_all(&f).unwrap();
    zip.finish().unwrap();
    let mut npz = body::npz::Npz::open(&path).unwrap();
    let a = npz.get("c").unwrap().unwrap();
    let b = npz.get("f").unwrap().unwrap();
    assert_eq!(a.shape, vec![2, 3]);
    assert_eq!(b.shape, vec![2, 3]);
    assert_eq!(a.data, vec![0.0, 1.0, 2.0, 10.0, 11.0, 12.0]);
    assert_eq!(
        b.data, a.data,
        "the Fortran-ordered copy reads the same matrix"
    );
    // Three axes: element (i, j, k) of a 2 x 3 x 2 array is 100 i + 10 j + k.
    let dims = [2u64, 3, 2];
    let mut col_major = Vec::new();
    for k in 0..2 {
        for j in 0..3 {
            for i in 0..2 {
                col_major.push((100 * i + 10 * j + k) as f64);
            }
        }
    }
    let row: Vec<f64> = body::npz::fortran_to_row_major(&col_major, &dims);
    let want: Vec<f64> = (0..2)
        .flat_map(|i| (0..3).flat_map(move |j| (0..2).map(move |k| (100 * i + 10 * j + k) as f64)))
        .collect();
    assert_eq!(row, want);
}
