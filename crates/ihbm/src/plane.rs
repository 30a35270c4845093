//! Boundary curves in the (Omega, p) plane by two-parameter continuation.
//!
//! A codimension-one condition on a periodic solution (a grazing contact, a
//! fold of the frequency response) picks isolated frequencies on each curve
//! `r(a; Omega, p) = 0`. Appending the condition to the harmonic-balance
//! equations gives an extended system in `y = (a, extra unknowns, Omega)` with
//! `p` as the continuation parameter ([`crate::grazing::GrazingSystem`],
//! [`crate::fold::FoldSystem`]); the pseudo-arclength driver then follows the
//! boundary through turning points in `p`. Every extended system here keeps
//! `Omega` as its last unknown.

use crate::continuation::{
    hermite, BranchMonitor, BranchPoint, BranchProgress, Continuation, ContinuationError, ContinuationOptions,
    StopReason,
};
use crate::frc::{CurveEvent, EventKind};
use crate::gear::{GearParams, Parameter};
use crate::newton::{NewtonOptions, NewtonSolver};
use crate::system::HbSystem;
use serde::{Deserialize, Serialize};

/// One point of a boundary curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanePoint {
    pub p: f64,
    pub omega: f64,
    /// Index of the station (a requested value of `p`, e.g. a map row) this
    /// point was corrected onto exactly; `None` for the continuation's own points.
    pub station: Option<usize>,
}

/// A traced boundary curve, ordered along its arclength.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneCurve {
    pub points: Vec<PlanePoint>,
    /// Why each end of the curve ended: `[first point, last point]`.
    pub stops: [StopReason; 2],
}

struct NoEvents;

impl BranchMonitor for NoEvents {
    fn count(&self) -> usize {
        0
    }
    fn tests(&mut self, _: &[f64], _: f64, _: &[f64], _: &mut [f64]) {}
}

fn options(opts: ContinuationOptions, within: (f64, f64)) -> ContinuationOptions {
    let creep_points = opts.creep_points.or(Some(CREEP_POINTS));
    ContinuationOptions { lambda_min: within.0, lambda_max: within.1, max_norm: f64::INFINITY, creep_points, ..opts }
}

/// A boundary curve ends where this many consecutive steps stayed near the
/// minimal step ([`ContinuationOptions::creep_points`]): at a kink of the
/// boundary (its extended system loses smoothness where the contact
/// structure changes) the corrector fails at every longer step.
const CREEP_POINTS: usize = 64;

/// When a traced curve counts as closed: a segment `[y_(k-1), y_k]` of the
/// extended state passes the start point `y_0` closer than `fraction` times its
/// own length, the tangent at `y_k` has a positive product with the start
/// tangent, and the curve has been farther from `y_0` than `away` times the
/// segment length at some earlier point (so the first steps never count).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosureTest {
    pub fraction: f64,
    pub away: f64,
}

impl Default for ClosureTest {
    fn default() -> Self {
        // the chord of a step turning by at most `max_turn` = 0.35 rad misses the curve by < 0.05 of its length
        ClosureTest { fraction: 0.25, away: 4.0 }
    }
}

/// Points the driver takes between two closure checks.
const CLOSURE_CHUNK: usize = 256;

fn state(bp: &BranchPoint) -> impl Iterator<Item = f64> + '_ {
    bp.a.iter().copied().chain(std::iter::once(bp.lambda))
}

fn distance(u: &BranchPoint, v: &BranchPoint) -> f64 {
    state(u).zip(state(v)).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt()
}

/// Distance of `y_0` from the segment `[y_(k-1), y_k]`, and the segment length.
fn segment_distance(start: &BranchPoint, prev: &BranchPoint, next: &BranchPoint) -> (f64, f64) {
    let seg: Vec<f64> = state(next).zip(state(prev)).map(|(x, y)| x - y).collect();
    let to_start: Vec<f64> = state(start).zip(state(prev)).map(|(x, y)| x - y).collect();
    let len2: f64 = seg.iter().map(|d| d * d).sum();
    let t = (seg.iter().zip(&to_start).map(|(a, b)| a * b).sum::<f64>() / len2).clamp(0.0, 1.0);
    let d2: f64 = seg.iter().zip(&to_start).map(|(a, b)| (b - t * a).powi(2)).sum();
    (d2.sqrt(), len2.sqrt())
}

/// Scans a branch for its return to the start point, point by point as the branch grows.
struct ClosureScan {
    test: ClosureTest,
    checked: usize,
    away: bool,
}

