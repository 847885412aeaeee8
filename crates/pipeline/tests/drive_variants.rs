//! The drive switches change what is drawn: the dynamic module moves the garment (so
//! `--no-dynamics` differs from the default), and the monolithic baseline differs from both;
//! a checkpoint for the baseline is refused.

use pipeline::animate::{posed_frame, DriveOptions, DynamicsChoice};
use pipeline::Models;

/// The largest centre distance between two posed clouds of the same avatar, over the
/// Gaussians both hold: the seam closing's bridging copies come after the skirt's own (the
/// fixture's only garment, last), and the baseline has none.
fn max_shift(a: &render::GaussianCloud, b: &render::GaussianCloud) -> f32 {
    a.means
        .iter()
        .zip(&b.means)
        .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f32>().sqrt())
        .fold(0.0, f32::max)
}

#[test]
fn no_dynamics_and_baseline_each_change_the_posed_frame() {
    let models = Models::load().unwrap();
    let av = avatar::animate::fixture::skirt_avatar(models.body, 3000, true).unwrap();
    let drive = DriveOptions::new("kick");
    let full = posed_frame(&models, &av, &drive, 20).unwrap();
    let off = posed_frame(
        &models,
        &av,
        &DriveOptions {
            dynamics: DynamicsChoice::Off,
            ..drive.clone()
        },
        20,
    )
    .unwrap();
    let base = posed_frame(
        &models,
        &av,
        &DriveOptions {
            baseline: true,
            ..drive.clone()
        },
        20,
    )
    .unwrap();
    // The module's residuals move garment centres by millimetres to centimetres (its bound is
    // lambda_x); the baseline drops the seam closing, moving inner-thigh Gaussians by
    // centimetres.
    assert_eq!(full.means.len(), off.means.len());
    assert!(
        full.means.len() > base.means.len() && base.means.len() == 3000,
        "{} Gaussians with the closing's copies, {} in the baseline",
        full.means.len(),
        base.means.len()
    );
    let (d_off, d_base) = (max_shift(&full, &off), max_shift(&full, &base));
    eprintln!("max centre shift: no dynamics {d_off:.4} m, baseline {d_base:.4} m");
    assert!(
        d_off > 1e-3,
        "--no-dynamics left the frame as it was ({d_off} m)"
    );
    assert!(
        d_base > 1e-2,
        "--baseline left the frame as it was ({d_base} m)"
    );
    // The same settings give the same frame, bit for bit.
    let again = posed_frame(&models, &av, &drive, 20).unwrap();
    assert_eq!(full.means, again.means);
}

#[test]
fn a_checkpoint_for_the_baseline_is_refused() {
    let d = DriveOptions {
        baseline: true,
        dynamics: DynamicsChoice::Checkpoint("m.ckpt".into()),
        ..DriveOptions::new("kick")
    };
    let err = d.validate().unwrap_err().to_string();
    assert!(
        err.contains("--model") && err.contains("--baseline"),
        "{err}"
    );
}
