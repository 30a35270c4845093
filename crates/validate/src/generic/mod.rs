//! The studies of a config whose model is not the spur pair: the same study
//! kinds on the generic solvers (`ihbm::mdof*` for harmonic balance,
//! `gearsim::model_*` for the time domain), with results per element.
//!
//! One module per study kind (`point`, `curve` for `frc` and `param`,
//! `sweep`, `validation`, `map`), each dispatched from [`run_study`]; the
//! helpers they share are here. Every finding stated in a report is computed
//! from the study's own data.

use crate::checkpoint::Checkpoint;
use crate::config::{GenericModel, RefineSwitching, Study, Validated};
use crate::output::{f, Csv};
use crate::studies::{cached_unit, StudyError, StudyOutput};
use gearmodel::{Model, ModelParam};
use gearsim::model_periodic::{shoot_model, steady_state_model};
use gearsim::{ShootingOptions, SimOptions, SteadyOptions};
use ihbm::frc::CurveOptions;
use ihbm::mdof::{solve_model, ElementRegime, ModelPoint, ModelSolveOptions};
use ihbm::mdof_frc::{trace_model, ModelCurve, ModelCurvePoint};
use ihbm::mdof_pd::switch_model_at_period_doubling;
use std::fmt::Write as _;

mod curve;
pub(crate) mod map;
mod point;
mod sweep;
mod validation;

pub use map::{map_row, MapRow};

fn solve_opts(v: &Validated, harmonics: Option<usize>) -> ModelSolveOptions {
    let s = &v.solve;
    ModelSolveOptions {
        harmonics: harmonics.unwrap_or(s.harmonics),
        nu: s.nu,
        assembly: s.assembly,
        newton: s.newton,
        monodromy: s.monodromy,
        refine_switching: v.config.solver.refine_switching != RefineSwitching::None,
    }
}

/// Continuation options of a generic study (`map_row`: for the rows of a map).
pub(crate) fn curve_opts(v: &Validated, harmonics: Option<usize>, map_row: bool) -> CurveOptions {
    CurveOptions {
        harmonics: harmonics.unwrap_or(v.solve.harmonics),
        nu: v.solve.nu,
        amplitude_limit: v.config.solver.amplitude_limit,
        refine_switching: v.config.solver.refine_switching.curves(map_row),
        monitor_threads: v.config.solver.monitor_threads,
        continuation: crate::config::continuation_options(v.config.solver.max_step),
        ..Default::default()
    }
}

/// The state `(q, q')` at `t = 0` of an orbit given by stacked coefficients.
pub fn state_at_zero(coeffs: &[f64], n: usize, harmonics: usize, omega: f64, nu: usize) -> Vec<f64> {
    let d1 = 2 * harmonics + 1;
    let w = omega / nu as f64;
    let mut y = vec![0.0; 2 * n];
    for i in 0..n {
        let a = &coeffs[i * d1..(i + 1) * d1];
        y[i] = a[..=harmonics].iter().sum();
        y[n + i] = w * (1..=harmonics).map(|k| k as f64 * a[harmonics + k]).sum::<f64>();
    }
    y
}

/// RK45 sweep in one direction: each frequency continues from the previous
/// end state; `(omega, u_max per element, u_min per element)`.
pub fn sweep_model(model: &Model, omegas: &[f64]) -> Vec<(f64, Vec<f64>, Vec<f64>)> {
    let n = model.dof();
    let mut y: Vec<f64> = static_guess(model);
    let mut out = Vec::with_capacity(omegas.len());
    // as the spur pair's sweeps: settle to 1e-7 within 1500 periods, else record the envelope
    let opts = SteadyOptions { max_periods: 1500, tol: 1e-7, ..Default::default() };
    for &w in omegas {
        match steady_state_model(model, w, &y, &opts) {
            Ok(st) => {
                y = st.y.clone();
                out.push((w, st.u_max, st.u_min));
            }
            Err(gearsim::ModelPeriodicError::NotPeriodic { y: end, u_max, u_min, .. }) => {
                y = end;
                out.push((w, u_max, u_min));
            }
            Err(_) => {
                y = static_guess(model);
                let nan = vec![f64::NAN; model.elements.len()];
                out.push((w, nan.clone(), nan));
            }
        }
        debug_assert_eq!(y.len(), 2 * n);
    }
    out
}

/// The static equilibrium with every gap closed on the side of its load: a
/// start state near the loaded equilibrium (zero velocities).
pub fn static_guess(model: &Model) -> Vec<f64> {
    let n = model.dof();
    let q = solve_model(model, 1e-3, None, &ModelSolveOptions { harmonics: 1, ..Default::default() })
        .map(|p| (0..n).map(|i| p.coordinate(i)[0]).collect::<Vec<_>>())
        .unwrap_or_else(|_| vec![0.0; n]);
    q.into_iter().chain(std::iter::repeat_n(0.0, n)).collect()
}

