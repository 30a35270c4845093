//! Poincare sections, phase portraits and amplitude spectra of a steady
//! response of the generic model (docs/theory.md 8.2, 8.4).
//!
//! * Poincare section: the stroboscopic states `(q_i, q_i')(m T)`,
//!   `T = 2 pi / Omega`, after a transient (the section `t = 0 mod T` of the
//!   extended phase space).
//! * Phase portrait: `(q, q')(t_j)` at `t_j = j dt` uniformly in `t`, taken on
//!   the dense output of the event-driven run ([`ModelSim::run_sampled`]).
//! * Amplitude spectrum: `N` uniform samples `x_j = x(t_j)` over `P` whole
//!   forcing periods (`dt = P T / N`), their DFT `X_m = sum_j x_j e^{-2 pi i j m / N}`
//!   (`rustfft`), and the one-sided amplitudes
//!
//! ```text
//! A_0 = |X_0| / N,   A_m = 2 |X_m| / N  (0 < m < N/2),   at frequency m Omega / P,
//! ```
//!
//! so a response `x = a_0 + sum_h (a_h cos h Omega t + b_h sin h Omega t)`
//! shows `A_{hP} = sqrt(a_h^2 + b_h^2)` with no leakage when the window holds
//! whole orbits (a period-`nu` orbit needs `P` a multiple of `nu`; its lines
//! are at multiples of `Omega / nu`).

use crate::dopri::OdeError;
use crate::model_ode::{element_deflection, ModelOde, ModelOdeError};
use crate::model_sim::ModelSim;
use crate::sim::SimOptions;
use gearmodel::Model;
use rustfft::{num_complex::Complex, FftPlanner};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use thiserror::Error;

/// Failures of the section, portrait and spectrum runs.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SpectrumError {
    #[error(transparent)]
    Ode(#[from] OdeError),
    #[error(transparent)]
    Model(#[from] ModelOdeError),
    #[error("spectrum option `{field}`: {reason}")]
    Option { field: &'static str, reason: String },
}

/// The stroboscopic points of a steady response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoincareSection {
    pub omega: f64,
    /// `(q, q')(m T)` for `m = transient + 1 ..= transient + count`.
    pub points: Vec<Vec<f64>>,
}

/// Uniform samples of a steady response in time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhasePortrait {
    pub omega: f64,
    /// Sample times, measured from the end of the transient.
    pub t: Vec<f64>,
    /// `(q, q')(t_j)`.
    pub states: Vec<Vec<f64>>,
}

/// One-sided amplitude spectra of every coordinate and element deflection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AmplitudeSpectrum {
    pub omega: f64,
    /// Forcing periods in the window.
    pub periods: usize,
    /// Frequency of each line in units of `Omega` (`m / periods`).
    pub frequency: Vec<f64>,
    /// `amplitude[i][m]`: coordinate `q_i`.
    pub coordinates: Vec<Vec<f64>>,
    /// `deflections[e][m]`: element deflection `u_e`.
    pub deflections: Vec<Vec<f64>>,
}

impl AmplitudeSpectrum {
    /// Index of the line at `harmonic` times `Omega` (`harmonic` may be a multiple of `1 / periods`).
    pub fn line(&self, harmonic: f64) -> Option<usize> {
        let m = (harmonic * self.periods as f64).round();
        (m >= 0.0 && (m as usize) < self.frequency.len()).then_some(m as usize)
    }
}

/// A settled simulator: the state after `transient` forcing periods from `y0`.
fn settle(
    model: &Model,
    omega: f64,
    y0: &[f64],
    transient: usize,
    sim: SimOptions,
) -> Result<(ModelSim, Vec<f64>), SpectrumError> {
    let ode = ModelOde::new(model.clone(), omega)?;
    let want = 2 * ode.dof();
    if y0.len() != want {
        return Err(ModelOdeError::StateLength { got: y0.len(), want }.into());
    }
    let mut s = ModelSim::new(ode, sim);
    let period = TAU / omega;
    let mut y = y0.to_vec();
    for _ in 0..transient {
        y = s.run(0.0, &y, period, f64::INFINITY)?.y;
    }
    Ok((s, y))
}

/// The Poincare (stroboscopic) section: `count` points after `transient` periods.
pub fn poincare_section(
    model: &Model,
    omega: f64,
    y0: &[f64],
    transient: usize,
    count: usize,
    sim: SimOptions,
) -> Result<PoincareSection, SpectrumError> {
    let (mut s, mut y) = settle(model, omega, y0, transient, sim)?;
    let period = TAU / omega;
    let mut points = Vec::with_capacity(count);
    for _ in 0..count {
        y = s.run(0.0, &y, period, f64::INFINITY)?.y;
        points.push(y.clone());
    }
    Ok(PoincareSection { omega, points })
}

