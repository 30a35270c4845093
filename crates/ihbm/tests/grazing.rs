//! Grazing curves by two-parameter continuation against one-parameter events.

mod common;

use ihbm::grazing::GrazingSystem;
use ihbm::plane::trace_event;
use ihbm::{frequency_response, ContinuationOptions, CurveOptions, EventKind, GearParams, Parameter};

fn curve(mu: f64) -> ihbm::Curve {
    frequency_response(&GearParams { mu, ..GearParams::baseline() }, 0.6, 1.2, &CurveOptions::default()).unwrap()
}

#[test]
fn grazing_curve_meets_the_row_events() {
    let c0 = curve(0.2);
    for target in [0.12, 0.3] {
        let c1 = curve(target);
        for ev in c0.events.iter().filter(|e| e.kind == EventKind::Grazing) {
            let pts =
                trace_event(&GearParams::baseline(), Parameter::Mu, 0.2, ev, 1, target, ContinuationOptions::default())
                    .unwrap();
            let last = pts.last().unwrap();
            assert!((last.p - target).abs() < 1e-12, "curve must reach mu = {target}: {last:?}");
            // the same boundary at the target row, located by the one-parameter continuation
            let nearest = c1
                .events
                .iter()
                .filter(|e| e.kind == EventKind::Grazing && e.detail == ev.detail)
                .map(|e| e.omega)
                .min_by(|a, b| (a - last.omega).abs().total_cmp(&(b - last.omega).abs()))
                .unwrap();
            assert!(
                (nearest - last.omega).abs() < 1e-6,
                "{} at mu {target}: curve {} vs row event {nearest}",
                ev.detail,
                last.omega
            );
        }
    }
}

#[test]
fn extended_jacobian_matches_finite_differences() {
    let c = curve(0.2);
    let ev = c.events.iter().find(|e| e.kind == EventKind::Grazing).unwrap();
    let n = (ev.coeffs.len() - 1) / 2;
    let mut sys = GrazingSystem::new(
        GearParams::baseline(),
        n,
        1,
        Parameter::Mu,
        if ev.detail == "x_min = -b" { -1.0 } else { 1.0 },
    )
    .unwrap();
    // exactly at grazing the residual is not differentiable (a contact interval is
    // born with width ~sqrt(h)); check the formulas a little away from it
    let mut y = ev.coeffs.clone();
    y[0] += 0.02;
    y.push(1.3);
    y.push(ev.omega);
    common::assert_derivatives_match_differences(&mut sys, &y, 0.2, 1e-6, 1e-6);
}
