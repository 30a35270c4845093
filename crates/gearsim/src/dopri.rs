//! Dormand-Prince 5(4) with FSAL, PI step control and 4th-order dense output.
//!
//! The method and its step-size controller follow Hairer, Norsett & Wanner,
//! *Solving ODEs I*, sections II.4-II.6, and the reference code `dopri5.f`
//! step for step (Lund-stabilised PI control with `beta = 0.04`, safety
//! `0.9`, factor bounds `[0.2, 10]`, the initial-step heuristic `hinit`,
//! the error norm `sqrt(mean((err_i / (atol_i + rtol_i max(|y_i|, |y1_i|)))^2))`),
//! so that step counts can be compared with the Fortran code.
//!
//! The solver does not own the problem: [`Dopri5::step`] advances one accepted
//! step, [`Dopri5::interpolate`] evaluates the continuous extension on the last
//! step, and [`Dopri5::solve`] is built on them.

use thiserror::Error;

/// A first-order system `y' = f(t, y)`.
pub trait OdeSystem {
    fn dim(&self) -> usize;
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]);
}

/// Integrator failures.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum OdeError {
    #[error("step size underflow at t = {t}: h = {h:e}")]
    StepSizeUnderflow { t: f64, h: f64 },
    #[error("more than {max_steps} steps needed before t = {t}")]
    TooManySteps { t: f64, max_steps: usize },
    #[error("non-finite state at t = {t}")]
    NonFiniteState { t: f64 },
    #[error("invalid integrator option: {0}")]
    InvalidOption(String),
}

/// Tolerances and limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Dopri5Options {
    pub rtol: Vec<f64>,
    pub atol: Vec<f64>,
    /// Initial step; `0` selects Hairer's heuristic.
    pub h_init: f64,
    /// Largest step; `0` means the whole interval (dopri5.f default).
    pub h_max: f64,
    pub max_steps: usize,
    pub safety: f64,
    pub beta: f64,
    pub fac_min: f64,
    pub fac_max: f64,
}

impl Dopri5Options {
    /// Scalar tolerances for a system of dimension `dim`.
    pub fn new(dim: usize, rtol: f64, atol: f64) -> Self {
        Dopri5Options {
            rtol: vec![rtol; dim],
            atol: vec![atol; dim],
            h_init: 0.0,
            h_max: 0.0,
            max_steps: 1_000_000,
            safety: 0.9,
            beta: 0.04,
            fac_min: 0.2,
            fac_max: 10.0,
        }
    }

    fn check(&self, dim: usize) -> Result<(), OdeError> {
        if self.rtol.len() != dim || self.atol.len() != dim {
            return Err(OdeError::InvalidOption(format!("tolerance vectors must have length {dim}")));
        }
        if self.rtol.iter().chain(&self.atol).any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(OdeError::InvalidOption("tolerances must be finite and >= 0".into()));
        }
        if self.rtol.iter().zip(&self.atol).any(|(r, a)| *r == 0.0 && *a == 0.0) {
            return Err(OdeError::InvalidOption("rtol and atol cannot both be zero".into()));
        }
        Ok(())
    }
}

