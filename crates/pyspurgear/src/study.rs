//! Design maps and RK45 sweeps from Python: the `map` and `sweep` studies of
//! `spurgear run`, computed by the same library code.
//!
//! * `map`: the spur pair's rows are [`validate::map::row`] (the CLI's
//!   `map::compute_with` runs it per row), a generic model's rows
//!   [`validate::generic::map_row`]; rows run in parallel (rayon) and are
//!   returned in row order, so the cells equal the CLI's `NAME_cells.csv`.
//!   Ctrl-C stops the map before its next row.
//! * `sweep`: the spur pair's directions are [`gearsim::sweep::sweep_from`]
//!   with the sweep study's settings (Ctrl-C between frequencies); a generic
//!   model's are `validate::generic::sweep_model`'s loop with the binding's
//!   interruptible steady state ([`crate::sim::steady_state_model`], Ctrl-C
//!   between periods), which also reports each frequency's period multiple.

use crate::arrays::{arr1, array};
use crate::errors::{model_error, Failure};
use crate::models::{spur_parameter, AnyModel};
use crate::run::{call, interruptible, Cancel};
use crate::sim::steady_state_model;
use crate::solve::{check_model_value, check_omega, check_orders, check_spur_value, continuation_options};
use gearmodel::{Model, ModelParam};
use gearsim::{ModelPeriodicError, SimOptions, SteadyOptions};
use ihbm::{CurveOptions, Parameter};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use validate::generic::MapRow;
use validate::map::RowResult;

/// Most rows and columns of a map, most points of a sweep (the config limits).
const MAX_ROWS: usize = 1000;
const MAX_COLUMNS: usize = 4000;
const MAX_POINTS: usize = 2000;

/// `a + (b - a) i / (n - 1)`: the grid of the CLI's studies, bit for bit.
fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| a + (b - a) * i as f64 / (n.max(2) - 1) as f64).collect()
}

/// A checked map.
struct MapJob {
    model: AnyModel,
    spur_par: Parameter,
    model_par: ModelParam,
    ps: Vec<f64>,
    ws: Vec<f64>,
    opts: CurveOptions,
}

enum MapRows {
    Spur(Vec<RowResult>),
    General(Vec<MapRow>),
}

fn check_map(
    m: AnyModel,
    parameter: &str,
    from: f64,
    to: f64,
    rows: usize,
    omega_from: f64,
    omega_to: f64,
    columns: usize,
    opts: CurveOptions,
) -> Result<MapJob, Failure> {
    if rows == 0 || rows > MAX_ROWS {
        return Err(Failure::input("rows", format!("rows = {rows}: must be in 1..={MAX_ROWS}")));
    }
    if !(2..=MAX_COLUMNS).contains(&columns) {
        return Err(Failure::input("columns", format!("columns = {columns}: must be in 2..={MAX_COLUMNS}")));
    }
    check_omega("omega_from", omega_from)?;
    check_omega("omega_to", omega_to)?;
    if !(omega_from < omega_to) {
        return Err(Failure::input("omega_to", format!("omega_to = {omega_to}: need omega_from < omega_to")));
    }
    if !(from.is_finite() && to.is_finite()) || from == to {
        return Err(Failure::input("from_", format!("from_ = {from}, to = {to}: the range is empty or not finite")));
    }
    let (spur_par, model_par) = match &m {
        AnyModel::Spur(p) => {
            let par = spur_parameter(parameter)?;
            check_spur_value(p, par, "from_", from)?;
            check_spur_value(p, par, "to", to)?;
            (par, ModelParam::Omega)
        }
        AnyModel::General(g) => {
            let par = ModelParam::parse(parameter, g).map_err(model_error)?;
            if par == ModelParam::Omega {
                return Err(Failure::input("parameter", "parameter `omega`: a map's rows are in another parameter"));
            }
            check_model_value(g, par, "from_", from)?;
            check_model_value(g, par, "to", to)?;
            (Parameter::Omega, par)
        }
    };
    // the spur study: one row at `from` when rows = 1; the generic linspace gives the same
    let ps = if rows == 1 { vec![from] } else { linspace(from, to, rows) };
    Ok(MapJob { model: m, spur_par, model_par, ps, ws: linspace(omega_from, omega_to, columns), opts })
}

