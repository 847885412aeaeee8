//! The trainer end to end on a tiny synthetic set: losses are finite, a seed gives the same
//! weights, a resumed run continues exactly where the uninterrupted one goes, and the
//! evaluation rows behave (an untrained module changes nothing).

use std::path::Path;

use synth::{DatasetOptions, GarmentKind, MakeOptions};
use train::data::TrainSet;
use train::eval::{evaluate, EvalModels, EvalOptions, EvalTable, EvalVariant};
use train::trainer::{TrainOptions, Trainer};

fn write_set(out: &Path) {
    write_set_split(out, 2, 0.5);
}

fn write_set_split(out: &Path, subjects: usize, test_fraction: f32) {
    let mut make = MakeOptions {
        frames: 6,
        size: 64,
        ramp: 1,
        ..Default::default()
    };
    make.sim.blend_in = 1;
    make.sim.settle = 1;
    make.sim.substeps = 4;
    let opts = DatasetOptions {
        subjects,
        seed: 3,
        views: 1,
        make,
        garments: Some(vec![GarmentKind::Skirt]),
        motion: Some("kick".into()),
        test_fraction,
    };
    synth::write_dataset(&opts, out, &|| {}).unwrap();
}

/// The small synthetic set in a fresh temporary folder (kept alive by the returned guard).
fn small_set() -> (tempfile::TempDir, TrainSet) {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("set");
    write_set(&data);
    let set = TrainSet::open(&data).unwrap();
    (dir, set)
}

fn options(iterations: usize) -> TrainOptions {
    TrainOptions {
        iterations,
        gaussians: 3000,
        seed: 5,
        ..Default::default()
    }
}

#[test]
fn training_is_seeded_resumable_and_evaluates() {
    let (dir, set) = small_set();
    let model = body::builtin::builtin().unwrap();
    let cfg = dynamics::DynamicsConfig::default();

    // Four steps straight.
    let mut a = Trainer::new(model, &set, cfg.clone(), options(4), &|_| {}).unwrap();
    for _ in 0..4 {
        let r = a.step().unwrap();
        assert!(
            r.image.is_finite() && r.image > 0.0,
            "image loss {}",
            r.image
        );
        assert!(r.regular.is_finite() && r.shading.is_finite());
    }
    let pa = dir.path().join("a.ckpt");
    a.save(&pa).unwrap();

    // Two steps, save, resume, two more: the same weights as four straight.
    let mut b = Trainer::new(model, &set, cfg.clone(), options(4), &|_| {}).unwrap();
    b.step().unwrap();
    b.step().unwrap();
    let pb = dir.path().join("b.ckpt");
    b.save(&pb).unwrap();
    drop(b);
    let mut b = Trainer::resume(model, &set, &pb, None, &|_| {}).unwrap();
    assert_eq!(b.iteration, 2);
    while b.iteration < 4 {
        b.step().unwrap();
    }
    b.save(&pb).unwrap();
    let (_, ta) = dynamics::checkpoint::read(&pa).unwrap();
    let (_, tb) = dynamics::checkpoint::read(&pb).unwrap();
    assert!(ta == tb, "resumed run differs from the uninterrupted one");

    // The trained module moved away from zero residuals.
    let trained = dynamics::Dynamics::load(&pa).unwrap();
    let untrained = dynamics::Dynamics::new(&cfg, 5).unwrap();
    assert_ne!(trained.tensors(), untrained.tensors());

    // Evaluation: an untrained module animates like plain LBS (up to the adapter keeping the top
    // 8 joints per Gaussian), so "w/o dynamic" and "full" rows nearly coincide; the baseline differs.
    let sheets = tempfile::tempdir().unwrap();
    let opts = EvalOptions {
        gaussians: 3000,
        frames_per_sequence: 2,
        canvas: 64,
        max_sequences: None,
        all_sequences: false,
        sheets: Some(sheets.path().to_path_buf()),
    };
    let rows = [
        EvalVariant::Baseline,
        EvalVariant::NoDynamics,
        EvalVariant::Full,
    ];
    let report = evaluate(model, &set, full(&untrained), &rows, None, &opts, &|_| {}).unwrap();
    let t = &report.table;
    assert_eq!(t.len(), 3);
    // The per-sequence and per-view tables split the same frames.
    let nv = set.sequences[0].num_views();
    assert_eq!(report.views.len(), nv);
    let frames = |tables: &mut dyn Iterator<Item = &EvalTable>| -> usize {
        tables.map(|tb| tb[2].1.frames).sum()
    };
    assert_eq!(
        frames(&mut report.sequences.iter().map(|(_, tb)| tb)),
        t[2].1.frames
    );
    assert_eq!(frames(&mut report.views.iter()), t[2].1.frames);
    let mean_of_views = report
        .views
        .iter()
        .map(|tb| tb[2].1.psnr.unwrap() * tb[2].1.frames as f64)
        .sum::<f64>()
        / t[2].1.frames as f64;
    assert!((mean_of_views - t[2].1.psnr.unwrap()).abs() < 1e-9);
    // One contact sheet per sequence and view: 2 frames down, the truth and 3 rows across.
    for (id, _) in &report.sequences {
        for view in 0..nv {
            let p = sheets.path().join(format!("{id}_view{view}.png"));
            let img = image::open(&p).unwrap();
            assert_eq!(
                (img.width(), img.height()),
                (4 * 64, 2 * 64),
                "{}",
                p.display()
            );
        }
    }
    assert!(!sheets_staging(sheets.path()).exists());
    let opts = EvalOptions {
        sheets: None,
        ..opts
    };
    assert!(t
        .iter()
        .all(|(_, m)| m.frames == 2 && m.psnr.is_some_and(f64::is_finite)));
    // The untrained adapter keeps each Gaussian's top 8 joints, renormalised (plus its 1e-6
    // floor): the rows agree to a rounding of the weights, far below 0.01 dB.
    let (a, b) = (t[1].1.psnr.unwrap(), t[2].1.psnr.unwrap());
    assert!(
        (a - b).abs() < 0.01,
        "w/o dynamic {a} vs untrained full {b}"
    );
    let (a, b) = (t[1].1.garment_psnr.unwrap(), t[2].1.garment_psnr.unwrap());
    assert!(
        (a - b).abs() < 0.01,
        "garment: w/o dynamic {a} vs untrained full {b}"
    );
    // `all_sequences` evaluates the training sequences too (a set held out whole).
    let all = EvalOptions {
        all_sequences: true,
        ..opts.clone()
    };
    let n_all = set.sequences.len();
    let t_all = evaluate(
        model,
        &set,
        full(&untrained),
        &rows[..1],
        None,
        &all,
        &|_| {},
    )
    .unwrap()
    .table;
    assert_eq!(t_all[0].1.frames, 2 * n_all * set.sequences[0].num_views());
    // Rows needing the module refuse to run without one.
    assert!(evaluate(
        model,
        &set,
        EvalModels::default(),
        &rows,
        None,
        &opts,
        &|_| {}
    )
    .is_err());
}

