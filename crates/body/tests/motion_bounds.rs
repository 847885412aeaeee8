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
    let header = "{'descr': '<f8', 'fortran_order': False, 'shape': (3000000, 165), }";
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    let pad = 64 - (10 + header.len() + 1) % 64;
    let hlen = header.len() + pad + 1;
    npy.extend_from_slice(&(hlen as u16).to_le_bytes());
    npy.extend_from_slice(header.as_bytes());
    npy.extend(std::iter::repeat_n(b' ', pad));
    npy.push(b'\n');
    npy.extend_from_slice(&[0u8; 64]);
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
