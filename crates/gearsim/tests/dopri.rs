//! The integrator against Hairer's reference run and against exact solutions.

use gearsim::dopri::{Dopri5, Dopri5Options, OdeSystem};
use gearsim::reference::{Arenstorf, ARENSTORF_PERIOD, ARENSTORF_Y0};

#[allow(clippy::excessive_precision)] // the literals as printed in dopri5.f
/// Hairer's dopri5.f on the Arenstorf orbit, rtol = atol = 1e-7, h0 = 1e-4
/// (reference values as recorded by russell's test of the Fortran code).
#[test]
fn arenstorf_matches_hairer_dopri5() {
    let mut y = ARENSTORF_Y0;
    let t_end = ARENSTORF_PERIOD;
    let mut o = Dopri5Options::new(4, 1e-7, 1e-7);
    o.h_init = 1e-4;
    let mut s = Dopri5::new(o);
    let stats = s.solve(&mut Arenstorf, 0.0, &mut y, t_end).unwrap();
    assert!((y[0] - 9.940021704030663e-01).abs() < 1e-11, "y0 = {}", y[0]);
    assert!((y[1] - 9.040891036151961e-06).abs() < 1e-11, "y1 = {}", y[1]);
    assert!((y[2] - 1.459758305600828e-03).abs() < 1e-9);
    assert!((y[3] + 2.001245515834718e+00).abs() < 1e-9);
    assert_eq!(stats.function_evals, 1429);
    assert_eq!(stats.steps, 238);
    assert_eq!(stats.accepted, 217);
    assert_eq!(stats.rejected, 21);
}

struct Oscillator;
impl OdeSystem for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }
}

/// Global error against the exact solution falls with the tolerance: the
/// error per tolerance decade is about one decade (tolerance proportionality),
/// and the step count grows like tol^(-1/5) (fifth order).
#[test]
fn order_of_accuracy_on_the_harmonic_oscillator() {
    let t_end = 20.0;
    let mut errs = Vec::new();
    let mut steps = Vec::new();
    for tol in [1e-4, 1e-6, 1e-8, 1e-10] {
        let mut y = [1.0, 0.0];
        let mut s = Dopri5::new(Dopri5Options::new(2, tol, tol));
        let st = s.solve(&mut Oscillator, 0.0, &mut y, t_end).unwrap();
        errs.push((y[0] - t_end.cos()).abs().max((y[1] + t_end.sin()).abs()));
        steps.push(st.accepted as f64);
    }
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(ratio > 30.0 && ratio < 300.0, "error ratio per 100x tol: {ratio} ({errs:?})");
    }
    let order = (100f64).log10() / (steps[3] / steps[2]).log10();
    assert!(order > 4.0 && order < 6.5, "observed order {order} from steps {steps:?}");
}

/// Dense output is 4th order: interpolation error inside steps is at the level of the tolerance.
#[test]
fn dense_output_accuracy() {
    let mut o = Dopri5Options::new(2, 1e-10, 1e-10);
    o.h_max = 0.5;
    let mut s = Dopri5::new(o);
    s.init(&mut Oscillator, 0.0, &[1.0, 0.0], 10.0, 0.0).unwrap();
    let mut worst = 0.0f64;
    let mut out = [0.0; 2];
    while s.step(&mut Oscillator).unwrap() == gearsim::dopri::StepOutcome::Accepted {
        for k in 1..10 {
            let t = s.t_old() + (s.t() - s.t_old()) * k as f64 / 10.0;
            s.interpolate(t, &mut out);
            worst = worst.max((out[0] - t.cos()).abs());
        }
    }
    assert!(worst < 1e-8, "dense output error {worst}");
}

