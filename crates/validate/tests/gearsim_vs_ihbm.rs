//! The time-domain code (gearsim) against IHBM: shooting, sweeps, monodromy and
//! the random-model robustness runs that check both. These tests live here,
//! not in gearsim, because gearsim must not link the code it checks.

use gearsim::periodic::{shoot, steady_state, ShootingOptions, SteadyOptions};
use gearsim::sim::{GearSim, SimOptions};
use gearsim::sweep::sweep;
use gearsim::GearOde;
use ihbm::{solve_point, GearParams, SolveOptions};
use proptest::prelude::*;
use std::f64::consts::TAU;

fn ihbm64(omega: f64) -> ihbm::PointResult {
    solve_point(&GearParams::baseline(), omega, &SolveOptions { harmonics: 64, ..Default::default() }).unwrap()
}

/// The former doc example of gearsim's crate docs: shooting from the IHBM orbit at 0.5.
#[test]
fn doc_example_shooting_from_the_ihbm_orbit() {
    let p = GearParams::baseline();
    let hb = solve_point(&p, 0.5, &SolveOptions { harmonics: 32, ..Default::default() }).unwrap();
    let orbit = shoot(&p, 0.5, 1, hb.solution.state_at(0.0), &ShootingOptions::default()).unwrap();
    assert!((orbit.x_max - hb.solution.x_max()).abs() < 1e-6);
}

/// Shooting from the IHBM orbit converges to the same orbit: x_max, x_min to 1e-6,
/// multipliers to 1e-6, at points with and without contact loss.
#[test]
fn shooting_agrees_with_ihbm_n64() {
    let p = GearParams::baseline();
    for omega in [0.5, 0.9, 1.0, 1.3] {
        let hb = ihbm64(omega);
        let s = shoot(&p, omega, 1, hb.solution.state_at(0.0), &ShootingOptions::default()).unwrap();
        assert!((s.x_max - hb.solution.x_max()).abs() < 1e-6, "omega {omega}: {} vs {}", s.x_max, hb.solution.x_max());
        assert!((s.x_min - hb.solution.x_min()).abs() < 1e-6, "omega {omega}: {} vs {}", s.x_min, hb.solution.x_min());
        // the orbit's own Fourier coefficients match the IHBM coefficients
        for k in 0..8 {
            assert!((s.coeffs[k] - hb.solution.coeffs[k]).abs() < 1e-6, "omega {omega} coeff {k}");
        }
        // multipliers: compare as unordered complex pairs
        let (a, b) = (s.multipliers, hb.floquet.multipliers);
        let d = |x: (f64, f64), y: (f64, f64)| (x.0 - y.0).hypot(x.1 - y.1);
        let err = d(a[0], b[0]).max(d(a[1], b[1])).min(d(a[0], b[1]).max(d(a[1], b[0])));
        assert!(err < 1e-6, "omega {omega}: multipliers {a:?} vs {b:?}");
        // Liouville on both
        let det = |m: [[f64; 2]; 2]| m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let want = (-p.damping() * TAU / omega).exp();
        assert!((det(s.monodromy) - want).abs() < 1e-9 * want);
        assert!(hb.floquet.liouville_error < 1e-12);
    }
}

/// The sweep reproduces the IHBM value at a point well away from the jumps.
#[test]
fn sweep_points_match_ihbm_where_unique() {
    let p = GearParams::baseline();
    let pts = sweep(&p, &[1.5, 1.4], &SteadyOptions::default()).unwrap();
    for pt in pts {
        let hb = ihbm64(pt.omega);
        assert_eq!(pt.order, Some(1));
        assert!((pt.x_max - hb.solution.x_max()).abs() < 1e-6);
        assert!((pt.x_min - hb.solution.x_min()).abs() < 1e-6);
    }
}