impl ClosureScan {
    /// The first index `k` (not yet scanned) at which the segment ending at `k` closes the curve.
    fn closes(&mut self, points: &[BranchPoint]) -> Option<usize> {
        let start = points.first()?;
        for k in self.checked.max(1)..points.len() {
            let (d, len) = segment_distance(start, &points[k - 1], &points[k]);
            if !self.away {
                self.away = distance(start, &points[k]) > self.test.away * len;
                continue;
            }
            let same_way = points[k].tangent.iter().zip(&start.tangent).map(|(a, b)| a * b).sum::<f64>() > 0.0;
            if d < self.test.fraction * len && same_way {
                return Some(k);
            }
        }
        self.checked = points.len();
        None
    }
}

/// Forwards to a system, skipping an `accept` of the point accepted last (a
/// resumed run re-accepts its last point; a fold system re-normalises its
/// borders there, which would change the run in the last bits).
struct AcceptOnce<'a, S: HbSystem + ?Sized> {
    sys: &'a mut S,
    last: Vec<f64>,
}

impl<S: HbSystem + ?Sized> HbSystem for AcceptOnce<'_, S> {
    fn dim(&self) -> usize {
        self.sys.dim()
    }

    fn evaluate(
        &mut self,
        y: &[f64],
        lambda: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), crate::system::SystemError> {
        self.sys.evaluate(y, lambda, r, jac, dr_dl)
    }

    fn accept(&mut self, y: &[f64], lambda: f64) {
        let same = self.last.len() == y.len() + 1 && self.last[..y.len()] == *y && self.last[y.len()] == lambda;
        if !same {
            self.last.clear();
            self.last.extend_from_slice(y);
            self.last.push(lambda);
            self.sys.accept(y, lambda);
        }
    }
}

/// The branch from `y0` at `p0` in direction `dir`; with a closure test, run in
/// chunks of [`CLOSURE_CHUNK`] points (resumed exactly) and cut where the curve
/// closes: its points up to the closing segment and the start point again.
fn run_closing<S: HbSystem>(
    sys: &mut S,
    y0: &[f64],
    p0: f64,
    dir: f64,
    opts: ContinuationOptions,
    closure: Option<ClosureTest>,
) -> Result<(Vec<BranchPoint>, StopReason), ContinuationError> {
    let mut sys = AcceptOnce { sys, last: Vec::new() };
    let Some(test) = closure else {
        let branch = Continuation::new(sys.dim(), opts).run(&mut sys, &mut NoEvents, y0, p0, dir)?;
        return Ok((branch.points, branch.stop));
    };
    let mut scan = ClosureScan { test, checked: 0, away: false };
    let mut cont =
        Continuation::new(sys.dim(), ContinuationOptions { max_points: opts.max_points.min(CLOSURE_CHUNK), ..opts });
    let mut ds = opts.ds_initial;
    let mut branch = cont.run_observed(&mut sys, &mut NoEvents, y0, p0, dir, |p| ds = p.ds)?;
    loop {
        if let Some(k) = scan.closes(&branch.points) {
            let mut points = branch.points;
            points.truncate(k);
            let mut end = points[0].clone();
            end.s = points[k - 1].s + distance(&points[k - 1], &end);
            points.push(end);
            return Ok((points, StopReason::Closed));
        }
        if branch.stop != StopReason::PointLimit || branch.points.len() >= opts.max_points {
            return Ok((branch.points, branch.stop));
        }
        cont.opts.max_points = (branch.points.len() + CLOSURE_CHUNK).min(opts.max_points);
        let progress = BranchProgress { points: branch.points, events: branch.events, ds };
        branch = cont.resume(&mut sys, &mut NoEvents, progress, |p| ds = p.ds)?;
    }
}

/// Trace from `y0` at `p0` in the direction in which `p` moves towards `p_to`,
/// within `within = (p_lo, p_hi)` (the curve may turn back in `p`), stopping as
/// [`StopReason::Closed`] when the curve comes back to its start ([`ClosureTest::default`]).
/// Wherever the curve crosses one of `stations`, a point corrected at exactly that
/// `p` ([`onto_station`]) is inserted.
pub fn trace<S: HbSystem>(
    sys: &mut S,
    y0: &[f64],
    p0: f64,
    p_to: f64,
    within: (f64, f64),
    stations: &[f64],
    opts: ContinuationOptions,
) -> Result<(Vec<PlanePoint>, StopReason), ContinuationError> {
    trace_closing(sys, y0, p0, p_to, within, stations, opts, Some(ClosureTest::default()))
}

