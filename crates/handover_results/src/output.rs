//! Atomic outputs: every command that writes an output folder or file writes it beside the
//! destination first and renames it into place at the end, so that a failure (an error, a
//! panic, a full disk) leaves the destination exactly as it was.
//!
//! - [`AtomicDir`]: an output folder. [`AtomicDir::create`] refuses a non-empty destination
//!   unless `force` is given (which replaces it *whole*, so no stale file of an earlier run
//!   survives), makes a temporary folder `.<name>.tmp-<pid>` in the same parent folder (so the
//!   final rename stays on one file system), and [`AtomicDir::commit`] renames it to the
//!   destination. Dropped without a commit, it removes the temporary folder and the parent
//!   folders it had to create. Every output folder holds the marker file
//!   [`OUTPUT_MARKER`]; `force` replaces only a folder that holds it (an earlier output), and
//!   never the file system root, the home folder, or a folder holding the current directory.
//!   Temporary folders left by a killed earlier run (whose process is gone) are removed on
//!   Linux; elsewhere they stay and may be deleted by hand.
//! - [`AtomicFile`]: the same for one file (`.<name>.tmp-<pid>` beside it, then a rename);
//!   an existing destination file is refused unless `force` is given.
//! - [`check_output_not_input`]: refuses an output path that is one of the command's inputs,
//!   or (for a folder) contains one, comparing canonicalized paths.
//!
//! ```
//! use handover_results::AtomicDir;
//! let parent = tempfile::tempdir().unwrap();
//! let out = parent.path().join("out");
//! let dir = AtomicDir::create(&out, false).unwrap();
//! std::fs::write(dir.path().join("a.txt"), "1").unwrap();
//! assert!(!out.exists()); // nothing at the destination before the commit
//! dir.commit().unwrap();
//! assert_eq!(std::fs::read_to_string(out.join("a.txt")).unwrap(), "1");
//! // A second run into the same, now non-empty, folder needs `force`.
//! assert!(AtomicDir::create(&out, false).is_err());
//! ```

use std::path::{Path, PathBuf};

use crate::error::ResultsError;