#[test]
fn bad_options_are_errors() {
    let mut s = Dopri5::new(Dopri5Options::new(2, 0.0, 0.0));
    assert!(s.init(&mut Oscillator, 0.0, &[1.0, 0.0], 1.0, 0.0).is_err());
    let mut s = Dopri5::new(Dopri5Options::new(2, 1e-6, 1e-6));
    assert!(s.init(&mut Oscillator, 1.0, &[1.0, 0.0], 0.0, 0.0).is_err());
    assert!(s.init(&mut Oscillator, 0.0, &[f64::NAN, 0.0], 1.0, 0.0).is_err());
    let mut o = Dopri5Options::new(2, 1e-12, 1e-12);
    o.max_steps = 5;
    let mut s = Dopri5::new(o);
    let mut y = [1.0, 0.0];
    assert!(matches!(s.solve(&mut Oscillator, 0.0, &mut y, 100.0), Err(gearsim::OdeError::TooManySteps { .. })));
}

struct ZeroOfX;
impl gearsim::dopri::EventFunctions for ZeroOfX {
    fn count(&self) -> usize {
        1
    }
    fn eval(&mut self, _t: f64, y: &[f64], out: &mut [f64]) {
        out[0] = y[0];
    }
}

/// Events on the dense output: the zeros of cos(t) located to the integration
/// accuracy; stop ends at the first, continue records all, restart resumes.
#[test]
fn events_are_located_and_acted_on() {
    use gearsim::dopri::EventAction;
    let tol = 1e-12;
    let mut s = Dopri5::new(Dopri5Options::new(2, tol, tol));
    let (hits, y) = s
        .integrate_with_events(&mut Oscillator, &mut ZeroOfX, 0.0, &[1.0, 0.0], 20.0, |_, _| EventAction::Continue)
        .unwrap();
    assert_eq!(hits.len(), 6); // pi/2 + k pi < 20
    for (k, h) in hits.iter().enumerate() {
        let want = std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI;
        assert!((h.t - want).abs() < 1e-10, "event {k}: {} vs {want}", h.t);
        assert!(h.y[0].abs() < 1e-10);
    }
    assert!((y[0] - 20f64.cos()).abs() < 1e-9);
    let (hits, y) = s
        .integrate_with_events(&mut Oscillator, &mut ZeroOfX, 0.0, &[1.0, 0.0], 20.0, |_, _| EventAction::Stop)
        .unwrap();
    assert_eq!(hits.len(), 1);
    assert!((y[1] + 1.0).abs() < 1e-10);
    let mut n = 0;
    let (hits, y) = s
        .integrate_with_events(&mut Oscillator, &mut ZeroOfX, 0.0, &[1.0, 0.0], 20.0, |_, _| {
            n += 1;
            EventAction::Restart
        })
        .unwrap();
    assert_eq!((hits.len(), n), (6, 6));
    assert!((y[0] - 20f64.cos()).abs() < 1e-9);
}

/// `y' = 1` from 0: two level crossings of `y` and one time event.
struct Ramp;
impl OdeSystem for Ramp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, _y: &[f64], dy: &mut [f64]) {
        dy[0] = 1.0;
    }
}

struct Levels;
impl gearsim::dopri::EventFunctions for Levels {
    fn count(&self) -> usize {
        3
    }
    fn eval(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        out[0] = y[0] - 0.5;
        out[1] = y[0] - 0.3;
        out[2] = 0.8 - t;
    }
}