fn map_job(job: MapJob, cancel: &Cancel) -> Result<(MapJob, MapRows), Failure> {
    let rows = match &job.model {
        AnyModel::Spur(p) => {
            let r: Result<Vec<RowResult>, Failure> = (0..job.ps.len())
                .into_par_iter()
                .map(|i| {
                    if cancel.is_set() {
                        return Err(Failure::Cancelled);
                    }
                    validate::map::row(p, job.spur_par, job.ps[i], i, &job.ws, &job.opts).map_err(Failure::Solver)
                })
                .collect();
            MapRows::Spur(r?)
        }
        AnyModel::General(g) => {
            let r: Result<Vec<MapRow>, Failure> = (0..job.ps.len())
                .into_par_iter()
                .map(|i| {
                    if cancel.is_set() {
                        return Err(Failure::Cancelled);
                    }
                    let mut m = g.clone();
                    m.set(job.model_par, job.ps[i]);
                    Ok(validate::generic::map_row(&m, &job.opts, &job.ws))
                })
                .collect();
            MapRows::General(r?)
        }
    };
    Ok((job, rows))
}

/// `map`: a design map (regime cells over `(parameter, omega)`) as a dict of arrays.
#[pyfunction]
#[pyo3(signature = (model, parameter, from_, to, rows, omega_from, omega_to, columns, harmonics=11, nu=1, amplitude_limit=None, max_step=None))]
pub fn map_raw<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    parameter: &str,
    from_: f64,
    to: f64,
    rows: usize,
    omega_from: f64,
    omega_to: f64,
    columns: usize,
    harmonics: usize,
    nu: usize,
    amplitude_limit: Option<f64>,
    max_step: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let job = call(py, || {
        check_orders(harmonics, nu)?;
        let continuation = continuation_options(max_step)?;
        if let Some(a) = amplitude_limit {
            if !(a.is_finite() && a > 0.0) {
                return Err(Failure::input(
                    "amplitude_limit",
                    format!("amplitude_limit = {a}: must be finite and > 0"),
                ));
            }
        }
        let m = AnyModel::from_py(model)?;
        // the options of the CLI's map study ([solver] harmonics, nu, amplitude_limit, max_step)
        let opts = CurveOptions { harmonics, nu, amplitude_limit, continuation, ..Default::default() };
        check_map(m, parameter, from_, to, rows, omega_from, omega_to, columns, opts)
    })?;
    let (job, rows) = interruptible(py, move |c| map_job(job, c))?;
    let (nr, nc) = (job.ps.len(), job.ws.len());
    let d = PyDict::new(py);
    d.set_item("parameter", parameter)?;
    d.set_item("p", arr1(py, &job.ps)?)?;
    d.set_item("omega", arr1(py, &job.ws)?)?;
    match rows {
        MapRows::Spur(res) => {
            let cells: Vec<&validate::map::Cell> = res.iter().flat_map(|r| r.cells.iter()).collect();
            let name = |r: Option<ihbm::Regime>| r.map_or("none", |r| r.as_str());
            let grid = |f: &dyn Fn(&validate::map::Cell) -> &'static str| -> Vec<Vec<&'static str>> {
                res.iter().map(|r| r.cells.iter().map(f).collect()).collect()
            };
            d.set_item("kind", "spur")?;
            let count: Vec<i64> = cells.iter().map(|c| c.stable_count as i64).collect();
            d.set_item("stable_count", array(py, &count, &[nr, nc])?)?;
            d.set_item("worst", grid(&|c| name(c.worst)))?;
            d.set_item("best", grid(&|c| name(c.best)))?;
            let pp: Vec<f64> = cells.iter().map(|c| c.max_peak_to_peak).collect();
            d.set_item("max_peak_to_peak", array(py, &pp, &[nr, nc])?)?;
            let p2: Vec<bool> = cells.iter().map(|c| c.stable_period2).collect();
            d.set_item("stable_period2", array(py, &p2, &[nr, nc])?)?;
            d.set_item("element_names", vec!["mesh"])?;
            let boundary = PyList::empty(py);
            for b in res.iter().flat_map(|r| r.boundary.iter()) {
                let e = PyDict::new(py);
                e.set_item("row", b.row)?;
                e.set_item("p", b.p)?;
                e.set_item("kind", &b.kind)?;
                e.set_item("detail", &b.detail)?;
                e.set_item("omega", b.omega)?;
                boundary.append(e)?;
            }
            d.set_item("boundary", boundary)?;
        }
        MapRows::General(res) => {
            let names: Vec<String> = match &job.model {
                AnyModel::General(g) => g.elements.iter().map(|e| e.name.clone()).collect(),
                AnyModel::Spur(_) => vec!["mesh".into()],
            };
            let name = |r: Option<ihbm::mdof::ElementRegime>| r.map_or("none", |r| r.as_str());
            d.set_item("kind", "general")?;
            let count: Vec<i64> = res.iter().flat_map(|r| r.iter().map(|c| c.0 as i64)).collect();
            d.set_item("stable_count", array(py, &count, &[nr, nc])?)?;
            let per: Vec<Vec<Vec<&str>>> =
                res.iter().map(|r| r.iter().map(|c| c.1.iter().map(|e| name(*e)).collect()).collect()).collect();
            d.set_item("element_worst", per)?;
            // the CLI's `worst` column: the worst regime over the elements
            let worst: Vec<Vec<&str>> =
                res.iter().map(|r| r.iter().map(|c| name(c.1.iter().flatten().max().copied())).collect()).collect();
            d.set_item("worst", worst)?;
            d.set_item("element_names", names)?;
            d.set_item("boundary", PyList::empty(py))?;
        }
    }
    Ok(d)
}

