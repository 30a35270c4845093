//! `spurgear bench`: speed measured side by side in one process run.
//!
//! Ratios, not absolute times, are the result: the machines are shared.

use gearmodel::Model;
use gearsim::sweep::sweep;
use gearsim::SteadyOptions;
use ihbm::continuation::{PAIR_PROBES_TAKEN, POLISH_EVALUATIONS};
use ihbm::dense::FACTORIZATIONS;
use ihbm::mdof::{JACOBIAN_EVALUATIONS, ROOTS_CERTIFIED, ROOTS_TRACKED};
use ihbm::mdof_frc::{trace_model, ModelCurve};
use ihbm::mdof_refine::NEWTON_PASSES;
use ihbm::{Assembly, CurveOptions, GearHb, GearParams, HbSystem, ModelHb, ModelParam, SolveOptions};
use serde::Serialize;
use std::time::Instant;

/// Best-of-`reps` seconds per call of `f`, each rep running `f` until 20 ms pass.
fn time<F: FnMut()>(mut f: F, reps: usize) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t = Instant::now();
        let mut n = 0u64;
        while t.elapsed().as_secs_f64() < 0.02 || n == 0 {
            f();
            n += 1;
        }
        best = best.min(t.elapsed().as_secs_f64() / n as f64);
    }
    best
}

#[derive(Debug, Serialize)]
pub struct AssemblyRow {
    pub harmonics: usize,
    pub closed_form_s: f64,
    pub aft_s: f64,
    pub aft_samples: usize,
    pub ratio: f64,
    /// Smallest power-of-two K whose AFT residual is within 1e-8 of the exact one.
    pub aft_samples_for_1e8: Option<usize>,
}

#[derive(Debug, Serialize)]
pub struct BenchReport {
    /// The baseline curve as `spurgear frc` traces it (the monitor on a thread of its own).
    pub frc_ihbm_s: f64,
    /// The same curve traced sequentially (`monitor_threads = 0`), in the same run.
    pub frc_ihbm_sequential_s: f64,
    pub frc_points: usize,
    pub frc_events: usize,
    /// `spurgear frc --from 0.2 --to 2.0 --json`, whole process, median of
    /// 20 runs (5 with `--quick`) of this executable; `None` when this is not
    /// the `spurgear` binary (a library caller).
    pub frc_process_median_s: Option<f64>,
    pub sweep_rk45_s: f64,
    pub sweep_frequencies: usize,
    pub ratio: f64,
    /// The two sweep directions on two rayon threads.
    pub sweep_parallel_s: f64,
    pub threads: usize,
    pub assembly: Vec<AssemblyRow>,
    /// `(N, seconds)` for a converged solve at Omega = 1 from the linear guess.
    pub solve_vs_n: Vec<(usize, f64)>,
    pub solve_exponent: f64,
    /// The generic path (its fields at the top level of the JSON).
    #[serde(flatten)]
    pub generic: GenericReport,
}

/// The generic path (issue 19): cost per continuation point against the bare
/// LU solves it takes, and the 3-DOF curve at N = 32.
#[derive(Debug, Serialize)]
pub struct GenericReport {
    /// Baseline curve, Omega 0.2 .. 2.0, N = 11, stability and events.
    pub generic_frc_s: f64,
    pub generic_frc_points: usize,
    pub generic_frc_events: usize,
    /// `frc_s / frc_points` in microseconds.
    pub per_point_us: f64,
    /// The same curve traced sequentially (`monitor_threads = 0`), in the same
    /// run, and its cost per point: the CPU cost of a point, where
    /// `per_point_us` is its wall time with the monitor on a second core.
    pub generic_frc_sequential_s: f64,
    pub per_point_sequential_us: f64,
    /// Jacobian evaluations per point, event location included (each was
    /// followed by one LU factorisation and solve until the tangent came to be
    /// refined on the corrector's last factors; see `lu_factorizations_per_point`).
    pub lu_solves_per_point: f64,
    /// LU factorisations per point (counted), event location included.
    pub lu_factorizations_per_point: f64,
    /// One bare LU solve of the bordered system (order 24), microseconds.
    pub lu_solve_us: f64,
    /// `lu_solves_per_point * lu_solve_us`.
    pub lu_per_point_us: f64,
    /// `per_point_us / lu_per_point_us`.
    pub per_point_over_lu: f64,
    /// `per_point_us / (lu_factorizations_per_point * lu_solve_us)`: the cost
    /// per point against the factorisations it actually takes.
    pub per_point_over_factorizations: f64,
    /// Share of the root-finder calls of the baseline curve answered by
    /// tracking (the rest ran the certified finder).
    pub roots_tracked_share: f64,
    /// The 3-DOF model (two bearings with clearance, a mesh), Omega 0.5 .. 2.0, N = 32.
    pub mdof3_n32_curve_s: f64,
    pub mdof3_n32_points: usize,
    pub mdof3_n32_events: usize,
    /// The 2-DOF idler pair, Omega 0.5 .. 2.0, N = 11, every point and event
    /// trial on refined switching times (`refine_switching`).
    pub idler_refined_curve_s: f64,
    pub idler_refined_points: usize,
    pub idler_refined_events: usize,
    /// Newton passes of the refinement (counted) per curve point, trials included.
    pub refine_passes_per_point: f64,
    /// The idler curve traced sequentially (`monitor_threads = 0`; by default
    /// two monitor threads test the refined points), in the same run.
    pub idler_refined_sequential_s: f64,
    /// Trial points probing for pairs of zeros within a step, and precise
    /// test evaluations polishing the multiplier events: baseline curve
    /// (generic path), idler curve (refined).
    pub pair_probes: [u64; 2],
    pub polish_evaluations: [u64; 2],
}

