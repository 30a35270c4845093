//! Pseudo-arclength continuation of `r(a, lambda) = 0` for any [`HbSystem`].
//!
//! Unknown `y = (a, lambda)`. Each step: tangent `t` from the bordered system
//! `[J r_l; t_prev^T] t = [0; 1]` (normalised, so its orientation is kept through
//! folds), predictor `y + ds t`, and a Newton corrector on
//! `r(y) = 0, t . (y - y_pred) = 0` (Keller), started (after the first step)
//! from the cubic Hermite extrapolation of the last two points and their
//! tangents to `s + ds`, projected onto that hyperplane: the same equations
//! and the same point within the corrector's tolerance, from a start
//! `O(ds^4)` instead of `O(ds^2)` off the branch. The step grows after easy
//! corrections, is cut and retried after failures, and steps that turn the
//! tangent by more than a set angle are retried shorter (no silent jumps
//! between branches). Test functions from a [`BranchMonitor`] are evaluated at
//! every point; a sign change is an event, located by the Illinois method on
//! the arclength with every trial point corrected onto the branch. Where a
//! test keeps its sign over a step, trial points probe the step for the other
//! sign where the parabola through its last three values turns back inside
//! the step, or at the step's midpoint where the test comes within one
//! step's change of zero. A located zero of a test the
//! monitor can evaluate more precisely (multiplier tests on a finer
//! monodromy) is polished by secant steps on that precise test (docs/theory.md 4.1.4).
//!
//! Besides that start, three economies keep the work per point near the
//! linear algebra it needs:
//!
//! * The corrector's convergence test at a new iterate `y_k` is the Newton
//!   step there, estimated with the LU factors held, those of the last full
//!   Newton step's iterate (one triangular solve instead of a
//!   factorisation): `J_j^-1 r(y_k)` differs from `J_k^-1 r(y_k)` by a
//!   relative `O(|y_k - y_j|)`. When the estimate is below `step_tol` (and
//!   the residual after it, predicted from the contraction, below
//!   `residual_tol`) it is taken and the point accepted; the Jacobian at
//!   `y_k` (within `step_tol` of the point) serves the tangent. Without the
//!   chord steps below, this is the step the full test would have taken and
//!   then confirmed with one more evaluation, so the iteration counts are
//!   those of the full test. The tangent there is refined on the factors
//!   held (`x += B_j^-1 (e_n - B_k x)`) instead of factoring `B_k`, falling
//!   back to the factorisation when the sweeps do not contract.
//! * An estimated step that does not accept the point, but whose successor
//!   the contraction predicts below a tenth of `step_tol`
//!   (`|d|^2 / previous`), is taken as a chord step on the same factors
//!   instead of a factorisation at `y_k`; the next iteration's estimate on
//!   those factors then accepts the point. Each iteration still costs one
//!   evaluation, and Newton would mostly have needed as many; where it would
//!   not, the count differs by one, and with it the step control, so the
//!   points move within the corrector's tolerance and the placement can
//!   change. At points that need four iterations, one factorisation of three
//!   is saved.
//! * An event's trial points start from the cubic Hermite interpolant of the
//!   two bracketing points and their tangents (error `O(h^4)` instead of the
//!   tangent predictor's `O(h^2)`), and only the bracketed test function is
//!   evaluated at them ([`BranchMonitor::test`]); the located point gets all.

use crate::dense::{DenseError, DenseLu};
use crate::newton::{max_abs, NewtonOptions, NewtonSolver};
use crate::system::{HbSystem, SystemError};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum ContinuationError {
    #[error("initial point did not converge: {0}")]
    Start(#[from] crate::newton::NewtonError),
    #[error("system evaluation failed: {0}")]
    System(#[from] SystemError),
    #[error("tangent computation failed: {0}")]
    Tangent(DenseError),
    #[error("invalid continuation options: {0}")]
    Options(String),
    /// Branch switching: no orbit of the doubled order converged next to the
    /// period doubling (the corrector started off the branch along the
    /// critical eigenvector did not converge).
    #[error("no period-{order} branch found next to the period doubling at {parameter} = {at}")]
    NoSwitchedBranch { order: usize, parameter: String, at: f64 },
}

/// Options of [`Continuation`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContinuationOptions {
    pub lambda_min: f64,
    pub lambda_max: f64,
    pub ds_initial: f64,
    pub ds_min: f64,
    pub ds_max: f64,
    pub max_points: usize,
    /// Corrector: converged when `max |dy| < step_tol` and `max |r| < residual_tol`.
    pub step_tol: f64,
    pub residual_tol: f64,
    pub max_corrector_iter: usize,
    /// Retry a step whose tangent turns by more than this (radians).
    pub max_turn: f64,
    /// Event location tolerance on the arclength.
    pub event_tol: f64,
    /// Stop when `max |a|` exceeds this (a branch running off to infinity).
    pub max_norm: f64,
    /// Stop (as [`StopReason::StepBelowMinimum`]) once this many consecutive
    /// steps were all shorter than [`CREEP_STEPS`] `ds_min`: the branch creeps
    /// at a point it cannot pass (a kink where the contact structure changes
    /// under a boundary curve), where it would otherwise take thousands of
    /// minimal steps. `None`: never (boundary curves, `crate::plane`, use 64
    /// unless set).
    #[serde(default)]
    pub creep_points: Option<usize>,
}

impl Default for ContinuationOptions {
    fn default() -> Self {
        ContinuationOptions {
            lambda_min: 0.0,
            lambda_max: f64::INFINITY,
            ds_initial: 0.01,
            ds_min: 1e-7,
            ds_max: 0.1,
            max_points: 20_000,
            step_tol: 1e-10,
            residual_tol: 1e-9,
            max_corrector_iter: 8,
            max_turn: 0.35,
            event_tol: 1e-12,
            max_norm: 1e3,
            creep_points: None,
        }
    }
}

/// A step shorter than this many `ds_min` counts as creeping
/// ([`ContinuationOptions::creep_points`]).
pub const CREEP_STEPS: f64 = 16.0;

/// The values on both sides of an event's final bracket above this fraction
/// of the bracket's end values mark a jump of the test, not a zero
/// ([`is_jump`]).
const JUMP_RTOL: f64 = 1e-3;

/// A trial point: `y = (a, lambda)`, its tangent, the corrector's iterations.
type Trial = (Vec<f64>, Vec<f64>, usize);

/// Secant steps [`Continuation::polish`] may take.
const POLISH_STEPS: usize = 6;

/// The precise test at a polished event must be below this fraction of its
/// value at the located zero ([`Continuation::polish`]).
const POLISH_RESIDUAL: f64 = 1e-2;

/// A precise test at the located zero above this fraction of the test's
/// larger value at the step's ends disagrees with the test itself: no polish
/// ([`Continuation::polish`]).
const POLISH_DISAGREEMENT: f64 = 1e-3;

/// Evaluations of precise tests polishing located events (module docs; for the benchmarks).
pub static POLISH_EVALUATIONS: AtomicU64 = AtomicU64::new(0);

/// Trial points probing steps for pairs of zeros (module docs; for the benchmarks).
pub static PAIR_PROBES_TAKEN: AtomicU64 = AtomicU64::new(0);

/// A polishing secant step below this (in arclength) has converged: the
/// test's noise on corrected points (the corrector's tolerance) moves its
/// zero by ~1e-12 .. 1e-11 where its slope is small, so `event_tol` itself
/// may never be reached.
const POLISH_TOL: f64 = 1e-10;

/// Trial points [`Continuation::probe_pair`] may take in one step for one test.
const PAIR_PROBES: usize = 3;

/// A branch the monitor ends is stepped up to its end again with steps cut by 4
/// until they are this many times the minimal step.
const REJOIN_STEPS: f64 = 16.0;

/// Why a branch ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    RangeEnd,
    /// No step of at least `ds_min` could be taken, or every step stayed
    /// near it for [`ContinuationOptions::creep_points`] points.
    StepBelowMinimum,
    PointLimit,
    /// The solution norm exceeded [`ContinuationOptions::max_norm`].
    NormLimit,
    /// The curve came back to its start: a closed curve, one full loop kept
    /// (set by the plane driver, [`crate::plane::trace`]).
    Closed,
    /// The monitor ended the branch ([`BranchMonitor::ends_branch`]): a branch
    /// switched at a period doubling that has come back to the branch it was
    /// switched from.
    Rejoined,
}

