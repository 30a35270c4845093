//! Random parameter sets in physical ranges: IHBM and RK45 either give a
//! verified finite answer or a typed error; never a panic or a NaN.

use gearsim::periodic::{steady_state, SteadyOptions};
use ihbm::{solve_point, GearParams, SolveOptions};
use proptest::prelude::*;

fn params() -> impl Strategy<Value = (GearParams, f64)> {
    (0.0f64..0.3, 0.0f64..1.0, 0.0f64..3.0, prop::collection::vec(0.0f64..0.2, 0..4), 0.1f64..5.0, 0.1f64..3.0)
        .prop_map(|(eps, mu, f0, ste, backlash, omega)| (GearParams { eps, mu, f0, ste, backlash }, omega))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn ihbm_succeeds_verified_or_fails_typed((p, omega) in params()) {
        match solve_point(&p, omega, &SolveOptions::default()) {
            Ok(r) => {
                let s = &r.solution;
                prop_assert!(s.report.final_residual < 1e-10);
                prop_assert!(s.coeffs.iter().all(|c| c.is_finite()));
                prop_assert!(s.x_max().is_finite() && s.x_min().is_finite() && s.x_max() >= s.x_min());
                prop_assert!(r.floquet.spectral_radius.is_finite());
                // the mean-load identity: x_max >= b + f0 / (1 + 2 eps) for any periodic response
                prop_assert!(s.x_max() >= p.backlash + p.f0 / (1.0 + 2.0 * p.eps) - 1e-6);
                prop_assert!(r.floquet.liouville_error < 1e-9);
            }
            Err(e) => {
                // typed, with a message
                prop_assert!(!e.to_string().is_empty());
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn rk45_steady_state_succeeds_or_reports((p, omega) in params()) {
        let opts = SteadyOptions { max_periods: 300, ..Default::default() };
        match steady_state(&p, omega, [p.backlash + p.f0, 0.0], &opts) {
            Ok(s) => {
                prop_assert!(s.x_max.is_finite() && s.x_min.is_finite());
                prop_assert!(s.order >= 1 && s.order <= opts.max_order);
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}
