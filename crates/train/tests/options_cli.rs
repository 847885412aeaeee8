//! `TrainOptions` is the one training configuration: the command line (clap) and the JSON
//! (serde) read the same struct, and the flags' defaults are `TrainOptions::default()`.

use clap::Parser;
use train::trainer::TrainOptions;

#[derive(Parser)]
struct Line {
    #[command(flatten)]
    options: TrainOptions,
}

#[test]
fn no_flags_give_the_default_options() {
    let line = Line::try_parse_from(["train"]).expect("parses");
    assert_eq!(line.options, TrainOptions::default());
}

#[test]
fn a_flag_changes_only_its_own_field_and_survives_a_json_round_trip() {
    let line =
        Line::try_parse_from(["train", "--lr", "0.0005", "--max-subjects", "3"]).expect("parses");
    let want = TrainOptions {
        lr: 5e-4,
        max_subjects: Some(3),
        ..TrainOptions::default()
    };
    assert_eq!(line.options, want);
    let json = serde_json::to_string(&line.options).expect("serialises");
    let back: TrainOptions = serde_json::from_str(&json).expect("deserialises");
    assert_eq!(back, want);
}

#[test]
fn a_bad_value_is_refused_by_the_flag_name() {
    let err = Line::try_parse_from(["train", "--batch", "many"])
        .err()
        .expect("refused");
    assert!(err.to_string().contains("--batch"), "{err}");
}
