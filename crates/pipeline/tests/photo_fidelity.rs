//! The shared real photos re-rendered from their own cameras with the default reconstruction
//! (pixel-aligned front, silhouette pull, 50 refinement steps of the seen Gaussians and of the
//! shapes of the hidden ones at the silhouette, against the photo and its edge's matte, the
//! background-coloured Gaussians on the mask's border dropped after each stage): PSNR inside
//! the person mask and the silhouette IoU stay at what they reached (measured 2026-12-25,
//! BENCHMARKS "Real photos: the hidden Gaussians' shapes, the matte and the border"):
//! pleated_skirt 32.44 / 0.974, sweater_jeans 27.70 / 0.970, basketball_shorts 28.69 / 0.972,
//! black_outfit 26.15 / 0.972, with no background-coloured Gaussian left on a border. The
//! floors sit about 1 dB and 0.015 under, so a regression of the edge handling fails while
//! float noise across machines (refinement is deterministic for a given build, but AVX2 and
//! AVX-512 kernels round differently) does not; the drop repeats until none is left, so
//! none may be.

use pipeline::photo::{reconstruct_photo, ReconstructOptions};
use pipeline::Models;

#[test]
fn shared_photos_rerender_like_their_photos() {
    let Some(photos) = testkit::shared(
        "shared_photos_rerender_like_their_photos",
        "photos",
        "pleated_skirt.png",
    ) else {
        return;
    };
    let models = Models::load().expect("models");
    let opts = ReconstructOptions::default();
    for (name, psnr_floor) in [
        ("pleated_skirt.png", 31.4),
        ("sweater_jeans.png", 26.7),
        ("basketball_shorts.png", 27.7),
        ("black_outfit.jpg", 25.1),
    ] {
        let made = reconstruct_photo(&models, &photos.join(name), &opts, &|_| {}).expect(name);
        let (_, n) = avatar::debug::rerender(
            &made.reconstruction,
            &made.analysis.photo,
            &made.analysis.parse.mask,
        )
        .expect(name);
        eprintln!(
            "{name}: PSNR {:.2} dB in the mask, IoU {:.3}, {} of {} border Gaussians background-coloured",
            n.psnr_in_mask, n.silhouette_iou, n.border_background, n.border_gaussians
        );
        assert!(
            n.psnr_in_mask >= psnr_floor,
            "{name}: PSNR {}",
            n.psnr_in_mask
        );
        assert!(
            n.border_background == 0,
            "{name}: {} of {} border Gaussians background-coloured",
            n.border_background,
            n.border_gaussians
        );
        assert!(
            n.silhouette_iou >= 0.955,
            "{name}: IoU {}",
            n.silhouette_iou
        );
    }
}
