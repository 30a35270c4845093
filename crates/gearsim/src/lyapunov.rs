//! Lyapunov exponents by Benettin's method (Benettin et al. 1980; docs/theory.md 8.3).
//!
//! Along a trajectory `y(t)` of `y' = f(t, y)` (dimension `d`) integrate `k`
//! tangent vectors `Y = [y_1 .. y_k]` of the variational equation
//!
//! ```text
//! Y' = A(t) Y,     A = df/dy (t, y(t)),
//! ```
//!
//! and every renormalisation interval `T` (the forcing period `2 pi / Omega`
//! for the gear models) factor `Y(t_j + T) = Q_j R_j` by modified Gram-Schmidt
//! and go on from `Q_j`. Then
//!
//! ```text
//! lambda_i = lim_{J -> inf} (1 / (J T)) sum_{j=1..J} log R_j[i][i],     i = 1..k,
//! ```
//!
//! `k = 1` gives the largest exponent, `k = d` the whole spectrum, whose sum
//! is the time average of `trace A` (Liouville): for the generic model
//! `-trace(M^-1 C_total)` exactly (`sum_i log R_j[i][i] = log |det Phi_j|` on
//! every interval), the check [`LyapunovSpectrum::expected_sum`].
//!
//! The field of the gear models is continuous across the element surfaces
//! `u_e = ±b_e` (only its derivative jumps), so no saltation matrix enters:
//! at the event restarts of [`crate::model_sim`] the tangent vectors just
//! continue. The error estimate of each exponent is the standard error of the
//! mean over `B` consecutive blocks of the averaging run,
//! `sd(lambda_i^(1..B)) / sqrt(B)` with the block means `lambda_i^(b)`.
//! Exponents are per unit of time `t`.
//!
//! Entry points: [`lyapunov_model`] for a [`gearmodel::Model`] (any `n`,
//! event restarts at every element surface); [`lyapunov_jvp`] for any
//! [`OdeSystem`] with a Jacobian-vector product; [`lyapunov_variational`] for
//! any [`OdeSystem`] that integrates its own full variational equation (state
//! followed by `Phi`, `d x d` column by column, as `ModelOde::variational`).

use crate::dopri::{Dopri5, Dopri5Options, OdeError, OdeSystem};
use crate::model_ode::{ModelOde, ModelOdeError};
use crate::model_sim::ModelSim;
use crate::sim::SimOptions;
use gearmodel::Model;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use thiserror::Error;

/// Failures of a Lyapunov computation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LyapunovError {
    #[error(transparent)]
    Ode(#[from] OdeError),
    #[error(transparent)]
    Model(#[from] ModelOdeError),
    #[error("lyapunov option `{field}`: {reason}")]
    Option { field: &'static str, reason: String },
    #[error("tangent vector {index} collapsed to zero at t = {t} (increase the tolerance or shorten the interval)")]
    Degenerate { index: usize, t: f64 },
}

fn bad(field: &'static str, reason: impl Into<String>) -> LyapunovError {
    LyapunovError::Option { field, reason: reason.into() }
}

/// How long to run and how many exponents (shared by every entry point).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BenettinOptions {
    /// Number of exponents `k` (tangent vectors), `1 <= k <= d`.
    pub exponents: usize,
    /// Intervals integrated (state and tangents, renormalised) before averaging.
    pub transient: usize,
    /// Intervals averaged; split into `blocks` blocks (the remainder is not used).
    pub intervals: usize,
    /// Independent blocks for the error estimate, `>= 2`.
    pub blocks: usize,
}

impl BenettinOptions {
    fn check(&self, d: usize) -> Result<(), LyapunovError> {
        if self.exponents == 0 || self.exponents > d {
            return Err(bad("exponents", format!("{} not in 1..={d}", self.exponents)));
        }
        if self.blocks < 2 {
            return Err(bad("blocks", format!("{}: need at least 2 for an error estimate", self.blocks)));
        }
        if self.intervals < self.blocks {
            return Err(bad("intervals", format!("{} fewer than the {} blocks", self.intervals, self.blocks)));
        }
        Ok(())
    }
}

/// Options of [`lyapunov_model`]: the interval is the forcing period `2 pi / Omega`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LyapunovOptions {
    pub sim: SimOptions,
    pub benettin: BenettinOptions,
}