/// The coefficients of an orbit with `from` harmonics per coordinate, truncated or zero-padded to `to`.
pub(crate) fn resize_coeffs(a: &[f64], n: usize, from: usize, to: usize) -> Vec<f64> {
    let (d0, d1) = (2 * from + 1, 2 * to + 1);
    let mut out = vec![0.0; n * d1];
    for i in 0..n {
        let (src, dst) = (&a[i * d0..(i + 1) * d0], &mut out[i * d1..(i + 1) * d1]);
        dst[0] = src[0];
        let m = from.min(to);
        dst[1..=m].copy_from_slice(&src[1..=m]);
        dst[to + 1..=to + m].copy_from_slice(&src[from + 1..=from + m]);
    }
    out
}

/// A guess at `omega`: the point nearest to `omega` (within 2 %) of the
/// frequency-response curve (N = 11) continued up from a quarter of `omega`,
/// or where that curve turns back before `omega`, continued down from twice
/// `omega`; padded to `harmonics`.
fn continued_guess(model: &Model, omega: f64, harmonics: usize, nu: usize) -> Option<Vec<f64>> {
    let co = CurveOptions { harmonics: 11, nu, ..Default::default() };
    [0.25 * omega, 2.0 * omega].into_iter().find_map(|start| {
        let c = trace_model(model, ModelParam::Omega, f64::NAN, start, omega, None, &co).ok()?;
        let near = c.points.iter().min_by(|a, b| (a.omega - omega).abs().total_cmp(&(b.omega - omega).abs()))?;
        ((near.omega - omega).abs() < 0.02 * omega).then(|| resize_coeffs(&near.coeffs, model.dof(), 11, harmonics))
    })
}

/// The orbit at `omega`: from the linear guess, or when Newton does not
/// converge from it, from the response continued up from low frequency.
pub fn orbit_at(model: &Model, omega: f64, opts: &ModelSolveOptions) -> Result<ModelPoint, ihbm::SolveError> {
    match solve_model(model, omega, None, opts) {
        Ok(p) => Ok(p),
        Err(e) => match continued_guess(model, omega, opts.harmonics, opts.nu) {
            Some(g) => solve_model(model, omega, Some(&g), opts),
            None => Err(e),
        },
    }
}

/// `n` equally spaced values from `a` to `b` (both included; `a` alone for `n = 1`).
pub(crate) fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| a + (b - a) * i as f64 / (n.max(2) - 1) as f64).collect()
}

pub(crate) fn output(name: &str, markdown: String, files: Vec<(String, Vec<u8>)>, passed: Option<bool>) -> StudyOutput {
    StudyOutput { name: name.into(), markdown, files, passed, checkpoint: None }
}

/// Run one study of a generic model; the finished parts of a frequency
/// curve or a sweep (each traced branch, the period-2 branches, each sweep
/// direction) go to `ck` and are taken from there when an interrupted run
/// stored them.
pub fn run_study(
    v: &Validated,
    g: &GenericModel,
    study: &Study,
    ck: Option<&Checkpoint>,
) -> Result<StudyOutput, StudyError> {
    match study {
        Study::Point { name, omegas } => point::point_study(v, g, name, omegas),
        Study::Frc { name, from, to, sweep_points, harmonics, period2_branches } => curve::curve_study(
            v,
            g,
            (name, ck),
            ModelParam::Omega,
            f64::NAN,
            (*from, *to),
            *harmonics,
            curve::CurveExtras {
                sweep_points: *sweep_points,
                worst_stable: false,
                period2_branches: period2_branches.unwrap_or(crate::config::PERIOD2_BRANCHES),
            },
        ),
        Study::Param { name, parameter, omega, from, to, start } => {
            let par = ModelParam::parse(parameter, &g.model)
                .map_err(|e| StudyError::Map { study: name.clone(), message: e.to_string() })?;
            curve::curve_study(
                v,
                g,
                (name, None),
                par,
                *omega,
                (*from, *to),
                None,
                curve::CurveExtras {
                    sweep_points: 0,
                    worst_stable: *start == crate::config::Start::WorstStable,
                    period2_branches: 0,
                },
            )
        }
        Study::Sweep { name, from, to, points } => sweep::sweep_study(g, (name, ck), *from, *to, *points),
        Study::Validate { name, omegas, rel_error, harmonics, .. } => {
            validation::validate_study(v, g, name, omegas, *rel_error, *harmonics)
        }
        Study::Map { name, parameter, from, to, rows, omega_from, omega_to, columns } => {
            map::map_study(v, g, name, parameter, (*from, *to, *rows), (*omega_from, *omega_to, *columns))
        }
        Study::Bifurcation { .. } | Study::Lyapunov { .. } | Study::Basins { .. } | Study::Poincare { .. } => {
            crate::beyond::run_study(&g.model, v.solve.harmonics, study)
        }
    }
}
