//! Dataset files name folders inside the dataset only: `sequences.json` entries such as `/etc`
//! or `../x`, and links leading out, are refused naming the file.

use train::data::TrainSet;

#[test]
fn sequence_names_leading_outside_the_dataset_are_refused() {
    let outer = tempfile::tempdir().unwrap();
    let set = outer.path().join("set");
    std::fs::create_dir(&set).unwrap();
    // A folder beside the set that looks like a sequence.
    let x = outer.path().join("x");
    std::fs::create_dir(&x).unwrap();
    std::fs::write(x.join("video.json"), "{}").unwrap();
    for names in [
        r#"["/etc"]"#,
        r#"["../x"]"#,
        r#"{"sequences": ["a/../../x"]}"#,
    ] {
        std::fs::write(set.join("sequences.json"), names).unwrap();
        let e = TrainSet::open(&set).expect_err("refused").to_string();
        assert!(
            e.contains("sequences.json") && e.contains("inside the dataset"),
            "{names}: {e}"
        );
    }
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(&x, set.join("link")).unwrap();
        std::fs::write(set.join("sequences.json"), r#"["link"]"#).unwrap();
        let e = TrainSet::open(&set).expect_err("refused").to_string();
        assert!(e.contains("outside the dataset"), "{e}");
    }
}