impl LyapunovOptions {
    /// The largest exponent only (`k = 1`): 100 transient and 1000 averaged periods in 10 blocks.
    pub fn largest() -> Self {
        LyapunovOptions {
            sim: SimOptions::default(),
            benettin: BenettinOptions { exponents: 1, transient: 100, intervals: 1000, blocks: 10 },
        }
    }

    /// All `2n` exponents of a model of `n` coordinates.
    pub fn spectrum(n: usize) -> Self {
        let mut o = Self::largest();
        o.benettin.exponents = 2 * n;
        o
    }
}

/// Options of [`lyapunov_jvp`] and [`lyapunov_variational`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OdeLyapunovOptions {
    pub rtol: f64,
    pub atol: f64,
    /// Renormalisation interval `T` (time units of the system).
    pub interval: f64,
    /// The start time `t0`.
    pub t0: f64,
    pub benettin: BenettinOptions,
    /// The exact sum of all `d` exponents when known (the time average of `trace A`).
    pub expected_sum: Option<f64>,
}

/// Exponents with error bars.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LyapunovSpectrum {
    /// `lambda_1 >= lambda_2 >= ...` (as computed; the order of the QR columns), per unit time.
    pub exponents: Vec<f64>,
    /// Standard error of each exponent over the blocks.
    pub errors: Vec<f64>,
    /// Per block, the mean of each exponent over that block.
    pub block_means: Vec<Vec<f64>>,
    /// `sum_i lambda_i` (the full spectrum's is the mean of `trace A`).
    pub spectrum_sum: f64,
    /// `-trace(M^-1 C_total)` for the generic model, or the caller's value.
    pub expected_sum: Option<f64>,
    /// Averaging time `J T`.
    pub averaging_time: f64,
    /// The state (without tangents) at the end of the run.
    pub y_end: Vec<f64>,
}

impl LyapunovSpectrum {
    /// The largest exponent and its error.
    pub fn largest(&self) -> (f64, f64) {
        (self.exponents[0], self.errors[0])
    }
}

/// Orthonormalise the `k` columns of length `d` stored after the state in `z`
/// (column `j` at `d + d j`) by modified Gram-Schmidt; returns `log R[i][i]`.
fn orthonormalise(z: &mut [f64], d: usize, k: usize, t: f64) -> Result<Vec<f64>, LyapunovError> {
    let mut logs = Vec::with_capacity(k);
    for i in 0..k {
        let (done, rest) = z[d..].split_at_mut(d * i);
        let qi = &mut rest[..d];
        for l in 0..i {
            let ql = &done[d * l..d * (l + 1)];
            let r: f64 = qi.iter().zip(ql).map(|(a, b)| a * b).sum();
            qi.iter_mut().zip(ql).for_each(|(a, b)| *a -= r * b);
        }
        let norm = qi.iter().map(|a| a * a).sum::<f64>().sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            return Err(LyapunovError::Degenerate { index: i, t });
        }
        qi.iter_mut().for_each(|a| *a /= norm);
        logs.push(norm.ln());
    }
    Ok(logs)
}

/// The state `y0` followed by the first `k` unit vectors of `R^d`.
fn with_unit_tangents(y0: &[f64], k: usize) -> Vec<f64> {
    let d = y0.len();
    let mut z = Vec::with_capacity(d + d * k);
    z.extend_from_slice(y0);
    z.extend((0..d * k).map(|m| f64::from(u8::from(m % d == m / d))));
    z
}

