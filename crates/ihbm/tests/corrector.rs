//! The continuation driver on a branch known in closed form: the corrector's
//! estimated-step acceptance and the Hermite event trials (docs/theory.md
//! 4.1.2, 4.1.4).
//!
//! `r(a, lambda) = (a^3 + a - lambda, a2 - a^2)` has the branch
//! `lambda = a^3 + a`, `a2 = a^2`: curved in both unknowns, no fold.

mod common;

use common::Silent;
use ihbm::continuation::ContinuationError;
use ihbm::continuation::{BranchMonitor, Continuation};
use ihbm::pipeline::RunStart;
use ihbm::{ContinuationOptions, HbSystem, StopReason, SystemError};

#[derive(Default)]
struct Cubic {
    jacobian_evaluations: usize,
}

impl HbSystem for Cubic {
    fn dim(&self) -> usize {
        2
    }

    fn evaluate(
        &mut self,
        a: &[f64],
        lambda: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), SystemError> {
        r[0] = a[0].powi(3) + a[0] - lambda;
        r[1] = a[1] - a[0] * a[0];
        if let Some(j) = jac {
            self.jacobian_evaluations += 1;
            // column-major
            j.copy_from_slice(&[3.0 * a[0] * a[0] + 1.0, -2.0 * a[0], 0.0, 1.0]);
        }
        if let Some(d) = dr_dl {
            d.copy_from_slice(&[-1.0, 0.0]);
        }
        Ok(())
    }
}

/// One test function, `a - 0.5`: zero at `lambda = 0.625`.
struct Crossing;

impl BranchMonitor for Crossing {
    fn count(&self) -> usize {
        1
    }

    fn tests(&mut self, a: &[f64], _lambda: f64, _tangent: &[f64], out: &mut [f64]) {
        out[0] = a[0] - 0.5;
    }
}

fn options() -> ContinuationOptions {
    ContinuationOptions { lambda_min: 0.0, lambda_max: 3.0, ds_max: 0.05, ..Default::default() }
}

/// Every point's residual on [`Cubic`] is below `1e-14 (1 + |lambda|)`.
fn assert_on_the_branch(points: &[ihbm::continuation::BranchPoint]) {
    for p in points {
        let (a, l) = (p.a[0], p.lambda);
        let (r0, r1) = (a.powi(3) + a - l, p.a[1] - a * a);
        assert!(r0.abs().max(r1.abs()) < 1e-14 * (1.0 + l.abs()), "lambda {l}: residual {r0:e}, {r1:e}");
    }
}

/// Every accepted point is on the branch to rounding (the estimated step is
/// taken, so the point is a Newton step beyond the last evaluation), and the
/// corrector evaluates the Jacobian once per reported iteration: no
/// confirming evaluation after the converged step.
#[test]
fn accepted_points_are_exact_and_cost_one_evaluation_per_iteration() {
    let mut sys = Cubic::default();
    let mut cont = Continuation::new(2, options());
    let branch = cont.run(&mut sys, &mut Silent, &[0.0, 0.0], 0.0, 1.0).expect("branch");
    assert_eq!(branch.stop, StopReason::RangeEnd);
    let points = &branch.points;
    assert!(points.len() > 30, "{} points", points.len());
    assert_on_the_branch(points);
    for p in points {
        assert!(p.corrector_iterations <= 4, "lambda {}: {} iterations", p.lambda, p.corrector_iterations);
    }
    // the stepped points (not the start, not the point moved onto the bound)
    let stepped: usize = points[1..points.len() - 1].iter().map(|p| p.corrector_iterations).sum();
    let extra = sys.jacobian_evaluations - stepped;
    // the start's Newton solve and tangent, the trial beyond the range end,
    // the solve at the bound and its tangent: a confirming evaluation per
    // point would add one per point
    assert!(extra <= 15, "{extra} Jacobian evaluations beyond one per iteration ({} points)", points.len());
}

