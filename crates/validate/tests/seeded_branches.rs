//! IHBM branches seeded from RK45 sweep attractors (`validate::seed`): at the
//! baseline the sweep down reaches a period-2 attractor over Omega 1.55 .. 2.0
//! that is born beyond the range (near 2.045), on no branch the continuation
//! and its period-doubling switch trace. Seeded from the sweep, every periodic
//! sweep point then lies on a traced branch, and the seeded branch starts on
//! the sweep's orbit.

use gearmodel::GearParams;
use gearsim::sweep::sweep_from;
use gearsim::SteadyOptions;
use ihbm::frc::{frequency_response, switch_at_period_doubling, CurveOptions};
use ihbm::{Curve, EventKind};
use validate::seed::{on_branch, seed_branches};

#[test]
fn the_sweep_down_period_2_attractor_gets_its_branch() {
    let p = GearParams::baseline();
    let (lo, hi) = (1.4, 2.0);
    let co = CurveOptions::default();
    let curve = frequency_response(&p, lo, hi, &co).unwrap();
    let pd = curve.events.iter().find(|e| e.kind == EventKind::PeriodDoubling).unwrap();
    let b2 = switch_at_period_doubling(&p, pd, 1, lo, hi, &co).unwrap();
    let omegas: Vec<f64> = (0..13).map(|k| hi - (hi - lo) * k as f64 / 12.0).collect();
    let so = SteadyOptions {
        sim: gearsim::SimOptions { rtol: 1e-9, atol: 1e-11, ..Default::default() },
        tol: 1e-7,
        ..Default::default()
    };
    let down = sweep_from(&p, &omegas, [p.backlash + p.f0, 0.0], &so, |_, _| {}).unwrap();
    let traced: Vec<&Curve> = vec![&curve, &b2];
    let orphans: Vec<_> =
        down.iter().filter(|q| q.order.is_some_and(|k| !on_branch(&traced, q.omega, k, q.x_max))).collect();
    assert!(!orphans.is_empty(), "the period-2 attractor should lie on no traced branch");
    assert!(orphans.iter().all(|q| q.order == Some(2) && q.omega > 1.5), "{orphans:?}");
    let sweep: Vec<(&'static str, &gearsim::sweep::SweepPoint)> = down.iter().map(|q| ("down", q)).collect();
    let (seeded, notes) = seed_branches(&p, &sweep, &traced, (lo, hi), &co, 3);
    assert!(notes.is_empty(), "{notes:?}");
    assert_eq!(seeded.len(), 1, "one seed covers the whole attractor family");
    let s = &seeded[0];
    assert_eq!((s.direction, s.period), ("down", 2));
    let start = &s.curves[0].points[0];
    assert!(
        (start.omega - s.omega).abs() < 1e-12 && (start.x_max - s.x_max).abs() < 1e-3,
        "{} vs {}",
        start.x_max,
        s.x_max
    );
    let mut all = traced.clone();
    all.extend(s.curves.iter());
    for q in down.iter().filter(|q| q.order.is_some()) {
        assert!(
            on_branch(&all, q.omega, q.order.unwrap(), q.x_max),
            "Omega {} period {:?} x_max {}",
            q.omega,
            q.order,
            q.x_max
        );
    }
}