/// Work statistics (same meaning as in dopri5.f).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    pub function_evals: usize,
    pub steps: usize,
    pub accepted: usize,
    pub rejected: usize,
}

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Outcome of one call to [`Dopri5::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// One step accepted; more to go.
    Accepted,
    /// The step reached `t_end`.
    Finished,
}

/// The integrator state between steps.
#[derive(Debug, Clone)]
pub struct Dopri5 {
    pub opts: Dopri5Options,
    pub stats: Stats,
    n: usize,
    t: f64,
    t_old: f64,
    t_end: f64,
    h: f64,
    h_max: f64,
    fac_old: f64,
    reject: bool,
    last: bool,
    y: Vec<f64>,
    y1: Vec<f64>,
    ysti: Vec<f64>,
    k: [Vec<f64>; 7],
    cont: [Vec<f64>; 5],
}

impl Dopri5 {
    pub fn new(opts: Dopri5Options) -> Self {
        let n = opts.rtol.len();
        let v = || vec![0.0; n];
        Dopri5 {
            opts,
            stats: Stats::default(),
            n,
            t: 0.0,
            t_old: 0.0,
            t_end: 0.0,
            h: 0.0,
            h_max: 0.0,
            fac_old: 1e-4,
            reject: false,
            last: false,
            y: v(),
            y1: v(),
            ysti: v(),
            k: [v(), v(), v(), v(), v(), v(), v()],
            cont: [v(), v(), v(), v(), v()],
        }
    }

    pub fn t(&self) -> f64 {
        self.t
    }
    pub fn y(&self) -> &[f64] {
        &self.y
    }
    /// Start of the last accepted step.
    pub fn t_old(&self) -> f64 {
        self.t_old
    }
    /// The step size proposed for the next step.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Start (or restart) at `(t0, y0)` towards `t_end > t0`. `h0 = 0` uses the
    /// option's `h_init`, or the heuristic. Costs one evaluation (two with the heuristic).
    pub fn init<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        h0: f64,
    ) -> Result<(), OdeError> {
        self.opts.check(self.n)?;
        if sys.dim() != self.n || y0.len() != self.n {
            return Err(OdeError::InvalidOption(format!(
                "system dimension {} / state {} vs tolerances {}",
                sys.dim(),
                y0.len(),
                self.n
            )));
        }
        if !(t_end > t0) || !t0.is_finite() || !t_end.is_finite() {
            return Err(OdeError::InvalidOption(format!("need finite t0 < t_end, got {t0} .. {t_end}")));
        }
        if y0.iter().any(|v| !v.is_finite()) {
            return Err(OdeError::NonFiniteState { t: t0 });
        }
        self.t = t0;
        self.t_old = t0;
        self.t_end = t_end;
        self.y.copy_from_slice(y0);
        self.h_max = if self.opts.h_max > 0.0 { self.opts.h_max } else { t_end - t0 };
        self.fac_old = 1e-4;
        self.reject = false;
        self.last = false;
        sys.rhs(t0, &self.y, &mut self.k[0]);
        self.stats.function_evals += 1;
        let h = if h0 > 0.0 { h0 } else { self.opts.h_init };
        self.h = if h > 0.0 { h } else { self.hinit(sys) };
        Ok(())
    }

    /// Hairer's initial step (dopri5.f `HINIT`, order 5).
    fn hinit<S: OdeSystem + ?Sized>(&mut self, sys: &mut S) -> f64 {
        let n = self.n;
        let (mut dnf, mut dny) = (0.0, 0.0);
        for i in 0..n {
            let sk = self.opts.atol[i] + self.opts.rtol[i] * self.y[i].abs();
            dnf += (self.k[0][i] / sk).powi(2);
            dny += (self.y[i] / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 { 1e-6 } else { (dny / dnf).sqrt() * 0.01 };
        h = h.min(self.h_max);
        for i in 0..n {
            self.y1[i] = self.y[i] + h * self.k[0][i];
        }
        let (y1, k2) = (&self.y1, &mut self.k[1]);
        sys.rhs(self.t + h, y1, k2);
        self.stats.function_evals += 1;
        let mut der2 = 0.0;
        for i in 0..n {
            let sk = self.opts.atol[i] + self.opts.rtol[i] * self.y[i].abs();
            der2 += ((self.k[1][i] - self.k[0][i]) / sk).powi(2);
        }
        der2 = der2.sqrt() / h;
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 { (h * 1e-3).max(1e-6) } else { (0.01 / der12).powf(0.2) };
        (100.0 * h).min(h1).min(self.h_max)
    }

    /// Advance by one accepted step (rejected attempts are retried inside).
    pub fn step<S: OdeSystem + ?Sized>(&mut self, sys: &mut S) -> Result<StepOutcome, OdeError> {
        self.step_sized::<S, true>(sys)
    }

    /// [`Dopri5::step`] with the stage loops compiled for the common state
    /// sizes (2 and 6: the spur pair without and with its variational
    /// equation; 4: the Arenstorf orbit and two-coordinate models), so their
    /// trip counts are known and the loops unrolled. With `DENSE = false` the
    /// continuous extension is formed only on the last step (what
    /// [`Dopri5::solve`] needs); the arithmetic is the same in every case.
    fn step_sized<S: OdeSystem + ?Sized, const DENSE: bool>(&mut self, sys: &mut S) -> Result<StepOutcome, OdeError> {
        match self.n {
            2 => self.step_n::<S, DENSE>(sys, 2),
            4 => self.step_n::<S, DENSE>(sys, 4),
            6 => self.step_n::<S, DENSE>(sys, 6),
            n => self.step_n::<S, DENSE>(sys, n),
        }
    }

    /// One accepted step for a state of `n` components (inlined so that a
    /// constant `n` from [`Dopri5::step_sized`] fixes the loop lengths).
    #[inline(always)]
    fn step_n<S: OdeSystem + ?Sized, const DENSE: bool>(
        &mut self,
        sys: &mut S,
        n: usize,
    ) -> Result<StepOutcome, OdeError> {
        let expo1 = 0.2 - self.opts.beta * 0.75;
        let (facc1, facc2) = (1.0 / self.opts.fac_min, 1.0 / self.opts.fac_max);
        loop {
            if self.stats.steps >= self.opts.max_steps {
                return Err(OdeError::TooManySteps { t: self.t, max_steps: self.opts.max_steps });
            }
            if 0.1 * self.h.abs() <= self.t.abs() * f64::EPSILON {
                return Err(OdeError::StepSizeUnderflow { t: self.t, h: self.h });
            }
            if self.t + 1.01 * self.h - self.t_end > 0.0 {
                self.h = self.t_end - self.t;
                self.last = true;
            }
            self.stats.steps += 1;
            let (t, h) = (self.t, self.h);
            // re-slice to length n so the stage loops compile without bounds checks
            let y = &self.y[..n];
            let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
            let (k1, k2, k3, k4, k5, k6, k7) =
                (&mut k1[..n], &mut k2[..n], &mut k3[..n], &mut k4[..n], &mut k5[..n], &mut k6[..n], &mut k7[..n]);
            let y1 = &mut self.y1[..n];
            for i in 0..n {
                y1[i] = y[i] + h * A21 * k1[i];
            }
            sys.rhs(t + C2 * h, y1, k2);
            for i in 0..n {
                y1[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
            }
            sys.rhs(t + C3 * h, y1, k3);
            for i in 0..n {
                y1[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
            }
            sys.rhs(t + C4 * h, y1, k4);
            for i in 0..n {
                y1[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
            }
            sys.rhs(t + C5 * h, y1, k5);
            let ysti = &mut self.ysti[..n];
            for i in 0..n {
                ysti[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
            }
            let tph = t + h;
            sys.rhs(tph, ysti, k6);
            for i in 0..n {
                y1[i] = y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
            }
            sys.rhs(tph, y1, k7);
            self.stats.function_evals += 6;
            let mut err = 0.0;
            let (atol, rtol) = (&self.opts.atol[..n], &self.opts.rtol[..n]);
            for i in 0..n {
                let e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
                let sk = atol[i] + rtol[i] * y[i].abs().max(y1[i].abs());
                err += (e / sk).powi(2);
            }
            err = (err / n as f64).sqrt();
            if !err.is_finite() {
                if y1.iter().any(|v| !v.is_finite()) && h.abs() < 1e-300 {
                    return Err(OdeError::NonFiniteState { t });
                }
                // a failed step as if err = 1e10 (the largest reduction, h fac_min, with
                // the default controller); its power is taken here, in this rare branch,
                // so the compiler does not compute the constant on every step
                self.reject_with(h / facc1.min(1e10f64.powf(expo1) / self.opts.safety));
                continue;
            }
            let fac11 = err.powf(expo1);
            let mut fac = fac11 / self.fac_old.powf(self.opts.beta);
            fac = facc2.max(facc1.min(fac / self.opts.safety));
            let mut h_new = h / fac;
            if err <= 1.0 {
                self.fac_old = err.max(1e-4);
                self.stats.accepted += 1;
                if DENSE || self.last {
                    let [c0, c1, c2, c3, c4] = &mut self.cont;
                    let (c0, c1, c2, c3, c4) = (&mut c0[..n], &mut c1[..n], &mut c2[..n], &mut c3[..n], &mut c4[..n]);
                    for i in 0..n {
                        let ydiff = y1[i] - y[i];
                        let bspl = h * k1[i] - ydiff;
                        c0[i] = y[i];
                        c1[i] = ydiff;
                        c2[i] = bspl;
                        c3[i] = ydiff - h * k7[i] - bspl;
                        c4[i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
                    }
                }
                if y1.iter().any(|v| !v.is_finite()) {
                    return Err(OdeError::NonFiniteState { t: tph });
                }
                // FSAL: the last stage is the first of the next step
                self.k.swap(0, 6);
                std::mem::swap(&mut self.y, &mut self.y1);
                self.t_old = t;
                self.t = tph;
                if h_new.abs() > self.h_max {
                    h_new = self.h_max;
                }
                if self.reject {
                    h_new = h_new.abs().min(h.abs());
                }
                self.reject = false;
                self.h = h_new;
                if self.last {
                    self.t = self.t_end;
                    return Ok(StepOutcome::Finished);
                }
                return Ok(StepOutcome::Accepted);
            }
            self.reject_with(h / facc1.min(fac11 / self.opts.safety));
        }
    }

    /// Book a rejected attempt and retry with step `h_new`.
    #[inline(always)]
    fn reject_with(&mut self, h_new: f64) {
        self.reject = true;
        if self.stats.accepted >= 1 {
            self.stats.rejected += 1;
        }
        self.last = false;
        self.h = h_new;
    }

    /// The continuous extension on the last accepted step `[t_old, t]`, component `i`.
    #[inline]
    pub fn interpolate_component(&self, t: f64, i: usize) -> f64 {
        let h = self.t - self.t_old;
        let s = if h > 0.0 { (t - self.t_old) / h } else { 1.0 };
        let s1 = 1.0 - s;
        let c = &self.cont;
        c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * c[4][i])))
    }

    /// The continuous extension on the last accepted step, all components.
    pub fn interpolate(&self, t: f64, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.interpolate_component(t, i);
        }
    }

    /// Integrate from `(t0, y0)` to `t_end`; `y0` is overwritten with the result.
    /// The continuous extension is formed on the last step only: afterwards
    /// [`Dopri5::interpolate`] covers that step, as after [`Dopri5::step`].
    pub fn solve<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &mut [f64],
        t_end: f64,
    ) -> Result<Stats, OdeError> {
        self.stats = Stats::default();
        self.init(sys, t0, y0, t_end, 0.0)?;
        while self.step_sized::<S, false>(sys)? == StepOutcome::Accepted {}
        y0.copy_from_slice(&self.y);
        Ok(self.stats)
    }
}

/// A root of `g` on `[a, b]` with `g(a) g(b) <= 0` to `tol` in the argument
/// (Illinois, [`fourier::roots::illinois`]).
pub fn locate_root(mut g: impl FnMut(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    let (fa, fb) = (g(a), g(b));
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 || fa * fb > 0.0 {
        return b;
    }
    fourier::roots::illinois(|t| Some((g(t), ())), a, b, fa, fb, tol).map_or(b, |(t, ())| t)
}

/// The crossing by which `g` returns from side `side` (`+1` / `-1`) over
/// `(a, b]` when `g(a)` sits on the surface (zero, or behind it by rounding)
/// and `g(b)` is back across: bracketed from the first probe
/// `a + (b - a) 2^-j` (`j = 1, 2, ..`) on that side. With no probe on that side
/// the function only touched the surface: the crossing back is at `a`.
fn return_crossing(mut g: impl FnMut(f64) -> f64, side: f64, a: f64, b: f64, tol: f64) -> f64 {
    let mut probe = 0.5;
    for _ in 0..40 {
        let t = a + (b - a) * probe;
        if g(t) * side > 0.0 {
            return locate_root(&mut g, t, b, tol);
        }
        probe *= 0.5;
    }
    a
}

/// Whether a function restarted onto side `side` reads on the surface (or
/// behind it) at the step's start `ga` and back across at its end `gb`.
fn returns(side: f64, ga: f64, gb: f64) -> bool {
    side != 0.0 && ga * side <= 0.0 && gb * side <= 0.0
}

/// The side a function is on after its root in a step from `ga` to `gb`
/// (`0` after a return at the step's start: a touch, not a crossing).
fn side_after(side: f64, ga: f64, gb: f64, at_start: bool) -> f64 {
    if returns(side, ga, gb) {
        if at_start {
            0.0
        } else {
            -side
        }
    } else if gb != 0.0 {
        gb.signum()
    } else {
        -ga.signum()
    }
}

/// Event functions `g_k(t, y)` watched for sign changes.
pub trait EventFunctions {
    fn count(&self) -> usize;
    fn eval(&mut self, t: f64, y: &[f64], out: &mut [f64]);
}

/// What to do at a located event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventAction {
    /// End the integration at the event.
    Stop,
    /// Restart the integrator at the event state (the callback may have changed the system).
    Restart,
    /// Record it and go on with the step as is.
    Continue,
}

/// One located event.
#[derive(Debug, Clone, PartialEq)]
pub struct EventHit {
    pub t: f64,
    pub index: usize,
    pub y: Vec<f64>,
}

impl Dopri5 {
    /// Integrate from `(t0, y0)` to `t_end` watching `events`: each sign change
    /// of each event function within an accepted step is located on the dense
    /// output (Illinois, to ~1e-15 relative in `t`), and the located roots are
    /// passed to `on_event` in time order (ties by function index). `Continue`
    /// goes on to the next root of the step; `Stop` ends the integration at the
    /// root; `Restart` restarts the integrator there (after the callback possibly
    /// changed the system) and drops the step's later roots, which the restarted
    /// integration finds again if they still occur. A function whose sign does
    /// not change over a step (an even number of roots inside it) gives no root,
    /// with one exception: the function that caused a restart reads about zero
    /// at the restart, so if it is back across the surface at the end of the
    /// next step, that step's return crossing is located from a probe on the
    /// side it crossed to. Returns the hits and the final state.
    pub fn integrate_with_events<S: OdeSystem + ?Sized, E: EventFunctions + ?Sized>(
        &mut self,
        sys: &mut S,
        events: &mut E,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        on_event: impl FnMut(&EventHit, &mut S) -> EventAction,
    ) -> Result<(Vec<EventHit>, Vec<f64>), OdeError> {
        self.integrate_with_events_observed(sys, events, t0, y0, t_end, on_event, |_, _, _| {})
    }

    /// [`Dopri5::integrate_with_events`] with an observer of the dense output:
    /// `on_segment(ta, tb, solver)` is called once for every part `[ta, tb]` of
    /// an accepted step that belongs to the solution (the whole step, or the
    /// step up to a `Stop` or `Restart` event), in time order and before the
    /// integrator restarts, so `solver.interpolate(t, ..)` is valid for
    /// `t in [ta, tb]` (uniform output samples, phase portraits).
    pub fn integrate_with_events_observed<S: OdeSystem + ?Sized, E: EventFunctions + ?Sized>(
        &mut self,
        sys: &mut S,
        events: &mut E,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        mut on_event: impl FnMut(&EventHit, &mut S) -> EventAction,
        mut on_segment: impl FnMut(f64, f64, &Dopri5),
    ) -> Result<(Vec<EventHit>, Vec<f64>), OdeError> {
        let m = events.count();
        let (mut ga, mut gb) = (vec![0.0; m], vec![0.0; m]);
        let mut yb = vec![0.0; self.n];
        let mut g_trial = vec![0.0; m];
        let mut hits: Vec<EventHit> = Vec::new();
        let mut roots: Vec<(f64, usize)> = Vec::with_capacity(m);
        // after an event, the same function may still read as a rounding-level
        // sign change at the same time: that is not a new event
        let mut last_hit = vec![f64::NAN; m];
        // the side (+1 / -1) the function that caused the last restart crossed
        // to; 0 for the others and after a restart back at the same time
        let mut side = vec![0.0; m];
        self.stats = Stats::default();
        self.init(sys, t0, y0, t_end, 0.0)?;
        events.eval(t0, y0, &mut ga);
        'steps: loop {
            let outcome = self.step(sys)?;
            let (ta, tb) = (self.t_old, self.t);
            events.eval(tb, &self.y, &mut gb);
            roots.clear();
            for k in 0..m {
                let tol = 1e-15 * tb.abs().max(1.0);
                let mut g = |t: f64| {
                    self.interpolate(t, &mut yb);
                    events.eval(t, &yb, &mut g_trial);
                    g_trial[k]
                };
                if returns(side[k], ga[k], gb[k]) {
                    // restarted on (or by rounding just behind) the surface and
                    // back across it by the step's end: the crossing after the dip
                    roots.push((return_crossing(&mut g, side[k], ta, tb, tol), k));
                } else if ga[k] * gb[k] < 0.0 || (gb[k] == 0.0 && ga[k] != 0.0) {
                    let te = locate_root(&mut g, ta, tb, tol);
                    let tl = last_hit[k];
                    if !(te - tl <= 1e-10 * tl.abs().max(1.0)) {
                        roots.push((te, k));
                    }
                }
            }
            roots.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            for &(te, k) in &roots {
                self.interpolate(te, &mut yb);
                let hit = EventHit { t: te, index: k, y: yb.clone() };
                last_hit[k] = te;
                let action = on_event(&hit, sys);
                hits.push(hit);
                if action != EventAction::Continue {
                    on_segment(ta, te, self);
                }
                match action {
                    EventAction::Stop => return Ok((hits, yb)),
                    EventAction::Restart if te >= t_end => return Ok((hits, yb)),
                    EventAction::Restart => {
                        let after = side_after(side[k], ga[k], gb[k], te == ta);
                        side.fill(0.0);
                        side[k] = after;
                        let h = self.h;
                        let y = yb.clone();
                        self.init(sys, te, &y, t_end, h)?;
                        events.eval(te, &y, &mut ga);
                        continue 'steps;
                    }
                    EventAction::Continue => {}
                }
            }
            on_segment(ta, tb, self);
            side.fill(0.0);
            std::mem::swap(&mut ga, &mut gb);
            if outcome == StepOutcome::Finished {
                return Ok((hits, self.y.clone()));
            }
        }
    }
}
