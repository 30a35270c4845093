//! Frequency-response continuation of the baseline: folds, stability, grazing, reversibility.

use ihbm::{frequency_response, trace, Curve, CurveOptions, EventKind, GearParams, Parameter, Regime, StopReason};

fn baseline(from: f64, to: f64, n: usize) -> Curve {
    frequency_response(&GearParams::baseline(), from, to, &CurveOptions { harmonics: n, ..Default::default() }).unwrap()
}

fn kinds(c: &Curve, k: EventKind) -> Vec<f64> {
    c.events.iter().filter(|e| e.kind == k).map(|e| e.omega).collect()
}

#[test]
fn baseline_curve_events_and_reversibility() {
    let up = baseline(0.2, 2.0, 11);
    let down = baseline(2.0, 0.2, 11);
    assert_eq!(up.stop, StopReason::RangeEnd);
    assert_eq!(down.stop, StopReason::RangeEnd);
    // the curve comes back to the far end on the single-valued part
    assert!((up.points.last().unwrap().omega - 2.0).abs() < 1e-12);
    assert!((down.points.last().unwrap().omega - 0.2).abs() < 1e-12);
    // four folds of the primary resonance, four grazings, one period doubling near 2
    assert_eq!(kinds(&up, EventKind::Fold).len(), 4, "{:?}", up.events);
    assert_eq!(kinds(&up, EventKind::Grazing).len(), 4, "{:?}", up.events);
    assert_eq!(kinds(&up, EventKind::PeriodDoubling).len(), 1);
    // same events in reverse order to 1e-8 in Omega
    assert_eq!(up.events.len(), down.events.len());
    for (a, b) in up.events.iter().zip(down.events.iter().rev()) {
        assert_eq!(a.kind, b.kind);
        assert_eq!(a.detail, b.detail);
        assert!((a.omega - b.omega).abs() < 1e-8, "{a:?} vs {b:?}");
    }
    // grazing events sit on the boundary they name
    for e in up.events.iter().filter(|e| e.kind == EventKind::Grazing) {
        let target = if e.detail == "x_min = b" { 1.0 } else { -1.0 };
        assert!((e.x_min - target).abs() < 1e-9, "{e:?}");
    }
    // the mean-load bound holds on every point
    for p in &up.points {
        assert!(p.x_max >= 1.0 + 0.9 / 1.1 - 1e-12);
    }
}

#[test]
fn stability_changes_exactly_at_folds() {
    let c = baseline(0.2, 2.0, 11);
    let folds: Vec<f64> = c.events.iter().filter(|e| e.kind == EventKind::Fold).map(|e| e.omega).collect();
    // walk the points and count stability changes: each fold flips it (primary
    // resonance), the period doubling near 2 flips it once more
    let flips = c.points.windows(2).filter(|w| w[0].stable != w[1].stable).count();
    assert_eq!(flips, folds.len() + 1, "flips {flips}, folds {folds:?}");
    // between the first two folds (the middle branch) every point is unstable with a real multiplier > 1
    // (the curve is stable up to the first fold: its first unstable point is on it)
    let i1 = c.points.iter().position(|p| !p.stable).unwrap();
    let mid = &c.points[i1 + 2];
    assert!(!mid.stable);
    assert!(mid.omega > folds[1] && mid.omega < folds[0], "{} outside the folds {folds:?}", mid.omega);
    assert!(mid.multipliers[0].1 == 0.0 && mid.multipliers[0].0 > 1.0, "{:?}", mid.multipliers);
    // a stable single-valued point
    let p = c.points.iter().find(|p| (p.omega - 1.5).abs() < 0.05).unwrap();
    assert!(p.stable && p.regime == Regime::NoImpact);
}

#[test]
fn n32_curve_has_the_same_event_structure() {
    let c11 = baseline(0.2, 2.0, 11);
    let c32 = baseline(0.2, 2.0, 32);
    assert_eq!(c11.events.len(), c32.events.len());
    for (a, b) in c11.events.iter().zip(&c32.events) {
        assert_eq!((a.kind, &a.detail), (b.kind, &b.detail));
        assert!((a.omega - b.omega).abs() < 5e-3, "{a:?} vs {b:?}");
    }
}

/// The paper's tables 2 and 3 question: which damping or load removes the impacts.
#[test]
fn continuation_in_mu_and_f0_locates_regime_changes() {
    let p = GearParams::baseline();
    let opts = CurveOptions::default();
    let omega = 1.0;
    let mu = trace(&p, Parameter::Mu, omega, 0.2, 2.0, None, &opts).unwrap();
    assert_eq!(mu.stop, StopReason::RangeEnd);
    let first = mu.points.first().unwrap().regime;
    let last = mu.points.last().unwrap().regime;
    assert!(first > last, "more damping must reduce the impact regime: {first:?} -> {last:?}");
    let graze: Vec<_> = mu.events.iter().filter(|e| e.kind == EventKind::Grazing).collect();
    assert!(!graze.is_empty());
    for e in &graze {
        assert!((e.x_min.abs() - 1.0).abs() < 1e-9);
    }
    // Load: at the resonance Omega = 1 the parametric term 2 eps f0 cos(Omega t) drives the
    // response, so more load means larger oscillation; the paper's trend (load removes
    // impacts) holds where the STE drives it, e.g. the 2nd superharmonic Omega = 1/2.
    let at_resonance = trace(&p, Parameter::F0, 1.0, 0.9, 3.0, None, &opts).unwrap();
    assert!(at_resonance.points.last().unwrap().x_min < at_resonance.points[0].x_min);
    let f0 = trace(&p, Parameter::F0, 0.5, 0.2, 1.5, None, &opts).unwrap();
    assert_eq!(f0.stop, StopReason::RangeEnd);
    assert!(f0.points.first().unwrap().regime > f0.points.last().unwrap().regime);
    let g: Vec<_> = f0.events.iter().filter(|e| e.kind == EventKind::Grazing && e.detail == "x_min = b").collect();
    assert_eq!(g.len(), 1);
    assert!((g[0].lambda - 0.8116541487).abs() < 1e-8, "{:?}", g[0]);
}

