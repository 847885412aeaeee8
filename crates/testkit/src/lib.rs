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