/// An unstable orbit on the middle branch of the primary resonance (from the
/// N = 11 continuation, re-solved at N = 64): shooting converges to it and
/// agrees in x_max, x_min and the (real, > 1) multiplier.
#[test]
fn shooting_agrees_with_ihbm_on_the_unstable_branch() {
    let p = GearParams::baseline();
    let curve = ihbm::frequency_response(&p, 0.6, 1.2, &ihbm::CurveOptions::default()).unwrap();
    let folds: Vec<_> = curve.events.iter().filter(|e| e.kind == ihbm::EventKind::Fold).collect();
    let i = curve.points.iter().position(|q| !q.stable && q.omega < folds[0].omega - 0.01).expect("unstable point");
    let q = &curve.points[i];
    let guess = fourier::FourierSeries::from_coeffs(q.coeffs.clone()).unwrap().resized(64);
    let hb = ihbm::solve_from(&p, q.omega, Some(guess.coeffs()), &SolveOptions { harmonics: 64, ..Default::default() })
        .unwrap();
    assert!(!hb.floquet.stable);
    let s = shoot(&p, q.omega, 1, hb.solution.state_at(0.0), &ShootingOptions::default()).unwrap();
    assert!((s.x_max - hb.solution.x_max()).abs() < 1e-6, "{} vs {}", s.x_max, hb.solution.x_max());
    assert!((s.x_min - hb.solution.x_min()).abs() < 1e-6, "{} vs {}", s.x_min, hb.solution.x_min());
    let (ls, lh) = (s.multipliers[0], hb.floquet.multipliers[0]);
    assert!(ls.1 == 0.0 && lh.1 == 0.0 && ls.0 > 1.0);
    assert!((ls.0 - lh.0).abs() < 1e-6 * ls.0.abs(), "{ls:?} vs {lh:?}");
}

/// The monodromy by finite differences of the flow (no variational equation)
/// agrees with the IHBM monodromy multipliers at a stable and an unstable point.
#[test]
fn finite_difference_monodromy_agrees() {
    let p = GearParams::baseline();
    let curve = ihbm::frequency_response(&p, 0.6, 1.2, &ihbm::CurveOptions::default()).unwrap();
    let unstable = curve.points.iter().find(|q| !q.stable).unwrap().clone();
    for (omega, guess) in [(1.0, None), (unstable.omega, Some(unstable.coeffs.clone()))] {
        let g = guess.map(|g: Vec<f64>| fourier::FourierSeries::from_coeffs(g).unwrap().resized(64).coeffs().to_vec());
        let hb =
            ihbm::solve_from(&p, omega, g.as_deref(), &SolveOptions { harmonics: 64, ..Default::default() }).unwrap();
        let orbit = shoot(&p, omega, 1, hb.solution.state_at(0.0), &ShootingOptions::default()).unwrap();
        let so = SimOptions { rtol: 1e-13, atol: 1e-14, ..Default::default() };
        let mut sim = GearSim::new(GearOde::new(p.clone(), omega), so).unwrap();
        let t = TAU / omega;
        let h = 1e-5;
        let mut m = [[0.0; 2]; 2];
        for j in 0..2 {
            let mut yp = orbit.y0;
            let mut ym = orbit.y0;
            yp[j] += h;
            ym[j] -= h;
            let rp = sim.run(0.0, &yp, t, f64::INFINITY, &[]).unwrap();
            let rm = sim.run(0.0, &ym, t, f64::INFINITY, &[]).unwrap();
            for i in 0..2 {
                m[i][j] = (rp.y[i] - rm.y[i]) / (2.0 * h);
            }
        }
        let fd = ihbm::floquet::eigenvalues2(&m);
        let d = |x: (f64, f64), y: (f64, f64)| (x.0 - y.0).hypot(x.1 - y.1);
        let (a, b) = (fd, hb.floquet.multipliers);
        let err = d(a[0], b[0]).max(d(a[1], b[1])).min(d(a[0], b[1]).max(d(a[1], b[0])));
        assert!(err < 1e-5, "Omega {omega}: FD {fd:?} vs IHBM {b:?}");
    }
}