fn refuse(path: &Path, reason: impl Into<String>) -> ResultsError {
    ResultsError::Output {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// `parent/.<name>.<tag>-<pid>`: a sibling of `dest`, hidden, unique per process.
fn sibling(dest: &Path, tag: &str) -> Result<(PathBuf, PathBuf), ResultsError> {
    let name = dest
        .file_name()
        .ok_or_else(|| refuse(dest, "is not a file or folder name (ends in `..` or `/`?)"))?;
    let parent = match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut hidden = std::ffi::OsString::from(".");
    hidden.push(name);
    hidden.push(format!(".{tag}-{}", std::process::id()));
    Ok((parent.clone(), parent.join(hidden)))
}

/// The destination `dest` as the file system will see it: absolute, with every `.` and `..`
/// resolved (a `..` after a folder that does not exist yet is resolved by name, as
/// `create_dir_all` would), and the parent's symbolic links resolved. The last component is
/// kept as given, so a symbolic link named as the output is replaced, not its target. A
/// destination ending in `..` or `.` is the folder it names.
fn resolve_dest(dest: &Path) -> PathBuf {
    match dest.components().next_back() {
        Some(std::path::Component::Normal(name)) => {
            let parent = match dest.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            canonical(parent).join(name)
        }
        _ => canonical(dest),
    }
}

/// The marker file [`AtomicDir`] writes into every output folder: `--force` replaces only a
/// folder that holds it (or an empty one), so it never deletes a folder it did not write.
pub const OUTPUT_MARKER: &str = ".handover-output";

/// Refuses a destination (canonicalized: `dest`) that is the file system root, the home
/// folder `home`, or that is or holds the current directory `cwd`.
fn refuse_dangerous(
    shown: &Path,
    dest: &Path,
    cwd: Option<&Path>,
    home: Option<&Path>,
) -> Result<(), ResultsError> {
    if dest.parent().is_none() {
        return Err(refuse(
            shown,
            "is the file system root; choose another --out",
        ));
    }
    if home.is_some_and(|h| h == dest) {
        return Err(refuse(shown, "is the home folder; choose another --out"));
    }
    if let Some(c) = cwd
        && c.starts_with(dest)
    {
        return Err(refuse(
            shown,
            format!(
                "is or holds the current directory {}; replacing it would delete it, choose another --out",
                c.display()
            ),
        ));
    }
    Ok(())
}

/// Creates `dir` and its missing ancestors; returns those it created, deepest first.
fn create_parents(dir: &Path) -> Result<Vec<PathBuf>, ResultsError> {
    let mut missing = Vec::new();
    let mut cur = Some(dir);
    while let Some(c) = cur {
        if c.as_os_str().is_empty() || c.exists() {
            break;
        }
        missing.push(c.to_path_buf());
        cur = c.parent();
    }
    std::fs::create_dir_all(dir).map_err(|e| ResultsError::io(dir, e))?;
    Ok(missing)
}

/// Removes the (empty) folders `created` made, deepest first; ignores failures.
fn remove_created(created: &[PathBuf]) {
    for d in created {
        if std::fs::remove_dir(d).is_err() {
            break;
        }
    }
}

/// True if process `pid` is alive (Linux: `/proc/<pid>` exists). Elsewhere: assumed alive.
fn pid_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// Removes `.<name>.old-<pid>` folders in `parent` left by a killed earlier run whose
/// process `pid` is no longer alive: an earlier output already replaced. A killed run's
/// `.<name>.tmp-<pid>` is left alone: it may hold the only copy of a partial recording (a
/// live session), so only its owner may delete it.
fn remove_stale(parent: &Path, name: &std::ffi::OsStr) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let name = name.to_string_lossy();
    for e in entries.flatten() {
        let file = e.file_name();
        let file = file.to_string_lossy();
        let Some(rest) = file
            .strip_prefix('.')
            .and_then(|r| r.strip_prefix(name.as_ref()))
        else {
            continue;
        };
        let pid = rest
            .strip_prefix(".old-")
            .and_then(|p| p.parse::<u32>().ok());
        if let Some(pid) = pid
            && pid != std::process::id()
            && !pid_alive(pid)
            && e.path().is_dir()
        {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// Refuses to replace `dest` (shown to the user as `shown`) unless it does not exist, is an
/// empty folder, or, with `force`, is an earlier output (holds [`OUTPUT_MARKER`]). Checked
/// when the output is prepared and again just before it is committed, so a folder that
/// appeared at the destination meanwhile is never deleted.
fn check_replaceable(shown: &Path, dest: &Path, force: bool) -> Result<(), ResultsError> {
    if !dest.exists() {
        return Ok(());
    }
    if !dest.is_dir() {
        return Err(refuse(shown, "exists and is not a folder"));
    }
    if non_empty_dir(dest)? {
        if !force {
            return Err(refuse(
                shown,
                "is not empty; give --force to replace it whole, or choose another --out",
            ));
        }
        if !dest.join(OUTPUT_MARKER).is_file() {
            return Err(refuse(
                shown,
                format!(
                    "is not empty and not an earlier output of handover (no {OUTPUT_MARKER} in it), so --force does not replace it; choose another --out, or empty or remove the folder yourself"
                ),
            ));
        }
    }
    Ok(())
}

/// True if `dir` is a folder holding at least one entry.
fn non_empty_dir(dir: &Path) -> Result<bool, ResultsError> {
    let mut entries = std::fs::read_dir(dir).map_err(|e| ResultsError::io(dir, e))?;
    Ok(entries.next().is_some())
}

/// An output folder written atomically (see the module docs).
///
/// Write everything into [`AtomicDir::path`], then call [`AtomicDir::commit`]. If the value is
/// dropped before (an error returned with `?`, a panic), the temporary folder is removed and
/// the destination is untouched.
#[derive(Debug)]
pub struct AtomicDir {
    /// The destination as the user gave it (for messages).
    dest: PathBuf,
    /// The destination resolved ([`resolve_dest`]): what is checked and replaced.
    resolved: PathBuf,
    tmp: PathBuf,
    /// `--force`: an earlier output at the destination may be replaced.
    force: bool,
    /// Parent folders `create` made, deepest first (removed again if not committed).
    created: Vec<PathBuf>,
    committed: bool,
}

impl AtomicDir {
    /// Prepares to write the folder `dest`: creates its missing parent folders (removed
    /// again if the value is dropped without a commit) and an empty temporary folder beside
    /// it holding the marker [`OUTPUT_MARKER`]; removes stale temporary folders of `dest`
    /// left by killed earlier runs.
    ///
    /// # Errors
    /// [`ResultsError::Output`] if `dest` is a file, the file system root, the home folder,
    /// or is or holds the current directory; or a non-empty folder and `force` is false, or
    /// a non-empty folder without the marker (not an earlier output); [`ResultsError::Io`] if
    /// the temporary folder cannot be made.
    pub fn create(dest: &Path, force: bool) -> Result<Self, ResultsError> {
        let shown = dest;
        let dest = resolve_dest(dest);
        let canon = canonical(&dest);
        let cwd = std::env::current_dir().ok().map(|c| canonical(&c));
        let home = std::env::var_os("HOME")
            .filter(|h| !h.is_empty())
            .map(|h| canonical(Path::new(&h)));
        refuse_dangerous(shown, &canon, cwd.as_deref(), home.as_deref())?;
        let (parent, tmp) = sibling(&dest, "tmp")?;
        check_replaceable(shown, &dest, force)?;
        let created = create_parents(&parent)?;
        let dir = Self {
            dest: shown.to_path_buf(),
            resolved: dest.clone(),
            tmp,
            force,
            created,
            committed: false,
        };
        if let Some(name) = dest.file_name() {
            remove_stale(&parent, name);
        }
        if dir.tmp.exists() {
            // Left by a killed earlier run of this same process id.
            std::fs::remove_dir_all(&dir.tmp).map_err(|e| ResultsError::io(&dir.tmp, e))?;
        }
        std::fs::create_dir(&dir.tmp).map_err(|e| ResultsError::io(&dir.tmp, e))?;
        let marker = dir.tmp.join(OUTPUT_MARKER);
        std::fs::write(
            &marker,
            "This folder was written by handover; `--force` may replace it.\n",
        )
        .map_err(|e| ResultsError::io(&marker, e))?;
        Ok(dir)
    }

    /// The temporary folder to write into.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// The destination folder (what the user asked for, for messages).
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Gives up the rename and keeps the temporary folder as it is (for an output that is
    /// worth keeping after an error, e.g. a live session's recording); returns its path.
    pub fn keep(mut self) -> PathBuf {
        self.committed = true;
        self.tmp.clone()
    }

    /// Moves the temporary folder to the destination. An existing destination (empty, or
    /// any with `force`) is first renamed aside, then removed after the new one is in place;
    /// if the final rename fails, the old one is put back.
    ///
    /// # Errors
    /// [`ResultsError::Io`] naming the folder whose rename or removal failed.
    pub fn commit(mut self) -> Result<PathBuf, ResultsError> {
        // The destination may have changed since `create` (a long run): check it again, and
        // on a refusal keep the finished output in its temporary folder and say where.
        if let Err(e) = check_replaceable(&self.dest, &self.resolved, self.force) {
            let kept = self.keep();
            return Err(ResultsError::Output {
                path: kept.clone(),
                reason: format!("was kept: the output is complete there, but {e}"),
            });
        }
        let old = if self.resolved.exists() {
            let (_, old) = sibling(&self.resolved, "old")?;
            if old.exists() {
                std::fs::remove_dir_all(&old).map_err(|e| ResultsError::io(&old, e))?;
            }
            std::fs::rename(&self.resolved, &old)
                .map_err(|e| ResultsError::io(&self.resolved, e))?;
            Some(old)
        } else {
            None
        };
        if let Err(e) = std::fs::rename(&self.tmp, &self.resolved) {
            if let Some(old) = &old {
                let _ = std::fs::rename(old, &self.resolved);
            }
            return Err(ResultsError::io(&self.resolved, e));
        }
        self.committed = true;
        if let Some(old) = old {
            std::fs::remove_dir_all(&old).map_err(|e| ResultsError::io(&old, e))?;
        }
        Ok(self.dest.clone())
    }
}

impl Drop for AtomicDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
            remove_created(&self.created);
        }
    }
}

/// One output file written atomically: write [`AtomicFile::path`], then
/// [`AtomicFile::commit`] renames it to the destination; dropped before, it is removed.
#[derive(Debug)]
pub struct AtomicFile {
    dest: PathBuf,
    tmp: PathBuf,
    /// Parent folders `create` made, deepest first (removed again if not committed).
    created: Vec<PathBuf>,
    committed: bool,
}

impl AtomicFile {
    /// Prepares to write the file `dest` (its missing parent folders are created, and removed
    /// again if the value is dropped without a commit).
    ///
    /// # Errors
    /// [`ResultsError::Output`] if `dest` is a folder, or exists and `force` is false;
    /// [`ResultsError::Io`] if the parent folder cannot be made.
    pub fn create(dest: &Path, force: bool) -> Result<Self, ResultsError> {
        let (parent, tmp) = sibling(dest, "tmp")?;
        if dest.is_dir() {
            return Err(refuse(dest, "is a folder, expected a file"));
        }
        if dest.exists() && !force {
            return Err(refuse(
                dest,
                "exists; give --force to replace it, or choose another --out",
            ));
        }
        let created = create_parents(&parent)?;
        Ok(Self {
            dest: dest.to_path_buf(),
            tmp,
            created,
            committed: false,
        })
    }

    /// The temporary file to write.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Renames the temporary file to the destination (replacing it, with `force`).
    ///
    /// # Errors
    /// [`ResultsError::Io`] if the rename fails.
    pub fn commit(mut self) -> Result<PathBuf, ResultsError> {
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| ResultsError::io(&self.dest, e))?;
        self.committed = true;
        Ok(self.dest.clone())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
            remove_created(&self.created);
        }
    }
}