/// One point on a branch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BranchPoint {
    pub a: Vec<f64>,
    pub lambda: f64,
    /// Unit tangent `(da/ds, dlambda/ds)`.
    pub tangent: Vec<f64>,
    /// Arclength from the start.
    pub s: f64,
    /// Test-function values of the monitor, followed by its payload values.
    pub tests: Vec<f64>,
    pub corrector_iterations: usize,
}

/// A located sign change of test function `index`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LocatedEvent {
    pub index: usize,
    pub point: BranchPoint,
    /// Index of the branch point just before the event.
    pub after_point: usize,
    /// The test function jumps across zero here instead of passing through
    /// it: the bracket shrank to `event_tol` with values on both sides that
    /// do not vanish (a test switching between two evaluations, e.g. refined
    /// and series multipliers, or at a corner of the branch).
    #[serde(default)]
    pub jump: bool,
}

/// Test functions watched along a branch (folds, bifurcations, grazing ...).
pub trait BranchMonitor {
    /// Number of test functions (watched for sign changes).
    fn count(&self) -> usize;
    /// Number of extra values stored with each point after the tests (not watched),
    /// so that expensive by-products (e.g. the monodromy) need not be recomputed.
    fn payload(&self) -> usize {
        0
    }
    /// Test values, then payload values, at a corrected point (with its unit tangent) into `out`.
    fn tests(&mut self, a: &[f64], lambda: f64, tangent: &[f64], out: &mut [f64]);
    /// Test function `k` alone at a corrected point (event location). Default:
    /// all of [`BranchMonitor::tests`]; a monitor overrides it where one test
    /// is much cheaper than all.
    fn test(&mut self, k: usize, a: &[f64], lambda: f64, tangent: &[f64]) -> f64 {
        let mut out = vec![0.0; self.count() + self.payload()];
        self.tests(a, lambda, tangent, &mut out);
        out[k]
    }
    /// All tests and the payload, as [`BranchMonitor::tests`] gives them,
    /// on a more accurate evaluation where test `k` has one (a multiplier
    /// test on a finer monodromy integration), for the polish of a located
    /// zero of test `k` (module docs); the polished point keeps them, so its
    /// multipliers agree with the zero it sits on. `false` (the default):
    /// test `k` is as accurate as it gets, `out` untouched.
    fn precise_tests(&mut self, _k: usize, _a: &[f64], _lambda: f64, _tangent: &[f64], _out: &mut [f64]) -> bool {
        false
    }
    /// The size below which values of test `k` are too small to probe (the
    /// fold test on a branch that is vertical or nearly so): steps with a
    /// value below it are not probed for pairs of zeros. Default 0.
    fn resolution(&self, _k: usize) -> f64 {
        0.0
    }
    /// Whether the branch ends at this accepted point (after `previous`); the
    /// run then stops with [`StopReason::Rejoined`]. Default: never.
    fn ends_branch(&mut self, _previous: &BranchPoint, _point: &BranchPoint) -> bool {
        false
    }
    /// Whether [`BranchMonitor::ends_branch`] may ever say yes: such a
    /// monitor decides a step and needs the sequential run (a pipelined run,
    /// [`crate::pipeline`], refuses it). Default: no.
    fn may_end_branch(&self) -> bool {
        false
    }
}

/// Refinement sweeps the tangent may take on the last factors before it is
/// factored afresh ([`Continuation::tangent_by_refinement`]).
const REFINEMENT_SWEEPS: usize = 4;
/// A refined tangent whose predicted error is below this fraction of it is
/// final (below the rounding of a factorised solve).
const REFINED: f64 = 1e-15;

/// A step estimated on the previous factors whose successor is predicted
/// below this fraction of `step_tol` is taken as a chord step
/// ([`Continuation::chord_step_pays`]).
const CHORD_RTOL: f64 = 0.1;

/// A continuation run: the driver owning the bordered-system workspace.
pub struct Continuation {
    pub opts: ContinuationOptions,
    n: usize,
    r: Vec<f64>,
    jac: Vec<f64>,
    rl: Vec<f64>,
    big: Vec<f64>,
    rhs: Vec<f64>,
    /// The corrector's Newton step estimated with the previous iterate's factors.
    estimate: Vec<f64>,
    lu: DenseLu,
    /// `big` and `r` belong to `(fresh_y, fresh_border)`: the corrector's
    /// convergence check evaluates with the Jacobian, and the tangent at the
    /// converged point (or the next corrector step) reuses that evaluation.
    fresh: bool,
    fresh_y: Vec<f64>,
    fresh_border: Vec<f64>,
    /// `lu` holds the factors of a bordered matrix of this run's current
    /// step (normally the corrector's last full Newton step), on which the
    /// tangent may be refined.
    factors_current: bool,
    /// Chord steps and factorisations the corrector took ([`Continuation::correct`]).
    chord_steps: usize,
    factorizations: usize,
}

/// Where a continuation run stands: everything its next step depends on, so a
/// run continued from a saved progress ([`Continuation::resume`]) takes exactly
/// the steps the uninterrupted run takes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BranchProgress {
    pub points: Vec<BranchPoint>,
    pub events: Vec<LocatedEvent>,
    /// Arclength step for the next point.
    pub ds: f64,
}

/// Result of [`Continuation::run`].
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    pub points: Vec<BranchPoint>,
    pub events: Vec<LocatedEvent>,
    pub stop: StopReason,
}

impl Continuation {
    pub fn new(dim: usize, opts: ContinuationOptions) -> Self {
        let m = dim + 1;
        Continuation {
            opts,
            n: dim,
            r: vec![0.0; dim],
            jac: vec![0.0; dim * dim],
            rl: vec![0.0; dim],
            big: vec![0.0; m * m],
            rhs: vec![0.0; m],
            estimate: vec![0.0; m],
            lu: DenseLu::new(m),
            fresh: false,
            fresh_y: vec![0.0; m],
            fresh_border: vec![0.0; m],
            factors_current: false,
            chord_steps: 0,
            factorizations: 0,
        }
    }

    /// Number of unknowns `a` (the branch lives in `dim + 1` dimensions).
    pub fn n(&self) -> usize {
        self.n
    }

    /// Fill the bordered matrix `[J r_l; border^T]` at `y`, and the residual.
    fn bordered<S: HbSystem + ?Sized>(&mut self, sys: &mut S, y: &[f64], border: &[f64]) -> Result<(), SystemError> {
        let n = self.n;
        let m = n + 1;
        if self.fresh && self.fresh_y == y && self.fresh_border == border {
            return Ok(());
        }
        self.fresh = false;
        sys.evaluate(&y[..n], y[n], &mut self.r, Some(&mut self.jac), Some(&mut self.rl))?;
        for j in 0..n {
            self.big[j * m..j * m + n].copy_from_slice(&self.jac[j * n..(j + 1) * n]);
            self.big[j * m + n] = border[j];
        }
        self.big[n * m..n * m + n].copy_from_slice(&self.rl);
        self.big[n * m + n] = border[n];
        self.fresh_y.copy_from_slice(y);
        self.fresh_border.copy_from_slice(border);
        self.fresh = true;
        Ok(())
    }

