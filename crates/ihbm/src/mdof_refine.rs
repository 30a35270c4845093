//! Switching-time refinement of an orbit of the generic model (docs/theory.md
//! section 4.3.4.3).
//!
//! The multipliers of an impacting orbit depend on the orbit only through its
//! switching times, and those of a series truncated at `N` harmonics are off by
//! `O(N^-3)` (section 4.3.4.2). Between two switching times the contact set is
//! fixed and the equation of motion is linear in `y = (q, q')`:
//!
//! ```text
//! y' = A(t) y + [0; M^-1 r(t)],
//! r(t) = F(tau) + sum_e w_e [g_e(tau) a_e(tau) + c_e Omega s_e'(tau)],   tau = Omega t,
//! ```
//!
//! with `a_e = s_e + b_e` in drive contact, `s_e - b_e` in back contact, `s_e`
//! for a spring and `0` (no stiffness either) while separated; `A(t)` is the
//! matrix of the variational equation (section 4.2.4). Keeping the orbit's
//! sequence of contact sets, the unknowns `z = (y(t0), s_1 .. s_m)` solve
//!
//! ```text
//! y(t0 + T; z) - y(t0) = 0,    u_{e_k}(s_k; z) - sigma_k b_{e_k} = 0    (k = 1 .. m),
//! ```
//!
//! (`sigma_k = +1` at a drive-flank switch, `-1` at a back-flank one) by Newton
//! from the harmonic-balance orbit, `t0` the middle of the longest piece. The
//! flow of a piece is that of the augmented linear system of `(y, 1)` in
//! Magnus-4 steps on a grid of cells fixed in time (at most the monodromy's
//! step; partial steps between a switching time and its nearest grid
//! points), so the refined switching times are those of the piecewise-linear
//! orbit to the accuracy of those steps, and the monodromy on them gives its
//! multipliers (along a curve, the monodromy from `t0` that Newton's last
//! Jacobian holds). Newton's passes after the first reuse the flows of the
//! whole cells of the pass before: after its first step the switching times
//! usually move within their cells. The orbit's mode sequence is kept: where
//! the refined times would reorder (a contact interval vanishing at grazing)
//! the refinement reports it instead of guessing. Along a curve,
//! Newton starts from the series' start moved by the last refinement's
//! [`Correction`] where the switches are the same and the start times `t0`
//! within 0.05 of slow time (the series' error is smooth along the branch),
//! and from the series' start otherwise or when that fails. The curve's
//! refined multipliers therefore depend on its history to Newton's tolerance
//! (~1e-11), and at degenerate points next to folds, where Newton from
//! either start may end on another orbit or fail, on which start it took.

use crate::dense::{DenseError, DenseLu};
use crate::floquet::MonodromyOptions;
use crate::mdof::ModelPoint;
use crate::mdof_floquet::{floquet_from_monodromy, matmul_into, FlowScratch, ModelFloquet, Tangent};
use backlash::{ContactInterval, ContactState};
use gearmodel::Model;
use serde::{Deserialize, Serialize};

/// Newton iterations before giving up.
const MAX_ITERATIONS: usize = 12;

/// Converged when the Newton step, or the error predicted to be left after
/// it, is below this (relative to the state's scale; 1e-13 of the period in
/// the switching times).
const STEP_TOL: f64 = 1e-12;

/// A residual below this (relative to the state's scale) is at the rounding
/// level: Newton steps that no longer contract there are rounding noise.
const ROUNDING_RESIDUAL: f64 = 1e-12;

/// The largest such noise step accepted: an orbit so ill-conditioned that its
/// rounding noise exceeds this keeps the series' multipliers instead.
const ROUNDING_STEP: f64 = 1e-9;

/// Passes over the period (flow, residual and Jacobian, `AffineFlow::pass`)
/// by every refinement in this process: a diagnostic for benchmarks.
pub static NEWTON_PASSES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Why an orbit's switching times could not be refined.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RefineError {
    #[error("element {element}: drive contact meets back contact directly at tau = {tau}")]
    DirectFlip { element: String, tau: f64 },
    #[error("the contact sequence changes: switching times {0} and {1} would reorder")]
    Sequence(usize, usize),
    #[error("refinement Newton step: {0}")]
    Linear(#[from] DenseError),
    #[error("no convergence after {iterations} Newton iterations (residual {residual:e})")]
    NoConvergence { iterations: usize, residual: f64 },
}

/// The refined orbit's switching times and the multipliers on them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SwitchingRefinement {
    /// Floquet multipliers of the monodromy `Phi(t_s + T, t_s)` on the refined
    /// switching times, `t_s` the time of [`SwitchingRefinement::monodromy_start`].
    pub floquet: ModelFloquet,
    /// Refined switching times of every element in slow time `tau_s = (Omega / nu) t`, ascending in `[0, 2 pi)`.
    pub switching_times: Vec<Vec<f64>>,
    /// Largest move of a switching time from the series' one, in slow time.
    pub max_shift: f64,
    /// Largest move of a component of `y(t0)` from the series' state.
    pub state_shift: f64,
    /// Largest multiplier change `max_k |lambda_k - lambda_k^series|` (both lists
    /// sorted; NaN when the series' multipliers were not given).
    pub multiplier_change: f64,
    pub iterations: usize,
    /// Max-norm of the residual at the last Newton iterate (whose step was below tolerance).
    pub residual: f64,
    /// `(u_max, u_min)` of every element over the refined orbit (empty from
    /// [`refine_orbit`] unless asked: the curves do not need them).
    pub extrema: Vec<(f64, f64)>,
    /// Slow time `(Omega / nu) t_s` where the monodromy starts: 0 from
    /// [`refine_switching_times`] and [`refine_orbit`], the refinement's start
    /// `t0` from [`refine_orbit_from`]. Monodromies of one orbit from different
    /// starts are similar matrices: the multipliers are the same.
    #[serde(default)]
    pub monodromy_start: f64,
}

/// One switching time: the element, `sigma_k b_e`, and the time of the series' orbit.
#[derive(Debug, Clone, Copy)]
struct Switch {
    element: usize,
    surface: f64,
    time: f64,
}

/// The contact set of one piece: every element's state, and whether its
/// stiffness acts (in contact, or a spring).
struct Piece {
    states: Vec<ContactState>,
    active: Vec<bool>,
}

/// The fixed data of one refinement: start time, period, switches in time
/// order after `t0`, and the contact set of each of the `m + 1` pieces.
struct Plan {
    t0: f64,
    period: f64,
    switches: Vec<Switch>,
    pieces: Vec<Piece>,
    /// Magnus steps of each piece for the extrema, fixed from the series'
    /// piece lengths.
    steps: Vec<usize>,
    /// The Newton passes' grid of Magnus steps, `t0 + j cell` (`j = 0 .. T / cell`):
    /// the largest step not above the monodromy's that divides the period
    /// ([`AffineFlow::piece_flow`]).
    cell: f64,
}

