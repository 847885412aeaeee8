//! The checkpoint shipped in `assets/` loads, has the default architecture and is trained
//! (its residual heads are no longer the zero initialisation).

use dynamics::{checkpoint, Dynamics, DynamicsConfig};

#[test]
fn the_shipped_checkpoint_is_a_trained_module_of_the_default_architecture() {
    let d = Dynamics::shipped().unwrap();
    assert!(checkpoint::architecture_diff(d.config(), &DynamicsConfig::default()).is_empty());
    let fresh = Dynamics::new(&DynamicsConfig::default(), 1).unwrap();
    let head = |x: &Dynamics| {
        x.tensors()
            .get("gauss_head.weight")
            .map(|t| t.values.iter().map(|v| v.abs()).sum::<f32>())
            .unwrap_or(0.0)
    };
    assert_eq!(head(&fresh), 0.0, "the untrained head starts at zero");
    assert!(
        head(&d) > 0.0,
        "the shipped head is still the zero initialisation"
    );
}

#[test]
fn the_shipped_ablation_has_no_shading_branch() {
    let d = Dynamics::shipped_no_shading().unwrap();
    assert!(checkpoint::architecture_diff(d.config(), &DynamicsConfig::default()).is_empty());
    assert_eq!(d.config().g_min, 1.0, "trained with --no-shading");
    assert!(Dynamics::shipped().unwrap().config().g_min < 1.0);
    assert_ne!(d.tensors(), Dynamics::shipped().unwrap().tensors());
}