/// Sweeping up and down jumps where the IHBM continuation has its folds:
/// up just after the fold at ~0.92692, down just before the one at ~0.73537.
#[test]
fn sweep_hysteresis_matches_ihbm_folds() {
    let p = GearParams::baseline();
    let curve =
        ihbm::frequency_response(&p, 0.6, 1.2, &ihbm::CurveOptions { harmonics: 32, ..Default::default() }).unwrap();
    let folds: Vec<_> = curve.events.iter().filter(|e| e.kind == ihbm::EventKind::Fold).collect();
    let up_fold = folds.iter().find(|e| e.detail == "jump_up" && e.omega < 0.95).unwrap().omega;
    let down_fold = folds.iter().filter(|e| e.detail == "jump_down").map(|e| e.omega).fold(f64::INFINITY, f64::min);
    let so = SteadyOptions { tol: 1e-8, ..Default::default() };
    let step = 0.004;
    // up: start at 0.6 (a single response) on the lower branch, then fine steps across the fold
    let mut up_w: Vec<f64> = (0..=30).map(|k| 0.6 + 0.01 * k as f64).collect();
    up_w.extend((0..=10).map(|k| up_fold - 5.0 * step + step * k as f64 + 1e-4));
    let up_all = sweep(&p, &up_w, &so).unwrap();
    let up = &up_all[31..];
    let jump_up = up.windows(2).position(|w| (w[1].x_max - w[0].x_max).abs() > 0.1).expect("a jump sweeping up");
    assert!(
        up[jump_up].omega < up_fold && up[jump_up + 1].omega > up_fold,
        "jump between {} and {}, fold {up_fold}",
        up[jump_up].omega,
        up[jump_up + 1].omega
    );
    // down: from 1.2 in steps of 0.005 the sweep rides the upper branch, jumps at the
    // fold near 0.785 onto the large-amplitude loop, and leaves it at the fold near 0.735
    let downs: Vec<f64> = {
        let mut v: Vec<f64> = folds.iter().filter(|e| e.detail == "jump_down").map(|e| e.omega).collect();
        v.sort_by(|a, b| b.total_cmp(a));
        v
    };
    assert_eq!(downs.len(), 2);
    assert!((downs[1] - down_fold).abs() < 1e-12);
    // grid offset so that no frequency sits within 1e-3 of a fold (critical slowing down there)
    let down_w: Vec<f64> = (0..=100).map(|k| 1.2023 - 0.005 * k as f64).collect();
    let down = sweep(&p, &down_w, &so).unwrap();
    let jumps: Vec<usize> =
        down.windows(2).enumerate().filter(|(_, w)| (w[1].x_max - w[0].x_max).abs() > 0.1).map(|(i, _)| i).collect();
    assert_eq!(jumps.len(), 2, "jumps at {:?}", jumps.iter().map(|&i| down[i].omega).collect::<Vec<_>>());
    for (&i, fold) in jumps.iter().zip(&downs) {
        assert!(
            down[i].omega > *fold && down[i + 1].omega < *fold,
            "jump between {} and {}, fold {fold}",
            down[i].omega,
            down[i + 1].omega
        );
    }
}

fn params() -> impl Strategy<Value = (GearParams, f64)> {
    (0.0f64..0.3, 0.0f64..1.0, 0.0f64..3.0, prop::collection::vec(0.0f64..0.2, 0..4), 0.1f64..5.0, 0.1f64..3.0)
        .prop_map(|(eps, mu, f0, ste, backlash, omega)| (GearParams { eps, mu, f0, ste, backlash }, omega))
}

/// `n` parameter sets from proptest's fixed-seed runner (so the shares below are reproducible).
fn sample(n: usize) -> Vec<(GearParams, f64)> {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let s = params();
    (0..n).map(|_| s.new_tree(&mut runner).expect("the strategy always generates").current()).collect()
}

/// IHBM from the linear guess on random models: a verified solution in at
/// least a stated share of each frequency region, otherwise only a Newton
/// failure. Measured on this sample: 127 of 132 below Omega = 0.5, 173 of 194
/// in 0.5 .. 1, 674 of 674 above; the bounds sit a little below.
#[test]
fn ihbm_verified_in_each_frequency_region() {
    use ihbm::{NewtonError, SolveError};
    // (upper end of the Omega region, least share verified)
    let regions = [(0.5, 0.93), (1.0, 0.85), (f64::INFINITY, 0.99)];
    let (mut cases, mut verified) = ([0usize; 3], [0usize; 3]);
    for (p, omega) in sample(1000) {
        let k = regions.iter().position(|&(hi, _)| omega < hi).expect("the last region is unbounded");
        cases[k] += 1;
        match solve_point(&p, omega, &SolveOptions::default()) {
            Ok(r) => {
                let s = &r.solution;
                assert!(s.report.final_residual < 1e-10);
                assert!(s.coeffs.iter().all(|c| c.is_finite()));
                assert!(s.x_max().is_finite() && s.x_min().is_finite() && s.x_max() >= s.x_min());
                assert!(r.floquet.spectral_radius.is_finite());
                // the mean-load identity: x_max >= b + f0 / (1 + 2 eps) for any periodic response
                assert!(s.x_max() >= p.backlash + p.f0 / (1.0 + 2.0 * p.eps) - 1e-6);
                assert!(r.floquet.liouville_error < 1e-9);
                verified[k] += 1;
            }
            // Acceptable: below Omega = 1 the primary resonance and the superharmonic
            // ones (j Omega = 1 for an STE harmonic j) make the response impacting and
            // multi-valued, far from the linear guess, so Newton may not converge or
            // may meet a singular Jacobian (a fold). The inputs are valid, so a system
            // error, a non-finite residual or a guess of the wrong size never is.
            Err(SolveError::Newton(NewtonError::NotConverged { .. } | NewtonError::Linear { .. })) => {}
            Err(e) => panic!("{p:?}, Omega = {omega}: unexpected error kind: {e}"),
        }
    }
    for (k, &(hi, least)) in regions.iter().enumerate() {
        let share = verified[k] as f64 / cases[k] as f64;
        eprintln!("Omega < {hi}: {} of {} verified ({share:.3})", verified[k], cases[k]);
        assert!(cases[k] >= 100, "Omega < {hi}: only {} cases", cases[k]);
        assert!(share >= least, "Omega < {hi}: {share:.3} verified, at least {least} expected");
    }
}

