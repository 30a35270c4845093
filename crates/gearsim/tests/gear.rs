//! The gear simulation against itself (the comparisons with IHBM are in
//! `crates/validate/tests/gearsim_vs_ihbm.rs`: this crate does not link IHBM).

use gearmodel::GearParams;
use gearsim::periodic::{shoot, steady_state, ShootingOptions, SteadyOptions};
use gearsim::sim::{GearSim, SimOptions};
use gearsim::sweep::sweep;
use gearsim::GearOde;
use std::f64::consts::TAU;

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
    // the orbit from the transient's end state (any guess in its basin)
    let st = steady_state(&p, omega, [p.backlash + p.f0, 0.0], &SteadyOptions::default()).unwrap();
    let orbit = shoot(&p, omega, 1, st.y, &ShootingOptions::default()).unwrap();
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

#[test]
fn bad_inputs_are_errors() {
    let p = GearParams::baseline();
    assert!(GearSim::new(GearOde::new(p.clone(), -1.0), SimOptions::default()).is_err());
    assert!(GearSim::new(GearOde::new(GearParams { backlash: 0.0, ..p.clone() }, 1.0), SimOptions::default()).is_err());
    let so = SteadyOptions { max_periods: 3, ..Default::default() };
    assert!(matches!(steady_state(&p, 1.0, [1.9, 0.0], &so), Err(gearsim::PeriodicError::NotPeriodic { .. })));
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
