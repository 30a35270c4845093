//! Every model kind through configs and the command line: bad `[model.general]`,
//! `[model.idler]` and `[model.geared_rotor]` tables name the field (exit 2);
//! the spur pair written as `[model.general]` gives the `[model]` files byte
//! for byte; the JSON contract of `solve` and `frc` for a model with elements;
//! the shipped multi-DOF configs' validation tables hold.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spurgear"))
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spurgear-kinds-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

const GENERAL: &str = r#"
[model.general]
mass = [[2.0, 0.0], [0.0, 1.0]]
damping = [[0.01, 0.0], [0.0, 0.01]]
load = [0.3, 0.9]

[[model.general.forcing]]
harmonic = 1
omega2_cos = [0.0, -0.05]

[[model.general.element]]
name = "mesh"
direction = [1.0, -1.0]
stiffness = 1.0
gap = 1.0
damping = 0.02
stiffness_harmonics = [{ harmonic = 1, eps = 0.05, phase = 0.0 }]
ste = [{ harmonic = 1, cos = 0.05, sin = 0.0 }]

[[model.general.element]]
name = "bearing"
direction = [1.0, 0.0]
stiffness = 0.5
gap = 0.2
"#;

const STUDY: &str = "\n[[study]]\nkind = \"point\"\nname = \"p\"\nomegas = [0.5]\n";

fn general(edit: impl Fn(&str) -> String) -> String {
    format!("{}{STUDY}", edit(GENERAL))
}

const IDLER: &str = r#"
[model.idler]
inertia = [2e-3, 1e-3, 4e-3]
base_radius = [0.04, 0.03, 0.06]
mesh_stiffness = [2e8, 1.5e8]
stiffness_variation = [4e7, 3e7]
mesh_damping = [300.0, 250.0]
input_torque = 30.0
backlash = [2e-5, 2e-5]
"#;

const ROTOR: &str = r#"
[model.geared_rotor]
mass = [1.0, 2.0]
inertia = [2e-3, 2e-2]
base_radius = [0.04, 0.12]
bearing_stiffness = [1.2e8, 1.5e8]
bearing_damping = [600.0, 800.0]
bearing_clearance = [2e-5, 2e-5]
mesh_stiffness = 3e8
stiffness_variation = 6e7
mesh_damping = 600.0
backlash = 5e-5
torque = [60.0, 0.0]
"#;

