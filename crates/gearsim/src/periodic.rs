//! Steady state by transient integration, and periodic orbits by shooting.
//!
//! * [`steady_state`]: integrate period by period until the stroboscopic samples
//!   `(x(kT), v(kT))` repeat with some period `p <= max_order` (a period-`p` orbit)
//!   or the period budget runs out, which is reported as such.
//! * [`shoot`]: Newton's method on the stroboscopic map `P(y0) - y0 = 0` over
//!   `nu` forcing periods, with the monodromy `dP/dy0` from the variational
//!   equation; converges to stable and unstable orbits alike.

use crate::dopri::OdeError;
use crate::floquet::eigenvalues2;
use crate::model::GearOde;
use crate::sim::{GearSim, SimOptions};
use gearmodel::GearParams;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum PeriodicError {
    #[error(transparent)]
    Ode(#[from] OdeError),
    #[error("not periodic within {periods} periods (last stroboscopic change {last_change:e})")]
    NotPeriodic {
        periods: usize,
        last_change: f64,
        /// State at the last stroboscopic time and the envelope of `x` over the
        /// last `max_order` periods (a chaotic or quasi-periodic band).
        y: [f64; 2],
        x_max: f64,
        x_min: f64,
    },
    #[error("shooting did not converge in {iterations} iterations (residual {residual:e})")]
    ShootingNotConverged { iterations: usize, residual: f64 },
    #[error("shooting Jacobian M - I is singular (a multiplier at +1)")]
    SingularShooting,
}

/// Options of [`steady_state`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SteadyOptions {
    pub sim: SimOptions,
    /// Stop after this many forcing periods.
    pub max_periods: usize,
    /// Stroboscopic points repeat when they differ by less than this.
    pub tol: f64,
    /// Largest orbit period (in forcing periods) looked for.
    pub max_order: usize,
}

impl Default for SteadyOptions {
    fn default() -> Self {
        SteadyOptions { sim: SimOptions::default(), max_periods: 20_000, tol: 1e-9, max_order: 8 }
    }
}

/// A steady periodic response found by transient integration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SteadyState {
    /// Orbit period in forcing periods (1 = period-1, 2 = period doubled, ...).
    pub order: usize,
    pub periods_integrated: usize,
    /// State at the final stroboscopic time.
    pub y: [f64; 2],
    /// Extrema over the last `order` periods.
    pub x_max: f64,
    pub x_min: f64,
    /// The last `order` stroboscopic points.
    pub strobe: Vec<[f64; 2]>,
}

/// Integrate from `y0` until the stroboscopic map settles onto a period-`p` orbit.
pub fn steady_state(
    params: &GearParams,
    omega: f64,
    y0: [f64; 2],
    opts: &SteadyOptions,
) -> Result<SteadyState, PeriodicError> {
    steady_state_observed(params, omega, y0, opts, |_| {})
}

/// [`steady_state`], calling `before_period(k)` before forcing period `k` is
/// integrated (a callback that unwinds ends the run). With a no-op callback
/// the result is [`steady_state`]'s.
pub fn steady_state_observed(
    params: &GearParams,
    omega: f64,
    y0: [f64; 2],
    opts: &SteadyOptions,
    mut before_period: impl FnMut(usize),
) -> Result<SteadyState, PeriodicError> {
    let mut sim = GearSim::new(GearOde::new(params.clone(), omega), opts.sim)?;
    let period = TAU / omega;
    let mut strobe: Vec<[f64; 2]> = vec![y0];
    let mut y = y0;
    let mut last_change = f64::INFINITY;
    let (mut env_max, mut env_min) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 1..=opts.max_periods {
        before_period(k);
        let t0 = (k - 1) as f64 * period;
        let track = if k + opts.max_order > opts.max_periods { t0 } else { f64::INFINITY };
        let r = sim.run(t0, &y, k as f64 * period, track, &[])?;
        if track.is_finite() {
            env_max = env_max.max(r.x_max);
            env_min = env_min.min(r.x_min);
        }
        y = [r.y[0], r.y[1]];
        strobe.push(y);
        let len = strobe.len();
        let (order, change1) = detect_period(&strobe, opts.max_order, opts.tol);
        if let Some(c) = change1 {
            last_change = c;
        }
        if let Some(p) = order {
            let t0 = k as f64 * period;
            let r = sim.run(t0, &y, t0 + p as f64 * period, t0, &[])?;
            return Ok(SteadyState {
                order: p,
                periods_integrated: k,
                y,
                x_max: r.x_max,
                x_min: r.x_min,
                strobe: strobe[len - p..].to_vec(),
            });
        }
        if strobe.len() > 2 * opts.max_order + 2 {
            strobe.remove(0);
        }
    }
    Err(PeriodicError::NotPeriodic { periods: opts.max_periods, last_change, y, x_max: env_max, x_min: env_min })
}

/// Largest component difference `max_i |a_i - b_i|`.
pub(crate) fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).reduce(f64::max).unwrap_or(0.0)
}