/// A harmonic-balance orbit: stacked coefficients (`[a_0, a_1..a_N, b_1..b_N]`
/// per coordinate) in slow time `tau_s = (omega / nu) t`.
#[derive(Debug, Clone, Copy)]
pub struct Orbit<'a> {
    pub omega: f64,
    pub nu: usize,
    pub harmonics: usize,
    pub coeffs: &'a [f64],
}

/// Refine the switching times of `point` and return the multipliers on them.
/// An orbit without switching times is returned with its own multipliers.
pub fn refine_switching_times(
    model: &Model,
    point: &ModelPoint,
    opts: MonodromyOptions,
) -> Result<SwitchingRefinement, RefineError> {
    let ivs: Vec<&[ContactInterval]> = point.elements.iter().map(|e| e.intervals.as_slice()).collect();
    let orbit = Orbit { omega: point.omega, nu: point.nu, harmonics: point.harmonics, coeffs: &point.coeffs };
    refine(model, &orbit, &ivs, Some(&point.floquet.multipliers), opts, Refinement::FULL, None).map(|(r, _)| r)
}

/// Refine the switching times of `orbit`, whose elements have the contact
/// intervals `ivs` (slow time) and, when known, the series' multipliers
/// `series`; without the extrema.
pub fn refine_orbit(
    model: &Model,
    orbit: &Orbit,
    ivs: &[&[ContactInterval]],
    series: Option<&[(f64, f64)]>,
    opts: MonodromyOptions,
) -> Result<SwitchingRefinement, RefineError> {
    let what = Refinement { extrema: false, ..Refinement::FULL };
    refine(model, orbit, ivs, series, opts, what, None).map(|(r, _)| r)
}

/// What a refinement moved, from the series' start to the refined orbit: a
/// start for the refinement of a nearby orbit on the same branch, whose
/// series is off in nearly the same way (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Correction {
    /// `(element, flank)` of each switch in time order after `t0` (`flank`
    /// `true` for the drive surface `u = +b`: the gap itself may be the
    /// continuation parameter).
    switches: Vec<(usize, bool)>,
    /// `t0` in slow time.
    tau0: f64,
    /// Refined minus series state `y(t0)`.
    state: Vec<f64>,
    /// Refined minus series switching times, slow time.
    times: Vec<f64>,
}

/// A correction carries over to an orbit whose start time `t0` lies within
/// this much slow time of its own (and with the same switches).
const CARRY_TAU0: f64 = 0.05;

impl Correction {
    /// What the refined `x` moved from the series' start (`y0` and the
    /// plan's switching times).
    fn between(plan: &Plan, w: f64, y0: &[f64], x: &[f64]) -> Self {
        let d = y0.len();
        Correction {
            switches: plan.switches.iter().map(|s| (s.element, s.surface > 0.0)).collect(),
            tau0: w * plan.t0,
            state: x[..d].iter().zip(y0).map(|(a, b)| a - b).collect(),
            times: x[d..].iter().zip(&plan.switches).map(|(t, s)| w * (t - s.time)).collect(),
        }
    }

    /// The start `(y(t0), s_1 .. s_m)` for `plan` from the series' start
    /// `cold`, or `None` if this correction belongs to another sequence of switches.
    fn start(&self, plan: &Plan, w: f64, cold: &[f64]) -> Option<Vec<f64>> {
        let same = self.switches.len() == plan.switches.len()
            && self.switches.iter().zip(&plan.switches).all(|(a, b)| *a == (b.element, b.surface > 0.0));
        let dt = (w * plan.t0 - self.tau0).rem_euclid(fourier::TWO_PI);
        let near = dt.min(fourier::TWO_PI - dt) <= CARRY_TAU0;
        let d = self.state.len();
        if !same || !near || cold.len() != d + self.times.len() {
            return None;
        }
        let mut x = cold.to_vec();
        x[..d].iter_mut().zip(&self.state).for_each(|(x, s)| *x += s);
        x[d..].iter_mut().zip(&self.times).for_each(|(x, t)| *x += t / w);
        Some(x)
    }
}

/// [`refine_orbit`] started from `warm`, the correction of a nearby orbit
/// (the series' start when it does not fit, or when Newton fails from it);
/// returns this orbit's correction as well. For the multipliers along a
/// curve: the monodromy is `Phi(t0 + T, t0)` from Newton's last Jacobian
/// (see [`SwitchingRefinement::monodromy_start`]).
pub fn refine_orbit_from(
    model: &Model,
    orbit: &Orbit,
    ivs: &[&[ContactInterval]],
    opts: MonodromyOptions,
    warm: Option<&Correction>,
) -> Result<(SwitchingRefinement, Correction), RefineError> {
    refine(model, orbit, ivs, None, opts, Refinement { extrema: false, monodromy_at_zero: false }, warm)
}

/// What a refinement computes beyond the switching times.
#[derive(Debug, Clone, Copy)]
struct Refinement {
    /// The elements' extrema over the refined orbit.
    extrema: bool,
    /// The monodromy `Phi(T, 0)` by a flow of its own; else `Phi(t0 + T, t0)`
    /// from the Jacobian of Newton's last pass ([`monodromy_from_jacobian`]).
    monodromy_at_zero: bool,
}

impl Refinement {
    const FULL: Refinement = Refinement { extrema: true, monodromy_at_zero: true };
}

fn refine(
    model: &Model,
    orbit: &Orbit,
    ivs: &[&[ContactInterval]],
    series: Option<&[(f64, f64)]>,
    opts: MonodromyOptions,
    what: Refinement,
    warm: Option<&Correction>,
) -> Result<(SwitchingRefinement, Correction), RefineError> {
    let w = orbit.omega / orbit.nu as f64;
    let plan = plan(model, w, ivs, opts.max_step)?;
    let n = model.dof();
    let d = 2 * n;
    let y0 = series_state(orbit.coeffs, n, orbit.harmonics, w, plan.t0);
    let mut flow = AffineFlow::new(model, orbit.omega);
    let cold: Vec<f64> = y0.iter().copied().chain(plan.switches.iter().map(|s| s.time)).collect();
    let mut solve = |start: &[f64]| -> Result<_, RefineError> {
        let mut x = start.to_vec();
        let mut jac = Vec::new();
        let end = newton(&mut flow, &plan, &mut x, &mut jac)?;
        let phi = if what.monodromy_at_zero {
            flow.monodromy(&plan, &x)?
        } else {
            if end.final_step > STEP_TOL {
                // the last pass was too far from the accepted x: one more at x
                let mut r = vec![0.0; x.len()];
                flow.pass(&plan, &x, &mut r, &mut jac)?;
            }
            monodromy_from_jacobian(&jac, x.len(), d)
        };
        let floquet = floquet_from_monodromy(model, orbit.omega, orbit.nu, phi)?;
        let extrema = if what.extrema { flow.extrema(&plan, &x) } else { Vec::new() };
        Ok((x, end.iterations, end.residual, floquet, extrema))
    };
    // from a neighbour's correction where it fits, the series' start where not or when that fails
    let warm_solved = warm.and_then(|c| c.start(&plan, w, &cold)).and_then(|start| solve(&start).ok());
    let (x, iterations, residual, floquet, extrema) = match warm_solved {
        Some(solved) => solved,
        None => solve(&cold)?,
    };
    let mut switching_times = vec![Vec::new(); ivs.len()];
    for (s, t) in plan.switches.iter().zip(&x[d..]) {
        switching_times[s.element].push((w * t).rem_euclid(fourier::TWO_PI));
    }
    switching_times.iter_mut().for_each(|v| v.sort_by(f64::total_cmp));
    let correction = Correction::between(&plan, w, &y0, &x);
    let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let multiplier_change = series.map_or(f64::NAN, |series| {
        let gaps: Vec<f64> =
            series.iter().zip(&floquet.multipliers).map(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1)).collect();
        max_abs(&gaps)
    });
    let refinement = SwitchingRefinement {
        floquet,
        switching_times,
        max_shift: max_abs(&correction.times),
        state_shift: max_abs(&correction.state),
        multiplier_change,
        iterations,
        residual,
        extrema,
        monodromy_start: if what.monodromy_at_zero { 0.0 } else { (w * plan.t0).rem_euclid(fourier::TWO_PI) },
    };
    Ok((refinement, correction))
}

