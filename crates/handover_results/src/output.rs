//! Atomic outputs: every command that writes an output folder or file writes it beside the
//! destination first and renames it into place at the end, so that a failure (an error, a
//! panic, a full disk) leaves the destination exactly as it was.
//!
//! - [`AtomicDir`]: an output folder. [`AtomicDir::create`] refuses a non-empty destination
//!   unless `force` is given (which replaces it *whole*, so no stale file of an earlier run
//!   survives), makes a temporary folder `.<name>.tmp-<pid>` in the same parent folder (so the
//!   final rename stays on one file system), and [`AtomicDir::commit`] renames it to the
//!   destination. Dropped without a commit, it removes the temporary folder.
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
    dest: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

impl AtomicDir {
    /// Prepares to write the folder `dest`: creates its parent folders if needed and an empty
    /// temporary folder beside it.
    ///
    /// # Errors
    /// [`ResultsError::Output`] if `dest` is a file, or a non-empty folder and `force` is
    /// false; [`ResultsError::Io`] if the temporary folder cannot be made.
    pub fn create(dest: &Path, force: bool) -> Result<Self, ResultsError> {
        let (parent, tmp) = sibling(dest, "tmp")?;
        if dest.exists() {
            if !dest.is_dir() {
                return Err(refuse(dest, "exists and is not a folder"));
            }
            if !force && non_empty_dir(dest)? {
                return Err(refuse(
                    dest,
                    "is not empty; give --force to replace it whole, or choose another --out",
                ));
            }
        }
        std::fs::create_dir_all(&parent).map_err(|e| ResultsError::io(&parent, e))?;
        if tmp.exists() {
            // Left by a killed earlier run of this same process id.
            std::fs::remove_dir_all(&tmp).map_err(|e| ResultsError::io(&tmp, e))?;
        }
        std::fs::create_dir(&tmp).map_err(|e| ResultsError::io(&tmp, e))?;
        Ok(Self {
            dest: dest.to_path_buf(),
            tmp,
            committed: false,
        })
    }

    /// The temporary folder to write into.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// The destination folder (what the user asked for, for messages).
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Moves the temporary folder to the destination. An existing destination (empty, or
    /// any with `force`) is first renamed aside, then removed after the new one is in place;
    /// if the final rename fails, the old one is put back.
    ///
    /// # Errors
    /// [`ResultsError::Io`] naming the folder whose rename or removal failed.
    pub fn commit(mut self) -> Result<PathBuf, ResultsError> {
        let old = if self.dest.exists() {
            let (_, old) = sibling(&self.dest, "old")?;
            if old.exists() {
                std::fs::remove_dir_all(&old).map_err(|e| ResultsError::io(&old, e))?;
            }
            std::fs::rename(&self.dest, &old).map_err(|e| ResultsError::io(&self.dest, e))?;
            Some(old)
        } else {
            None
        };
        if let Err(e) = std::fs::rename(&self.tmp, &self.dest) {
            if let Some(old) = &old {
                let _ = std::fs::rename(old, &self.dest);
            }
            return Err(ResultsError::io(&self.dest, e));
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
        }
    }
}

/// One output file written atomically: write [`AtomicFile::path`], then
/// [`AtomicFile::commit`] renames it to the destination; dropped before, it is removed.
#[derive(Debug)]
pub struct AtomicFile {
    dest: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

impl AtomicFile {
    /// Prepares to write the file `dest` (its parent folders are created if needed).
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
        std::fs::create_dir_all(&parent).map_err(|e| ResultsError::io(&parent, e))?;
        Ok(Self {
            dest: dest.to_path_buf(),
            tmp,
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
        }
    }
}

/// `path` made absolute with symbolic links resolved; for a path that does not exist yet,
/// its nearest existing ancestor is canonicalized and the rest appended.
fn canonical(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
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