fn residual_and_jac(sys: &mut GearHb, a: &[f64], omega: f64, r: &mut [f64], j: &mut [f64]) {
    sys.evaluate(a, omega, r, Some(j), None).expect("evaluation");
}

fn curve(model: &Model, from: f64, to: f64, harmonics: usize, monitor_threads: Option<usize>) -> ModelCurve {
    let co = CurveOptions { harmonics, monitor_threads, ..Default::default() };
    trace_model(model, ModelParam::Omega, f64::NAN, from, to, None, &co).expect("generic curve")
}

/// One bare LU solve of the bordered continuation system of order `2N + 2` at
/// a converged point of `model`.
fn bordered_lu_s(model: &Model, harmonics: usize, omega: f64, reps: usize) -> f64 {
    let so = ihbm::mdof::ModelSolveOptions { harmonics, ..Default::default() };
    let point = ihbm::mdof::solve_model(model, omega, None, &so).expect("solve");
    let mut sys = ModelHb::new(model.clone(), harmonics, 1).expect("system");
    let dim = sys.dim();
    let (mut r, mut jac, mut rl) = (vec![0.0; dim], vec![0.0; dim * dim], vec![0.0; dim]);
    sys.evaluate(&point.coeffs, omega, &mut r, Some(&mut jac), Some(&mut rl)).expect("evaluation");
    let m = dim + 1;
    let mut big = vec![0.0; m * m];
    for j in 0..dim {
        big[j * m..j * m + dim].copy_from_slice(&jac[j * dim..(j + 1) * dim]);
        big[j * m + dim] = 1.0 / (1.0 + j as f64);
    }
    big[dim * m..dim * m + dim].copy_from_slice(&rl);
    big[dim * m + dim] = 1.0;
    let mut lu = ihbm::dense::DenseLu::new(m);
    let rhs: Vec<f64> = (0..m).map(|i| 1.0 + i as f64).collect();
    let mut x = rhs.clone();
    time(
        || {
            x.copy_from_slice(&rhs);
            lu.solve(&big, &mut x, 1e-15).expect("lu");
        },
        reps,
    )
}

/// Median wall time of `runs` runs of `spurgear frc --from 0.2 --to 2.0 --json`
/// as a child process of this executable (output discarded).
fn whole_process_median_s(runs: usize) -> Option<f64> {
    let exe = std::env::current_exe().ok()?;
    if !exe.file_name()?.to_string_lossy().starts_with("spurgear") {
        return None;
    }
    let mut t = Vec::with_capacity(runs);
    for _ in 0..runs {
        let start = Instant::now();
        let status = std::process::Command::new(&exe)
            .args(["frc", "--from", "0.2", "--to", "2.0", "--json"])
            .stdout(std::process::Stdio::null())
            .status()
            .ok()?;
        if !status.success() {
            return None;
        }
        t.push(start.elapsed().as_secs_f64());
    }
    t.sort_by(f64::total_cmp);
    let m = t.len() / 2;
    Some(if t.len() % 2 == 0 { 0.5 * (t[m - 1] + t[m]) } else { t[m] })
}

