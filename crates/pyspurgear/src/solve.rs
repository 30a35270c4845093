//! Harmonic balance from Python: one periodic solution, and curves by continuation.
//!
//! The spur pair runs on the spur path (`ihbm::solve_from`, `ihbm::trace_resumable`),
//! so its numbers equal `spurgear solve/frc --json` bit for bit; every other
//! model on the generic path (`ihbm::mdof::solve_model`, `ihbm::mdof_frc::trace_model_observed`).
//! Ctrl-C stops a curve at its next point (both paths).

use crate::arrays::{arr1, complex, C};
use crate::errors::{curve_error, model_error, solve_error, Failure};
use crate::models::{check_spur, spur_parameter, AnyModel};
use crate::run::{call, interruptible, Cancel};
use gearmodel::{GearParams, Model, ModelParam};
use ihbm::mdof::{ModelPoint, ModelSolveOptions};
use ihbm::mdof_frc::ModelCurve;
use ihbm::{Curve, CurveOptions, Parameter, PointResult, SolveOptions};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use validate::config::{MAX_HARMONICS, MAX_NU, OMEGA_MAX, OMEGA_MIN};

/// Check a frequency as the CLI does (`--omega 500: frequency must be in 0.01..=100`).
pub fn check_omega(field: &str, v: f64) -> Result<(), Failure> {
    if (OMEGA_MIN..=OMEGA_MAX).contains(&v) {
        Ok(())
    } else {
        Err(Failure::input(field, format!("{field} = {v}: frequency must be in {OMEGA_MIN}..={OMEGA_MAX}")))
    }
}

/// Largest `monitor_threads` of a curve (as `[solver] monitor_threads`).
const MAX_MONITOR_THREADS: usize = 16;

/// The continuation options of a curve with the largest step `max_step`,
/// checked as `[solver] max_step` is.
pub fn continuation_options(max_step: Option<f64>) -> Result<ihbm::ContinuationOptions, Failure> {
    if let Some((m, expected)) = max_step.zip(validate::config::max_step_outside(max_step)) {
        return Err(Failure::input("max_step", format!("max_step = {m}: {expected}")));
    }
    Ok(validate::config::continuation_options(max_step))
}

/// Check `harmonics` and `nu` as the CLI does.
pub fn check_orders(harmonics: usize, nu: usize) -> Result<(), Failure> {
    if harmonics == 0 || harmonics > MAX_HARMONICS {
        return Err(Failure::input("harmonics", format!("harmonics = {harmonics}: must be in 1..={MAX_HARMONICS}")));
    }
    if nu == 0 || nu > MAX_NU {
        return Err(Failure::input("nu", format!("nu = {nu}: must be in 1..={MAX_NU}")));
    }
    Ok(())
}

fn rows<'py, T: crate::arrays::Scalar>(
    py: Python<'py>,
    data: Vec<T>,
    r: usize,
    c: usize,
) -> PyResult<Bound<'py, PyAny>> {
    crate::arrays::array(py, &data, &[r, c])
}

/// A point solve's result.
enum Point {
    Spur(PointResult),
    General(ModelPoint),
}

/// `solve(model, omega, harmonics, nu, guess)`: one periodic solution as a dict.
#[pyfunction]
#[pyo3(signature = (model, omega, harmonics=11, nu=1, guess=None))]
pub fn solve_raw<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    omega: f64,
    harmonics: usize,
    nu: usize,
    guess: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let m = call(py, || {
        check_omega("omega", omega)?;
        check_orders(harmonics, nu)?;
        AnyModel::from_py(model)
    })?;
    let point = interruptible(py, move |_| solve_job(m, omega, harmonics, nu, guess))?;
    match point {
        Point::Spur(r) => spur_point_dict(py, &r),
        Point::General(p) => model_point_dict(py, &p),
    }
}

