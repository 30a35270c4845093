//! The period-2 branch of a multi-DOF model against RK45: the branch switched
//! at a period doubling of a 2-DOF idler-type model (`ihbm::mdof_pd`), one of
//! its orbits refined to many harmonics, against RK45 shooting of the model's
//! ODE over two forcing periods (the independent time-domain code): every
//! element's `u_max` and `u_min` to 1e-6 at N = 128, the multipliers to 1e-4
//! relative, and the orbit is truly of period two.

use gearmodel::{Model, ModelParam};
use gearsim::model_periodic::shoot_model;
use gearsim::{ShootingOptions, SimOptions};
use ihbm::frc::CurveOptions;
use ihbm::mdof::{solve_model, ModelPoint, ModelSolveOptions};
use ihbm::mdof_frc::{trace_model, ModelEventKind};
use ihbm::mdof_pd::switch_model_at_period_doubling;
use ihbm::NewtonOptions;

/// The 2-DOF idler-type model of `benches/mdof.rs` (two meshes a phase 1 apart).
fn idler() -> Model {
    gearmodel::reference::idler_2dof()
}

fn resized(a: &[f64], n: usize, from: usize, to: usize) -> Vec<f64> {
    let (d0, d1) = (2 * from + 1, 2 * to + 1);
    let mut out = vec![0.0; n * d1];
    for i in 0..n {
        let m = from.min(to);
        out[i * d1] = a[i * d0];
        out[i * d1 + 1..=i * d1 + m].copy_from_slice(&a[i * d0 + 1..=i * d0 + m]);
        out[i * d1 + to + 1..=i * d1 + to + m].copy_from_slice(&a[i * d0 + from + 1..=i * d0 + from + m]);
    }
    out
}

/// `(q, q')` at `t = 0` of an IHBM orbit (`tau_s = (omega / nu) t`).
fn state_at_zero(p: &ModelPoint, n: usize) -> Vec<f64> {
    let (h, d1, w) = (p.harmonics, 2 * p.harmonics + 1, p.omega / p.nu as f64);
    let mut y = vec![0.0; 2 * n];
    for i in 0..n {
        let a = &p.coeffs[i * d1..(i + 1) * d1];
        y[i] = a[..=h].iter().sum();
        y[n + i] = w * (1..=h).map(|k| k as f64 * a[h + k]).sum::<f64>();
    }
    y
}

/// Largest odd-harmonic amplitude over the coordinates (zero for an orbit of period one).
fn odd_amplitude(p: &ModelPoint) -> f64 {
    let (h, d1) = (p.harmonics, 2 * p.harmonics + 1);
    p.coeffs.chunks_exact(d1).flat_map(|c| (1..=h).step_by(2).map(move |k| c[k].hypot(c[h + k]))).fold(0.0, f64::max)
}

