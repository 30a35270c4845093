//! Event-driven integration of the gear ODE.
//!
//! With [`SimOptions::restart_at_switch`] the integrator stops at every crossing
//! of the switching surfaces `x = +b`, `x = -b` (located on the dense output to
//! ~1e-14 in `t`), switches the smooth piece of the field and restarts there, so
//! every step integrates a smooth right-hand side. Without it the plain
//! piecewise field is integrated and accuracy stalls at the kinks.
//! Extrema of `x` are located as roots of `v = x'` on the dense output.
//! The loop is the generic [`Dopri5::integrate_with_events_observed`] (the one
//! the generic model uses, docs/theory.md 5.3.1): the surfaces are its event
//! functions, the extrema and output samples its segment observer.

use crate::dopri::{
    locate_root, Dopri5, Dopri5Options, EventAction, EventFunctions, EventHit, OdeError, OdeSystem, Stats,
};
use crate::model::GearOde;
use backlash::ContactState;
use serde::{Deserialize, Serialize};

/// Accuracy and event options of a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimOptions {
    pub rtol: f64,
    pub atol: f64,
    /// Stop and restart at `x = ±b` (recommended).
    pub restart_at_switch: bool,
    /// Largest step as a fraction of the forcing period `2 pi / Omega`.
    pub max_step_fraction: f64,
    pub max_steps: usize,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions { rtol: 1e-10, atol: 1e-12, restart_at_switch: true, max_step_fraction: 0.05, max_steps: 50_000_000 }
    }
}

/// What one run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// State at the end time (6 entries with the variational equation).
    pub y: Vec<f64>,
    /// Largest and smallest `x` seen on `[track_from, t_end]`.
    pub x_max: f64,
    pub x_min: f64,
    /// Number of switching events handled.
    pub switches: usize,
    /// `(t, x, v)` at each requested output time.
    pub samples: Vec<[f64; 3]>,
    pub stats: Stats,
}

/// The smooth piece to start in at `(x, v)`: the position decides away from
/// the surfaces `x = ±b`, the direction of motion on them. Used for every
/// clearance element of the generic model too, with `(x, v) = (u_e, u_e')`.
pub(crate) fn piece_after(x: f64, v: f64, b: f64) -> ContactState {
    let tol = 1e-12 * (1.0 + b);
    if x > b + tol {
        ContactState::Drive
    } else if x < -b - tol {
        ContactState::Back
    } else if x.abs() < b - tol {
        ContactState::Separated
    } else if x > 0.0 && v > 0.0 {
        ContactState::Drive
    } else if x < 0.0 && v < 0.0 {
        ContactState::Back
    } else {
        ContactState::Separated
    }
}

/// The piece of a clearance after its deflection crossed the surface at
/// `level` (`+b` or `-b`) out of `piece`: separated -> drive or back by the
/// surface, drive or back -> separated. A crossing the current piece cannot
/// make (rounding at a start on the surface) is decided from the state.
pub(crate) fn switched(piece: ContactState, level: f64, u: f64, du: f64, b: f64) -> ContactState {
    match (piece, level > 0.0) {
        (ContactState::Separated, true) => ContactState::Drive,
        (ContactState::Separated, false) => ContactState::Back,
        (ContactState::Drive, true) | (ContactState::Back, false) => ContactState::Separated,
        _ => piece_after(u, du, b),
    }
}

/// The switching surfaces `x - b` and `x + b` as event functions (none
/// without restarts: then the plain piecewise field is integrated).
struct Surfaces {
    b: f64,
    restart: bool,
}

impl Surfaces {
    /// The surface level of event function `k`.
    fn level(&self, k: usize) -> f64 {
        if k == 0 {
            self.b
        } else {
            -self.b
        }
    }
}

impl EventFunctions for Surfaces {
    fn count(&self) -> usize {
        if self.restart {
            2
        } else {
            0
        }
    }

    fn eval(&mut self, _t: f64, y: &[f64], out: &mut [f64]) {
        if let [upper, lower] = out {
            *upper = y[0] - self.b;
            *lower = y[0] + self.b;
        }
    }
}

/// A simulator of one gear model at one frequency.
#[derive(Debug, Clone)]
pub struct GearSim {
    pub ode: GearOde,
    pub opts: SimOptions,
    solver: Dopri5,
}

