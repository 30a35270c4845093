//! The beyond-periodic side through the program: `spurgear basins` and its
//! JSON contract, the study kinds `bifurcation`, `lyapunov`, `basins` and
//! `poincare` on the spur pair and on a two-coordinate general model, and
//! their bad inputs (exit 2, field named).

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spurgear"))
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spurgear-beyond-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const CHAOS: &str = "[model]\neps = 0.05\nmu = 0.5\nf0 = 0.1\nste = [0.2]\nbacklash = 1.0\n";

const TWO_DOF: &str = r#"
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

[[model.general.element]]
name = "support"
direction = [0.0, 1.0]
stiffness = 1.0
gap = 0.0
"#;

/// Baseline at `Omega = 0.8` on a 12 x 10 grid: every attractor is one of the
/// stable IHBM orbits (the curve has five there, three stable), the shares sum
/// to one with the unsettled share, and the cells have the grid's shape.
#[test]
fn basins_command_matches_attractors_to_the_ihbm_orbits() {
    let out =
        bin().args(["basins", "--omega", "0.8", "--x=-4,6", "--v=-6,6", "--grid", "12,10", "--json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let orbits = v["ihbm_orbits"].as_array().unwrap();
    assert_eq!(orbits.len(), 5, "{orbits:?}");
    assert_eq!(orbits.iter().filter(|o| o["stable"] == true).count(), 3);
    let attractors = v["attractors"].as_array().unwrap();
    assert!(attractors.len() >= 2, "{attractors:?}");
    for a in attractors {
        let m = a["ihbm_match"].as_u64().expect("every attractor at the baseline 0.8 is an IHBM orbit") as usize;
        assert_eq!(orbits[m]["stable"], true);
        assert!((a["x_max"].as_f64().unwrap() - orbits[m]["x_max"].as_f64().unwrap()).abs() < 1e-3);
        assert_eq!(a["period_multiple"], 1);
    }
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 10);
    assert!(cells.iter().all(|r| r.as_array().unwrap().len() == 12));
    let fractions: Vec<f64> = v["fractions"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(fractions.len(), attractors.len());
    let total: f64 = fractions.iter().sum::<f64>() + v["not_settled_fraction"].as_f64().unwrap();
    assert!((total - 1.0).abs() < 1e-12);
    for (i, f) in fractions.iter().enumerate() {
        let count = cells.iter().flat_map(|r| r.as_array().unwrap()).filter(|c| c.as_i64() == Some(i as i64)).count();
        assert!((f - count as f64 / 120.0).abs() < 1e-15);
    }
}

#[test]
fn basins_command_rejects_bad_ranges_and_grids() {
    for (args, flag) in [
        (&["--x=6,-4", "--v=-6,6", "--grid", "4,4"][..], "--x"),
        (&["--x=-4,6", "--v=-6", "--grid", "4,4"], "--v"),
        (&["--x=-4,6", "--v=-6,6", "--grid", "1,4"], "--grid"),
        (&["--x=-4,6", "--v=-6,6", "--grid", "4,4", "--coordinate", "1"], "--coordinate"),
    ] {
        let out = bin().args(["basins", "--omega", "0.8"]).args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag), "{args:?}: {err}");
    }
}

fn run(config: &str, tag: &str) -> (PathBuf, String) {
    let dir = tmpdir(tag);
    let path = dir.join("c.toml");
    std::fs::write(&path, config).unwrap();
    let out = bin().arg("run").arg(&path).arg("--out").arg(dir.join("out")).arg("--quiet").output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let report = std::fs::read_to_string(dir.join("out/report.md")).unwrap();
    (dir.join("out"), report)
}