#[test]
fn idler_period2_orbit_matches_rk45_shooting_over_two_periods() {
    let model = idler();
    let co = CurveOptions::default();
    let curve = trace_model(&model, ModelParam::Omega, f64::NAN, 0.5, 2.0, None, &co).unwrap();
    let pd = curve.events.iter().find(|e| e.kind == ModelEventKind::PeriodDoubling).expect("a period doubling");
    let (lo, hi) = (pd.point.omega - 0.1, pd.point.omega + 0.1);
    let branch = switch_model_at_period_doubling(&model, ModelParam::Omega, f64::NAN, pd, 1, lo, hi, &co).unwrap();
    assert_eq!((branch.nu, branch.harmonics), (2, 22));
    assert!(branch.points.len() > 10, "{} points", branch.points.len());
    // the point of the branch farthest from the old orbit (largest odd harmonics)
    let d1 = 2 * 22 + 1;
    let odd = |c: &[f64]| {
        c.chunks_exact(d1).flat_map(|x| (1..=22).step_by(2).map(|k| x[k].hypot(x[22 + k]))).fold(0.0, f64::max)
    };
    let start =
        branch.points.iter().max_by(|a, b| odd(&a.coeffs).total_cmp(&odd(&b.coeffs))).expect("a period-2 orbit");
    println!(
        "period-2 branch from Omega = {:.6}: {} points, {} stable, stop {:?}; orbit at {:.6}",
        pd.point.omega,
        branch.points.len(),
        branch.points.iter().filter(|p| p.stable).count(),
        branch.stop,
        start.omega
    );
    let nh = 128;
    let opts = ModelSolveOptions {
        harmonics: nh,
        nu: 2,
        newton: NewtonOptions { step_tol: 1e-13, residual_tol: 1e-11, ..Default::default() },
        monodromy: ihbm::MonodromyOptions { max_step: 0.005 },
        ..Default::default()
    };
    let hb = solve_model(&model, start.omega, Some(&resized(&start.coeffs, 2, 22, nh)), &opts).unwrap();
    assert!(odd_amplitude(&hb) > 1e-2, "a genuine period-2 orbit: odd amplitude {}", odd_amplitude(&hb));
    let so = ShootingOptions {
        sim: SimOptions { rtol: 1e-12, atol: 1e-14, ..Default::default() },
        tol: 1e-11,
        ..Default::default()
    };
    let orbit = shoot_model(&model, hb.omega, 2, &state_at_zero(&hb, 2), &so).unwrap();
    let mut worst: f64 = 0.0;
    for (k, e) in hb.elements.iter().enumerate() {
        let err = (e.u_max - orbit.u_max[k]).abs().max((e.u_min - orbit.u_min[k]).abs());
        worst = worst.max(err);
        println!(
            "Omega {:.6} {} ({}): u_max {:.10} vs {:.10}, u_min {:.10} vs {:.10}",
            hb.omega,
            e.name,
            e.regime.as_str(),
            e.u_max,
            orbit.u_max[k],
            e.u_min,
            orbit.u_min[k]
        );
    }
    let mult = |m: &[(f64, f64)]| m.iter().map(|x| format!("{:.6}{:+.6}i", x.0, x.1)).collect::<Vec<_>>().join(" ");
    println!("multipliers IHBM {} | RK45 {}", mult(&hb.floquet.multipliers), mult(&orbit.multipliers));
    assert!(worst < 1e-6, "extrema differ by {worst:e}");
    for (a, b) in hb.floquet.multipliers.iter().zip(&orbit.multipliers) {
        let scale = a.0.hypot(a.1).max(1.0);
        assert!((a.0 - b.0).hypot(a.1 - b.1) < 1e-4 * scale, "multipliers {a:?} vs {b:?}");
    }
    assert_eq!(hb.floquet.stable, orbit.multipliers[0].0.hypot(orbit.multipliers[0].1) < 1.0);
    // RK45 from the shot state: back after two forcing periods, not after one
    let t = std::f64::consts::TAU / hb.omega;
    let ode = gearsim::ModelOde::new(model.clone(), hb.omega).unwrap();
    let mut sim = gearsim::ModelSim::new(ode, so.sim);
    let (_, states) = sim.run_sampled(0.0, &orbit.y0, 2.0 * t, f64::INFINITY, &[t, 2.0 * t]).unwrap();
    let gap = |y: &[f64]| y.iter().zip(&orbit.y0).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("|y(T) - y(0)| = {:.3e}, |y(2T) - y(0)| = {:.1e}", gap(&states[0]), gap(&states[1]));
    assert!(gap(&states[0]) > 1e-2 && gap(&states[1]) < 1e-8);
}

const IDLER_FRC: &str = r#"
[model.general]
mass = [[0.6666666666666666, 0.3333333333333333], [0.3333333333333333, 0.6666666666666666]]
load = [0.6, 0.6]

[[model.general.element]]
name = "mesh1"
direction = [1.0, 0.0]
stiffness = 1.0
gap = 1.0
damping = 0.02
stiffness_harmonics = [{ harmonic = 1, eps = 0.1, phase = 0.0 }]

[[model.general.element]]
name = "mesh2"
direction = [0.0, 1.0]
stiffness = 1.0
gap = 1.0
damping = 0.02
stiffness_harmonics = [{ harmonic = 1, eps = 0.1, phase = 1.0 }]

[solver]
harmonics = 11

[[study]]
kind = "frc"
name = "f"
from = 0.75
to = 0.95
sweep_points = 0
"#;

/// The generic `frc` study switches at the period doubling in its range: the
/// curve and events CSVs carry the `nu = 2` branch, its points are the
/// library's branch, and the report's sentence is computed from them.
#[test]
fn generic_frc_study_has_the_period2_branch() {
    let read = |out: &std::path::Path, file: &str| std::fs::read_to_string(out.join(file)).unwrap();
    let (csv, events, report) =
        spurgear_run("csv", IDLER_FRC, |out| (read(out, "f.csv"), read(out, "f_events.csv"), read(out, "report.md")));
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&head[..3], &["branch", "nu", "omega"]);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // the library's branch from the same period doubling (multipliers refined, as the study's default)
    let model = idler();
    let co = CurveOptions { refine_switching: true, ..Default::default() };
    let curve = trace_model(&model, ModelParam::Omega, f64::NAN, 0.75, 0.95, None, &co).unwrap();
    let pd = curve.events.iter().find(|e| e.kind == ModelEventKind::PeriodDoubling).expect("a period doubling");
    let mut co2 = co;
    co2.continuation.max_points = 1000;
    let b = switch_model_at_period_doubling(&model, ModelParam::Omega, f64::NAN, pd, 1, 0.75, 0.95, &co2).unwrap();
    // the CSV's `nu = 2` branch that starts where the library's does (the
    // study may have more: from a branch traced from the range's other end)
    let starts: Vec<&str> = rows
        .iter()
        .filter(|r| r[1] == "2" && (r[2].parse::<f64>().unwrap() - b.points[0].omega).abs() < 1e-12)
        .map(|r| r[0])
        .collect();
    assert_eq!(starts.len(), 1, "one period-2 branch starts at Omega = {}", b.points[0].omega);
    let id = starts[0];
    let nu2: Vec<&Vec<&str>> = rows.iter().filter(|r| r[0] == id).collect();
    assert_eq!(nu2.len(), b.points.len(), "every point of the period-2 branch in the CSV");
    for (r, p) in nu2.iter().zip(&b.points) {
        let w: f64 = r[2].parse().unwrap();
        let umax: f64 = r[5].parse().unwrap();
        assert!((w - p.omega).abs() < 1e-12 && (umax - p.elements[0].u_max).abs() < 1e-12);
    }
    let n2 = events.lines().skip(1).filter(|l| l.split(',').next() == Some(id)).count();
    assert_eq!(n2, b.events.len());
    let sentence = format!("period-2 branch {id} ({} points over Omega", b.points.len());
    assert!(report.contains(&sentence), "{report}");
    assert!(report.contains(&format!("Omega = {:.6}: period-2 branch", pd.point.omega)), "{report}");
}

