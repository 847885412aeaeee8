//! The shared real photos each become an avatar with one garment layer per garment: the main
//! (lower) garment and the top worn over it, each at least a tenth of the garment Gaussians,
//! the top above the lower garment on the body.

use pipeline::photo::{reconstruct_photo, ReconstructOptions};
use pipeline::Models;

#[test]
fn each_shared_photo_gets_a_layer_per_garment() {
    let Some(photos) = testkit::shared(
        "each_shared_photo_gets_a_layer_per_garment",
        "photos",
        "pleated_skirt.png",
    ) else {
        return;
    };
    let models = Models::load().expect("models");
    let opts = ReconstructOptions {
        gaussians: 12_000,
        ..Default::default()
    };
    for (name, main) in [
        ("pleated_skirt.png", Some("skirt")),
        ("sweater_jeans.png", Some("trousers")),
        ("black_outfit.jpg", Some("trousers")),
        // Long shorts over black tights, a white hem band between them.
        ("basketball_shorts.png", Some("shorts")),
    ] {
        let made = reconstruct_photo(&models, &photos.join(name), &opts, &|_| {}).expect(name);
        let av = made.avatar();
        let cats: Vec<&str> = av
            .garments
            .iter()
            .map(|g| g.description.category.as_str())
            .collect();
        eprintln!(
            "{name}: {:?}",
            av.garments
                .iter()
                .map(|g| (
                    g.name.as_str(),
                    g.description.category.as_str(),
                    g.gaussians.len()
                ))
                .collect::<Vec<_>>()
        );
        assert_eq!(cats.len(), 2, "{name}: {cats:?}");
        if let Some(m) = main {
            assert_eq!(cats[0], m, "{name}");
        }
        assert_eq!(cats[1], "top", "{name}");
        let body = &made.reconstruction.body;
        let total: usize = av.garments.iter().map(|g| g.gaussians.len()).sum();
        let mean_height = |g: &avatar::GarmentAsset| {
            let a = g.gaussians.anchors(body);
            a.iter().map(|p| p[1]).sum::<f32>() / a.len().max(1) as f32
        };
        for g in &av.garments {
            assert!(
                g.gaussians.len() * 10 >= total,
                "{name}: {} holds {} of {total}",
                g.name,
                g.gaussians.len()
            );
        }
        assert!(
            mean_height(&av.garments[1]) > mean_height(&av.garments[0]),
            "{name}: the top sits below the lower garment"
        );
    }
}
