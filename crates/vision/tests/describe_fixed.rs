//! The fixed describer: from a category name and from a user JSON file (schema-checked).

use std::path::Path;

use vision::describe::{FixedDescriber, GarmentDescription};

#[test]
fn category_fills_skirt_like() {
    assert!(
        FixedDescriber::from_category("skirt")
            .expect("skirt")
            .description
            .skirt_like
    );
    assert!(
        FixedDescriber::from_category(" Dress ")
            .expect("dress")
            .description
            .skirt_like
    );
    let t = FixedDescriber::from_category("trousers")
        .expect("trousers")
        .description;
    assert!(!t.skirt_like);
    assert_eq!(t.source, "fixed");
    let err = FixedDescriber::from_category("kilt-ish").expect_err("unknown");
    assert!(err.to_string().contains("kilt-ish"), "{err}");
}

#[test]
fn json_file_round_trip_and_errors() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("tau.json");
    let d = GarmentDescription {
        category: "dress".into(),
        skirt_like: true,
        colour: "red".into(),
        colour_rgb: [200, 30, 40],
        texture: "dotted".into(),
        material: "cotton".into(),
        length: Some("midi".into()),
        source: "me".into(),
    };
    std::fs::write(&path, d.to_json_pretty()).expect("write");
    let back = FixedDescriber::from_json_file(&path)
        .expect("read")
        .description;
    assert_eq!(back, d);
    // Stable field order in the JSON.
    let text = serde_json::to_string(&d).expect("json");
    assert!(
        text.starts_with("{\"category\":\"dress\",\"skirt_like\":true,\"colour\":\"red\""),
        "{text}"
    );

    let cases = [
        ("{", "not valid JSON"),
        ("[1]", "expected a JSON object"),
        (r#"{"category":"skirt"}"#, "missing field"),
        (
            r#"{"category":"robe","skirt_like":true,"colour":"red","colour_rgb":[1,2,3],"texture":"solid","material":"unknown","length":null}"#,
            "\"category\": \"robe\" is not one of",
        ),
        (
            r#"{"category":"skirt","skirt_like":1,"colour":"red","colour_rgb":[1,2,3],"texture":"solid","material":"unknown","length":null}"#,
            "\"skirt_like\": expected true or false",
        ),
        (
            r#"{"category":"skirt","skirt_like":true,"colour":"red","colour_rgb":[1,2,300],"texture":"solid","material":"unknown","length":null}"#,
            "colour_rgb",
        ),
        (
            r#"{"category":"skirt","skirt_like":true,"colour":"red","colour_rgb":[1,2,3],"texture":"solid","material":"unknown","length":"long"}"#,
            "\"length\": \"long\" is not one of",
        ),
        (
            r#"{"category":"skirt","skirt_like":true,"colour":"red","colour_rgb":[1,2,3],"texture":"solid","material":"unknown","length":null,"fit":"loose"}"#,
            "unknown field",
        ),
    ];
    for (text, want) in cases {
        let err = FixedDescriber::from_json_str(text, Path::new("user/tau.json")).expect_err(text);
        let msg = err.to_string();
        assert!(
            msg.contains("user/tau.json") && msg.contains(want),
            "{text}: {msg}"
        );
    }
    let missing =
        FixedDescriber::from_json_file(&dir.path().join("nope.json")).expect_err("missing");
    assert!(missing.to_string().contains("nope.json"), "{missing}");
}
