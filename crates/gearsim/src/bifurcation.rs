//! Stroboscopic bifurcation diagrams of the generic model (docs/theory.md 8.1).
//!
//! For each `Omega` of a sweep (up: ascending, down: descending) the state
//! continues from the previous frequency's end state `y` (at `t = 0` mod the
//! forcing period `T = 2 pi / Omega`). The stroboscopic map
//!
//! ```text
//! y_{m+1} = P(y_m),     P = flow over [0, T],     y = (q, q'),
//! ```
//!
//! is iterated through a transient of at most `transient` periods, ending
//! early once it settles (the last `p` points repeat the `p` before them to
//! `tol`, `p <= max_order`, and are `p` distinct points: the detection of
//! [`crate::periodic`]); then `samples` points `y_m` are recorded. Each
//! frequency is classified
//!
//! * `periodic` with its period multiple `p` when the recorded points repeat with period `p`;
//! * otherwise from the largest Lyapunov exponent `lambda_1 +- e` of
//!   [`crate::lyapunov`] (one tangent vector, per unit time):
//!   `chaotic` if `lambda_1 > max(3 e, zero_tol)`, `quasi_periodic` if
//!   `|lambda_1| <= max(3 e, zero_tol)`, and `unsettled` if `lambda_1` is
//!   clearly negative (a periodic attractor the transient has not yet reached,
//!   or one of period above `max_order`).
//!
//! The two directions run in parallel (rayon); each is sequential, so the
//! diagram does not depend on the thread count.

use crate::dopri::OdeError;
use crate::lyapunov::{lyapunov_model, BenettinOptions, LyapunovError, LyapunovOptions};
use crate::model_ode::{ModelOde, ModelOdeError};
use crate::model_sim::ModelSim;
use crate::periodic::detect_period;
use crate::sim::SimOptions;
use gearmodel::Model;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use thiserror::Error;

/// Failures of a sweep.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BifurcationError {
    #[error("at omega = {omega} from {y:?}: {source}")]
    Ode { omega: f64, y: Vec<f64>, source: OdeError },
    #[error(transparent)]
    Model(#[from] ModelOdeError),
    #[error("at omega = {omega}: {source}")]
    Lyapunov { omega: f64, source: LyapunovError },
    #[error("bifurcation option `{field}`: {reason}")]
    Option { field: &'static str, reason: String },
}

/// Sweep direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Up,
    Down,
}

/// What the attractor reached at one frequency looks like.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Classification {
    Periodic,
    QuasiPeriodic,
    Chaotic,
    /// Not periodic within the budget but with a clearly negative largest exponent.
    Unsettled,
    /// The response left the bounded region `max_i |y_i| <= escape` (e.g. a
    /// parametric instability of the linear law outside the gap): no attractor.
    Unbounded,
}

/// Options of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BifurcationOptions {
    pub sim: SimOptions,
    /// Most transient periods per frequency (fewer once the map settles).
    pub transient: usize,
    /// Stroboscopic samples recorded per frequency.
    pub samples: usize,
    /// Largest period multiple looked for.
    pub max_order: usize,
    /// Stroboscopic points repeat when closer than this (max norm).
    pub tol: f64,
    /// The largest exponent's run at non-periodic frequencies (periods, blocks, transient).
    pub lyapunov: BenettinOptions,
    /// `|lambda_1|` below this (per unit time) counts as zero whatever its error bar.
    pub zero_tol: f64,
    /// A stroboscopic state with `max_i |y_i| > escape` is unbounded.
    pub escape: f64,
}

impl Default for BifurcationOptions {
    fn default() -> Self {
        BifurcationOptions {
            sim: SimOptions { rtol: 1e-9, atol: 1e-11, ..SimOptions::default() },
            transient: 600,
            samples: 64,
            max_order: 16,
            tol: 1e-7,
            lyapunov: BenettinOptions { exponents: 1, transient: 20, intervals: 400, blocks: 8 },
            zero_tol: 1e-3,
            escape: 1e4,
        }
    }
}