    /// Forget the reusable evaluation (the system may change between public calls).
    fn stale(&mut self) {
        self.fresh = false;
        self.factors_current = false;
    }

    /// Unit tangent at `y`, oriented so that `t . reference > 0`.
    pub(crate) fn tangent<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        y: &[f64],
        reference: &[f64],
    ) -> Result<Vec<f64>, ContinuationError> {
        let n = self.n;
        self.bordered(sys, y, reference)?;
        if !self.tangent_by_refinement() {
            self.rhs.iter_mut().for_each(|v| *v = 0.0);
            self.rhs[n] = 1.0;
            self.lu.solve(&self.big, &mut self.rhs, 1e-15).map_err(ContinuationError::Tangent)?;
            self.factors_current = true;
        }
        let norm = self.rhs.iter().map(|v| v * v).sum::<f64>().sqrt();
        Ok(self.rhs.iter().map(|v| v / norm).collect())
    }

    /// `big x = e_n` into `rhs` by iterative refinement on the factors in `lu`
    /// (normally those of the corrector's last full Newton step, a bordered
    /// matrix one small step away; after a range-end solve those of the last
    /// trial; none after [`Continuation::stale`]): `x += LU^-1 (e_n - big x)`
    /// contracts the error by
    /// `rho = |LU^-1 (big - LU)| = O(|y_k - y_{k-1}|)` per sweep, measured as
    /// the ratio of successive corrections. `false` (and a factorisation
    /// follows) when there are no factors, when a correction does not halve
    /// the one before, or after [`REFINEMENT_SWEEPS`]; `true` once the error
    /// left, the last correction times `rho`, is below [`REFINED`] of `x`.
    fn tangent_by_refinement(&mut self) -> bool {
        if !self.factors_current {
            return false;
        }
        let (n, m) = (self.n, self.n + 1);
        let x = &mut self.rhs;
        x.iter_mut().for_each(|v| *v = 0.0);
        x[n] = 1.0;
        if self.lu.solve_factored(x, false).is_err() {
            return false;
        }
        let mut last = max_abs(x);
        for _ in 0..REFINEMENT_SWEEPS {
            let d = &mut self.estimate;
            d.iter_mut().for_each(|v| *v = 0.0);
            d[n] = 1.0;
            for (xj, col) in x.iter().zip(self.big.chunks_exact(m)) {
                d.iter_mut().zip(col).for_each(|(di, bij)| *di -= bij * xj);
            }
            if self.lu.solve_factored(d, false).is_err() {
                return false;
            }
            x.iter_mut().zip(d.iter()).for_each(|(xi, di)| *xi += di);
            let step = max_abs(d);
            if !(step < 0.5 * last) {
                return false;
            }
            // the error left is the next correction, ~ step * rho with rho ~ step / last
            if step * (step / last) <= REFINED * max_abs(x) {
                return true;
            }
            last = step;
        }
        false
    }

    /// Newton on `r(y) = 0, t . (y - y_pred) = 0` from `y_pred`, with chord
    /// steps where they pay (module docs). Returns the iterations (one
    /// evaluation each, the accepting one counted).
    fn correct<S: HbSystem + ?Sized>(&mut self, sys: &mut S, y: &mut [f64], t: &[f64]) -> Option<usize> {
        let pred = y.to_vec();
        self.correct_from(sys, y, &pred, t)
    }

    /// [`Continuation::correct`] in the hyperplane through `pred` normal to
    /// `t`, from the start `y` (in that hyperplane or near it).
    fn correct_from<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        y: &mut [f64],
        pred: &[f64],
        t: &[f64],
    ) -> Option<usize> {
        let n = self.n;
        // the size of the last step taken (none yet: no factors to estimate with)
        let mut last_step = None;
        for it in 0..self.opts.max_corrector_iter {
            if self.bordered(sys, y, t).is_err() {
                return None;
            }
            let res = max_abs(&self.r);
            if !res.is_finite() {
                return None;
            }
            self.rhs[..n].copy_from_slice(&self.r);
            self.rhs[n] = t.iter().zip(y.iter()).zip(pred).map(|((ti, yi), pi)| ti * (yi - pi)).sum();
            // no estimate before the first full step (the factors held are another point's)
            let estimate = last_step.and_then(|previous| Some((previous, self.estimated_step()?)));
            if let Some((previous, step)) = estimate {
                let converged = self.estimate_converges(step, res, previous);
                if converged || self.chord_step_pays(step, previous) {
                    for (yi, d) in y.iter_mut().zip(&self.estimate) {
                        *yi -= d;
                    }
                    if converged {
                        // the evaluation at the last iterate stands for the accepted point
                        self.fresh_y.copy_from_slice(y);
                        return Some(it + 1);
                    }
                    self.chord_steps += 1;
                    last_step = Some(step);
                    continue;
                }
            }
            self.factorizations += 1;
            if self.lu.solve(&self.big, &mut self.rhs, 1e-15).is_err() {
                self.factors_current = false;
                return None;
            }
            self.factors_current = true;
            last_step = Some(max_abs(&self.rhs));
            for (yi, d) in y.iter_mut().zip(&self.rhs) {
                *yi -= d;
            }
        }
        None
    }

    /// The Newton step for the right-hand side in `rhs` on the factors held
    /// (those of the last full Newton step's iterate) into `estimate`: its
    /// size, `None` when the solve fails (a factorisation follows).
    fn estimated_step(&mut self) -> Option<f64> {
        self.estimate.copy_from_slice(&self.rhs);
        self.lu.solve_factored(&mut self.estimate, false).ok()?;
        Some(max_abs(&self.estimate))
    }

    /// Does the estimated step of size `step` accept the point: below
    /// `step_tol`, and the residual after it below `residual_tol`? That
    /// residual is predicted from the contraction `step / previous` (the step
    /// before) times the residual `res` now, as the full test measured it
    /// after the step.
    fn estimate_converges(&self, step: f64, res: f64, previous: f64) -> bool {
        step < self.opts.step_tol && res * (step / previous).min(1.0) < self.opts.residual_tol
    }

    /// Does the estimated step (not accepting) pay as a chord step on the
    /// factors held: the step after it, predicted from the contraction as
    /// `step * step / previous`, below [`CHORD_RTOL`] of `step_tol`, so that
    /// the next iteration accepts on the same factors and a factorisation is
    /// saved? Otherwise a full Newton step follows.
    fn chord_step_pays(&self, step: f64, previous: f64) -> bool {
        step * (step / previous) < CHORD_RTOL * self.opts.step_tol
    }

    /// Chord steps the corrector took in this workspace's runs ([`Continuation::chord_step_pays`]).
    pub fn chord_steps(&self) -> usize {
        self.chord_steps
    }

    /// Factorisations the corrector took in this workspace's runs (its full
    /// Newton steps; the tangent's and the other solvers' not counted).
    pub fn corrector_factorizations(&self) -> usize {
        self.factorizations
    }

    pub(crate) fn make_point<M: BranchMonitor + ?Sized>(
        &self,
        mon: &mut M,
        y: &[f64],
        t: Vec<f64>,
        s: f64,
        iters: usize,
    ) -> BranchPoint {
        let mut point = untested(y, t, s, iters);
        fill_tests(mon, &mut point);
        point
    }

    /// Trace a branch from `(a0, lambda0)` (corrected first at fixed `lambda0`)
    /// in the direction `direction` (`+1`: increasing `lambda` at the start).
    pub fn run<S: HbSystem + ?Sized, M: BranchMonitor + ?Sized>(
        &mut self,
        sys: &mut S,
        mon: &mut M,
        a0: &[f64],
        lambda0: f64,
        direction: f64,
    ) -> Result<Branch, ContinuationError> {
        self.run_observed(sys, mon, a0, lambda0, direction, |_| {})
    }

    /// [`Continuation::run`], passing the progress after every accepted point to
    /// `on_point` (e.g. to checkpoint it for [`Continuation::resume`]).
    pub fn run_observed<S: HbSystem + ?Sized, M: BranchMonitor + ?Sized>(
        &mut self,
        sys: &mut S,
        mon: &mut M,
        a0: &[f64],
        lambda0: f64,
        direction: f64,
        on_point: impl FnMut(&BranchProgress),
    ) -> Result<Branch, ContinuationError> {
        let y = self.start_point(sys, a0, lambda0)?;
        let start = self.start_progress(sys, mon, y, &leaving(self.n, direction))?;
        self.advance(sys, mon, start, on_point)
    }

    /// The checked options and the start `(a0, lambda0)` corrected at fixed `lambda0`, as `y`.
    pub(crate) fn start_point<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        a0: &[f64],
        lambda0: f64,
    ) -> Result<Vec<f64>, ContinuationError> {
        self.stale();
        let o = self.opts;
        if !(o.ds_min > 0.0 && o.ds_min <= o.ds_initial && o.ds_initial <= o.ds_max) {
            return Err(ContinuationError::Options(format!(
                "need 0 < ds_min <= ds_initial <= ds_max, got {} {} {}",
                o.ds_min, o.ds_initial, o.ds_max
            )));
        }
        if o.creep_points == Some(0) {
            return Err(ContinuationError::Options("creep_points must be at least 1 (or none)".into()));
        }
        let in_range = o.lambda_min < o.lambda_max && lambda0 >= o.lambda_min && lambda0 <= o.lambda_max;
        if !in_range {
            return Err(ContinuationError::Options(format!(
                "start {lambda0} must lie in a non-empty range [{}, {}]",
                o.lambda_min, o.lambda_max
            )));
        }
        let mut a = a0.to_vec();
        NewtonSolver::new(self.n, self.newton_options()).solve(sys, &mut a, lambda0)?;
        a.push(lambda0);
        Ok(a)
    }

    fn newton_options(&self) -> NewtonOptions {
        NewtonOptions { step_tol: self.opts.step_tol, residual_tol: self.opts.residual_tol, ..Default::default() }
    }

    /// Correct `y` onto the branch within the hyperplane through `y` normal to
    /// `normal` (length `dim + 1`). Returns the corrector iterations, `None` on failure.
    pub fn correct_on<S: HbSystem + ?Sized>(&mut self, sys: &mut S, y: &mut [f64], normal: &[f64]) -> Option<usize> {
        self.stale();
        self.correct(sys, y, normal)
    }

    /// Trace a branch from an already corrected point `y = (a, lambda)`, leaving
    /// in the direction of the tangent that has a positive product with `reference`.
    pub fn run_from<S: HbSystem + ?Sized, M: BranchMonitor + ?Sized>(
        &mut self,
        sys: &mut S,
        mon: &mut M,
        y: Vec<f64>,
        reference: &[f64],
    ) -> Result<Branch, ContinuationError> {
        self.stale();
        let start = self.start_progress(sys, mon, y, reference)?;
        self.advance(sys, mon, start, |_| {})
    }

    /// The progress of a run that has only its corrected start point `y`
    /// (leaving along the tangent with a positive product with `reference`).
    pub fn start_progress<S: HbSystem + ?Sized, M: BranchMonitor + ?Sized>(
        &mut self,
        sys: &mut S,
        mon: &mut M,
        y: Vec<f64>,
        reference: &[f64],
    ) -> Result<BranchProgress, ContinuationError> {
        let mut progress = self.untested_start(sys, y, reference)?;
        fill_tests(mon, &mut progress.points[0]);
        Ok(progress)
    }

    /// [`Continuation::start_progress`] without the start point's tests.
    pub(crate) fn untested_start<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        y: Vec<f64>,
        reference: &[f64],
    ) -> Result<BranchProgress, ContinuationError> {
        self.stale();
        let n = self.n;
        sys.accept(&y[..n], y[n]);
        let t = self.tangent(sys, &y, reference)?;
        Ok(BranchProgress { points: vec![untested(&y, t, 0.0, 0)], events: Vec::new(), ds: self.opts.ds_initial })
    }

    /// Continue a run from `progress` (the start, or what `on_point` was given by
    /// an interrupted run); `on_point` sees the progress after every accepted point.
    pub fn resume<S: HbSystem + ?Sized, M: BranchMonitor + ?Sized>(
        &mut self,
        sys: &mut S,
        mon: &mut M,
        progress: BranchProgress,
        on_point: impl FnMut(&BranchProgress),
    ) -> Result<Branch, ContinuationError> {
        self.resume_point(sys, &progress, mon.count() + mon.payload())?;
        self.advance(sys, mon, progress, on_point)
    }

    /// Check that `progress` belongs to this run's system and to a monitor
    /// with `tests_len` test and payload values per point, and let the system
    /// accept its last point (a system fresh from its constructor takes its
    /// per-point state from it).
    pub(crate) fn resume_point<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        progress: &BranchProgress,
        tests_len: usize,
    ) -> Result<(), ContinuationError> {
        self.stale();
        let n = self.n;
        let valid = |p: &BranchPoint| p.a.len() == n && p.tangent.len() == n + 1;
        let Some(last) = progress.points.last().filter(|_| progress.points.iter().all(valid)) else {
            return Err(ContinuationError::Options(format!("progress does not belong to a system of dimension {n}")));
        };
        let mut tested = progress.points.iter().chain(progress.events.iter().map(|e| &e.point));
        if let Some(p) = tested.find(|p| p.tests.len() != tests_len) {
            return Err(ContinuationError::Options(format!(
                "progress does not belong to this monitor: a point at lambda = {} has {} test values, the monitor gives {tests_len}",
                p.lambda,
                p.tests.len()
            )));
        }
        sys.accept(&last.a, last.lambda);
        Ok(())
    }

    /// The stepping loop from `progress`, whose last point the system has accepted.
    fn advance<S: HbSystem + ?Sized, M: BranchMonitor + ?Sized>(
        &mut self,
        sys: &mut S,
        mon: &mut M,
        progress: BranchProgress,
        mut on_point: impl FnMut(&BranchProgress),
    ) -> Result<Branch, ContinuationError> {
        let o = self.opts;
        let BranchProgress { mut points, mut events, mut ds } = progress;
        let mut creep = Creep::after(&o, &points);
        let stop;
        loop {
            if points.len() >= o.max_points {
                stop = StopReason::PointLimit;
                break;
            }
            let last = points.last().expect("non-empty").clone();
            let before = points.len().checked_sub(2).map(|i| &points[i]);
            let Some((yn, tn, iters)) = self.next_point(sys, before, &last, &mut ds) else {
                stop = StopReason::StepBelowMinimum;
                break;
            };
            let mut pt = self.make_point(mon, &yn, tn, last.s + ds, iters);
            let ended = mon.ends_branch(&last, &pt);
            if ended && ds > REJOIN_STEPS * o.ds_min {
                // the branch ends within this step: shorter steps bring its last point close to the end
                ds *= 0.25;
                continue;
            }
            let out_of_range = self.out_of_range(pt.lambda);
            if out_of_range {
                if let Some((yb, tb, sb)) = self.onto_bound(sys, &last, &yn, ds) {
                    pt = self.make_point(mon, &yb, tb, sb, 0);
                }
            }
            let before = points.len().checked_sub(2).map(|i| (points[i].s, points[i].tests.as_slice()));
            events.extend(self.events_in_step(sys, mon, before, &last, &pt, points.len() - 1));
            let too_large = max_abs(&pt.a) > o.max_norm;
            let stalled = creep.step(pt.s - last.s);
            sys.accept(&pt.a, pt.lambda);
            points.push(pt);
            if let Some(reason) = stop_after(out_of_range, ended, too_large, stalled) {
                stop = reason;
                break;
            }
            ds = self.next_step(ds, iters);
            let progress = BranchProgress { points, events, ds };
            on_point(&progress);
            BranchProgress { points, events, ds } = progress;
        }
        events.sort_by(|a, b| a.point.s.total_cmp(&b.point.s));
        Ok(Branch { points, events, stop })
    }

    /// The point after `last` (`before` the point before it, if any): a
    /// predictor step `ds` along its tangent, corrected in the predictor's
    /// hyperplane from the Hermite start ([`hermite_start`]; from the
    /// predictor itself without `before`), whose tangent turns by less than
    /// `max_turn`; `ds` is halved after every failure. A failure is not
    /// retried from the predictor at the same `ds`: at a kink the halved
    /// steps are what resolves the events there (a retry lost a fold pair
    /// of the geared rotor's clearance map, seventeenth pass).
    /// `(y, tangent, corrector iterations)`, or `None` once `ds` is below `ds_min`.
    pub(crate) fn next_point<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        before: Option<&BranchPoint>,
        last: &BranchPoint,
        ds: &mut f64,
    ) -> Option<Trial> {
        let yl = point_y(last);
        while *ds >= self.opts.ds_min {
            let pred: Vec<f64> = yl.iter().zip(&last.tangent).map(|(y, t)| y + *ds * t).collect();
            let start =
                before.filter(|b| last.s > b.s).map_or_else(|| pred.clone(), |b| hermite_start(b, last, *ds, &pred));
            if let Some(found) = self.corrected(sys, start, &pred, &last.tangent) {
                return Some(found);
            }
            *ds *= 0.5;
        }
        None
    }

    /// `start` corrected in the hyperplane through `pred` normal to
    /// `tangent`, with its own tangent, where that turns by less than `max_turn`.
    fn corrected<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        mut y: Vec<f64>,
        pred: &[f64],
        tangent: &[f64],
    ) -> Option<Trial> {
        let iters = self.correct_from(sys, &mut y, pred, tangent)?;
        let t = self.tangent(sys, &y, tangent).ok()?;
        let cos = t.iter().zip(tangent).map(|(a, b)| a * b).sum::<f64>();
        (cos > self.opts.max_turn.cos()).then_some((y, t, iters))
    }

    pub(crate) fn out_of_range(&self, lambda: f64) -> bool {
        lambda > self.opts.lambda_max || lambda < self.opts.lambda_min
    }

    /// A step from `last` of length `ds` that ended at `yn` beyond the range,
    /// landed exactly on the bound it crossed: interpolated, then corrected at
    /// the bound's `lambda`. `(y, tangent, s)`, or `None` when that fails.
    pub(crate) fn onto_bound<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        last: &BranchPoint,
        yn: &[f64],
        ds: f64,
    ) -> Option<(Vec<f64>, Vec<f64>, f64)> {
        let (o, n) = (self.opts, self.n);
        let bound = if yn[n] > o.lambda_max { o.lambda_max } else { o.lambda_min };
        let frac = (bound - last.lambda) / (yn[n] - last.lambda);
        let mut yb: Vec<f64> = point_y(last).iter().zip(yn).map(|(a, b)| a + frac * (b - a)).collect();
        let mut ab = yb[..n].to_vec();
        NewtonSolver::new(n, self.newton_options()).solve(sys, &mut ab, bound).ok()?;
        yb[..n].copy_from_slice(&ab);
        yb[n] = bound;
        let tb = self.tangent(sys, &yb, &last.tangent).ok()?;
        Some((yb, tb, last.s + frac * ds))
    }

    /// The step after a point the corrector reached in `iters` iterations:
    /// longer after easy corrections, shorter after hard ones.
    pub(crate) fn next_step(&self, ds: f64, iters: usize) -> f64 {
        let o = self.opts;
        let ds = if iters <= 3 {
            (ds * 1.5).min(o.ds_max)
        } else if iters >= 6 {
            ds * 0.7
        } else {
            ds
        };
        ds.max(o.ds_min)
    }

    /// The branch point at arclength offset `sigma` between `from` and `to`
    /// (`h = to.s - from.s`): the cubic Hermite interpolant of the two points
    /// and their tangents at `sigma`, corrected in the hyperplane through it
    /// normal to `from`'s tangent. Returns `(y, tangent, iterations)`.
    fn trial_at<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        from: &BranchPoint,
        to: &BranchPoint,
        sigma: f64,
    ) -> Option<Trial> {
        let mut y = hermite(from, to, sigma);
        let iters = self.correct(sys, &mut y, &from.tangent)?;
        let t = self.tangent(sys, &y, &from.tangent).ok()?;
        Some((y, t, iters))
    }

    /// The events in the step from point `after_point` (`from`) to `to`: at
    /// every sign change of a test, and, where a test keeps its sign, at a
    /// pair of zeros that the parabola through its values at `before` (the
    /// `(s, tests)` of the point before `from`), `from` and `to` predicts
    /// inside the step ([`Continuation::probe_pair`]).
    pub(crate) fn events_in_step<S: HbSystem + ?Sized, M: BranchMonitor + ?Sized>(
        &mut self,
        sys: &mut S,
        mon: &mut M,
        before: Option<(f64, &[f64])>,
        from: &BranchPoint,
        to: &BranchPoint,
        after_point: usize,
    ) -> Vec<LocatedEvent> {
        let mut events = Vec::new();
        for k in 0..mon.count() {
            let located = if from.tests[k] * to.tests[k] < 0.0 {
                self.locate(sys, mon, from, to, k).into_iter().collect()
            } else if let Some((s, tests)) = before {
                self.probe_pair(sys, mon, (s - from.s, tests[k]), from, to, k)
            } else {
                Vec::new()
            };
            events.extend(located.into_iter().map(|(point, jump)| LocatedEvent { index: k, point, after_point, jump }));
        }
        events
    }

    /// A pair of zeros of test `k` inside the step `from -> to`, where the
    /// test has one sign at both ends (and at `before`, `(sigma, value)` of
    /// the point before `from`): two zeros closer than the step leave no
    /// sign change to see. The parabola through the three samples nearest
    /// the smallest `|value|` ([`nearest_dip`]) predicts where the test turns back;
    /// a trial point there (corrected onto the branch) is probed, up to
    /// [`PAIR_PROBES`] times, until one has the other sign. Where no parabola
    /// turns back inside the step but the test comes within one step's change
    /// of zero ([`within_a_step_of_zero`]), the step's midpoint is probed
    /// first: a dip narrower than the step lies wherever the samples leave
    /// room, and the parabola through samples a step apart may put its vertex
    /// on the wrong side of the nearest one. Both zeros are then located as
    /// sign changes on either side of the probe with the other sign. Empty
    /// when neither rule calls for a probe or no probe finds the other sign.
    fn probe_pair<S: HbSystem + ?Sized, M: BranchMonitor + ?Sized>(
        &mut self,
        sys: &mut S,
        mon: &mut M,
        before: (f64, f64),
        from: &BranchPoint,
        to: &BranchPoint,
        k: usize,
    ) -> Vec<(BranchPoint, bool)> {
        let (n, h, f0) = (self.n, to.s - from.s, from.tests[k]);
        let mut samples = vec![before, (0.0, f0), (h, to.tests[k])];
        let resolution = mon.resolution(k);
        if samples.iter().any(|&(_, f)| !(f * f0 > 0.0) || f.abs() <= resolution) {
            return Vec::new();
        }
        let mut midpoint = within_a_step_of_zero(f0, to.tests[k]);
        for _ in 0..PAIR_PROBES {
            let sigma = match nearest_dip(&samples).filter(|&v| v > 0.0 && v < h) {
                Some(v) => v,
                None if midpoint => 0.5 * h,
                None => return Vec::new(),
            };
            midpoint = false;
            if samples.iter().any(|&(s, _)| (s - sigma).abs() <= self.opts.event_tol) {
                return Vec::new();
            }
            let Some((y, t, iters)) = self.trial_at(sys, from, to, sigma) else { return Vec::new() };
            PAIR_PROBES_TAKEN.fetch_add(1, Ordering::Relaxed);
            let value = mon.test(k, &y[..n], y[n], &t);
            // a test that only touches zero changes no sign: no event
            if !value.is_finite() || value == 0.0 {
                return Vec::new();
            }
            if value * f0 < 0.0 {
                let mut probe = untested(&y, t, from.s + sigma, iters);
                probe.tests = vec![f64::NAN; from.tests.len()];
                probe.tests[k] = value;
                let first = self.locate(sys, mon, from, &probe, k);
                let second = self.locate(sys, mon, &probe, to, k);
                return first.into_iter().chain(second).collect();
            }
            let at = samples.partition_point(|&(s, _)| s < sigma);
            samples.insert(at, (sigma, value));
        }
        Vec::new()
    }

    /// Illinois on `sigma in (0, h)` for a sign change of test `k` between
    /// `from` and `to`; every trial point is corrected onto the branch and
    /// only its test `k` evaluated, the located point gets all tests.
    /// `(point, jump)`: `jump` where the bracket closed on a jump of the test
    /// instead of a zero ([`is_jump`]). `None` when a trial point cannot be
    /// corrected or its test is not finite.
    pub(crate) fn locate<S: HbSystem + ?Sized, M: BranchMonitor + ?Sized>(
        &mut self,
        sys: &mut S,
        mon: &mut M,
        from: &BranchPoint,
        to: &BranchPoint,
        k: usize,
    ) -> Option<(BranchPoint, bool)> {
        let (n, tol) = (self.n, self.opts.event_tol);
        let ends = [(0.0, from.tests[k]), (to.s - from.s, to.tests[k])];
        let mut samples = ends.to_vec();
        let (sigma, (y, t, iters)) = fourier::roots::illinois(
            |sig| {
                let (y, t, iters) = self.trial_at(sys, from, to, sig)?;
                let v = mon.test(k, &y[..n], y[n], &t);
                samples.push((sig, v));
                v.is_finite().then_some((v, (y, t, iters)))
            },
            ends[0].0,
            ends[1].0,
            ends[0].1,
            ends[1].1,
            tol,
        )?;
        let jump = is_jump(&mut samples, ends);
        if !jump {
            let slope = slope_near(&samples, sigma, ends[1].0);
            if let Some((sigma, (y, t, iters), tests)) = self.polish(sys, mon, (from, to, k), (sigma, &y, &t), slope) {
                let point = BranchPoint { tests, ..untested(&y, t, from.s + sigma, iters) };
                return Some((point, jump));
            }
        }
        Some((self.make_point(mon, &y, t, from.s + sigma, iters), jump))
    }

    /// The zero `located` (`sigma`, point, tangent) of test `k` between
    /// `from` and `to` moved onto the zero of the monitor's precise test
    /// ([`BranchMonitor::precise_tests`]): secant steps from it (the first on
    /// `slope`, the test's slope there), every one a trial point corrected
    /// onto the branch, until a step is below [`POLISH_TOL`] and the precise
    /// test has fallen below [`POLISH_RESIDUAL`] of its value at `located` (a
    /// jump of the precise test shrinks the steps too, but not the value). A
    /// step below `POLISH_TOL` before the value has fallen is taken once (the
    /// first slope, a chord across the trial points, may be a few per cent
    /// off), on the slope before it.
    /// The polished trial with its precise tests; `None` (keep `located`)
    /// where the monitor has no precise test, where the precise test at
    /// `located` exceeds [`POLISH_DISAGREEMENT`] of the step's end values (it
    /// is then another evaluation, refined against series multipliers, not
    /// the same test more precisely), where the precise zero is within
    /// [`POLISH_TOL`] of it, or where the secant fails, leaves the step or
    /// does not settle in [`POLISH_STEPS`].
    fn polish<S: HbSystem + ?Sized, M: BranchMonitor + ?Sized>(
        &mut self,
        sys: &mut S,
        mon: &mut M,
        (from, to, k): (&BranchPoint, &BranchPoint, usize),
        (sigma, y, t): (f64, &[f64], &[f64]),
        mut slope: f64,
    ) -> Option<(f64, Trial, Vec<f64>)> {
        let (n, h, tol) = (self.n, to.s - from.s, self.opts.event_tol.max(POLISH_TOL));
        let width = mon.count() + mon.payload();
        let precise = |mon: &mut M, y: &[f64], t: &[f64]| {
            let mut tests = vec![0.0; width];
            if !mon.precise_tests(k, &y[..n], y[n], t, &mut tests) {
                return None;
            }
            POLISH_EVALUATIONS.fetch_add(1, Ordering::Relaxed);
            tests[k].is_finite().then_some(tests)
        };
        let first = precise(mon, y, t)?[k];
        // more than a finer monodromy can account for: another evaluation
        // (refined against series multipliers), not the same test sharper
        if first.abs() > POLISH_DISAGREEMENT * from.tests[k].abs().max(to.tests[k].abs()) {
            return None;
        }
        let (mut s0, mut f0) = (sigma, first);
        let (mut last, mut stepped_on) = (None, false);
        for _ in 0..POLISH_STEPS {
            let s1 = s0 - f0 / slope;
            if !(s1 > 0.0 && s1 < h) {
                return None;
            }
            let short = (s1 - s0).abs() <= tol;
            if short {
                // the precise zero within `tol` of the located one: keep that
                last.as_ref()?;
                if f0.abs() <= POLISH_RESIDUAL * first.abs() {
                    return last;
                }
                // not fallen after a step on: a jump, whose steps shrink but not its value
                if stepped_on {
                    return None;
                }
                // not fallen yet (a first slope too rough to land it): one step on
                stepped_on = true;
            }
            let trial = self.trial_at(sys, from, to, s1)?;
            let tests = precise(mon, &trial.0, &trial.1)?;
            let f1 = tests[k];
            // a chord shorter than `tol` is within the test's noise: the last slope stands
            if !short {
                slope = (f1 - f0) / (s1 - s0);
            }
            (s0, f0) = (s1, f1);
            last = Some((s1, trial, tests));
        }
        None
    }
}

