//! `spurgear._spurgear`: the Rust side of the Python package `spurgear`.
//!
//! Model classes ([`models`]), harmonic balance ([`solve`]), time domain
//! ([`sim`]), design maps and sweeps ([`study`]) and configs ([`config`]). Every computation runs off the GIL on
//! a worker thread that Ctrl-C interrupts ([`run`]); every failure is a typed
//! Python exception ([`errors`]), never a panic. The Python package wraps the
//! `*_raw` functions' dicts in documented result classes.

pub mod arrays;
pub mod config;
pub mod errors;
pub mod models;
pub mod run;
pub mod sim;
pub mod solve;
pub mod study;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _spurgear(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InputError", py.get_type::<errors::InputError>())?;
    m.add("SolverError", py.get_type::<errors::SolverError>())?;
    m.add("ConvergenceError", py.get_type::<errors::ConvergenceError>())?;
    m.add_class::<models::SpurPair>()?;
    m.add_class::<models::Element>()?;
    m.add_class::<models::Forcing>()?;
    m.add_class::<models::GeneralModel>()?;
    m.add_function(wrap_pyfunction!(models::idler, m)?)?;
    m.add_function(wrap_pyfunction!(models::geared_rotor, m)?)?;
    m.add_function(wrap_pyfunction!(solve::solve_raw, m)?)?;
    m.add_function(wrap_pyfunction!(solve::trace_raw, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_raw, m)?)?;
    m.add_function(wrap_pyfunction!(sim::steady_state_raw, m)?)?;
    m.add_function(wrap_pyfunction!(sim::shoot_raw, m)?)?;
    m.add_function(wrap_pyfunction!(study::map_raw, m)?)?;
    m.add_function(wrap_pyfunction!(study::sweep_raw, m)?)?;
    m.add_function(wrap_pyfunction!(config::load_config_raw, m)?)?;
    m.add_function(wrap_pyfunction!(config::run_config_raw, m)?)?;
    m.add_function(wrap_pyfunction!(config::check_run_config_raw, m)?)?;
    m.add_function(wrap_pyfunction!(run::active_jobs, m)?)?;
    m.add("POLL_SECONDS", run::POLL.as_secs_f64())?;
    Ok(())
}