/// [`trace`] with the given closure test (`None`: never closed).
#[allow(clippy::too_many_arguments)]
pub fn trace_closing<S: HbSystem>(
    sys: &mut S,
    y0: &[f64],
    p0: f64,
    p_to: f64,
    within: (f64, f64),
    stations: &[f64],
    opts: ContinuationOptions,
    closure: Option<ClosureTest>,
) -> Result<(Vec<PlanePoint>, StopReason), ContinuationError> {
    let (points, stop) = run_closing(sys, y0, p0, (p_to - p0).signum(), options(opts, within), closure)?;
    let last = sys.dim() - 1;
    let nopts = NewtonOptions { step_tol: opts.step_tol, residual_tol: opts.residual_tol, ..Default::default() };
    let mut newton = NewtonSolver::new(sys.dim(), nopts);
    let mut pts = Vec::with_capacity(points.len());
    for (k, bp) in points.iter().enumerate() {
        if k > 0 {
            let prev = &points[k - 1];
            let mut crossed: Vec<(usize, f64)> = stations
                .iter()
                .enumerate()
                .filter(|(_, &s)| (prev.lambda - s) * (bp.lambda - s) < 0.0)
                .map(|(i, &s)| (i, s))
                .collect();
            // in the order met along the segment
            crossed.sort_by(|x, y| ((x.1 - prev.lambda).abs()).total_cmp(&(y.1 - prev.lambda).abs()));
            for (i, s) in crossed {
                if let Some(omega) = onto_station(sys, &mut newton, prev, bp, s) {
                    pts.push(PlanePoint { p: s, omega, station: Some(i) });
                }
            }
        }
        let station = stations.iter().position(|&s| s == bp.lambda);
        pts.push(PlanePoint { p: bp.lambda, omega: bp.a[last], station });
    }
    Ok((pts, stop))
}

/// The curve's `Omega` at `p = s` between the consecutive points `prev` and
/// `next` that bracket it: Newton at fixed `p` from the cubic Hermite
/// interpolant of the two points and their tangents where its own `p` is
/// `s` (`O(h^4)` off the curve; [`station_arclength`]), or from the chord
/// where that fails. `None` when neither converges.
fn onto_station<S: HbSystem>(
    sys: &mut S,
    newton: &mut NewtonSolver,
    prev: &BranchPoint,
    next: &BranchPoint,
    s: f64,
) -> Option<f64> {
    let t = (s - prev.lambda) / (next.lambda - prev.lambda);
    let n = prev.a.len();
    let curved = station_arclength(prev, next, s).map(|sigma| hermite(prev, next, sigma)[..n].to_vec());
    let chord = || prev.a.iter().zip(&next.a).map(|(u, v)| u + t * (v - u)).collect();
    for mut y in curved.into_iter().chain(std::iter::once_with(chord)) {
        if newton.solve(sys, &mut y, s).is_ok() {
            return Some(y[n - 1]);
        }
    }
    None
}

/// The arclength offset `sigma` from `prev` at which the `p` (last)
/// component of the Hermite interpolant of `prev` and `next` equals `s`:
/// secant steps from the chord's fraction of the step, `None` where they
/// leave the step or do not settle to `1e-12` of it in eight.
fn station_arclength(prev: &BranchPoint, next: &BranchPoint, s: f64) -> Option<f64> {
    let h = next.s - prev.s;
    let p_at = |sigma: f64| hermite(prev, next, sigma).last().copied().unwrap_or(f64::NAN) - s;
    let (mut a, mut fa) = (0.0, prev.lambda - s);
    let mut b = h * (s - prev.lambda) / (next.lambda - prev.lambda);
    for _ in 0..8 {
        let fb = p_at(b);
        if fb == 0.0 {
            return Some(b);
        }
        let c = b - fb * (b - a) / (fb - fa);
        if !(c > 0.0 && c < h) {
            return None;
        }
        if (c - b).abs() <= 1e-12 * h {
            return Some(c);
        }
        (a, fa, b) = (b, fb, c);
    }
    None
}

/// Trace the whole curve through `y0` at `p0` within `within`: both directions,
/// joined; a curve that closes in the first direction is its one loop.
pub fn trace_through<S: HbSystem + Clone + Send>(
    sys: &mut S,
    y0: &[f64],
    p0: f64,
    within: (f64, f64),
    stations: &[f64],
    opts: ContinuationOptions,
) -> Result<PlaneCurve, ContinuationError> {
    trace_through_closing(sys, y0, p0, within, stations, opts, Some(ClosureTest::default()))
}