/// Only the full model.
fn full(d: &dynamics::Dynamics) -> EvalModels<'_> {
    EvalModels {
        full: Some(d),
        no_shading: None,
    }
}

#[test]
fn batched_steps_draw_their_samples_and_resume_exactly() {
    let (dir, set) = small_set();
    let model = body::builtin::builtin().unwrap();
    let cfg = dynamics::DynamicsConfig::default();
    let opts = TrainOptions {
        batch: 2,
        ..options(2)
    };
    let mut a = Trainer::new(model, &set, cfg.clone(), opts.clone(), &|_| {}).unwrap();
    for _ in 0..2 {
        let r = a.step().unwrap();
        assert!(r.image.is_finite() && r.image > 0.0, "{}", r.image);
    }
    let pa = dir.path().join("a.ckpt");
    a.save(&pa).unwrap();
    // Two samples per step, two draws (sequence, then frame and view) per sample.
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(train::trainer::sidecars(&pa).0).unwrap())
            .unwrap();
    assert_eq!(state["samples_drawn"], 8);
    assert_eq!(state["options"]["batch"], 2);

    // One step, save, resume, one more: the same weights.
    let mut b = Trainer::new(model, &set, cfg.clone(), opts.clone(), &|_| {}).unwrap();
    b.step().unwrap();
    let pb = dir.path().join("b.ckpt");
    b.save(&pb).unwrap();
    drop(b);
    let mut b = Trainer::resume(model, &set, &pb, None, &|_| {}).unwrap();
    b.step().unwrap();
    b.save(&pb).unwrap();
    let (_, ta) = dynamics::checkpoint::read(&pa).unwrap();
    let (_, tb) = dynamics::checkpoint::read(&pb).unwrap();
    assert!(
        ta == tb,
        "resumed batched run differs from the uninterrupted one"
    );

    // Not the same run as one sample per step.
    let mut c = Trainer::new(model, &set, cfg.clone(), options(2), &|_| {}).unwrap();
    c.step().unwrap();
    c.step().unwrap();
    let pc = dir.path().join("c.ckpt");
    c.save(&pc).unwrap();
    let (_, tc) = dynamics::checkpoint::read(&pc).unwrap();
    assert!(ta != tc, "batch 2 trained exactly like batch 1");

    let zero = TrainOptions { batch: 0, ..opts };
    let e = Trainer::new(model, &set, cfg, zero, &|_| {}).err().unwrap();
    assert!(e.to_string().contains("batch"), "{e}");
}

