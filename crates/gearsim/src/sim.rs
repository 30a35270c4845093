//! Event-driven integration of the gear ODE.
//!
//! With [`SimOptions::restart_at_switch`] the integrator stops at every crossing
//! of the switching surfaces `x = +b`, `x = -b` (located on the dense output to
//! ~1e-14 in `t`), switches the smooth piece of the field and restarts there, so
//! every step integrates a smooth right-hand side. Without it the plain
//! piecewise field is integrated and accuracy stalls at the kinks.
//! Extrema of `x` are located as roots of `v = x'` on the dense output.

use crate::dopri::{locate_root, Dopri5, Dopri5Options, OdeError, OdeSystem, Stats, StepOutcome};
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

/// A simulator of one gear model at one frequency.
#[derive(Debug, Clone)]
pub struct GearSim {
    pub ode: GearOde,
    pub opts: SimOptions,
    solver: Dopri5,
    buf: Vec<f64>,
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
        Ok(GearSim { ode, opts, solver: Dopri5::new(o), buf: vec![0.0; dim] })
    }

    /// Integrate from `(t0, y0)` to `t1`, tracking extrema of `x` from `track_from`
    /// and sampling at the sorted times `outputs` (within `[t0, t1]`).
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
        self.ode.piece = if restart { Some(piece_after(y0[0], y0[1], b)) } else { None };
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
        let mut next_out = outputs.iter().position(|&t| t >= t0).unwrap_or(outputs.len());
        if !(t1 > t0) {
            return Ok(res);
        }
        self.solver.init(&mut self.ode, t0, y0, t1, 0.0)?;
        loop {
            let outcome = self.solver.step(&mut self.ode)?;
            let (ta, mut tb) = (self.solver.t_old(), self.solver.t());
            // switching event inside this step?
            let mut event: Option<f64> = None;
            if restart {
                let piece = self.ode.piece.expect("restart mode");
                let xa = self.solver.interpolate_component(ta, 0);
                let xb = self.solver.interpolate_component(tb, 0);
                let left = |x: f64| match piece {
                    ContactState::Drive => b - x,           // leaving drive when x < b
                    ContactState::Back => x + b,            // leaving back when x > -b
                    ContactState::Separated => x.abs() - b, // entering contact when |x| > b
                };
                let (ga, gb) = (left(xa), left(xb));
                // for the separated piece a step can go from below -b... handle each surface
                let mut candidates: [Option<f64>; 2] = [None, None];
                match piece {
                    ContactState::Separated => {
                        if (xb - b) > 0.0 && (xa - b) <= 0.0 {
                            candidates[0] = Some(locate_root(
                                |t| self.solver.interpolate_component(t, 0) - b,
                                ta,
                                tb,
                                1e-15 * tb.abs().max(1.0),
                            ));
                        }
                        if (xb + b) < 0.0 && (xa + b) >= 0.0 {
                            candidates[1] = Some(locate_root(
                                |t| self.solver.interpolate_component(t, 0) + b,
                                ta,
                                tb,
                                1e-15 * tb.abs().max(1.0),
                            ));
                        }
                    }
                    _ => {
                        if gb > 0.0 && ga <= 0.0 {
                            let lvl = if piece == ContactState::Drive { b } else { -b };
                            candidates[0] = Some(locate_root(
                                |t| self.solver.interpolate_component(t, 0) - lvl,
                                ta,
                                tb,
                                1e-15 * tb.abs().max(1.0),
                            ));
                        }
                    }
                }
                event = candidates.iter().flatten().cloned().reduce(f64::min);
                if let Some(te) = event {
                    tb = te;
                }
            }
            // extrema: roots of v on [ta, tb]
            if tb >= track_from {
                let lo = ta.max(track_from);
                for t in [lo, tb] {
                    let x = self.solver.interpolate_component(t, 0);
                    res.x_max = res.x_max.max(x);
                    res.x_min = res.x_min.min(x);
                }
                let (va, vb) = (self.solver.interpolate_component(lo, 1), self.solver.interpolate_component(tb, 1));
                if va * vb < 0.0 {
                    let te =
                        locate_root(|t| self.solver.interpolate_component(t, 1), lo, tb, 1e-15 * tb.abs().max(1.0));
                    let x = self.solver.interpolate_component(te, 0);
                    res.x_max = res.x_max.max(x);
                    res.x_min = res.x_min.min(x);
                }
            }
            while next_out < outputs.len() && outputs[next_out] <= tb {
                let t = outputs[next_out];
                res.samples.push([t, self.solver.interpolate_component(t, 0), self.solver.interpolate_component(t, 1)]);
                next_out += 1;
            }
            if let Some(te) = event {
                self.solver.interpolate(te, &mut self.buf);
                let h = self.solver.h();
                let x = self.buf[0];
                // the crossing direction decides the new piece
                let new_piece = match self.ode.piece.expect("restart mode") {
                    ContactState::Separated => {
                        if x > 0.0 {
                            ContactState::Drive
                        } else {
                            ContactState::Back
                        }
                    }
                    _ => ContactState::Separated,
                };
                self.ode.piece = Some(new_piece);
                res.switches += 1;
                let y = std::mem::take(&mut self.buf);
                let restarted = self.solver.init(&mut self.ode, te, &y, t1, h);
                self.buf = y;
                restarted?;
                continue;
            }
            if outcome == StepOutcome::Finished {
                break;
            }
        }
        res.y.copy_from_slice(self.solver.y());
        res.stats = self.solver.stats;
        if res.y.iter().any(|v| !v.is_finite()) {
            return Err(OdeError::NonFiniteState { t: t1 });
        }
        Ok(res)
    }
}
