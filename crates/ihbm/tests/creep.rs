//! A branch that creeps: past `lambda = 0.5` the system (`common::Line` with
//! a kink) fails any evaluation farther than `REACH` from the last accepted
//! point, so only steps near the minimal one succeed (as at a kink of a
//! boundary curve, where the corrector fails at every longer step). With `creep_points` the
//! run stops there after that many points, also when resumed from the middle
//! of the creeping stretch; without it, it creeps on to the point limit.

mod common;

use common::{Line, Silent};
use ihbm::continuation::{BranchProgress, Continuation, CREEP_STEPS};
use ihbm::{ContinuationOptions, StopReason};

const KINK: f64 = 0.5;
const DS_MIN: f64 = 1e-7;
/// Steps (in arclength, `sqrt 2` per unit of `lambda`) up to about 4 `ds_min` succeed past the kink.
const REACH: f64 = 3.0 * DS_MIN;

/// `r = a - lambda`, with evaluations past the kink limited to `REACH` of the last accepted `lambda`.
fn kink() -> Line {
    Line { kink: Some((KINK, REACH)), ..Line::default() }
}

fn options(creep_points: Option<usize>) -> ContinuationOptions {
    ContinuationOptions {
        lambda_min: 0.0,
        lambda_max: 1.0,
        ds_min: DS_MIN,
        ds_max: 0.05,
        max_points: 3000,
        creep_points,
        ..Default::default()
    }
}

fn run(creep_points: Option<usize>, observe: impl FnMut(&BranchProgress)) -> ihbm::continuation::Branch {
    let mut cont = Continuation::new(1, options(creep_points));
    cont.run_observed(&mut kink(), &mut Silent, &[0.0], 0.0, 1.0, observe).expect("branch")
}

#[test]
fn a_creeping_branch_stops_after_creep_points_steps_near_the_minimum() {
    let creeping = run(None, |_| {});
    assert_eq!(creeping.stop, StopReason::PointLimit, "without the option the branch creeps on");
    let mut saved = Vec::new();
    let stopped = run(Some(64), |p| {
        if p.points.last().is_some_and(|q| q.lambda > KINK) && saved.len() < 40 {
            saved.push(p.clone());
        }
    });
    assert_eq!(stopped.stop, StopReason::StepBelowMinimum);
    let points = &stopped.points;
    let steps: Vec<f64> = points.windows(2).map(|w| w[1].s - w[0].s).collect();
    let short = |ds: &f64| *ds < CREEP_STEPS * DS_MIN;
    assert!(steps[steps.len() - 64..].iter().all(short), "the last 64 steps creep");
    assert!(!short(&steps[steps.len() - 65]), "and stop at the 64th: {:e}", steps[steps.len() - 65]);
    assert!(points[points.len() - 65].lambda <= KINK + REACH && points.last().unwrap().lambda < KINK + 1e-4);
    // resumed from inside the creeping stretch, the run stops at the same point
    let progress = saved.pop().expect("progress past the kink");
    let k = progress.points.len();
    let mut sys = Line { last: progress.points[k - 1].lambda, ..kink() };
    let resumed = Continuation::new(1, options(Some(64))).resume(&mut sys, &mut Silent, progress, |_| {}).unwrap();
    assert_eq!(resumed.points, stopped.points, "resumed from point {k}");
}

/// The pipelined run counts creeping steps as the sequential one does.
#[test]
fn a_pipelined_creeping_branch_stops_where_the_sequential_one_does() {
    let sequential = run(Some(64), |_| {});
    let mut cont = Continuation::new(1, options(Some(64)));
    let monitor = || (kink(), Silent);
    let pipelined = cont.run_pipelined(&mut kink(), monitor, 1, &[0.0], 0.0, 1.0, |_| {}).expect("branch");
    assert_eq!(pipelined.stop, StopReason::StepBelowMinimum);
    assert_eq!(pipelined.points, sequential.points);
}

#[test]
fn creep_points_of_zero_are_refused() {
    let mut cont = Continuation::new(1, options(Some(0)));
    let err = cont.run(&mut kink(), &mut Silent, &[0.0], 0.0, 1.0).expect_err("creep_points = 0");
    assert!(err.to_string().contains("creep_points"), "{err}");
}
