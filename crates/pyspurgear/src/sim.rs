//! Time domain from Python: transient runs, steady state and shooting (RK45).
//!
//! `simulate` integrates period by period exactly as `gearsim::steady_state`
//! does (one simulator, one `run` per forcing period), so its stroboscopic
//! samples are the steady-state search's own, and it checks for Ctrl-C
//! between periods.
//!
//! Steady states (`steady_state`, `shoot`'s start, the generic `sweep`) run
//! the library's own loops with a callback before every forcing period
//! ([`steady_state_model`], `gearsim::steady_state_observed`) that stops them
//! once Ctrl-C was pressed; with the callback idle the results are the
//! library's bit for bit.

use crate::arrays::{arr1, arr2, C};
use crate::errors::{model_periodic_error, ode_error, periodic_error, Failure};
use crate::models::AnyModel;
use crate::run::{call, interruptible, Cancel};
use crate::solve::check_omega;
use gearmodel::{GearParams, Model};
use gearsim::{
    GearOde, GearSim, ModelOde, ModelPeriodicError, ModelSim, ModelSteadyState, ShootingOptions,
    SimOptions, SteadyOptions,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::f64::consts::TAU;

/// Most samples one `simulate` call returns.
pub const MAX_SAMPLES: usize = 20_000_000;

/// Integrator tolerances, checked.
fn sim_options(rtol: f64, atol: f64) -> Result<SimOptions, Failure> {
    for (name, v) in [("rtol", rtol), ("atol", atol)] {
        if !(v.is_finite() && v > 0.0 && v < 1.0) {
            return Err(Failure::input(name, format!("{name} = {v}: must be in (0, 1)")));
        }
    }
    Ok(SimOptions { rtol, atol, ..SimOptions::default() })
}

fn check_periods(periods: usize) -> Result<(), Failure> {
    if periods == 0 || periods > 100_000 {
        return Err(Failure::input("periods", format!("periods = {periods}: must be in 1..=100000")));
    }
    Ok(())
}

/// The initial state: given, or the static equilibrium in full contact
/// (`[b + f0, 0]` for the spur pair, as `spurgear simulate`).
fn initial_state(m: &AnyModel, y0: Option<Vec<f64>>, omega: f64) -> Result<Vec<f64>, Failure> {
    let want = match m {
        AnyModel::Spur(_) => 2,
        AnyModel::General(g) => 2 * g.dof(),
    };
    match y0 {
        Some(y) if y.len() == want && y.iter().all(|v| v.is_finite()) => Ok(y),
        Some(y) => Err(Failure::input("y0", format!("y0: expected {want} finite entries (q, q'), got {y:?}"))),
        None => match m {
            AnyModel::Spur(p) => Ok(vec![p.backlash + p.f0, 0.0]),
            AnyModel::General(g) => static_state(g, omega),
        },
    }
}

/// Mean of each coordinate of the linear (full-contact) harmonic solution, zero velocity.
fn static_state(g: &Model, omega: f64) -> Result<Vec<f64>, Failure> {
    let mut sys = ihbm::ModelHb::new(g.clone(), 1, 1).map_err(|e| Failure::input("model", e.to_string()))?;
    let a = sys.linear_guess(omega).map_err(crate::errors::solve_error)?;
    let n = g.dof();
    let mut y: Vec<f64> = (0..n).map(|i| a[3 * i]).collect();
    y.extend(std::iter::repeat_n(0.0, n));
    Ok(y)
}

/// A transient run's samples.
struct Run {
    t: Vec<f64>,
    state: Vec<f64>,
    strobe: Vec<f64>,
    dim: usize,
}

impl Run {
    fn new(y0: &[f64]) -> Self {
        Run { t: Vec::new(), state: Vec::new(), strobe: y0.to_vec(), dim: y0.len() }
    }
}

fn sample_times(t0: f64, period: f64, per: usize) -> Vec<f64> {
    (0..per).map(|i| t0 + period * i as f64 / per as f64).collect()
}

fn spur_run(
    p: GearParams,
    omega: f64,
    y0: Vec<f64>,
    periods: usize,
    per: usize,
    o: SimOptions,
    c: &Cancel,
) -> Result<Run, Failure> {
    let mut sim = GearSim::new(GearOde::new(p, omega), o).map_err(ode_error)?;
    let period = TAU / omega;
    let mut run = Run::new(&y0);
    let mut y = y0;
    for k in 1..=periods {
        if c.is_set() {
            return Err(Failure::Cancelled);
        }
        let t0 = (k - 1) as f64 * period;
        let r = sim.run(t0, &y, k as f64 * period, f64::INFINITY, &sample_times(t0, period, per)).map_err(ode_error)?;
        for s in &r.samples {
            run.t.push(s[0]);
            run.state.extend_from_slice(&s[1..]);
        }
        y = r.y[..2].to_vec();
        run.strobe.extend_from_slice(&y);
    }
    run.t.push(periods as f64 * period);
    run.state.extend_from_slice(&y);
    Ok(run)
}

fn model_run(
    m: Model,
    omega: f64,
    y0: Vec<f64>,
    periods: usize,
    per: usize,
    o: SimOptions,
    c: &Cancel,
) -> Result<Run, Failure> {
    let ode = ModelOde::new(m, omega).map_err(|e| Failure::input("model", e.to_string()))?;
    let mut sim = ModelSim::new(ode, o);
    let period = TAU / omega;
    let mut run = Run::new(&y0);
    let mut y = y0;
    for k in 1..=periods {
        if c.is_set() {
            return Err(Failure::Cancelled);
        }
        let t0 = (k - 1) as f64 * period;
        let times = sample_times(t0, period, per);
        let (r, samples) = sim.run_sampled(t0, &y, k as f64 * period, f64::INFINITY, &times).map_err(ode_error)?;
        run.t.extend_from_slice(&times);
        samples.iter().for_each(|s| run.state.extend_from_slice(s));
        y = r.y;
        run.strobe.extend_from_slice(&y);
    }
    run.t.push(periods as f64 * period);
    run.state.extend_from_slice(&y);
    Ok(run)
}

fn table<'py>(py: Python<'py>, v: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyAny>> {
    arr2(py, &v, cols)
}

/// `simulate`: a transient RK45 run over `periods` forcing periods as a dict of arrays.
#[pyfunction]
#[pyo3(signature = (model, omega, periods=200, samples_per_period=64, rtol=1e-10, atol=1e-12, y0=None))]
pub fn simulate_raw<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    omega: f64,
    periods: usize,
    samples_per_period: usize,
    rtol: f64,
    atol: f64,
    y0: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (m, o, y) = call(py, || {
        check_omega("omega", omega)?;
        check_periods(periods)?;
        if samples_per_period == 0 || periods.saturating_mul(samples_per_period) > MAX_SAMPLES {
            let msg = format!("samples_per_period = {samples_per_period}: need >= 1 and periods * samples_per_period <= {MAX_SAMPLES}");
            return Err(Failure::input("samples_per_period", msg));
        }
        let m = AnyModel::from_py(model)?;
        let y = initial_state(&m, y0, omega)?;
        Ok((m, sim_options(rtol, atol)?, y))
    })?;
    let run = interruptible(py, move |c| match m {
        AnyModel::Spur(p) => spur_run(p, omega, y, periods, samples_per_period, o, c),
        AnyModel::General(g) => model_run(g, omega, y, periods, samples_per_period, o, c),
    })?;
    let d = PyDict::new(py);
    let dim = run.dim;
    d.set_item("t", arr1(py, &run.t)?)?;
    d.set_item("state", table(py, run.state, dim)?)?;
    d.set_item("strobe_t", arr1(py, &(0..=periods).map(|k| k as f64 * TAU / omega).collect::<Vec<_>>())?)?;
    d.set_item("strobe", table(py, run.strobe, dim)?)?;
    Ok(d)
}