fn solve_job(m: AnyModel, omega: f64, harmonics: usize, nu: usize, guess: Option<Vec<f64>>) -> Result<Point, Failure> {
    match m {
        AnyModel::Spur(p) => {
            let o = SolveOptions { harmonics, nu, ..Default::default() };
            ihbm::solve_from(&p, omega, guess.as_deref(), &o).map(Point::Spur).map_err(solve_error)
        }
        AnyModel::General(model) => {
            let o = ModelSolveOptions { harmonics, nu, refine_switching: true, ..Default::default() };
            // without a guess: from the linear guess, else from the response continued up (as `spurgear solve`)
            let p = match guess.as_deref() {
                Some(g) => ihbm::mdof::solve_model(&model, omega, Some(g), &o),
                None => validate::generic::orbit_at(&model, omega, &o),
            };
            p.map(Point::General).map_err(solve_error)
        }
    }
}

fn spur_point_dict<'py>(py: Python<'py>, r: &PointResult) -> PyResult<Bound<'py, PyDict>> {
    let s = &r.solution;
    let d = PyDict::new(py);
    d.set_item("kind", "spur")?;
    d.set_item("omega", s.omega)?;
    d.set_item("nu", s.nu)?;
    d.set_item("harmonics", s.harmonics)?;
    d.set_item("coeffs", arr1(py, &s.coeffs)?)?;
    d.set_item("x_max", s.x_max())?;
    d.set_item("x_min", s.x_min())?;
    d.set_item("tau_max", s.summary.tau_max)?;
    d.set_item("tau_min", s.summary.tau_min)?;
    d.set_item("mean", s.summary.mean)?;
    d.set_item("half_peak_to_peak", s.summary.half_peak_to_peak)?;
    d.set_item("harmonic_amplitudes", arr1(py, &s.summary.harmonic_amplitudes)?)?;
    d.set_item("response_type", s.summary.response_type(s.nu))?;
    d.set_item("regime", s.regime().as_str())?;
    d.set_item("multipliers", arr1(py, &complex(&r.floquet.multipliers))?)?;
    d.set_item("stable", r.floquet.stable)?;
    d.set_item("residual", s.report.final_residual)?;
    d.set_item("iterations", s.report.iterations)?;
    Ok(d)
}

fn model_point_dict<'py>(py: Python<'py>, p: &ModelPoint) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let d1 = 2 * p.harmonics + 1;
    let n = p.coeffs.len() / d1;
    d.set_item("kind", "general")?;
    d.set_item("omega", p.omega)?;
    d.set_item("nu", p.nu)?;
    d.set_item("harmonics", p.harmonics)?;
    d.set_item("coeffs", rows(py, p.coeffs.clone(), n, d1)?)?;
    let ne = p.elements.len();
    let defl: Vec<f64> = p.elements.iter().flat_map(|e| e.deflection.iter().copied()).collect();
    d.set_item("deflections", rows(py, defl, ne, d1)?)?;
    d.set_item("element_names", p.elements.iter().map(|e| e.name.clone()).collect::<Vec<_>>())?;
    d.set_item("u_max", arr1(py, &p.elements.iter().map(|e| e.u_max).collect::<Vec<_>>())?)?;
    d.set_item("u_min", arr1(py, &p.elements.iter().map(|e| e.u_min).collect::<Vec<_>>())?)?;
    d.set_item("element_regimes", p.elements.iter().map(|e| e.regime.as_str()).collect::<Vec<_>>())?;
    let fl = p.stability();
    d.set_item("multipliers", arr1(py, &complex(&fl.multipliers))?)?;
    d.set_item("stable", fl.stable)?;
    d.set_item("spectral_radius", fl.spectral_radius)?;
    d.set_item("liouville_error", fl.liouville_error)?;
    d.set_item("multipliers_from", p.multipliers_from())?;
    d.set_item("series_multipliers", arr1(py, &complex(&p.floquet.multipliers))?)?;
    d.set_item("switching_shift", p.refinement.as_ref().map(|r| r.max_shift))?;
    let refined_extrema = |f: fn(&(f64, f64)) -> f64| p.refinement.as_ref().map(|r| r.extrema.iter().map(f).collect::<Vec<_>>());
    d.set_item("refined_u_max", refined_extrema(|e| e.0))?;
    d.set_item("refined_u_min", refined_extrema(|e| e.1))?;
    d.set_item("refinement_failure", p.refinement_failure.as_ref().map(|e| e.to_string()))?;
    d.set_item("residual", p.report.final_residual)?;
    d.set_item("iterations", p.report.iterations)?;
    Ok(d)
}

