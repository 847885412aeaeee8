//! The shared real photos re-rendered from their own cameras with the default reconstruction
//! (pixel-aligned front, silhouette pull, 50 refinement steps): PSNR inside the person mask
//! and the silhouette IoU stay at what they reached (measured 2026-12-25, BENCHMARKS "Real
//! photos: the silhouette's edge"): pleated_skirt 32.18 / 0.979, sweater_jeans 23.87 / 0.981,
//! basketball_shorts 28.85 / 0.980, black_outfit 25.89 / 0.977. The floors sit about 1 dB and
//! 0.012 under, so a regression of the edge handling fails while float noise across machines
//! (refinement is deterministic for a given build) does not.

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
        ("pleated_skirt.png", 31.1),
        ("sweater_jeans.png", 22.8),
        ("basketball_shorts.png", 27.8),
        ("black_outfit.jpg", 24.8),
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
            n.silhouette_iou >= 0.965,
            "{name}: IoU {}",
            n.silhouette_iou
        );
    }
}