/// `steady_state`: integrate until the stroboscopic map repeats (as `spurgear simulate`).
#[pyfunction]
#[pyo3(signature = (model, omega, periods=2000, rtol=1e-10, atol=1e-12, y0=None))]
pub fn steady_state_raw<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    omega: f64,
    periods: usize,
    rtol: f64,
    atol: f64,
    y0: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (m, o, y) = call(py, || {
        check_omega("omega", omega)?;
        check_periods(periods)?;
        let m = AnyModel::from_py(model)?;
        let y = initial_state(&m, y0, omega)?;
        Ok((m, SteadyOptions { sim: sim_options(rtol, atol)?, max_periods: periods, ..Default::default() }, y))
    })?;
    let d = PyDict::new(py);
    match m {
        AnyModel::Spur(p) => {
            let b = p.backlash;
            let st =
                interruptible(py, move |c| {
                    gearsim::steady_state_observed(&p, omega, [y[0], y[1]], &o, |_| c.check()).map_err(periodic_error)
                })?;
            d.set_item("order", st.order)?;
            d.set_item("periods_integrated", st.periods_integrated)?;
            d.set_item("y", arr1(py, &st.y)?)?;
            d.set_item("x_max", st.x_max)?;
            d.set_item("x_min", st.x_min)?;
            d.set_item("regime", ihbm::Regime::classify(st.x_min, b).as_str())?;
            let flat: Vec<f64> = st.strobe.iter().flat_map(|s| s.iter().copied()).collect();
            d.set_item("strobe", table(py, flat, 2)?)?;
        }
        AnyModel::General(g) => {
            let st =
                interruptible(py, move |c| steady_state_model(&g, omega, &y, &o, c).map_err(model_periodic_error))?;
            d.set_item("order", st.order)?;
            d.set_item("periods_integrated", st.periods_integrated)?;
            let dim = st.y.len();
            d.set_item("y", arr1(py, &st.y)?)?;
            d.set_item("u_max", arr1(py, &st.u_max)?)?;
            d.set_item("u_min", arr1(py, &st.u_min)?)?;
            d.set_item("q_max", arr1(py, &st.q_max)?)?;
            d.set_item("q_min", arr1(py, &st.q_min)?)?;
            d.set_item("strobe", table(py, st.strobe.concat(), dim)?)?;
        }
    }
    Ok(d)
}