fn run_exit(d: &Path, text: &str) -> (Option<i32>, String) {
    let cfg = d.join("bad.toml");
    std::fs::write(&cfg, text).unwrap();
    let out =
        bin().args(["run", cfg.to_str().unwrap(), "--out", d.join("o").to_str().unwrap(), "--quiet"]).output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_model_tables_name_the_field_and_exit_2() {
    let d = tmpdir("bad");
    let r = |a: &str, b: &str| general(|g| g.replacen(a, b, 1));
    let cases: Vec<(&str, String, &str)> = vec![
        ("direction too long", r("direction = [1.0, -1.0]", "direction = [1.0, -1.0, 0.5]"), "model.general.element[0].direction"),
        ("negative gap", r("gap = 0.2", "gap = -0.2"), "model.general.element[1].gap"),
        ("duplicate element name", r("name = \"bearing\"", "name = \"mesh\""), "model.general.element[1].name"),
        ("bad element name", r("name = \"bearing\"", "name = \"bear ing\""), "model.general.element[1].name"),
        ("asymmetric mass", r("mass = [[2.0, 0.0], [0.0, 1.0]]", "mass = [[2.0, 0.5], [0.0, 1.0]]"), "model.general.mass[1][0]"),
        ("indefinite mass", r("mass = [[2.0, 0.0], [0.0, 1.0]]", "mass = [[2.0, 0.0], [0.0, -1.0]]"), "model.general.mass"),
        ("load length", r("load = [0.3, 0.9]", "load = [0.3]"), "model.general.load"),
        ("damping rows", r("damping = [[0.01, 0.0], [0.0, 0.01]]", "damping = [[0.01, 0.0]]"), "model.general.damping"),
        ("forcing harmonic 0", r("harmonic = 1\nomega2_cos", "harmonic = 0\nomega2_cos"), "model.general.forcing[0].harmonic"),
        ("forcing length", r("omega2_cos = [0.0, -0.05]", "omega2_cos = [0.0, -0.05, 1.0]"), "model.general.forcing[0].omega2_cos"),
        ("eps too large", r("eps = 0.05", "eps = 0.6"), "model.general.element[0].stiffness_harmonics"),
        ("zero direction", r("direction = [1.0, 0.0]", "direction = [0.0, 0.0]"), "model.general.element[1].direction"),
        ("unknown element key", r("gap = 0.2", "gap = 0.2\nclearance = 1.0"), "clearance"),
        ("no element", format!("[model.general]\nmass = [[1.0]]\nload = [1.0]\n{STUDY}"), "model.general.element"),
        ("idler negative inertia", format!("{}{STUDY}", IDLER.replace("inertia = [2e-3", "inertia = [-2e-3")), "model.idler.inertia[0]"),
        ("idler variation above stiffness", format!("{}{STUDY}", IDLER.replace("[4e7, 3e7]", "[4e7, 3e8]")), "model.idler.stiffness_variation[1]"),
        ("idler zero backlash", format!("{}{STUDY}", IDLER.replace("backlash = [2e-5, 2e-5]", "backlash = [2e-5, 0.0]")), "model.idler.backlash[1]"),
        ("rotor negative clearance", format!("{}{STUDY}", ROTOR.replace("[2e-5, 2e-5]", "[2e-5, -2e-5]")), "model.geared_rotor.bearing_clearance[1]"),
        ("rotor zero mass", format!("{}{STUDY}", ROTOR.replace("mass = [1.0, 2.0]", "mass = [0.0, 2.0]")), "model.geared_rotor.mass[0]"),
        ("two model kinds", format!("{GENERAL}{IDLER}{STUDY}"), "model"),
        ("unknown parameter of a general model", format!("{GENERAL}\n[[study]]\nkind = \"param\"\nname = \"q\"\nparameter = \"nosuch.gap\"\nomega = 0.5\nfrom = 0.1\nto = 0.3\n"), "study[0].parameter"),
        ("invalid parameter end", format!("{GENERAL}\n[[study]]\nkind = \"param\"\nname = \"q\"\nparameter = \"bearing.gap\"\nomega = 0.5\nfrom = 0.1\nto = -0.3\n"), "study[0].to"),
    ];
    assert!(cases.len() >= 12);
    for (what, text, needle) in &cases {
        let (code, err) = run_exit(&d, text);
        assert_eq!(code, Some(2), "{what}: {err}");
        assert!(err.contains(needle), "{what}: {err:?} does not name {needle:?}");
        assert!(!err.contains("panicked"), "{what}");
    }
    // and the good one runs
    let (code, err) = run_exit(&d, &general(|g| g.to_string()));
    assert_eq!(code, Some(0), "{err}");
}

/// The spur pair written out as `[model.general]` (from the library's own
/// instance, so every float is the one `[model]` computes) gives the same data
/// files as `configs/baseline_frc.toml`, byte for byte.
#[test]
fn spur_pair_as_general_model_gives_byte_identical_files() {
    let d = tmpdir("spur");
    let base = std::fs::read_to_string(repo().join("configs/baseline_frc.toml")).unwrap();
    let model = gearmodel::GearParams::baseline().to_model();
    let table = toml::to_string(&model).unwrap();
    let general = table
        .lines()
        .map(|l| {
            if let Some(rest) = l.strip_prefix("[[") {
                format!("[[model.general.{rest}")
            } else if let Some(rest) = l.strip_prefix('[') {
                format!("[model.general.{rest}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let start = base.find("[model]").unwrap();
    let end = base.find("[solver]").unwrap();
    let text = format!("{}[model.general]\n{general}\n\n{}", &base[..start], &base[end..]);
    let (a, b) = (d.join("model"), d.join("general"));
    std::fs::write(d.join("general.toml"), &text).unwrap();
    for (cfg, out) in [(repo().join("configs/baseline_frc.toml"), &a), (d.join("general.toml"), &b)] {
        let o = bin().args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{}: {}", cfg.display(), String::from_utf8_lossy(&o.stderr));
    }
    let mut files: Vec<String> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n != "report.md" && !n.starts_with('.'))
        .collect();
    files.sort();
    assert!(files.len() >= 6, "{files:?}");
    for f in &files {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{f} differs between [model] and [model.general]");
    }
}

#[test]
fn solve_and_frc_json_contract_for_a_model_with_elements() {
    let d = tmpdir("json");
    let cfg = d.join("g.toml");
    std::fs::write(&cfg, general(|g| g.to_string())).unwrap();
    let out = bin().args(["solve", "--config", cfg.to_str().unwrap(), "--omega", "0.5", "--json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in ["omega", "nu", "harmonics", "stable", "iterations", "residual"] {
        assert!(!v[k].is_null(), "solve: {k}");
    }
    let m = v["floquet_multipliers"].as_array().unwrap();
    assert_eq!(m.len(), 4, "all 2n multipliers");
    let modulus = |x: &serde_json::Value| x[0].as_f64().unwrap().hypot(x[1].as_f64().unwrap());
    assert!(m.windows(2).all(|w| modulus(&w[0]) >= modulus(&w[1]) - 1e-15), "largest modulus first");
    let els = v["elements"].as_array().unwrap();
    assert_eq!(els.len(), 2);
    assert_eq!(els[0]["name"], "mesh");
    for e in els {
        assert!(e["u_max"].as_f64().unwrap() >= e["u_min"].as_f64().unwrap());
        assert!(
            ["no_contact_loss", "single_sided", "double_sided", "no_contact"].contains(&e["regime"].as_str().unwrap())
        );
    }
    let coords = v["coordinates"].as_array().unwrap();
    assert_eq!(coords.len(), 2);
    assert_eq!(coords[1]["index"], 1);
    assert_eq!(coords[0]["a"].as_array().unwrap().len(), 11);
    assert_eq!(coords[0]["b"].as_array().unwrap().len(), 11);
    // u_mesh = q0 - q1 - s: its mean from the coordinates' means
    let mean_u = coords[0]["mean"].as_f64().unwrap() - coords[1]["mean"].as_f64().unwrap();
    assert!(els[0]["u_min"].as_f64().unwrap() <= mean_u && mean_u <= els[0]["u_max"].as_f64().unwrap());

    let out = bin()
        .args(["frc", "--config", cfg.to_str().unwrap(), "--from", "0.3", "--to", "1.6", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let pts = v["points"].as_array().unwrap();
    assert!(pts.len() > 20);
    assert_eq!(pts[0]["elements"].as_array().unwrap().len(), 2);
    for e in v["events"].as_array().unwrap() {
        let kind = e["kind"].as_str().unwrap();
        assert!(["fold", "period_doubling", "neimark_sacker", "grazing"].contains(&kind), "{kind}");
        assert_eq!(kind == "grazing", !e["element"].is_null(), "element named for grazing only");
        assert!(e["omega"].as_f64().is_some() && e["detail"].is_string());
    }
    // multiplier-test jumps: a list (often empty), each with its test and Omega
    for j in v["test_jumps"].as_array().expect("test_jumps") {
        assert!(["period_doubling", "neimark_sacker"].contains(&j["test"].as_str().unwrap()), "{j}");
        assert!(j["omega"].as_f64().is_some());
    }
    // spur-pair flags are refused for a general model
    let out =
        bin().args(["solve", "--config", cfg.to_str().unwrap(), "--omega", "0.5", "--mu", "0.1"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// `spurgear solve` on the shipped rotor at Omega 0.9, where Newton fails from
/// the linear guess and the response continued up from 0.225 turns back at a
/// fold near 0.242: the response continued down from 1.8 gives the orbit,
/// its multipliers on refined switching times, the series' beside them.
#[test]
fn solve_finds_the_rotor_orbit_from_above_and_refines_its_multipliers() {
    let cfg = repo().join("configs/geared_rotor.toml");
    let out = bin().args(["solve", "--config", cfg.to_str().unwrap(), "--omega", "0.9", "--json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["multipliers_from"], "refined switching times");
    let r = &v["switching_refinement"];
    assert!(r["max_shift"].as_f64().unwrap() > 0.0 && r["residual"].as_f64().unwrap() < 1e-10, "{r}");
    let (a, b) = (v["floquet_multipliers"].as_array().unwrap(), v["series_floquet_multipliers"].as_array().unwrap());
    assert_eq!((a.len(), b.len()), (6, 6));
    assert!(v["liouville_error"].as_f64().unwrap() < 1e-9);
}

/// The validation tables of the shipped multi-DOF configs: IHBM against RK45 within 1e-6.
#[test]
fn shipped_multi_dof_validation_tables_hold() {
    for cfg in ["configs/idler.toml", "configs/geared_rotor.toml"] {
        let v = validate::config::Config::load(&repo().join(cfg)).unwrap();
        assert!(v.generic.is_some(), "{cfg}");
        let st = v.config.studies.iter().find(|s| matches!(s, validate::config::Study::Validate { .. })).unwrap();
        let out = validate::studies::run_study(&v, st).unwrap();
        assert_eq!(out.passed, Some(true), "{cfg}: {}", out.markdown);
    }
}

/// `spurgear lyapunov`: a periodic orbit of the baseline and a chaotic motion of
/// the chaos parameter set, every spectrum summing to `-trace(M^-1 C_total)`.
#[test]
fn lyapunov_command_classifies_and_its_spectrum_sums_to_the_damping_trace() {
    let run = |args: &[&str]| -> serde_json::Value {
        let out = bin().arg("lyapunov").args(args).args(["--json", "--periods", "400"]).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let p = run(&["--omega", "0.5"]);
    assert_eq!(p["classification"], "periodic");
    assert_eq!(p["period_multiple"], 1);
    assert!(p["lambda_max"].as_f64().unwrap() < 0.0);
    let c = run(&["--omega", "1.1", "--mu", "0.5", "--f0", "0.1", "--ste", "0.2"]);
    assert_eq!(c["classification"], "chaotic");
    assert!(c["period_multiple"].is_null());
    assert!(c["lambda_max"].as_f64().unwrap() > 3.0 * c["lambda_max_error"].as_f64().unwrap());
    for v in [&p, &c] {
        let (sum, want) = (v["spectrum_sum"].as_f64().unwrap(), v["expected_sum"].as_f64().unwrap());
        assert!((sum - want).abs() < 1e-6, "{sum} vs {want}");
        assert_eq!(v["spectrum"].as_array().unwrap().len(), 2);
    }
    let bad = bin().args(["lyapunov", "--omega", "0.5", "--periods", "5"]).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

/// `spurgear bifurcation`: the period-doubling cascade of the chaos parameter
/// set (P1 -> P2 -> chaos) in both directions, with the JSON contract.
#[test]
fn bifurcation_command_shows_the_period_doubling_cascade() {
    let out = bin()
        .args(["bifurcation", "--from", "0.70", "--to", "0.875", "--points", "3", "--samples", "32"])
        .args(["--mu", "0.5", "--f0", "0.1", "--ste", "0.2", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 6, "3 frequencies up and 3 down");
    for p in pts {
        let samples = p["samples"].as_array().unwrap();
        assert_eq!(samples.len(), 32);
        assert_eq!(samples[0].as_array().unwrap().len(), 2, "[x, v]");
        let w = p["omega"].as_f64().unwrap();
        let (class, k) = (p["classification"].as_str().unwrap(), p["period_multiple"].as_u64());
        assert!(["up", "down"].contains(&p["direction"].as_str().unwrap()));
        if (w - 0.70).abs() < 1e-9 {
            assert_eq!((class, k), ("periodic", Some(1)), "Omega {w}");
        } else if (w - 0.7875).abs() < 1e-9 {
            assert_eq!((class, k), ("periodic", Some(2)), "Omega {w}");
        } else {
            assert_eq!(class, "chaotic", "Omega {w}");
            assert!(k.is_none());
        }
    }
}
