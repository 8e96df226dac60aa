//! Output folders that never mix two runs: a run writes into a fresh
//! staging folder beside `--out` (`.NAME.tmp-PID-N`), created before the
//! first step (so an unusable `--out` is refused at once), and puts it in
//! place as a whole when every file is written. On Linux that is one atomic
//! exchange of the two folders (`renameat2(RENAME_EXCHANGE)`), then the old
//! folder is deleted; a kill at any moment leaves either the previous
//! complete folder or the new one at `--out`. Two concurrent runs into one
//! `--out` each stage their own folder; the last to finish is left there,
//! complete.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Result, SimError};

/// The longest accepted final component of `--out`, in bytes (file systems
/// allow 255; the staging folder's name adds up to 40).
pub const MAX_NAME_BYTES: usize = 200;

static SERIAL: AtomicU64 = AtomicU64::new(0);

/// A staging folder for the outputs destined for `target`.
#[derive(Debug)]
pub struct Staging {
    target: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

fn usage(reason: String) -> SimError {
    SimError::Usage { option: "--out".into(), reason }
}

impl Staging {
    /// Checks that `target` can be written and creates its staging folder
    /// (and `target`'s parent folders).
    pub fn begin(target: &Path) -> Result<Self> {
        let name = match target.file_name() {
            Some(name)
                if target.components().next_back().is_some_and(|c| matches!(c, std::path::Component::Normal(_))) =>
            {
                name.to_string_lossy().into_owned()
            }
            _ => return Err(usage(format!("{}: must end in a folder name", target.display()))),
        };
        if name.len() > MAX_NAME_BYTES {
            return Err(usage(format!(
                "{}: the folder name is {} bytes long, at most {MAX_NAME_BYTES} are accepted",
                target.display(),
                name.len()
            )));
        }
        if target.exists() && !target.is_dir() {
            return Err(usage(format!("{}: exists and is not a folder", target.display())));
        }
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .map_err(|e| SimError::io(&parent, "cannot create the output's parent folder", e))?;
        let serial = SERIAL.fetch_add(1, Ordering::Relaxed);
        let tmp = parent.join(format!(".{name}.tmp-{}-{serial}", std::process::id()));
        std::fs::create_dir(&tmp)
            .map_err(|e| SimError::io(&tmp, "cannot create the staging folder beside --out", e))?;
        let staging = Self { target: target.to_owned(), tmp, committed: false };
        let probe = staging.tmp.join(".probe");
        std::fs::write(&probe, b"").map_err(|e| SimError::io(&probe, "cannot write into the output folder", e))?;
        std::fs::remove_file(&probe).map_err(|e| SimError::io(&probe, "cannot remove", e))?;
        Ok(staging)
    }

    /// Where the files are written until [`commit`](Self::commit).
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// The final folder.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Puts the staging folder in place of the target (atomically on Linux)
    /// and removes the previous target folder.
    pub fn commit(mut self) -> Result<PathBuf> {
        swap_into_place(&self.tmp, &self.target)?;
        self.committed = true;
        // After an exchange the old folder sits at the staging path.
        if self.tmp.exists() {
            std::fs::remove_dir_all(&self.tmp)
                .map_err(|e| SimError::io(&self.tmp, "cannot remove the previous output", e))?;
        }
        Ok(self.target.clone())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

#[cfg(target_os = "linux")]
fn swap_into_place(tmp: &Path, target: &Path) -> Result<()> {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    loop {
        // No target yet: a plain rename that refuses to replace one that a
        // concurrent run put there meanwhile.
        match renameat_with(CWD, tmp, CWD, target, RenameFlags::NOREPLACE) {
            Ok(()) => return Ok(()),
            Err(e) if e == rustix::io::Errno::EXIST || e == rustix::io::Errno::NOTEMPTY => {}
            Err(e) if e == rustix::io::Errno::INVAL || e == rustix::io::Errno::NOSYS => {
                return swap_portable(tmp, target);
            }
            Err(e) => return Err(SimError::io(target, "cannot move the outputs into place", e.into())),
        }
        match renameat_with(CWD, tmp, CWD, target, RenameFlags::EXCHANGE) {
            Ok(()) => return Ok(()),
            Err(e) if e == rustix::io::Errno::NOENT => continue,
            Err(e) if e == rustix::io::Errno::INVAL || e == rustix::io::Errno::NOSYS => {
                return swap_portable(tmp, target);
            }
            Err(e) => return Err(SimError::io(target, "cannot move the outputs into place", e.into())),
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn swap_into_place(tmp: &Path, target: &Path) -> Result<()> {
    swap_portable(tmp, target)
}

/// Without an atomic exchange: move the old folder aside, then the new one
/// in (a kill between the two renames leaves the old one at `.NAME.old-…`).
fn swap_portable(tmp: &Path, target: &Path) -> Result<()> {
    if target.exists() {
        let mut old = tmp.as_os_str().to_owned();
        old.push(".old");
        let old = PathBuf::from(old);
        std::fs::rename(target, &old).map_err(|e| SimError::io(target, "cannot move the previous output aside", e))?;
        std::fs::rename(tmp, target).map_err(|e| SimError::io(target, "cannot move the outputs into place", e))?;
        std::fs::remove_dir_all(&old).map_err(|e| SimError::io(&old, "cannot remove the previous output", e))
    } else {
        std::fs::rename(tmp, target).map_err(|e| SimError::io(target, "cannot move the outputs into place", e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("lbmpc-outdir-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_commit_replaces_the_whole_folder_and_leaves_no_staging() {
        let root = scratch("commit");
        let out = root.join("run");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("stale.csv"), "old").unwrap();
        let s = Staging::begin(&out).unwrap();
        std::fs::write(s.path().join("new.csv"), "new").unwrap();
        s.commit().unwrap();
        assert!(!out.join("stale.csv").exists());
        assert_eq!(std::fs::read_to_string(out.join("new.csv")).unwrap(), "new");
        let left: Vec<_> = std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, vec![std::ffi::OsString::from("run")]);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn an_abandoned_run_leaves_the_previous_output() {
        let root = scratch("abandon");
        let out = root.join("run");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("summary.json"), "{}").unwrap();
        {
            let s = Staging::begin(&out).unwrap();
            std::fs::write(s.path().join("ensemble.csv"), "partial").unwrap();
        }
        assert!(out.join("summary.json").exists() && !out.join("ensemble.csv").exists());
        assert_eq!(std::fs::read_dir(&root).unwrap().count(), 1);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn bad_targets_are_refused_before_anything_runs() {
        let root = scratch("bad");
        let long = root.join("x".repeat(MAX_NAME_BYTES + 1));
        assert!(Staging::begin(&long).unwrap_err().to_string().contains("at most 200"));
        std::fs::write(root.join("file"), "").unwrap();
        assert!(Staging::begin(&root.join("file")).unwrap_err().to_string().contains("not a folder"));
        assert!(Staging::begin(&root.join("file").join("sub")).is_err());
        assert!(Staging::begin(Path::new("..")).is_err());
        let _ = std::fs::remove_dir_all(&root);
    }
}