/// `shoot`: Newton shooting for a period-`nu` orbit from `y0` (default: the steady state).
#[pyfunction]
#[pyo3(signature = (model, omega, nu=1, y0=None, harmonics=32, rtol=1e-12, atol=1e-13))]
pub fn shoot_raw<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    omega: f64,
    nu: usize,
    y0: Option<Vec<f64>>,
    harmonics: usize,
    rtol: f64,
    atol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (m, o, guess) = call(py, || {
        check_omega("omega", omega)?;
        crate::solve::check_orders(harmonics, nu)?;
        let m = AnyModel::from_py(model)?;
        let given = y0.is_some();
        let y = initial_state(&m, y0, omega)?;
        let o = ShootingOptions { sim: sim_options(rtol, atol)?, harmonics, ..Default::default() };
        Ok((m, o, given.then_some(y.clone()).ok_or(y)))
    })?;
    let d = PyDict::new(py);
    match m {
        AnyModel::Spur(p) => {
            let r = interruptible(py, move |_| {
                let y = spur_start(&p, omega, guess)?;
                gearsim::shoot(&p, omega, nu, y, &o).map_err(periodic_error)
            })?;
            d.set_item("y0", arr1(py, &r.y0)?)?;
            d.set_item("x_max", r.x_max)?;
            d.set_item("x_min", r.x_min)?;
            d.set_item("coeffs", arr1(py, &r.coeffs)?)?;
            d.set_item("monodromy", table(py, r.monodromy.concat(), 2)?)?;
            let mult: Vec<C> = r.multipliers.iter().map(|&(a, b)| C(a, b)).collect();
            d.set_item("stable", mult[0].norm() < 1.0)?;
            d.set_item("multipliers", arr1(py, &mult)?)?;
            d.set_item("iterations", r.iterations)?;
            d.set_item("residual", r.residual)?;
        }
        AnyModel::General(g) => {
            let r = interruptible(py, move |c| {
                let y = model_start(&g, omega, guess, c)?;
                if c.is_set() {
                    return Err(Failure::Cancelled);
                }
                gearsim::shoot_model(&g, omega, nu, &y, &o).map_err(model_periodic_error)
            })?;
            let dim = r.multipliers.len();
            d.set_item("u_max", arr1(py, &r.u_max)?)?;
            d.set_item("u_min", arr1(py, &r.u_min)?)?;
            d.set_item("q_max", arr1(py, &r.q_max)?)?;
            d.set_item("q_min", arr1(py, &r.q_min)?)?;
            d.set_item("monodromy", table(py, r.monodromy, dim)?)?;
            let mult: Vec<C> = r.multipliers.iter().map(|&(a, b)| C(a, b)).collect();
            d.set_item("stable", mult.first().is_some_and(|m| m.norm() < 1.0))?;
            d.set_item("multipliers", arr1(py, &mult)?)?;
            d.set_item("liouville_error", r.liouville_error)?;
            d.set_item("iterations", r.iterations)?;
            d.set_item("residual", r.residual)?;
        }
    }
    Ok(d)
}

/// The shooting start: the given state, or the steady state reached from the static one.
fn spur_start(p: &GearParams, omega: f64, guess: Result<Vec<f64>, Vec<f64>>) -> Result<[f64; 2], Failure> {
    match guess {
        Ok(y) => Ok([y[0], y[1]]),
        Err(y) => {
            let st =
                gearsim::steady_state(p, omega, [y[0], y[1]], &SteadyOptions::default()).map_err(periodic_error)?;
            Ok(st.y)
        }
    }
}

fn model_start(g: &Model, omega: f64, guess: Result<Vec<f64>, Vec<f64>>, c: &Cancel) -> Result<Vec<f64>, Failure> {
    match guess {
        Ok(y) => Ok(y),
        Err(y) => {
            let st = steady_state_model(g, omega, &y, &SteadyOptions::default(), c).map_err(model_periodic_error)?;
            Ok(st.y)
        }
    }
}

/// `gearsim::steady_state_model`, stopping between two forcing periods once
/// `c` is set ([`Cancel::check`] unwinds to [`interruptible`]).
pub fn steady_state_model(
    model: &Model,
    omega: f64,
    y0: &[f64],
    opts: &SteadyOptions,
    c: &Cancel,
) -> Result<ModelSteadyState, ModelPeriodicError> {
    gearsim::steady_state_model_observed(model, omega, y0, opts, |_| c.check())
}
