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

/// The curve of a pipelined run is read with the layout of tests and payload
/// its monitors had: that of the start. Traced from a mesh gap of 0 (a linear
/// spring, no gap tests) upwards, the system's last evaluation has a gap, and
/// a monitor built from it would read the points at other offsets (this
/// panicked); pipelined and sequential curves are equal.
#[test]
fn a_gap_continuation_from_zero_reads_its_points_with_the_starts_layout() {
    let mut model = GearParams::baseline().to_model();
    model.elements[0].gap = 0.0;
    let gap = ModelParam::parse("mesh.gap", &model).unwrap();
    let curve = |threads| {
        let opts = CurveOptions { harmonics: 9, monitor_threads: Some(threads), ..Default::default() };
        trace_model(&model, gap, 1.0, 0.0, 0.6, None, &opts).unwrap()
    };
    let (sequential, pipelined) = (curve(0), curve(1));
    assert!(!sequential.points.is_empty());
    assert_eq!(sequential, pipelined);
}
