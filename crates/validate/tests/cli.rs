//! The spurgear binary: good configs, bad configs, JSON output.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spurgear"))
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spurgear-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const GOOD: &str = r#"
[model]
eps = 0.05
mu = 0.2
f0 = 0.9
ste = [0.05, 0.02, 0.01]
backlash = 1.0

[[study]]
kind = "validate"
name = "v"
omegas = [0.5]
rel_error = 1e-6

[[study]]
kind = "frc"
name = "curve"
from = 0.8
to = 1.2
"#;

#[test]
fn good_config_runs_and_writes_complete_outputs() {
    let d = tmpdir("good");
    let cfg = write(&d, "good.toml", GOOD);
    let out = d.join("out");
    let st = bin().args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).status().unwrap();
    assert_eq!(st.code(), Some(0));
    for f in ["report.md", "v.csv", "curve_points.csv", "curve_events.csv", "curve.json", "curve.svg"] {
        let p = out.join(f);
        assert!(p.exists(), "{f} missing");
        assert!(std::fs::metadata(&p).unwrap().len() > 0);
    }
    // no temporary files left behind
    assert!(std::fs::read_dir(&out).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().contains(".tmp")));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("All validation bounds hold"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("curve.json")).unwrap()).unwrap();
    assert!(json["points"].as_array().unwrap().len() > 10);
}

#[test]
fn failed_bound_exits_one() {
    let d = tmpdir("fail");
    // an absurdly tight bound at a contact-loss point with N = 3 must fail
    let cfg = write(&d, "f.toml", "[model]\n[solver]\nharmonics = 3\n[[study]]\nkind = \"validate\"\nname = \"v\"\nomegas = [1.0]\nrel_error = 1e-12\n");
    let out = d.join("out");
    let st = bin().args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).status().unwrap();
    assert_eq!(st.code(), Some(1));
    assert!(std::fs::read_to_string(out.join("report.md")).unwrap().contains("**NO**"));
}