/// `samples_per_period` uniform samples per forcing period over `periods`
/// periods after `transient` (the end point excluded).
pub fn phase_portrait(
    model: &Model,
    omega: f64,
    y0: &[f64],
    transient: usize,
    periods: usize,
    samples_per_period: usize,
    sim: SimOptions,
) -> Result<PhasePortrait, SpectrumError> {
    if periods == 0 || samples_per_period == 0 {
        return Err(SpectrumError::Option {
            field: "periods",
            reason: "periods and samples per period must be > 0".into(),
        });
    }
    let (mut s, y) = settle(model, omega, y0, transient, sim)?;
    let period = TAU / omega;
    let mut t = Vec::with_capacity(periods * samples_per_period);
    let mut states = Vec::with_capacity(periods * samples_per_period);
    let mut cur = y;
    // one run per forcing period from t = 0 (the field is T-periodic), so the
    // sample times stay exact multiples of dt
    let dt = period / samples_per_period as f64;
    let times: Vec<f64> = (0..samples_per_period).map(|j| j as f64 * dt).collect();
    for p in 0..periods {
        let (run, samples) = s.run_sampled(0.0, &cur, period, f64::INFINITY, &times)?;
        t.extend(times.iter().map(|tj| p as f64 * period + tj));
        states.extend(samples);
        cur = run.y;
    }
    Ok(PhasePortrait { omega, t, states })
}

/// The amplitude spectrum of the response after `transient` periods, over a
/// window of `periods` whole forcing periods sampled `samples_per_period`
/// times per period.
pub fn amplitude_spectrum(
    model: &Model,
    omega: f64,
    y0: &[f64],
    transient: usize,
    periods: usize,
    samples_per_period: usize,
    sim: SimOptions,
) -> Result<AmplitudeSpectrum, SpectrumError> {
    let portrait = phase_portrait(model, omega, y0, transient, periods, samples_per_period, sim)?;
    let ode = ModelOde::new(model.clone(), omega)?;
    let n = ode.dof();
    let coordinates: Vec<Vec<f64>> =
        (0..n).map(|i| amplitudes(&portrait.states.iter().map(|y| y[i]).collect::<Vec<_>>())).collect();
    let deflections: Vec<Vec<f64>> = ode
        .model()
        .elements
        .iter()
        .map(|el| {
            let u: Vec<f64> = portrait
                .t
                .iter()
                .zip(&portrait.states)
                .map(|(t, y)| element_deflection(el, omega, *t, y, n).0)
                .collect();
            amplitudes(&u)
        })
        .collect();
    let lines = coordinates.first().map_or(0, Vec::len);
    let frequency = (0..lines).map(|m| m as f64 / periods as f64).collect();
    Ok(AmplitudeSpectrum { omega, periods, frequency, coordinates, deflections })
}

/// One-sided amplitudes `A_0 = |X_0| / N`, `A_m = 2 |X_m| / N` for
/// `0 < m < N / 2` (and `A_{N/2} = |X_{N/2}| / N` for even `N`) of uniform samples.
pub fn amplitudes(signal: &[f64]) -> Vec<f64> {
    let n = signal.len();
    if n == 0 {
        return Vec::new();
    }
    let mut buf: Vec<Complex<f64>> = signal.iter().map(|&x| Complex::new(x, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let scale = 1.0 / n as f64;
    (0..=n / 2)
        .map(|m| {
            let double = m > 0 && 2 * m != n;
            buf[m].norm() * scale * if double { 2.0 } else { 1.0 }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::amplitudes;
    use std::f64::consts::TAU;

    #[test]
    fn amplitudes_of_a_trigonometric_sum() {
        let n = 64;
        let x: Vec<f64> = (0..n)
            .map(|j| 0.5 + 2.0 * (TAU * 3.0 * j as f64 / n as f64).cos() - (TAU * 5.0 * j as f64 / n as f64).sin())
            .collect();
        let a = amplitudes(&x);
        assert_eq!(a.len(), 33);
        for (m, want) in [(0, 0.5), (3, 2.0), (5, 1.0), (4, 0.0)] {
            assert!((a[m] - want).abs() < 1e-13, "line {m}: {} vs {want}", a[m]);
        }
    }
}
