//! Fold curves by two-parameter continuation against one-parameter folds.

mod common;

use ihbm::fold;
use ihbm::plane::trace_event;
use ihbm::{frequency_response, ContinuationOptions, CurveOptions, EventKind, GearParams, HbSystem, Parameter};

fn curve(mu: f64) -> ihbm::Curve {
    frequency_response(&GearParams { mu, ..GearParams::baseline() }, 0.6, 1.2, &CurveOptions::default()).unwrap()
}

fn folds(c: &ihbm::Curve) -> Vec<&ihbm::CurveEvent> {
    c.events.iter().filter(|e| e.kind == EventKind::Fold).collect()
}

#[test]
fn fold_curve_meets_the_row_folds() {
    let c0 = curve(0.2);
    assert!(folds(&c0).len() >= 2, "baseline has folds");
    for target in [0.15, 0.26] {
        let c1 = curve(target);
        for ev in folds(&c0) {
            let pts =
                trace_event(&GearParams::baseline(), Parameter::Mu, 0.2, ev, 1, target, ContinuationOptions::default())
                    .unwrap();
            let last = pts.last().unwrap();
            if (last.p - target).abs() > 1e-12 {
                // a fold curve may end (at a cusp turning back, or at grazing); it must then
                // still be a fold of the row it stopped at
                let c = curve(last.p);
                let nearest = folds(&c).iter().map(|e| (e.omega - last.omega).abs()).fold(f64::INFINITY, f64::min);
                assert!(
                    nearest < 1e-6,
                    "{} ended at mu {} Omega {} off every fold ({nearest})",
                    ev.detail,
                    last.p,
                    last.omega
                );
                continue;
            }
            let nearest = folds(&c1).iter().map(|e| (e.omega - last.omega).abs()).fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 1e-6,
                "{} at mu {target}: curve {} off the row folds by {nearest}",
                ev.detail,
                last.omega
            );
        }
    }
}

#[test]
fn fold_test_function_vanishes_on_the_row_fold_and_jacobian_matches_differences() {
    let c = curve(0.2);
    let ev = folds(&c)[0];
    let (mut sys, y) = fold::start(&GearParams::baseline(), Parameter::Mu, 0.2, ev, 1).unwrap();
    let m = sys.dim();
    let mut r = vec![0.0; m];
    sys.evaluate(&y, 0.2, &mut r, None, None).unwrap();
    // the located one-parameter fold is singular to the event tolerance: g is small there
    // and of order one a little away from it
    let g_fold = r[m - 1].abs();
    let mut y_off = y.clone();
    y_off[m - 1] += 0.01;
    sys.evaluate(&y_off, 0.2, &mut r, None, None).unwrap();
    assert!(g_fold < 1e-6 * r[m - 1].abs().max(1e-3), "g at the fold {g_fold}, off it {}", r[m - 1]);
    // Jacobian and dR/dmu of the extended system against central differences at a
    // point off the fold (the borders stay fixed between the evaluations)
    let mut y1 = y.clone();
    y1[0] += 0.003;
    y1[m - 1] += 0.002;
    common::assert_derivatives_match_differences(&mut sys, &y1, 0.2, 1e-6, 1e-5);
}
