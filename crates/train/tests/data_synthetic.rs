//! The synthetic layout: a tiny `synth::write_dataset` set opens as sequences with the subjects'
//! cameras, poses, shape, τ and input frame; frames load; broken files are named in errors.

use std::path::Path;
use synth::dataset::Dataset;
use synth::{DatasetOptions, GarmentKind, MakeOptions};
use train::data::{ImageKind, Layout, Source, TrainSet};
use train::TrainError;

const SIZE: u32 = 32;
const FRAMES: usize = 2;

fn write_set(out: &Path) {
    let mut make = MakeOptions {
        frames: FRAMES,
        size: SIZE,
        ramp: 1,
        ..Default::default()
    };
    make.sim.blend_in = 1;
    make.sim.settle = 1;
    make.sim.substeps = 2;
    let opts = DatasetOptions {
        subjects: 2,
        seed: 7,
        views: 2,
        make,
        garments: Some(vec![GarmentKind::Skirt, GarmentKind::Trousers]),
        motion: Some("walk".into()),
        test_fraction: 0.5,
    };
    synth::write_dataset(&opts, out, &|| {}).unwrap();
}

fn err_of(dir: &Path) -> String {
    match TrainSet::open(dir) {
        Ok(_) => panic!("opened, expected an error"),
        Err(e @ TrainError::Data { .. }) => e.to_string(),
        Err(e) => panic!("expected TrainError::Data, got {e:?}"),
    }
}

#[test]
fn a_synthetic_set_opens_as_sequences() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("set");
    write_set(&out);
    let set = TrainSet::open(&out).unwrap();
    let ds = Dataset::open(&out).unwrap();
    assert_eq!(set.layout, Layout::Synthetic);
    assert_eq!(set.sequences.len(), 2);
    assert_eq!(set.train().len(), 1);
    assert_eq!(set.test().len(), 1);
    assert_eq!(set.split, ds.split);
    for s in &set.sequences {
        let subject = ds.subject(&s.id).unwrap();
        assert_eq!(s.root, out.join(&s.id));
        assert_eq!(s.frames, FRAMES);
        assert_eq!(s.fps, subject.meta.fps);
        assert_eq!(s.num_views(), 2);
        for v in 0..2 {
            assert_eq!(s.camera(v, 1).unwrap(), &subject.cameras[v]);
            assert!(!s.views[v].is_per_frame());
        }
        assert_eq!(s.poses, subject.motion.poses);
        assert_eq!(
            s.shape,
            body::ShapeParams::Macro(subject.meta.spec.macro_sliders())
        );
        assert_eq!(s.input, (0, 0));
        assert_eq!(s.targets().len(), 2 * FRAMES - 1);
        assert!(s.has_garment_masks());
        assert!(matches!(s.source, Source::Synthetic(_)));
        assert_eq!(s.description.source, "synthetic truth");
        assert!(vision::describe::CATEGORIES.contains(&s.description.category.as_str()));
        assert!(vision::describe::TEXTURES.contains(&s.description.texture.as_str()));
    }
    let skirt = set.get("subject_0000").unwrap();
    assert_eq!(skirt.description.category, "skirt");
    assert!(skirt.description.skirt_like);
    let trousers = set.get("subject_0001").unwrap();
    assert_eq!(trousers.description.category, "trousers");
    assert!(!trousers.description.skirt_like);
    assert_eq!(trousers.description.length.as_deref(), Some("ankle"));

    let f = skirt.load_input().unwrap();
    assert_eq!((f.width, f.height), (SIZE, SIZE));
    assert_eq!(f.rgb.len(), 3 * f.pixels());
    assert!(f.rgb.iter().all(|x| (0.0..=1.0).contains(x)));
    let person = f.person.iter().filter(|&&x| x > 0.5).count();
    let garment = f
        .garment
        .as_ref()
        .unwrap()
        .iter()
        .filter(|&&x| x > 0.5)
        .count();
    assert!(
        person > 20 && garment > 2,
        "person {person}, garment {garment}"
    );
    // The same pixels as the synth reader gives.
    let subject = ds.subject("subject_0000").unwrap();
    let rgb = subject.rgb(1, 1).unwrap();
    let f = skirt.load_frame(1, 1).unwrap();
    assert_eq!(
        f.rgb[..30],
        rgb.as_raw()[..30]
            .iter()
            .map(|&x| x as f32 / 255.0)
            .collect::<Vec<_>>()[..]
    );
    assert_eq!(
        skirt.image_path(1, 1, ImageKind::Rgb).unwrap(),
        subject.image_path(1, "rgb", 1)
    );

    // Broken files are named.
    let view1 = out.join("subject_0001/frames/view_1");
    std::fs::remove_file(view1.join("garment_0001.png")).unwrap();
    std::fs::remove_file(view1.join("rgb_0001.png")).unwrap();
    let e = err_of(&out);
    assert!(
        e.contains("view_1/rgb_0001.png") && e.contains("2 of 12"),
        "{e}"
    );
    image::GrayImage::new(SIZE, SIZE)
        .save(view1.join("garment_0001.png"))
        .unwrap();
    image::RgbImage::new(SIZE + 2, SIZE)
        .save(view1.join("rgb_0001.png"))
        .unwrap();
    let e = err_of(&out);
    assert!(e.contains("rgb_0001.png") && e.contains("34x32"), "{e}");
    image::RgbImage::new(SIZE, SIZE)
        .save(view1.join("rgb_0001.png"))
        .unwrap();
    TrainSet::open(&out).unwrap();
    let cam = out.join("subject_0000/cameras/view_1.json");
    let good = std::fs::read(&cam).unwrap();
    std::fs::write(&cam, "{\"width\": 32}").unwrap();
    let e = err_of(&out);
    assert!(e.contains("view_1.json"), "{e}");
    std::fs::write(&cam, good).unwrap();
    std::fs::remove_file(out.join("subject_0000/motion.npz")).unwrap();
    let e = err_of(&out);
    assert!(e.contains("motion.npz"), "{e}");
    std::fs::write(out.join("dataset.json"), "{\"format_version\": 1}").unwrap();
    let e = err_of(&out);
    assert!(e.contains("dataset.json"), "{e}");
}
