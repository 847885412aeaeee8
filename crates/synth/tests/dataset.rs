//! Dataset writing and reading back; bad input leaves nothing behind.

use synth::dataset::Dataset;
use synth::{DatasetOptions, GarmentKind, MakeOptions};

fn opts(subjects: usize, frames: usize) -> DatasetOptions {
    let mut make = MakeOptions {
        frames,
        size: 64,
        ..Default::default()
    };
    make.sim.blend_in = 3;
    make.sim.settle = 3;
    make.sim.substeps = 4;
    DatasetOptions {
        subjects,
        seed: 5,
        views: 2,
        make,
        garments: Some(vec![GarmentKind::Shorts, GarmentKind::Skirt]),
        motion: Some("walk".into()),
        test_fraction: 0.2,
    }
}

#[test]
fn writes_and_reads_back_a_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("set");
    synth::write_dataset(&opts(2, 3), &out, &|| {}).unwrap();
    let ds = Dataset::open(&out).unwrap();
    assert_eq!(ds.meta.subjects.len(), 2);
    assert_eq!(ds.split.train.len() + ds.split.test.len(), 2);
    assert_eq!(ds.split.test.len(), 1);
    let s = ds.subject(&ds.meta.subjects[1]).unwrap();
    assert_eq!(s.meta.garment, GarmentKind::Skirt);
    assert!(s.meta.description.skirt_like);
    assert_eq!(s.cameras.len(), 2);
    assert_eq!(s.motion.num_frames(), 3);
    let g = s.garment_frames().unwrap();
    assert_eq!(g.len(), 3);
    let pts = s.points().unwrap();
    assert_eq!(pts.labels.len(), s.meta.points);
    assert!(pts.labels.contains(&0) && pts.labels.contains(&1));
    // The garment mask lies inside the person mask, and both are non-empty.
    let person = s.mask(0, "person", 2).unwrap();
    let garment = s.mask(0, "garment", 2).unwrap();
    let np = person.iter().filter(|&&x| x).count();
    let ng = garment.iter().filter(|&&x| x).count();
    let outside = garment
        .iter()
        .zip(&person)
        .filter(|(g, p)| **g && !**p)
        .count();
    assert!(np > 200 && ng > 50, "person {np} garment {ng}");
    assert!(
        outside * 50 < ng,
        "{outside} garment pixels outside the person"
    );
    assert_eq!(s.rgb(1, 0).unwrap().dimensions(), (64, 64));
    // Same seed, same bytes.
    let out2 = dir.path().join("set2");
    synth::write_dataset(&opts(2, 3), &out2, &|| {}).unwrap();
    for f in [
        "subject_0001/garment_sim.bin",
        "subject_0001/frames/view_1/rgb_0002.png",
        "subject_0000/points.bin",
    ] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(out2.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn bad_input_is_a_clear_error_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("set");
    let e = synth::GarmentKind::from_name("cape")
        .unwrap_err()
        .to_string();
    assert!(e.contains("cape") && e.contains("skirt"), "{e}");
    let e = synth::write_dataset(&opts(1, 0), &out, &|| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("frames"), "{e}");
    let mut o = opts(1, 2);
    o.motion = Some(dir.path().join("missing.npz").to_string_lossy().to_string());
    let e = synth::write_dataset(&o, &out, &|| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.npz"), "{e}");
    let bad = dir.path().join("bad.npz");
    std::fs::write(&bad, b"not a zip").unwrap();
    o.motion = Some(bad.to_string_lossy().to_string());
    assert!(synth::write_dataset(&o, &out, &|| {}).is_err());
    // An output under a regular file cannot be created.
    let file = dir.path().join("file");
    std::fs::write(&file, b"x").unwrap();
    let e = synth::write_dataset(&opts(1, 2), &file.join("set"), &|| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("file"), "{e}");
    // Nothing was left: only the two files this test wrote.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
}
