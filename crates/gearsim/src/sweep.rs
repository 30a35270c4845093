//! Brute-force frequency sweeps: each frequency starts from the previous end state.
//!
//! The classic bifurcation diagram of the gear literature: for each `Omega`
//! the steady state is reached by transient integration and its extrema and
//! stroboscopic points recorded. Sweeping up and down shows hysteresis.

use crate::periodic::{steady_state, PeriodicError, SteadyOptions};
use gearmodel::GearParams;
use serde::{Deserialize, Serialize};

/// One frequency of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    pub omega: f64,
    /// `None` when no periodic orbit was found within the period limit; then
    /// `x_max`/`x_min` are the envelope over the last periods integrated.
    pub order: Option<usize>,
    pub x_max: f64,
    pub x_min: f64,
    pub strobe: Vec<[f64; 2]>,
    pub periods: usize,
}

/// Sweep over `omegas` in the given order, starting from the static equilibrium.
pub fn sweep(params: &GearParams, omegas: &[f64], opts: &SteadyOptions) -> Result<Vec<SweepPoint>, PeriodicError> {
    sweep_from(params, omegas, [params.backlash + params.f0, 0.0], opts, |_, _| {})
}

/// Sweep over `omegas` from the state `y0`; after every frequency `on_point`
/// receives the points so far and the state the next frequency starts from
/// (a sweep resumed from that state continues exactly as the uninterrupted one).
pub fn sweep_from(
    params: &GearParams,
    omegas: &[f64],
    y0: [f64; 2],
    opts: &SteadyOptions,
    mut on_point: impl FnMut(&[SweepPoint], [f64; 2]),
) -> Result<Vec<SweepPoint>, PeriodicError> {
    let mut y = y0;
    let mut out = Vec::with_capacity(omegas.len());
    for &omega in omegas {
        match steady_state(params, omega, y, opts) {
            Ok(s) => {
                y = s.y;
                out.push(SweepPoint {
                    omega,
                    order: Some(s.order),
                    x_max: s.x_max,
                    x_min: s.x_min,
                    strobe: s.strobe,
                    periods: s.periods_integrated,
                });
            }
            Err(PeriodicError::NotPeriodic { periods, y: end, x_max, x_min, .. }) => {
                // no periodic orbit within the budget: record the envelope of the
                // last periods and go on from where the integration ended
                y = end;
                out.push(SweepPoint { omega, order: None, x_max, x_min, strobe: vec![end], periods });
            }
            Err(e) => return Err(e),
        }
        on_point(&out, y);
    }
    Ok(out)
}
