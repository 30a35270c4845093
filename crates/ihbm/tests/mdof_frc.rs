//! Curves of the generic model: the spur pair's curve and events through the
//! generic path equal the spur tracer's; a Neimark-Sacker point of a 2-DOF
//! model is located where a complex pair of multipliers crosses the unit circle.

use gearmodel::reference::idler_2dof_light;
use ihbm::frc::CurveOptions;
use ihbm::mdof_frc::{neimark_sacker_test, trace_model, ModelEventKind};
use ihbm::{trace, EventKind, GearParams, ModelParam, Parameter};

#[test]
fn spur_pair_curve_through_the_generic_path_has_the_spur_tracers_events() {
    let p = GearParams::baseline();
    let opts = CurveOptions::default();
    let old = trace(&p, Parameter::Omega, f64::NAN, 0.2, 2.0, None, &opts).unwrap();
    let new = trace_model(&p.to_model(), ModelParam::Omega, f64::NAN, 0.2, 2.0, None, &opts).unwrap();
    assert_eq!(old.points.len(), new.points.len(), "same steps");
    for (a, b) in old.points.iter().zip(&new.points) {
        assert!((a.lambda - b.lambda).abs() < 1e-9, "{} vs {}", a.lambda, b.lambda);
        assert!((a.x_max - b.elements[0].u_max).abs() < 1e-9);
        assert_eq!(a.stable, b.stable, "stability at {}", a.lambda);
    }
    let kind = |k: EventKind| match k {
        EventKind::Fold => ModelEventKind::Fold,
        EventKind::PeriodDoubling => ModelEventKind::PeriodDoubling,
        EventKind::Grazing => ModelEventKind::Grazing,
    };
    assert!(old.events.len() >= 8, "the baseline curve has folds, a period doubling and grazings");
    assert_eq!(old.events.len(), new.events.len());
    for (a, b) in old.events.iter().zip(&new.events) {
        assert_eq!(kind(a.kind), b.kind);
        assert_eq!(a.detail.replace('x', "u"), b.detail);
        assert!((a.omega - b.point.omega).abs() < 1e-9, "{:?} at {} vs {}", a.kind, a.omega, b.point.omega);
    }
    assert!(new.events.iter().all(|e| e.kind != ModelEventKind::NeimarkSacker), "one coordinate has no torus");
}

#[test]
fn neimark_sacker_points_bound_the_combination_resonance() {
    let model = idler_2dof_light(std::f64::consts::FRAC_PI_2);
    let opts = CurveOptions { harmonics: 16, ..Default::default() };
    let c = trace_model(&model, ModelParam::Omega, f64::NAN, 2.3, 3.2, None, &opts).unwrap();
    let ns: Vec<_> = c.events.iter().filter(|e| e.kind == ModelEventKind::NeimarkSacker).collect();
    assert_eq!(ns.len(), 2, "entry and exit of the instability region: {:?}", c.events);
    let sum = 1.0 + 3f64.sqrt();
    assert!(ns[0].point.omega < sum && sum < ns[1].point.omega, "the region contains omega_1 + omega_2 = {sum}");
    for e in &ns {
        let m = &e.point.multipliers;
        // the critical pair is complex, on the unit circle, and not at +-1
        assert!((m[0].0.hypot(m[0].1) - 1.0).abs() < 1e-6, "{m:?}");
        assert!(m[0].1.abs() > 0.1 && (m[0].0 - m[1].0).abs() < 1e-12 && (m[0].1 + m[1].1).abs() < 1e-12);
        assert!(neimark_sacker_test(m).abs() < 1e-5);
    }
    // unstable strictly between the two points, stable outside
    for p in &c.points {
        let inside = p.omega > ns[0].point.omega + 1e-6 && p.omega < ns[1].point.omega - 1e-6;
        let outside = p.omega < ns[0].point.omega - 1e-6 || p.omega > ns[1].point.omega + 1e-6;
        if inside {
            assert!(!p.stable, "omega {}", p.omega);
        } else if outside {
            assert!(p.stable, "omega {}", p.omega);
        }
    }
    // in phase the parametric terms are proportional to the stiffness: modes decouple, no combination resonance
    let c0 = trace_model(&idler_2dof_light(0.0), ModelParam::Omega, f64::NAN, 2.3, 3.2, None, &opts).unwrap();
    assert!(c0.events.iter().all(|e| e.kind != ModelEventKind::NeimarkSacker), "{:?}", c0.events);
}