/// Where `evaluate` stages the contact sheets of `dir` while it runs.
fn sheets_staging(dir: &Path) -> std::path::PathBuf {
    std::path::PathBuf::from(format!("{}.partial", dir.display()))
}

fn remove_pngs(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            remove_pngs(&p);
        } else if p.extension().is_some_and(|x| x == "png") {
            std::fs::remove_file(&p).unwrap();
        }
    }
}

#[test]
fn a_failed_evaluation_leaves_no_contact_sheets() {
    let (dir, set) = small_set();
    let model = body::builtin::builtin().unwrap();
    let untrained = dynamics::Dynamics::new(&dynamics::DynamicsConfig::default(), 5).unwrap();
    // The second sequence's images vanish after the set was opened: the first sequence's
    // sheets are already drawn when its reconstruction fails.
    assert_eq!(set.sequences.len(), 2);
    remove_pngs(&set.sequences[1].root);
    // An existing folder (as a user's would be) stays as it was.
    let out = dir.path().join("sheets");
    std::fs::create_dir(&out).unwrap();
    let opts = EvalOptions {
        gaussians: 3000,
        frames_per_sequence: 1,
        canvas: 32,
        all_sequences: true,
        sheets: Some(out.clone()),
        ..Default::default()
    };
    let e = evaluate(
        model,
        &set,
        full(&untrained),
        &[EvalVariant::NoDynamics],
        None,
        &opts,
        &|_| {},
    )
    .map(|_| ())
    .expect_err("the second sequence has no frames");
    assert!(e.to_string().contains(".png"), "{e}");
    assert_eq!(
        std::fs::read_dir(&out).unwrap().count(),
        0,
        "a failed evaluation left sheets in {}",
        out.display()
    );
    assert!(
        !sheets_staging(&out).exists(),
        "the staging folder was left"
    );
}

/// Training learns: on the tiny set the image loss of the last steps is below that of the
/// first, and the trained module's garment PSNR on the sequence it trained on beats the
/// untrained module's (which animates like plain LBS).
#[test]
fn training_lowers_the_loss_and_raises_garment_psnr_on_its_own_sequence() {
    // One subject, no test split: training and evaluation see the same sequence.
    let dir = tempfile::tempdir().unwrap();
    write_set_split(&dir.path().join("set"), 1, 0.0);
    let set = TrainSet::open(&dir.path().join("set")).unwrap();
    let model = body::builtin::builtin().unwrap();
    let cfg = dynamics::DynamicsConfig::default();
    const STEPS: usize = 150;
    const BLOCK: usize = 15;
    let mut t = Trainer::new(model, &set, cfg.clone(), options(STEPS), &|_| {}).unwrap();
    let mut losses = Vec::with_capacity(STEPS);
    while t.iteration < STEPS {
        losses.push(t.step().unwrap().image);
    }
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let (first, last) = (mean(&losses[..BLOCK]), mean(&losses[STEPS - BLOCK..]));
    eprintln!("image loss: first {BLOCK} steps {first:.5}, last {BLOCK} {last:.5}");
    assert!(last < 0.95 * first, "loss did not fall: {first} -> {last}");

    let path = dir.path().join("m.ckpt");
    t.save(&path).unwrap();
    let trained = dynamics::Dynamics::load(&path).unwrap();
    let untrained = dynamics::Dynamics::new(&cfg, 5).unwrap();
    let opts = EvalOptions {
        gaussians: 3000,
        frames_per_sequence: 3,
        canvas: 64,
        max_sequences: None,
        all_sequences: true,
        sheets: None,
    };
    let rows = [EvalVariant::Full];
    let garment = |d: &dynamics::Dynamics| {
        let r = evaluate(model, &set, full(d), &rows, None, &opts, &|_| {}).unwrap();
        let m = &r.table[0].1;
        eprintln!("psnr {:?} garment {:?}", m.psnr, m.garment_psnr);
        m.garment_psnr.unwrap()
    };
    let (before, after) = (garment(&untrained), garment(&trained));
    eprintln!("garment PSNR: untrained {before:.3} dB, trained {after:.3} dB");
    assert!(
        after > before + 0.1,
        "garment PSNR did not rise: {before} -> {after}"
    );
}
