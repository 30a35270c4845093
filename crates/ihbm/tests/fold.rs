//! Fold curves by two-parameter continuation against one-parameter folds.

mod common;

use ihbm::fold;
use ihbm::plane::trace_event;
use ihbm::{frequency_response, ContinuationOptions, CurveOptions, EventKind, GearHb, GearParams, HbSystem, Parameter};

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

/// The null vectors the fold system hands out are those of `J` at its last
/// evaluation: at the located fold `J v = 0` and `J^T w = 0`, off it not.
#[test]
fn null_vectors_annihilate_the_jacobian_at_the_fold() {
    let c = curve(0.2);
    let (mut sys, y) = fold::start(&GearParams::baseline(), Parameter::Mu, 0.2, folds(&c)[0], 1).unwrap();
    let dim = sys.dim() - 1;
    let norm = |x: &[f64]| x.iter().map(|t| t * t).sum::<f64>().sqrt();
    // |J v| / (|J| |v|) and |J^T w| / (|J| |w|) at (a, Omega) = y
    let mut residuals = |y: &[f64]| {
        let mut r = vec![0.0; dim + 1];
        sys.evaluate(y, 0.2, &mut r, None, None).unwrap();
        let (v, w) = sys.null_vectors();
        let mut hb = GearHb::new(GearParams::baseline(), (dim - 1) / 2, 1).unwrap();
        hb.set_parameter(Parameter::Omega, y[dim]);
        let (mut r0, mut jac) = (vec![0.0; dim], vec![0.0; dim * dim]);
        hb.evaluate(&y[..dim], y[dim], &mut r0, Some(&mut jac), None).unwrap();
        // column-major: J[i][k] = jac[k * dim + i]
        let jv: Vec<f64> = (0..dim).map(|i| (0..dim).map(|k| jac[k * dim + i] * v[k]).sum()).collect();
        let jtw: Vec<f64> = (0..dim).map(|k| (0..dim).map(|i| jac[k * dim + i] * w[i]).sum()).collect();
        let jn = norm(&jac);
        (norm(&jv) / (jn * norm(v)), norm(&jtw) / (jn * norm(w)))
    };
    let (right, left) = residuals(&y);
    assert!(right < 1e-7 && left < 1e-7, "at the fold: |Jv| {right:e}, |J^T w| {left:e}");
    let mut off = y.clone();
    off[dim] += 0.01;
    let (right_off, left_off) = residuals(&off);
    assert!(right_off > 1e3 * right && left_off > 1e3 * left, "off the fold: {right_off:e}, {left_off:e}");
}

/// At mean load f0 = 2 the curve from Omega 0.2 to 2.0 has two hysteresis
/// loops, folds at 0.8356, 0.8952, 0.9388 and 0.9491; it starts and ends
/// rising in Omega, so it turns an even number of times. With steps of 0.01
/// a point lands where `d lambda / ds` is 6e-7 next to the fold at 0.9491:
/// a fold that close to a point is still a fold, not the rounding noise of
/// a vertical family. Every step length finds all four at the same
/// frequencies.
#[test]
fn a_fold_next_to_a_point_is_kept() {
    let params = GearParams { f0: 2.0, ..GearParams::baseline() };
    let mut reference: Option<Vec<f64>> = None;
    for ds_max in [0.1, 0.05, 0.01] {
        let mut opts = CurveOptions::default();
        opts.continuation.ds_max = ds_max;
        let c = frequency_response(&params, 0.2, 2.0, &opts).unwrap();
        let mut at: Vec<f64> = folds(&c).iter().map(|e| e.omega).collect();
        at.sort_by(f64::total_cmp);
        assert_eq!(at.len(), 4, "ds_max {ds_max}: folds at {at:?}");
        if let Some(r) = &reference {
            let moved = r.iter().zip(&at).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(moved < 1e-9, "ds_max {ds_max}: folds at {at:?}, at 0.1 {r:?}");
        }
        reference.get_or_insert(at);
    }
}