/// The slope of a test at `sigma` from the Illinois `samples` (sorted by
/// `sigma`): the chord between the nearest samples on either side that are
/// at least `1e-6 h` away (closer ones are within the test's noise of each
/// other), the ends of the step `(0, h)` where there are none.
fn slope_near(samples: &[(f64, f64)], sigma: f64, h: f64) -> f64 {
    let gap = 1e-6 * h;
    let left = samples.iter().rev().find(|p| p.0 < sigma - gap).copied().unwrap_or(samples[0]);
    let right = samples.iter().find(|p| p.0 > sigma + gap).copied().unwrap_or(samples[samples.len() - 1]);
    (right.1 - left.1) / (right.0 - left.0)
}

/// Whether an Illinois run on the bracket `ends` closed on a jump: the test's
/// values on the two sides of the final bracket (the one pair of
/// neighbouring `samples` of opposite sign: each trial keeps the sign
/// change on one side of it) both stay above [`JUMP_RTOL`] of the larger
/// value at the ends. At a zero they are of the order of `|f'| event_tol`
/// plus the test's noise (the corrector's tolerance), far below.
fn is_jump(samples: &mut [(f64, f64)], ends: [(f64, f64); 2]) -> bool {
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let scale = JUMP_RTOL * ends[0].1.abs().max(ends[1].1.abs());
    samples.windows(2).any(|p| p[0].1 * p[1].1 < 0.0 && p[0].1.abs().min(p[1].1.abs()) > scale)
}