/// One frequency of a sweep.
struct SweepRow {
    omega: f64,
    /// Period multiple; `None` when the frequency did not settle.
    order: Option<usize>,
    periods: usize,
    u_max: Vec<f64>,
    u_min: Vec<f64>,
}

/// The spur sweep study's settings (`spurgear run`, kind `sweep`).
fn spur_sweep_options() -> SteadyOptions {
    SteadyOptions { sim: SimOptions { rtol: 1e-9, atol: 1e-11, ..Default::default() }, tol: 1e-7, ..Default::default() }
}

fn spur_direction(p: &gearmodel::GearParams, ws: &[f64], c: &Cancel) -> Result<Vec<SweepRow>, Failure> {
    let y0 = [p.backlash + p.f0, 0.0];
    let pts = gearsim::sweep::sweep_from(p, ws, y0, &spur_sweep_options(), |_, _| c.check())
        .map_err(crate::errors::periodic_error)?;
    Ok(pts
        .into_iter()
        .map(|q| SweepRow {
            omega: q.omega,
            order: q.order,
            periods: q.periods,
            u_max: vec![q.x_max],
            u_min: vec![q.x_min],
        })
        .collect())
}

/// `validate::generic::sweep_model` with the interruptible steady state.
fn model_direction(model: &Model, ws: &[f64], c: &Cancel) -> Vec<SweepRow> {
    let mut y = validate::generic::static_guess(model);
    let opts = SteadyOptions { max_periods: 1500, tol: 1e-7, ..Default::default() };
    let ne = model.elements.len();
    let mut out = Vec::with_capacity(ws.len());
    for &w in ws {
        let row = match steady_state_model(model, w, &y, &opts, c) {
            Ok(st) => {
                y = st.y;
                SweepRow {
                    omega: w,
                    order: Some(st.order),
                    periods: st.periods_integrated,
                    u_max: st.u_max,
                    u_min: st.u_min,
                }
            }
            Err(ModelPeriodicError::NotPeriodic { y: end, u_max, u_min, periods, .. }) => {
                y = end;
                SweepRow { omega: w, order: None, periods, u_max, u_min }
            }
            Err(_) => {
                y = validate::generic::static_guess(model);
                SweepRow { omega: w, order: None, periods: 0, u_max: vec![f64::NAN; ne], u_min: vec![f64::NAN; ne] }
            }
        };
        out.push(row);
    }
    out
}