/// Each bad config: exit code 2, and the message names the field or the place.
#[test]
fn bad_configs_exit_two_naming_the_field() {
    let d = tmpdir("bad");
    let study = "[[study]]\nkind = \"point\"\nname = \"p\"\nomegas = [0.5]\n";
    let cases: Vec<(&str, String, &str)> = vec![
        ("unknown key", format!("[model]\nmuu = 0.2\n{study}"), "muu"),
        ("wrong type", format!("[model]\nmu = \"high\"\n{study}"), "mu"),
        ("negative damping", format!("[model]\nmu = -0.1\n{study}"), "model.mu"),
        ("nan", format!("[model]\nf0 = nan\n{study}"), "model.f0"),
        ("inf ste", format!("[model]\nste = [0.1, inf]\n{study}"), "model.ste[1]"),
        ("zero backlash", format!("[model]\nbacklash = 0.0\n{study}"), "model.backlash"),
        ("N = 0", format!("[model]\n[solver]\nharmonics = 0\n{study}"), "solver.harmonics"),
        ("N huge", format!("[model]\n[solver]\nharmonics = 100000\n{study}"), "solver.harmonics"),
        ("nu = 0", format!("[model]\n[solver]\nnu = 0\n{study}"), "solver.nu"),
        ("empty range", "[model]\n[[study]]\nkind = \"frc\"\nname = \"c\"\nfrom = 1.0\nto = 1.0\n".into(), "from/to"),
        ("negative omega", "[model]\n[[study]]\nkind = \"point\"\nname = \"p\"\nomegas = [-0.5]\n".into(), "omegas"),
        ("no studies", "[model]\n".into(), "study"),
        ("not toml", "this is = = not toml".into(), "bad.toml"),
        ("unknown study", "[model]\n[[study]]\nkind = \"magic\"\nname = \"x\"\n".into(), "magic"),
        ("zero inertia", format!("[model.physical]\ninertia_a = 0.0\ninertia_b = 1.0\nradius_a = 0.05\nradius_b = 0.08\nmesh_stiffness = 1e8\nstiffness_variation = 1e7\ndamping = 100.0\ntorque_a = 100.0\nbacklash = 1e-5\n{study}"), "inertia_a"),
        ("bad parameter", "[model]\n[[study]]\nkind = \"param\"\nname = \"q\"\nparameter = \"color\"\nomega = 1.0\nfrom = 0.1\nto = 1.0\n".into(), "parameter"),
        ("negative backlash", format!("[model]\nbacklash = -1.0\n{study}"), "model.backlash"),
        ("ste too long", format!("[model]\nste = [{}]\n{study}", vec!["0.001"; 65].join(", ")), "model.ste"),
        ("inf tolerance", format!("[model]\n[solver]\nresidual_tol = inf\n{study}"), "solver.residual_tol"),
        ("monitor threads", format!("[model]\n[solver]\nmonitor_threads = 17\n{study}"), "solver.monitor_threads"),
        ("zero max step", format!("[model]\n[solver]\nmax_step = 0.0\n{study}"), "solver.max_step"),
        ("nan physical", format!("[model.physical]\ninertia_a = 1.0\ninertia_b = 1.0\nradius_a = 0.05\nradius_b = 0.08\nmesh_stiffness = 1e8\nstiffness_variation = 1e7\ndamping = nan\ntorque_a = 100.0\nbacklash = 1e-5\n{study}"), "damping"),
        ("frequency far too large", "[model]\n[[study]]\nkind = \"frc\"\nname = \"c\"\nfrom = 0.5\nto = 1e308\n".into(), "study[0].to"),
        ("reversed map range", "[model]\n[[study]]\nkind = \"map\"\nname = \"m\"\nparameter = \"mu\"\nfrom = 0.1\nto = 0.5\nrows = 3\nomega_from = 1.2\nomega_to = 0.6\ncolumns = 5\n".into(), "omega_from/omega_to"),
        ("map without rows", "[model]\n[[study]]\nkind = \"map\"\nname = \"m\"\nparameter = \"mu\"\nfrom = 0.1\nto = 0.5\nrows = 0\nomega_from = 0.6\nomega_to = 1.2\ncolumns = 5\n".into(), "study[0].rows"),
        ("duplicate study names", format!("[model]\n{study}{study}"), "study[1].name"),
        ("too many period-2 branches", "[model]\n[[study]]\nkind = \"frc\"\nname = \"c\"\nfrom = 0.5\nto = 1.0\nperiod2_branches = 51\n".into(), "study[0].period2_branches"),
    ];
    assert_eq!(cases.len(), 27, "the catalogue in the closing note counts these");
    for (what, text, needle) in &cases {
        let cfg = write(&d, "bad.toml", text);
        let out = bin()
            .args(["run", cfg.to_str().unwrap(), "--out", d.join("o").to_str().unwrap(), "--quiet"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{what}: {}", String::from_utf8_lossy(&out.stderr));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{what}: message {err:?} does not name {needle:?}");
        assert!(!err.contains("panicked"), "{what}");
    }
    // missing file
    let out = bin().args(["run", "/nonexistent/x.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/x.toml"));
}

#[test]
fn solve_json_matches_the_library() {
    let out = bin().args(["solve", "--omega", "1.0", "--json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let lib = ihbm::solve_point(&ihbm::GearParams::baseline(), 1.0, &ihbm::SolveOptions::default()).unwrap();
    assert_eq!(v["harmonics"], 11);
    assert_eq!(v["nu"], 1);
    assert_eq!(v["a"].as_array().unwrap().len(), 11);
    assert_eq!(v["b"].as_array().unwrap().len(), 11);
    assert!((v["x_max"].as_f64().unwrap() - lib.solution.x_max()).abs() < 1e-14);
    assert!((v["x_min"].as_f64().unwrap() - lib.solution.x_min()).abs() < 1e-14);
    assert!((v["a0"].as_f64().unwrap() - lib.solution.coeffs[0]).abs() < 1e-14);
    assert_eq!(v["regime"], "single_sided");
    assert_eq!(v["stable"], lib.floquet.stable);
    assert_eq!(v["floquet_multipliers"].as_array().unwrap().len(), 2);
    assert!(v["residual"].as_f64().unwrap() < 1e-10);
    // bad CLI input: exit 2, no panic
    for args in [
        vec!["solve", "--omega", "-1"],
        vec!["solve", "--omega", "1", "--mu", "-0.2"],
        vec!["solve", "--omega", "1", "--harmonics", "0"],
        vec!["frc", "--from", "1", "--to", "1"],
        vec!["solve"],
        // found by the argv fuzz: an unbounded continuation range
        vec!["frc", "--from", "1e-300", "--to", "1e308"],
        vec!["simulate", "--omega", "1", "--periods", "0"],
        vec!["frc", "--from", "0.8", "--to", "1.2", "--max-step", "0"],
        vec!["frc", "--from", "0.8", "--to", "1.2", "--max-step", "NaN"],
        vec!["frc", "--from", "0.8", "--to", "1.2", "--max-step", "2"],
    ] {
        let o = bin().args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    }
}

/// `--max-step` halved: more points, the same events (kind and Omega to 1e-9).
#[test]
fn a_shorter_max_step_keeps_the_events_of_the_curve() {
    let curve = |extra: &[&str]| {
        let out = bin().args(["frc", "--from", "0.85", "--to", "1.1", "--json"]).args(extra).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let (default, short) = (curve(&[]), curve(&["--max-step", "0.05"]));
    let points = |v: &serde_json::Value| v["points"].as_array().unwrap().len();
    assert!(points(&short) > points(&default) + 10, "{} against {} points", points(&short), points(&default));
    let events = |v: &serde_json::Value| -> Vec<(String, f64)> {
        let list = v["events"].as_array().unwrap();
        list.iter().map(|e| (e["kind"].as_str().unwrap().to_string(), e["omega"].as_f64().unwrap())).collect()
    };
    let (a, b) = (events(&default), events(&short));
    assert!(!a.is_empty());
    assert_eq!(a.len(), b.len(), "{a:?} against {b:?}");
    for ((ka, wa), (kb, wb)) in a.iter().zip(&b) {
        assert!(ka == kb && (wa - wb).abs() < 1e-9, "{a:?} against {b:?}");
    }
    let out = bin().args(["frc", "--from", "0.8", "--to", "1.2", "--max-step", "0"]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("--max-step"));
    // `[solver] max_step` of a config: its `frc` study, and `spurgear frc --config` (the flag overrides it)
    let d = tmpdir("max-step");
    let text = "[model]\n[solver]\nmax_step = 0.05\n[[study]]\nkind = \"frc\"\nname = \"c\"\nfrom = 0.85\nto = 1.1\n";
    let cfg = write(&d, "m.toml", text);
    let st = bin().args(["run", cfg.to_str().unwrap(), "--out", d.join("o").to_str().unwrap(), "--quiet"]).status();
    assert_eq!(st.unwrap().code(), Some(0));
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o").join("c.json")).unwrap()).unwrap();
    assert_eq!(points(&study), points(&short));
    let cfg = cfg.to_str().unwrap();
    assert_eq!(points(&curve(&["--config", cfg])), points(&short));
    assert_eq!(points(&curve(&["--config", cfg, "--max-step", "0.1"])), points(&default));
}

#[test]
fn frc_json_has_points_and_events() {
    let out = bin().args(["frc", "--from", "0.85", "--to", "1.1", "--json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let pts = v["points"].as_array().unwrap();
    assert!(pts.iter().all(|p| p["omega"].is_f64() && p["x_max"].is_f64() && p["stable"].is_boolean()));
    let ev = v["events"].as_array().unwrap();
    assert!(ev.iter().any(|e| e["kind"] == "fold"));
    assert!(ev.iter().any(|e| e["kind"] == "grazing"));
}

#[test]
fn sharded_run_and_merge_match_the_unsharded_run() {
    let d = tmpdir("merge");
    let cfg = write(
        &d,
        "m.toml",
        "[model]\nmu = 0.2\n[[study]]\nkind = \"map\"\nname = \"m\"\nparameter = \"mu\"\nfrom = 0.1\nto = 0.45\nrows = 4\nomega_from = 0.7\nomega_to = 1.1\ncolumns = 11\n",
    );
    let (whole, parts) = (d.join("whole"), d.join("parts"));
    let run = |out: &std::path::Path, extra: &[&str]| {
        let st = bin()
            .args(["run", cfg.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap();
        assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    };
    run(&whole, &[]);
    for k in ["1/2", "2/2"] {
        run(&parts, &["--shard", k]);
    }
    // merging before every shard is there names the missing file
    std::fs::rename(parts.join("m_cells.shard2of2.csv"), d.join("aside.csv")).unwrap();
    let st = bin()
        .args(["merge", cfg.to_str().unwrap(), "--out", parts.to_str().unwrap(), "--shards", "2"])
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("m_cells.shard2of2.csv"));
    std::fs::rename(d.join("aside.csv"), parts.join("m_cells.shard2of2.csv")).unwrap();
    let st = bin()
        .args(["merge", cfg.to_str().unwrap(), "--out", parts.to_str().unwrap(), "--shards", "2"])
        .output()
        .unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    for f in ["m_cells.csv", "m_boundary.csv", "m_curves.csv", "m.svg"] {
        assert_eq!(std::fs::read(whole.join(f)).unwrap(), std::fs::read(parts.join(f)).unwrap(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Array tasks (`--shard-from-env`, the Slurm variables set on the child only)
/// sharing one directory merge to the unsharded files; each writes only its
/// own files; missing or inconsistent variables are exit 2; `spurgear slurm`
/// writes the config copy and both batch scripts, and refuses bad flags.
#[test]
fn slurm_array_tasks_and_job_scripts() {
    let d = tmpdir("slurm");
    let cfg = write(
        &d,
        "m.toml",
        "[model]\nmu = 0.2\n[[study]]\nkind = \"map\"\nname = \"m\"\nparameter = \"mu\"\nfrom = 0.1\nto = 0.45\nrows = 4\nomega_from = 0.7\nomega_to = 1.1\ncolumns = 11\n",
    );
    let (whole, parts) = (d.join("whole"), d.join("parts"));
    let st = bin().args(["run", cfg.to_str().unwrap(), "--quiet", "--out", whole.to_str().unwrap()]).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let task = |vars: &[(&str, &str)]| {
        let mut c = bin();
        c.args(["run", cfg.to_str().unwrap(), "--quiet", "--out", parts.to_str().unwrap(), "--shard-from-env"]);
        for k in ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_MAX"] {
            c.env_remove(k);
        }
        c.envs(vars.iter().copied()).env("SLURM_CPUS_PER_TASK", "1").output().unwrap()
    };
    // an array 10-11 (not starting at 0 or 1)
    for id in ["10", "11"] {
        let o = task(&[("SLURM_ARRAY_TASK_ID", id), ("SLURM_ARRAY_TASK_MIN", "10"), ("SLURM_ARRAY_TASK_MAX", "11")]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for f in ["m_cells.shard1of2.csv", "m_cells.shard2of2.csv", "report.shard1of2.md", "report.shard2of2.md"] {
        assert!(parts.join(f).exists(), "{f}");
    }
    assert!(!parts.join("report.md").exists() && !parts.join(".checkpoint").exists());
    let o = task(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("SLURM_ARRAY_TASK_ID"));
    let o = task(&[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_MAX", "2")]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let st = bin()
        .args(["merge", cfg.to_str().unwrap(), "--out", parts.to_str().unwrap(), "--shards", "2"])
        .output()
        .unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    for f in ["m_cells.csv", "m_boundary.csv", "m_curves.csv", "m.svg"] {
        assert_eq!(std::fs::read(whole.join(f)).unwrap(), std::fs::read(parts.join(f)).unwrap(), "{f}");
    }
    // merge with a shard missing lists it and writes nothing
    let st = bin()
        .args(["merge", cfg.to_str().unwrap(), "--out", parts.to_str().unwrap(), "--shards", "3"])
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(err.contains("shard 1, 2, 3") && err.contains("nothing was written"), "{err}");
    // the job scripts
    let jobs = d.join("jobs");
    let o = bin()
        .args(["slurm", cfg.to_str().unwrap(), "--shards", "3", "--out", jobs.to_str().unwrap()])
        .args(["--partition", "debug", "--time", "00:10:00", "--cpus-per-task", "2", "--mem", "1G"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let jobs = std::fs::canonicalize(&jobs).unwrap();
    assert_eq!(std::fs::read(jobs.join("m.toml")).unwrap(), std::fs::read(&cfg).unwrap());
    let array = std::fs::read_to_string(jobs.join("map_array.sbatch")).unwrap();
    let exe = std::fs::canonicalize(env!("CARGO_BIN_EXE_spurgear")).unwrap();
    for line in ["#SBATCH --array=1-3", "#SBATCH --partition=debug", "#SBATCH --cpus-per-task=2", "#SBATCH --mem=1G"] {
        assert!(array.contains(line), "{line}: {array}");
    }
    let j = jobs.display();
    assert!(array.contains(&format!("'{}' run '{j}/m.toml' --out '{j}' --shard-from-env --quiet", exe.display())));
    let merge = std::fs::read_to_string(jobs.join("merge.sbatch")).unwrap();
    assert!(merge.contains(&format!("merge '{j}/m.toml' --shards 3 --out '{j}'")), "{merge}");
    for bad in [
        vec!["--shards", "0"],
        vec!["--shards", "2", "--time", "10:61"],
        vec!["--shards", "2", "--mem", "lots"],
        vec!["--shards", "2", "--partition", "a b"],
        vec!["--shards", "2", "--cpus-per-task", "0"],
    ] {
        let o = bin()
            .args(["slurm", cfg.to_str().unwrap(), "--out", d.join("bad").to_str().unwrap()])
            .args(&bad)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Printing into a pipe whose reader has gone (`spurgear ... | head -c 10`)
/// ends quietly for every subcommand that writes to stdout: killed by SIGPIPE
/// (the conventional exit of a filter) or exit 0, never a panic.
#[cfg(unix)]
#[test]
fn closed_stdout_pipe_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let d = tmpdir("pipe");
    let cfg = write(&d, "p.toml", "[model]\n[[study]]\nkind = \"point\"\nname = \"p\"\nomegas = [0.5]\n");
    let out = d.join("out");
    let (cfg, out) = (cfg.to_str().unwrap(), out.to_str().unwrap());
    let cases: Vec<Vec<&str>> = vec![
        vec!["solve", "--omega", "1.0"],
        vec!["solve", "--omega", "1.0", "--json"],
        vec!["frc", "--from", "0.8", "--to", "1.2"],
        vec!["frc", "--from", "0.8", "--to", "1.2", "--json"],
        vec!["simulate", "--omega", "0.5"],
        vec!["simulate", "--omega", "0.5", "--json"],
        // `run` prints each study's section to stdout unless --quiet
        vec!["run", cfg, "--out", out],
        vec!["--help"],
        vec!["frc", "--help"],
    ];
    for args in &cases {
        let mut child =
            bin().args(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        drop(child.stdout.take()); // the reader goes away before the first write
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{args:?}: {err}");
        assert!(
            o.status.success() || o.status.signal() == Some(libc::SIGPIPE),
            "{args:?}: {:?}, stderr {err}",
            o.status
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// An unusable output location is bad input, found before any study runs:
/// exit 2, the message names the path and the reason, nothing was computed.
#[test]
fn unusable_output_location_exits_two_before_computing() {
    let d = tmpdir("outfile");
    let cfg = write(&d, "good.toml", GOOD);
    let file = write(&d, "taken", "a regular file\n");
    let below_file = file.join("sub");
    let cases = [
        (vec!["run", cfg.to_str().unwrap(), "--out", file.to_str().unwrap()], &file, "not a directory"),
        (vec!["run", cfg.to_str().unwrap(), "--out", below_file.to_str().unwrap()], &below_file, "cannot be created"),
        (
            vec!["merge", cfg.to_str().unwrap(), "--out", file.to_str().unwrap(), "--shards", "2"],
            &file,
            "not a directory",
        ),
        (vec!["frc", "--from", "0.8", "--to", "1.2", "--csv", d.to_str().unwrap()], &d, "is a directory"),
        (vec!["simulate", "--omega", "0.5", "--csv", below_file.to_str().unwrap()], &file, "not a directory"),
    ];
    for (args, path, reason) in &cases {
        let t0 = std::time::Instant::now();
        let o = bin().args(args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&*path.to_string_lossy()) && err.contains(reason), "{args:?}: {err}");
        // no study section printed, no report: the check came first
        assert!(o.stdout.is_empty(), "{args:?} computed: {}", String::from_utf8_lossy(&o.stdout));
        assert!(t0.elapsed() < std::time::Duration::from_secs(5), "{args:?} took {:?}", t0.elapsed());
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "a regular file\n");
    let _ = std::fs::remove_dir_all(&d);
}

/// Every flag and argument of every subcommand has a one-line help that
/// states its default (or that it is required), and `spurgear --help` gives
/// an overview with examples.
#[test]
fn every_flag_has_a_help_line_with_its_default() {
    use clap::CommandFactory;
    let mut root = validate::cli::Cli::command();
    root.build();
    let mut checked = 0;
    for sub in root.get_subcommands() {
        assert!(sub.get_about().is_some(), "{}: no description", sub.get_name());
        for arg in sub.get_arguments().filter(|a| !matches!(a.get_id().as_str(), "help" | "version")) {
            let what = format!("{} {}", sub.get_name(), arg.get_id());
            let help = arg.get_help().map(|h| h.to_string()).unwrap_or_default();
            assert!(!help.trim().is_empty(), "{what}: no help");
            assert!(!help.contains('\n'), "{what}: help is not one line: {help:?}");
            assert!(arg.get_long_help().is_none(), "{what}: a second paragraph hides in --help");
            let stated = help.contains("default") || help.contains("required") || arg.is_positional();
            // clap prints `[default: ..]` for a value flag; a bool flag's implicit `false` is not shown
            let shown = arg.get_action().takes_values()
                && !arg.get_default_values().is_empty()
                && !arg.is_hide_default_value_set();
            assert!(stated || shown, "{what}: help states no default: {help:?}");
            checked += 1;
        }
    }
    assert!(checked >= 35, "only {checked} arguments seen");
    let o = bin().arg("--help").output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0));
    assert!(text.contains("Examples:") && text.contains("spurgear run configs/paper.toml"), "{text}");
    assert!(text.contains("Exit codes"), "{text}");
}

/// `period2_branches` on the spur pair: by default its first period doubling
/// (the baseline over 0.2 .. 3.0 has two, at 1.9538 and 2.0454), with 5 both,
/// the second branch's points in `NAME_nu2_points_2.csv`; with 0 none.
#[test]
fn spur_frc_switches_as_many_period_doublings_as_asked() {
    let d = tmpdir("period2");
    let study =
        |extra: &str| format!("[model]\n[[study]]\nkind = \"frc\"\nname = \"f\"\nfrom = 0.2\nto = 3.0\n{extra}");
    let run = |tag: &str, text: String| {
        let cfg = write(&d, &format!("{tag}.toml"), &text);
        let out_dir = d.join(tag);
        let o =
            bin().args(["run", cfg.to_str().unwrap(), "--out", out_dir.to_str().unwrap(), "--quiet"]).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{tag}: {}", String::from_utf8_lossy(&o.stderr));
        let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
        let headings = report.lines().filter(|l| l.starts_with("### Period-2 branch from the period doubling")).count();
        (out_dir, report, headings)
    };
    let (dir, report, n) = run("default", study(""));
    assert_eq!(n, 1, "{report}");
    assert!(dir.join("f_nu2_points.csv").exists() && !dir.join("f_nu2_points_2.csv").exists());
    assert!(report.contains("Omega = 2.0454056") && report.contains("not switched (at most 1 per study"), "{report}");
    let (dir, report, n) = run("five", study("period2_branches = 5\n"));
    assert_eq!(n, 2, "{report}");
    assert!(report.contains("### Period-2 branch from the period doubling at Omega = 2.0454056"), "{report}");
    let second = std::fs::read_to_string(dir.join("f_nu2_points_2.csv")).unwrap();
    assert!(second.lines().count() > 10, "{second}");
    let (dir, report, n) = run("none", study("period2_branches = 0\n"));
    assert_eq!(n, 0, "{report}");
    assert!(!dir.join("f_nu2_points.csv").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// `spurgear frc --config` traces with the config's solver options as its
/// `frc` studies do: an `[solver] amplitude_limit` cuts the curve where the
/// study's is cut (the spur pair) and cuts the generic model's curve too.
/// (Before, `frc --config` took only N, nu and `max_step` from the config.)
#[test]
fn frc_with_a_config_takes_its_solver_options() {
    let d = tmpdir("frc-solver");
    let text =
        "[model]\n[solver]\namplitude_limit = 2.0\n[[study]]\nkind = \"frc\"\nname = \"c\"\nfrom = 0.2\nto = 2.0\n";
    let cfg = write(&d, "m.toml", text);
    let st = bin().args(["run", cfg.to_str().unwrap(), "--out", d.join("o").to_str().unwrap(), "--quiet"]).status();
    assert_eq!(st.unwrap().code(), Some(0));
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o").join("c.json")).unwrap()).unwrap();
    assert_eq!(study["stop"], "norm_limit");
    let frc = |cfg: &std::path::Path, to: &str| -> serde_json::Value {
        let out =
            bin().args(["frc", "--config", cfg.to_str().unwrap(), "--from", "0.2", "--to", to, "--json"]).output();
        let out = out.unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let cut = frc(&cfg, "2.0");
    assert_eq!(cut["stop"], "NormLimit");
    assert_eq!(cut["points"].as_array().unwrap().len(), study["points"].as_array().unwrap().len());
    // the idler set: the shipped config runs to the range end; with a limit of 2 it is cut
    let idler = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/idler.toml")).unwrap();
    let limited = write(&d, "idler.toml", &idler.replace("[solver]", "[solver]\namplitude_limit = 2.0"));
    assert_eq!(frc(&limited, "2.5")["stop"], "NormLimit");
}
