//! Random parameter sets in physical ranges: RK45 either gives a verified
//! finite answer or a typed error; never a panic or a NaN. (The IHBM half of
//! these runs is in `crates/validate/tests/gearsim_vs_ihbm.rs`.)

use gearmodel::GearParams;
use gearsim::periodic::{steady_state, SteadyOptions};
use proptest::prelude::*;

fn params() -> impl Strategy<Value = (GearParams, f64)> {
    (0.0f64..0.3, 0.0f64..1.0, 0.0f64..3.0, prop::collection::vec(0.0f64..0.2, 0..4), 0.1f64..5.0, 0.1f64..3.0)
        .prop_map(|(eps, mu, f0, ste, backlash, omega)| (GearParams { eps, mu, f0, ste, backlash }, omega))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn rk45_steady_state_succeeds_or_reports((p, omega) in params()) {
        let opts = SteadyOptions { max_periods: 300, ..Default::default() };
        match steady_state(&p, omega, [p.backlash + p.f0, 0.0], &opts) {
            Ok(s) => {
                prop_assert!(s.x_max.is_finite() && s.x_min.is_finite() && s.x_max >= s.x_min);
                prop_assert!(s.order >= 1 && s.order <= opts.max_order);
                // verified periodic: `order` more forcing periods return to the final state
                let period = 2.0 * std::f64::consts::PI / omega;
                let mut sim = gearsim::GearSim::new(gearsim::GearOde::new(p.clone(), omega), opts.sim).unwrap();
                let t0 = s.periods_integrated as f64 * period;
                let r = sim.run(t0, &s.y, t0 + s.order as f64 * period, f64::INFINITY, &[]).unwrap();
                let gap = (r.y[0] - s.y[0]).abs().max((r.y[1] - s.y[1]).abs());
                prop_assert!(gap < 10.0 * opts.tol * (1.0 + s.y[0].abs() + s.y[1].abs()), "return gap {}", gap);
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}
