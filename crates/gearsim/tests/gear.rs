//! The gear simulation against IHBM and against itself.

use gearsim::periodic::{shoot, steady_state, ShootingOptions, SteadyOptions};
use gearsim::sim::{GearSim, SimOptions};
use gearsim::sweep::sweep;
use gearsim::GearOde;
use ihbm::{solve_point, GearParams, SolveOptions};
use std::f64::consts::TAU;

fn ihbm64(omega: f64) -> ihbm::PointResult {
    solve_point(&GearParams::baseline(), omega, &SolveOptions { harmonics: 64, ..Default::default() }).unwrap()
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

/// Long transient integration from the static equilibrium lands on the shooting orbit.
#[test]
fn steady_state_agrees_with_shooting_at_a_stable_point() {
    let p = GearParams::baseline();
    let omega = 1.0;
    let st = steady_state(&p, omega, [p.backlash + p.f0, 0.0], &SteadyOptions::default()).unwrap();
    assert_eq!(st.order, 1);
    let s = shoot(&p, omega, 1, st.y, &ShootingOptions::default()).unwrap();
    assert!((st.x_max - s.x_max).abs() < 1e-7 && (st.x_min - s.x_min).abs() < 1e-7, "{st:?} vs {s:?}");
}

/// With event restarts x_max/x_min over one orbit period converge with rtol;
/// without them they lag by one to two orders of magnitude at every tolerance.
#[test]
fn event_restarts_make_extrema_converge() {
    let p = GearParams::baseline();
    let omega = 1.0;
    let hb = ihbm64(omega);
    let orbit = shoot(&p, omega, 1, hb.solution.state_at(0.0), &ShootingOptions::default()).unwrap();
    let mut errs = [[0.0f64; 2]; 4];
    for (i, tol) in [1e-6, 1e-8, 1e-10, 1e-12].into_iter().enumerate() {
        for (j, restart) in [true, false].into_iter().enumerate() {
            let so = SimOptions { rtol: tol, atol: tol, restart_at_switch: restart, ..Default::default() };
            let mut sim = GearSim::new(GearOde::new(p.clone(), omega), so).unwrap();
            let r = sim.run(0.0, &orbit.y0, TAU / omega, 0.0, &[]).unwrap();
            errs[i][j] = (r.x_max - orbit.x_max).abs().max((r.x_min - orbit.x_min).abs());
        }
    }
    // restart: error within a small factor of the tolerance, at every tolerance
    for (i, tol) in [1e-6, 1e-8, 1e-10, 1e-12].into_iter().enumerate() {
        assert!(errs[i][0] < 30.0 * tol, "restart at tol {tol}: {:?}", errs);
    }
    // without restarts the error is clearly worse at the tight end
    assert!(errs[3][1] > 5.0 * errs[3][0], "{errs:?}");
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

#[test]
fn bad_inputs_are_errors() {
    let p = GearParams::baseline();
    assert!(GearSim::new(GearOde::new(p.clone(), -1.0), SimOptions::default()).is_err());
    assert!(GearSim::new(GearOde::new(GearParams { backlash: 0.0, ..p.clone() }, 1.0), SimOptions::default()).is_err());
    let so = SteadyOptions { max_periods: 3, ..Default::default() };
    assert!(matches!(steady_state(&p, 1.0, [1.9, 0.0], &so), Err(gearsim::PeriodicError::NotPeriodic { .. })));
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

/// A frequency without a periodic orbit inside the period budget still gives a
/// finite envelope and the state to continue from (no NaN in sweep output).
#[test]
fn non_periodic_sweep_points_are_finite() {
    let p = GearParams::baseline();
    let so = SteadyOptions { max_periods: 5, ..Default::default() };
    let pts = sweep(&p, &[1.0, 0.98], &so).unwrap();
    for q in &pts {
        assert_eq!(q.order, None);
        assert!(q.x_max.is_finite() && q.x_min.is_finite() && q.x_max > q.x_min);
        assert_eq!(q.strobe.len(), 1);
    }
    // the second frequency continued from the first one's end state
    assert!(pts[1].strobe[0] != [p.backlash + p.f0, 0.0]);
}
