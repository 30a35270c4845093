//! Typed failures of the binding and their Python exceptions.
//!
//! * [`InputError`] (a `ValueError`): bad input; its `field` attribute names
//!   the field the way the CLI and the config files spell it.
//! * [`ConvergenceError`] (a [`SolverError`]): Newton, shooting or the
//!   steady-state search did not converge.
//! * [`SolverError`] (a `RuntimeError`): any other failed computation,
//!   including an internal error (a caught Rust panic).

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    _spurgear,
    InputError,
    PyValueError,
    "Bad input to a spurgear call; the attribute `field` names the offending field."
);
pyo3::create_exception!(_spurgear, SolverError, PyRuntimeError, "A spurgear computation failed.");
pyo3::create_exception!(
    _spurgear,
    ConvergenceError,
    SolverError,
    "A spurgear solver did not converge (Newton, continuation start, shooting, steady state)."
);

/// What went wrong, before it becomes a Python exception.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// Bad input: the field and the message.
    Input { field: String, message: String },
    /// Non-convergence of a solver.
    Convergence(String),
    /// Any other failed computation.
    Solver(String),
    /// The call was interrupted (the computation stopped at its next check).
    Cancelled,
}

impl Failure {
    /// Bad input in `field`.
    pub fn input(field: impl Into<String>, message: impl Into<String>) -> Self {
        Failure::Input { field: field.into(), message: message.into() }
    }

    /// The Python exception of this failure.
    pub fn into_pyerr(self, py: Python<'_>) -> PyErr {
        match self {
            Failure::Input { field, message } => {
                let err = InputError::new_err(message);
                // an attribute that cannot be set leaves the message intact
                let _ = err.value(py).setattr("field", field);
                err
            }
            Failure::Convergence(m) => ConvergenceError::new_err(m),
            Failure::Solver(m) => SolverError::new_err(m),
            Failure::Cancelled => pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted"),
        }
    }
}

/// A model error: the field it names (without the `model.` prefix), or `model`.
pub fn model_error(e: gearmodel::ModelError) -> Failure {
    match &e {
        gearmodel::ModelError::Field { field, .. } => Failure::input(field.clone(), e.to_string()),
        gearmodel::ModelError::UnknownParameter { .. } => Failure::input("parameter", e.to_string()),
        _ => Failure::input("model", e.to_string()),
    }
}

/// A config error of a file or of a physical model: `model.physical.mu` becomes `mu`
/// when `strip` is the prefix to drop.
pub fn config_error(e: validate::config::ConfigError, strip: &str) -> Failure {
    use validate::config::ConfigError as C;
    let message = e.to_string();
    match e {
        C::Invalid { field, value, expected, .. } if !strip.is_empty() => {
            let f = field.strip_prefix(strip).unwrap_or(&field).to_string();
            Failure::input(f.clone(), format!("{f} = {value}: {expected}"))
        }
        C::Invalid { field, .. } => Failure::input(field, message),
        C::Model { source: gearmodel::ModelError::Field { field, .. }, .. } => Failure::input(field, message),
        C::Io { .. } => Failure::input("path", message),
        C::Parse { .. } | C::Model { .. } => Failure::input("config", message),
    }
}

/// A point-solve error.
pub fn solve_error(e: ihbm::SolveError) -> Failure {
    use ihbm::SolveError as S;
    match e {
        S::Newton(n) => Failure::Convergence(n.to_string()),
        S::System(s) => Failure::input("model", s.to_string()),
        e @ (S::GuessSize { .. } | S::GuessLength { .. }) => Failure::input("guess", e.to_string()),
    }
}

/// A continuation error.
pub fn curve_error(e: ihbm::continuation::ContinuationError) -> Failure {
    use ihbm::continuation::ContinuationError as C;
    match e {
        C::Start(n) => Failure::Convergence(format!("initial point did not converge: {n}")),
        C::System(s) => Failure::input("model", s.to_string()),
        C::Options(m) => Failure::input("range", m),
        e @ C::NoSwitchedBranch { .. } => Failure::Convergence(e.to_string()),
        e @ C::Tangent(_) => Failure::Solver(e.to_string()),
    }
}

/// A spur-pair time-domain error.
pub fn periodic_error(e: gearsim::PeriodicError) -> Failure {
    use gearsim::PeriodicError as P;
    match e {
        P::Ode(o) => Failure::Solver(o.to_string()),
        e => Failure::Convergence(e.to_string()),
    }
}

/// A generic-model time-domain error.
pub fn model_periodic_error(e: gearsim::ModelPeriodicError) -> Failure {
    use gearsim::ModelPeriodicError as P;
    match e {
        P::Ode(o) => Failure::Solver(o.to_string()),
        P::Model(m) => Failure::input("model", m.to_string()),
        P::Eigen(x) => Failure::Solver(x.to_string()),
        e => Failure::Convergence(e.to_string()),
    }
}

/// An integrator error.
pub fn ode_error(e: gearsim::OdeError) -> Failure {
    Failure::Solver(e.to_string())
}
