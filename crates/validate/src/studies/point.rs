//! `kind = "point"`: IHBM periodic solutions at listed frequencies, each from
//! the linear guess (independent points; curves through folds are the `frc`
//! study's job), with Floquet stability.

use super::{Runner, Section, StudyError};
use crate::output::{f, Csv};
use ihbm::{GearParams, PointResult, SolveOptions};
use std::fmt::Write as _;

/// Solve at each listed frequency from the linear guess.
pub(super) fn solve_list(
    study: &str,
    p: &GearParams,
    omegas: &[f64],
    opts: &SolveOptions,
) -> Result<Vec<PointResult>, StudyError> {
    omegas
        .iter()
        .map(|&w| {
            ihbm::solve_point(p, w, opts).map_err(|source| StudyError::Solve { study: study.into(), omega: w, source })
        })
        .collect()
}

fn md_point_rows(md: &mut String, rows: &[PointResult], nu: usize) {
    md.push_str("| Omega | response type | x_max | x_min | mean a0 | half p-p | regime | stable | max abs multiplier |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let s = &r.solution.summary;
        let _ = writeln!(
            md,
            "| {:.6} | {} | {:.6} | {:.6} | {:.6} | {:.6} | {} | {} | {:.6} |",
            r.solution.omega,
            s.response_type(nu),
            s.x_max,
            s.x_min,
            s.mean,
            s.half_peak_to_peak,
            s.regime.as_str(),
            r.floquet.stable,
            r.floquet.spectral_radius
        );
    }
}

fn points_csv(rows: &[PointResult]) -> Vec<u8> {
    let mut csv = Csv::new(&[
        "omega",
        "x_max",
        "x_min",
        "mean",
        "half_peak_to_peak",
        "regime",
        "stable",
        "spectral_radius",
        "iterations",
        "residual",
    ]);
    for r in rows {
        let s = &r.solution.summary;
        csv.row(&[
            f(r.solution.omega),
            f(s.x_max),
            f(s.x_min),
            f(s.mean),
            f(s.half_peak_to_peak),
            s.regime.as_str().into(),
            r.floquet.stable.to_string(),
            f(r.floquet.spectral_radius),
            r.solution.report.iterations.to_string(),
            f(r.solution.report.final_residual),
        ]);
    }
    csv.into_bytes()
}

pub(super) fn run(r: &Runner, omegas: &[f64]) -> Result<Section, StudyError> {
    let opts = &r.v.solve;
    let rows = solve_list(r.name, r.params(), omegas, opts)?;
    let mut md = format!("## {}: IHBM periodic solutions (N = {}, nu = {})\n\n", r.name, opts.harmonics, opts.nu);
    md_point_rows(&mut md, &rows, opts.nu);
    Ok(Section { markdown: md, files: vec![(format!("{}.csv", r.name), points_csv(&rows))], passed: None })
}