/// `path` made absolute with symbolic links resolved; for a path that does not exist yet,
/// its nearest existing ancestor is canonicalized and the rest appended.
fn canonical(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    // Resolve `.` and `..` first: a `..` after an existing folder is its physical parent
    // (symbolic links resolved, as the kernel does), after a missing one the name is dropped
    // (as `create_dir_all` would create and leave it). Without this, `missing/../x` kept
    // its `..` and was compared (and replaced) as a different folder than `x`.
    let absolute = if path.is_absolute() {
        path.to_path_buf()
    } else {
        match std::env::current_dir() {
            Ok(c) => c.join(path),
            Err(_) => path.to_path_buf(),
        }
    };
    let mut lexical = PathBuf::new();
    for c in absolute.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                if let Ok(real) = lexical.canonicalize() {
                    lexical = real;
                }
                lexical.pop();
            }
            other => lexical.push(other.as_os_str()),
        }
    }
    if let Ok(p) = lexical.canonicalize() {
        return p;
    }
    let path = lexical.as_path();
    let mut rest = Vec::new();
    let mut cur = path;
    loop {
        match (cur.file_name(), cur.parent()) {
            (Some(name), Some(parent)) => {
                rest.push(name.to_os_string());
                cur = parent;
                let base = if cur.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    cur
                };
                if let Ok(p) = base.canonicalize() {
                    let mut out = p;
                    out.extend(rest.iter().rev());
                    return out;
                }
            }
            _ => return path.to_path_buf(),
        }
    }
}

