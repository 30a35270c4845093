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
                Err(e) => assert!(!e.to_string().is_empty()),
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