/// Where the test may turn back across zero between `samples` (sorted by
/// `sigma`, all of one sign): the vertex of the parabola through the sample
/// with the smallest `|f|` and its two neighbours, whenever the parabola
/// turns back there (curvature of the samples' sign). A parabola that dips
/// to the other sign predicts a pair of zeros; one that only comes nearer
/// zero than the samples (as every such vertex does) is probed too, since
/// the test's higher derivatives over the samples' span (two steps) can
/// lift a narrow dip's parabola above zero. (Until 2026-12-25 only a vertex
/// below a quarter of the smallest `|f|` was probed; the idler's
/// Neimark-Sacker pair at Omega 1.6135 / 1.6562, a dip of 0.043, then came
/// and went with the curve's first frequency and largest step; BENCHMARKS.md,
/// sixteenth pass.)
fn nearest_dip(samples: &[(f64, f64)]) -> Option<f64> {
    let smallest = (0..samples.len()).min_by(|&i, &j| samples[i].1.abs().total_cmp(&samples[j].1.abs()))?;
    let first = smallest.saturating_sub(1).min(samples.len().checked_sub(3)?);
    parabola_vertex(&samples[first..first + 3])
}

/// Whether a test with values `f0` and `f1` (one sign) at a step's ends comes
/// within one step's change of zero: `min(|f0|, |f1|) < |f1 - f0|`.
fn within_a_step_of_zero(f0: f64, f1: f64) -> bool {
    f0.abs().min(f1.abs()) < (f1 - f0).abs()
}

