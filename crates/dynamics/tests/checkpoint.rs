//! Checkpoints: bit-identical round trip, clear errors for other architectures, truncated files
//! and missing tensors.

mod common;

use dynamics::checkpoint::{self, FORMAT_VERSION};
use dynamics::{Dynamics, DynamicsConfig, DynamicsError};

fn trained_looking(cfg: &DynamicsConfig) -> Dynamics {
    let d = Dynamics::new(cfg, 2).unwrap();
    Dynamics::from_tensors(cfg, &common::perturbed(d.tensors(), 0.1, 8)).unwrap()
}

#[test]
fn round_trip_is_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dyn.safetensors");
    let cfg = DynamicsConfig {
        lambda_x: 0.07,
        ..Default::default()
    };
    let a = trained_looking(&cfg);
    a.save(&path).unwrap();
    let size = std::fs::metadata(&path).unwrap().len();
    assert!(size < 4 << 20, "checkpoint is {size} bytes");
    let b = Dynamics::load(&path).unwrap();
    assert_eq!(b.config(), &cfg);
    assert_eq!(a.tensors(), b.tensors());
    for (k, t) in a.tensors() {
        let u = &b.tensors()[k];
        assert!(t
            .values
            .iter()
            .zip(&u.values)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
    }
    let body = common::body();
    let f = common::asset(&body, 100, 3);
    let w = common::window(&cfg, 7);
    assert_eq!(
        a.residual(&f, None, &w, &common::sem()).unwrap(),
        b.residual(&f, None, &w, &common::sem()).unwrap()
    );
    // Saving the reloaded module again gives the same tensors; no temp files are left behind.
    let path2 = dir.path().join("again.safetensors");
    b.save(&path2).unwrap();
    let same = checkpoint::read(&path).unwrap() == checkpoint::read(&path2).unwrap();
    assert!(same, "re-saved checkpoint differs");
    // Byte for byte too, every time (safetensors' metadata map has no fixed order by itself).
    let bytes = std::fs::read(&path).unwrap();
    for k in 0..6 {
        let p = dir.path().join(format!("again{k}.safetensors"));
        b.save(&p).unwrap();
        assert!(
            std::fs::read(&p).unwrap() == bytes,
            "save {k} wrote other bytes"
        );
        std::fs::remove_file(&p).unwrap();
    }
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(names.len(), 2);
    let (header, _) = checkpoint::read(&path).unwrap();
    assert_eq!(header.format_version, FORMAT_VERSION);
    assert_eq!(header.num_params, a.num_params());
}

#[test]
fn the_trainer_can_reload_a_checkpoint_on_an_autodiff_device() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.safetensors");
    let cfg = DynamicsConfig::default();
    let a = trained_looking(&cfg);
    checkpoint::save_module(a.module(), &cfg, &path).unwrap();
    let dev = burn::tensor::Device::flex().autodiff();
    let (m, c) = checkpoint::load_module(&path, &dev).unwrap();
    assert_eq!(c, cfg);
    assert_eq!(&dynamics::weights::export(&m).unwrap(), a.tensors());
}

fn checkpoint_msg(e: DynamicsError, path: &std::path::Path) -> String {
    match e {
        DynamicsError::Checkpoint { path: p, msg } => {
            assert_eq!(p, path);
            let shown = DynamicsError::Checkpoint {
                path: p,
                msg: msg.clone(),
            }
            .to_string();
            assert!(shown.contains(&*path.to_string_lossy()), "{shown}");
            msg
        }
        other => panic!("expected a checkpoint error, got {other}"),
    }
}

