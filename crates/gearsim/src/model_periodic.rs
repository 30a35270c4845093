//! Steady state and shooting for the generic model, the `n`-coordinate
//! counterparts of [`crate::periodic`]:
//!
//! * [`steady_state_model`]: integrate forcing period by forcing period
//!   (`T = 2 pi / Omega`) until the stroboscopic states `y(kT) = (q, q')(kT)`
//!   repeat with some period `p <= max_order` (the same detection as the spur pair).
//! * [`shoot_model`]: Newton on `P(y0) - y0 = 0`, `P` the flow over `nu T`,
//!   `(Phi - I) dy = -(P(y) - y)` with the monodromy `Phi = dP/dy0` from the
//!   `2n x 2n` variational equation; all `2n` Floquet multipliers, and
//!   Liouville's check `det Phi = exp(-trace(M^-1 C_total) nu T)` (the field is
//!   continuous across the surfaces, so no saltation matrices enter).

use crate::dopri::OdeError;
use crate::floquet::{multipliers, EigenError};
use crate::linalg::{determinant, solve};
use crate::model_ode::{with_identity, ModelOde, ModelOdeError};
use crate::model_sim::ModelSim;
use crate::periodic::{detect_period, ShootingOptions, SteadyOptions};
use gearmodel::Model;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use thiserror::Error;

/// Failures of steady state and shooting for the generic model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelPeriodicError {
    #[error(transparent)]
    Ode(#[from] OdeError),
    #[error(transparent)]
    Model(#[from] ModelOdeError),
    #[error(transparent)]
    Eigen(#[from] EigenError),
    #[error("not periodic within {periods} periods (last stroboscopic change {last_change:e})")]
    NotPeriodic {
        periods: usize,
        last_change: f64,
        /// State at the last stroboscopic time and the envelope of every
        /// deflection over the last `max_order` periods.
        y: Vec<f64>,
        u_max: Vec<f64>,
        u_min: Vec<f64>,
    },
    #[error("shooting did not converge in {iterations} iterations (residual {residual:e})")]
    ShootingNotConverged { iterations: usize, residual: f64 },
    #[error("shooting Jacobian Phi - I is singular (a multiplier at +1)")]
    SingularShooting,
}

/// A steady periodic response of the model found by transient integration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelSteadyState {
    /// Orbit period in forcing periods.
    pub order: usize,
    pub periods_integrated: usize,
    /// State `(q, q')` at the final stroboscopic time.
    pub y: Vec<f64>,
    /// Extrema over the last `order` periods, per element and per coordinate.
    pub u_max: Vec<f64>,
    pub u_min: Vec<f64>,
    pub q_max: Vec<f64>,
    pub q_min: Vec<f64>,
    /// The last `order` stroboscopic states.
    pub strobe: Vec<Vec<f64>>,
}

/// A periodic orbit of the model from shooting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelOrbit {
    pub omega: f64,
    pub nu: usize,
    /// `(q, q')` at `t = 0` on the orbit.
    pub y0: Vec<f64>,
    pub u_max: Vec<f64>,
    pub u_min: Vec<f64>,
    pub q_max: Vec<f64>,
    pub q_min: Vec<f64>,
    /// `Phi(nu T)`, `2n x 2n` column-major.
    pub monodromy: Vec<f64>,
    /// All `2n` multipliers `(re, im)`, largest modulus first.
    pub multipliers: Vec<(f64, f64)>,
    /// `|det Phi - exp(-trace(M^-1 C_total) nu T)| / exp(...)`.
    pub liouville_error: f64,
    pub iterations: usize,
    pub residual: f64,
}

fn check_state(y0: &[f64], model: &ModelOde) -> Result<(), ModelOdeError> {
    let want = 2 * model.dof();
    if y0.len() != want {
        return Err(ModelOdeError::StateLength { got: y0.len(), want });
    }
    Ok(())
}

/// Integrate from `y0 = (q, q')` until the stroboscopic map settles onto a period-`p` orbit.
pub fn steady_state_model(
    model: &Model,
    omega: f64,
    y0: &[f64],
    opts: &SteadyOptions,
) -> Result<ModelSteadyState, ModelPeriodicError> {
    steady_state_model_observed(model, omega, y0, opts, |_| {})
}

