//! Files written under a hidden temporary name beside their destination and renamed into
//! place, durably: the file is flushed to the disk (fsync) before the rename and its folder
//! after it, so neither a killed process nor a power loss leaves a partial file under the
//! real name. Live temporaries are listed, so that an interrupted run (SIGINT, SIGTERM)
//! removes them before it exits ([`remove_live`]).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::{Error, Result};

/// The temporaries of this process not yet renamed or removed.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|p| p.into_inner())
}

fn remove_listed(files: &mut Vec<PathBuf>) {
    for p in files.drain(..) {
        let _ = std::fs::remove_file(p);
    }
}

/// Removes every live temporary of this process.
pub fn remove_live() {
    remove_listed(&mut live());
}

/// Removes every live temporary and exits with `status`, holding the list so that no writer
/// renames or starts a file in between (an interrupted run, signal `sig`).
pub fn remove_live_and_exit(status: i32, sig: i32) -> ! {
    let mut files = live();
    remove_listed(&mut files);
    eprintln!("respmap: stopped by signal {sig}; its temporary files are removed");
    std::process::exit(status)
}

/// What every temporary of `dest` is named before its owner's pid: `.name.tmp-`.
pub fn temporary_prefix(dest: &Path) -> String {
    let fname = dest
        .file_name()
        .map_or("out".into(), |s| s.to_string_lossy());
    format!(".{fname}.tmp-")
}

/// The hidden temporary name of `dest` for this process: `.name.tmp-<pid>`, plus `.ext` where
/// a writer picks its format from the extension.
pub fn temporary_of(dest: &Path, ext: Option<&str>) -> PathBuf {
    let dir = folder_of(dest);
    let mut name = format!("{}{}", temporary_prefix(dest), std::process::id());
    if let Some(e) = ext {
        name = format!("{name}.{e}");
    }
    dir.join(name)
}

fn folder_of(dest: &Path) -> PathBuf {
    match dest.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Flushes a folder's entries (a rename in it) to the disk. Where a folder cannot be opened
/// for that (some file systems), the rename stands as it is.
fn sync_folder(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// A temporary file beside `dest` that becomes `dest` on [`Staged::commit`] and is removed
/// if dropped uncommitted.
pub struct Staged {
    pub tmp: PathBuf,
    pub dest: PathBuf,
    done: bool,
}

impl Staged {
    /// Creates the temporary file (and the destination's folder).
    pub fn create(dest: &Path) -> Result<(Staged, File)> {
        let staged = Staged::name(dest, None)?;
        let file = File::create(&staged.tmp).map_err(|e| {
            Error::file_because(folder_of(dest), "cannot write in the output folder", e)
        })?;
        Ok((staged, file))
    }

    /// Names the temporary of `dest` (with `ext`, for writers that create it themselves)
    /// and lists it as live; creates the destination's folder.
    pub fn name(dest: &Path, ext: Option<&str>) -> Result<Staged> {
        let dir = folder_of(dest);
        std::fs::create_dir_all(&dir)
            .map_err(|e| Error::file_because(&dir, "cannot create the output folder", e))?;
        let tmp = temporary_of(dest, ext);
        live().push(tmp.clone());
        Ok(Staged {
            tmp,
            dest: dest.to_path_buf(),
            done: false,
        })
    }

    /// Writes `bytes` as the whole file.
    pub fn write(dest: &Path, bytes: &[u8]) -> Result<()> {
        let staged = Staged::name(dest, None)?;
        std::fs::write(&staged.tmp, bytes)
            .map_err(|e| Error::file_because(dest, "cannot write", e))?;
        staged.commit()
    }

    /// Flushes the closed temporary to the disk, so that the rename never points at data
    /// still in memory.
    pub fn sync(&self) -> Result<()> {
        File::open(&self.tmp)
            .and_then(|f| f.sync_all())
            .map_err(|e| Error::file_because(&self.dest, "cannot flush the output to the disk", e))
    }

    /// Flushes the file, renames it into place and flushes its folder.
    pub fn commit(self) -> Result<()> {
        self.sync()?;
        self.rename()
    }

    /// Renames an already flushed file into place and flushes its folder.
    pub fn rename(mut self) -> Result<()> {
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| {
            Error::file(
                &self.dest,
                format!("cannot move the output into place: {e}"),
            )
        })?;
        self.done = true;
        live().retain(|p| *p != self.tmp);
        sync_folder(&folder_of(&self.dest));
        Ok(())
    }
}

/// Puts a set of files from one run in place: every file is flushed to the disk before the
/// first rename, so the renames follow each other with no write between them. A crash in
/// that window (a few system calls) can leave some files of the set new and the rest old;
/// every file names the spec it came from (`respmap.spec_sha256`), so a mixed set is seen,
/// and the same spec gives the same bytes, so a mix of two runs of one spec is no mix.
pub fn commit_all(files: Vec<Staged>) -> Result<()> {
    for f in &files {
        f.sync()?;
    }
    for f in files {
        f.rename()?;
    }
    Ok(())
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.tmp);
            live().retain(|p| *p != self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_committed_file_is_in_place_and_a_dropped_one_is_gone() {
        let dir = std::env::temp_dir().join(format!("respmap-staged-{}", std::process::id()));
        let dest = dir.join("a.txt");
        Staged::write(&dest, b"hello").unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"hello");
        let (s, _f) = Staged::create(&dir.join("b.txt")).unwrap();
        let tmp = s.tmp.clone();
        assert!(tmp.exists() && live().contains(&tmp));
        drop(s);
        assert!(!tmp.exists() && !live().contains(&tmp));
        let (s, _f) = Staged::create(&dir.join("c.txt")).unwrap();
        let tmp = s.tmp.clone();
        std::mem::forget(s);
        remove_live();
        assert!(!tmp.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