/// `(q, q')` at time `t` of the stacked series `coeffs` (`[a_0, a_1..a_N, b_1..b_N]`
/// per coordinate, argument `w t`).
pub fn series_state(coeffs: &[f64], n: usize, harmonics: usize, w: f64, t: f64) -> Vec<f64> {
    let d1 = 2 * harmonics + 1;
    let mut y = vec![0.0; 2 * n];
    for i in 0..n {
        let c = &coeffs[i * d1..(i + 1) * d1];
        y[i] = c[0];
        for k in 1..=harmonics {
            let (sn, cs) = (k as f64 * w * t).sin_cos();
            y[i] += c[k] * cs + c[harmonics + k] * sn;
            y[n + i] += k as f64 * w * (c[harmonics + k] * cs - c[k] * sn);
        }
    }
    y
}

/// The switches of every element from its contact intervals (slow time, `w = Omega / nu`).
fn element_switches(model: &Model, w: f64, ivs: &[&[ContactInterval]]) -> Result<Vec<Switch>, RefineError> {
    let mut out = Vec::new();
    for (e, (el, list)) in model.elements.iter().zip(ivs).enumerate() {
        let list: Vec<&ContactInterval> = list.iter().filter(|iv| !iv.is_empty()).collect();
        if !el.has_gap() || list.len() < 2 {
            continue;
        }
        for (i, iv) in list.iter().enumerate() {
            let next = list[(i + 1) % list.len()];
            let sigma = match (iv.state, next.state) {
                (a, b) if a == b => continue,
                (ContactState::Drive, ContactState::Back) | (ContactState::Back, ContactState::Drive) => {
                    return Err(RefineError::DirectFlip { element: el.name.clone(), tau: iv.end });
                }
                (ContactState::Drive, _) | (_, ContactState::Drive) => 1.0,
                _ => -1.0,
            };
            let tau = iv.end.rem_euclid(fourier::TWO_PI);
            out.push(Switch { element: e, surface: sigma * el.gap, time: tau / w });
        }
    }
    Ok(out)
}

/// Start in the middle of the longest gap between switching times; put the
/// switches in time order after it and fix each piece's contact set.
fn plan(model: &Model, w: f64, ivs: &[&[ContactInterval]], max_step: f64) -> Result<Plan, RefineError> {
    let period = fourier::TWO_PI / w;
    let mut switches = element_switches(model, w, ivs)?;
    switches.sort_by(|a, b| a.time.total_cmp(&b.time));
    let t0 = match switches.len() {
        0 => 0.5 * period,
        m => {
            let gap = |k: usize| {
                let next = if k + 1 < m { switches[k + 1].time } else { switches[0].time + period };
                next - switches[k].time
            };
            let k = (0..m).max_by(|&a, &b| gap(a).total_cmp(&gap(b))).unwrap_or(0);
            (switches[k].time + 0.5 * gap(k)).rem_euclid(period)
        }
    };
    for s in &mut switches {
        if s.time <= t0 {
            s.time += period;
        }
    }
    switches.sort_by(|a, b| a.time.total_cmp(&b.time));
    let mut cuts = vec![t0];
    cuts.extend(switches.iter().map(|s| s.time));
    cuts.push(t0 + period);
    let pieces = cuts
        .windows(2)
        .map(|c| {
            let tau = (0.5 * (c[0] + c[1]) * w).rem_euclid(fourier::TWO_PI);
            let states: Vec<ContactState> = ivs.iter().map(|list| state_at(list, tau)).collect();
            let elements = model.elements.iter().zip(&states);
            let active = elements.map(|(e, s)| !e.has_gap() || s.in_contact()).collect();
            Piece { states, active }
        })
        .collect();
    let steps = cuts.windows(2).map(|c| ((c[1] - c[0]) / max_step).ceil().max(1.0) as usize).collect();
    let cell = period / (period / max_step).ceil().max(1.0);
    Ok(Plan { t0, period, switches, pieces, steps, cell })
}

/// The contact state of an element at slow time `tau` (drive for a spring).
fn state_at(intervals: &[ContactInterval], tau: f64) -> ContactState {
    intervals.iter().find(|iv| iv.start <= tau && tau < iv.end).map_or(ContactState::Drive, |iv| iv.state)
}

/// How Newton ended: the iterations, the residual at the last pass, and the
/// scaled size of the last step, i.e. how far the accepted `x` lies from the
/// point of the last pass (whose Jacobian [`newton`] leaves behind).
struct NewtonEnd {
    iterations: usize,
    residual: f64,
    final_step: f64,
}

/// Newton on `x = (y(t0), s_1 .. s_m)` with the Jacobian of [`AffineFlow::pass`],
/// until the step is below tolerance (or is rounding noise at a residual at
/// rounding level); `jac` is left holding the last pass's Jacobian.
fn newton(flow: &mut AffineFlow, plan: &Plan, x: &mut [f64], jac: &mut Vec<f64>) -> Result<NewtonEnd, RefineError> {
    let (dim, n, d) = (x.len(), flow.n, 2 * flow.n);
    let scale = |x: &[f64], lo: usize, hi: usize| x[lo..hi].iter().fold(1e-300f64, |m, v| m.max(v.abs()));
    let (q_scale, v_scale) = (scale(x, 0, n), scale(x, n, d));
    let mut lu = DenseLu::new(dim);
    jac.clear();
    jac.resize(dim * dim, 0.0);
    let mut r = vec![0.0; dim];
    let (mut residual, mut last_step) = (f64::INFINITY, f64::INFINITY);
    for it in 1..=MAX_ITERATIONS {
        flow.pass(plan, x, &mut r, jac)?;
        residual = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        lu.factor(jac, 1e-14)?;
        let mut step: Vec<f64> = r.iter().map(|v| -v).collect();
        lu.solve_factored(&mut step, false)?;
        x.iter_mut().zip(&step).for_each(|(x, dx)| *x += dx);
        let step_y = (0..d).map(|i| step[i].abs() / if i < n { q_scale } else { v_scale }).fold(0.0, f64::max);
        let step_s = step[d..].iter().fold(0.0f64, |m, v| m.max(v.abs())) / plan.period;
        // one measure for both tolerances
        let step_size = step_y.max(10.0 * step_s);
        // the error left after this step if the steps keep contracting as the
        // last two did (ratio r < 1): r / (1 - r) of it (none before the second step)
        let r = if last_step.is_finite() { step_size / last_step } else { f64::INFINITY };
        let left = if r < 1.0 { step_size * r / (1.0 - r) } else { f64::INFINITY };
        // at the rounding floor of an ill-conditioned orbit the steps stop
        // contracting while the residual is at rounding level: accept there
        let stagnant = step_size > 0.5 * last_step
            && step_size < ROUNDING_STEP
            && residual < ROUNDING_RESIDUAL * q_scale.max(v_scale);
        if step_size < STEP_TOL || left < STEP_TOL || stagnant {
            return Ok(NewtonEnd { iterations: it, residual, final_step: step_size });
        }
        last_step = step_size;
    }
    Err(RefineError::NoConvergence { iterations: MAX_ITERATIONS, residual })
}