/// Along a continuation in an element's gap, each point's regime is that of
/// its own gap: at Omega = 1 the spur pair's mesh loses contact on one side
/// for small backlash and both for large (and the two regimes occur on the curve).
#[test]
fn regimes_along_a_gap_continuation_use_each_points_gap() {
    use ihbm::mdof::ElementRegime;
    let model = GearParams::baseline().to_model();
    let gap = ModelParam::parse("mesh.gap", &model).unwrap();
    let opts = CurveOptions { harmonics: 11, ..Default::default() };
    let c = trace_model(&model, gap, 1.0, 0.05, 3.0, None, &opts).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for p in &c.points {
        let e = &p.elements[0];
        assert_eq!(e.regime, ElementRegime::classify(e.u_max, e.u_min, p.lambda), "gap {}", p.lambda);
        seen.insert(e.regime.as_str());
    }
    assert!(seen.len() >= 2, "one regime along the whole curve: {seen:?}");
}

/// A continuation in the mesh gap from 0 (a linear spring) leaves 0 along the
/// derivative from above, watches the opening gap for grazing and reaches the
/// end of the range (it stopped at its first step, and a pipelined curve read
/// with a monitor of the system's end state, whose gaps differed from the
/// start's, panicked); pipelined and sequential curves agree.
#[test]
fn a_gap_continuation_from_zero_opens_the_gap() {
    let mut model = GearParams::baseline().to_model();
    model.elements[0].gap = 0.0;
    let gap = ModelParam::parse("mesh.gap", &model).unwrap();
    let curve = |threads| {
        let opts = CurveOptions { harmonics: 9, monitor_threads: Some(threads), ..Default::default() };
        trace_model(&model, gap, 1.0, 0.0, 0.6, None, &opts).unwrap()
    };
    let (sequential, pipelined) = (curve(0), curve(1));
    assert_eq!(sequential.stop, ihbm::StopReason::RangeEnd, "{} points", sequential.points.len());
    assert!(sequential.points.len() > 20);
    assert_eq!(sequential.points.len(), pipelined.points.len());
    for (p, q) in sequential.points.iter().zip(&pipelined.points) {
        let moved = p.coeffs.iter().zip(&q.coeffs).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(moved < 1e-12 && p.multipliers.len() == q.multipliers.len(), "at gap {}", p.lambda);
        for (m, w) in p.multipliers.iter().zip(&q.multipliers) {
            assert!((m.0 - w.0).abs() + (m.1 - w.1).abs() < 1e-9, "at gap {}", p.lambda);
        }
        assert_eq!(p.elements[0].regime, q.elements[0].regime);
    }
    let kinds =
        |c: &ihbm::mdof_frc::ModelCurve| c.events.iter().map(|e| (e.kind, e.detail.clone())).collect::<Vec<_>>();
    assert_eq!(kinds(&sequential), kinds(&pipelined));
    let grazing = sequential.events.iter().find(|e| e.kind == ModelEventKind::Grazing).expect("the gap grazes");
    assert_eq!(grazing.element.as_deref(), Some("mesh"));
    let b = grazing.point.lambda;
    assert!(
        (grazing.point.elements[0].u_min + b).abs() < 1e-9,
        "u_min = -b at the event: {:?}",
        grazing.point.elements[0]
    );
}

/// At a gap of 0 the derivative in the gap is the one from above: a forward
/// difference over 1e-7 agrees with it (at 0 the element is a linear spring;
/// its derivative was 0, and a continuation from 0 could not leave it).
#[test]
fn the_gap_derivative_at_zero_is_the_one_from_above() {
    use ihbm::HbSystem;
    let mut model = GearParams::baseline().to_model();
    model.elements[0].gap = 0.0;
    let gap = ModelParam::parse("mesh.gap", &model).unwrap();
    let mut sys = ihbm::ModelHb::new(model, 9, 1).unwrap();
    sys.set_parameter(gap, 1.0);
    let a = sys.linear_guess(1.0).unwrap();
    let n = sys.dim();
    let (mut r0, mut r1, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    sys.evaluate(&a, 0.0, &mut r0, None, Some(&mut d)).unwrap();
    let h = 1e-7;
    sys.evaluate(&a, h, &mut r1, None, None).unwrap();
    let scale = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 1.0, "the derivative from above is not small: {scale}");
    for ((x0, x1), di) in r0.iter().zip(&r1).zip(&d) {
        assert!(((x1 - x0) / h - di).abs() < 1e-5 * scale, "{} vs {di}", (x1 - x0) / h);
    }
}