/// A traced curve.
enum Traced {
    Spur(Curve),
    General(ModelCurve),
}

/// What to trace: the resolved parameter and range.
struct TraceJob {
    model: AnyModel,
    spur_par: Parameter,
    model_par: ModelParam,
    omega: f64,
    from: f64,
    to: f64,
    opts: CurveOptions,
    guess: Option<Vec<f64>>,
}

/// Resolve and check the parameter and range of a curve.
fn resolve_trace(
    m: AnyModel,
    parameter: &str,
    omega: f64,
    from: f64,
    to: f64,
    opts: CurveOptions,
    guess: Option<Vec<f64>>,
) -> Result<TraceJob, Failure> {
    if !(from.is_finite() && to.is_finite()) || from == to {
        return Err(Failure::input("from_", format!("from_ = {from}, to = {to}: the range is empty or not finite")));
    }
    let (spur_par, model_par) = match (&m, parameter) {
        (_, "omega") => {
            check_omega("from_", from)?;
            check_omega("to", to)?;
            (Parameter::Omega, ModelParam::Omega)
        }
        (AnyModel::Spur(p), name) => {
            check_omega("omega", omega)?;
            let par = spur_parameter(name)?;
            check_spur_value(p, par, "from_", from)?;
            check_spur_value(p, par, "to", to)?;
            (par, ModelParam::Omega)
        }
        (AnyModel::General(g), name) => {
            check_omega("omega", omega)?;
            let par = ModelParam::parse(name, g).map_err(model_error)?;
            check_model_value(g, par, "from_", from)?;
            check_model_value(g, par, "to", to)?;
            (Parameter::Omega, par)
        }
    };
    Ok(TraceJob { model: m, spur_par, model_par, omega, from, to, opts, guess })
}

pub(crate) fn check_spur_value(p: &GearParams, par: Parameter, field: &str, v: f64) -> Result<(), Failure> {
    let mut q = p.clone();
    q.set(par, v);
    check_spur(&q, "SpurPair").map_err(|e| match e {
        Failure::Input { message, .. } => Failure::input(field, format!("{field} = {v}: {message}")),
        other => other,
    })
}

pub(crate) fn check_model_value(m: &Model, par: ModelParam, field: &str, v: f64) -> Result<(), Failure> {
    let mut q = m.clone();
    q.set(par, v);
    q.validated().map(|_| ()).map_err(|e| Failure::input(field, format!("{field} = {v}: {e}")))
}

fn trace_job(job: TraceJob, cancel: &Cancel) -> Result<Traced, Failure> {
    let TraceJob { model, spur_par, model_par, omega, from, to, opts, guess } = job;
    match model {
        AnyModel::Spur(p) => {
            // the CLI's `frequency_response` is `trace` with omega = NaN: the same call
            let om = if spur_par == Parameter::Omega { f64::NAN } else { omega };
            let on_point = |_: &ihbm::continuation::BranchProgress| cancel.check();
            ihbm::trace_resumable(&p, spur_par, om, from, to, guess.as_deref(), &opts, None, on_point)
                .map(Traced::Spur)
                .map_err(curve_error)
        }
        AnyModel::General(m) => {
            let om = if model_par == ModelParam::Omega { f64::NAN } else { omega };
            let on_point = |_: &ihbm::continuation::BranchProgress| cancel.check();
            ihbm::mdof_frc::trace_model_observed(&m, model_par, om, from, to, guess.as_deref(), &opts, on_point)
                .map(Traced::General)
                .map_err(curve_error)
        }
    }
}