/// The vertex `sigma` of the parabola `q` through three samples
/// `(sigma, f)` of one sign, when it turns back towards that sign there.
/// Newton's form: `q = f0 + d01 (s - s0) + c (s - s0)(s - s1)`, vertex where `q' = 0`.
fn parabola_vertex(p: &[(f64, f64)]) -> Option<f64> {
    let [(s0, f0), (s1, f1), (s2, f2)] = [p[0], p[1], p[2]];
    let (d01, d12) = ((f1 - f0) / (s1 - s0), (f2 - f1) / (s2 - s1));
    let c = (d12 - d01) / (s2 - s0);
    if !(c * f1 > 0.0) {
        return None;
    }
    Some(0.5 * (s0 + s1) - d01 / (2.0 * c))
}

/// The sign of test `ev.index` just before the event `ev` among `events`:
/// its sign at the step's first point, flipped by every earlier event of the
/// same test in that step (the first zero of a pair found within one step).
pub(crate) fn sign_before(points: &[BranchPoint], events: &[LocatedEvent], ev: &LocatedEvent) -> f64 {
    let earlier = events
        .iter()
        .filter(|e| e.index == ev.index && e.after_point == ev.after_point && e.point.s < ev.point.s)
        .count();
    let sign = points[ev.after_point].tests[ev.index].signum();
    if earlier % 2 == 0 {
        sign
    } else {
        -sign
    }
}

