//! Reference problems with published solutions, for checking integrators.
//!
//! The Arenstorf orbit (restricted three-body problem, Hairer, Norsett and
//! Wanner, *Solving ODEs I*, section II.0): with `mu = 0.012277471`,
//!
//! ```text
//! y1'' = y1 + 2 y2' - mu' (y1 + mu) / D1 - mu (y1 - mu') / D2
//! y2'' = y2 - 2 y1' - mu' y2 / D1 - mu y2 / D2
//! D1 = ((y1 + mu)^2 + y2^2)^(3/2),  D2 = ((y1 - mu')^2 + y2^2)^(3/2),  mu' = 1 - mu
//! ```
//!
//! is periodic with period [`ARENSTORF_PERIOD`] from [`ARENSTORF_Y0`].

use crate::dopri::OdeSystem;

pub const ARENSTORF_MU: f64 = 0.012277471;
/// Initial state `(y1, y2, y1', y2')` of the periodic orbit.
#[allow(clippy::excessive_precision)] // the literals as printed in dopri5.f
pub const ARENSTORF_Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.00158510637908252240537862224];
#[allow(clippy::excessive_precision)]
pub const ARENSTORF_PERIOD: f64 = 17.0652165601579625588917206249;

/// Right-hand side of the Arenstorf problem (first-order form, 4 states).
pub fn arenstorf_rhs(y: &[f64], dy: &mut [f64]) {
    let mu = ARENSTORF_MU;
    let mp = 1.0 - mu;
    let d1 = ((y[0] + mu).powi(2) + y[1].powi(2)).powf(1.5);
    let d2 = ((y[0] - mp).powi(2) + y[1].powi(2)).powf(1.5);
    dy[0] = y[2];
    dy[1] = y[3];
    dy[2] = y[0] + 2.0 * y[3] - mp * (y[0] + mu) / d1 - mu * (y[0] - mp) / d2;
    dy[3] = y[1] - 2.0 * y[2] - mp * y[1] / d1 - mu * y[1] / d2;
}

/// The Arenstorf problem as an [`OdeSystem`].
#[derive(Debug, Clone, Copy, Default)]
pub struct Arenstorf;

impl OdeSystem for Arenstorf {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        arenstorf_rhs(y, dy);
    }
}