/// The four kinds on the chaos set: the files, and report lines computed from the data.
#[test]
fn beyond_study_kinds_on_the_spur_pair() {
    let studies = r#"
[[study]]
kind = "bifurcation"
name = "bif"
from = 0.70
to = 0.875
points = 3
samples = 32
transient = 400

[[study]]
kind = "lyapunov"
name = "lyap"
omegas = [0.5, 1.1]
periods = 300

[[study]]
kind = "basins"
name = "bas"
omega = 0.7
x = [-3.0, 3.0]
v = [-3.0, 3.0]
grid = [5, 4]

[[study]]
kind = "poincare"
name = "sec"
omega = 1.1
periods = 200
transient = 100
"#;
    let (out, report) = run(&format!("{CHAOS}{studies}"), "spur");
    for f in ["bif.csv", "bif.json", "bif.svg", "lyap.csv", "lyap.json", "bas.json", "bas_cells.csv", "bas.svg"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    for f in ["sec_section.csv", "sec_spectrum.csv", "sec_section.svg", "sec_phase.svg", "sec_spectrum.svg"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(report.contains("- sweep up: period 1 at 0.7000; period 2 at 0.7875; chaotic at 0.8750"), "{report}");
    assert!(
        report.contains("| 1.1 |")
            && report.contains("Chaotic (largest exponent above three error bars and above 1e-3) at: 1.1.")
    );
    assert!(report.contains("no repetition of period <= 64 (to 1e-6 relative)"), "{report}");
    let cells = std::fs::read_to_string(out.join("bas_cells.csv")).unwrap();
    assert_eq!(cells.lines().count(), 1 + 20);
    let b: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("bas.json")).unwrap()).unwrap();
    assert!(b["attractors"].as_array().unwrap().iter().any(|a| a["ihbm_match"].is_u64()), "{b}");
}

/// A two-coordinate general model: the diagram over the second coordinate's
/// basin and the exponents, all `2n = 4` of them summing to `-trace(M^-1 C_total)`.
#[test]
fn beyond_study_kinds_on_a_general_model() {
    let studies = r#"
[[study]]
kind = "bifurcation"
name = "bif"
from = 0.5
to = 0.7
points = 2
samples = 16
transient = 300

[[study]]
kind = "lyapunov"
name = "lyap"
omegas = [0.6]
periods = 200

[[study]]
kind = "basins"
name = "bas"
omega = 0.6
x = [-1.0, 3.0]
v = [-1.0, 1.0]
grid = [3, 3]
coordinate = 1
"#;
    let (out, report) = run(&format!("{TWO_DOF}{studies}"), "general");
    let l: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("lyap.json")).unwrap()).unwrap();
    let spectrum = l[0]["spectrum"].as_array().unwrap();
    assert_eq!(spectrum.len(), 4);
    let (sum, want) = (l[0]["spectrum_sum"].as_f64().unwrap(), l[0]["expected_sum"].as_f64().unwrap());
    assert!((sum - want).abs() < 1e-6, "{sum} vs {want}");
    assert!(report.contains("## bas: basins of attraction at Omega = 0.6 (3 x 3 initial states)"), "{report}");
    let b: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("bas.json")).unwrap()).unwrap();
    assert_eq!(b["coordinate"], 1);
}

#[test]
fn beyond_study_kinds_reject_bad_fields() {
    let cases = [
        ("kind = \"basins\"\nname = \"b\"\nomega = 0.8\nx = [-1.0, 1.0]\nv = [-1.0, 1.0]\ngrid = [4, 4]\ncoordinate = 1", "study[0].coordinate"),
        ("kind = \"basins\"\nname = \"b\"\nomega = 0.8\nx = [1.0, -1.0]\nv = [-1.0, 1.0]\ngrid = [4, 4]", "study[0].x"),
        ("kind = \"basins\"\nname = \"b\"\nomega = 0.8\nx = [-1.0, 1.0]\nv = [-1.0, 1.0]\ngrid = [1, 4]", "study[0].grid"),
        ("kind = \"lyapunov\"\nname = \"l\"\nomegas = [0.8]\nperiods = 5", "study[0].periods"),
        ("kind = \"lyapunov\"\nname = \"l\"\nomegas = []", "study[0].omegas"),
        ("kind = \"bifurcation\"\nname = \"d\"\nfrom = 0.5\nto = 0.9\npoints = 1", "study[0].points"),
        ("kind = \"bifurcation\"\nname = \"d\"\nfrom = 0.5\nto = 0.9\npoints = 4\nsamples = 1", "study[0].samples"),
        ("kind = \"poincare\"\nname = \"p\"\nomega = 0.0", "study[0].omega"),
        ("kind = \"poincare\"\nname = \"p\"\nomega = 1.0\nperiods = 3", "study[0].periods"),
    ];
    let dir = tmpdir("bad");
    for (i, (study, field)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad{i}.toml"));
        std::fs::write(&path, format!("{CHAOS}\n[[study]]\n{study}\n")).unwrap();
        let out = bin().arg("run").arg(&path).arg("--out").arg(dir.join("out")).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{study}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(field), "{study}: {err}");
    }
}