/// The flow of the augmented system `(y, 1)` over pieces of fixed contact set.
struct AffineFlow<'a> {
    model: &'a Model,
    tangent: Tangent<'a>,
    omega: f64,
    n: usize,
    /// `M^-1`, row-major `n x n`.
    minv: Vec<f64>,
    /// The Magnus scratch of order `2n + 1`: `a1`, `a2` hold the augmented matrices.
    w: FlowScratch,
    force: Vec<f64>,
    /// Every element's stiffness `g_e(Omega t)` at the time of `augmented_into`.
    stiffness: Vec<f64>,
    /// The stiffness, STE and forcing at one time (`gearmodel::Phasors`).
    waves: gearmodel::Phasors,
    z: Vec<f64>,
    /// Of every piece, its whole grid cells and their flow from the last pass
    /// ([`AffineFlow::piece_flow`]), for the plan of this `(t0, cell, pieces)`.
    runs: ((f64, f64, usize), Vec<Option<CellRun>>),
}

/// The grid cells `first .. last` (grid points `t0 + first cell` to
/// `t0 + last cell`) inside a piece, and the product of their flows.
struct CellRun {
    first: usize,
    last: usize,
    flow: Vec<f64>,
}

impl<'a> AffineFlow<'a> {
    fn new(model: &'a Model, omega: f64) -> Self {
        let n = model.dof();
        let big = 2 * n + 1;
        let z = |k: usize| vec![0.0; k];
        AffineFlow {
            model,
            tangent: Tangent::new(model, omega),
            omega,
            n,
            minv: crate::mdof_floquet::mass_inverse(model),
            w: FlowScratch::new(big),
            force: z(n),
            stiffness: z(model.elements.len()),
            waves: gearmodel::Phasors::new(model),
            z: z(big),
            runs: ((f64::NAN, f64::NAN, 0), Vec::new()),
        }
    }

    /// `[[A(t), (0; M^-1 r(t))], [0, 0]]` for the contact set of `piece` into `out`.
    fn augmented_into(&mut self, t: f64, piece: &Piece, out_second: bool) {
        let (s, c) = (self.omega * t).sin_cos();
        self.augmented_at((c, s), piece, out_second);
    }

    /// [`AffineFlow::augmented_into`] at the time whose `(cos, sin)(Omega t)` is `phasor`.
    fn augmented_at(&mut self, phasor: (f64, f64), piece: &Piece, out_second: bool) {
        // compiled for one to four coordinates as well (constant trip counts)
        match self.n {
            1 => self.augmented_at_of(1, phasor, piece, out_second),
            2 => self.augmented_at_of(2, phasor, piece, out_second),
            3 => self.augmented_at_of(3, phasor, piece, out_second),
            4 => self.augmented_at_of(4, phasor, piece, out_second),
            n => self.augmented_at_of(n, phasor, piece, out_second),
        }
    }

    #[inline(always)]
    fn augmented_at_of(&mut self, n: usize, phasor: (f64, f64), piece: &Piece, out_second: bool) {
        let (d, big) = (2 * n, 2 * n + 1);
        self.waves.set_phasor(phasor);
        // each element's stiffness once: for A(t) and for its constant contact force
        let waves = &self.waves;
        let elements = self.model.elements.iter().enumerate();
        self.stiffness.iter_mut().zip(elements).for_each(|(g, (e, el))| *g = waves.stiffness(e, el));
        let force = &mut self.force[..n];
        self.waves.forcing(self.omega, force);
        for ((el, s), &g) in self.model.elements.iter().zip(&piece.states).zip(&self.stiffness) {
            let (ste, dste) = self.waves.ste(el);
            // the constant part a_e of the contact force g_e (u_e - ...) moved to the right-hand side
            let offset = match (el.has_gap(), s) {
                (false, _) => Some(ste),
                (true, ContactState::Drive) => Some(ste + el.gap),
                (true, ContactState::Back) => Some(ste - el.gap),
                (true, ContactState::Separated) => None,
            };
            let stiff = offset.map_or(0.0, |a| g * a);
            let load = stiff + el.damping * self.omega * dste;
            force.iter_mut().zip(&el.direction[..n]).for_each(|(f, w)| *f += w * load);
        }
        // A(t) into the upper left; the last column's upper half and the last
        // row are zero from `FlowScratch::new` and nothing else writes them
        let out = if out_second { &mut self.w.a2 } else { &mut self.w.a1 };
        debug_assert!(out[..n * big].chunks(big).all(|row| row[d] == 0.0) && out[d * big..].iter().all(|&v| v == 0.0));
        let g = &self.stiffness;
        self.tangent.matrix_in_rows(&piece.active, |e| g[e], out, big);
        let minv = &self.minv[..n * n];
        for i in 0..n {
            out[(n + i) * big + d] = (0..n).map(|j| minv[i * n + j] * force[j]).sum();
        }
    }

    /// Advance `y` (length `2n + 1`, last entry 1) from `t0` to `t1` in
    /// `steps` Magnus steps with the contact set of `piece`, and multiply `phi`
    /// (order `2n + 1`) by the step flows, each when given.
    fn advance(
        &mut self,
        (t0, t1): (f64, f64),
        piece: &Piece,
        steps: usize,
        mut y: Option<&mut [f64]>,
        mut phi: Option<&mut [f64]>,
    ) {
        let big = 2 * self.n + 1;
        let h = (t1 - t0) / steps as f64;
        let (g1, g2) = FlowScratch::gauss_points(h);
        // both Gauss points from one sin_cos at the step's start, turned by
        // the fixed angles Omega g1, Omega g2 (one rounding, no drift)
        let turn = |g: f64| (self.omega * g).sin_cos();
        let ((s1, c1), (s2, c2)) = (turn(g1), turn(g2));
        for s in 0..steps {
            let ts = t0 + h * s as f64;
            let (sn, cs) = (self.omega * ts).sin_cos();
            self.augmented_at((cs * c1 - sn * s1, sn * c1 + cs * s1), piece, false);
            self.augmented_at((cs * c2 - sn * s2, sn * c2 + cs * s2), piece, true);
            self.w.magnus_step(h, big);
            if let Some(y) = y.as_deref_mut() {
                mat_vec(&self.w.e, y, &mut self.z);
                y.copy_from_slice(&self.z);
            }
            if let Some(phi) = phi.as_deref_mut() {
                self.w.apply_exp(phi, big);
            }
        }
    }

