//! `kind = "validate"`: IHBM against RK45 at listed frequencies. Per frequency
//! the IHBM orbit, RK45 shooting from its state (the reference), a long
//! transient from the static equilibrium, the relative errors of x_max and
//! x_min against the bound, a plot of both orbits, and the paper's published
//! maxima beside them where the config lists them.

use super::point::solve_list;
use super::{Runner, Section, StudyError};
use crate::output::{f, Csv};
use gearsim::periodic::{shoot, steady_state, ShootingOptions, SteadyOptions};
use ihbm::{PointResult, SolveOptions};
use std::fmt::Write as _;

const TABLE_HEAD: &str = "| Omega | response type | IHBM x_max | RK45 x_max | rel. err | IHBM x_min | RK45 x_min | rel. err | mean | half p-p | regime | stable | transient x_max | paper max | pass |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";

const CSV_HEAD: [&str; 11] = [
    "omega",
    "ihbm_x_max",
    "rk45_x_max",
    "rel_err_max",
    "ihbm_x_min",
    "rk45_x_min",
    "rel_err_min",
    "transient_x_max",
    "transient_x_min",
    "paper_max",
    "pass",
];

/// One frequency of the table: the IHBM orbit against RK45.
struct Compared {
    shot: gearsim::periodic::ShootingResult,
    transient: gearsim::periodic::SteadyState,
    e_max: f64,
    e_min: f64,
}

fn compare(r: &Runner, p: &PointResult, nu: usize) -> Result<Compared, StudyError> {
    let gp = r.params();
    let w = p.solution.omega;
    let err = |source| StudyError::Simulation { study: r.name.into(), source };
    let shot = shoot(gp, w, nu, p.solution.state_at(0.0), &ShootingOptions::default()).map_err(err)?;
    let transient = steady_state(gp, w, [gp.backlash + gp.f0, 0.0], &SteadyOptions::default()).map_err(err)?;
    let e_max = (p.solution.x_max() - shot.x_max).abs() / shot.x_max.abs();
    let e_min = (p.solution.x_min() - shot.x_min).abs() / shot.x_min.abs().max(1e-300);
    Ok(Compared { shot, transient, e_max, e_min })
}

/// Time history, phase portrait and spectrum: the IHBM orbit against the RK45 orbit.
fn orbit_plot(r: &Runner, p: &PointResult, c: &Compared, harmonics: usize) -> Result<String, StudyError> {
    let gp = r.params();
    let w = p.solution.omega;
    let period = p.solution.period();
    let times: Vec<f64> = (0..=240).map(|k| period * k as f64 / 240.0).collect();
    let sim_err = |e: gearsim::OdeError| StudyError::Simulation { study: r.name.into(), source: e.into() };
    let mut sim =
        gearsim::GearSim::new(gearsim::GearOde::new(gp.clone(), w), gearsim::SimOptions::default()).map_err(sim_err)?;
    let run = sim.run(0.0, &c.shot.y0, period, 0.0, &times).map_err(sim_err)?;
    let title = format!("{}: Omega = {w:.6} (IHBM N = {harmonics} vs RK45)", r.name);
    crate::plot::point_svg(&title, &p.solution, &run.samples, gp.backlash).map_err(|m| r.plot_error(m))
}

fn md_row(md: &mut String, p: &PointResult, c: &Compared, nu: usize, paper: &str, ok: bool) {
    let s = &p.solution.summary;
    let _ = writeln!(
        md,
        "| {:.6} | {} | {:.6} | {:.6} | {:.1e} | {:.6} | {:.6} | {:.1e} | {:.6} | {:.6} | {} | {} | {:.6} | {} | {} |",
        p.solution.omega,
        s.response_type(nu),
        s.x_max,
        c.shot.x_max,
        c.e_max,
        s.x_min,
        c.shot.x_min,
        c.e_min,
        s.mean,
        s.half_peak_to_peak,
        s.regime.as_str(),
        p.floquet.stable,
        c.transient.x_max,
        paper,
        if ok { "yes" } else { "**NO**" }
    );
}

fn csv_row(csv: &mut Csv, p: &PointResult, c: &Compared, paper: String, ok: bool) {
    let s = &p.solution.summary;
    csv.row(&[
        f(p.solution.omega),
        f(s.x_max),
        f(c.shot.x_max),
        f(c.e_max),
        f(s.x_min),
        f(c.shot.x_min),
        f(c.e_min),
        f(c.transient.x_max),
        f(c.transient.x_min),
        paper,
        ok.to_string(),
    ]);
}

pub(super) fn run(
    r: &Runner,
    omegas: &[f64],
    rel_error: f64,
    paper_max: &[f64],
    harmonics: Option<usize>,
) -> Result<Section, StudyError> {
    let opts = &SolveOptions { harmonics: harmonics.unwrap_or(r.v.solve.harmonics), ..r.v.solve.clone() };
    let rows = solve_list(r.name, r.params(), omegas, opts)?;
    let name = r.name;
    let mut md = format!("## {name}: IHBM (N = {}) against RK45, bound {rel_error:e} relative\n\n", opts.harmonics);
    md.push_str("RK45 = shooting on the Dormand-Prince flow from the IHBM state (rtol 1e-12); transient = long integration from the static equilibrium x = b + f0.\n\n");
    md.push_str(TABLE_HEAD);
    let mut csv = Csv::new(&CSV_HEAD);
    let (mut all, mut plots, mut published, mut files) = (true, String::new(), Vec::new(), Vec::new());
    for (i, p) in rows.iter().enumerate() {
        let c = compare(r, p, opts.nu)?;
        let ok = c.e_max <= rel_error && c.e_min <= rel_error;
        all &= ok;
        let s = &p.solution.summary;
        let paper = paper_max.get(i).map(|v| format!("{v}")).unwrap_or_else(|| "-".into());
        if let Some(&value) = paper_max.get(i) {
            published.push(crate::paper::PaperRow {
                omega: p.solution.omega,
                x_max: s.x_max,
                x_min: s.x_min,
                mean: s.mean,
                half_peak_to_peak: s.half_peak_to_peak,
                published: value,
            });
        }
        md_row(&mut md, p, &c, opts.nu, &paper, ok);
        csv_row(&mut csv, p, &c, paper, ok);
        let fname = format!("{name}_point{i}.svg");
        let _ = writeln!(plots, "![{fname}]({fname})");
        files.push((fname, orbit_plot(r, p, &c, opts.harmonics)?.into_bytes()));
    }
    md.push('\n');
    md.push_str(&plots);
    md.push('\n');
    md.push_str(&crate::paper::findings(r.params(), &published));
    files.push((format!("{name}.csv"), csv.into_bytes()));
    Ok(Section { markdown: md, files, passed: Some(all) })
}