/// `frc` / `param`: a curve by continuation in `parameter` (`omega` for an FRC) as a dict of columns.
#[pyfunction]
#[pyo3(signature = (model, parameter, omega, from_, to, harmonics=11, nu=1, guess=None, monitor_threads=None, max_step=None))]
#[allow(clippy::too_many_arguments)]
pub fn trace_raw<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    parameter: &str,
    omega: f64,
    from_: f64,
    to: f64,
    harmonics: usize,
    nu: usize,
    guess: Option<Vec<f64>>,
    monitor_threads: Option<usize>,
    max_step: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let job = call(py, || {
        check_orders(harmonics, nu)?;
        let continuation = continuation_options(max_step)?;
        if let Some(t) = monitor_threads.filter(|&t| t > MAX_MONITOR_THREADS) {
            return Err(Failure::input(
                "monitor_threads",
                format!("monitor_threads = {t}: must be in 0..={MAX_MONITOR_THREADS}"),
            ));
        }
        let m = AnyModel::from_py(model)?;
        // general models: multipliers on refined switching times, as the studies' default
        let opts =
            CurveOptions { harmonics, nu, refine_switching: true, monitor_threads, continuation, ..Default::default() };
        resolve_trace(m, parameter, omega, from_, to, opts, guess)
    })?;
    match interruptible(py, move |c| trace_job(job, c))? {
        Traced::Spur(c) => spur_curve_dict(py, &c),
        Traced::General(c) => model_curve_dict(py, &c),
    }
}

fn spur_curve_dict<'py>(py: Python<'py>, c: &Curve) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let k = c.points.len();
    let col = |f: fn(&ihbm::CurvePoint) -> f64| arr1(py, &c.points.iter().map(f).collect::<Vec<_>>());
    d.set_item("kind", "spur")?;
    d.set_item("parameter", c.parameter.name())?;
    d.set_item("harmonics", c.harmonics)?;
    d.set_item("nu", c.nu)?;
    d.set_item("lambda", col(|q| q.lambda)?)?;
    d.set_item("omega", col(|q| q.omega)?)?;
    d.set_item("x_max", col(|q| q.x_max)?)?;
    d.set_item("x_min", col(|q| q.x_min)?)?;
    d.set_item("a0", col(|q| q.a0)?)?;
    d.set_item("half_peak_to_peak", col(|q| q.half_peak_to_peak)?)?;
    d.set_item("stable", arr1(py, &c.points.iter().map(|q| q.stable).collect::<Vec<_>>())?)?;
    d.set_item("regime", c.points.iter().map(|q| q.regime.as_str()).collect::<Vec<_>>())?;
    let mult: Vec<C> = c.points.iter().flat_map(|q| complex(&q.multipliers)).collect();
    d.set_item("multipliers", rows(py, mult, k, 2)?)?;
    let dim = 2 * c.harmonics + 1;
    let coeffs: Vec<f64> = c.points.iter().flat_map(|q| q.coeffs.iter().copied()).collect();
    d.set_item("coeffs", rows(py, coeffs, k, dim)?)?;
    let events = pyo3::types::PyList::empty(py);
    for e in &c.events {
        let ev = PyDict::new(py);
        ev.set_item("kind", kind_name(e.kind))?;
        ev.set_item("detail", &e.detail)?;
        ev.set_item("element", None::<String>)?;
        ev.set_item("lambda", e.lambda)?;
        ev.set_item("omega", e.omega)?;
        ev.set_item("x_max", e.x_max)?;
        ev.set_item("x_min", e.x_min)?;
        ev.set_item("coeffs", arr1(py, &e.coeffs)?)?;
        events.append(ev)?;
    }
    d.set_item("events", events)?;
    d.set_item("stop", format!("{:?}", c.stop))?;
    Ok(d)
}

