//! Incremental harmonic balance for the spur-gear pair, on faer dense LU.
//!
//! * [`system::HbSystem`]: the residual/Jacobian interface every solver here uses.
//! * [`newton::NewtonSolver`]: the IHBM corrector `J da = -r` (the paper's `C da = R`).
//! * [`gear::GearHb`]: the spur-gear system with exact closed-form Galerkin
//!   integrals over the contact intervals (or AFT for comparison).
//! * [`linear`]: exact solutions without contact loss (the oracle).
//! * [`floquet`]: monodromy matrix and Floquet multipliers of an orbit;
//!   [`hill`]: Hill's method on the IHBM Jacobian as a second estimate.
//! * [`solve_point`]: one periodic solution from the linear initial guess.
//! * [`continuation`] and [`frc`]: pseudo-arclength continuation with folds,
//!   period doubling and grazing events; frequency-response curves.
//! * [`plane`], [`grazing`], [`fold`]: grazing and fold boundaries traced as
//!   curves in the (Omega, p) plane by two-parameter continuation.
//!
//! # Example
//!
//! ```
//! use ihbm::{solve_point, GearParams, SolveOptions};
//! let sol = solve_point(&GearParams::baseline(), 1.0, &SolveOptions::default()).unwrap();
//! assert!(sol.solution.report.final_residual < 1e-10);
//! // the mean-load identity of docs/theory.md section 1.3 bounds the maximum from below
//! assert!(sol.solution.x_max() >= 1.0 + 0.9 / 1.1);
//! println!("x_max = {}, x_min = {}, regime = {:?}", sol.solution.x_max(), sol.solution.x_min(), sol.solution.regime());
//! ```

pub mod continuation;
pub mod dense;
pub mod floquet;
pub mod fold;
pub mod frc;
pub mod gear;
pub mod grazing;
pub mod hill;
pub mod linear;
pub mod map_row;
pub mod mdof;
pub mod mdof_floquet;
pub mod mdof_frc;
pub mod mdof_hill;
pub mod mdof_pd;
pub mod mdof_plane;
pub mod mdof_refine;
pub mod newton;
pub mod pipeline;
pub mod plane;
pub mod solution;
pub mod system;

pub use continuation::{ContinuationOptions, StopReason};
pub use floquet::{floquet_multipliers, FloquetResult, MonodromyOptions};
pub use frc::{
    frequency_response, switch_at_period_doubling, trace, trace_resumable, Curve, CurveEvent, CurveOptions, CurvePoint,
    EventKind,
};
pub use gear::{Assembly, GearHb, GearParams, Parameter};
pub use gearmodel::{Model, ModelError, ModelParam};
pub use mdof::ModelHb;
pub use newton::{NewtonError, NewtonOptions, NewtonReport, NewtonSolver};
pub use solution::{PeriodicSolution, Regime, ResponseSummary};
pub use system::{HbSystem, SystemError};

use thiserror::Error;

/// Errors of a point solve.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SolveError {
    #[error(transparent)]
    System(#[from] SystemError),
    #[error(transparent)]
    Newton(#[from] NewtonError),
    #[error("initial guess has {got} harmonics, the solve uses {want}")]
    GuessSize { got: usize, want: usize },
    #[error("initial guess has {got} coefficients, the system has {want} unknowns")]
    GuessLength { got: usize, want: usize },
}

/// Options of [`solve_point`].
#[derive(Debug, Clone, PartialEq)]
pub struct SolveOptions {
    pub harmonics: usize,
    pub nu: usize,
    pub assembly: Assembly,
    pub newton: NewtonOptions,
    pub monodromy: MonodromyOptions,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            harmonics: 11,
            nu: 1,
            assembly: Assembly::ClosedForm,
            newton: NewtonOptions::default(),
            monodromy: MonodromyOptions::default(),
        }
    }
}

/// A solution with its stability.
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    pub solution: PeriodicSolution,
    pub floquet: FloquetResult,
}

/// The linear initial guess: drive-side contact everywhere, i.e. the exact
/// solution of the linear Hill system obtained by one Newton step of the
/// full-contact Galerkin system from `x = b + f0`.
pub fn linear_guess(params: &GearParams, omega: f64, harmonics: usize, nu: usize) -> Result<Vec<f64>, SolveError> {
    let mut sys = GearHb::new(params.clone(), harmonics, nu)?;
    let dim = sys.dim();
    // x = b + f0 + huge constant shift keeps every tau in drive contact, so the
    // Jacobian is the linear Hill operator; one Newton step from any such state
    // lands on the linear solution (it is linear in a).
    let shift = 1e3 * (1.0 + params.backlash + params.f0.abs());
    let mut a = vec![0.0; dim];
    a[0] = params.backlash + shift;
    let mut r = vec![0.0; dim];
    let mut jac = vec![0.0; dim * dim];
    sys.evaluate(&a, omega, &mut r, Some(&mut jac), None)?;
    let mut lu = dense::DenseLu::new(dim);
    lu.solve(&jac, &mut r, 1e-14).map_err(|source| NewtonError::Linear {
        iteration: 0,
        source,
        report: NewtonReport::default(),
    })?;
    for (ai, ri) in a.iter_mut().zip(&r) {
        *ai -= ri;
    }
    Ok(a)
}

/// Solve one periodic response at `omega` from `guess` (or the linear guess).
pub fn solve_from(
    params: &GearParams,
    omega: f64,
    guess: Option<&[f64]>,
    opts: &SolveOptions,
) -> Result<PointResult, SolveError> {
    let mut sys = GearHb::new(params.clone(), opts.harmonics, opts.nu)?.with_assembly(opts.assembly);
    if !(omega.is_finite() && omega > 0.0) {
        return Err(SystemError::InvalidParameter(format!("omega = {omega}: must be finite and > 0")).into());
    }
    let dim = sys.dim();
    let mut a = match guess {
        Some(g) if g.len() == dim => g.to_vec(),
        Some(g) => {
            return Err(SolveError::GuessSize { got: g.len().saturating_sub(1) / 2, want: opts.harmonics });
        }
        None => linear_guess(params, omega, opts.harmonics, opts.nu)?,
    };
    let mut newton = NewtonSolver::new(dim, opts.newton);
    let report = newton.solve(&mut sys, &mut a, omega)?;
    Ok(finish(params, omega, opts, a, report))
}

/// [`solve_from`] with the linear initial guess.
pub fn solve_point(params: &GearParams, omega: f64, opts: &SolveOptions) -> Result<PointResult, SolveError> {
    solve_from(params, omega, None, opts)
}

/// Post-process converged coefficients into a [`PointResult`].
pub fn finish(
    params: &GearParams,
    omega: f64,
    opts: &SolveOptions,
    coeffs: Vec<f64>,
    report: NewtonReport,
) -> PointResult {
    let x = fourier::SeriesView::new(&coeffs).expect("layout");
    let intervals = backlash::contact_intervals(x, params.backlash).expect("validated backlash");
    let floquet = floquet_multipliers(params, omega, opts.nu, &intervals, opts.monodromy);
    let summary = ResponseSummary::of(&coeffs, params.backlash);
    PointResult {
        solution: PeriodicSolution {
            params: params.clone(),
            omega,
            nu: opts.nu,
            harmonics: opts.harmonics,
            coeffs,
            summary,
            intervals,
            report,
        },
        floquet,
    }
}