/// The hard corners: exactly at the located grazing frequencies (a contact
/// interval of zero length, the residual not differentiable) and at the folds
/// (singular Jacobian), IHBM from the event's own coefficients and from a
/// nearby guess, and RK45 from the IHBM state, give a verified answer or a
/// typed error, never a panic or NaN.
#[test]
fn grazing_and_fold_points_are_verified_or_typed() {
    use ihbm::{frequency_response, solve_from, CurveOptions, EventKind};
    let p = GearParams::baseline();
    let c = frequency_response(&p, 0.6, 1.2, &CurveOptions::default()).unwrap();
    let (mut grazing, mut folds, mut verified) = (0, 0, 0);
    for ev in c.events.iter().filter(|e| e.kind != EventKind::PeriodDoubling) {
        let mut nearby = ev.coeffs.clone();
        nearby[0] += 1e-3;
        for start in [&ev.coeffs, &nearby] {
            match solve_from(&p, ev.omega, Some(start), &SolveOptions::default()) {
                Ok(r) => {
                    let s = &r.solution;
                    assert!(s.report.final_residual < 1e-10 && s.coeffs.iter().all(|v| v.is_finite()));
                    assert!(r.floquet.spectral_radius.is_finite());
                    if ev.kind == EventKind::Grazing {
                        // the same grazing orbit: its extremum sits on the switching surface
                        let level = if ev.detail == "x_min = -b" { -p.backlash } else { p.backlash };
                        let ext = if ev.detail == "x_max = b" { s.x_max() } else { s.x_min() };
                        assert!((ext - level).abs() < 1e-6, "{}: {ext} vs {level}", ev.detail);
                    }
                    verified += 1;
                }
                // at a fold J is singular and at a grazing point the residual is not
                // differentiable: Newton may fail there, nothing else may
                Err(ihbm::SolveError::Newton(
                    ihbm::NewtonError::NotConverged { .. } | ihbm::NewtonError::Linear { .. },
                )) => {}
                Err(e) => panic!("{:?} at Omega = {}: unexpected error kind: {e}", ev.kind, ev.omega),
            }
        }
        if ev.kind == EventKind::Grazing {
            grazing += 1;
            // RK45 from the grazing orbit: a stable one stays on it, touching the surface
            let hb = solve_from(&p, ev.omega, Some(&ev.coeffs), &SolveOptions::default()).unwrap();
            if hb.floquet.stable {
                let st = steady_state(&p, ev.omega, hb.solution.state_at(0.0), &SteadyOptions::default()).unwrap();
                assert!((st.x_min - hb.solution.x_min()).abs() < 1e-5, "{} vs {}", st.x_min, hb.solution.x_min());
            }
        } else {
            folds += 1;
        }
    }
    assert!(grazing >= 4 && folds >= 4, "baseline events in 0.6..1.2: {grazing} grazing, {folds} folds");
    // every event solves from its own coefficients (a fold is a solution even though J is
    // singular there), and the grazing ones from the nearby guess too
    assert!(verified > 2 * grazing + folds - 1, "verified {verified} of {}", 2 * (grazing + folds));
}