/// Three event functions change sign inside one step (the ramp is integrated
/// exactly, so the first step covers the whole interval): `Continue` reports
/// all three, in time order, not only the earliest; `Restart` at the first
/// drops the rest of the step and finds them again after the restart.
#[test]
fn every_root_of_a_step_is_reported_in_time_order() {
    use gearsim::dopri::EventAction;
    let mut o = Dopri5Options::new(1, 1e-8, 1e-8);
    o.h_init = 1.0;
    let mut s = Dopri5::new(o);
    let (hits, y) =
        s.integrate_with_events(&mut Ramp, &mut Levels, 0.0, &[0.0], 1.0, |_, _| EventAction::Continue).unwrap();
    assert_eq!(s.stats.accepted, 1, "the roots must share one step");
    let got: Vec<(usize, f64)> = hits.iter().map(|h| (h.index, h.t)).collect();
    assert_eq!(got.len(), 3, "{got:?}");
    for (&(k, t), (want_k, want_t)) in got.iter().zip([(1, 0.3), (0, 0.5), (2, 0.8)]) {
        assert_eq!(k, want_k, "{got:?}");
        assert!((t - want_t).abs() < 1e-14, "{got:?}");
    }
    assert!((hits[1].y[0] - 0.5).abs() < 1e-14);
    assert!((y[0] - 1.0).abs() < 1e-14);
    let mut calls = 0;
    let (hits, _) = s
        .integrate_with_events(&mut Ramp, &mut Levels, 0.0, &[0.0], 1.0, |_, _| {
            calls += 1;
            EventAction::Restart
        })
        .unwrap();
    let order: Vec<usize> = hits.iter().map(|h| h.index).collect();
    assert_eq!((order, calls), (vec![1, 0, 2], 3));
}

/// `x'' = 1`: from `x(0) = 0.93`, `x'(0) = -1.375` the parabola
/// `x = (t - 1.2)(t - 1.55) / 2` (integrated exactly) dips below zero on (1.2, 1.55).
struct Parabola;
impl OdeSystem for Parabola {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = 1.0;
    }
}

/// `x`, read as exactly zero within 1e-9 of the surface (as `x - b` reads
/// zero when a located crossing lands on `b` to the last bit).
struct FlatZero;
impl gearsim::dopri::EventFunctions for FlatZero {
    fn count(&self) -> usize {
        1
    }
    fn eval(&mut self, _t: f64, y: &[f64], out: &mut [f64]) {
        out[0] = if y[0].abs() < 1e-9 { 0.0 } else { y[0] };
    }
}

/// A restart on the surface itself (the function reads 0 there) followed by a
/// step that carries the function below and back above zero: the return
/// crossing at t = 1.55 is still an event, although the end values of the
/// step after the restart, [1.2, 1.7], are 0 and positive.
#[test]
fn a_restart_on_the_surface_still_sees_the_return_crossing() {
    use gearsim::dopri::EventAction;
    let mut o = Dopri5Options::new(2, 1e-8, 1e-8);
    (o.h_init, o.h_max) = (0.5, 0.5);
    let mut s = Dopri5::new(o);
    let (hits, y) = s
        .integrate_with_events(&mut Parabola, &mut FlatZero, 0.0, &[0.93, -1.375], 10.0, |_, _| EventAction::Restart)
        .unwrap();
    let times: Vec<f64> = hits.iter().map(|h| h.t).collect();
    assert_eq!(times.len(), 2, "{times:?}");
    // the flat band |x| < 1e-9 is crossed at speed 0.175: 6e-9 in t
    assert!((times[0] - 1.2).abs() < 1e-8 && (times[1] - 1.55).abs() < 1e-8, "{times:?}");
    assert!((y[0] - 8.8 * 8.45 / 2.0).abs() < 1e-9, "{y:?}");
}

/// `solve` forms the continuous extension on its last step only; it must
/// still cover that step afterwards (cos t at the step's midpoint).
#[test]
fn interpolation_after_solve_covers_the_last_step() {
    let mut s = Dopri5::new(Dopri5Options::new(2, 1e-10, 1e-10));
    let mut y = [1.0, 0.0];
    s.solve(&mut Oscillator, 0.0, &mut y, 3.0).unwrap();
    let t = 0.5 * (s.t_old() + s.t());
    assert!(s.t_old() < t && t < 3.0);
    let mut out = [0.0; 2];
    s.interpolate(t, &mut out);
    assert!((out[0] - t.cos()).abs() < 1e-8 && (out[1] + t.sin()).abs() < 1e-8, "{out:?} at {t}");
}
