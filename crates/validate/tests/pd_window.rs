//! Period doublings checked in the time domain. A window narrower than one
//! continuation step: the baseline pair with damping `mu = 0.5` has its
//! multiplier past -1 only for Omega in about 1.9986 .. 1.9995, a window
//! inside one step of the default curve (docs/theory.md 4.1.4, pairs of
//! zeros within a step). The curve must report both period doublings where
//! Newton shooting (gearsim, independent of the harmonic balance) puts the
//! multiplier at -1, and the branch switched there must be the stable
//! period-2 response that RK45 settles on. And the baseline's own period
//! doubling lies where shooting puts it, to 1e-9.

use gearsim::periodic::{shoot, steady_state, ShootingOptions, SteadyOptions};
use ihbm::{CurveEvent, CurveOptions, EventKind, GearParams};

fn damped() -> GearParams {
    GearParams { mu: 0.5, ..GearParams::baseline() }
}

/// The state `(x, x')` at `t = 0` of an orbit with coefficients `[a0, a.., b..]`
/// in slow time `Omega t / nu`.
fn state_at_zero(coeffs: &[f64], omega: f64, nu: usize) -> [f64; 2] {
    let n = (coeffs.len() - 1) / 2;
    let w = omega / nu as f64;
    let x = coeffs[0] + coeffs[1..=n].iter().sum::<f64>();
    let v = (1..=n).map(|k| k as f64 * w * coeffs[n + k]).sum();
    [x, v]
}

/// The real Floquet multiplier nearest -1 of the period-1 orbit at `omega`,
/// by shooting from the state `y0`, plus one.
fn shot_pd_test(p: &GearParams, omega: f64, y0: [f64; 2]) -> f64 {
    let s = shoot(p, omega, 1, y0, &ShootingOptions::default()).expect("shooting");
    let real = s.multipliers.iter().filter(|m| m.1 == 0.0).map(|m| m.0).fold(f64::INFINITY, f64::min);
    assert!(real.is_finite(), "no real multiplier at Omega {omega}: {:?}", s.multipliers);
    real + 1.0
}

/// The zero of the shot test between `lo` and `hi`, by bisection.
fn shot_zero(p: &GearParams, mut lo: f64, mut hi: f64, y0: [f64; 2]) -> f64 {
    let f_lo = shot_pd_test(p, lo, y0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if shot_pd_test(p, mid, y0) * f_lo > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn a_period_doubling_window_inside_one_step_is_found_and_confirmed_by_shooting() {
    let curve = ihbm::frequency_response(&damped(), 0.2, 2.0, &CurveOptions::default()).expect("curve");
    let pds: Vec<&CurveEvent> = curve.events.iter().filter(|e| e.kind == EventKind::PeriodDoubling).collect();
    assert_eq!(pds.len(), 2, "{:?}", curve.events.iter().map(|e| (e.kind, e.omega)).collect::<Vec<_>>());
    let (lo, hi) = (pds[0].omega.min(pds[1].omega), pds[0].omega.max(pds[1].omega));
    assert!(hi - lo < 1e-3, "window {lo} .. {hi}");
    // no curve point inside: both crossings lie within one step
    assert!(!curve.points.iter().any(|p| p.omega > lo && p.omega < hi), "a point inside {lo} .. {hi}");
    let y0 = state_at_zero(&pds[0].coeffs, pds[0].omega, 1);
    // shooting: past -1 inside the window, not outside it, and -1 at the events
    let p = damped();
    assert!(shot_pd_test(&p, 0.5 * (lo + hi), y0) < -1e-6);
    assert!(shot_pd_test(&p, lo - 5e-4, y0) > 1e-6 && shot_pd_test(&p, hi + 5e-4, y0) > 1e-6);
    for (event, near) in [(lo, lo - 2e-4), (hi, hi + 2e-4)] {
        let zero = shot_zero(&p, near, 0.5 * (lo + hi), y0);
        assert!((zero - event).abs() < 1e-9, "period doubling at {event}, shooting says {zero}");
    }
    // the period-2 branch switched at the window: stable orbits that RK45 settles on
    let p2 =
        ihbm::switch_at_period_doubling(&damped(), pds[0], 1, 0.2, 2.0, &CurveOptions::default()).expect("period 2");
    let stable: Vec<_> = p2.points.iter().filter(|q| q.stable && q.omega < 1.95).collect();
    assert!(stable.len() > 5, "{} stable period-2 points below Omega 1.95", stable.len());
    let q = stable[stable.len() / 2];
    let settled = steady_state(&damped(), q.omega, state_at_zero(&q.coeffs, q.omega, 2), &SteadyOptions::default());
    let settled = settled.expect("steady state");
    assert_eq!(settled.order, 2, "at Omega {}", q.omega);
    assert!((settled.x_max - q.x_max).abs() < 1e-4 && (settled.x_min - q.x_min).abs() < 1e-4, "at Omega {}", q.omega);
}

/// The baseline curve's one period doubling (Omega 1.9538) where shooting
/// puts it, to 1e-9: the default Magnus step alone left it 3.9e-9 off, the
/// polish on the precise monodromy removes that (docs/theory.md 4.1.4).
#[test]
fn the_baseline_period_doubling_is_where_shooting_puts_it() {
    let p = GearParams::baseline();
    let curve = ihbm::frequency_response(&p, 0.2, 2.0, &CurveOptions::default()).expect("curve");
    let pd: Vec<&CurveEvent> = curve.events.iter().filter(|e| e.kind == EventKind::PeriodDoubling).collect();
    assert_eq!(pd.len(), 1);
    let (event, y0) = (pd[0].omega, state_at_zero(&pd[0].coeffs, pd[0].omega, 1));
    let zero = shot_zero(&p, event - 1e-3, event + 1e-3, y0);
    assert!((zero - event).abs() < 1e-9, "period doubling at {event}, shooting says {zero}");
}
