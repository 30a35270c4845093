//! Interrupted runs: `spurgear run` killed in the middle of a map, of a
//! sweep and of a frequency-response continuation (of the spur pair, and of
//! a multi-DOF model after its first branch), then `--resume`d, ends with the
//! same data files as an uninterrupted run; a checkpoint of another config is
//! refused.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_spurgear"));
    // one thread, so the run is slow enough to be caught in the middle
    c.env("RAYON_NUM_THREADS", "1");
    c
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spurgear-resume-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const MODEL: &str = "[model]\neps = 0.05\nmu = 0.2\nf0 = 0.9\nste = [0.05, 0.02, 0.01]\nbacklash = 1.0\n";

const MAP: &str = "[[study]]\nkind = \"map\"\nname = \"m\"\nparameter = \"mu\"\nfrom = 0.05\nto = 0.6\nrows = 48\nomega_from = 0.6\nomega_to = 1.2\ncolumns = 61\n";

/// A frequency-response curve at large N, slow enough to be killed inside the continuation.
const FRC: &str =
    "[solver]\nharmonics = 192\n[[study]]\nkind = \"frc\"\nname = \"c\"\nfrom = 0.6\nto = 1.2\nsweep_points = 0\n";

const SWEEP: &str = "[[study]]\nkind = \"sweep\"\nname = \"s\"\nfrom = 0.7\nto = 1.1\npoints = 40\n";

/// Data files of a finished run (everything but the timing-bearing report.md).
fn data_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .filter(|(n, _)| n != "report.md")
        .collect();
    v.sort();
    v
}

fn units(dir: &Path, study: &str) -> usize {
    std::fs::read_dir(dir.join(".checkpoint").join(study))
        .map(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".json") && !n.starts_with('.') && n != "key.json")
                .count()
        })
        .unwrap_or(0)
}

/// Start a run, kill it once `study` has stored at least `min_units` checkpoint units.
fn run_and_kill(cfg: &Path, out: &Path, study: &str, min_units: usize) {
    let mut child = bin()
        .args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while units(out, study) < min_units {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be interrupted");
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint appeared");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.join("report.md").exists(), "killed before the end");
    // what was written before the kill is complete: every visible file is a finished output
    for (name, _) in data_files(out) {
        assert!(!name.starts_with('.'), "partial file {name} left visible");
    }
}

fn resume_case(tag: &str, text: &str, study: &str, min_units: usize) {
    resume_case_against(tag, text, ("mu = 0.2", "mu = 0.25"), study, min_units);
}

/// [`resume_case`], the refused config made from `text` by the replacement `other`.
fn resume_case_against(tag: &str, text: &str, other: (&str, &str), study: &str, min_units: usize) {
    let dir = tmpdir(tag);
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, text).unwrap();
    let (whole, cut) = (dir.join("whole"), dir.join("cut"));
    let st = bin().args(["run", cfg.to_str().unwrap(), "--out", whole.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    assert!(!whole.join(".checkpoint").exists(), "a finished run leaves no checkpoint");

    run_and_kill(&cfg, &cut, study, min_units);
    let stored = units(&cut, study);
    assert!(stored >= min_units);

    // a checkpoint of another config is refused, naming the checkpoint, and left intact
    let other_cfg = dir.join("other.toml");
    assert!(text.contains(other.0));
    std::fs::write(&other_cfg, text.replace(other.0, other.1)).unwrap();
    let st = bin()
        .args(["run", other_cfg.to_str().unwrap(), "--out", cut.to_str().unwrap(), "--quiet", "--resume"])
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2), "{}", String::from_utf8_lossy(&st.stderr));
    assert!(String::from_utf8_lossy(&st.stderr).contains("checkpoint"));
    assert!(units(&cut, study) >= stored);

    let st = bin()
        .args(["run", cfg.to_str().unwrap(), "--out", cut.to_str().unwrap(), "--quiet", "--resume"])
        .output()
        .unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    assert!(!cut.join(".checkpoint").exists(), "the resumed run removes its checkpoint");
    let report = std::fs::read_to_string(cut.join("report.md")).unwrap();
    assert!(report.contains("loaded from the checkpoint"), "the resumed run must reuse the finished parts");
    let (a, b) = (data_files(&whole), data_files(&cut));
    assert_eq!(a.iter().map(|f| &f.0).collect::<Vec<_>>(), b.iter().map(|f| &f.0).collect::<Vec<_>>());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs between the uninterrupted and the resumed run");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn killed_map_resumes_to_identical_files() {
    resume_case("map", &format!("{MODEL}{MAP}"), "m", 3);
}

#[test]
fn killed_sweep_resumes_to_identical_files() {
    // the sweep stores its progress after every frequency: kill once one direction has started
    resume_case("sweep", &format!("{MODEL}{SWEEP}"), "s", 1);
}

#[test]
fn killed_continuation_resumes_to_identical_files() {
    // the continuation stores its progress every 20 points: kill after the first
    resume_case("frc", &format!("{MODEL}{FRC}"), "c", 1);
}

/// The shipped idler config (two meshes): its frequency study stores each
/// traced branch, the period-2 branches and each RK45 sweep direction as
/// finished parts; killed after the first branch.
#[test]
fn killed_multi_dof_frequency_study_resumes_to_identical_files() {
    let text = include_str!("../../../configs/idler.toml");
    resume_case_against("generic", text, ("input_torque = 30.0", "input_torque = 31.0"), "idler_frc", 1);
}