    /// `(u_e, u_e')` of a switch's element at time `t` and state `y`.
    fn deflection(&self, s: &Switch, t: f64, y: &[f64]) -> (f64, f64) {
        self.element_deflection(s.element, t, y)
    }

    /// Checks that the switching times of `x` keep their order inside `(t0, t0 + T)`.
    fn check_order(plan: &Plan, x: &[f64], d: usize) -> Result<(), RefineError> {
        let s = &x[d..];
        if s.first().is_some_and(|&first| first <= plan.t0) {
            return Err(RefineError::Sequence(0, 0));
        }
        if let Some(k) = s.windows(2).position(|w| w[1] <= w[0]) {
            return Err(RefineError::Sequence(k, k + 1));
        }
        match s.last() {
            Some(&last) if last >= plan.t0 + plan.period => Err(RefineError::Sequence(s.len() - 1, s.len() - 1)),
            _ => Ok(()),
        }
    }

    /// `t0, s_1 .. s_m, t0 + T` of `x`.
    fn cuts(plan: &Plan, x: &[f64], d: usize) -> Vec<f64> {
        std::iter::once(plan.t0).chain(x[d..].iter().copied()).chain([plan.t0 + plan.period]).collect()
    }

    /// One pass over the period at `x = (y(t0), s_1 .. s_m)`: the residual
    /// `(y(t0 + T) - y(t0), u_{e_k}(s_k) - sigma_k b_{e_k})` into `r` and its
    /// Jacobian into `jac` (column-major).
    fn pass(&mut self, plan: &Plan, x: &[f64], r: &mut [f64], jac: &mut [f64]) -> Result<(), RefineError> {
        let (d, big, m) = (2 * self.n, 2 * self.n + 1, plan.switches.len());
        Self::check_order(plan, x, d)?;
        let cuts = Self::cuts(plan, x, d);
        let flows: Vec<Vec<f64>> = (0..=m).map(|k| self.piece_flow(plan, k, (cuts[k], cuts[k + 1]), true)).collect();
        let mut y: Vec<f64> = x[..d].iter().copied().chain([1.0]).collect();
        // the state at every cut and the flow from t0 to every cut
        let (mut at_cut, mut upto) = (vec![y.clone()], vec![identity(big)]);
        for (k, e) in flows.iter().enumerate() {
            mat_vec(e, &at_cut[k], &mut y);
            upto.push(matmul_new(e, &upto[k], big));
            at_cut.push(y.clone());
            if let Some(s) = plan.switches.get(k) {
                r[d + k] = self.deflection(s, cuts[k + 1], &y).0 - s.surface;
            }
        }
        r[..d].iter_mut().zip(y.iter().zip(&x[..d])).for_each(|(r, (a, b))| *r = a - b);
        let dim = d + m;
        jac.iter_mut().for_each(|v| *v = 0.0);
        // columns of y(t0): the flow from t0 to the end and to each switch
        for j in 0..d {
            for i in 0..d {
                jac[j * dim + i] = upto[m + 1][i * big + j] - if i == j { 1.0 } else { 0.0 };
            }
            for (k, s) in plan.switches.iter().enumerate() {
                let w = &self.model.elements[s.element].direction;
                jac[j * dim + d + k] = (0..self.n).map(|l| w[l] * upto[k + 1][l * big + j]).sum();
            }
        }
        // columns of s_j: the vector field's jump at s_j carried to the later switches and the end
        for j in 0..m {
            let col = &mut jac[(d + j) * dim..(d + j + 1) * dim];
            col[d + j] = self.deflection(&plan.switches[j], cuts[j + 1], &at_cut[j + 1]).1;
            let mut v = self.field_jump(plan, j, cuts[j + 1], &at_cut[j + 1]);
            for (k, e) in flows.iter().enumerate().skip(j + 1) {
                let mut next = vec![0.0; big];
                mat_vec(e, &v, &mut next);
                v = next;
                if let Some(s) = plan.switches.get(k) {
                    let w = &self.model.elements[s.element].direction;
                    col[d + k] = (0..self.n).map(|l| w[l] * v[l]).sum();
                }
            }
            col[..d].copy_from_slice(&v[..d]);
        }
        NEWTON_PASSES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Ok(())
    }

    /// The flow of piece `k` over `(a, b)` (augmented, order `2n + 1`), in
    /// Magnus steps on the plan's grid of cells ([`cells_inside`]): a partial
    /// step from `a` to the first grid point, the whole cells up to the last
    /// grid point, a partial step from there to `b`.
    ///
    /// The discrete flow is a function of the cuts alone (Newton from any start
    /// solves the same discrete equations), continuous in them, and its whole
    /// cells do not move with them: after Newton's first step the switching
    /// times usually move by far less than a cell, so a pass reuses each
    /// piece's run of whole cells from the pass before (`reuse`) and takes the
    /// two partial steps only.
    fn piece_flow(&mut self, plan: &Plan, k: usize, (a, b): (f64, f64), reuse: bool) -> Vec<f64> {
        let big = 2 * self.n + 1;
        let piece = &plan.pieces[k];
        let Some((first, last)) = cells_inside(plan, a, b) else {
            return self.flow_between((a, b), piece, 1);
        };
        let grid = |j: usize| plan.t0 + j as f64 * plan.cell;
        let key = (plan.t0, plan.cell, plan.pieces.len());
        if self.runs.0 != key {
            self.runs = (key, (0..plan.pieces.len()).map(|_| None).collect());
        }
        let kept = if reuse { self.runs.1[k].take() } else { None };
        let run = match kept {
            Some(run) if (run.first, run.last) == (first, last) => run,
            _ => {
                let flow = match last - first {
                    0 => identity(big),
                    cells => self.flow_between((grid(first), grid(last)), piece, cells),
                };
                CellRun { first, last, flow }
            }
        };
        let mut flow = run.flow.clone();
        if a < grid(first) {
            flow = matmul_new(&flow, &self.flow_between((a, grid(first)), piece, 1), big);
        }
        if grid(last) < b {
            flow = matmul_new(&self.flow_between((grid(last), b), piece, 1), &flow, big);
        }
        if reuse {
            self.runs.1[k] = Some(run);
        }
        flow
    }

    /// The flow from `t0` to `t1` in `steps` Magnus steps with the contact set of `piece`.
    fn flow_between(&mut self, span: (f64, f64), piece: &Piece, steps: usize) -> Vec<f64> {
        let mut e = identity(2 * self.n + 1);
        self.advance(span, piece, steps, None, Some(&mut e));
        e
    }