/// [`steady_state_model`], calling `before_period(k)` before forcing period
/// `k` is integrated (to report progress, or to stop: a callback that unwinds
/// ends the run). With a no-op callback the result is [`steady_state_model`]'s.
pub fn steady_state_model_observed(
    model: &Model,
    omega: f64,
    y0: &[f64],
    opts: &SteadyOptions,
    mut before_period: impl FnMut(usize),
) -> Result<ModelSteadyState, ModelPeriodicError> {
    let ode = ModelOde::new(model.clone(), omega)?;
    check_state(y0, &ode)?;
    let mut sim = ModelSim::new(ode, opts.sim);
    let period = TAU / omega;
    let mut strobe: Vec<Vec<f64>> = vec![y0.to_vec()];
    let mut y = y0.to_vec();
    let mut last_change = f64::INFINITY;
    let ne = model.elements.len();
    let (mut env_max, mut env_min) = (vec![f64::NEG_INFINITY; ne], vec![f64::INFINITY; ne]);
    for k in 1..=opts.max_periods {
        before_period(k);
        let t0 = (k - 1) as f64 * period;
        let track = if k + opts.max_order > opts.max_periods { t0 } else { f64::INFINITY };
        let r = sim.run(t0, &y, k as f64 * period, track)?;
        if track.is_finite() {
            envelope(&mut env_max, &mut env_min, &r.u_max, &r.u_min);
        }
        y = r.y;
        strobe.push(y.clone());
        let (order, change1) = detect_period(&strobe, opts.max_order, opts.tol);
        last_change = change1.unwrap_or(last_change);
        if let Some(p) = order {
            let t0 = k as f64 * period;
            let r = sim.run(t0, &y, t0 + p as f64 * period, t0)?;
            let strobe = strobe[strobe.len() - p..].to_vec();
            let (u_max, u_min, q_max, q_min) = (r.u_max, r.u_min, r.q_max, r.q_min);
            return Ok(ModelSteadyState { order: p, periods_integrated: k, y, u_max, u_min, q_max, q_min, strobe });
        }
        if strobe.len() > 2 * opts.max_order + 2 {
            strobe.remove(0);
        }
    }
    Err(ModelPeriodicError::NotPeriodic { periods: opts.max_periods, last_change, y, u_max: env_max, u_min: env_min })
}

fn envelope(max: &mut [f64], min: &mut [f64], r_max: &[f64], r_min: &[f64]) {
    for (m, r) in max.iter_mut().zip(r_max) {
        *m = m.max(*r);
    }
    for (m, r) in min.iter_mut().zip(r_min) {
        *m = m.min(*r);
    }
}

/// Newton shooting for a period-`nu` orbit (`nu` forcing periods) of the model from the guess `y0 = (q, q')`.
pub fn shoot_model(
    model: &Model,
    omega: f64,
    nu: usize,
    y0: &[f64],
    opts: &ShootingOptions,
) -> Result<ModelOrbit, ModelPeriodicError> {
    let mut ode = ModelOde::new(model.clone(), omega)?;
    check_state(y0, &ode)?;
    ode.variational = true;
    let liouville = (-ode.damping_trace() * TAU * nu as f64 / omega).exp();
    let mut sim = ModelSim::new(ode, opts.sim);
    let d = y0.len();
    let period = TAU * nu as f64 / omega;
    let mut y = y0.to_vec();
    let mut residual = f64::INFINITY;
    for it in 0..=opts.max_iter {
        let r = sim.run(0.0, &with_identity(&y), period, 0.0)?;
        let p: Vec<f64> = (0..d).map(|i| r.y[i] - y[i]).collect();
        residual = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let phi = &r.y[d..];
        if residual < opts.tol {
            let mult = multipliers(phi, d)?;
            let liouville_error = (determinant(phi, d) - liouville).abs() / liouville;
            return Ok(ModelOrbit {
                omega,
                nu,
                y0: y,
                u_max: r.u_max,
                u_min: r.u_min,
                q_max: r.q_max,
                q_min: r.q_min,
                monodromy: phi.to_vec(),
                multipliers: mult,
                liouville_error,
                iterations: it,
                residual,
            });
        }
        if it == opts.max_iter {
            break;
        }
        let mut a = phi.to_vec();
        for i in 0..d {
            a[i * d + i] -= 1.0;
        }
        let rhs: Vec<f64> = p.iter().map(|v| -v).collect();
        let dy = solve(&a, &rhs, d).ok_or(ModelPeriodicError::SingularShooting)?;
        for (yi, di) in y.iter_mut().zip(dy) {
            *yi += di;
        }
    }
    Err(ModelPeriodicError::ShootingNotConverged { iterations: opts.max_iter, residual })
}
