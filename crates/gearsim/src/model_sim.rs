//! Event-driven integration of the generic model's ODE ([`crate::model_ode`]).
//!
//! The integrator is the generic [`Dopri5::integrate_with_events`] loop with
//! these event functions of `(t, y)`:
//!
//! ```text
//! u_e - b_e,  u_e + b_e     every element with a gap b_e > 0   (Restart: switch that element's piece)
//! u_e'                      every element                      (Continue: an extremum of u_e)
//! q_i'                      every coordinate                   (Continue: an extremum of q_i)
//! t - t_track                                                  (Continue: the state where tracking starts)
//! ```
//!
//! so every step integrates a smooth field, the switching times are located on
//! the dense output to ~1e-15 relative, and `max`/`min` of every deflection and
//! coordinate over `[t_track, t_end]` are taken over the end points and the
//! located interior extrema. The new piece of an element at its surface is the
//! crossing's direction (drive or back <-> separated), as for the spur pair
//! ([`crate::sim`]).

use crate::dopri::{Dopri5, Dopri5Options, EventAction, EventFunctions, OdeError, OdeSystem, Stats};
use crate::model_ode::{element_deflection, ModelOde};
use crate::sim::{piece_after, switched, SimOptions};
use backlash::ContactState;
use gearmodel::Element;

/// What one run of the model produced.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelRun {
    /// State at the end time (`2n`, or `2n + 4n^2` with the variational equation).
    pub y: Vec<f64>,
    /// Largest and smallest deflection `u_e` of every element on `[track_from, t_end]`.
    pub u_max: Vec<f64>,
    pub u_min: Vec<f64>,
    /// Largest and smallest coordinate `q_i` on `[track_from, t_end]`.
    pub q_max: Vec<f64>,
    pub q_min: Vec<f64>,
    /// Number of switching events handled.
    pub switches: usize,
    pub stats: Stats,
}

/// What an event function of [`Surfaces`] stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Watch {
    /// `u_e - level` for element `e`, `level = ±b_e`.
    Surface { element: usize, level: f64 },
    /// `u_e'` of element `e`.
    ElementRate(usize),
    /// `q_i'`.
    Velocity(usize),
    /// `t - t_track`.
    Track,
}

/// The event functions of one run.
struct Surfaces {
    elements: Vec<Element>,
    omega: f64,
    n: usize,
    track_from: f64,
    watch: Vec<Watch>,
    /// `(u_e, u_e')` of every element at the `(t, y)` of one evaluation,
    /// computed at its first watch (an element has up to three).
    at: Vec<Option<(f64, f64)>>,
}

impl Surfaces {
    /// The surfaces of every gapped element, and the extremum and tracking
    /// watches only when tracking starts before `t1` (they never alter a step,
    /// so a transient run without them takes the same steps, faster).
    fn new(ode: &ModelOde, track_from: f64, t1: f64) -> Self {
        let elements = ode.model().elements.clone();
        let n = ode.dof();
        let mut watch = Vec::new();
        for (e, el) in elements.iter().enumerate().filter(|(_, el)| el.has_gap()) {
            watch.push(Watch::Surface { element: e, level: el.gap });
            watch.push(Watch::Surface { element: e, level: -el.gap });
        }
        if track_from <= t1 {
            watch.extend((0..elements.len()).map(Watch::ElementRate));
            watch.extend((0..n).map(Watch::Velocity));
            watch.push(Watch::Track);
        }
        let at = vec![None; elements.len()];
        Surfaces { elements, omega: ode.omega(), n, track_from, watch, at }
    }
}

impl EventFunctions for Surfaces {
    fn count(&self) -> usize {
        self.watch.len()
    }

    fn eval(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        let Surfaces { elements, omega, n, track_from, watch, at } = self;
        at.iter_mut().for_each(|d| *d = None);
        let mut deflection =
            |e: usize| *at[e].get_or_insert_with(|| element_deflection(&elements[e], *omega, t, y, *n));
        for (o, w) in out.iter_mut().zip(watch.iter()) {
            *o = match *w {
                Watch::Surface { element, level } => deflection(element).0 - level,
                Watch::ElementRate(e) => deflection(e).1,
                Watch::Velocity(i) => y[*n + i],
                Watch::Track => t - *track_from,
            };
        }
    }
}

/// A simulator of one model at one frequency.
#[derive(Debug, Clone)]
pub struct ModelSim {
    pub ode: ModelOde,
    pub opts: SimOptions,
    solver: Dopri5,
}

impl ModelSim {
    pub fn new(mut ode: ModelOde, opts: SimOptions) -> Self {
        ode.piece = None;
        let dim = ode.dim();
        let mut o = Dopri5Options::new(dim, opts.rtol, opts.atol);
        o.h_max = opts.max_step_fraction * std::f64::consts::TAU / ode.omega();
        o.max_steps = opts.max_steps;
        ModelSim { ode, opts, solver: Dopri5::new(o) }
    }

