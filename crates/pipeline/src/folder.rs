//! Writing a folder of results all or nothing: files go into a temporary folder beside the
//! destination, which is moved into place only when every file is written.

use crate::{PipelineError, Result};
use std::path::{Path, PathBuf};

fn io(path: &Path, what: &str, e: std::io::Error) -> PipelineError {
    PipelineError::Invalid(format!("cannot {what} {}: {e}", path.display()))
}

/// A fresh temporary folder beside `out`.
pub fn temp_dir_for(out: &Path) -> Result<PathBuf> {
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| io(&parent, "create", e))?;
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).ok();
    }
    std::fs::create_dir_all(&tmp).map_err(|e| io(&tmp, "create", e))?;
    Ok(tmp)
}

/// Moves the finished files of `tmp` into `out` (renaming the folder when `out` does not
/// exist; files of the same names in an existing `out` are replaced).
pub fn publish(tmp: &Path, out: &Path) -> Result<()> {
    if !out.exists() {
        return std::fs::rename(tmp, out).map_err(|e| io(out, "move results to", e));
    }
    if !out.is_dir() {
        return Err(PipelineError::Invalid(format!(
            "{} exists and is not a folder",
            out.display()
        )));
    }
    for e in std::fs::read_dir(tmp).map_err(|e| io(tmp, "list", e))? {
        let e = e.map_err(|e| io(tmp, "list", e))?;
        let dst = out.join(e.file_name());
        std::fs::rename(e.path(), &dst).map_err(|e| io(&dst, "move results to", e))?;
    }
    std::fs::remove_dir_all(tmp).ok();
    Ok(())
}

/// Runs `fill` on a temporary folder and publishes it as `out`; on failure the temporary
/// folder is removed and `out` is left as it was.
pub fn write_folder(out: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temp_dir_for(out)?;
    let res = fill(&tmp).and_then(|()| publish(&tmp, out));
    if res.is_err() {
        std::fs::remove_dir_all(&tmp).ok();
    }
    res
}