/// Refuses an output `out` that is one of `inputs` (`(flag, path)`, e.g. `("--a", a.csv)`)
/// or, when `out` is a folder, one that holds an input (replacing it would delete it).
/// Paths are compared canonicalized, so `./x.csv` and `x.csv` are the same.
///
/// # Errors
/// [`ResultsError::Output`] naming the output and the input flag.
pub fn check_output_not_input(out: &Path, inputs: &[(&str, &Path)]) -> Result<(), ResultsError> {
    let o = canonical(out);
    for (flag, input) in inputs {
        let i = canonical(input);
        if i == o {
            return Err(refuse(
                out,
                format!(
                    "is also the input {flag} {}; writing it would overwrite the input",
                    input.display()
                ),
            ));
        }
        if i.starts_with(&o) {
            return Err(refuse(
                out,
                format!(
                    "holds the input {flag} {}; replacing the folder would delete the input",
                    input.display()
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failure_leaves_the_destination_untouched() {
        let parent = tempfile::tempdir().unwrap();
        let out = parent.path().join("out");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("old.txt"), "old").unwrap();
        std::fs::write(out.join(OUTPUT_MARKER), "").unwrap();
        // Refused without force.
        let e = AtomicDir::create(&out, false).unwrap_err().to_string();
        assert!(e.contains("is not empty; give --force"), "{e}");
        // With force, but dropped before the commit: the old content stays, no temp folder.
        {
            let dir = AtomicDir::create(&out, true).unwrap();
            std::fs::write(dir.path().join("new.txt"), "new").unwrap();
        }
        assert_eq!(std::fs::read_to_string(out.join("old.txt")).unwrap(), "old");
        assert_eq!(std::fs::read_dir(parent.path()).unwrap().count(), 1);
        // With force and a commit: replaced whole, no stale file, nothing else left beside it.
        let dir = AtomicDir::create(&out, true).unwrap();
        std::fs::write(dir.path().join("new.txt"), "new").unwrap();
        dir.commit().unwrap();
        assert!(!out.join("old.txt").exists());
        assert_eq!(std::fs::read_to_string(out.join("new.txt")).unwrap(), "new");
        assert_eq!(std::fs::read_dir(parent.path()).unwrap().count(), 1);
        // An empty folder is fine without force; a file is not a folder.
        let empty = parent.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        AtomicDir::create(&empty, false).unwrap().commit().unwrap();
        let file = parent.path().join("f");
        std::fs::write(&file, "x").unwrap();
        assert!(AtomicDir::create(&file, true).is_err());
    }

    #[test]
    fn force_replaces_only_an_earlier_output_never_root_home_or_the_current_directory() {
        let parent = tempfile::tempdir().unwrap();
        // A folder we did not write: refused even with force, untouched.
        let theirs = parent.path().join("theirs");
        std::fs::create_dir(&theirs).unwrap();
        std::fs::write(theirs.join("thesis.tex"), "x").unwrap();
        let e = AtomicDir::create(&theirs, true).unwrap_err().to_string();
        assert!(
            e.contains("not an earlier output") && e.contains(OUTPUT_MARKER),
            "{e}"
        );
        assert!(theirs.join("thesis.tex").exists());
        // Our output holds the marker, so a second run with force replaces it.
        let ours = parent.path().join("ours");
        AtomicDir::create(&ours, false).unwrap().commit().unwrap();
        assert!(ours.join(OUTPUT_MARKER).is_file());
        std::fs::write(ours.join("a.txt"), "1").unwrap();
        AtomicDir::create(&ours, true).unwrap().commit().unwrap();
        assert!(!ours.join("a.txt").exists());
        // The root, the home folder, a folder holding the current directory.
        assert!(AtomicDir::create(Path::new("/"), true).is_err());
        let root = refuse_dangerous(Path::new("/"), Path::new("/"), None, None);
        assert!(root.unwrap_err().to_string().contains("root"));
        let home = refuse_dangerous(
            Path::new("h"),
            Path::new("/home/u"),
            None,
            Some(Path::new("/home/u")),
        );
        assert!(home.unwrap_err().to_string().contains("home folder"));
        let cwd = refuse_dangerous(
            Path::new("w"),
            Path::new("/tmp/w"),
            Some(Path::new("/tmp/w/sub")),
            None,
        );
        assert!(cwd.unwrap_err().to_string().contains("current directory"));
        let cwd = refuse_dangerous(
            Path::new("w"),
            Path::new("/tmp/w"),
            Some(Path::new("/tmp/w")),
            None,
        );
        assert!(cwd.is_err());
        assert!(
            refuse_dangerous(
                Path::new("w"),
                Path::new("/tmp/w"),
                Some(Path::new("/tmp/wx")),
                Some(Path::new("/home/u"))
            )
            .is_ok()
        );
    }

    #[test]
    fn a_dropped_dir_removes_the_parents_it_created_and_stale_temp_folders_go() {
        let parent = tempfile::tempdir().unwrap();
        let out = parent.path().join("a/b/out");
        {
            let _dir = AtomicDir::create(&out, false).unwrap();
            assert!(parent.path().join("a/b").is_dir());
        }
        assert_eq!(std::fs::read_dir(parent.path()).unwrap().count(), 0);
        // A replaced earlier output of a process that is gone (pid beyond any live one) is
        // removed; a killed run's temporary folder stays (it may hold a partial live
        // recording), and so does one of a live process (pid 1 is alive).
        let stale_old = parent.path().join(".out.old-4000000000");
        let stale_tmp = parent.path().join(".out.tmp-4000000000");
        let live = parent.path().join(".out.old-1");
        for d in [&stale_old, &stale_tmp, &live] {
            std::fs::create_dir(d).unwrap();
        }
        let out = parent.path().join("out");
        AtomicDir::create(&out, false).unwrap().commit().unwrap();
        if cfg!(target_os = "linux") {
            assert!(!stale_old.exists());
        }
        assert!(stale_tmp.exists());
        assert!(live.exists());
        // The same for a file.
        {
            let _f = AtomicFile::create(&parent.path().join("x/y/a.csv"), false).unwrap();
            assert!(parent.path().join("x/y").is_dir());
        }
        assert!(!parent.path().join("x").exists());
    }

    /// `missing/../x` is `x`: a user's non-empty folder `x` reached through a `..` after a
    /// folder that does not exist is refused like `x` itself (it was deleted at commit,
    /// without `--force`, when `..` hid it from the checks).
    #[test]
    fn a_dot_dot_after_a_missing_folder_is_the_folder_it_names() {
        let parent = tempfile::tempdir().unwrap();
        let mine = parent.path().join("mine");
        std::fs::create_dir(&mine).unwrap();
        std::fs::write(mine.join("thesis.tex"), "x").unwrap();
        let sneaky = parent.path().join("missing/../mine");
        let e = AtomicDir::create(&sneaky, false).unwrap_err().to_string();
        assert!(e.contains("is not empty"), "{e}");
        let e = AtomicDir::create(&sneaky, true).unwrap_err().to_string();
        assert!(e.contains("not an earlier output"), "{e}");
        assert!(mine.join("thesis.tex").is_file());
        assert!(!parent.path().join("missing").exists());
        // As an output of a run, `x/../y` writes `y`.
        let dir = AtomicDir::create(&parent.path().join("missing/../fresh"), false).unwrap();
        std::fs::write(dir.path().join("a"), "1").unwrap();
        dir.commit().unwrap();
        assert!(parent.path().join("fresh/a").is_file());
        assert!(!parent.path().join("missing").exists());
    }

    /// A folder that appears at the destination while the output is being written (a
    /// second run, the user) is not deleted at commit; the finished output is kept in its
    /// temporary folder and the error says where.
    #[test]
    fn commit_checks_the_destination_again() {
        let parent = tempfile::tempdir().unwrap();
        let out = parent.path().join("out");
        let dir = AtomicDir::create(&out, false).unwrap();
        std::fs::write(dir.path().join("summary.json"), "{}").unwrap();
        let tmp = dir.path().to_path_buf();
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        let e = dir.commit().unwrap_err().to_string();
        assert!(e.contains("was kept") && e.contains("is not empty"), "{e}");
        assert_eq!(
            std::fs::read_to_string(out.join("notes.txt")).unwrap(),
            "mine"
        );
        assert!(tmp.join("summary.json").is_file());
    }

    #[test]
    fn files_are_replaced_only_with_force() {
        let parent = tempfile::tempdir().unwrap();
        let out = parent.path().join("sub/a.csv");
        let f = AtomicFile::create(&out, false).unwrap();
        std::fs::write(f.path(), "1").unwrap();
        assert!(!out.exists());
        f.commit().unwrap();
        assert!(AtomicFile::create(&out, false).is_err());
        {
            let f = AtomicFile::create(&out, true).unwrap();
            std::fs::write(f.path(), "2").unwrap();
        }
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "1");
        let f = AtomicFile::create(&out, true).unwrap();
        std::fs::write(f.path(), "2").unwrap();
        f.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "2");
        assert_eq!(
            std::fs::read_dir(parent.path().join("sub"))
                .unwrap()
                .count(),
            1
        );
    }

    #[test]
    fn outputs_equal_to_or_holding_inputs_are_refused() {
        let parent = tempfile::tempdir().unwrap();
        let a = parent.path().join("a.csv");
        std::fs::write(&a, "x").unwrap();
        let dotted = parent.path().join(".").join("a.csv");
        let e = check_output_not_input(&dotted, &[("--a", &a)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("is also the input --a"), "{e}");
        let e = check_output_not_input(parent.path(), &[("--track", &a)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("holds the input --track"), "{e}");
        let other = parent.path().join("new/out.csv");
        assert!(check_output_not_input(&other, &[("--a", &a)]).is_ok());
    }
}