/// Where the contraction predicts convergence one step after an estimated
/// step, the corrector takes that step on the factors it has (a chord step)
/// instead of factoring again: every iteration costs one evaluation, every
/// iteration after the first of a point one factorisation except the chord
/// steps, and the accepted points stay on the branch to rounding.
#[test]
fn chord_steps_save_factorisations_and_keep_the_points_exact() {
    for ds_max in [0.1, 0.2] {
        let mut cont = Continuation::new(2, ContinuationOptions { ds_max, ..options() });
        let branch = cont.run(&mut Cubic::default(), &mut Silent, &[0.0, 0.0], 0.0, 1.0).expect("branch");
        let stepped = &branch.points[1..branch.points.len() - 1];
        let newton_steps: usize = stepped.iter().map(|p| p.corrector_iterations - 1).sum();
        assert!(cont.chord_steps() > 0, "ds_max {ds_max}: no chord step in {} points", stepped.len());
        // the trial beyond the range end that the bound point replaces took full steps too
        let beyond = cont.corrector_factorizations() - (newton_steps - cont.chord_steps());
        assert!((1..=3).contains(&beyond), "ds_max {ds_max}: {beyond} factorisations beyond the points' Newton steps");
        assert_on_the_branch(&branch.points);
    }
}

/// The crossing `a = 0.5` is located at `lambda = 0.625` from Hermite trials,
/// and the located point is on the branch.
#[test]
fn the_event_is_located_on_the_branch() {
    let mut sys = Cubic::default();
    let mut cont = Continuation::new(2, options());
    let branch = cont.run(&mut sys, &mut Crossing, &[0.0, 0.0], 0.0, 1.0).expect("branch");
    assert_eq!(branch.events.len(), 1);
    let ev = &branch.events[0].point;
    assert!((ev.lambda - 0.625).abs() < 1e-12, "event at {}", ev.lambda);
    assert!((ev.a[0] - 0.5).abs() < 1e-12 && (ev.a[1] - 0.25).abs() < 1e-12, "{:?}", ev.a);
    assert!(ev.tests[0].abs() < 1e-12);
}

/// Every point's tangent (refined on the corrector's last factors, or
/// factored afresh where refinement does not contract) is the branch's unit
/// tangent `(1, 2a, 3a^2 + 1) / |.|`, to the corrector's tolerance: it is
/// taken at the last iterate, within `step_tol` of the point (the initial
/// solve on the last factors alone is off by ~1e-6).
#[test]
fn tangents_are_the_branch_tangents() {
    let mut sys = Cubic::default();
    let mut cont = Continuation::new(2, options());
    let branch = cont.run(&mut sys, &mut Silent, &[0.0, 0.0], 0.0, 1.0).expect("branch");
    for p in &branch.points {
        let a = p.a[0];
        let d = [1.0, 2.0 * a, 3.0 * a * a + 1.0];
        let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        let err = (0..3).map(|i| (p.tangent[i] - d[i] / norm).abs()).fold(0.0, f64::max);
        assert!(err < 1e-10, "lambda {}: tangent {:?} off by {err:e}", p.lambda, p.tangent);
    }
}

/// A test function that switches between two evaluations at `lambda = jump`:
/// `lambda - below` before it, `lambda - above` after it, so with
/// `below < jump < above` it passes through zero at `below`, jumps from
/// positive to negative at `jump`, and passes through zero again at `above`.
struct Switching {
    below: f64,
    jump: f64,
    above: f64,
}

impl BranchMonitor for Switching {
    fn count(&self) -> usize {
        1
    }

    fn tests(&mut self, _a: &[f64], lambda: f64, _tangent: &[f64], out: &mut [f64]) {
        out[0] = lambda - if lambda < self.jump { self.below } else { self.above };
    }
}

