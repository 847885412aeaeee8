//! `forwardrobe train` / `eval` / `animate --model`: bad inputs give a clear error naming the
//! file, a non-zero exit and no output.

use std::process::Command;

fn forwardrobe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_forwardrobe"))
}

fn fails_naming(args: &[&str], needle: &str) {
    let out = forwardrobe().args(args).output().unwrap();
    assert!(!out.status.success(), "{args:?} succeeded");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(needle), "{args:?}: {err}");
}

#[test]
fn train_and_eval_reject_missing_or_unknown_datasets() {
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("m.ckpt");
    let missing = dir.path().join("no_such_set");
    let m = missing.to_str().unwrap();
    fails_naming(
        &["train", "--data", m, "-o", ckpt.to_str().unwrap()],
        "no_such_set",
    );
    assert!(!ckpt.exists());
    // A folder that is no dataset: says what it looked for.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let e = empty.to_str().unwrap();
    fails_naming(
        &["train", "--data", e, "-o", ckpt.to_str().unwrap()],
        "dataset.json",
    );
    assert!(!ckpt.exists());
    fails_naming(&["eval", "--data", e], "dataset.json");
    fails_naming(&["eval"], "--data");
    // The "w/o shading" row's model: only with --ablation, and only one trained without the
    // shading branch (the shipped checkpoint has it), checked before the dataset.
    let shipped = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../dynamics/assets/garment_dynamics.ckpt"
    );
    fails_naming(
        &["eval", "--data", e, "--no-shading-model", shipped],
        "only used by --ablation",
    );
    let ablation = [
        "eval",
        "--data",
        e,
        "--ablation",
        "--no-shading-model",
        shipped,
    ];
    fails_naming(&ablation, "trained with the shading branch");
    fails_naming(&ablation, "garment_dynamics.ckpt");
    // An options file with a misspelt weight, or one that is not JSON: named, nothing trained.
    let opts = dir.path().join("weights.json");
    std::fs::write(&opts, br#"{"image": {"l1": 2.0, "silhuette": 1.0}}"#).unwrap();
    let o = opts.to_str().unwrap();
    let c = ckpt.to_str().unwrap();
    fails_naming(
        &["train", "--data", e, "-o", c, "--options", o],
        "image.silhuette",
    );
    fails_naming(
        &["train", "--data", e, "-o", c, "--options", o],
        "weights.json",
    );
    std::fs::write(&opts, b"{ not json").unwrap();
    fails_naming(
        &["train", "--data", e, "-o", c, "--options", o],
        "not valid JSON",
    );
    assert!(!ckpt.exists());
    // Resume without a checkpoint.
    fails_naming(
        &[
            "train",
            "--data",
            e,
            "-o",
            ckpt.to_str().unwrap(),
            "--resume",
        ],
        "m.ckpt",
    );
    fails_naming(
        &["train", "--data", e, "-o", c, "--resume", "--no-shading"],
        "drop --no-shading",
    );
    fails_naming(
        &["train", "--data", e, "-o", c, "--resume", "--batch", "2"],
        "drop --batch",
    );
    // Every option a resumed run would ignore is refused, each by name.
    fails_naming(
        &[
            "train", "--data", e, "-o", c, "--resume", "--lr", "0.01", "--seed", "3",
        ],
        "drop --lr, --seed",
    );
    fails_naming(
        &["train", "--data", e, "-o", c, "--batch", "0"],
        "--batch is 0; expected 1..=1024",
    );
}

#[test]
fn a_bad_checkpoint_is_named_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let model = body::builtin::builtin().unwrap();
    let av = avatar::animate::fixture::skirt_avatar(model, 3000, true).unwrap();
    let fwr = dir.path().join("a.fwr");
    av.save(&fwr, model).unwrap();
    let bad = dir.path().join("garbage.ckpt");
    std::fs::write(&bad, b"not a checkpoint at all").unwrap();
    let gif = dir.path().join("out.gif");
    let args = [
        "animate",
        fwr.to_str().unwrap(),
        "--motion",
        "kick",
        "--frames",
        "2",
        "--size",
        "48",
        "--camera",
        "front",
        "--model",
        bad.to_str().unwrap(),
        "-o",
        gif.to_str().unwrap(),
    ];
    fails_naming(&args, "garbage.ckpt");
    assert!(!gif.exists());
    // A checkpoint of another architecture.
    let cfg = dynamics::DynamicsConfig {
        hidden: 32,
        ..Default::default()
    };
    let other = dir.path().join("other.ckpt");
    dynamics::Dynamics::new(&cfg, 1)
        .unwrap()
        .save(&other)
        .unwrap();
    let loaded = dynamics::Dynamics::load_expecting(&other, &dynamics::DynamicsConfig::default());
    let msg = loaded.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(
        msg.contains("other.ckpt") && msg.contains("hidden"),
        "{msg}"
    );
    // The shipped checkpoint drives the animation by default; --no-dynamics switches it off.
    for extra in [&[][..], &["--no-dynamics"][..]] {
        let out = forwardrobe()
            .args(&args[..10])
            .args(extra)
            .args(["-o", gif.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(gif.exists());
        std::fs::remove_file(&gif).unwrap();
    }
}
