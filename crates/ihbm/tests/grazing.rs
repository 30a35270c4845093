//! Grazing curves by two-parameter continuation against one-parameter events.

use ihbm::grazing::{trace_grazing, GrazingSystem};
use ihbm::{frequency_response, ContinuationOptions, CurveOptions, EventKind, GearParams, HbSystem, Parameter};

fn curve(mu: f64) -> ihbm::Curve {
    frequency_response(&GearParams { mu, ..GearParams::baseline() }, 0.6, 1.2, &CurveOptions::default()).unwrap()
}

#[test]
fn grazing_curve_meets_the_row_events() {
    let c0 = curve(0.2);
    for target in [0.12, 0.3] {
        let c1 = curve(target);
        for ev in c0.events.iter().filter(|e| e.kind == EventKind::Grazing) {
            let pts = trace_grazing(
                &GearParams::baseline(),
                Parameter::Mu,
                0.2,
                ev,
                1,
                target,
                ContinuationOptions::default(),
            )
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
    let m = sys.dim();
    let (mut r, mut jac, mut dl) = (vec![0.0; m], vec![0.0; m * m], vec![0.0; m]);
    sys.evaluate(&y, 0.2, &mut r, Some(&mut jac), Some(&mut dl)).unwrap();
    let h = 1e-6;
    let (mut rp, mut rm) = (vec![0.0; m], vec![0.0; m]);
    for j in 0..m {
        let (mut yp, mut ym) = (y.clone(), y.clone());
        yp[j] += h;
        ym[j] -= h;
        sys.evaluate(&yp, 0.2, &mut rp, None, None).unwrap();
        sys.evaluate(&ym, 0.2, &mut rm, None, None).unwrap();
        for i in 0..m {
            let fd = (rp[i] - rm[i]) / (2.0 * h);
            assert!((fd - jac[j * m + i]).abs() < 1e-6 * (1.0 + fd.abs()), "J[{i},{j}] {} vs {fd}", jac[j * m + i]);
        }
    }
    sys.evaluate(&y, 0.2 + h, &mut rp, None, None).unwrap();
    sys.evaluate(&y, 0.2 - h, &mut rm, None, None).unwrap();
    for i in 0..m {
        let fd = (rp[i] - rm[i]) / (2.0 * h);
        assert!((fd - dl[i]).abs() < 1e-6 * (1.0 + fd.abs()), "dR/dmu[{i}] {} vs {fd}", dl[i]);
    }
}