/// A bracket that closes on a jump of the test function reports it as a
/// jump, at the jump, not as an event; the zeros in the steps around it are
/// events as before, and a test that only jumps gives no event.
#[test]
fn a_jump_of_the_test_is_no_event() {
    for (below, jump, above, ds_max) in [(0.9, 1.0, 1.3, 0.05), (0.5, 1.2, 1.5, 0.1), (1.0, 1.1, 1.25, 0.02)] {
        let mut mon = Switching { below, jump, above };
        let mut cont = Continuation::new(2, ContinuationOptions { ds_max, ..options() });
        let branch = cont.run(&mut Cubic::default(), &mut mon, &[0.0, 0.0], 0.0, 1.0).expect("branch");
        let zeros: Vec<f64> = branch.events.iter().filter(|e| !e.jump).map(|e| e.point.lambda).collect();
        let jumps: Vec<f64> = branch.events.iter().filter(|e| e.jump).map(|e| e.point.lambda).collect();
        let case = format!("zeros {below} {above}, jump {jump}, ds_max {ds_max}: {zeros:?} {jumps:?}");
        assert_eq!(zeros.len(), 2, "{case}");
        assert!((zeros[0] - below).abs() < 1e-9 && (zeros[1] - above).abs() < 1e-9, "{case}");
        assert_eq!(jumps.len(), 1, "{case}");
        assert!((jumps[0] - jump).abs() < 1e-9, "{case}");
    }
    // a test that only jumps (its zeros outside the range)
    let mut mon = Switching { below: -1.0, jump: 1.0, above: 5.0 };
    let branch = Continuation::new(2, options()).run(&mut Cubic::default(), &mut mon, &[0.0, 0.0], 0.0, 1.0);
    let events = branch.expect("branch").events;
    assert!(events.len() == 1 && events[0].jump && (events[0].point.lambda - 1.0).abs() < 1e-9, "{events:?}");
}

/// `lambda - zero` plus a deterministic jitter of `1e-10` (the noise of a
/// test computed on corrected points, e.g. refined multipliers).
struct Noisy {
    zero: f64,
}

impl BranchMonitor for Noisy {
    fn count(&self) -> usize {
        1
    }

    fn tests(&mut self, _a: &[f64], lambda: f64, _tangent: &[f64], out: &mut [f64]) {
        // from the last bits of lambda: different at every ulp, no zero to converge on
        let jitter = (lambda.to_bits().wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        out[0] = lambda - self.zero + 1e-10 * jitter;
    }
}

/// A zero of a noisy test in short steps is an event, not a jump: the values
/// on both sides of the final bracket are the noise, far below the step's.
#[test]
fn a_noisy_zero_in_short_steps_is_no_jump() {
    let o = ContinuationOptions { lambda_max: 4e-4, ds_initial: 2e-6, ds_max: 2e-6, ..options() };
    let branch = Continuation::new(2, o).run(&mut Cubic::default(), &mut Noisy { zero: 1e-4 }, &[0.0, 0.0], 0.0, 1.0);
    let branch = branch.expect("branch");
    assert!(branch.points.len() > 100, "{} points", branch.points.len());
    let e = &branch.events;
    assert!(e.len() == 1 && !e[0].jump && (e[0].point.lambda - 1e-4).abs() < 1e-9, "{e:?}");
}

/// Two test functions: one more than [`Crossing`].
struct TwoTests;

impl BranchMonitor for TwoTests {
    fn count(&self) -> usize {
        2
    }

