//! Curves with their branch monitor on threads of its own against the
//! sequential run: the same steps and points, the same events to rounding,
//! the same progress passed to `on_point`.

mod common;

use common::Line;
use ihbm::continuation::{BranchMonitor, BranchPoint, BranchProgress, Continuation};
use ihbm::mdof_frc::{trace_model_observed, ModelCurve};
use ihbm::{trace_resumable, ContinuationOptions, Curve, CurveOptions, GearParams, ModelParam, Parameter};

fn spur(threads: usize, progress: &mut Vec<(usize, usize, f64)>) -> Curve {
    let opts = CurveOptions { monitor_threads: Some(threads), ..Default::default() };
    let record = |p: &BranchProgress| progress.push((p.points.len(), p.events.len(), p.ds));
    trace_resumable(&GearParams::baseline(), Parameter::Omega, f64::NAN, 0.2, 2.0, None, &opts, None, record).unwrap()
}

/// The spur pair's contact finder forgets its certificates at every accepted
/// point, so the corrector's side is the sequential run's bit for bit; the
/// monitor's roots may differ in the last ulp (module docs of `pipeline`).
#[test]
fn a_pipelined_spur_curve_is_the_sequential_one() {
    let mut seen0 = Vec::new();
    let sequential = spur(0, &mut seen0);
    assert!(sequential.events.len() >= 9 && sequential.points.len() > 300);
    for threads in [1, 2, 3] {
        let mut seen = Vec::new();
        let c = spur(threads, &mut seen);
        assert_eq!(seen, seen0, "{threads} threads: the progress passed on");
        assert_eq!(c.points.len(), sequential.points.len());
        assert_eq!(c.stop, sequential.stop);
        for (p, q) in c.points.iter().zip(&sequential.points) {
            assert_eq!((&p.coeffs, p.lambda), (&q.coeffs, q.lambda), "{threads} threads: a point moved");
            assert_eq!(p.regime, q.regime);
            for (m, w) in p.multipliers.iter().zip(&q.multipliers) {
                assert!(
                    (m.0 - w.0).abs() + (m.1 - w.1).abs() < 1e-12,
                    "{threads} threads at {}: {m:?} vs {w:?}",
                    p.omega
                );
            }
            assert!((p.x_max - q.x_max).abs() < 1e-13 && (p.x_min - q.x_min).abs() < 1e-13);
        }
        assert_eq!(c.events.len(), sequential.events.len(), "{threads} threads");
        for (e, f) in c.events.iter().zip(&sequential.events) {
            assert_eq!((e.kind, &e.detail), (f.kind, &f.detail));
            assert!((e.omega - f.omega).abs() < 1e-12, "{threads} threads: {} vs {}", e.omega, f.omega);
        }
    }
}

/// Resumed from saved progress with two monitor threads, the curve is the
/// uninterrupted one with two, bit for bit.
#[test]
fn a_pipelined_curve_resumes_exactly() {
    let p = GearParams::baseline();
    let opts = CurveOptions { monitor_threads: Some(2), ..Default::default() };
    let mut saved = Vec::new();
    let whole = trace_resumable(&p, Parameter::Omega, f64::NAN, 0.6, 1.2, None, &opts, None, |pr| {
        if [2, 3, 7, 41].contains(&pr.points.len()) {
            saved.push(pr.clone());
        }
    })
    .unwrap();
    assert_eq!(saved.len(), 4);
    for pr in saved {
        let k = pr.points.len();
        let resumed = trace_resumable(&p, Parameter::Omega, f64::NAN, 0.6, 1.2, None, &opts, Some(pr), |_| {}).unwrap();
        assert!(resumed == whole, "resumed from point {k} differs");
    }
}

fn generic(threads: usize, progress: &mut Vec<(usize, usize, f64)>) -> ModelCurve {
    let model = gearmodel::GearParams::baseline().to_model();
    let opts = CurveOptions { harmonics: 9, monitor_threads: Some(threads), ..Default::default() };
    let record = |p: &BranchProgress| progress.push((p.points.len(), p.events.len(), p.ds));
    trace_model_observed(&model, ModelParam::Omega, f64::NAN, 0.5, 1.6, None, &opts, record).unwrap()
}