/// Why a run ends at the point just accepted: it lies on the range's bound,
/// the monitor ended the branch there, it is too large, or the branch creeps.
pub(crate) fn stop_after(on_bound: bool, ended: bool, too_large: bool, stalled: bool) -> Option<StopReason> {
    if on_bound {
        Some(StopReason::RangeEnd)
    } else if ended {
        Some(StopReason::Rejoined)
    } else if too_large {
        Some(StopReason::NormLimit)
    } else if stalled {
        Some(StopReason::StepBelowMinimum)
    } else {
        None
    }
}

/// The run of consecutive creeping steps at the end of a branch
/// ([`ContinuationOptions::creep_points`]), counted from the points
/// themselves so that a resumed run stops where the uninterrupted one does.
pub(crate) struct Creep {
    limit: Option<usize>,
    short: f64,
    run: usize,
}

impl Creep {
    /// The count after `points` (a progress's points).
    pub(crate) fn after(o: &ContinuationOptions, points: &[BranchPoint]) -> Creep {
        let short = CREEP_STEPS * o.ds_min;
        let run = points.windows(2).rev().take_while(|w| w[1].s - w[0].s < short).count();
        Creep { limit: o.creep_points, short, run }
    }

    /// Count an accepted step of length `ds`; `true` once the run is long enough to stop.
    pub(crate) fn step(&mut self, ds: f64) -> bool {
        self.run = if ds < self.short { self.run + 1 } else { 0 };
        self.limit.is_some_and(|k| self.run >= k)
    }
}

/// The reference that picks the start tangent of a run leaving in
/// `direction` (`+1`: increasing `lambda`), for `n` unknowns.
pub(crate) fn leaving(n: usize, direction: f64) -> Vec<f64> {
    let mut reference = vec![0.0; n + 1];
    reference[n] = direction.signum();
    reference
}

/// The branch point at `y = (a, lambda)` without its tests.
pub(crate) fn untested(y: &[f64], tangent: Vec<f64>, s: f64, iters: usize) -> BranchPoint {
    let n = y.len() - 1;
    BranchPoint { a: y[..n].to_vec(), lambda: y[n], tangent, s, tests: Vec::new(), corrector_iterations: iters }
}

/// The monitor's test values and payload at `point`, into its `tests`.
pub(crate) fn fill_tests<M: BranchMonitor + ?Sized>(mon: &mut M, point: &mut BranchPoint) {
    let mut tests = vec![0.0; mon.count() + mon.payload()];
    mon.tests(&point.a, point.lambda, &point.tangent, &mut tests);
    point.tests = tests;
}

/// The cubic Hermite interpolant of `from` and `to` (their `y` and unit
/// tangents, `h = to.s - from.s`) at arclength offset `sigma` from `from`;
/// beyond `h` its extrapolation.
pub(crate) fn hermite(from: &BranchPoint, to: &BranchPoint, sigma: f64) -> Vec<f64> {
    let h = to.s - from.s;
    let th = sigma / h;
    let (h00, h10) = ((1.0 + 2.0 * th) * (1.0 - th).powi(2), th * (1.0 - th).powi(2));
    let (h01, h11) = (th * th * (3.0 - 2.0 * th), th * th * (th - 1.0));
    let (y0, y1) = (point_y(from), point_y(to));
    (0..y0.len()).map(|i| h00 * y0[i] + h10 * h * from.tangent[i] + h01 * y1[i] + h11 * h * to.tangent[i]).collect()
}