/// The generic-path items: the baseline curve per point against its LU
/// solves, the 3-DOF curve, the idler curve on refined switching times.
pub fn run_generic(quick: bool) -> GenericReport {
    let reps = if quick { 1 } else { 3 };
    let spur = GearParams::baseline().to_model();
    let load = |c: &std::sync::atomic::AtomicU64| c.load(std::sync::atomic::Ordering::Relaxed);
    let before = [load(&JACOBIAN_EVALUATIONS), load(&ROOTS_TRACKED), load(&ROOTS_CERTIFIED), load(&FACTORIZATIONS)];
    let located = [load(&PAIR_PROBES_TAKEN), load(&POLISH_EVALUATIONS)];
    let c = curve(&spur, 0.2, 2.0, 11, None);
    let spur_located = [load(&PAIR_PROBES_TAKEN) - located[0], load(&POLISH_EVALUATIONS) - located[1]];
    let solves = load(&JACOBIAN_EVALUATIONS) - before[0];
    let factorizations = (load(&FACTORIZATIONS) - before[3]) as f64;
    let tracked = (load(&ROOTS_TRACKED) - before[1]) as f64;
    let certified = (load(&ROOTS_CERTIFIED) - before[2]) as f64;
    let frc_s = time(
        || {
            curve(&spur, 0.2, 2.0, 11, None);
        },
        reps,
    );
    let sequential_s = time(
        || {
            curve(&spur, 0.2, 2.0, 11, Some(0));
        },
        reps,
    );
    let points = c.points.len();
    let lu_solve_s = bordered_lu_s(&spur, 11, 1.0, reps);
    let lu_solves_per_point = solves as f64 / points as f64;
    let per_point_us = frc_s / points as f64 * 1e6;
    let lu_per_point_us = lu_solves_per_point * lu_solve_s * 1e6;
    let model3 = gearmodel::reference::rotor_3dof();
    let mut c3 = None;
    let mdof3_s = time(|| c3 = Some(curve(&model3, 0.5, 2.0, 32, None)), reps);
    let c3 = c3.expect("3-DOF curve");
    let idler = gearmodel::reference::idler_2dof();
    let refined =
        |monitor_threads| CurveOptions { harmonics: 11, refine_switching: true, monitor_threads, ..Default::default() };
    let trace_refined =
        |threads| trace_model(&idler, ModelParam::Omega, f64::NAN, 0.5, 2.0, None, &refined(threads)).expect("refined");
    let passes_before = load(&NEWTON_PASSES);
    let located = [load(&PAIR_PROBES_TAKEN), load(&POLISH_EVALUATIONS)];
    let ci = trace_refined(None);
    let passes = (load(&NEWTON_PASSES) - passes_before) as f64;
    let idler_located = [load(&PAIR_PROBES_TAKEN) - located[0], load(&POLISH_EVALUATIONS) - located[1]];
    let idler_s = time(
        || {
            trace_refined(None);
        },
        reps,
    );
    let idler_sequential_s = time(
        || {
            trace_refined(Some(0));
        },
        reps,
    );
    GenericReport {
        generic_frc_s: frc_s,
        generic_frc_points: points,
        generic_frc_events: c.events.len(),
        per_point_us,
        generic_frc_sequential_s: sequential_s,
        per_point_sequential_us: sequential_s / points as f64 * 1e6,
        lu_solves_per_point,
        lu_solve_us: lu_solve_s * 1e6,
        lu_per_point_us,
        per_point_over_lu: per_point_us / lu_per_point_us,
        lu_factorizations_per_point: factorizations / points as f64,
        per_point_over_factorizations: per_point_us / (factorizations / points as f64 * lu_solve_s * 1e6),
        roots_tracked_share: tracked / (tracked + certified),
        mdof3_n32_curve_s: mdof3_s,
        mdof3_n32_points: c3.points.len(),
        mdof3_n32_events: c3.events.len(),
        idler_refined_curve_s: idler_s,
        idler_refined_points: ci.points.len(),
        idler_refined_events: ci.events.len(),
        refine_passes_per_point: passes / ci.points.len() as f64,
        idler_refined_sequential_s: idler_sequential_s,
        pair_probes: [spur_located[0], idler_located[0]],
        polish_evaluations: [spur_located[1], idler_located[1]],
    }
}

