//! Output folders that never mix two runs and never lose a file lbmpc did
//! not write.
//!
//! A command writes into a fresh staging folder beside `--out`
//! (`.NAME.tmp-PID-N`, holding a [`STAGING_MARKER`] until the commit),
//! created before the first step, and puts it in place as a whole when every
//! file is written. On Linux that is one atomic exchange of the two folders
//! (`renameat2(RENAME_EXCHANGE)`); a kill at any moment leaves either the
//! previous complete folder or the new one at `--out`. Two concurrent runs
//! into one `--out` each stage their own folder; the last to finish is left
//! there, complete.
//!
//! Every folder lbmpc commits carries a [`MARKER`] file naming the command
//! and every file it wrote. A folder is replaced only when
//! - it does not exist or is empty, or
//! - its marker names the same kind of output ([`OutputKind`]) and it holds
//!   nothing but the files that marker lists,
//!
//! and in either case subfolders with a marker of their own (another
//! command's outputs nested in it, such as `runs/<name>/compare/` in
//! `runs/<name>/`) are carried over into the new folder, never deleted. Of
//! the previous folder only the files its marker lists are deleted.
//! Anything else — files of the user's, another command's outputs, a
//! symbolic link, a file — is refused by [`Staging::begin`], before
//! anything runs, with the entries named. Links are never followed: `--out`
//! must be a real folder (or not exist yet).
//!
//! A staging folder is removed when its [`Staging`] is dropped without a
//! commit; one left by a killed process is removed by the next
//! [`Staging::begin`] for the same `--out` if its staging marker names this
//! host and a process id that is no longer running.

use std::collections::BTreeSet;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

/// The longest accepted final component of `--out` and the longest folder
/// name taken from data, in bytes (file systems allow 255; the staging
/// folder's name adds up to 40).
pub const MAX_NAME_BYTES: usize = 200;

/// The file in every folder lbmpc commits: JSON naming the command and
/// every file it wrote (relative paths).
pub const MARKER: &str = ".lbmpc-output";

/// The file in a staging folder while it is written: `PID HOST`.
pub const STAGING_MARKER: &str = ".lbmpc-staging";

/// The version of the [`MARKER`] format.
const MARKER_FORMAT: u32 = 1;

/// How many entries a refusal names before `… and N more`.
const NAMED_ENTRIES: usize = 8;

static SERIAL: AtomicU64 = AtomicU64::new(0);

/// Which command's outputs a folder holds; a folder is only ever replaced
/// by outputs of the same kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputKind {
    /// `lbmpc run` (and `lbmpc merge` of a run's shards, and each
    /// combination's `runs/<index>/` of a sweep).
    Run,
    /// `lbmpc run --shard i/K`.
    Shard,
    /// `lbmpc compare`.
    Compare,
    /// `lbmpc tube`.
    Tube,
    /// `lbmpc region`.
    Region,
}

impl OutputKind {
    /// The command that writes it, for messages.
    pub fn command(self) -> &'static str {
        match self {
            Self::Run => "lbmpc run",
            Self::Shard => "lbmpc run --shard",
            Self::Compare => "lbmpc compare",
            Self::Tube => "lbmpc tube",
            Self::Region => "lbmpc region",
        }
    }
}

/// The contents of [`MARKER`].
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Marker {
    lbmpc_output: u32,
    command: OutputKind,
    files: Vec<String>,
}

/// Checks that `name`, taken from data (`field` of `file`), is one plain
/// folder name: not empty, not `.` or `..`, no path separator, no control
/// character, at most [`MAX_NAME_BYTES`] bytes.
///
/// # Errors
/// [`SimError::FolderName`] naming `field`.
pub fn check_folder_name(file: &Path, field: &str, name: &str) -> Result<()> {
    let reason = if name.is_empty() {
        Some("is empty".to_owned())
    } else if name == "." || name == ".." {
        Some("is not a folder name".to_owned())
    } else if name.contains(['/', '\\']) {
        Some("contains a path separator".to_owned())
    } else if name.chars().any(char::is_control) {
        Some("contains a control character".to_owned())
    } else if name.len() > MAX_NAME_BYTES {
        Some(format!("is {} bytes long, at most {MAX_NAME_BYTES} are accepted", name.len()))
    } else {
        None
    };
    match reason {
        None => Ok(()),
        Some(reason) => Err(SimError::FolderName {
            file: file.to_owned(),
            field: field.to_owned(),
            value: name.to_owned(),
            reason: format!("{reason}; it names the output folder runs/<name>/: give one plain folder name"),
        }),
    }
}

