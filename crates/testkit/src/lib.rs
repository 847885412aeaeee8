//! Test support shared by the workspace's tests (a dev-dependency only; nothing here is
//! compiled into the libraries).
//!
//! Some tests read inputs that are not in the repository: the photos and the raw MakeHuman
//! assets in `../shared/` beside the checkout. [`shared`] finds such an input. When it is
//! missing the test skips, and says so on the process's real standard error, which
//! `cargo test` does not capture (its capture takes only what `print!`/`eprint!` write), so
//! the line shows in the run's output. Under `FORWARDROBE_REQUIRE_SHARED=1` (set by
//! `.ci/run`) a missing input fails the test instead.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The variable under which a missing `../shared` input fails the test instead of skipping.
pub const REQUIRE_SHARED: &str = "FORWARDROBE_REQUIRE_SHARED";

/// The `shared/` folder beside the workspace checkout (it may not exist).
pub fn shared_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

/// Whether a missing input must fail the run (`FORWARDROBE_REQUIRE_SHARED` set to anything
/// but empty or `0`).
pub fn shared_required() -> bool {
    std::env::var(REQUIRE_SHARED).is_ok_and(|v| !v.is_empty() && v != "0")
}

/// `shared/<relative>` when `probe` (a path inside it, e.g. a file the test reads) exists.
/// Otherwise the test named `test` skips: a `SKIPPED` line goes to standard error uncaptured
/// and `None` comes back; under [`REQUIRE_SHARED`] it panics instead.
pub fn shared(test: &str, relative: &str, probe: &str) -> Option<PathBuf> {
    let dir = shared_root().join(relative);
    if dir.join(probe).exists() {
        return Some(dir);
    }
    let msg = format!("SKIPPED {test}: ../shared/{relative}/{probe} not found beside the checkout");
    if shared_required() {
        panic!("{msg} (and {REQUIRE_SHARED} is set, so a missing input fails)");
    }
    notice(&msg);
    None
}

/// Writes one line to the process's standard error, bypassing the test harness's capture.
pub fn notice(line: &str) {
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{line}");
    let _ = err.flush();
}

/// The variable under which missing browser tools (Node, Chromium, the test's npm packages)
/// fail the browser tests instead of skipping them (set by `.ci/run`, which installs them).
pub const REQUIRE_BROWSER: &str = "FORWARDROBE_REQUIRE_BROWSER";

/// The folder of the browser test driver (`crates/cli/tests/browser`, holding `run.mjs`)
/// when Node, Chromium (`FORWARDROBE_CHROMIUM` or `/usr/bin/chromium`) and its npm packages
/// are all there. Otherwise the test named `test` skips with a `SKIPPED` line, or panics under
/// [`REQUIRE_BROWSER`].
pub fn browser(test: &str) -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cli/tests/browser");
    let chromium =
        std::env::var("FORWARDROBE_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    let node_ok = std::process::Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    let missing = if !node_ok {
        Some("node is not on PATH".to_string())
    } else if !Path::new(&chromium).exists() {
        Some(format!(
            "no Chromium at {chromium} (apt-get install chromium)"
        ))
    } else if !dir.join("node_modules/puppeteer-core").is_dir() {
        Some(format!(
            "no npm packages in {} (npm ci there)",
            dir.display()
        ))
    } else {
        None
    };
    let Some(why) = missing else {
        return Some(dir);
    };
    let msg = format!("SKIPPED {test}: the browser tests were not run: {why}");
    if std::env::var(REQUIRE_BROWSER).is_ok_and(|v| !v.is_empty() && v != "0") {
        panic!("{msg} (and {REQUIRE_BROWSER} is set)");
    }
    notice(&msg);
    None
}