    /// `(B_before(t) - B_after(t)) y` at switch `j`: the derivative of the end
    /// state's flow with respect to moving the switch.
    fn field_jump(&mut self, plan: &Plan, j: usize, t: f64, y: &[f64]) -> Vec<f64> {
        let big = 2 * self.n + 1;
        self.augmented_into(t, &plan.pieces[j], false);
        self.augmented_into(t, &plan.pieces[j + 1], true);
        let diff: Vec<f64> = self.w.a1.iter().zip(&self.w.a2).map(|(a, b)| a - b).collect();
        let mut out = vec![0.0; big];
        mat_vec(&diff, y, &mut out);
        out
    }

    /// `(u_max, u_min)` of every element over the orbit `x`: `u_e` at the ends
    /// of every Magnus step, and inside a step where `u_e'` changes sign at
    /// the zero of `u_e'`, found by regula falsi (Illinois) on partial steps.
    fn extrema(&mut self, plan: &Plan, x: &[f64]) -> Vec<(f64, f64)> {
        let d = 2 * self.n;
        let cuts = Self::cuts(plan, x, d);
        let ne = self.model.elements.len();
        let mut ex = vec![(f64::NEG_INFINITY, f64::INFINITY); ne];
        let mut y: Vec<f64> = x[..d].iter().copied().chain([1.0]).collect();
        for (k, c) in cuts.windows(2).enumerate() {
            let piece = &plan.pieces[k];
            let h = (c[1] - c[0]) / plan.steps[k] as f64;
            for s in 0..plan.steps[k] {
                let ta = c[0] + h * s as f64;
                let start = y.clone();
                self.advance((ta, ta + h), piece, 1, Some(&mut y), None);
                for (e, ex) in ex.iter_mut().enumerate() {
                    let (ua, dua) = self.element_deflection(e, ta, &start);
                    let (ub, dub) = self.element_deflection(e, ta + h, &y);
                    let mut cover = |u: f64| *ex = (ex.0.max(u), ex.1.min(u));
                    cover(ua);
                    cover(ub);
                    if dua * dub < 0.0 {
                        cover(self.extremum_in_step(e, (ta, h), piece, &start, (dua, dub)));
                    }
                }
            }
        }
        ex
    }

    /// `u_e` where `u_e'` vanishes inside the step `[ta, ta + h]` from the
    /// state `start` (`du` the rates at the ends, of opposite signs).
    fn extremum_in_step(&mut self, e: usize, (ta, h): (f64, f64), piece: &Piece, start: &[f64], du: (f64, f64)) -> f64 {
        let at = |flow: &mut Self, tau: f64| {
            let mut y = start.to_vec();
            flow.advance((ta, ta + tau), piece, 1, Some(&mut y), None);
            flow.element_deflection(e, ta + tau, &y)
        };
        let (mut lo, mut hi, mut flo, mut fhi) = (0.0, h, du.0, du.1);
        let mut u = f64::NAN;
        for _ in 0..40 {
            let tau = (lo - flo * (hi - lo) / (fhi - flo)).clamp(lo, hi);
            let (ut, f) = at(self, tau);
            u = ut;
            if f == 0.0 || hi - lo <= 1e-15 * h.max(1.0) {
                break;
            }
            if (f < 0.0) == (flo < 0.0) {
                (lo, flo) = (tau, f);
                fhi *= 0.5;
            } else {
                (hi, fhi) = (tau, f);
                flo *= 0.5;
            }
        }
        u
    }

    /// `(u_e, u_e')` of element `e` at time `t` and state `y`.
    fn element_deflection(&self, e: usize, t: f64, y: &[f64]) -> (f64, f64) {
        let el = &self.model.elements[e];
        let n = self.n;
        let (ste, dste) = el.ste_at(self.omega * t);
        let w = &el.direction;
        let u: f64 = w.iter().zip(&y[..n]).map(|(w, q)| w * q).sum();
        let du: f64 = w.iter().zip(&y[n..2 * n]).map(|(w, v)| w * v).sum();
        (u - ste, du - self.omega * dste)
    }

    /// `Phi(T, 0)` (row-major `2n x 2n`) of the orbit `x`: with the pieces cut
    /// at `t = T` as well, `P1 = Phi(T, t0)`, `P2 = Phi(t0 + T, T) = Phi(t0, 0)`
    /// and `Phi(T, 0) = P1 P2`. On the passes' cells (whose grid repeats with
    /// the period), so `P2 P1` is Newton's monodromy `Phi(t0 + T, t0)` with the
    /// one cell that holds `T` taken in two steps: the same multipliers to the
    /// Magnus error of that cell.
    fn monodromy(&mut self, plan: &Plan, x: &[f64]) -> Result<Vec<f64>, RefineError> {
        let (d, big) = (2 * self.n, 2 * self.n + 1);
        Self::check_order(plan, x, d)?;
        let cuts = Self::cuts(plan, x, d);
        let (mut p1, mut p2) = (identity(big), identity(big));
        let t = plan.period;
        for (k, c) in cuts.windows(2).enumerate() {
            // the piece that holds T in two parts, whose cells are not kept
            if c[0] < t && t < c[1] {
                p1 = matmul_new(&self.piece_flow(plan, k, (c[0], t), false), &p1, big);
                p2 = matmul_new(&self.piece_flow(plan, k, (t, c[1]), false), &p2, big);
            } else {
                let phi = if c[1] <= t { &mut p1 } else { &mut p2 };
                *phi = matmul_new(&self.piece_flow(plan, k, (c[0], c[1]), true), phi, big);
            }
        }
        let prod = matmul_new(&p1, &p2, big);
        Ok((0..d * d).map(|k| prod[(k / d) * big + k % d]).collect())
    }
}

/// The grid points `t0 + j cell` inside `[a, b]`: `(first, last)`, the
/// smallest and the largest `j` with `a <= t0 + j cell <= b`; `None` when
/// there is none. A piece shorter than a cell may hold none.
fn cells_inside(plan: &Plan, a: f64, b: f64) -> Option<(usize, usize)> {
    let grid = |j: usize| plan.t0 + j as f64 * plan.cell;
    // estimates, then corrected where rounding put them one off
    let mut first = ((a - plan.t0) / plan.cell).ceil().max(0.0) as usize;
    while first > 0 && grid(first - 1) >= a {
        first -= 1;
    }
    while grid(first) < a {
        first += 1;
    }
    let mut last = ((b - plan.t0) / plan.cell).floor().max(0.0) as usize;
    while grid(last + 1) <= b {
        last += 1;
    }
    while last > 0 && grid(last) > b {
        last -= 1;
    }
    (first <= last && grid(last) <= b).then_some((first, last))
}