#[test]
fn bad_ranges_are_errors() {
    let p = GearParams::baseline();
    assert!(frequency_response(&p, 1.0, 1.0, &CurveOptions::default()).is_err());
    assert!(frequency_response(&p, f64::NAN, 1.0, &CurveOptions::default()).is_err());
    assert!(frequency_response(&p, -1.0, 1.0, &CurveOptions::default()).is_err());
}

/// Period doubling near Omega = 2 (principal parametric resonance): switching onto
/// the period-2 branch along the critical Floquet vector gives a genuinely new
/// branch (odd harmonics in the doubled slow time), which loses contact and
/// turns back at a fold well below the period doubling (the hysteresis an RK45
/// sweep down shows).
#[test]
fn branch_switching_at_period_doubling() {
    let p = GearParams::baseline();
    let opts = CurveOptions::default();
    let c = frequency_response(&p, 1.5, 2.4, &opts).unwrap();
    let pds: Vec<_> = c.events.iter().filter(|e| e.kind == EventKind::PeriodDoubling).collect();
    assert_eq!(pds.len(), 2, "entry and exit of the instability tongue");
    // between the two period doublings the period-1 response is unstable
    let mid = c.points.iter().find(|q| q.omega > pds[0].omega + 0.01 && q.omega < pds[1].omega - 0.01).unwrap();
    assert!(!mid.stable && mid.multipliers[0].0 < -1.0, "{:?}", mid.multipliers);
    let b = ihbm::switch_at_period_doubling(&p, pds[0], 1, 1.0, 2.4, &opts).unwrap();
    assert_eq!(b.nu, 2);
    // odd harmonics (true period doubling) are present on the new branch
    let q = &b.points[b.points.len() / 4];
    let odd: f64 = q.harmonic_amplitudes.iter().skip(1).step_by(2).sum();
    assert!(odd > 1e-2, "odd harmonic content {odd}");
    let folds: Vec<_> = b.events.iter().filter(|e| e.kind == EventKind::Fold && e.omega < pds[0].omega - 0.1).collect();
    assert!(!folds.is_empty(), "{:?}", b.events);
    assert!(b.events.iter().any(|e| e.kind == EventKind::Grazing && e.detail == "x_min = -b"));
    assert!(matches!(b.stop, StopReason::RangeEnd | StopReason::NormLimit));
}

/// A trace continued from the progress saved at any point gives exactly the
/// uninterrupted curve (points, stability, events).
#[test]
fn resumed_trace_is_identical() {
    use ihbm::trace_resumable;
    let p = GearParams::baseline();
    let opts = CurveOptions::default();
    let mut saved = Vec::new();
    let whole = trace_resumable(&p, Parameter::Omega, f64::NAN, 0.6, 1.2, None, &opts, None, |pr| {
        if [5, 40, 90].contains(&pr.points.len()) {
            saved.push(pr.clone());
        }
    })
    .unwrap();
    assert_eq!(saved.len(), 3, "the curve has more than 90 points");
    assert!(whole.events.len() >= 6);
    for pr in saved {
        let k = pr.points.len();
        let resumed = trace_resumable(&p, Parameter::Omega, f64::NAN, 0.6, 1.2, None, &opts, Some(pr), |_| {}).unwrap();
        assert!(resumed == whole, "resumed from point {k} differs");
    }
}

/// A continuation in `f0` far from its start is not cut by a norm limit set
/// by the base parameters: the static deflection `b + f0` grows with `f0`.
#[test]
fn continuation_in_the_load_reaches_the_end_of_a_wide_range() {
    let p = ihbm::GearParams::baseline();
    let c = ihbm::trace(&p, ihbm::Parameter::F0, 0.5, 0.9, 80.0, None, &ihbm::CurveOptions::default()).unwrap();
    assert_eq!(c.stop, ihbm::StopReason::RangeEnd, "last f0 {}", c.points.last().unwrap().lambda);
    assert!(c.norm_limit > 20.0 * (1.0 + 0.9 + 1.0), "the limit follows f0 along the curve, not the base f0");
}

/// The amplitude limit is an option: the baseline period-2 branch, cut at the
/// automatic limit near x_max ~ 11.5, goes on beyond x_max = 20 with a larger one.
#[test]
fn the_period_two_branch_follows_a_larger_amplitude_limit() {
    let p = ihbm::GearParams::baseline();
    let opts = ihbm::CurveOptions::default();
    let c = ihbm::frequency_response(&p, 0.2, 2.0, &opts).unwrap();
    let pd = c.events.iter().find(|e| e.kind == ihbm::EventKind::PeriodDoubling).unwrap();
    let auto = ihbm::switch_at_period_doubling(&p, pd, 1, 0.2, 2.0, &opts).unwrap();
    assert_eq!(auto.stop, ihbm::StopReason::NormLimit);
    let wide = ihbm::CurveOptions { amplitude_limit: Some(400.0), ..opts };
    let far = ihbm::switch_at_period_doubling(&p, pd, 1, 0.2, 2.0, &wide).unwrap();
    let reach = |c: &ihbm::Curve| c.points.iter().map(|q| q.x_max).fold(0.0, f64::max);
    assert!(reach(&far) > 20.0 && reach(&far) > reach(&auto) + 5.0, "{} vs {}", reach(&far), reach(&auto));
}