impl GearSim {
    pub fn new(mut ode: GearOde, opts: SimOptions) -> Result<Self, OdeError> {
        if !(ode.omega.is_finite() && ode.omega > 0.0) {
            return Err(OdeError::InvalidOption(format!("omega = {}: must be finite and > 0", ode.omega)));
        }
        ode.params.validate().map_err(|e| OdeError::InvalidOption(e.to_string()))?;
        ode.piece = None;
        let dim = ode.dim();
        let mut o = Dopri5Options::new(dim, opts.rtol, opts.atol);
        o.h_max = opts.max_step_fraction * std::f64::consts::TAU / ode.omega;
        o.max_steps = opts.max_steps;
        Ok(GearSim { ode, opts, solver: Dopri5::new(o) })
    }

    /// Integrate from `(t0, y0)` to `t1`, tracking extrema of `x` from `track_from`
    /// and sampling at the sorted times `outputs` (within `[t0, t1]`), on the
    /// generic event loop [`Dopri5::integrate_with_events_observed`].
    pub fn run(
        &mut self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        track_from: f64,
        outputs: &[f64],
    ) -> Result<RunResult, OdeError> {
        let b = self.ode.params.backlash;
        let restart = self.opts.restart_at_switch;
        let dim = self.ode.dim();
        if y0.len() != dim {
            return Err(OdeError::InvalidOption(format!("initial state has {} entries, need {dim}", y0.len())));
        }
        self.solver.stats = Stats::default();
        self.ode.piece = restart.then(|| piece_after(y0[0], y0[1], b));
        let mut res = RunResult {
            y: y0.to_vec(),
            x_max: f64::NEG_INFINITY,
            x_min: f64::INFINITY,
            switches: 0,
            samples: Vec::new(),
            stats: Stats::default(),
        };
        if t0 >= track_from {
            res.x_max = y0[0];
            res.x_min = y0[0];
        }
        if !(t1 > t0) {
            return Ok(res);
        }
        let mut surfaces = Surfaces { b, restart };
        let mut next_out = outputs.iter().position(|&t| t >= t0).unwrap_or(outputs.len());
        let (mut switches, mut extrema, mut samples) = (0, [res.x_max, res.x_min], Vec::new());
        let levels = [surfaces.level(0), surfaces.level(1)];
        let on_switch = |hit: &EventHit, ode: &mut GearOde| {
            let Some(piece) = ode.piece.as_mut() else { return EventAction::Continue };
            *piece = switched(*piece, levels[hit.index], hit.y[0], hit.y[1], b);
            switches += 1;
            EventAction::Restart
        };
        let on_segment = |ta: f64, tb: f64, s: &Dopri5| {
            if tb >= track_from {
                track_extrema(s, ta.max(track_from), tb, &mut extrema);
            }
            while next_out < outputs.len() && outputs[next_out] <= tb {
                let t = outputs[next_out];
                samples.push([t, s.interpolate_component(t, 0), s.interpolate_component(t, 1)]);
                next_out += 1;
            }
        };
        let (_, y) = self.solver.integrate_with_events_observed(
            &mut self.ode,
            &mut surfaces,
            t0,
            y0,
            t1,
            on_switch,
            on_segment,
        )?;
        if y.iter().any(|v| !v.is_finite()) {
            return Err(OdeError::NonFiniteState { t: t1 });
        }
        [res.x_max, res.x_min] = extrema;
        res.y = y;
        res.switches = switches;
        res.samples = samples;
        res.stats = self.solver.stats;
        Ok(res)
    }
}

/// Fold the extrema of `x` over `[lo, tb]` of the solver's dense output into
/// `[max, min]`: the end points and the root of `v = x'` when `v` changes sign.
/// Watching each segment (not each whole step) keeps an extremum just before
/// a switch that truncates the step.
fn track_extrema(s: &Dopri5, lo: f64, tb: f64, extrema: &mut [f64; 2]) {
    let mut fold = |x: f64| {
        extrema[0] = extrema[0].max(x);
        extrema[1] = extrema[1].min(x);
    };
    fold(s.interpolate_component(lo, 0));
    fold(s.interpolate_component(tb, 0));
    let (va, vb) = (s.interpolate_component(lo, 1), s.interpolate_component(tb, 1));
    if va * vb < 0.0 {
        let te = locate_root(|t| s.interpolate_component(t, 1), lo, tb, 1e-15 * tb.abs().max(1.0));
        fold(s.interpolate_component(te, 0));
    }
}