pub fn run(quick: bool) -> BenchReport {
    let p = GearParams::baseline();
    let reps = if quick { 1 } else { 3 };
    // 1. the baseline FRC with stability and events
    let co = CurveOptions::default();
    let curve = ihbm::frequency_response(&p, 0.2, 2.0, &co).expect("baseline curve");
    let frc_s = time(
        || {
            ihbm::frequency_response(&p, 0.2, 2.0, &co).expect("baseline curve");
        },
        reps,
    );
    let sequential = CurveOptions { monitor_threads: Some(0), ..co };
    let frc_sequential_s = time(
        || {
            ihbm::frequency_response(&p, 0.2, 2.0, &sequential).expect("baseline curve");
        },
        reps,
    );
    // 2. brute-force RK45 sweeps up and down over the same range
    let nw = if quick { 19 } else { 91 };
    let w: Vec<f64> = (0..nw).map(|i| 0.2 + 1.8 * i as f64 / (nw - 1) as f64).collect();
    let wd: Vec<f64> = w.iter().rev().cloned().collect();
    let so = SteadyOptions {
        sim: gearsim::SimOptions { rtol: 1e-9, atol: 1e-11, ..Default::default() },
        tol: 1e-7,
        ..Default::default()
    };
    let t = Instant::now();
    sweep(&p, &w, &so).expect("sweep up");
    sweep(&p, &wd, &so).expect("sweep down");
    let sweep_s = t.elapsed().as_secs_f64();
    // 5. the same two sweeps in parallel (rayon, one direction per thread)
    let t = Instant::now();
    let (a, b) = rayon::join(|| sweep(&p, &w, &so), || sweep(&p, &wd, &so));
    a.expect("sweep up");
    b.expect("sweep down");
    let sweep_parallel_s = t.elapsed().as_secs_f64();
    // 3. one Newton-iteration worth of assembly + LU, closed form against AFT
    let mut rows = Vec::new();
    for n in [11usize, 64, 256] {
        let dim = 2 * n + 1;
        let a = ihbm::solve_point(&p, 1.0, &SolveOptions { harmonics: n, ..Default::default() })
            .expect("solve")
            .solution
            .coeffs;
        let (mut r, mut jac) = (vec![0.0; dim], vec![0.0; dim * dim]);
        let mut lu = ihbm::dense::DenseLu::new(dim);
        let mut exact = GearHb::new(p.clone(), n, 1).expect("system");
        let cf = time(
            || {
                residual_and_jac(&mut exact, &a, 1.0, &mut r, &mut jac);
                lu.solve(&jac, &mut r, 1e-14).expect("lu");
            },
            reps,
        );
        let mut r0 = vec![0.0; dim];
        exact.evaluate(&a, 1.0, &mut r0, None, None).expect("evaluation");
        let k = 8 * dim;
        let mut aft = GearHb::new(p.clone(), n, 1).expect("system").with_assembly(Assembly::Aft { samples: k });
        let af = time(
            || {
                residual_and_jac(&mut aft, &a, 1.0, &mut r, &mut jac);
                lu.solve(&jac, &mut r, 1e-14).expect("lu");
            },
            reps,
        );
        let mut need = None;
        let mut kk = 64;
        while kk <= if quick { 1 << 14 } else { 1 << 18 } {
            let mut s = GearHb::new(p.clone(), n, 1).expect("system").with_assembly(Assembly::Aft { samples: kk });
            s.evaluate(&a, 1.0, &mut r, None, None).expect("evaluation");
            let err = r.iter().zip(&r0).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            if err < 1e-8 {
                need = Some(kk);
                break;
            }
            kk *= 2;
        }
        rows.push(AssemblyRow {
            harmonics: n,
            closed_form_s: cf,
            aft_s: af,
            aft_samples: k,
            ratio: af / cf,
            aft_samples_for_1e8: need,
        });
    }
    // 4. converged solve against N
    let mut solve_vs_n = Vec::new();
    for n in [8usize, 16, 32, 64, 128, 256] {
        if quick && n > 64 {
            break;
        }
        let o = SolveOptions { harmonics: n, ..Default::default() };
        let s = time(
            || {
                ihbm::solve_point(&p, 1.0, &o).expect("solve");
            },
            reps,
        );
        solve_vs_n.push((n, s));
    }
    let (x0, y0) = ((solve_vs_n[0].0 as f64).ln(), solve_vs_n[0].1.ln());
    let last = solve_vs_n[solve_vs_n.len() - 1];
    let exponent = (last.1.ln() - y0) / ((last.0 as f64).ln() - x0);
    BenchReport {
        frc_ihbm_s: frc_s,
        frc_ihbm_sequential_s: frc_sequential_s,
        frc_points: curve.points.len(),
        frc_events: curve.events.len(),
        frc_process_median_s: whole_process_median_s(if quick { 5 } else { 20 }),
        sweep_rk45_s: sweep_s,
        sweep_frequencies: 2 * nw,
        ratio: sweep_s / frc_s,
        sweep_parallel_s,
        threads: rayon::current_num_threads(),
        assembly: rows,
        solve_vs_n,
        solve_exponent: exponent,
        generic: run_generic(quick),
    }
}