/// The corrector's start for a step `ds` from `last`: the cubic Hermite
/// extrapolation of `before` and `last` to `last.s + ds`, projected onto
/// the corrector's hyperplane through the tangent predictor `pred` normal to
/// `last`'s tangent.
fn hermite_start(before: &BranchPoint, last: &BranchPoint, ds: f64, pred: &[f64]) -> Vec<f64> {
    let mut y = hermite(before, last, last.s - before.s + ds);
    let off: f64 = last.tangent.iter().zip(&y).zip(pred).map(|((t, yi), p)| t * (yi - p)).sum();
    y.iter_mut().zip(&last.tangent).for_each(|(yi, t)| *yi -= off * t);
    y
}

/// `y = (a, lambda)` of a branch point.
fn point_y(p: &BranchPoint) -> Vec<f64> {
    p.a.iter().copied().chain(std::iter::once(p.lambda)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two zeros of one test in one step (a fold pair): the second is
    /// approached from the other sign; a zero in another step, or of another
    /// test, does not count.
    #[test]
    fn the_sign_before_a_zero_flips_after_a_zero_in_the_same_step() {
        let point = |s: f64, tests: Vec<f64>| BranchPoint {
            a: vec![],
            lambda: s,
            tangent: vec![],
            s,
            tests,
            corrector_iterations: 0,
        };
        let points = [point(0.0, vec![0.5, -1.0]), point(1.0, vec![0.4, 1.0]), point(2.0, vec![-0.3, 1.0])];
        let event = |index: usize, after_point: usize, s: f64| LocatedEvent {
            index,
            point: point(s, vec![0.0, 0.0]),
            after_point,
            jump: false,
        };
        let events = [event(0, 0, 0.3), event(1, 0, 0.5), event(0, 0, 0.7), event(0, 1, 1.5)];
        let signs: Vec<f64> = events.iter().map(|e| sign_before(&points, &events, e)).collect();
        assert_eq!(signs, [1.0, -1.0, -1.0, 1.0]);
    }

    /// The branch `a = lambda` (one unknown).
    struct Line;
    impl HbSystem for Line {
        fn dim(&self) -> usize {
            1
        }
        fn evaluate(
            &mut self,
            a: &[f64],
            lambda: f64,
            r: &mut [f64],
            jac: Option<&mut [f64]>,
            dr_dl: Option<&mut [f64]>,
        ) -> Result<(), SystemError> {
            r[0] = a[0] - lambda;
            jac.into_iter().for_each(|j| j[0] = 1.0);
            dr_dl.into_iter().for_each(|d| d[0] = -1.0);
            Ok(())
        }
    }

    /// The test `lambda - 0.5` on [`Line`], its precise test `precise(lambda)`,
    /// whose evaluations it counts.
    struct Precise<F: Fn(f64) -> f64> {
        precise: F,
        evaluations: usize,
    }
    impl<F: Fn(f64) -> f64> BranchMonitor for Precise<F> {
        fn count(&self) -> usize {
            1
        }
        fn tests(&mut self, _a: &[f64], lambda: f64, _t: &[f64], out: &mut [f64]) {
            out[0] = lambda - 0.5;
        }
        fn precise_tests(&mut self, _k: usize, _a: &[f64], lambda: f64, _t: &[f64], out: &mut [f64]) -> bool {
            self.evaluations += 1;
            out[0] = (self.precise)(lambda);
            true
        }
    }

    /// A curved precise test, `(lambda - z)(1 + 20 (lambda - z))`, its zero `z`
    /// a little away from the test's.
    fn curved(z: f64) -> Precise<impl Fn(f64) -> f64> {
        Precise { precise: move |l| (l - z) * (1.0 + 20.0 * (l - z)), evaluations: 0 }
    }

    /// A precise test that jumps across zero at `z` (a contact change).
    fn jump(z: f64) -> Precise<impl Fn(f64) -> f64> {
        Precise { precise: move |l| if l < z { -2e-9 } else { 2e-9 }, evaluations: 0 }
    }

    /// A polish whose first secant step, on a slope a few per cent off, leaves
    /// more than [`POLISH_RESIDUAL`] of the precise test steps on to its zero
    /// (it gave up there and kept the unpolished zero, 2e-9 away); a
    /// precise zero within [`POLISH_TOL`] of the located one keeps that; a
    /// jump of the precise test is not polished.
    #[test]
    fn a_polish_on_a_rough_first_slope_steps_on_to_the_precise_zero() {
        let diag = std::f64::consts::FRAC_1_SQRT_2;
        let point = |s: f64| BranchPoint {
            a: vec![s * diag],
            lambda: s * diag,
            tangent: vec![diag, diag],
            s,
            tests: vec![s * diag - 0.5],
            corrector_iterations: 0,
        };
        let (from, to) = (point(0.6), point(0.8));
        let sigma = 0.5 / diag - 0.6;
        let y = [0.5, 0.5];
        let mut c = Continuation::new(1, ContinuationOptions::default());
        for (zero, slope_error, polished) in
            [(0.5 + 2e-9, 1.03, true), (0.5 + 1e-12, 1.03, false), (0.5 + 4e-9, 1.0, true)]
        {
            let slope = diag * slope_error;
            let got = c.polish(&mut Line, &mut curved(zero), (&from, &to, 0), (sigma, &y, &to.tangent), slope);
            assert_eq!(got.is_some(), polished, "zero {zero}, slope off by {slope_error}");
            if let Some((_, (yp, _, _), tests)) = got {
                assert!((yp[1] - zero).abs() < 1e-12, "polished to {} for the zero at {zero}", yp[1]);
                assert!(tests[0].abs() < 1e-12, "precise test {} there", tests[0]);
            }
        }
        // a jump of the precise test: its steps shrink, its value does not
        // fall. Here the secant bounces until the steps run out; with the
        // jump 5e-11 past the located zero (a first step of 1.5e-10 across
        // it), the next step is below `POLISH_TOL`, is taken once, and the
        // polish stops at the one after: three precise evaluations.
        for (at, slope, evaluations) in [(1.3e-9, diag, POLISH_STEPS + 1), (5e-11, 2e-9 / 1.5e-10, 3)] {
            let mut mon = jump(0.5 + at);
            let got = c.polish(&mut Line, &mut mon, (&from, &to, 0), (sigma, &y, &to.tangent), slope);
            assert!(got.is_none(), "a jump polished to {:?}", got.map(|g| g.1 .0));
            assert_eq!(mon.evaluations, evaluations, "precise evaluations on the jump {at} away");
        }
    }

    /// `big x = e_n` refined on the factors of a nearby bordered matrix equals
    /// the factorised solve to rounding; factors far from `big` are refused.
    #[test]
    fn tangent_refinement_equals_the_factorised_solve() {
        let (n, m) = (23, 24);
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let base: Vec<f64> = (0..m * m).map(|k| next() + if k % (m + 1) == 0 { 4.0 } else { 0.0 }).collect();
        let shift: Vec<f64> = (0..m * m).map(|_| next()).collect();
        for (size, refined) in [(1e-7, true), (1e-4, true), (0.5, false)] {
            let mut c = Continuation::new(n, ContinuationOptions::default());
            c.big = base.iter().zip(&shift).map(|(b, s)| b + size * s).collect();
            c.lu.factor(&base, 1e-15).unwrap();
            c.factors_current = true;
            assert_eq!(c.tangent_by_refinement(), refined, "perturbation {size}");
            if refined {
                let mut want = vec![0.0; m];
                want[n] = 1.0;
                DenseLu::new(m).solve(&c.big, &mut want, 1e-15).unwrap();
                let err = c.rhs.iter().zip(&want).map(|(x, w)| (x - w).abs()).fold(0.0, f64::max);
                assert!(err < 1e-15 * max_abs(&want) * 10.0, "perturbation {size}: off by {err:e}");
            }
        }
    }
}