/// Benettin's recursion: `advance(j, z)` integrates the state and tangents in
/// `z` over interval `j` (counting from 0); the tangents are renormalised after
/// each and `log R_ii` summed per block after the transient.
fn benettin(
    y0: &[f64],
    interval: f64,
    opts: &BenettinOptions,
    expected_sum: Option<f64>,
    mut advance: impl FnMut(usize, &mut Vec<f64>) -> Result<(), LyapunovError>,
) -> Result<LyapunovSpectrum, LyapunovError> {
    let d = y0.len();
    opts.check(d)?;
    let k = opts.exponents;
    let block_len = opts.intervals / opts.blocks;
    let mut z = with_unit_tangents(y0, k);
    let mut block_means = vec![vec![0.0; k]; opts.blocks];
    for j in 0..opts.transient + block_len * opts.blocks {
        advance(j, &mut z)?;
        let logs = orthonormalise(&mut z, d, k, (j + 1) as f64 * interval)?;
        if let Some(avg) = j.checked_sub(opts.transient) {
            let block = &mut block_means[avg / block_len];
            block.iter_mut().zip(&logs).for_each(|(b, l)| *b += l / (block_len as f64 * interval));
        }
    }
    let (exponents, errors) = mean_and_standard_error(&block_means, k);
    Ok(LyapunovSpectrum {
        spectrum_sum: exponents.iter().sum(),
        exponents,
        errors,
        block_means,
        expected_sum,
        averaging_time: (block_len * opts.blocks) as f64 * interval,
        y_end: z[..d].to_vec(),
    })
}

/// Mean over the blocks and `sd / sqrt(B)` (sample standard deviation), per exponent.
fn mean_and_standard_error(blocks: &[Vec<f64>], k: usize) -> (Vec<f64>, Vec<f64>) {
    let b = blocks.len() as f64;
    let mean: Vec<f64> = (0..k).map(|i| blocks.iter().map(|m| m[i]).sum::<f64>() / b).collect();
    let err = (0..k)
        .map(|i| {
            let var = blocks.iter().map(|m| (m[i] - mean[i]).powi(2)).sum::<f64>() / (b - 1.0);
            (var / b).sqrt()
        })
        .collect();
    (mean, err)
}

/// Lyapunov exponents of the generic model at `omega` from the state `y0 = (q, q')`,
/// renormalised every forcing period, with event restarts at every element surface.
pub fn lyapunov_model(
    model: &Model,
    omega: f64,
    y0: &[f64],
    opts: &LyapunovOptions,
) -> Result<LyapunovSpectrum, LyapunovError> {
    let mut ode = ModelOde::new(model.clone(), omega)?;
    let d = 2 * ode.dof();
    if y0.len() != d {
        return Err(ModelOdeError::StateLength { got: y0.len(), want: d }.into());
    }
    opts.benettin.check(d)?;
    ode.tangents = opts.benettin.exponents;
    let expected = -ode.damping_trace();
    let mut sim = ModelSim::new(ode, opts.sim);
    let period = TAU / omega;
    // the field is `period`-periodic in t: every interval runs over [0, period]
    benettin(y0, period, &opts.benettin, Some(expected), |_, z| {
        *z = sim.run(0.0, z, period, f64::INFINITY)?.y;
        Ok(())
    })
}

/// A system with its tangent vectors appended: `y' = f(t, y)`, `y_j' = J(t, y) y_j`.
struct TangentOde<S, J> {
    sys: S,
    jvp: J,
    d: usize,
    k: usize,
}

impl<S: OdeSystem, J: FnMut(f64, &[f64], &[f64], &mut [f64])> OdeSystem for TangentOde<S, J> {
    fn dim(&self) -> usize {
        self.d * (1 + self.k)
    }

    fn rhs(&mut self, t: f64, z: &[f64], dz: &mut [f64]) {
        let d = self.d;
        self.sys.rhs(t, &z[..d], &mut dz[..d]);
        for j in 1..=self.k {
            let (v, out) = (&z[d * j..d * (j + 1)], &mut dz[d * j..d * (j + 1)]);
            (self.jvp)(t, &z[..d], v, out);
        }
    }
}

fn solver(dim: usize, opts: &OdeLyapunovOptions) -> Result<Dopri5, LyapunovError> {
    if !(opts.interval.is_finite() && opts.interval > 0.0) {
        return Err(bad("interval", format!("{}: must be finite and > 0", opts.interval)));
    }
    if !opts.t0.is_finite() {
        return Err(bad("t0", "must be finite"));
    }
    Ok(Dopri5::new(Dopri5Options::new(dim, opts.rtol, opts.atol)))
}

