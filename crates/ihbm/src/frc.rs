//! Frequency-response curves and parameter studies of the gear pair.
//!
//! Pseudo-arclength continuation ([`crate::continuation`]) of the
//! [`GearHb`] system in `Omega` or any [`Parameter`], with at every point the
//! extrema, the impact regime and the Floquet multipliers, and located events:
//!
//! | test function | event |
//! |---|---|
//! | `dlambda/ds` | fold (limit point; a jump in a sweep) |
//! | `det(M + I)` | period doubling (a real multiplier through -1) |
//! | `x_min - b`, `x_min + b`, `x_max - b` | grazing: impact-regime boundaries |

use crate::continuation::{Branch, BranchMonitor, Continuation, ContinuationError, ContinuationOptions, StopReason};
use crate::floquet::{floquet_multipliers, MonodromyOptions};
use crate::gear::{GearHb, GearParams, Parameter};
use crate::solution::{Regime, ResponseSummary};
use crate::system::HbSystem;
use backlash::{ContactFinder, ContactInterval};
use fourier::SeriesView;
use serde::{Deserialize, Serialize};

/// Kind of a located event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    Fold,
    PeriodDoubling,
    Grazing,
}

/// One located event on a curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurveEvent {
    pub kind: EventKind,
    /// What happens, e.g. `x_min = -b`, or for folds `jump_up` / `jump_down`
    /// (the turning point a sweep up / down jumps from).
    pub detail: String,
    /// Value of the continuation parameter (`Omega` for an FRC).
    pub lambda: f64,
    pub omega: f64,
    pub x_max: f64,
    pub x_min: f64,
    pub coeffs: Vec<f64>,
}

/// One point of a curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    pub lambda: f64,
    pub omega: f64,
    pub x_max: f64,
    pub x_min: f64,
    pub a0: f64,
    pub half_peak_to_peak: f64,
    pub harmonic_amplitudes: Vec<f64>,
    pub stable: bool,
    pub multipliers: [(f64, f64); 2],
    pub regime: Regime,
    pub coeffs: Vec<f64>,
}

/// A traced curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    pub parameter: Parameter,
    pub nu: usize,
    pub harmonics: usize,
    pub points: Vec<CurvePoint>,
    pub events: Vec<CurveEvent>,
    pub stop: StopReason,
}

/// Options of a curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurveOptions {
    pub harmonics: usize,
    pub nu: usize,
    pub continuation: ContinuationOptions,
    pub monodromy: MonodromyOptions,
}

impl Default for CurveOptions {
    fn default() -> Self {
        CurveOptions {
            harmonics: 11,
            nu: 1,
            continuation: ContinuationOptions::default(),
            monodromy: MonodromyOptions::default(),
        }
    }
}

/// Test functions of the gear branch.
struct GearMonitor {
    params: GearParams,
    parameter: Parameter,
    omega: f64,
    nu: usize,
    mono: MonodromyOptions,
    finder: ContactFinder,
    intervals: Vec<ContactInterval>,
}

const TEST_FOLD: usize = 0;
const TEST_PD: usize = 1;
const GRAZING: [&str; 3] = ["x_min = b", "x_min = -b", "x_max = b"];

impl GearMonitor {
    fn resolve(&self, lambda: f64) -> (f64, GearParams) {
        let mut p = self.params.clone();
        if self.parameter == Parameter::Omega {
            (lambda, p)
        } else {
            p.set(self.parameter, lambda);
            (self.omega, p)
        }
    }
}

impl BranchMonitor for GearMonitor {
    fn count(&self) -> usize {
        5
    }

    fn tests(&mut self, a: &[f64], lambda: f64, tangent: &[f64], out: &mut [f64]) {
        let (omega, p) = self.resolve(lambda);
        let x = SeriesView::new(a).expect("layout");
        let e = x.extrema();
        let _ = self.finder.find_into(x, p.backlash, &mut self.intervals);
        let f = floquet_multipliers(&p, omega, self.nu, &self.intervals, self.mono);
        let m = f.monodromy;
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        out[TEST_FOLD] = tangent[tangent.len() - 1];
        out[TEST_PD] = det + m[0][0] + m[1][1] + 1.0;
        out[2] = e.min - p.backlash;
        out[3] = e.min + p.backlash;
        out[4] = e.max - p.backlash;
    }
}