/// `start = "worst_stable"` on the generic path: the baseline pair as a
/// generic model at `Omega = 0.8` starts its `mu` curve on the double-sided
/// orbit (the stable one of largest x_max, 5.0721), as the spur path does.
#[test]
fn generic_param_study_starts_on_the_worst_stable_orbit() {
    let text = "[model]\nmu = 0.2\n\n[[study]]\nkind = \"param\"\nname = \"p\"\nparameter = \"mu\"\nomega = 0.8\nfrom = 0.2\nto = 0.21\nstart = \"worst_stable\"\n";
    let mut v = validate::config::Config::parse(text, "t.toml").unwrap();
    let spur = validate::studies::run_study(&v, &v.config.studies[0]).unwrap();
    let model = v.params.to_model();
    v.generic = Some(validate::config::GenericModel { kind: "general", model, mapping: vec![] });
    let g = validate::studies::run_study(&v, &v.config.studies[0]).unwrap();
    assert!(g.markdown.contains("Started on the stable orbit of largest mesh u_max = 5.07"), "{}", g.markdown);
    let first_x_max = |csv: &[u8]| -> f64 {
        let text = String::from_utf8_lossy(csv).to_string();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = header.iter().position(|h| *h == "x_max" || *h == "mesh_u_max").unwrap();
        lines.next().unwrap().split(',').nth(col).unwrap().parse().unwrap()
    };
    let file = |out: &validate::studies::StudyOutput, suffix: &str| {
        out.files.iter().find(|(n, _)| n.ends_with(suffix)).map(|(_, b)| b.clone()).unwrap()
    };
    let (a, b) = (first_x_max(&file(&spur, "_points.csv")), first_x_max(&file(&g, "p.csv")));
    assert!((a - 5.0721).abs() < 1e-3 && (a - b).abs() < 1e-8, "spur {a} generic {b}");
}

/// Generic point and map studies draw what issue 14 asks for: every
/// coordinate's time history and phase portrait (IHBM against RK45 from the
/// IHBM state, their largest difference stated), and a map panel per element
/// plus the worst over the elements.
#[test]
fn generic_point_and_map_studies_plot_every_coordinate_and_element() {
    let studies = r#"
[solver]
harmonics = 32

[[study]]
kind = "point"
name = "pts"
omegas = [0.6]

[[study]]
kind = "map"
name = "m"
parameter = "load[1]"
from = 0.6
to = 0.9
rows = 2
omega_from = 0.4
omega_to = 1.2
columns = 5
"#;
    let (out, report) = run(&format!("{TWO_DOF}{studies}"), "plots");
    let svg = std::fs::read_to_string(out.join("pts_point0.svg")).unwrap();
    // plotters writes a text element's content on a line of its own
    let texts: Vec<&str> = svg.lines().map(str::trim).collect();
    for label in ["q0", "q1", "q0&apos;", "q1&apos;"] {
        assert!(texts.contains(&label), "{label} missing from the orbit plot");
    }
    let line = report.lines().find(|l| l.starts_with("- Omega = 0.6: largest |q_IHBM - q_RK45|")).expect(&report);
    let dev: f64 = line.rsplit(": ").next().unwrap().parse().unwrap();
    assert!(dev < 1e-5, "{line}");
    let map = std::fs::read_to_string(out.join("m.svg")).unwrap();
    for panel in ["element mesh", "element support", "worst over the elements"] {
        assert!(map.contains(panel), "{panel} missing from the map plot");
    }
}
