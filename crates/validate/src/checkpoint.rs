//! Checkpoints of long studies, so an interrupted `spurgear run` can be
//! resumed with `--resume` and finish with the same files as an uninterrupted
//! run.
//!
//! Layout: `<out>/.checkpoint/<study>/key.json` records what is being computed
//! (the study, the model, the solver and the shard, as JSON); each finished
//! unit of work (a map row, a sweep frequency, a traced curve) is one JSON
//! file beside it, written atomically. Floats are stored in the shortest form
//! that parses back to the same `f64` (serde_json with `float_roundtrip`), and
//! every unit is a deterministic function of the key, so results loaded from
//! a checkpoint are bit-identical to recomputed ones. A study's checkpoint is
//! removed once its output files are written.

use crate::output::{remove_stale_temporaries, write_atomic};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum CheckpointError {
    #[error("checkpoint {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error(
        "checkpoint {path} was written for a different study, model, solver or shard; \
         remove it or run without --resume"
    )]
    Mismatch { path: String },
}

/// The checkpoint directory of one study.
#[derive(Debug)]
pub struct Checkpoint {
    dir: PathBuf,
    loaded: AtomicUsize,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CheckpointError + '_ {
    move |source| CheckpointError::Io { path: path.display().to_string(), source }
}

impl Checkpoint {
    /// Open the checkpoint of `study` under `out`. With `resume`, an existing
    /// checkpoint with the same `key` is kept (a different key is an error);
    /// without, any old checkpoint is discarded.
    pub fn open(out: &Path, study: &str, key: &str, resume: bool) -> Result<Self, CheckpointError> {
        let dir = out.join(".checkpoint").join(study);
        let key_path = dir.join("key.json");
        if dir.exists() {
            // a run killed before its key was in place left nothing usable
            let stored = std::fs::read_to_string(&key_path).ok();
            if resume && stored.as_ref().is_some_and(|k| k != key) {
                return Err(CheckpointError::Mismatch { path: dir.display().to_string() });
            }
            if !resume || stored.is_none() {
                std::fs::remove_dir_all(&dir).map_err(io(&dir))?;
            } else {
                remove_stale_temporaries(&dir);
            }
        }
        if !key_path.exists() {
            write_atomic(&key_path, key.as_bytes()).map_err(io(&key_path))?;
        }
        Ok(Checkpoint { dir, loaded: AtomicUsize::new(0) })
    }

    fn path(&self, unit: &str) -> PathBuf {
        self.dir.join(format!("{unit}.json"))
    }

    /// A finished unit, if stored (an unreadable or truncated file counts as absent).
    pub fn load<T: DeserializeOwned>(&self, unit: &str) -> Option<T> {
        let text = std::fs::read_to_string(self.path(unit)).ok()?;
        let v = serde_json::from_str(&text).ok()?;
        self.loaded.fetch_add(1, Ordering::Relaxed);
        Some(v)
    }

    /// Store a finished unit (atomically).
    pub fn store<T: Serialize>(&self, unit: &str, value: &T) -> Result<(), CheckpointError> {
        let path = self.path(unit);
        let text = serde_json::to_vec(value)
            .map_err(|e| CheckpointError::Io { path: path.display().to_string(), source: std::io::Error::other(e) })?;
        write_atomic(&path, &text).map_err(io(&path))
    }

    /// How many units were loaded instead of computed.
    pub fn loaded(&self) -> usize {
        self.loaded.load(Ordering::Relaxed)
    }

    /// Remove the checkpoint (after the study's outputs are written), and the
    /// `.checkpoint` directory when it is empty.
    pub fn remove(self) -> Result<(), CheckpointError> {
        std::fs::remove_dir_all(&self.dir).map_err(io(&self.dir))?;
        if let Some(parent) = self.dir.parent() {
            let _ = std::fs::remove_dir(parent); // fails while other studies' checkpoints remain
        }
        Ok(())
    }
}

/// The key of a study: what its results depend on.
pub fn key<T: Serialize>(parts: &T) -> String {
    serde_json::to_string(parts).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stores_loads_and_refuses_a_different_key() {
        let out = std::env::temp_dir().join(format!("spurgear-ck-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let ck = Checkpoint::open(&out, "s", "k1", false).unwrap();
        // awkward floats survive exactly
        let v = vec![0.1 + 0.2, 1.0 / 3.0, 2.0f64.sqrt() * 1e-300, -7.123456789012345e18];
        ck.store("u", &v).unwrap();
        assert_eq!(ck.load::<Vec<f64>>("u").unwrap(), v);
        assert!(ck.load::<Vec<f64>>("missing").is_none());
        std::fs::write(out.join(".checkpoint/s/bad.json"), "[1.0, 2").unwrap();
        assert!(ck.load::<Vec<f64>>("bad").is_none(), "a truncated unit is absent");
        assert_eq!(ck.loaded(), 1);
        let again = Checkpoint::open(&out, "s", "k1", true).unwrap();
        assert_eq!(again.load::<Vec<f64>>("u").unwrap(), v);
        assert!(matches!(Checkpoint::open(&out, "s", "k2", true), Err(CheckpointError::Mismatch { .. })));
        let fresh = Checkpoint::open(&out, "s", "k2", false).unwrap();
        assert!(fresh.load::<Vec<f64>>("u").is_none(), "without --resume the old units are gone");
        fresh.remove().unwrap();
        assert!(!out.join(".checkpoint").exists());
        let _ = std::fs::remove_dir_all(&out);
    }
}