impl BifurcationOptions {
    fn check(&self) -> Result<(), BifurcationError> {
        let bad = |field, reason: &str| Err(BifurcationError::Option { field, reason: reason.into() });
        if self.samples < 2 * self.max_order.max(1) {
            return bad("samples", "must be at least 2 max_order to see a period");
        }
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return bad("tol", "must be finite and > 0");
        }
        if !(self.escape > 0.0) {
            return bad("escape", "must be > 0");
        }
        if !(self.zero_tol.is_finite() && self.zero_tol >= 0.0) {
            return bad("zero_tol", "must be finite and >= 0");
        }
        Ok(())
    }
}

/// One frequency of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BifurcationPoint {
    pub omega: f64,
    pub direction: Direction,
    pub classification: Classification,
    /// `Some(p)` when periodic.
    pub period_multiple: Option<usize>,
    /// The recorded stroboscopic states `(q, q')(m T)`, oldest first.
    pub samples: Vec<Vec<f64>>,
    /// Largest exponent and its error bar (non-periodic frequencies only).
    pub lambda_max: Option<f64>,
    pub lambda_max_error: Option<f64>,
    /// Transient periods integrated before recording.
    pub transient_periods: usize,
}

/// Both sweeps over the same frequencies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BifurcationDiagram {
    /// Ascending `Omega`.
    pub up: Vec<BifurcationPoint>,
    /// Descending `Omega`.
    pub down: Vec<BifurcationPoint>,
}

/// Sweeps up and down over `omegas` (any order; sorted here), each starting
/// from `y0`, in parallel.
pub fn bifurcation_diagram(
    model: &Model,
    omegas: &[f64],
    y0: &[f64],
    opts: &BifurcationOptions,
) -> Result<BifurcationDiagram, BifurcationError> {
    let mut up_omegas = omegas.to_vec();
    up_omegas.sort_by(f64::total_cmp);
    let down_omegas: Vec<f64> = up_omegas.iter().rev().copied().collect();
    let (up, down) = rayon::join(
        || stroboscopic_sweep(model, &up_omegas, Direction::Up, y0, opts),
        || stroboscopic_sweep(model, &down_omegas, Direction::Down, y0, opts),
    );
    Ok(BifurcationDiagram { up: up?, down: down? })
}

/// One sweep over `omegas` in the given order from `y0`, labelled `direction`.
pub fn stroboscopic_sweep(
    model: &Model,
    omegas: &[f64],
    direction: Direction,
    y0: &[f64],
    opts: &BifurcationOptions,
) -> Result<Vec<BifurcationPoint>, BifurcationError> {
    opts.check()?;
    let mut y = y0.to_vec();
    let mut out = Vec::with_capacity(omegas.len());
    for &omega in omegas {
        let point = sweep_point(model, omega, direction, &y, opts)?;
        // an unbounded response leaves the next frequency to start where this one did
        if let (Some(last), false) = (point.samples.last(), point.classification == Classification::Unbounded) {
            y.clone_from(last);
        }
        out.push(point);
    }
    Ok(out)
}

/// Transient, samples and classification at one frequency.
fn sweep_point(
    model: &Model,
    omega: f64,
    direction: Direction,
    y0: &[f64],
    opts: &BifurcationOptions,
) -> Result<BifurcationPoint, BifurcationError> {
    let ode = ModelOde::new(model.clone(), omega)?;
    let want = 2 * ode.dof();
    if y0.len() != want {
        return Err(ModelOdeError::StateLength { got: y0.len(), want }.into());
    }
    let mut map =
        StroboscopicMap { sim: ModelSim::new(ode, opts.sim), period: TAU / omega, omega, escape: opts.escape };
    let (y, transient_periods) = map.settle(y0, opts.transient, opts.max_order, opts.tol)?;
    let samples = map.iterate(&y, opts.samples)?;
    let (order, _) = detect_period(&samples, opts.max_order, opts.tol);
    if escaped(&y, opts.escape) || samples.iter().any(|s| escaped(s, opts.escape)) {
        let samples = samples.into_iter().take_while(|s| !escaped(s, opts.escape)).collect();
        return Ok(BifurcationPoint {
            omega,
            direction,
            classification: Classification::Unbounded,
            period_multiple: None,
            samples,
            lambda_max: None,
            lambda_max_error: None,
            transient_periods,
        });
    }
    let mut point = BifurcationPoint {
        omega,
        direction,
        classification: Classification::Periodic,
        period_multiple: order,
        samples,
        lambda_max: None,
        lambda_max_error: None,
        transient_periods,
    };
    if order.is_none() {
        let start = point.samples.last().map_or(y, Clone::clone);
        let lo = LyapunovOptions { sim: opts.sim, benettin: BenettinOptions { exponents: 1, ..opts.lyapunov } };
        let spec =
            lyapunov_model(model, omega, &start, &lo).map_err(|source| BifurcationError::Lyapunov { omega, source })?;
        let (lambda, err) = spec.largest();
        point.classification = classify_exponent(lambda, err, opts.zero_tol);
        point.lambda_max = Some(lambda);
        point.lambda_max_error = Some(err);
    }
    Ok(point)
}