    fn tests(&mut self, a: &[f64], lambda: f64, _tangent: &[f64], out: &mut [f64]) {
        out[0] = a[0] - 0.5;
        out[1] = lambda - 1.0;
    }
}

/// A progress resumed with a monitor of another layout of test values (fewer
/// or more) is refused with an error naming it, not indexed out of bounds.
#[test]
fn a_progress_of_another_monitor_is_refused() {
    let mut last = None;
    let mut cont = Continuation::new(2, options());
    cont.run_observed(&mut Cubic::default(), &mut Crossing, &[0.0, 0.0], 0.0, 1.0, |p| last = Some(p.clone()))
        .expect("branch");
    let progress = last.expect("progress");
    let mut other = Switching { below: 0.5, jump: 1.0, above: 2.0 };
    let resumed = Continuation::new(2, options()).resume(&mut Cubic::default(), &mut other, progress.clone(), |_| {});
    assert!(resumed.is_ok(), "same layout: {resumed:?}");
    for refused in [
        Continuation::new(2, options()).resume(&mut Cubic::default(), &mut Silent, progress.clone(), |_| {}),
        Continuation::new(2, options()).resume(&mut Cubic::default(), &mut TwoTests, progress, |_| {}),
    ] {
        match refused {
            Err(ContinuationError::Options(m)) => assert!(m.contains("monitor"), "{m}"),
            other => panic!("{other:?}"),
        }
    }
}

/// `((lambda - centre)^2 - half^2) exp(skew (lambda - centre))`: two zeros
/// `2 half` apart at `centre -+ half` (none for `half^2 < 0`, written as a
/// negative `half`: a dip that stays positive), and `lambda` of every test call.
struct Pair {
    centre: f64,
    half: f64,
    skew: f64,
    seen: Vec<f64>,
}

impl BranchMonitor for Pair {
    fn count(&self) -> usize {
        1
    }

    fn tests(&mut self, _a: &[f64], lambda: f64, _tangent: &[f64], out: &mut [f64]) {
        self.seen.push(lambda);
        let (d, w2) = (lambda - self.centre, self.half * self.half.abs());
        out[0] = (d * d - w2) * (self.skew * d).exp();
    }
}

/// Two zeros of a test closer than the continuation step leave both step
/// ends with one sign: they are found by the parabola through the last three
/// points' values and located, at several placements of the pair in its step
/// and on skewed tests, sequentially and with the monitor on one and two
/// threads of its own. A dip that stays on one sign gives no event and costs
/// at most three probes.
#[test]
fn a_pair_of_zeros_within_one_step_is_located() {
    // the placement does not depend on the monitor: each pair inside one step of it
    let placed = Continuation::new(2, options()).run(&mut Cubic::default(), &mut Silent, &[0.0, 0.0], 0.0, 1.0);
    let lambdas: Vec<f64> = placed.expect("branch").points.iter().map(|p| p.lambda).collect();
    for (step, at, skew) in [(10, 0.5, 0.0), (20, 0.3, 3.0), (25, 0.75, -3.0), (30, 0.6, 0.0)] {
        let (lo, width) = (lambdas[step], lambdas[step + 1] - lambdas[step]);
        let (centre, half) = (lo + at * width, 0.5 * width * at.min(1.0 - at));
        let case = format!("pair at {centre} -+ {half} in ({lo}, {}), skew {skew}", lo + width);
        for threads in [0, 1, 2] {
            let monitor = || (Cubic::default(), Pair { centre, half, skew, seen: Vec::new() });
            let start = RunStart::At { a0: &[0.0, 0.0], lambda0: 0.0, direction: 1.0 };
            let branch =
                Continuation::new(2, options()).run_monitored(&mut Cubic::default(), &monitor, threads, start, |_| {});
            let branch = branch.expect("branch");
            let zeros: Vec<f64> = branch.events.iter().map(|e| e.point.lambda).collect();
            assert_eq!(zeros.len(), 2, "{case}, {threads} threads: {zeros:?}");
            assert!(branch.events.iter().all(|e| !e.jump && e.after_point == step), "{case}: {:?}", branch.events);
            assert!((zeros[0] - (centre - half)).abs() < 1e-10, "{case}: {zeros:?}");
            assert!((zeros[1] - (centre + half)).abs() < 1e-10, "{case}: {zeros:?}");
        }
    }
}

/// `(lambda - centre)^4 + 1e-12`: a flat dip that every parabola through
/// its samples predicts deeper than it is.
struct Quartic {
    centre: f64,
    /// `lambda` of every call
    seen: Vec<f64>,
}

impl BranchMonitor for Quartic {
    fn count(&self) -> usize {
        1
    }