fn sweep_dict<'py>(py: Python<'py>, rows: &[SweepRow], ne: usize) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let k = rows.len();
    d.set_item("omega", arr1(py, &rows.iter().map(|r| r.omega).collect::<Vec<_>>())?)?;
    d.set_item("order", arr1(py, &rows.iter().map(|r| r.order.unwrap_or(0) as i64).collect::<Vec<_>>())?)?;
    d.set_item("settled", arr1(py, &rows.iter().map(|r| r.order.is_some()).collect::<Vec<_>>())?)?;
    d.set_item("periods", arr1(py, &rows.iter().map(|r| r.periods as i64).collect::<Vec<_>>())?)?;
    let u_max: Vec<f64> = rows.iter().flat_map(|r| r.u_max.iter().copied()).collect();
    let u_min: Vec<f64> = rows.iter().flat_map(|r| r.u_min.iter().copied()).collect();
    d.set_item("u_max", array(py, &u_max, &[k, ne])?)?;
    d.set_item("u_min", array(py, &u_min, &[k, ne])?)?;
    Ok(d)
}

/// `sweep`: RK45 steady states over a frequency grid, up and/or down, as dicts of arrays.
#[pyfunction]
#[pyo3(signature = (model, omega_from, omega_to, points, direction="both"))]
pub fn sweep_raw<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    omega_from: f64,
    omega_to: f64,
    points: usize,
    direction: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let (m, up, down) = call(py, || {
        check_omega("omega_from", omega_from)?;
        check_omega("omega_to", omega_to)?;
        if omega_from == omega_to {
            return Err(Failure::input("omega_to", format!("omega_to = {omega_to}: the range is empty")));
        }
        if !(2..=MAX_POINTS).contains(&points) {
            return Err(Failure::input("points", format!("points = {points}: must be in 2..={MAX_POINTS}")));
        }
        let (want_up, want_down) = match direction {
            "up" => (true, false),
            "down" => (false, true),
            "both" => (true, true),
            other => {
                return Err(Failure::input("direction", format!("direction = {other:?}: expected up, down or both")))
            }
        };
        let m = AnyModel::from_py(model)?;
        // the sweep study's grid: up from the lower end, down the same frequencies reversed
        let up = linspace(omega_from.min(omega_to), omega_from.max(omega_to), points);
        let down: Vec<f64> = up.iter().rev().copied().collect();
        Ok((m, want_up.then_some(up), want_down.then_some(down)))
    })?;
    let ne = match &m {
        AnyModel::Spur(_) => 1,
        AnyModel::General(g) => g.elements.len(),
    };
    let names: Vec<String> = match &m {
        AnyModel::Spur(_) => vec!["mesh".into()],
        AnyModel::General(g) => g.elements.iter().map(|e| e.name.clone()).collect(),
    };
    let spur = matches!(m, AnyModel::Spur(_));
    let (su, sd) = interruptible(py, move |c| {
        let one = |ws: Option<Vec<f64>>| -> Result<Option<Vec<SweepRow>>, Failure> {
            let Some(ws) = ws else { return Ok(None) };
            match &m {
                AnyModel::Spur(p) => spur_direction(p, &ws, c).map(Some),
                AnyModel::General(g) => Ok(Some(model_direction(g, &ws, c))),
            }
        };
        // the two directions are independent: one thread each, as the CLI
        let (u, d) = rayon::join(|| one(up), || one(down));
        Ok((u?, d?))
    })?;
    let d = PyDict::new(py);
    d.set_item("kind", if spur { "spur" } else { "general" })?;
    d.set_item("element_names", names)?;
    d.set_item("up", su.map(|r| sweep_dict(py, &r, ne)).transpose()?)?;
    d.set_item("down", sd.map(|r| sweep_dict(py, &r, ne)).transpose()?)?;
    Ok(d)
}