/// `Phi(t0 + T, t0)` (row-major `d x d`) from the Jacobian `jac` (column-major,
/// order `dim`) of a pass on the refined orbit.
///
/// The pass's unknowns are `(y(t0), s_1 .. s_m)` and its residual starts with
/// `y(t0 + T) - y(t0)`; eliminating the switching times through the switching
/// conditions gives the derivative of the return map
/// `Phi = I + J_yy - J_ys J_ss^-1 J_sy`. `J_ys` is the vector field's jump at
/// each switch carried to the end, and the field is continuous at a switch of
/// the refined orbit: the contact force `g_e (u_e - sigma b_e)` vanishes there
/// and every element's damping acts in all contact states. So `J_ys` is of the
/// size of the residual (the last pass's distance from the orbit) and
/// `Phi = I + J_yy`, the product of the pieces' flows, as the separate
/// [`AffineFlow::monodromy`] computes it from `t = 0`.
fn monodromy_from_jacobian(jac: &[f64], dim: usize, d: usize) -> Vec<f64> {
    (0..d * d)
        .map(|k| {
            let (i, j) = (k / d, k % d);
            jac[j * dim + i] + f64::from(u8::from(i == j))
        })
        .collect()
}

fn identity(n: usize) -> Vec<f64> {
    (0..n * n).map(|k| f64::from(u8::from(k % (n + 1) == 0))).collect()
}

fn matmul_new(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    matmul_into(a, b, n, &mut c);
    c
}

