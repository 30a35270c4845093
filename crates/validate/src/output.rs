//! Atomic output files: written to a temporary name in the same directory and
//! renamed into place, so an interrupted run leaves complete files or none.

use std::io::Write;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why an output location cannot be used (bad input: found before any computation).
#[derive(Debug, Error)]
pub enum OutPathError {
    #[error("{}: exists and is not a directory", .path.display())]
    NotADirectory { path: PathBuf },
    #[error("{}: is a directory, not a file", .path.display())]
    IsADirectory { path: PathBuf },
    #[error("{}: does not exist", .path.display())]
    Missing { path: PathBuf },
    #[error("{}: cannot be created: {source}", .path.display())]
    Create { path: PathBuf, source: std::io::Error },
    #[error("{}: is not writable: {source}", .path.display())]
    NotWritable { path: PathBuf, source: std::io::Error },
}

/// Create `dir` if needed and check that files can be written into it, so an
/// unusable `--out` is reported before a run computes anything.
pub fn prepare_out_dir(dir: &Path) -> Result<(), OutPathError> {
    if dir.exists() && !dir.is_dir() {
        return Err(OutPathError::NotADirectory { path: dir.to_path_buf() });
    }
    std::fs::create_dir_all(dir).map_err(|source| OutPathError::Create { path: dir.to_path_buf(), source })?;
    check_writable_dir(dir)
}

/// `dir` exists, is a directory and takes new files (probed by creating one:
/// permission bits do not tell, e.g. for root or a read-only mount).
pub fn check_writable_dir(dir: &Path) -> Result<(), OutPathError> {
    if !dir.exists() {
        return Err(OutPathError::Missing { path: dir.to_path_buf() });
    }
    if !dir.is_dir() {
        return Err(OutPathError::NotADirectory { path: dir.to_path_buf() });
    }
    // named like a `write_atomic` temporary, so a killed process's probe is cleaned up too
    let probe = dir.join(format!(".spurgear-probe.tmp-{}", std::process::id()));
    std::fs::File::create(&probe).map_err(|source| OutPathError::NotWritable { path: dir.to_path_buf(), source })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// [`prepare_out_dir`] for the directory of the output file `path`, which must
/// not be a directory itself.
pub fn prepare_out_file(path: &Path) -> Result<(), OutPathError> {
    if path.is_dir() {
        return Err(OutPathError::IsADirectory { path: path.to_path_buf() });
    }
    match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) => prepare_out_dir(dir),
        None => check_writable_dir(Path::new(".")),
    }
}

pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp: PathBuf = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// Remove temporary files `write_atomic` left in `dir` when a run was killed
/// between writing and renaming (they are never visible outputs).
pub fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".tmp-") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Files a study produced: `(file name relative to the output directory, contents)`.
pub type OutputFiles = Vec<(String, Vec<u8>)>;

/// A CSV table built in memory.
#[derive(Debug, Default)]
pub struct Csv {
    buf: String,
}

impl Csv {
    pub fn new(header: &[&str]) -> Self {
        let mut c = Csv { buf: String::new() };
        c.buf.push_str(&header.join(","));
        c.buf.push('\n');
        c
    }

    pub fn row(&mut self, cells: &[String]) {
        self.buf.push_str(&cells.join(","));
        self.buf.push('\n');
    }

    pub fn into_bytes(self) -> Vec<u8> {
        self.buf.into_bytes()
    }

    pub fn into_string(self) -> String {
        self.buf
    }
}

/// Float for CSV tables: the shortest decimal that parses back to the same
/// `f64` (so a table read back, e.g. to merge shards or resume, is lossless).
pub fn f(v: f64) -> String {
    format!("{v:e}")
}
