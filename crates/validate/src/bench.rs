//! `spurgear bench`: speed measured side by side in one process run.
//!
//! Ratios, not absolute times, are the result: the machines are shared.

use gearsim::sweep::sweep;
use gearsim::SteadyOptions;
use ihbm::{Assembly, CurveOptions, GearHb, GearParams, HbSystem, SolveOptions};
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
    pub frc_ihbm_s: f64,
    pub frc_points: usize,
    pub frc_events: usize,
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
}

fn residual_and_jac(sys: &mut GearHb, a: &[f64], omega: f64, r: &mut [f64], j: &mut [f64]) {
    sys.evaluate(a, omega, r, Some(j), None).expect("evaluation");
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
        frc_points: curve.points.len(),
        frc_events: curve.events.len(),
        sweep_rk45_s: sweep_s,
        sweep_frequencies: 2 * nw,
        ratio: sweep_s / frc_s,
        sweep_parallel_s,
        threads: rayon::current_num_threads(),
        assembly: rows,
        solve_vs_n,
        solve_exponent: exponent,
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
    s
}