    fn tests(&mut self, _a: &[f64], lambda: f64, _tangent: &[f64], out: &mut [f64]) {
        self.seen.push(lambda);
        out[0] = (lambda - self.centre).powi(4) + 1e-12;
    }
}

/// Test calls beyond one per accepted point (the probes, the trial beyond
/// the range end that the bound point replaces), the events of `mon`, and
/// `lambda` of every test call.
fn extra_calls(mut mon: Pair) -> (usize, usize, Vec<f64>) {
    let branch = Continuation::new(2, options()).run(&mut Cubic::default(), &mut mon, &[0.0, 0.0], 0.0, 1.0);
    let branch = branch.expect("branch");
    (mon.seen.len() - branch.points.len(), branch.events.len(), mon.seen)
}

/// A dip that comes near zero and stays positive is probed and gives no
/// event: in its own step one probe where the test is the parabola itself
/// (the second parabola's vertex is the probe), up to three where it is
/// skewed; in the two steps on either side, which come within a step's
/// change of zero (a parabola does so up to 2.4 steps from its vertex), a
/// midpoint probe each; none farther away on the parabola (the skewed test
/// grows by more than twice over a step beyond the dip, which counts as
/// within a step's change of zero too). Exactly
/// three (the cap) at a flat dip that every parabola predicts deeper than it
/// is; a test with no dip is not probed at all.
#[test]
fn a_dip_that_stays_on_one_sign_costs_at_most_three_probes() {
    let placed = Continuation::new(2, options()).run(&mut Cubic::default(), &mut Silent, &[0.0, 0.0], 0.0, 1.0);
    let lambdas: Vec<f64> = placed.expect("branch").points.iter().map(|p| p.lambda).collect();
    let none = extra_calls(Pair { centre: 10.0, half: 0.5, skew: 0.0, seen: Vec::new() });
    // no probe: the one extra call is the trial beyond the range end that the bound point replaces
    assert_eq!((none.0, none.1), (1, 0));
    let inside = |seen: &[f64], k: usize| seen.iter().filter(|&&l| l > lambdas[k] && l < lambdas[k + 1]).count();
    for (skew, probes) in [(0.0, 1..=1), (3.0, 1..=3), (-3.0, 1..=3)] {
        let centre = 0.5 * (lambdas[20] + lambdas[21]);
        let dip = extra_calls(Pair { centre, half: -1e-4, skew, seen: Vec::new() });
        assert_eq!(dip.1, 0, "skew {skew}");
        let in_step = inside(&dip.2, 20);
        assert!(probes.contains(&in_step), "skew {skew}: {in_step} probes in the dip's step");
        let beside = [18, 19, 21, 22].map(|k| inside(&dip.2, k));
        assert!(beside.iter().all(|p| *p >= 1), "skew {skew}: {beside:?} probes beside the dip");
        // the unskewed parabola: no step farther away comes within a step's change of zero
        if skew == 0.0 {
            assert_eq!(dip.0 - none.0, in_step + beside.iter().sum::<usize>(), "probes farther from the dip");
        }
    }
    // a flat dip: the probes close in on it and stop at the cap
    let mut flat = Quartic { centre: lambdas[20] + 0.3 * (lambdas[21] - lambdas[20]), seen: Vec::new() };
    let branch = Continuation::new(2, options()).run(&mut Cubic::default(), &mut flat, &[0.0, 0.0], 0.0, 1.0);
    assert!(branch.expect("branch").events.is_empty());
    let inside = |k: usize| flat.seen.iter().filter(|&&l| l > lambdas[k] && l < lambdas[k + 1]).count();
    assert_eq!(inside(20), 3, "probes in the dip's step");
    assert!(inside(21) <= 3, "{} probes in the step after", inside(21));
}

/// `zero - lambda` (or `|lambda - mid| + floor` with a `floor`), minus a
/// narrow dip `depth exp(-((lambda - mid) / width)^2)` across zero at `mid`:
/// a test falling towards its zero near `zero`, or a V turning back at `mid`.
#[derive(Clone, Copy)]
struct FallWithDip {
    zero: f64,
    floor: Option<f64>,
    mid: f64,
    width: f64,
    depth: f64,
}

impl FallWithDip {
    fn value(&self, lambda: f64) -> f64 {
        let base = match self.floor {
            Some(floor) => (lambda - self.mid).abs() + floor,
            None => self.zero - lambda,
        };
        base - self.depth * (-((lambda - self.mid) / self.width).powi(2)).exp()
    }