fn refuse(dir: &Path, reason: impl Into<String>) -> SimError {
    SimError::OutputFolder { dir: dir.to_owned(), reason: reason.into() }
}

fn usage(reason: String) -> SimError {
    SimError::Usage { option: "--out".into(), reason }
}

/// `target` without a trailing `.`, with its parent folder and final name;
/// refuses a target that does not end in a folder name.
fn split(target: &Path) -> Result<(PathBuf, PathBuf, String)> {
    let normal: PathBuf = target.components().collect();
    let name = match normal.components().next_back() {
        Some(Component::Normal(name)) => name.to_string_lossy().into_owned(),
        _ => return Err(usage(format!("{}: must end in a folder name", target.display()))),
    };
    if name.len() > MAX_NAME_BYTES {
        return Err(usage(format!(
            "{}: the folder name is {} bytes long, at most {MAX_NAME_BYTES} are accepted",
            target.display(),
            name.len()
        )));
    }
    let parent = match normal.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    };
    Ok((normal, parent, name))
}

/// Refuses `dir` if it is a symbolic link or exists and is not a folder;
/// returns whether it exists.
///
/// # Errors
/// [`SimError::OutputFolder`].
pub fn refuse_link_or_file(dir: &Path) -> Result<bool> {
    match std::fs::symlink_metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(SimError::io(dir, "cannot inspect the output folder", e)),
        Ok(m) if m.file_type().is_symlink() => Err(refuse(
            dir,
            "is a symbolic link; lbmpc neither writes through nor replaces links: give the folder it points to",
        )),
        Ok(m) if !m.is_dir() => Err(refuse(dir, "exists and is not a folder; choose another output folder (--out)")),
        Ok(_) => Ok(true),
    }
}

/// Whether `dir` is a real folder with a [`MARKER`] file: another lbmpc
/// output, nested in the folder being replaced.
fn is_output(dir: &Path) -> bool {
    std::fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir())
        && std::fs::symlink_metadata(dir.join(MARKER)).is_ok_and(|m| m.is_file())
}

fn read_marker(dir: &Path) -> Option<Marker> {
    let text = std::fs::read_to_string(dir.join(MARKER)).ok()?;
    serde_json::from_str::<Marker>(&text).ok().filter(|m| m.lbmpc_output == MARKER_FORMAT)
}

/// The kind of output a folder's [`MARKER`] names, if it has a readable one.
pub fn output_kind(dir: &Path) -> Option<OutputKind> {
    read_marker(dir).map(|m| m.command)
}

fn sorted_entries(dir: &Path) -> Result<Vec<std::fs::DirEntry>> {
    let list = std::fs::read_dir(dir).map_err(|e| SimError::io(dir, "cannot list the output folder", e))?;
    let mut entries = Vec::new();
    for entry in list {
        entries.push(entry.map_err(|e| SimError::io(dir, "cannot list the output folder", e))?);
    }
    entries.sort_by_key(std::fs::DirEntry::file_name);
    Ok(entries)
}