fn kind_name(k: ihbm::EventKind) -> &'static str {
    match k {
        ihbm::EventKind::Fold => "fold",
        ihbm::EventKind::PeriodDoubling => "period_doubling",
        ihbm::EventKind::Grazing => "grazing",
    }
}

fn model_curve_dict<'py>(py: Python<'py>, c: &ModelCurve) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let k = c.points.len();
    let names: Vec<String> =
        c.points.first().map(|p| p.elements.iter().map(|e| e.name.clone()).collect()).unwrap_or_default();
    let ne = names.len();
    let nm = c.points.first().map_or(0, |p| p.multipliers.len());
    let col = |f: fn(&ihbm::mdof_frc::ModelCurvePoint) -> f64| arr1(py, &c.points.iter().map(f).collect::<Vec<_>>());
    d.set_item("kind", "general")?;
    d.set_item("parameter", &c.parameter)?;
    d.set_item("harmonics", c.harmonics)?;
    d.set_item("nu", c.nu)?;
    d.set_item("lambda", col(|q| q.lambda)?)?;
    d.set_item("omega", col(|q| q.omega)?)?;
    d.set_item("stable", arr1(py, &c.points.iter().map(|q| q.stable).collect::<Vec<_>>())?)?;
    d.set_item("element_names", names)?;
    let u = |f: fn(&ihbm::mdof_frc::ElementPoint) -> f64| -> Vec<f64> {
        c.points.iter().flat_map(|q| q.elements.iter().map(f)).collect()
    };
    d.set_item("u_max", rows(py, u(|e| e.u_max), k, ne)?)?;
    d.set_item("u_min", rows(py, u(|e| e.u_min), k, ne)?)?;
    let reg: Vec<Vec<&str>> = c.points.iter().map(|q| q.elements.iter().map(|e| e.regime.as_str()).collect()).collect();
    d.set_item("element_regimes", reg)?;
    let mult: Vec<C> = c.points.iter().flat_map(|q| complex(&q.multipliers)).collect();
    d.set_item("multipliers", rows(py, mult, k, nm)?)?;
    let width = c.points.first().map_or(0, |p| p.coeffs.len());
    let coeffs: Vec<f64> = c.points.iter().flat_map(|q| q.coeffs.iter().copied()).collect();
    d.set_item("coeffs", rows(py, coeffs, k, width)?)?;
    let events = pyo3::types::PyList::empty(py);
    for e in &c.events {
        let ev = PyDict::new(py);
        ev.set_item("kind", e.kind.as_str())?;
        ev.set_item("detail", &e.detail)?;
        ev.set_item("element", e.element.clone())?;
        ev.set_item("lambda", e.point.lambda)?;
        ev.set_item("omega", e.point.omega)?;
        ev.set_item("u_max", arr1(py, &e.point.elements.iter().map(|x| x.u_max).collect::<Vec<_>>())?)?;
        ev.set_item("u_min", arr1(py, &e.point.elements.iter().map(|x| x.u_min).collect::<Vec<_>>())?)?;
        ev.set_item("coeffs", arr1(py, &e.point.coeffs)?)?;
        events.append(ev)?;
    }
    d.set_item("events", events)?;
    let jumps = pyo3::types::PyList::empty(py);
    for j in &c.test_jumps {
        let jd = PyDict::new(py);
        jd.set_item("test", j.kind.as_str())?;
        jd.set_item("lambda", j.lambda)?;
        jd.set_item("omega", j.omega)?;
        jumps.append(jd)?;
    }
    d.set_item("test_jumps", jumps)?;
    d.set_item("stop", format!("{:?}", c.stop))?;
    Ok(d)
}