/// `out = a y` for a row-major square `a`.
fn mat_vec(a: &[f64], y: &[f64], out: &mut [f64]) {
    let n = y.len();
    for (o, row) in out.iter_mut().zip(a.chunks_exact(n)) {
        *o = row.iter().zip(y).map(|(a, b)| a * b).sum();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gearmodel::{Element, Forcing, SteHarmonic, StiffnessHarmonic};

    /// Two coordinates, a mesh with a stiffness harmonic and STE, a bearing
    /// clearance; forcing with and without `Omega^2`.
    fn model() -> Model {
        let el = |name: &str, w: Vec<f64>, gap: f64| Element {
            name: name.into(),
            direction: w,
            stiffness: 1.3,
            gap,
            damping: 0.03,
            stiffness_harmonics: vec![],
            ste: vec![],
        };
        let mut mesh = el("mesh", vec![1.0, -0.8], 0.4);
        mesh.stiffness_harmonics = vec![StiffnessHarmonic { harmonic: 1, eps: 0.1, phase: 0.4 }];
        mesh.ste = vec![SteHarmonic { harmonic: 1, cos: 0.05, sin: -0.02 }];
        Model {
            mass: vec![vec![1.0, 0.1], vec![0.1, 2.0]],
            damping: vec![vec![0.02, 0.0], vec![0.0, 0.01]],
            stiffness: vec![vec![0.2, 0.0], vec![0.0, 0.1]],
            load: vec![0.3, -0.1],
            forcing: vec![Forcing {
                harmonic: 1,
                cos: vec![0.1, 0.0],
                sin: vec![],
                omega2_cos: vec![0.0, -0.05],
                omega2_sin: vec![0.02, 0.0],
            }],
            elements: vec![mesh, el("bearing", vec![0.0, 1.0], 0.3)],
            spur_mu: None,
        }
        .validated()
        .unwrap()
    }

    fn iv(start: f64, end: f64, state: ContactState) -> ContactInterval {
        ContactInterval { start, end, state }
    }

    /// The mesh (drive, back and separated) and a bearing with a clearance:
    /// the plan of their six switches at `omega` (steps of 0.02), and a start
    /// `x` off the series' switching times.
    fn six_switches(model: &Model, omega: f64) -> (Plan, Vec<f64>) {
        use ContactState::{Back, Drive, Separated};
        let two_pi = fourier::TWO_PI;
        let mesh = [iv(0.0, 1.0, Drive), iv(1.0, 2.2, Separated), iv(2.2, 4.0, Back), iv(4.0, 5.1, Separated)];
        let mesh: Vec<_> = mesh.into_iter().chain([iv(5.1, two_pi, Drive)]).collect();
        let bearing = [iv(0.0, 0.7, Separated), iv(0.7, 3.1, Drive), iv(3.1, two_pi, Separated)];
        let ivs: Vec<&[ContactInterval]> = vec![&mesh, &bearing];
        let plan = plan(model, omega, &ivs, 0.02).unwrap();
        assert_eq!(plan.switches.len(), 6);
        let mut x = vec![0.2, -0.1, 0.05, 0.3];
        x.extend(plan.switches.iter().map(|s| s.time + 0.01));
        (plan, x)
    }

    /// The pass's Jacobian (vector-field jumps carried through the later
    /// pieces, the switch rates on the diagonal) against central differences
    /// of its residual, away from an orbit so that every jump is nonzero.
    #[test]
    fn jacobian_matches_central_differences() {
        let model = model();
        let omega = 0.9;
        let (plan, x) = six_switches(&model, omega);
        let mut flow = AffineFlow::new(&model, omega);
        let dim = x.len();
        let (mut r, mut jac) = (vec![0.0; dim], vec![0.0; dim * dim]);
        flow.pass(&plan, &x, &mut r, &mut jac).unwrap();
        let (mut rp, mut rm, mut scratch) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim * dim]);
        let mut worst = 0.0f64;
        for j in 0..dim {
            let h = 1e-6;
            let mut xp = x.clone();
            xp[j] += h;
            flow.pass(&plan, &xp, &mut rp, &mut scratch).unwrap();
            xp[j] -= 2.0 * h;
            flow.pass(&plan, &xp, &mut rm, &mut scratch).unwrap();
            for i in 0..dim {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                let err = (jac[j * dim + i] - fd).abs() / (1.0 + fd.abs());
                assert!(err < 1e-7, "entry ({i}, {j}): analytic {} vs differences {fd}", jac[j * dim + i]);
                worst = worst.max(err);
            }
        }
        // the jumps are really exercised: a switching-time column has entries off its diagonal
        assert!((0..dim).any(|i| i != 4 && jac[4 * dim + i].abs() > 1e-3));
        assert!(worst < 1e-7);
    }

    /// A pass reuses the whole grid cells of the pass before: a pass after
    /// others gives, bit for bit, the residual and Jacobian of the same pass
    /// on a fresh flow, where the switching times moved within their cells
    /// and where they moved across grid points. And the flow is continuous
    /// where a switching time crosses a grid point (a cell lost or counted
    /// twice at a piece's end would leave a jump of the order of the cell).
    #[test]
    fn passes_reuse_their_cells_and_stay_continuous_across_grid_points() {
        let model = model();
        let omega = 0.9;
        let (plan, x) = six_switches(&model, omega);
        let dim = x.len();
        let pass = |flow: &mut AffineFlow, x: &[f64]| {
            let (mut r, mut jac) = (vec![0.0; dim], vec![0.0; dim * dim]);
            flow.pass(&plan, x, &mut r, &mut jac).unwrap();
            (r, jac)
        };
        let mut warm = AffineFlow::new(&model, omega);
        pass(&mut warm, &x);
        let shifted = |x: &[f64], dt: f64| -> Vec<f64> {
            x.iter().enumerate().map(|(i, v)| if i >= 4 { v + dt * (i as f64 - 6.5) } else { *v }).collect()
        };
        let cells = |flow: &AffineFlow| -> Vec<(usize, usize)> {
            flow.runs.1.iter().flatten().map(|r| (r.first, r.last)).collect()
        };
        // within their cells, across grid points, and back
        for (moved, across) in [(shifted(&x, 1e-7), false), (shifted(&x, 3e-3), true), (shifted(&x, 1e-7), true)] {
            let before = cells(&warm);
            assert_eq!(before.len(), plan.pieces.len(), "every piece here has whole cells");
            let again = pass(&mut warm, &moved);
            assert_eq!(cells(&warm) != before, across, "cells before {before:?}, after {:?}", cells(&warm));
            let fresh = pass(&mut AffineFlow::new(&model, omega), &moved);
            assert!(again == fresh, "a reused pass differs from a fresh one");
        }
        // switch 2 put on a grid point, then just before and after it
        let k = 2;
        let j = ((x[4 + k] - plan.t0) / plan.cell).round();
        let on = plan.t0 + j * plan.cell;
        let residual_at = |t: f64| {
            let mut at = x.clone();
            at[4 + k] = t;
            pass(&mut AffineFlow::new(&model, omega), &at).0
        };
        let (before, after) = (residual_at(on - 1e-12), residual_at(on + 1e-12));
        let jump = before.iter().zip(&after).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(jump < 1e-10, "the residual jumps by {jump:e} across a grid point");
        // the residual does move with the switching time at this rate
        let far = residual_at(on + 1e-6);
        let moved = far.iter().zip(&after).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(moved > 1e-8, "the residual hardly moves: {moved:e}");
    }

    /// The grid points inside an interval: at grid points, inside one cell,
    /// at the period's end. And a piece's flow on the cells (many cells, one
    /// grid point, none, from a grid point) is its flow in steps 20x shorter
    /// to the Magnus error of the cells; whole cells taken as one step, or a
    /// partial step left out, are off by far more.
    #[test]
    fn a_piece_flow_on_the_cells_is_the_flow_of_the_piece() {
        let model = model();
        let omega = 0.9;
        let (plan, _) = six_switches(&model, omega);
        let g = |j: f64| plan.t0 + j * plan.cell;
        assert_eq!(cells_inside(&plan, g(0.0), g(3.0)), Some((0, 3)));
        assert_eq!(cells_inside(&plan, g(0.5), g(3.5)), Some((1, 3)));
        assert_eq!(cells_inside(&plan, g(1.5), g(2.5)), Some((2, 2)));
        assert_eq!(cells_inside(&plan, g(2.2), g(2.7)), None);
        let k = (plan.period / plan.cell).round();
        let (first, last) = cells_inside(&plan, g(k - 1.5), plan.t0 + plan.period).expect("one grid point at least");
        assert!(first == k as usize - 1 && (last == first || last == first + 1), "{first}, {last} of {k}");
        let mut flow = AffineFlow::new(&model, omega);
        let gap = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        for (a, b) in [(g(0.3), g(7.6)), (g(2.4), g(3.3)), (g(4.2), g(4.9)), (g(0.0), g(5.5))] {
            let cells = flow.piece_flow(&plan, 0, (a, b), false);
            let fine = flow.flow_between((a, b), &plan.pieces[0], (20.0 * (b - a) / plan.cell).ceil() as usize);
            let one_step = flow.flow_between((a, b), &plan.pieces[0], 1);
            let (err, coarse) = (gap(&cells, &fine), gap(&one_step, &fine));
            assert!(err < 1e-10, "({a}, {b}): {err:e} off the fine flow");
            if b - a > 1.5 * plan.cell {
                assert!(coarse > 100.0 * err, "({a}, {b}): one step {coarse:e} against the cells' {err:e}");
            }
            // a partial step left out: the flow of the whole cells alone
            if let Some((first, last)) = cells_inside(&plan, a, b).filter(|_| a < g(1.0)) {
                let whole = flow.flow_between((g(first as f64), g(last as f64)), &plan.pieces[0], last - first);
                assert!(gap(&whole, &fine) > 1e3 * err, "({a}, {b})");
            }
        }
    }

    /// A correction moves the series' start of a plan with the same switches
    /// and nearly the same `t0` by its shifts (switching times given in slow
    /// time, applied in time); other switches or a distant `t0` leave it alone.
    #[test]
    fn a_correction_applies_to_the_same_switches_only() {
        use ContactState::{Drive, Separated};
        let model = model();
        let two_pi = fourier::TWO_PI;
        let mesh = [iv(0.0, 1.0, Drive), iv(1.0, 2.2, Separated), iv(2.2, two_pi, Drive)];
        let bearing = [iv(0.0, 0.7, Separated), iv(0.7, 3.1, Drive), iv(3.1, two_pi, Separated)];
        let ivs: Vec<&[ContactInterval]> = vec![&mesh, &bearing];
        let w = 0.9;
        let plan_of = |m: &Model, w: f64, ivs: &[&[ContactInterval]]| plan(m, w, ivs, 0.02).unwrap();
        let plan = plan_of(&model, w, &ivs);
        let cold: Vec<f64> = (0..4).map(|k| k as f64).chain(plan.switches.iter().map(|s| s.time)).collect();
        let correction = Correction {
            switches: plan.switches.iter().map(|s| (s.element, s.surface > 0.0)).collect(),
            tau0: w * plan.t0 + 0.01,
            state: vec![1e-3, -2e-3, 3e-3, -4e-3],
            times: vec![0.009, -0.018, 0.027, -0.036],
        };
        let x = correction.start(&plan, w, &cold).expect("same switches");
        for k in 0..4 {
            assert_eq!(x[k], cold[k] + correction.state[k]);
            assert!((x[4 + k] - (cold[4 + k] + correction.times[k] / w)).abs() < 1e-15);
        }
        let far = Correction { tau0: w * plan.t0 + 0.2, ..correction.clone() };
        assert!(far.start(&plan, w, &cold).is_none());
        // t0 is an angle: a correction just across 2 pi is near
        let wrapped = Correction { tau0: w * plan.t0 - 0.01 + two_pi, ..correction.clone() };
        assert!(wrapped.start(&plan, w, &cold).is_some());
        // the same switches of a model with other gaps (a continuation in a gap)
        let mut wider = model.clone();
        wider.elements.iter_mut().for_each(|e| e.gap *= 1.1);
        let wider_plan = plan_of(&wider, w, &ivs);
        assert!(wider_plan.switches.iter().zip(&plan.switches).all(|(a, b)| a.surface != b.surface));
        assert!(correction.start(&wider_plan, w, &cold).is_some());
        let mut other = correction.clone();
        other.switches[1].1 = !other.switches[1].1;
        assert!(other.start(&plan, w, &cold).is_none());
        let fewer = Correction { switches: correction.switches[..3].to_vec(), ..correction };
        assert!(fewer.start(&plan, w, &cold).is_none());
    }
}