/// The entries of the existing folder `dir` that an output of `kind`
/// (`None`: a folder that is not replaced whole, e.g. a sweep's) would
/// have to delete although lbmpc did not write them, as relative paths
/// (folders end in `/`). Nested lbmpc outputs are never among them.
///
/// # Errors
/// [`SimError::OutputFolder`] if `dir` holds the outputs of another
/// command; [`SimError::Io`] if it cannot be listed.
pub fn foreign_entries(dir: &Path, kind: Option<OutputKind>) -> Result<Vec<String>> {
    let marker = read_marker(dir);
    if let Some(m) = &marker {
        if Some(m.command) != kind {
            return Err(refuse(
                dir,
                format!(
                    "holds the outputs of `{}`, which this command does not replace; choose another output \
                     folder or delete this one",
                    m.command.command()
                ),
            ));
        }
    }
    let listed: BTreeSet<&str> = marker.iter().flat_map(|m| m.files.iter().map(String::as_str)).collect();
    let mut foreign = Vec::new();
    walk(dir, "", &listed, marker.is_some(), &mut foreign)?;
    Ok(foreign)
}

fn walk(dir: &Path, prefix: &str, listed: &BTreeSet<&str>, marked: bool, foreign: &mut Vec<String>) -> Result<()> {
    for entry in sorted_entries(dir)? {
        let name = entry.file_name().to_string_lossy().into_owned();
        let rel = format!("{prefix}{name}");
        let file_type = entry.file_type().map_err(|e| SimError::io(&entry.path(), "cannot inspect", e))?;
        let top = prefix.is_empty();
        if top && marked && name == MARKER {
            continue;
        }
        if top && file_type.is_dir() && is_output(&entry.path()) {
            continue;
        }
        if file_type.is_file() && listed.contains(rel.as_str()) {
            continue;
        }
        let inner = format!("{rel}/");
        if file_type.is_dir() && listed.iter().any(|l| l.starts_with(&inner)) {
            walk(&entry.path(), &inner, listed, marked, foreign)?;
            continue;
        }
        foreign.push(if file_type.is_dir() { inner } else { rel });
    }
    Ok(())
}

/// Refuses `dir` if [`foreign_entries`] finds any, naming them.
///
/// # Errors
/// [`SimError::OutputFolder`].
pub fn refuse_foreign(dir: &Path, kind: Option<OutputKind>) -> Result<()> {
    let foreign = foreign_entries(dir, kind)?;
    if foreign.is_empty() {
        return Ok(());
    }
    let mut named = foreign.iter().take(NAMED_ENTRIES).cloned().collect::<Vec<_>>().join(", ");
    if foreign.len() > NAMED_ENTRIES {
        named.push_str(&format!(" and {} more", foreign.len() - NAMED_ENTRIES));
    }
    let what = match kind {
        Some(kind) => format!("`{}` would replace this folder", kind.command()),
        None => "this command writes into this folder".to_owned(),
    };
    Err(refuse(
        dir,
        format!(
            "holds entries lbmpc did not write there ({named}); {what} and deletes only what it wrote: move them \
             away, delete them or choose another output folder"
        ),
    ))
}

/// Checks that an output of `kind` may replace `target`: the up-front
/// check of [`Staging::begin`], without creating anything.
///
/// # Errors
/// [`SimError::Usage`] for a target that does not end in a folder name,
/// [`SimError::OutputFolder`] for a link, a file or foreign entries.
pub fn check_target(target: &Path, kind: OutputKind) -> Result<()> {
    let (target, _, _) = split(target)?;
    if refuse_link_or_file(&target)? {
        refuse_foreign(&target, Some(kind))?;
    }
    Ok(())
}

/// Whether two paths name the same existing folder (or file).
pub fn same_folder(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// This host's name, if known (staging markers from other hosts sharing
/// a file system are never cleaned here).
fn host() -> Option<String> {
    let name = std::fs::read_to_string("/proc/sys/kernel/hostname").ok()?;
    let name = name.trim();
    (!name.is_empty()).then(|| name.to_owned())
}

/// Whether process `pid` of this host may still be running (unknown:
/// yes).
fn alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.join("self").exists() || proc.join(pid.to_string()).exists()
}