fn curve_point(
    params: &GearParams,
    parameter: Parameter,
    omega_fixed: f64,
    nu: usize,
    mono: MonodromyOptions,
    a: &[f64],
    lambda: f64,
) -> CurvePoint {
    let mut p = params.clone();
    let omega = if parameter == Parameter::Omega {
        lambda
    } else {
        p.set(parameter, lambda);
        omega_fixed
    };
    let s = ResponseSummary::of(a, p.backlash);
    let iv = backlash::contact_intervals(SeriesView::new(a).expect("layout"), p.backlash).expect("valid backlash");
    let f = floquet_multipliers(&p, omega, nu, &iv, mono);
    CurvePoint {
        lambda,
        omega,
        x_max: s.x_max,
        x_min: s.x_min,
        a0: s.mean,
        half_peak_to_peak: s.half_peak_to_peak,
        harmonic_amplitudes: s.harmonic_amplitudes,
        stable: f.stable,
        multipliers: f.multipliers,
        regime: s.regime,
        coeffs: a.to_vec(),
    }
}

/// Trace the gear response in `parameter` from `from` to `to` (either order),
/// at fixed `omega` unless the parameter is `Omega` itself. The start point is
/// solved from `guess` or from the linear guess.
pub fn trace(
    params: &GearParams,
    parameter: Parameter,
    omega: f64,
    from: f64,
    to: f64,
    guess: Option<&[f64]>,
    opts: &CurveOptions,
) -> Result<Curve, ContinuationError> {
    if !(from.is_finite() && to.is_finite()) || from == to {
        return Err(ContinuationError::Options(format!("range {from} .. {to} is empty or not finite")));
    }
    let mut sys = GearHb::new(params.clone(), opts.harmonics, opts.nu)?;
    sys.set_parameter(parameter, omega);
    let omega_start = if parameter == Parameter::Omega { from } else { omega };
    let mut start_params = params.clone();
    start_params.set(parameter, from);
    let a0 = match guess {
        Some(g) => g.to_vec(),
        None => crate::linear_guess(&start_params, omega_start, opts.harmonics, opts.nu).map_err(|e| match e {
            crate::SolveError::System(s) => ContinuationError::System(s),
            crate::SolveError::Newton(n) => ContinuationError::Start(n),
            other => ContinuationError::Options(other.to_string()),
        })?,
    };
    let mut co = opts.continuation;
    co.lambda_min = from.min(to);
    co.lambda_max = from.max(to);
    let mut mon = GearMonitor {
        params: params.clone(),
        parameter,
        omega,
        nu: opts.nu,
        mono: opts.monodromy,
        finder: ContactFinder::default(),
        intervals: Vec::new(),
    };
    let dim = sys.dim();
    let mut cont = Continuation::new(dim, co);
    let branch: Branch = cont.run(&mut sys, &mut mon, &a0, from, (to - from).signum())?;
    let points: Vec<CurvePoint> = branch
        .points
        .iter()
        .map(|bp| curve_point(params, parameter, omega, opts.nu, opts.monodromy, &bp.a, bp.lambda))
        .collect();
    let mut events = Vec::new();
    for ev in &branch.events {
        let bp = &ev.point;
        let cp = curve_point(params, parameter, omega, opts.nu, opts.monodromy, &bp.a, bp.lambda);
        let (kind, detail) = match ev.index {
            TEST_FOLD => {
                // the sign of d lambda/ds before the fold tells which end of the hysteresis it is
                let before = branch.points[ev.after_point].tangent[dim];
                (EventKind::Fold, if before > 0.0 { "jump_up" } else { "jump_down" }.to_string())
            }
            TEST_PD => (EventKind::PeriodDoubling, "multiplier -1".to_string()),
            k => (EventKind::Grazing, GRAZING[k - 2].to_string()),
        };
        events.push(CurveEvent {
            kind,
            detail,
            lambda: bp.lambda,
            omega: cp.omega,
            x_max: cp.x_max,
            x_min: cp.x_min,
            coeffs: bp.a.clone(),
        });
    }
    Ok(Curve { parameter, nu: opts.nu, harmonics: opts.harmonics, points, events, stop: branch.stop })
}

/// The frequency-response curve over `[from, to]` in `Omega`.
pub fn frequency_response(
    params: &GearParams,
    from: f64,
    to: f64,
    opts: &CurveOptions,
) -> Result<Curve, ContinuationError> {
    trace(params, Parameter::Omega, f64::NAN, from, to, None, opts)
}
