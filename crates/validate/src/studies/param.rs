//! `kind = "param"`: continuation in a model parameter at fixed Omega, from the
//! linear guess or from the worst of the coexisting stable responses.

use super::curve_out::{curve_files, md_events, CurvePlot};
use super::{Runner, Section, StudyError};
use crate::config::Start;
use ihbm::{CurveOptions, GearParams, SolveOptions};
use std::fmt::Write as _;

/// The stable periodic response of largest `x_max` at `omega` among all those on
/// the frequency-response curve over `[omega / 2, 2 omega]`: `(coeffs, how many stable, x_max)`.
fn worst_stable(
    study: &str,
    p: &GearParams,
    omega: f64,
    opts: &SolveOptions,
    co: &CurveOptions,
) -> Result<Option<(Vec<f64>, usize, f64)>, StudyError> {
    let curve = ihbm::frequency_response(p, 0.5 * omega, 2.0 * omega, co)
        .map_err(|source| StudyError::Continuation { study: study.into(), source })?;
    let mut found: Vec<(Vec<f64>, f64)> = Vec::new();
    for w in curve.points.windows(2) {
        if (w[0].omega - omega) * (w[1].omega - omega) <= 0.0 && w[0].stable && w[1].stable {
            let near = if (w[0].omega - omega).abs() < (w[1].omega - omega).abs() { &w[0] } else { &w[1] };
            if let Ok(r) = ihbm::solve_from(p, omega, Some(&near.coeffs), opts) {
                if r.floquet.stable && !found.iter().any(|(_, x)| (x - r.solution.x_max()).abs() < 1e-8) {
                    found.push((r.solution.coeffs.clone(), r.solution.x_max()));
                }
            }
        }
    }
    let count = found.len();
    Ok(found.into_iter().max_by(|a, b| a.1.total_cmp(&b.1)).map(|(c, x)| (c, count, x)))
}

/// Every tenth point of the branch and its last, as a table.
fn md_samples(md: &mut String, curve: &ihbm::Curve, parameter: &str) {
    let _ = writeln!(md, "| {parameter} | x_max | x_min | mean | regime | stable |\n|---|---|---|---|---|---|");
    let step = (curve.points.len() / 10).max(1);
    for q in curve.points.iter().step_by(step).chain(curve.points.last()) {
        let _ = writeln!(
            md,
            "| {:.4} | {:.5} | {:.5} | {:.5} | {} | {} |",
            q.lambda,
            q.x_max,
            q.x_min,
            q.a0,
            q.regime.as_str(),
            q.stable
        );
    }
    md.push('\n');
}

pub(super) fn run(
    r: &Runner,
    parameter: &str,
    omega: f64,
    (from, to): (f64, f64),
    start: Start,
) -> Result<Section, StudyError> {
    let par = r.spur_parameter(parameter)?;
    let co = r.curve_options();
    let mut start_params = r.params().clone();
    start_params.set(par, from);
    let guess = match start {
        Start::WorstStable => worst_stable(r.name, &start_params, omega, &r.v.solve, &co)?,
        Start::Linear => None,
    };
    let curve = ihbm::trace(r.params(), par, omega, from, to, guess.as_ref().map(|g| g.0.as_slice()), &co)
        .map_err(|source| StudyError::Continuation { study: r.name.into(), source })?;
    let mut md = format!("## {}: continuation in {parameter} from {from} to {to} at Omega = {omega}\n\n", r.name);
    if let Some((_, count, xmax)) = &guess {
        let _ = writeln!(md, "Started from the worst of {count} coexisting stable responses at {parameter} = {from} (x_max = {xmax:.6}).\n");
    }
    md_events(&mut md, &curve, parameter);
    md_samples(&mut md, &curve, parameter);
    let plot = CurvePlot { name: r.name, backlash: r.params().backlash, xlabel: parameter, overlay: None };
    let files = curve_files(plot, &curve, &[])?;
    let _ = writeln!(md, "![{0}]({0}.svg)\n", r.name);
    Ok(Section { markdown: md, files, passed: None })
}