/// Removes staging folders of `name` in `parent` that a killed process of
/// this host left behind (their [`STAGING_MARKER`] names this host and a
/// process id that is not running). Best effort: errors are ignored.
fn clean_stale(parent: &Path, name: &str) {
    let Some(here) = host() else { return };
    let Ok(list) = std::fs::read_dir(parent) else { return };
    let prefix = format!(".{name}.tmp-");
    for entry in list.flatten() {
        if !entry.file_name().to_string_lossy().starts_with(&prefix) || !entry.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(entry.path().join(STAGING_MARKER)) else { continue };
        let mut words = text.split_whitespace();
        let (Some(Ok(pid)), Some(owner)) = (words.next().map(str::parse::<u32>), words.next()) else { continue };
        if owner == here && pid != std::process::id() && !alive(pid) {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// A staging folder for the outputs destined for `target`.
#[derive(Debug)]
pub struct Staging {
    target: PathBuf,
    tmp: PathBuf,
    kind: OutputKind,
    committed: bool,
}

impl Staging {
    /// Checks that an output of `kind` may replace `target` (see the
    /// module docs), removes stale staging folders of `target`, and creates
    /// its staging folder (and `target`'s parent folders).
    ///
    /// # Errors
    /// [`SimError::Usage`] for a target that does not end in a folder name,
    /// [`SimError::OutputFolder`] for a link, a file or foreign entries,
    /// [`SimError::Io`] when the staging folder cannot be written.
    pub fn begin(target: &Path, kind: OutputKind) -> Result<Self> {
        let (target, parent, name) = split(target)?;
        if refuse_link_or_file(&target)? {
            refuse_foreign(&target, Some(kind))?;
        }
        std::fs::create_dir_all(&parent)
            .map_err(|e| SimError::io(&parent, "cannot create the output's parent folder", e))?;
        clean_stale(&parent, &name);
        let serial = SERIAL.fetch_add(1, Ordering::Relaxed);
        let tmp = parent.join(format!(".{name}.tmp-{}-{serial}", std::process::id()));
        std::fs::create_dir(&tmp)
            .map_err(|e| SimError::io(&tmp, "cannot create the staging folder beside --out", e))?;
        let staging = Self { target, tmp, kind, committed: false };
        let marker = staging.tmp.join(STAGING_MARKER);
        let owner = format!("{} {}\n", std::process::id(), host().unwrap_or_else(|| "-".to_owned()));
        std::fs::write(&marker, owner).map_err(|e| SimError::io(&marker, "cannot write into the output folder", e))?;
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

    /// Writes the [`MARKER`], puts the staging folder in place of the
    /// target (atomically on Linux), carries the target's nested outputs
    /// over and deletes the files of the previous output that its marker
    /// lists (whatever else is left stays in the previous folder, then
    /// named `.NAME.tmp-PID-N`).
    ///
    /// # Errors
    /// [`SimError::OutputFolder`] when the target gained foreign entries
    /// since [`begin`](Self::begin), or a nested output has the name of one
    /// of the new files; [`SimError::Io`] when the files cannot be moved.
    pub fn commit(mut self) -> Result<PathBuf> {
        let mut files = Vec::new();
        list_files(&self.tmp, "", &mut files)?;
        files.retain(|f| f != STAGING_MARKER);
        files.sort();
        let marker = Marker { lbmpc_output: MARKER_FORMAT, command: self.kind, files };
        let path = self.tmp.join(MARKER);
        let mut json = serde_json::to_string_pretty(&marker)
            .map_err(|e| SimError::Render { path: path.clone(), message: e.to_string() })?;
        json.push('\n');
        std::fs::write(&path, json).map_err(|e| SimError::io(&path, "cannot write", e))?;
        let nested = if refuse_link_or_file(&self.target)? {
            refuse_foreign(&self.target, Some(self.kind))?;
            nested_outputs(&self.target)?
        } else {
            Vec::new()
        };
        for name in &nested {
            if std::fs::symlink_metadata(self.tmp.join(name)).is_ok() {
                return Err(refuse(
                    &self.target.join(name),
                    format!(
                        "an lbmpc output folder of its own is in the way of this command's `{name}`; move it \
                         elsewhere, then run again"
                    ),
                ));
            }
        }
        let staging_marker = self.tmp.join(STAGING_MARKER);
        std::fs::remove_file(&staging_marker).map_err(|e| SimError::io(&staging_marker, "cannot remove", e))?;
        let old = swap_into_place(&self.tmp, &self.target)?;
        self.committed = true;
        if let Some(old) = old {
            for name in &nested {
                let (from, to) = (old.join(name), self.target.join(name));
                if std::fs::symlink_metadata(&to).is_err() {
                    let _ = std::fs::rename(from, to);
                }
            }
            remove_owned(&old);
        }
        Ok(self.target.clone())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            // Everything in it was written by this process.
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// The files under `dir` as relative paths (links are listed, not followed).
fn list_files(dir: &Path, prefix: &str, files: &mut Vec<String>) -> Result<()> {
    for entry in sorted_entries(dir)? {
        let rel = format!("{prefix}{}", entry.file_name().to_string_lossy());
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            list_files(&entry.path(), &format!("{rel}/"), files)?;
        } else {
            files.push(rel);
        }
    }
    Ok(())
}

/// The names of the subfolders of `dir` that are lbmpc outputs.
fn nested_outputs(dir: &Path) -> Result<Vec<String>> {
    Ok(sorted_entries(dir)?
        .into_iter()
        .filter(|e| is_output(&e.path()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect())
}

/// Deletes from the previous output `old` the files its marker lists, the
/// marker, the folders that are then empty and `old` itself if it is
/// empty. Best effort: the new output is in place already.
fn remove_owned(old: &Path) {
    if let Some(marker) = read_marker(old) {
        for file in &marker.files {
            let _ = std::fs::remove_file(old.join(file));
        }
        let _ = std::fs::remove_file(old.join(MARKER));
        let mut dirs: BTreeSet<PathBuf> = BTreeSet::new();
        for file in &marker.files {
            let mut p = Path::new(file).parent();
            while let Some(d) = p.filter(|d| !d.as_os_str().is_empty()) {
                dirs.insert(old.join(d));
                p = d.parent();
            }
        }
        // Deepest first (longer paths sort after their parents).
        for dir in dirs.iter().rev() {
            let _ = std::fs::remove_dir(dir);
        }
    }
    let _ = std::fs::remove_dir(old);
}

/// Moves `tmp` to `target`; returns where the previous target folder is
/// now, if there was one.
#[cfg(target_os = "linux")]
fn swap_into_place(tmp: &Path, target: &Path) -> Result<Option<PathBuf>> {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    loop {
        // No target yet: a plain rename that refuses to replace one that a
        // concurrent run put there meanwhile.
        match renameat_with(CWD, tmp, CWD, target, RenameFlags::NOREPLACE) {
            Ok(()) => return Ok(None),
            Err(e) if e == rustix::io::Errno::EXIST || e == rustix::io::Errno::NOTEMPTY => {}
            Err(e) if e == rustix::io::Errno::INVAL || e == rustix::io::Errno::NOSYS => {
                return swap_portable(tmp, target);
            }
            Err(e) => return Err(SimError::io(target, "cannot move the outputs into place", e.into())),
        }
        match renameat_with(CWD, tmp, CWD, target, RenameFlags::EXCHANGE) {
            // After an exchange the old folder sits at the staging path.
            Ok(()) => return Ok(Some(tmp.to_owned())),
            Err(e) if e == rustix::io::Errno::NOENT => continue,
            Err(e) if e == rustix::io::Errno::INVAL || e == rustix::io::Errno::NOSYS => {
                return swap_portable(tmp, target);
            }
            Err(e) => return Err(SimError::io(target, "cannot move the outputs into place", e.into())),
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn swap_into_place(tmp: &Path, target: &Path) -> Result<Option<PathBuf>> {
    swap_portable(tmp, target)
}

/// Without an atomic exchange: move the old folder aside, then the new one
/// in (a kill between the two renames leaves the old one at `.NAME.old-…`).
fn swap_portable(tmp: &Path, target: &Path) -> Result<Option<PathBuf>> {
    if target.exists() {
        let mut old = tmp.as_os_str().to_owned();
        old.push(".old");
        let old = PathBuf::from(old);
        std::fs::rename(target, &old).map_err(|e| SimError::io(target, "cannot move the previous output aside", e))?;
        std::fs::rename(tmp, target).map_err(|e| SimError::io(target, "cannot move the outputs into place", e))?;
        Ok(Some(old))
    } else {
        std::fs::rename(tmp, target).map_err(|e| SimError::io(target, "cannot move the outputs into place", e))?;
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("lbmpc-outdir-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// A committed output of `kind` at `dir` holding `files`.
    fn output(dir: &Path, kind: OutputKind, files: &[&str]) {
        let s = Staging::begin(dir, kind).unwrap();
        for f in files {
            let path = s.path().join(f);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, format!("{kind:?} {f}")).unwrap();
        }
        s.commit().unwrap();
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn a_commit_replaces_its_own_output_and_leaves_no_staging() {
        let root = scratch("commit");
        let out = root.join("run");
        output(&out, OutputKind::Run, &["stale.csv", "traces/x.npy"]);
        output(&out, OutputKind::Run, &["new.csv"]);
        assert!(!out.join("stale.csv").exists() && !out.join("traces").exists());
        assert_eq!(std::fs::read_to_string(out.join("new.csv")).unwrap(), "Run new.csv");
        assert_eq!(output_kind(&out), Some(OutputKind::Run));
        assert_eq!(names(&root), vec!["run"]);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn an_abandoned_run_leaves_the_previous_output() {
        let root = scratch("abandon");
        let out = root.join("run");
        output(&out, OutputKind::Run, &["summary.json"]);
        {
            let s = Staging::begin(&out, OutputKind::Run).unwrap();
            std::fs::write(s.path().join("ensemble.csv"), "partial").unwrap();
        }
        assert!(out.join("summary.json").exists() && !out.join("ensemble.csv").exists());
        assert_eq!(names(&root), vec!["run"]);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn bad_targets_are_refused_before_anything_runs() {
        let root = scratch("bad");
        let long = root.join("x".repeat(MAX_NAME_BYTES + 1));
        assert!(Staging::begin(&long, OutputKind::Run).unwrap_err().to_string().contains("at most 200"));
        std::fs::write(root.join("file"), "").unwrap();
        let e = Staging::begin(&root.join("file"), OutputKind::Run).unwrap_err();
        assert!(matches!(e, SimError::OutputFolder { .. }) && e.to_string().contains("not a folder"), "{e}");
        assert!(Staging::begin(&root.join("file").join("sub"), OutputKind::Run).is_err());
        assert!(Staging::begin(Path::new(".."), OutputKind::Run).is_err());
        assert_eq!(names(&root), vec!["file"]);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_trailing_dot_names_the_folder_itself() {
        let root = scratch("dot");
        let s = Staging::begin(&root.join("out").join("."), OutputKind::Tube).unwrap();
        std::fs::write(s.path().join("tube.csv"), "t").unwrap();
        assert_eq!(s.commit().unwrap(), root.join("out"));
        assert!(root.join("out/tube.csv").is_file());
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn foreign_entries_are_refused_up_front_and_named() {
        let root = scratch("foreign");
        let out = root.join("out");
        std::fs::create_dir_all(out.join("notes")).unwrap();
        std::fs::write(out.join("thesis.tex"), "mine").unwrap();
        let e = Staging::begin(&out, OutputKind::Run).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, SimError::OutputFolder { .. }), "{e:?}");
        assert!(text.contains("notes/") && text.contains("thesis.tex") && text.contains("choose another"), "{text}");
        // A file beside an lbmpc output of the same kind is foreign too.
        let run = root.join("run");
        output(&run, OutputKind::Run, &["summary.json", "traces/x.npy"]);
        std::fs::write(run.join("traces/mine.txt"), "mine").unwrap();
        let text = Staging::begin(&run, OutputKind::Run).unwrap_err().to_string();
        assert!(text.contains("traces/mine.txt") && !text.contains("summary.json"), "{text}");
        assert_eq!(names(&root), vec!["out", "run"]);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn another_commands_output_is_never_replaced() {
        let root = scratch("kind");
        let out = root.join("out");
        output(&out, OutputKind::Compare, &["compare.csv"]);
        for kind in [OutputKind::Run, OutputKind::Shard, OutputKind::Tube, OutputKind::Region] {
            let text = Staging::begin(&out, kind).unwrap_err().to_string();
            assert!(text.contains("`lbmpc compare`"), "{text}");
        }
        assert!(refuse_foreign(&out, None).unwrap_err().to_string().contains("`lbmpc compare`"));
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn nested_outputs_of_other_commands_are_carried_over() {
        let root = scratch("nested");
        let run = root.join("paper");
        output(&run.join("compare"), OutputKind::Compare, &["compare.csv"]);
        // A folder holding only other outputs counts as empty.
        output(&run, OutputKind::Run, &["summary.json"]);
        output(&run.join("tube"), OutputKind::Tube, &["tube.csv"]);
        output(&run, OutputKind::Run, &["ensemble.csv"]);
        assert_eq!(names(&run), vec![".lbmpc-output", "compare", "ensemble.csv", "tube"]);
        assert_eq!(std::fs::read_to_string(run.join("compare/compare.csv")).unwrap(), "Compare compare.csv");
        assert_eq!(std::fs::read_to_string(run.join("tube/tube.csv")).unwrap(), "Tube tube.csv");
        assert_eq!(names(&root), vec!["paper"]);
        // A new file in the way of a nested output: refused, nothing lost.
        let s = Staging::begin(&run, OutputKind::Run).unwrap();
        std::fs::write(s.path().join("tube"), "in the way").unwrap();
        assert!(s.commit().unwrap_err().to_string().contains("in the way of this command's `tube`"));
        assert!(run.join("tube/tube.csv").is_file() && run.join("ensemble.csv").is_file());
        assert_eq!(names(&root), vec!["paper"]);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[cfg(unix)]
    #[test]
    fn links_are_refused_not_followed() {
        let root = scratch("link");
        std::fs::create_dir_all(root.join("real")).unwrap();
        std::os::unix::fs::symlink(root.join("real"), root.join("link")).unwrap();
        let e = Staging::begin(&root.join("link"), OutputKind::Compare).unwrap_err();
        assert!(e.to_string().contains("symbolic link"), "{e}");
        assert!(refuse_link_or_file(&root.join("link")).is_err());
        assert!(std::fs::symlink_metadata(root.join("link")).unwrap().file_type().is_symlink());
        assert_eq!(names(&root), vec!["link", "real"]);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn stale_staging_of_a_dead_process_is_cleaned_and_others_are_kept() {
        let Some(here) = host() else { return };
        if !alive(std::process::id()) {
            return; // no /proc: nothing is ever cleaned
        }
        let root = scratch("stale");
        let dead = u32::MAX - 7; // above any pid_max
        let make = |name: &str, marker: Option<String>| {
            let dir = root.join(name);
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(dir.join("ensemble.csv"), "partial").unwrap();
            if let Some(m) = marker {
                std::fs::write(dir.join(STAGING_MARKER), m).unwrap();
            }
        };
        make(".out.tmp-1-0", Some(format!("{dead} {here}\n")));
        make(".out.tmp-2-0", Some(format!("{} {here}\n", std::process::id())));
        make(".out.tmp-3-0", Some(format!("{dead} another-host\n")));
        make(".out.tmp-4-0", None);
        make(".other.tmp-5-0", Some(format!("{dead} {here}\n")));
        let s = Staging::begin(&root.join("out"), OutputKind::Run).unwrap();
        let left = names(&root);
        assert!(!left.contains(&".out.tmp-1-0".to_owned()), "{left:?}");
        for kept in [".out.tmp-2-0", ".out.tmp-3-0", ".out.tmp-4-0", ".other.tmp-5-0"] {
            assert!(left.contains(&kept.to_owned()), "{kept} in {left:?}");
        }
        drop(s);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn folder_names_from_data_are_one_plain_name() {
        let file = Path::new("c.toml");
        for bad in ["", ".", "..", "a/b", "/abs", "..\\up", "tab\there", &"x".repeat(MAX_NAME_BYTES + 1)] {
            let e = check_folder_name(file, "name", bad).unwrap_err();
            assert!(matches!(&e, SimError::FolderName { field, .. } if field == "name"), "{bad:?}: {e}");
        }
        for good in ["paper", "dean.laplacian", "π-run", "a b"] {
            check_folder_name(file, "name", good).unwrap();
        }
    }

    /// What an output folder holds before a command writes there.
    #[derive(Debug, Clone)]
    enum State {
        Missing,
        Empty,
        Foreign,
        Older(OutputKind),
        Link,
        File,
    }

    fn kinds() -> impl Strategy<Value = OutputKind> {
        prop_oneof![
            Just(OutputKind::Run),
            Just(OutputKind::Shard),
            Just(OutputKind::Compare),
            Just(OutputKind::Tube),
            Just(OutputKind::Region),
        ]
    }

    fn states() -> impl Strategy<Value = State> {
        prop_oneof![
            Just(State::Missing),
            Just(State::Empty),
            Just(State::Foreign),
            kinds().prop_map(State::Older),
            Just(State::Link),
            Just(State::File),
        ]
    }

    /// Every file under `dir` (links not followed) with its bytes.
    fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
        let mut files = Vec::new();
        list_files(dir, "", &mut files).unwrap();
        files.into_iter().map(|f| (f.clone(), std::fs::read(dir.join(&f)).unwrap_or_default())).collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Whatever the output folder holds, a command deletes or changes
        /// no file it did not write: only the files listed by a marker of
        /// its own kind may go.
        #[test]
        fn no_command_deletes_a_file_it_did_not_write(
            state in states(),
            nested in proptest::option::of(kinds()),
            stray in any::<bool>(),
            kind in kinds(),
            commit in any::<bool>(),
        ) {
            let root = scratch("prop");
            let out = root.join("out");
            std::fs::create_dir_all(root.join("elsewhere")).unwrap();
            std::fs::write(root.join("elsewhere/keep.txt"), "keep").unwrap();
            match &state {
                State::Missing => {}
                State::Empty => std::fs::create_dir_all(&out).unwrap(),
                State::Foreign => {
                    std::fs::create_dir_all(out.join("data")).unwrap();
                    std::fs::write(out.join("data/raw.csv"), "raw").unwrap();
                }
                State::Older(k) => output(&out, *k, &["summary.json", "traces/x.npy"]),
                #[cfg(unix)]
                State::Link => std::os::unix::fs::symlink(root.join("elsewhere"), &out).unwrap(),
                #[cfg(not(unix))]
                State::Link => {}
                State::File => std::fs::write(&out, "a file").unwrap(),
            }
            if let (Some(k), true) = (nested, out.is_dir() && !matches!(state, State::Link)) {
                output(&out.join("nested"), k, &["n.csv"]);
            }
            if stray && out.is_dir() && !matches!(state, State::Link) {
                std::fs::write(out.join("stray.txt"), "mine").unwrap();
            }
            let ours: BTreeSet<String> = match (&state, output_kind(&out)) {
                (State::Older(_), Some(k)) if k == kind => {
                    read_marker(&out).unwrap().files.into_iter().chain([MARKER.to_owned()]).collect()
                }
                _ => BTreeSet::new(),
            };
            let before = snapshot(&root);
            if let Ok(s) = Staging::begin(&out, kind) {
                std::fs::write(s.path().join("new.csv"), "new").unwrap();
                if commit {
                    let _ = s.commit();
                }
            }
            let after: std::collections::BTreeMap<String, Vec<u8>> = snapshot(&root).into_iter().collect();
            for (file, bytes) in before {
                let own = file.strip_prefix("out/").is_some_and(|f| ours.contains(f));
                if !own {
                    prop_assert_eq!(after.get(&file), Some(&bytes), "{} changed or lost ({:?})", file, state);
                }
            }
            let stale = names(&root).into_iter().filter(|n| n.contains(".tmp-")).count();
            prop_assert_eq!(stale, 0);
            let _ = std::fs::remove_dir_all(&root);
        }
    }
}