/// The human-readable table.
pub fn table(r: &BenchReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "1. baseline FRC by IHBM continuation (N = 11, Omega 0.2..2.0, Floquet stability + events): {:.4} s, {} points, {} events\n",
        r.frc_ihbm_s, r.frc_points, r.frc_events
    ));
    s.push_str(&format!(
        "   the same curve traced sequentially (monitor_threads = 0): {:.4} s (the monitor thread's speed-up {:.2})\n",
        r.frc_ihbm_sequential_s,
        r.frc_ihbm_sequential_s / r.frc_ihbm_s
    ));
    if let Some(m) = r.frc_process_median_s {
        s.push_str(&format!("   the same curve as `spurgear frc --json`, whole process, median: {m:.4} s\n"));
    }
    s.push_str(&format!(
        "2. RK45 brute-force sweep up + down, {} frequencies (stroboscopic tol 1e-7, rtol 1e-9): {:.3} s  -> ratio sweep / IHBM = {:.1}\n",
        r.sweep_frequencies, r.sweep_rk45_s, r.ratio
    ));
    s.push_str(&format!(
        "   the same sweeps on {} rayon threads: {:.3} s (speed-up {:.2})\n",
        r.threads,
        r.sweep_parallel_s,
        r.sweep_rk45_s / r.sweep_parallel_s
    ));
    s.push_str("3. one Newton iteration (assembly + LU) at Omega = 1 (contact loss):\n     N   closed form      AFT (K = 8 dim)   AFT/closed   K for 1e-8 residual agreement\n");
    for a in &r.assembly {
        s.push_str(&format!(
            "  {:>4}   {:>10.2} us   {:>10.2} us   {:>8.1}x   {}\n",
            a.harmonics,
            a.closed_form_s * 1e6,
            a.aft_s * 1e6,
            a.ratio,
            a.aft_samples_for_1e8.map(|k| k.to_string()).unwrap_or_else(|| "> limit".into())
        ));
    }
    s.push_str("4. converged solve from the linear guess at Omega = 1:\n");
    for (n, t) in &r.solve_vs_n {
        s.push_str(&format!("  N = {n:>4}: {:>10.1} us\n", t * 1e6));
    }
    s.push_str(&format!("  observed cost exponent (first to last): {:.2}\n", r.solve_exponent));
    let g = &r.generic;
    s.push_str(&format!(
        "5. generic path, baseline curve (spur pair as a model, N = 11): {:.4} s, {} points, {} events\n",
        g.generic_frc_s, g.generic_frc_points, g.generic_frc_events
    ));
    s.push_str(&format!(
        "   per point {:.1} us; {:.2} Jacobian evaluations per point x {:.2} us bare LU (order 24) = {:.1} us: ratio {:.2}\n",
        g.per_point_us, g.lu_solves_per_point, g.lu_solve_us, g.lu_per_point_us, g.per_point_over_lu
    ));
    s.push_str(&format!(
        "   {:.2} LU factorisations per point (the tangent refined on the corrector's factors): ratio {:.2}\n",
        g.lu_factorizations_per_point, g.per_point_over_factorizations
    ));
    s.push_str(&format!(
        "   traced sequentially: {:.4} s, per point {:.1} us (ratio {:.2} to the factorisations)\n",
        g.generic_frc_sequential_s,
        g.per_point_sequential_us,
        g.per_point_sequential_us / (g.lu_factorizations_per_point * g.lu_solve_us)
    ));
    s.push_str(&format!(
        "   root-finder calls answered by tracking: {:.1} % (the rest by the certified finder)\n",
        100.0 * g.roots_tracked_share
    ));
    s.push_str(&format!(
        "   event location: {} pair probes, {} precise multiplier tests (the idler curve below: {}, {})\n",
        g.pair_probes[0], g.polish_evaluations[0], g.pair_probes[1], g.polish_evaluations[1]
    ));
    s.push_str(&format!(
        "6. 3-DOF model (two bearings with clearance, a mesh), N = 32, Omega 0.5 .. 2.0: {:.3} s, {} points, {} events\n",
        g.mdof3_n32_curve_s, g.mdof3_n32_points, g.mdof3_n32_events
    ));
    s.push_str(&format!(
        "7. 2-DOF idler pair on refined switching times, N = 11, Omega 0.5 .. 2.0: {:.3} s ({:.3} s sequentially), {} points, {} events, {:.2} Newton passes per point\n",
        g.idler_refined_curve_s, g.idler_refined_sequential_s, g.idler_refined_points, g.idler_refined_events, g.refine_passes_per_point
    ));
    s
}
