//! The IHBM corrector: Newton's method `J da = -r` on faer LU, with backtracking.
//!
//! This is the seed's incremental step `C da = R` (`C = J`, `R = -r`). It stops
//! when both the seed's test `max |da| < step_tol` and a residual test
//! `max |r| < residual_tol` hold at the returned point, and reports the history.

use crate::dense::{DenseError, DenseLu, PivotInfo};
use crate::system::{HbSystem, SystemError};
use thiserror::Error;

/// Options of [`NewtonSolver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Converged when the last step had `max |da| < step_tol` (the seed's 1e-7) ...
    pub step_tol: f64,
    /// ... and `max |r| < residual_tol` at the returned point.
    pub residual_tol: f64,
    /// Iteration limit (Jacobian factorisations).
    pub max_iter: usize,
    /// Halve a step at most this many times while it increases the residual.
    pub max_backtracks: usize,
    /// Pivot ratio below which the Jacobian is reported singular.
    pub singular_rtol: f64,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions { step_tol: 1e-7, residual_tol: 1e-10, max_iter: 50, max_backtracks: 8, singular_rtol: 1e-14 }
    }
}

/// What happened in a solve.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NewtonReport {
    pub iterations: usize,
    /// `max |r|` at each iterate, the last one at the returned point.
    pub residual_history: Vec<f64>,
    /// `max |da|` of each step taken.
    pub step_history: Vec<f64>,
    pub final_residual: f64,
    /// Pivot statistics of the last factorisation.
    pub min_pivot: f64,
    pub max_pivot: f64,
}

/// Failure of the corrector; every variant carries the history so far.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum NewtonError {
    #[error("no convergence in {} iterations (residual history {:?})", .report.iterations, .report.residual_history)]
    NotConverged { report: NewtonReport },
    #[error("linear solve failed at iteration {iteration}: {source}")]
    Linear { iteration: usize, source: DenseError, report: NewtonReport },
    #[error("system evaluation failed at iteration {iteration}: {source}")]
    System { iteration: usize, source: SystemError, report: NewtonReport },
    #[error("residual became non-finite at iteration {iteration}")]
    NonFinite { iteration: usize, report: NewtonReport },
}

impl NewtonError {
    pub fn report(&self) -> &NewtonReport {
        match self {
            NewtonError::NotConverged { report }
            | NewtonError::Linear { report, .. }
            | NewtonError::System { report, .. }
            | NewtonError::NonFinite { report, .. } => report,
        }
    }
}

pub(crate) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Newton corrector with buffers sized for one system dimension.
#[derive(Debug)]
pub struct NewtonSolver {
    pub opts: NewtonOptions,
    r: Vec<f64>,
    r_trial: Vec<f64>,
    jac: Vec<f64>,
    step: Vec<f64>,
    trial: Vec<f64>,
    lu: DenseLu,
}

impl NewtonSolver {
    pub fn new(dim: usize, opts: NewtonOptions) -> Self {
        NewtonSolver {
            opts,
            r: vec![0.0; dim],
            r_trial: vec![0.0; dim],
            jac: vec![0.0; dim * dim],
            step: vec![0.0; dim],
            trial: vec![0.0; dim],
            lu: DenseLu::new(dim),
        }
    }

    /// The Jacobian at the last evaluated iterate (column-major).
    pub fn jacobian(&self) -> &[f64] {
        &self.jac
    }

    /// Solve `r(a, lambda) = 0` for `a` starting from `a` (updated in place).
    pub fn solve<S: HbSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        a: &mut [f64],
        lambda: f64,
    ) -> Result<NewtonReport, NewtonError> {
        let dim = sys.dim();
        assert_eq!(dim, self.r.len(), "solver built for another dimension");
        // the history is reserved up front: the loop itself does not allocate
        let mut report = NewtonReport {
            residual_history: Vec::with_capacity(self.opts.max_iter + 1),
            step_history: Vec::with_capacity(self.opts.max_iter),
            ..Default::default()
        };
        let mut last_step = f64::INFINITY;
        let mut res = 0.0;
        for it in 0..=self.opts.max_iter {
            let eval = sys.evaluate(a, lambda, &mut self.r, Some(&mut self.jac), None);
            if let Err(source) = eval {
                return Err(NewtonError::System { iteration: it, source, report });
            }
            // after a backtracked step the residual is already known
            res = max_abs(&self.r);
            report.residual_history.push(res);
            report.final_residual = res;
            if !res.is_finite() {
                return Err(NewtonError::NonFinite { iteration: it, report });
            }
            if last_step < self.opts.step_tol && res < self.opts.residual_tol {
                report.iterations = it;
                return Ok(report);
            }
            if it == self.opts.max_iter {
                break;
            }
            self.step.copy_from_slice(&self.r);
            match self.lu.solve(&self.jac, &mut self.step, self.opts.singular_rtol) {
                Ok(PivotInfo { min_pivot, max_pivot }) => {
                    report.min_pivot = min_pivot;
                    report.max_pivot = max_pivot;
                }
                Err(source) => return Err(NewtonError::Linear { iteration: it, source, report }),
            }
            // a <- a - t * step, halving t while the residual grows
            let mut t = 1.0;
            for bt in 0..=self.opts.max_backtracks {
                for ((tr, ai), s) in self.trial.iter_mut().zip(a.iter()).zip(&self.step) {
                    *tr = ai - t * s;
                }
                let ok = sys.evaluate(&self.trial, lambda, &mut self.r_trial, None, None).is_ok();
                let trial_res = max_abs(&self.r_trial);
                if ok
                    && trial_res.is_finite()
                    && (trial_res <= res || bt == self.opts.max_backtracks || res < self.opts.residual_tol)
                {
                    break;
                }
                t *= 0.5;
            }
            a.copy_from_slice(&self.trial);
            last_step = t * max_abs(&self.step);
            report.step_history.push(last_step);
            report.iterations = it + 1;
        }
        report.final_residual = res;
        Err(NewtonError::NotConverged { report })
    }
}
