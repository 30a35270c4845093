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

use crate::continuation::{BranchMonitor, Continuation, ContinuationError, ContinuationOptions, StopReason};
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
    ContinuationOptions { lambda_min: within.0, lambda_max: within.1, max_norm: f64::INFINITY, ..opts }
}

/// Trace from `y0` at `p0` in the direction in which `p` moves towards `p_to`,
/// within `within = (p_lo, p_hi)` (the curve may turn back in `p`). Wherever the
/// curve crosses one of `stations`, a point corrected at exactly that `p` (Newton
/// at fixed `p` from the interpolated state) is inserted.
pub fn trace<S: HbSystem>(
    sys: &mut S,
    y0: &[f64],
    p0: f64,
    p_to: f64,
    within: (f64, f64),
    stations: &[f64],
    opts: ContinuationOptions,
) -> Result<(Vec<PlanePoint>, StopReason), ContinuationError> {
    let mut cont = Continuation::new(sys.dim(), options(opts, within));
    let branch = cont.run(sys, &mut NoEvents, y0, p0, (p_to - p0).signum())?;
    let last = sys.dim() - 1;
    let nopts = NewtonOptions { step_tol: opts.step_tol, residual_tol: opts.residual_tol, ..Default::default() };
    let mut newton = NewtonSolver::new(sys.dim(), nopts);
    let mut pts = Vec::with_capacity(branch.points.len());
    for (k, bp) in branch.points.iter().enumerate() {
        if k > 0 {
            let prev = &branch.points[k - 1];
            let mut crossed: Vec<(usize, f64)> = stations
                .iter()
                .enumerate()
                .filter(|(_, &s)| (prev.lambda - s) * (bp.lambda - s) < 0.0)
                .map(|(i, &s)| (i, s))
                .collect();
            // in the order met along the segment
            crossed.sort_by(|x, y| ((x.1 - prev.lambda).abs()).total_cmp(&(y.1 - prev.lambda).abs()));
            for (i, s) in crossed {
                let t = (s - prev.lambda) / (bp.lambda - prev.lambda);
                let mut y: Vec<f64> = prev.a.iter().zip(&bp.a).map(|(u, v)| u + t * (v - u)).collect();
                if newton.solve(sys, &mut y, s).is_ok() {
                    pts.push(PlanePoint { p: s, omega: y[last], station: Some(i) });
                }
            }
        }
        let station = stations.iter().position(|&s| s == bp.lambda);
        pts.push(PlanePoint { p: bp.lambda, omega: bp.a[last], station });
    }
    Ok((pts, branch.stop))
}

/// Trace the whole curve through `y0` at `p0` within `within`: both directions, joined.
pub fn trace_through<S: HbSystem>(
    sys: &mut S,
    y0: &[f64],
    p0: f64,
    within: (f64, f64),
    stations: &[f64],
    opts: ContinuationOptions,
) -> Result<PlaneCurve, ContinuationError> {
    let (lo, hi) = within;
    let mut points = Vec::new();
    let mut stops = [StopReason::RangeEnd; 2];
    if p0 > lo {
        let (down, stop) = trace(sys, y0, p0, lo, within, stations, opts)?;
        points.extend(down.into_iter().rev());
        stops[0] = stop;
    }
    if p0 < hi {
        let (up, stop) = trace(sys, y0, p0, hi, within, stations, opts)?;
        let skip = usize::from(!points.is_empty());
        points.extend(up.into_iter().skip(skip));
        stops[1] = stop;
    }
    Ok(PlaneCurve { points, stops })
}

/// The extended system of a fold or grazing boundary.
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