    /// The zero in `(lo, hi)` by bisection (the value changes sign there).
    fn zero_in(&self, (mut lo, mut hi): (f64, f64)) -> f64 {
        let negative_at_lo = self.value(lo) < 0.0;
        for _ in 0..200 {
            let m = 0.5 * (lo + hi);
            if (self.value(m) < 0.0) == negative_at_lo {
                lo = m;
            } else {
                hi = m;
            }
        }
        0.5 * (lo + hi)
    }
}

impl BranchMonitor for FallWithDip {
    fn count(&self) -> usize {
        1
    }

    fn tests(&mut self, _a: &[f64], lambda: f64, _tangent: &[f64], out: &mut [f64]) {
        out[0] = self.value(lambda);
    }
}

/// A narrow dip across zero in the middle of a step, found by the rule the
/// shape of the test leaves: on a test that falls linearly towards zero over
/// the steps before, the parabola through the three values (a line)
/// predicts no turn, but the test comes within a step's change of zero, so
/// the step's midpoint is probed; on a V turning back in the middle of the
/// step (equal values at its ends: no change to come within), the parabola's
/// vertex comes nearer zero than the samples, but not four times nearer.
/// Both zeros of the dip are located (to 1e-10 against bisection on the
/// test), besides the falling test's own zero in the next step;
/// sequentially and on one and two monitor threads.
#[test]
fn a_dip_narrower_than_its_step_is_found_by_the_midpoint_or_the_parabola() {
    let placed = Continuation::new(2, options()).run(&mut Cubic::default(), &mut Silent, &[0.0, 0.0], 0.0, 1.0);
    let lambdas: Vec<f64> = placed.expect("branch").points.iter().map(|p| p.lambda).collect();
    let (lo, hi) = (lambdas[19], lambdas[20]);
    let h = hi - lo;
    let falling =
        FallWithDip { zero: hi + 0.8 * h, floor: None, mid: 0.5 * (lo + hi), width: 0.15 * h, depth: 3.0 * h };
    let vee = FallWithDip { floor: Some(0.1 * h), depth: 0.5 * h, ..falling };
    for (name, test) in [("falling", falling), ("vee", vee)] {
        let mut want = vec![test.zero_in((lo + 0.05 * h, test.mid)), test.zero_in((test.mid, hi - 0.05 * h))];
        let mut steps = vec![19, 19];
        if test.floor.is_none() {
            want.push(test.zero_in((hi, lambdas[21])));
            steps.push(20);
        }
        check_dip_events(name, test, &want, &steps);
    }
}

/// The events of `test` on the [`Cubic`] branch: at `want` (to 1e-10), in the
/// steps after the points `steps`, no jumps; sequentially and on one and two
/// monitor threads.
fn check_dip_events(name: &str, test: FallWithDip, want: &[f64], steps: &[usize]) {
    for threads in [0, 1, 2] {
        let monitor = || (Cubic::default(), test);
        let start = RunStart::At { a0: &[0.0, 0.0], lambda0: 0.0, direction: 1.0 };
        let branch =
            Continuation::new(2, options()).run_monitored(&mut Cubic::default(), &monitor, threads, start, |_| {});
        let branch = branch.expect("branch");
        let zeros: Vec<f64> = branch.events.iter().map(|e| e.point.lambda).collect();
        assert_eq!(zeros.len(), want.len(), "{name}, {threads} threads: {zeros:?}, want {want:?}");
        for (got, want) in zeros.iter().zip(want) {
            assert!((got - want).abs() < 1e-10, "{name}, {threads} threads: {zeros:?}, want {want:?}");
        }
        let after: Vec<usize> = branch.events.iter().map(|e| e.after_point).collect();
        assert_eq!(after, steps, "{name}, {threads} threads");
        assert!(branch.events.iter().all(|e| !e.jump), "{name}");
    }
}

/// A run resumed from the progress that ends at the first point of the
/// pair's step finds the pair as the uninterrupted run does: the point
/// before that one comes from the progress (sequentially and on a monitor
/// thread).
#[test]
fn a_resumed_run_finds_the_pair_in_its_first_step() {
    let placed = Continuation::new(2, options()).run(&mut Cubic::default(), &mut Silent, &[0.0, 0.0], 0.0, 1.0);
    let lambdas: Vec<f64> = placed.expect("branch").points.iter().map(|p| p.lambda).collect();
    let step = 20;
    let (centre, half) = (0.5 * (lambdas[step] + lambdas[step + 1]), 0.2 * (lambdas[step + 1] - lambdas[step]));
    let monitor = || (Cubic::default(), Pair { centre, half, skew: 3.0, seen: Vec::new() });
    let mut saved = None;
    let start = RunStart::At { a0: &[0.0, 0.0], lambda0: 0.0, direction: 1.0 };
    let whole = Continuation::new(2, options()).run_monitored(&mut Cubic::default(), &monitor, 0, start, |p| {
        if p.points.len() == step + 1 {
            saved = Some(p.clone());
        }
    });
    let whole = whole.expect("branch");
    assert_eq!(whole.events.len(), 2, "{:?}", whole.events);
    let saved = saved.expect("progress at the pair's step");
    for threads in [0, 1] {
        let resumed = Continuation::new(2, options()).run_monitored(
            &mut Cubic::default(),
            &monitor,
            threads,
            RunStart::Resume(saved.clone()),
            |_| {},
        );
        let resumed = resumed.expect("branch");
        assert_eq!(resumed.events, whole.events, "{threads} threads");
    }
}

/// After the first step the corrector starts from the cubic Hermite
/// extrapolation of the last two points, projected onto the hyperplane of
/// the tangent predictor. The points are the tangent predictor's: in that
/// hyperplane (the last tangent's component of each step is the step's
/// length; a corrector anchored elsewhere fails it) and on the branch. The
/// better start saves iterations: at equal steps the tangent predictor's
/// start takes three per point here, the Hermite start two (the start
/// switched off, or not projected, fails the count).
#[test]
fn the_hermite_start_keeps_the_step_and_saves_iterations() {
    let ds = 0.05;
    let opts = ContinuationOptions { ds_initial: ds, ds_min: ds, ds_max: ds, ..options() };
    let mut cont = Continuation::new(2, opts);
    let branch = cont.run(&mut Cubic::default(), &mut Silent, &[0.0, 0.0], 0.0, 1.0).expect("branch");
    let points = &branch.points;
    // the point moved onto the range's bound is no step
    let stepped = &points[..points.len() - 1];
    for w in stepped.windows(2) {
        let (p, q) = (&w[0], &w[1]);
        let dy = [q.a[0] - p.a[0], q.a[1] - p.a[1], q.lambda - p.lambda];
        let along: f64 = p.tangent.iter().zip(&dy).map(|(t, d)| t * d).sum();
        assert!((along - ds).abs() < 1e-12, "lambda {}: step along the tangent {along}", q.lambda);
    }
    let iterations: Vec<usize> = stepped[2..].iter().map(|p| p.corrector_iterations).collect();
    assert!(iterations.len() > 20, "{} points", iterations.len());
    assert!(iterations.iter().all(|&i| i <= 2), "iterations per point {iterations:?}");
    assert_on_the_branch(points);
}