/// [`trace_through`] with the given closure test (`None`: never closed).
///
/// Where both directions are needed they are traced at once, the second on a
/// thread of its own with a copy of `sys` as it is at the start (so neither
/// direction depends on where the other ended); the second is traced to its
/// end and then discarded when the first closes the curve (or fails).
pub fn trace_through_closing<S: HbSystem + Clone + Send>(
    sys: &mut S,
    y0: &[f64],
    p0: f64,
    within: (f64, f64),
    stations: &[f64],
    opts: ContinuationOptions,
    closure: Option<ClosureTest>,
) -> Result<PlaneCurve, ContinuationError> {
    let (lo, hi) = within;
    let trace_to = |sys: &mut S, end: f64| trace_closing(sys, y0, p0, end, within, stations, opts, closure);
    let (down, up) = if p0 > lo && p0 < hi {
        let mut up_sys = sys.clone();
        std::thread::scope(|scope| {
            let up = scope.spawn(|| trace_to(&mut up_sys, hi));
            let down = trace_to(sys, lo);
            (Some(down), Some(up.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))))
        })
    } else {
        ((p0 > lo).then(|| trace_to(sys, lo)), (p0 < hi).then(|| trace_to(sys, hi)))
    };
    let mut points = Vec::new();
    let mut stops = [StopReason::RangeEnd; 2];
    if let Some(down) = down {
        let (down, stop) = down?;
        points.extend(down.into_iter().rev());
        stops[0] = stop;
        if stop == StopReason::Closed {
            return Ok(PlaneCurve { points, stops: [StopReason::Closed; 2] });
        }
    }
    if let Some(up) = up {
        let (up, stop) = up?;
        if stop == StopReason::Closed {
            // the loop passes through whatever the first direction traced
            return Ok(PlaneCurve { points: up, stops: [StopReason::Closed; 2] });
        }
        let skip = usize::from(!points.is_empty());
        points.extend(up.into_iter().skip(skip));
        stops[1] = stop;
    }
    Ok(PlaneCurve { points, stops })
}

/// The extended system of a fold or grazing boundary.
#[derive(Clone)]
pub enum BoundarySystem {
    Fold(Box<crate::fold::FoldSystem>),
    Grazing(Box<crate::grazing::GrazingSystem>),
}

impl BoundarySystem {
    /// The system for the boundary through `event` (a fold or grazing event of
    /// an `Omega`-curve computed at parameter value `p0`) and its start point.
    pub fn start(
        params: &GearParams,
        parameter: Parameter,
        p0: f64,
        event: &CurveEvent,
        nu: usize,
    ) -> Result<(Self, Vec<f64>), ContinuationError> {
        match event.kind {
            EventKind::Fold => crate::fold::start(params, parameter, p0, event, nu)
                .map(|(s, y)| (BoundarySystem::Fold(Box::new(s)), y)),
            EventKind::Grazing => crate::grazing::start(params, parameter, p0, event, nu)
                .map(|(s, y)| (BoundarySystem::Grazing(Box::new(s)), y)),
            EventKind::PeriodDoubling => {
                Err(ContinuationError::Options("period-doubling curves are not traced in the plane".into()))
            }
        }
    }

    fn inner(&mut self) -> &mut dyn HbSystem {
        match self {
            BoundarySystem::Fold(s) => s.as_mut(),
            BoundarySystem::Grazing(s) => s.as_mut(),
        }
    }
}

impl HbSystem for BoundarySystem {
    fn dim(&self) -> usize {
        match self {
            BoundarySystem::Fold(s) => s.dim(),
            BoundarySystem::Grazing(s) => s.dim(),
        }
    }

    fn evaluate(
        &mut self,
        y: &[f64],
        lambda: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), crate::system::SystemError> {
        self.inner().evaluate(y, lambda, r, jac, dr_dl)
    }

    fn accept(&mut self, y: &[f64], lambda: f64) {
        self.inner().accept(y, lambda)
    }
}

/// The boundary curve (fold or grazing, by the event's kind) through `event`,
/// an event of an `Omega`-curve computed at parameter value `p0`: traced over
/// `within` in both directions, with a point exactly on every station.
pub fn trace_event_through(
    params: &GearParams,
    parameter: Parameter,
    p0: f64,
    event: &CurveEvent,
    nu: usize,
    within: (f64, f64),
    stations: &[f64],
    opts: ContinuationOptions,
) -> Result<PlaneCurve, ContinuationError> {
    let (mut sys, y) = BoundarySystem::start(params, parameter, p0, event, nu)?;
    trace_through(&mut sys, &y, p0, within, stations, opts)
}

/// The boundary through `event` from `p0` towards `p_to` only (within the
/// interval between them), starting at `p0`.
pub fn trace_event(
    params: &GearParams,
    parameter: Parameter,
    p0: f64,
    event: &CurveEvent,
    nu: usize,
    p_to: f64,
    opts: ContinuationOptions,
) -> Result<Vec<PlanePoint>, ContinuationError> {
    let (mut sys, y) = BoundarySystem::start(params, parameter, p0, event, nu)?;
    Ok(trace(&mut sys, &y, p0, p_to, (p0.min(p_to), p0.max(p_to)), &[], opts)?.0)
}
