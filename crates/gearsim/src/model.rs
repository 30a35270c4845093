//! The spur-gear ODE in first-order form, from the same [`GearParams`] the IHBM uses:
//!
//! ```text
//! x' = v
//! v' = f0 - sum_j (j Omega)^2 f_j cos(j Omega t) - 2 eps mu v - (1 + 2 eps cos(Omega t)) f(x)
//! ```
//!
//! optionally with the variational equation `Phi' = A(t) Phi`,
//! `A = [[0, 1], [-(1 + 2 eps cos(Omega t)) H(|x| - b), -2 eps mu]]`, stored
//! column by column after `(x, v)`. The right-hand side is only piecewise
//! smooth; [`GearOde::piece`] locks it to one smooth piece (the linear law of
//! one contact state) so an integrator that stops at `x = ±b` and switches the
//! piece sees a smooth field on every step.

use crate::dopri::OdeSystem;
use backlash::ContactState;
use gearmodel::GearParams;

/// The gear ODE at mesh frequency `omega`.
#[derive(Debug, Clone)]
pub struct GearOde {
    pub params: GearParams,
    pub omega: f64,
    /// `Some(state)`: use that contact law regardless of `x` (event-restart mode);
    /// `None`: the true piecewise law.
    pub piece: Option<ContactState>,
    /// Integrate the 2x2 variational equation as well (state dimension 6).
    pub variational: bool,
}

impl GearOde {
    pub fn new(params: GearParams, omega: f64) -> Self {
        GearOde { params, omega, piece: None, variational: false }
    }

    /// The contact state the field uses at `x`.
    #[inline]
    pub fn state_at(&self, x: f64) -> ContactState {
        self.piece.unwrap_or_else(|| {
            let b = self.params.backlash;
            if x > b {
                ContactState::Drive
            } else if x < -b {
                ContactState::Back
            } else {
                ContactState::Separated
            }
        })
    }

    /// External forcing `f0 - sum_j (j Omega)^2 f_j cos(j Omega t)`.
    #[inline]
    pub fn forcing(&self, t: f64) -> f64 {
        let mut f = self.params.f0;
        for (j, fj) in self.params.ste.iter().enumerate() {
            let jo = (j + 1) as f64 * self.omega;
            f -= jo * jo * fj * (jo * t).cos();
        }
        f
    }
}

impl OdeSystem for GearOde {
    fn dim(&self) -> usize {
        if self.variational {
            6
        } else {
            2
        }
    }

    #[inline]
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let (x, v) = (y[0], y[1]);
        let b = self.params.backlash;
        let c = self.params.damping();
        let k = 1.0 + 2.0 * self.params.eps * (self.omega * t).cos();
        let state = self.state_at(x);
        let (force, h) = match state {
            ContactState::Drive => (x - b, 1.0),
            ContactState::Back => (x + b, 1.0),
            ContactState::Separated => (0.0, 0.0),
        };
        dy[0] = v;
        dy[1] = self.forcing(t) - c * v - k * force;
        if self.variational {
            for col in 0..2 {
                let (p, q) = (y[2 + 2 * col], y[3 + 2 * col]);
                dy[2 + 2 * col] = q;
                dy[3 + 2 * col] = -k * h * p - c * q;
            }
        }
    }
}
