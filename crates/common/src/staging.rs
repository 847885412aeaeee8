//! Output folders written all or nothing: the work goes into a staging folder beside the
//! target (`.NAME.partial-PID`), which is moved into place when the work succeeds and removed
//! when it fails, is dropped, or the process is interrupted.
//!
//! Interrupts: the binary's Ctrl-C / SIGTERM handler calls [`remove_live`], which removes every
//! staging folder of this process that is still open. A process killed outright (SIGKILL) cannot
//! clean up; the next [`StagedDir::beside`] for the same target removes the staging folders of
//! processes that no longer run ([`sweep_stale`]).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The staging folders of this process that are open (neither committed nor dropped).
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes every open staging folder of this process (for an interrupt handler); returns how
/// many were removed.
pub fn remove_live() -> usize {
    let mut l = live();
    let n = l.len();
    for p in l.drain(..) {
        let _ = std::fs::remove_dir_all(&p);
    }
    n
}

/// The staging-folder prefix for `target`: `.NAME.partial-`.
fn prefix(target: &Path) -> String {
    let name = target
        .file_name()
        .map_or("out".into(), |n| n.to_string_lossy().to_string());
    format!(".{name}.partial-")
}

/// Whether process `pid` runs (Linux: `/proc/PID` exists; elsewhere every process is assumed to
/// run, so nothing is swept).
fn process_runs(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

/// Removes the staging folders beside `target` left by processes that no longer run; returns
/// the folders removed.
pub fn sweep_stale(target: &Path) -> Vec<PathBuf> {
    let dir = parent_of(target);
    let pre = prefix(target);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut removed = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Some(pid) = name.strip_prefix(&pre).and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        if pid != std::process::id()
            && !process_runs(pid)
            && std::fs::remove_dir_all(e.path()).is_ok()
        {
            removed.push(e.path());
        }
    }
    removed
}

fn parent_of(target: &Path) -> &Path {
    target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// A staging folder for the output folder `target`.
#[derive(Debug)]
pub struct StagedDir {
    target: PathBuf,
    path: PathBuf,
    open: bool,
}

impl StagedDir {
    /// Creates the (empty) staging folder beside `target`, creating `target`'s parent when
    /// missing and sweeping stale staging folders of the same target first.
    pub fn beside(target: &Path) -> std::io::Result<StagedDir> {
        std::fs::create_dir_all(parent_of(target))?;
        sweep_stale(target);
        let path = parent_of(target).join(format!("{}{}", prefix(target), std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir(&path)?;
        live().push(path.clone());
        Ok(StagedDir {
            target: target.to_path_buf(),
            path,
            open: true,
        })
    }

    /// The staging folder to write into.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Moves the staging folder into place. An existing `target` is replaced only when it is
    /// a folder and `replace` allows it; an empty folder is always replaced.
    pub fn commit(mut self, replace: bool) -> std::io::Result<PathBuf> {
        let old = self.path.with_file_name(format!(
            "{}old-{}",
            prefix(&self.target),
            std::process::id()
        ));
        let moved_old = match std::fs::symlink_metadata(&self.target) {
            Err(_) => false,
            Ok(m) if !m.is_dir() => {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "exists and is not a folder; refusing to replace it",
                ))
            }
            Ok(_) => {
                let empty = std::fs::read_dir(&self.target)?.next().is_none();
                if empty {
                    std::fs::remove_dir(&self.target)?;
                    false
                } else if replace {
                    std::fs::rename(&self.target, &old)?;
                    true
                } else {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::AlreadyExists,
                        "output folder exists and is not empty; choose a new one",
                    ));
                }
            }
        };
        if let Err(e) = std::fs::rename(&self.path, &self.target) {
            if moved_old {
                let _ = std::fs::rename(&old, &self.target);
            }
            return Err(e);
        }
        if moved_old {
            let _ = std::fs::remove_dir_all(&old);
        }
        self.close();
        Ok(self.target.clone())
    }

    fn close(&mut self) {
        self.open = false;
        live().retain(|p| p != &self.path);
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if self.open {
            let _ = std::fs::remove_dir_all(&self.path);
            self.close();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_committed_folder_replaces_the_old_one_and_a_dropped_one_leaves_nothing() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("out");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("old.txt"), b"old").unwrap();
        {
            let s = StagedDir::beside(&target).unwrap();
            std::fs::write(s.path().join("half.txt"), b"x").unwrap();
            // Dropped: the work failed.
        }
        assert!(target.join("old.txt").is_file());
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
        let s = StagedDir::beside(&target).unwrap();
        std::fs::write(s.path().join("new.txt"), b"new").unwrap();
        let s2 = StagedDir::beside(&d.path().join("other")).unwrap();
        assert!(s.commit(false).is_err(), "a non-empty target needs replace");
        let s = StagedDir::beside(&target).unwrap();
        std::fs::write(s.path().join("new.txt"), b"new").unwrap();
        s.commit(true).unwrap();
        assert!(target.join("new.txt").is_file() && !target.join("old.txt").exists());
        assert_eq!(
            remove_live(),
            1,
            "only the other target's folder is still open"
        );
        drop(s2);
        let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().flatten().collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn stale_folders_of_dead_processes_are_swept() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("set");
        // Beyond Linux's largest PID (2^22), so no process runs under it.
        let stale = d.path().join(".set.partial-4294967294");
        std::fs::create_dir(&stale).unwrap();
        let mine = d
            .path()
            .join(format!(".set.partial-{}", std::process::id()));
        std::fs::create_dir(&mine).unwrap();
        let removed = sweep_stale(&target);
        assert_eq!(removed, vec![stale.clone()]);
        assert!(!stale.exists() && mine.exists());
    }
}