/// The shipped idler config's curve without its other studies (`extra`: more study fields).
fn idler_frc_only(extra: &str) -> String {
    let text = include_str!("../../../configs/idler.toml");
    let cut = text.find("[[study]]").expect("the config has studies");
    format!("{}[[study]]\nkind = \"frc\"\nname = \"f\"\nfrom = 0.2\nto = 2.5\n{extra}", &text[..cut])
}

/// `spurgear run` of `config` into a fresh directory (removed after), its
/// output directory handed to `read`.
fn spurgear_run<T>(tag: &str, config: &str, read: impl FnOnce(&std::path::Path) -> T) -> T {
    let d = std::env::temp_dir().join(format!("spurgear-period2-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("c.toml"), config).unwrap();
    let out = d.join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_spurgear"))
        .args(["run", d.join("c.toml").to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let result = read(&out);
    let _ = std::fs::remove_dir_all(&d);
    result
}

/// The report and the curve JSON of `spurgear run` on `config`.
fn run_config(tag: &str, config: &str) -> (String, serde_json::Value) {
    spurgear_run(tag, config, |out| {
        let report = std::fs::read_to_string(out.join("report.md")).unwrap();
        (report, serde_json::from_slice(&std::fs::read(out.join("f.json")).unwrap()).unwrap())
    })
}

/// The period-2 branches of a curve JSON.
fn period2_count(json: &serde_json::Value) -> usize {
    json.as_array().unwrap().iter().filter(|b| b["nu"].as_u64() == Some(2)).count()
}

/// `period2_branches` bounds the switched branches of the idler's 13 period
/// doublings: 0 switches none, 1 one (the report names the field for the
/// rest); the default 3.
#[test]
fn the_idler_switches_as_many_period_doublings_as_asked() {
    let (report, json) = run_config("none", &idler_frc_only("period2_branches = 0\n"));
    assert_eq!(period2_count(&json), 0);
    assert!(report.contains("13 period doubling(s) in range, not switched (`period2_branches = 0`)."), "{report}");
    let (report, json) = run_config("one", &idler_frc_only("period2_branches = 1\n"));
    assert_eq!(period2_count(&json), 1);
    let capped =
        report.lines().filter(|l| l.ends_with("not switched (at most 1 per study: `period2_branches`).")).count();
    assert_eq!(capped, 11, "{report}");
}

/// A period doubling where switching finds no branch can be the far end of a
/// branch switched at another one: on the idler config's curve switching at
/// Omega = 0.321774 fails, and period-2 branch 1, switched at 0.323479 (listed
/// after it), comes back there. The report says so, from the branch's data,
/// once all branches are traced.
#[test]
fn a_failed_switch_at_the_far_end_of_a_traced_branch_is_reported_as_that_end() {
    let (report, json) = run_config("end", &idler_frc_only(""));
    assert_eq!(period2_count(&json), 3, "the default switches three");
    let line = |at: &str| {
        report.lines().find(|l| l.starts_with(&format!("- Omega = {at}:"))).unwrap_or_else(|| panic!("{report}"))
    };
    assert!(line("0.323479").contains("period-2 branch 1 ("), "{report}");
    assert_eq!(
        line("0.321774"),
        "- Omega = 0.321774: switching found no branch next to it; it is on period-2 branch 1 \
         (switched at Omega = 0.323479), which ends here."
    );
    // the end is in the data: branch 1 stops Rejoined next to that period doubling
    let b1 = &json[1];
    assert_eq!((b1["nu"].as_u64(), b1["stop"].as_str()), (Some(2), Some("rejoined")));
    let last = b1["points"].as_array().and_then(|p| p.last()).unwrap()["omega"].as_f64().unwrap();
    assert!((last - 0.321774).abs() < 1e-5, "branch 1 ends at {last}");
    assert!(!report.contains("branch switching failed"), "{report}");
}