#[test]
fn another_architecture_is_refused_with_what_differs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("small.safetensors");
    let small = DynamicsConfig {
        hidden: 32,
        motion_layers: 1,
        ..Default::default()
    };
    Dynamics::new(&small, 1).unwrap().save(&path).unwrap();
    let err = Dynamics::load_expecting(&path, &DynamicsConfig::default()).unwrap_err();
    let msg = checkpoint_msg(err, &path);
    assert!(
        msg.contains("hidden is 32 in the file, 64 expected"),
        "{msg}"
    );
    assert!(msg.contains("motion_layers"), "{msg}");
    // Without an expectation it loads with its own architecture.
    assert_eq!(Dynamics::load(&path).unwrap().config(), &small);

    // Tensors of another architecture under a header that claims the default one.
    let (_, tensors) = checkpoint::read(&path).unwrap();
    let bytes = checkpoint::to_bytes(&DynamicsConfig::default(), &tensors).unwrap();
    let liar = dir.path().join("liar.safetensors");
    std::fs::write(&liar, bytes).unwrap();
    let msg = checkpoint_msg(Dynamics::load(&liar).unwrap_err(), &liar);
    assert!(
        msg.contains("shape mismatch") || msg.contains("missing"),
        "{msg}"
    );
}

#[test]
fn truncated_and_incomplete_checkpoints_error_with_the_file_name() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("full.safetensors");
    let cfg = DynamicsConfig::default();
    let d = Dynamics::new(&cfg, 1).unwrap();
    d.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();

    let cut = dir.path().join("cut.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let msg = checkpoint_msg(Dynamics::load(&cut).unwrap_err(), &cut);
    assert!(msg.contains("truncated"), "{msg}");

    let tiny = dir.path().join("tiny.safetensors");
    std::fs::write(&tiny, &bytes[..5]).unwrap();
    checkpoint_msg(Dynamics::load(&tiny).unwrap_err(), &tiny);

    let mut tensors = d.tensors().clone();
    tensors.remove("gauss_mid.bias");
    let holey = dir.path().join("holey.safetensors");
    std::fs::write(&holey, checkpoint::to_bytes(&cfg, &tensors).unwrap()).unwrap();
    let msg = checkpoint_msg(Dynamics::load(&holey).unwrap_err(), &holey);
    assert!(msg.contains("missing tensor(s) gauss_mid.bias"), "{msg}");

    let missing = dir.path().join("nope.safetensors");
    match Dynamics::load(&missing).unwrap_err() {
        DynamicsError::Io { path, .. } => assert_eq!(path, missing),
        other => panic!("expected an I/O error, got {other}"),
    }
}

/// One NaN in a saved tensor is refused on load with the tensor, the count and the first index
/// (it used to load and write NaN Gaussians that animate dropped silently).
#[test]
fn a_non_finite_weight_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.ckpt");
    let cfg = DynamicsConfig::default();
    let mut tensors = Dynamics::new(&cfg, 2).unwrap().tensors().clone();
    let name = tensors.keys().next().unwrap().clone();
    let t = tensors.get_mut(&name).unwrap();
    t.values[3] = f32::NAN;
    t.values[5] = f32::INFINITY;
    checkpoint::save_tensors(&cfg, &tensors, &path).unwrap();
    let e = checkpoint::read(&path).unwrap_err().to_string();
    assert!(
        e.contains(&name) && e.contains("2 NaN or infinite") && e.contains("index 3"),
        "{e}"
    );
    assert!(e.contains("nan.ckpt"), "{e}");
}

/// A flipped bit in a saved checkpoint's tensor data fails its checksum, naming the file.
#[test]
fn a_flipped_byte_fails_the_checksum() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flip.ckpt");
    let cfg = DynamicsConfig::default();
    Dynamics::new(&cfg, 2).unwrap().save(&path).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    // The last byte is tensor data (safetensors puts the JSON header first).
    let n = bytes.len();
    bytes[n - 1] ^= 0x01;
    std::fs::write(&path, &bytes).unwrap();
    let e = checkpoint::read(&path).unwrap_err().to_string();
    assert!(
        e.contains("flip.ckpt") && e.contains("checksum") && e.contains("corrupt"),
        "{e}"
    );
}