/// The period of the stroboscopic sequence `strobe` (oldest first): the
/// smallest `p <= max_order` (and `<= len / 2`) whose last `p` points repeat
/// the `p` before them to `tol` and are `p` clearly distinct points; with the
/// period-1 change `|y_k - y_{k-1}|` when there are two points.
pub(crate) fn detect_period<S: AsRef<[f64]>>(strobe: &[S], max_order: usize, tol: f64) -> (Option<usize>, Option<f64>) {
    let len = strobe.len();
    let at = |i: usize| strobe[len - 1 - i].as_ref();
    let mut change1 = None;
    for p in 1..=max_order.min(len / 2) {
        // period p: the last p points repeat the p before them
        let change = (0..p).map(|i| distance(at(i), at(i + p))).fold(0.0f64, f64::max);
        if p == 1 {
            change1 = Some(change);
        }
        // A decaying spiral onto a period-1 orbit whose rotation is near 2 pi / p
        // makes y_k - y_{k-p} small long before y_k - y_{k-1}: a genuine
        // period-p orbit has p clearly distinct stroboscopic points.
        let distinct = p == 1 || (0..p).all(|i| (i + 1..p).all(|j| distance(at(i), at(j)) > 1e3 * tol));
        if change < tol && distinct {
            return (Some(p), change1);
        }
    }
    (None, change1)
}

/// Options of [`shoot`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShootingOptions {
    pub sim: SimOptions,
    pub tol: f64,
    pub max_iter: usize,
    /// Samples per orbit for the Fourier coefficients.
    pub fourier_samples: usize,
    /// Harmonics kept in the Fourier coefficients of the orbit.
    pub harmonics: usize,
}

impl Default for ShootingOptions {
    fn default() -> Self {
        ShootingOptions {
            sim: SimOptions { rtol: 1e-12, atol: 1e-13, ..SimOptions::default() },
            tol: 1e-11,
            max_iter: 30,
            fourier_samples: 512,
            harmonics: 32,
        }
    }
}

/// A periodic orbit from shooting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShootingResult {
    pub omega: f64,
    pub nu: usize,
    /// `(x, v)` at `t = 0` on the orbit.
    pub y0: [f64; 2],
    pub x_max: f64,
    pub x_min: f64,
    /// `[a0, a1..aN, b1..bN]` in slow time `tau = Omega t / nu`.
    pub coeffs: Vec<f64>,
    pub monodromy: [[f64; 2]; 2],
    /// `(re, im)`, largest modulus first.
    pub multipliers: [(f64, f64); 2],
    pub iterations: usize,
    pub residual: f64,
}

/// Newton shooting for a period-`nu` orbit (`nu` forcing periods) from the guess `y0`.
pub fn shoot(
    params: &GearParams,
    omega: f64,
    nu: usize,
    y0: [f64; 2],
    opts: &ShootingOptions,
) -> Result<ShootingResult, PeriodicError> {
    let mut ode = GearOde::new(params.clone(), omega);
    ode.variational = true;
    let mut sim = GearSim::new(ode, opts.sim)?;
    let period = TAU * nu as f64 / omega;
    let mut y = y0;
    let mut residual = f64::INFINITY;
    for it in 0..=opts.max_iter {
        let r = sim.run(0.0, &[y[0], y[1], 1.0, 0.0, 0.0, 1.0], period, 0.0, &[])?;
        let p = [r.y[0] - y[0], r.y[1] - y[1]];
        residual = p[0].abs().max(p[1].abs());
        let m = [[r.y[2], r.y[4]], [r.y[3], r.y[5]]];
        if residual < opts.tol || it == opts.max_iter {
            if residual >= opts.tol {
                break;
            }
            // final pass: extrema and samples on the converged orbit
            let k = opts.fourier_samples.max(2 * opts.harmonics + 2);
            let times: Vec<f64> = (0..k).map(|i| period * i as f64 / k as f64).collect();
            let fin = sim.run(0.0, &[y[0], y[1], 1.0, 0.0, 0.0, 1.0], period, 0.0, &times)?;
            let coeffs = fourier_coefficients(&fin.samples, opts.harmonics);
            return Ok(ShootingResult {
                omega,
                nu,
                y0: y,
                x_max: fin.x_max,
                x_min: fin.x_min,
                coeffs,
                monodromy: m,
                multipliers: eigenvalues2(&m),
                iterations: it,
                residual,
            });
        }
        // (M - I) dy = -(P(y) - y)
        let a = [[m[0][0] - 1.0, m[0][1]], [m[1][0], m[1][1] - 1.0]];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if det.abs() < 1e-14 {
            return Err(PeriodicError::SingularShooting);
        }
        let dx = (-p[0] * a[1][1] + p[1] * a[0][1]) / det;
        let dv = (-a[0][0] * p[1] + a[1][0] * p[0]) / det;
        y = [y[0] + dx, y[1] + dv];
    }
    Err(PeriodicError::ShootingNotConverged { iterations: opts.max_iter, residual })
}

/// Trapezoidal (exact for band-limited) Fourier coefficients of uniform samples over one period.
pub fn fourier_coefficients(samples: &[[f64; 3]], harmonics: usize) -> Vec<f64> {
    let k = samples.len();
    let n = harmonics;
    let mut c = vec![0.0; 2 * n + 1];
    for (i, s) in samples.iter().enumerate() {
        let tau = TAU * i as f64 / k as f64;
        c[0] += s[1] / k as f64;
        for h in 1..=n {
            let (sn, cs) = (h as f64 * tau).sin_cos();
            c[h] += 2.0 * s[1] * cs / k as f64;
            c[n + h] += 2.0 * s[1] * sn / k as f64;
        }
    }
    c
}
