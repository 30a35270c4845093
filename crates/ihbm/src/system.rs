//! The harmonic-balance problem a solver works on.

use std::cell::RefCell;
use std::rc::Rc;
use thiserror::Error;

/// Failure to evaluate a system (bad state, not bad numerics of the solver).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SystemError {
    #[error("coefficient vector has length {got}, the system has dimension {want}")]
    Dimension { got: usize, want: usize },
    #[error("non-finite coefficient or parameter: {0}")]
    NonFinite(String),
    #[error("invalid parameter value: {0}")]
    InvalidParameter(String),
}

impl From<gearmodel::ModelError> for SystemError {
    fn from(e: gearmodel::ModelError) -> Self {
        match e {
            gearmodel::ModelError::NonFinite(s) => SystemError::NonFinite(s),
            gearmodel::ModelError::InvalidParameter(s) => SystemError::InvalidParameter(s),
            other => SystemError::InvalidParameter(other.to_string()),
        }
    }
}

/// A Galerkin (harmonic-balance) system `r(a, lambda) = 0` in `dim` unknowns and
/// one scalar parameter `lambda` (the frequency, or any model parameter).
///
/// Implementations fill caller-owned buffers and must not allocate once warm:
/// the Newton loop and the continuation driver call this many times.
pub trait HbSystem {
    /// Number of unknowns (`2N + 1` for `N` harmonics).
    fn dim(&self) -> usize;

    /// Evaluate at `(a, lambda)`: the residual into `r`; when given, the Jacobian
    /// `dr/da` (column-major `dim x dim`, overwritten) into `jac` and `dr/dlambda` into `dr_dl`.
    fn evaluate(
        &mut self,
        a: &[f64],
        lambda: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), SystemError>;

    /// Called by the continuation driver at the start point and at every
    /// accepted branch point `(a, lambda)`. Systems with internal state that
    /// should follow the branch (the borders of a fold system) update it here;
    /// the default does nothing.
    fn accept(&mut self, _a: &[f64], _lambda: f64) {}
}

/// The continuation's handle on a system that its branch monitor evaluates
/// too. The monitor's evaluation of an accepted point then tracks its roots
/// from the certificates of the corrector's last iterates, within `step_tol`
/// of the point, instead of from the previous point a whole step away (where
/// tracking mostly fails and the certified finder runs).
pub(crate) struct SharedSystem<S>(pub(crate) Rc<RefCell<S>>);

impl<S: HbSystem> HbSystem for SharedSystem<S> {
    fn dim(&self) -> usize {
        self.0.borrow().dim()
    }

    fn evaluate(
        &mut self,
        a: &[f64],
        lambda: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), SystemError> {
        self.0.borrow_mut().evaluate(a, lambda, r, jac, dr_dl)
    }

    fn accept(&mut self, a: &[f64], lambda: f64) {
        self.0.borrow_mut().accept(a, lambda)
    }
}