/// Lyapunov exponents of any smooth system `sys` from `y0`, with the tangent
/// vectors driven by `jvp(t, y, v, out)`: `out = (df/dy)(t, y) v`.
pub fn lyapunov_jvp<S: OdeSystem>(
    sys: S,
    jvp: impl FnMut(f64, &[f64], &[f64], &mut [f64]),
    y0: &[f64],
    opts: &OdeLyapunovOptions,
) -> Result<LyapunovSpectrum, LyapunovError> {
    let d = sys.dim();
    if y0.len() != d {
        return Err(bad("y0", format!("{} entries, the system has {d}", y0.len())));
    }
    opts.benettin.check(d)?;
    let mut ode = TangentOde { sys, jvp, d, k: opts.benettin.exponents };
    let mut dp = solver(ode.dim(), opts)?;
    let (t0, h) = (opts.t0, opts.interval);
    benettin(y0, h, &opts.benettin, opts.expected_sum, |j, z| {
        let ta = t0 + j as f64 * h;
        dp.solve(&mut ode, ta, z, ta + h)?;
        Ok(())
    })
}

/// Lyapunov exponents of a system `sys` of dimension `d + d^2` that integrates
/// its own variational equation (state `y` of dimension `state_dim = d`, then
/// `Phi` column by column): every interval starts from `(y, I)`, and the
/// tangent basis is carried as `Q <- Phi Q`.
pub fn lyapunov_variational<S: OdeSystem>(
    mut sys: S,
    state_dim: usize,
    y0: &[f64],
    opts: &OdeLyapunovOptions,
) -> Result<LyapunovSpectrum, LyapunovError> {
    let d = state_dim;
    if sys.dim() != d + d * d || y0.len() != d {
        return Err(bad(
            "state_dim",
            format!("system dimension {} is not {d} + {d}^2 (y0 has {})", sys.dim(), y0.len()),
        ));
    }
    opts.benettin.check(d)?;
    let k = opts.benettin.exponents;
    let mut dp = solver(sys.dim(), opts)?;
    let (t0, h) = (opts.t0, opts.interval);
    let mut w = vec![0.0; d + d * d];
    benettin(y0, h, &opts.benettin, opts.expected_sum, |j, z| {
        let ta = t0 + j as f64 * h;
        w.copy_from_slice(&crate::model_ode::with_identity(&z[..d]));
        dp.solve(&mut sys, ta, &mut w, ta + h)?;
        apply_monodromy(&w[d..], &mut z[d..], d, k);
        z[..d].copy_from_slice(&w[..d]);
        Ok(())
    })
}

/// `Q <- Phi Q` for the `k` columns of `q` (each of length `d`), `Phi` column-major.
fn apply_monodromy(phi: &[f64], q: &mut [f64], d: usize, k: usize) {
    let mut col = vec![0.0; d];
    for j in 0..k {
        let qj = &mut q[d * j..d * (j + 1)];
        for (i, c) in col.iter_mut().enumerate() {
            *c = (0..d).map(|m| phi[m * d + i] * qj[m]).sum();
        }
        qj.copy_from_slice(&col);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gram_schmidt_gives_orthonormal_columns_and_log_diagonal() {
        // columns (3, 4) and (1, 0): R = [[5, 0.6], [0, 0.8]]
        let mut z = vec![0.0, 0.0, 3.0, 4.0, 1.0, 0.0];
        let logs = orthonormalise(&mut z, 2, 2, 0.0).unwrap();
        assert!((logs[0] - 5f64.ln()).abs() < 1e-15 && (logs[1] - 0.8f64.ln()).abs() < 1e-15, "{logs:?}");
        let dot = z[2] * z[4] + z[3] * z[5];
        assert!(dot.abs() < 1e-15);
    }

    #[test]
    fn standard_error_of_block_means() {
        let blocks = vec![vec![1.0], vec![2.0], vec![3.0], vec![4.0]];
        let (m, e) = mean_and_standard_error(&blocks, 1);
        // sample sd of 1..4 is sqrt(5/3)
        assert!((m[0] - 2.5).abs() < 1e-15 && (e[0] - (5.0f64 / 3.0 / 4.0).sqrt()).abs() < 1e-15);
    }
}