/// The generic model tracks its roots across accepted points, so its
/// corrector may differ from the sequential run's by rounding: the same
/// points and events to 1e-12.
#[test]
fn a_pipelined_generic_curve_is_the_sequential_one() {
    let mut seen0 = Vec::new();
    let sequential = generic(0, &mut seen0);
    assert!(sequential.events.len() >= 6, "{} events", sequential.events.len());
    for threads in [1, 2] {
        let mut seen = Vec::new();
        let c = generic(threads, &mut seen);
        assert_eq!(seen, seen0, "{threads} threads: the progress passed on");
        assert_eq!(c.points.len(), sequential.points.len(), "{threads} threads");
        for (p, q) in c.points.iter().zip(&sequential.points) {
            let moved = p.coeffs.iter().zip(&q.coeffs).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(moved < 1e-12 && (p.lambda - q.lambda).abs() < 1e-14, "{threads} threads: moved {moved:e}");
            for (m, w) in p.multipliers.iter().zip(&q.multipliers) {
                assert!((m.0 - w.0).abs() + (m.1 - w.1).abs() < 1e-10, "{threads} threads at {}", p.omega);
            }
        }
        assert_eq!(c.events.len(), sequential.events.len(), "{threads} threads");
        for (e, f) in c.events.iter().zip(&sequential.events) {
            assert_eq!((e.kind, &e.element, &e.detail), (f.kind, &f.element, &f.detail));
            assert!((e.point.omega - f.point.omega).abs() < 1e-12, "{threads} threads");
        }
    }
}

/// A callback that unwinds ends a pipelined trace (its monitor threads end
/// with it) and the panic reaches the caller.
#[test]
fn an_unwinding_callback_ends_a_pipelined_trace() {
    let opts = CurveOptions { monitor_threads: Some(2), ..Default::default() };
    let stopped = std::panic::catch_unwind(|| {
        trace_resumable(&GearParams::baseline(), Parameter::Omega, f64::NAN, 0.2, 2.0, None, &opts, None, |p| {
            if p.points.len() == 20 {
                panic!("stop at point 20");
            }
        })
    });
    let message = stopped.expect_err("the callback unwinds");
    assert_eq!(message.downcast_ref::<&str>(), Some(&"stop at point 20"));
}

/// Panics at its `fail_at`-th point; `ends` says whether it may end branches.
struct Faulty {
    tested: usize,
    fail_at: usize,
    ends: bool,
}

impl BranchMonitor for Faulty {
    fn count(&self) -> usize {
        1
    }

    fn tests(&mut self, a: &[f64], _lambda: f64, _tangent: &[f64], out: &mut [f64]) {
        self.tested += 1;
        assert!(self.tested < self.fail_at, "the monitor fails at point {}", self.fail_at);
        out[0] = a[0] - 0.5;
    }

    fn may_end_branch(&self) -> bool {
        self.ends
    }

    fn ends_branch(&mut self, _previous: &BranchPoint, _point: &BranchPoint) -> bool {
        false
    }
}

fn line_options() -> ContinuationOptions {
    ContinuationOptions { lambda_min: 0.0, lambda_max: 10.0, ds_max: 0.01, max_points: 5_000, ..Default::default() }
}

/// A monitor thread's panic reaches the caller (the run ends, nothing hangs).
/// The corrector stops at the first point it cannot send to the dead thread;
/// when that is depends on how long the panic takes to unwind (printing a
/// backtrace, say), so only the end of the run is asserted.
#[test]
fn a_panicking_monitor_thread_reaches_the_caller() {
    let mut sys = Line::default();
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let monitor = || (Line::default(), Faulty { tested: 0, fail_at: 20, ends: false });
        Continuation::new(1, line_options()).run_pipelined(&mut sys, monitor, 2, &[0.0], 0.0, 1.0, |_| {})
    }));
    let panic = run.expect_err("the monitor thread's panic");
    let message = panic.downcast_ref::<String>().map(String::as_str).unwrap_or_default();
    assert!(message.contains("the monitor fails at point 20"), "{message}");
    assert!(sys.accepted >= 20, "the corrector ran ahead of the monitor");
}

/// A monitor that may end branches decides steps: a pipelined run refuses it.
#[test]
fn a_monitor_that_ends_branches_is_refused_by_a_pipelined_run() {
    let run = std::panic::catch_unwind(|| {
        let monitor = || (Line::default(), Faulty { tested: 0, fail_at: usize::MAX, ends: true });
        Continuation::new(1, line_options()).run_pipelined(&mut Line::default(), monitor, 1, &[0.0], 0.0, 1.0, |_| {})
    });
    let panic = run.expect_err("refused");
    let message = panic.downcast_ref::<&str>().copied().unwrap_or_default();
    assert!(message.contains("needs the sequential run"), "{message}");
}