/// `max_i |y_i| > bound`, or a non-finite entry.
fn escaped(y: &[f64], bound: f64) -> bool {
    y.iter().any(|v| !(v.abs() <= bound))
}

/// The class of a non-periodic response from its largest exponent `lambda +- err`.
pub fn classify_exponent(lambda: f64, err: f64, zero_tol: f64) -> Classification {
    let band = (3.0 * err).max(zero_tol);
    if lambda > band {
        Classification::Chaotic
    } else if lambda >= -band {
        Classification::QuasiPeriodic
    } else {
        Classification::Unsettled
    }
}

/// The stroboscopic map of one model at one frequency.
pub struct StroboscopicMap {
    sim: ModelSim,
    period: f64,
    omega: f64,
    /// Iteration stops at a state with `max_i |y_i| > escape`.
    pub escape: f64,
}

impl StroboscopicMap {
    pub fn new(model: &Model, omega: f64, sim: SimOptions) -> Result<Self, ModelOdeError> {
        let ode = ModelOde::new(model.clone(), omega)?;
        Ok(StroboscopicMap { sim: ModelSim::new(ode, sim), period: TAU / omega, omega, escape: f64::INFINITY })
    }

    /// `P(y)`: one forcing period from `t = 0`; a state that overflows on the
    /// way is returned as infinite (escaped).
    pub fn step(&mut self, y: &[f64]) -> Result<Vec<f64>, BifurcationError> {
        match self.sim.run(0.0, y, self.period, f64::INFINITY) {
            Ok(run) => Ok(run.y),
            Err(OdeError::NonFiniteState { .. }) => Ok(vec![f64::INFINITY; y.len()]),
            Err(source) => Err(BifurcationError::Ode { omega: self.omega, y: y.to_vec(), source }),
        }
    }

    /// `count` iterates `P(y), P^2(y), ...`.
    pub fn iterate(&mut self, y: &[f64], count: usize) -> Result<Vec<Vec<f64>>, BifurcationError> {
        let mut out: Vec<Vec<f64>> = Vec::with_capacity(count);
        let mut cur = y.to_vec();
        for _ in 0..count {
            cur = self.step(&cur)?;
            out.push(cur.clone());
            if escaped(&cur, self.escape) {
                break;
            }
        }
        Ok(out)
    }

    /// Iterate at most `max_periods` times, stopping once the last points repeat
    /// with some period `p <= max_order` to `tol`; the final point and the periods used.
    pub fn settle(
        &mut self,
        y: &[f64],
        max_periods: usize,
        max_order: usize,
        tol: f64,
    ) -> Result<(Vec<f64>, usize), BifurcationError> {
        let mut strobe: Vec<Vec<f64>> = vec![y.to_vec()];
        for m in 1..=max_periods {
            let next = self.step(&strobe[strobe.len() - 1])?;
            let out = escaped(&next, self.escape);
            strobe.push(next);
            if out || detect_period(&strobe, max_order, tol).0.is_some() {
                return Ok((strobe.pop().unwrap_or_default(), m));
            }
            if strobe.len() > 2 * max_order + 2 {
                strobe.remove(0);
            }
        }
        Ok((strobe.pop().unwrap_or_default(), max_periods))
    }
}