    /// The piece every element starts in at `(t, y)`.
    fn initial_piece(&self, t: f64, y: &[f64]) -> Vec<ContactState> {
        let els = &self.ode.model().elements;
        (0..els.len())
            .map(|e| {
                let (u, du) = self.ode.deflection(e, t, y);
                if els[e].has_gap() {
                    piece_after(u, du, els[e].gap)
                } else {
                    ContactState::Drive
                }
            })
            .collect()
    }

    /// Integrate from `(t0, y0)` to `t1`, with event restarts at every element
    /// surface, tracking extrema of every `u_e` and `q_i` from `track_from`.
    pub fn run(&mut self, t0: f64, y0: &[f64], t1: f64, track_from: f64) -> Result<ModelRun, OdeError> {
        self.run_observed(t0, y0, t1, track_from, |_, _, _| {})
    }

    /// [`ModelSim::run`] that also returns the full state at each of `times`
    /// (ascending, within `[t0, t1]`), evaluated on the dense output of the
    /// step that contains it.
    pub fn run_sampled(
        &mut self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        track_from: f64,
        times: &[f64],
    ) -> Result<(ModelRun, Vec<Vec<f64>>), OdeError> {
        let inside = times.iter().all(|t| *t >= t0 && *t <= t1.max(t0));
        if !inside || times.windows(2).any(|w| !(w[0] <= w[1])) {
            return Err(OdeError::InvalidOption(format!("sample times must be ascending within [{t0}, {t1}]")));
        }
        let dim = y0.len();
        let mut samples: Vec<Vec<f64>> = Vec::with_capacity(times.len());
        let mut buf = vec![0.0; dim];
        let run = self.run_observed(t0, y0, t1, track_from, |ta, tb, solver| {
            while let Some(&t) = times.get(samples.len()) {
                if t > tb {
                    break;
                }
                solver.interpolate(t.max(ta), &mut buf);
                samples.push(buf.clone());
            }
        })?;
        // times at t0 when nothing was integrated
        while samples.len() < times.len() {
            samples.push(run.y.clone());
        }
        Ok((run, samples))
    }

    fn run_observed(
        &mut self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        track_from: f64,
        on_segment: impl FnMut(f64, f64, &Dopri5),
    ) -> Result<ModelRun, OdeError> {
        let dim = self.ode.dim();
        if y0.len() != dim {
            return Err(OdeError::InvalidOption(format!("initial state has {} entries, need {dim}", y0.len())));
        }
        let (ne, n) = (self.ode.model().elements.len(), self.ode.dof());
        let mut res = ModelRun {
            y: y0.to_vec(),
            u_max: vec![f64::NEG_INFINITY; ne],
            u_min: vec![f64::INFINITY; ne],
            q_max: vec![f64::NEG_INFINITY; n],
            q_min: vec![f64::INFINITY; n],
            switches: 0,
            stats: Stats::default(),
        };
        if t0 >= track_from {
            record(&self.ode, t0, y0, &mut res);
        }
        if !(t1 > t0) {
            return Ok(res);
        }
        let restart = self.opts.restart_at_switch;
        self.ode.piece = restart.then(|| self.initial_piece(t0, y0));
        let mut events = Surfaces::new(&self.ode, track_from, t1);
        let watch = events.watch.clone();
        let mut switches = 0;
        let on_event = |hit: &crate::dopri::EventHit, ode: &mut ModelOde| match watch[hit.index] {
            Watch::Surface { element, level } if restart => {
                let (u, du) = ode.deflection(element, hit.t, &hit.y);
                let b = ode.model().elements[element].gap;
                let Some(piece) = ode.piece.as_mut() else { return EventAction::Continue };
                piece[element] = switched(piece[element], level, u, du, b);
                switches += 1;
                EventAction::Restart
            }
            Watch::Surface { .. } => EventAction::Continue,
            _ => {
                if hit.t >= track_from {
                    record(ode, hit.t, &hit.y, &mut res);
                }
                EventAction::Continue
            }
        };
        let (_, y) =
            self.solver.integrate_with_events_observed(&mut self.ode, &mut events, t0, y0, t1, on_event, on_segment)?;
        if t1 >= track_from {
            record(&self.ode, t1, &y, &mut res);
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(OdeError::NonFiniteState { t: t1 });
        }
        res.y = y;
        res.switches = switches;
        res.stats = self.solver.stats;
        Ok(res)
    }
}

/// Fold the state at `t` into the extrema of `res`.
fn record(ode: &ModelOde, t: f64, y: &[f64], res: &mut ModelRun) {
    for e in 0..res.u_max.len() {
        let u = ode.deflection(e, t, y).0;
        res.u_max[e] = res.u_max[e].max(u);
        res.u_min[e] = res.u_min[e].min(u);
    }
    for i in 0..res.q_max.len() {
        res.q_max[i] = res.q_max[i].max(y[i]);
        res.q_min[i] = res.q_min[i].min(y[i]);
    }
}
