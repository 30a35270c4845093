//! Random parameter sets in physical ranges: RK45 gives a verified finite
//! answer in at least a stated fraction of the cases of each damping region,
//! and otherwise only the error that region explains; never a panic or a NaN.
//! The sample comes from a fixed seed, so the rates are reproducible and a
//! bound that fails means the integrator changed. (The IHBM half of these
//! runs is in `crates/validate/tests/gearsim_vs_ihbm.rs`.)

use gearmodel::GearParams;
use gearsim::periodic::{steady_state, PeriodicError, SteadyOptions};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;

fn params() -> impl Strategy<Value = (GearParams, f64)> {
    (0.0f64..0.3, 0.0f64..1.0, 0.0f64..3.0, prop::collection::vec(0.0f64..0.2, 0..4), 0.1f64..5.0, 0.1f64..3.0)
        .prop_map(|(eps, mu, f0, ste, backlash, omega)| (GearParams { eps, mu, f0, ste, backlash }, omega))
}

/// `n` parameter sets from proptest's fixed-seed runner.
fn sample(n: usize) -> Vec<(GearParams, f64)> {
    let mut runner = TestRunner::deterministic();
    let s = params();
    (0..n).map(|_| s.new_tree(&mut runner).expect("the strategy always generates").current()).collect()
}

/// RK45 from the static equilibrium within 300 forcing periods. The transient
/// decays like exp(-eps mu t), so the share of verified orbits is set by the
/// damping 2 eps mu. Measured on this sample: 22 of 153 below 0.02, 102 of 168
/// in 0.02 .. 0.06, 651 of 679 above; the bounds sit a little below.
#[test]
fn rk45_steady_state_verified_in_each_damping_region() {
    // (upper end of the damping region, least share verified)
    let regions = [(0.02, 0.10), (0.06, 0.55), (f64::INFINITY, 0.93)];
    let (mut cases, mut verified) = ([0usize; 3], [0usize; 3]);
    let opts = SteadyOptions { max_periods: 300, ..Default::default() };
    for (p, omega) in sample(1000) {
        let k = regions.iter().position(|&(hi, _)| p.damping() < hi).expect("the last region is unbounded");
        cases[k] += 1;
        match steady_state(&p, omega, [p.backlash + p.f0, 0.0], &opts) {
            Ok(s) => {
                assert!(s.x_max.is_finite() && s.x_min.is_finite() && s.x_max >= s.x_min);
                assert!(s.order >= 1 && s.order <= opts.max_order);
                // verified periodic: `order` more forcing periods return to the final state
                let period = 2.0 * std::f64::consts::PI / omega;
                let mut sim = gearsim::GearSim::new(gearsim::GearOde::new(p.clone(), omega), opts.sim).unwrap();
                let t0 = s.periods_integrated as f64 * period;
                let r = sim.run(t0, &s.y, t0 + s.order as f64 * period, f64::INFINITY, &[]).unwrap();
                let gap = (r.y[0] - s.y[0]).abs().max((r.y[1] - s.y[1]).abs());
                assert!(gap < 10.0 * opts.tol * (1.0 + s.y[0].abs() + s.y[1].abs()), "return gap {gap}");
                verified[k] += 1;
            }
            // Acceptable: a lightly damped transient outlasts 300 periods, and with
            // more damping the attractor itself may be non-periodic (an impacting
            // chaotic band) or of a period above max_order; the envelope it reports
            // is finite. An integration error is never acceptable for these inputs.
            Err(PeriodicError::NotPeriodic { last_change, x_max, x_min, .. }) => {
                assert!(last_change.is_finite() && x_max.is_finite() && x_min.is_finite() && x_max >= x_min);
            }
            Err(e) => panic!("{p:?}, Omega = {omega}: unexpected error kind: {e}"),
        }
    }
    for (k, &(hi, least)) in regions.iter().enumerate() {
        let share = verified[k] as f64 / cases[k] as f64;
        eprintln!("damping < {hi}: {} of {} verified ({share:.3})", verified[k], cases[k]);
        assert!(cases[k] >= 100, "damping < {hi}: only {} cases", cases[k]);
        assert!(share >= least, "damping < {hi}: {share:.3} verified, at least {least} expected");
    }
}
