//! TOML configs from Python: the model and studies of a file, and `spurgear run`.

use crate::errors::{config_error, Failure};
use crate::models::{GeneralModel, SpurPair};
use crate::run::{call, interruptible};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// `load_config(path)`: the model (a `SpurPair` or a `GeneralModel`), the solver
/// settings and the studies (as JSON text, the config's own layout).
#[pyfunction]
pub fn load_config_raw<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let v = call(py, || validate::config::Config::load(&path).map_err(|e| config_error(e, "")))?;
    let d = PyDict::new(py);
    match &v.generic {
        Some(g) => {
            let m = GeneralModel { model: g.model.clone(), kind: g.kind.into(), mapping: g.mapping.clone() };
            d.set_item("model", Bound::new(py, m)?)?;
        }
        None => {
            let phys = v.mapping.as_ref().map(|m| (m.equivalent_mass, m.natural_frequency));
            d.set_item("model", Bound::new(py, SpurPair { params: v.params.clone(), physical: phys })?)?;
        }
    }
    d.set_item("harmonics", v.solve.harmonics)?;
    d.set_item("nu", v.solve.nu)?;
    let studies = call(py, || serde_json::to_string(&v.config.studies).map_err(|e| Failure::Solver(e.to_string())))?;
    d.set_item("studies_json", studies)?;
    Ok(d)
}

/// `run_config`'s checks, without running: the config loads and validates, and
/// `out` is (made) a writable directory; `InputError` naming the field otherwise.
#[pyfunction]
pub fn check_run_config_raw(py: Python<'_>, path: PathBuf, out: PathBuf) -> PyResult<()> {
    call(py, || {
        validate::config::Config::load(&path).map_err(|e| config_error(e, ""))?;
        validate::output::prepare_out_dir(&out).map_err(|e| Failure::input("out", format!("out {e}")))
    })
}

/// `run_config(path, out)`: every study of a config, as `spurgear run CONFIG --out OUT`.
/// The studies of the library do not check for Ctrl-C: the Python package runs
/// this in a child process, which an interrupt kills.
/// Returns `True` when every validation bound holds.
#[pyfunction]
#[pyo3(signature = (path, out, quiet=true, resume=false))]
pub fn run_config_raw(py: Python<'_>, path: PathBuf, out: PathBuf, quiet: bool, resume: bool) -> PyResult<bool> {
    let v = call(py, || {
        let v = validate::config::Config::load(&path).map_err(|e| config_error(e, ""))?;
        validate::output::prepare_out_dir(&out).map_err(|e| Failure::input("out", format!("out {e}")))?;
        Ok(v)
    })?;
    let source = path.display().to_string();
    interruptible(py, move |_| {
        validate::run_config_with(&v, &source, &out, quiet, resume).map_err(|e| {
            if e.is_input() {
                Failure::input("resume", e.to_string())
            } else {
                Failure::Solver(e.to_string())
            }
        })
    })
}
