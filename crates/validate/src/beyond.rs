//! Beyond periodic orbits, for every model kind (docs/theory.md 8): the study
//! kinds `bifurcation`, `lyapunov`, `basins` and `poincare`, the computations
//! behind `spurgear lyapunov` and `spurgear basins`, and the IHBM orbits that
//! time-domain attractors are matched against.
//!
//! Every number in a report is computed from the study's data: ranges of a
//! classification, the distance of the IHBM branch to the periodic samples,
//! basin fractions and matches, the distinct points of a section.

use crate::generic::{linspace, state_at_zero, static_guess};
use crate::output::{f, Csv};
use crate::plot_beyond::{basins_svg, cloud_svg, Axes, Dots, Line};
use crate::studies::{StudyError, StudyOutput};
use gearmodel::{Model, ModelParam};
use gearsim::basins::{basins, match_attractor, BasinGrid, BasinOptions, Basins};
use gearsim::bifurcation::{
    bifurcation_diagram, classify_exponent, BifurcationOptions, BifurcationPoint, Classification,
};
use gearsim::lyapunov::{lyapunov_model, BenettinOptions, LyapunovOptions, LyapunovSpectrum};
use ihbm::frc::CurveOptions;
use ihbm::mdof::{solve_model, ModelSolveOptions};
use ihbm::mdof_frc::{trace_model, ModelCurve};
use plotters::style::RGBColor;
use serde_json::{json, Value};
use std::f64::consts::TAU;
use std::fmt::Write as _;

/// An attractor is an IHBM orbit when the period agrees and both extrema are this close.
const MATCH_TOL: f64 = 1e-3;

/// Two IHBM solutions at one frequency with extrema this close are one orbit.
const SAME_ORBIT_TOL: f64 = 1e-7;

/// A period-`nu` IHBM orbit at one frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct IhbmOrbit {
    pub stable: bool,
    /// Extrema of element 0's deflection.
    pub x_max: f64,
    pub x_min: f64,
    /// `(q, q')` at `t = 0`: the orbit's stroboscopic point.
    pub state0: Vec<f64>,
    /// `log(max |multiplier|) / T`: the largest Lyapunov exponent of the orbit.
    pub lambda_max: f64,
    /// Stacked coefficients at the requested harmonics.
    pub coeffs: Vec<f64>,
}

/// Every period-`nu` IHBM orbit at `omega` on the frequency-response curve
/// traced from `omega / 4` to `2 omega` (N = 11), each crossing of `omega`
/// solved at `harmonics`; orbits on branches not connected to that curve are
/// not found. A curve that cannot be traced is an error; a crossing whose
/// solve does not converge is left out.
pub fn ihbm_orbits_at(
    model: &Model,
    omega: f64,
    harmonics: usize,
    nu: usize,
) -> Result<Vec<IhbmOrbit>, ihbm::continuation::ContinuationError> {
    let co = CurveOptions { harmonics: 11, nu, ..Default::default() };
    let (lo, hi) = ((0.25 * omega).max(crate::config::OMEGA_MIN), (2.0 * omega).min(crate::config::OMEGA_MAX));
    let curve = trace_model(model, ModelParam::Omega, f64::NAN, lo, hi, None, &co)?;
    let opts = ModelSolveOptions { harmonics, nu, ..Default::default() };
    let n = model.dof();
    let mut out: Vec<IhbmOrbit> = Vec::new();
    for w in curve.points.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if (a.omega - omega) * (b.omega - omega) > 0.0 || a.omega == b.omega {
            continue;
        }
        let t = (omega - a.omega) / (b.omega - a.omega);
        let guess11: Vec<f64> = a.coeffs.iter().zip(&b.coeffs).map(|(x, y)| x + t * (y - x)).collect();
        let guess = crate::generic::resize_coeffs(&guess11, n, 11, harmonics);
        let Ok(p) = solve_model(model, omega, Some(&guess), &opts) else { continue };
        let (x_max, x_min) = (p.elements[0].u_max, p.elements[0].u_min);
        let same = |o: &IhbmOrbit| (o.x_max - x_max).abs() < SAME_ORBIT_TOL && (o.x_min - x_min).abs() < SAME_ORBIT_TOL;
        if out.iter().any(same) {
            continue;
        }
        let lambda_max = p.floquet.spectral_radius.ln() * omega / (TAU * p.nu as f64);
        let state0 = state_at_zero(&p.coeffs, n, harmonics, omega, p.nu);
        out.push(IhbmOrbit { stable: p.floquet.stable, x_max, x_min, state0, lambda_max, coeffs: p.coeffs });
    }
    Ok(out)
}

fn name_of(c: Classification) -> String {
    serde_json::to_value(c).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_else(|| format!("{c:?}"))
}

fn map_err(study: &str) -> impl Fn(String) -> StudyError + '_ {
    move |message| StudyError::Compute { study: study.into(), message }
}

fn plot_err(study: &str) -> impl Fn(String) -> StudyError + '_ {
    move |message| StudyError::Plot { study: study.into(), message }
}

fn output(name: &str, markdown: String, files: Vec<(String, Vec<u8>)>) -> StudyOutput {
    StudyOutput { name: name.into(), markdown, files, passed: None, checkpoint: None }
}

// ---------------------------------------------------------------- Lyapunov

/// The Lyapunov spectrum at one frequency and what the motion is.
pub struct LyapunovResult {
    pub omega: f64,
    pub spectrum: LyapunovSpectrum,
    pub classification: Classification,
    /// `Some(p)` when the stroboscopic map settles from the end state.
    pub period_multiple: Option<usize>,
}

/// All `2n` exponents (Benettin, 10 blocks) from the static equilibrium;
/// periodic when the stroboscopic map settles from the end state within 400
/// periods, else classified by the largest exponent against its error bar.
pub fn lyapunov_at(model: &Model, omega: f64, periods: usize, transient: usize) -> Result<LyapunovResult, String> {
    let n = model.dof();
    let opts = LyapunovOptions {
        sim: gearsim::SimOptions::default(),
        benettin: BenettinOptions { exponents: 2 * n, transient, intervals: periods, blocks: 10 },
    };
    let spectrum = lyapunov_model(model, omega, &static_guess(model), &opts).map_err(|e| e.to_string())?;
    let (lmax, err) = spectrum.largest();
    let so = gearsim::SteadyOptions { max_periods: 400, tol: 1e-8, ..Default::default() };
    let (classification, period_multiple) = match gearsim::steady_state_model(model, omega, &spectrum.y_end, &so) {
        Ok(st) => (Classification::Periodic, Some(st.order)),
        Err(_) => (classify_exponent(lmax, err, 1e-3), None),
    };
    Ok(LyapunovResult { omega, spectrum, classification, period_multiple })
}

impl LyapunovResult {
    /// The `spurgear lyapunov --json` object.
    pub fn json(&self) -> Value {
        let s = &self.spectrum;
        let (lmax, err) = s.largest();
        json!({"omega": self.omega, "lambda_max": lmax, "lambda_max_error": err, "spectrum": s.exponents,
               "spectrum_errors": s.errors, "spectrum_sum": s.spectrum_sum, "expected_sum": s.expected_sum,
               "classification": name_of(self.classification), "period_multiple": self.period_multiple})
    }
}

fn lyapunov_study(
    model: &Model,
    name: &str,
    omegas: &[f64],
    periods: usize,
    transient: usize,
) -> Result<StudyOutput, StudyError> {
    let rows: Vec<LyapunovResult> = omegas
        .iter()
        .map(|&w| lyapunov_at(model, w, periods, transient))
        .collect::<Result<_, _>>()
        .map_err(map_err(name))?;
    let mut csv = Csv::new(&[
        "omega",
        "lambda_max",
        "lambda_max_error",
        "classification",
        "period_multiple",
        "spectrum",
        "spectrum_sum",
        "expected_sum",
    ]);
    let mut md = format!("## {name}: Lyapunov exponents ({periods} periods after {transient}, 10 blocks)\n\n");
    md.push_str("| Omega | lambda_max | error | motion | spectrum sum | -trace(M^-1 C) |\n|---|---|---|---|---|---|\n");
    for r in &rows {
        let (l, e) = r.spectrum.largest();
        let class = name_of(r.classification);
        let motion = r.period_multiple.map_or(class.clone(), |k| format!("{class} (period {k})"));
        let expected = r.spectrum.expected_sum.map_or(String::new(), f);
        let spectrum: Vec<String> = r.spectrum.exponents.iter().map(|x| f(*x)).collect();
        csv.row(&[
            f(r.omega),
            f(l),
            f(e),
            class,
            r.period_multiple.map_or(String::new(), |k| k.to_string()),
            spectrum.join(" "),
            f(r.spectrum.spectrum_sum),
            expected.clone(),
        ]);
        let _ =
            writeln!(md, "| {} | {l:.5} | {e:.1e} | {motion} | {:.8} | {expected} |", r.omega, r.spectrum.spectrum_sum);
    }
    let chaotic: Vec<String> =
        rows.iter().filter(|r| r.classification == Classification::Chaotic).map(|r| r.omega.to_string()).collect();
    let _ = writeln!(
        md,
        "\nChaotic (largest exponent above three error bars and above 1e-3) at: {}.\n",
        if chaotic.is_empty() { "none of these frequencies".into() } else { chaotic.join(", ") }
    );
    let json = Value::Array(rows.iter().map(LyapunovResult::json).collect());
    let files =
        vec![(format!("{name}.csv"), csv.into_bytes()), (format!("{name}.json"), json.to_string().into_bytes())];
    Ok(output(name, md, files))
}

// ------------------------------------------------------------ bifurcation

/// Contiguous runs of one label along a sweep, as `label Omega_a .. Omega_b`.
fn runs(points: &[BifurcationPoint]) -> Vec<(String, f64, f64)> {
    let mut out: Vec<(String, f64, f64)> = Vec::new();
    for p in points {
        let label = match p.period_multiple {
            Some(k) if p.classification == Classification::Periodic => format!("period {k}"),
            _ => name_of(p.classification),
        };
        match out.last_mut() {
            Some((l, _, b)) if *l == label => *b = p.omega,
            _ => out.push((label, p.omega, p.omega)),
        }
    }
    out
}

/// `x(0)` of the IHBM branch at `omega` on every segment of `curve` crossing
/// it, and whether the segment has a stable end (so a segment ending at a
/// fold or a period doubling still counts on its stable side).
fn branch_at(curve: &ModelCurve, omega: f64, n: usize) -> Vec<(f64, bool)> {
    let x0 = |p: &ihbm::mdof_frc::ModelCurvePoint| state_at_zero(&p.coeffs, n, curve.harmonics, p.omega, curve.nu)[0];
    curve
        .points
        .windows(2)
        .filter(|w| (w[0].omega - omega) * (w[1].omega - omega) <= 0.0 && w[0].omega != w[1].omega)
        .map(|w| {
            let t = (omega - w[0].omega) / (w[1].omega - w[0].omega);
            (x0(&w[0]) + t * (x0(&w[1]) - x0(&w[0])), w[0].stable || w[1].stable)
        })
        .collect()
}

struct Diagram<'a> {
    name: &'a str,
    points: Vec<&'a BifurcationPoint>,
    n: usize,
}

impl Diagram<'_> {
    fn csv(&self) -> Vec<u8> {
        let mut csv =
            Csv::new(&["omega", "direction", "classification", "period_multiple", "lambda_max", "k", "x", "v"]);
        for p in &self.points {
            let (dir, class) = (format!("{:?}", p.direction).to_lowercase(), name_of(p.classification));
            let k = p.period_multiple.map_or(String::new(), |k| k.to_string());
            let l = p.lambda_max.map_or(String::new(), f);
            for (m, y) in p.samples.iter().enumerate() {
                csv.row(&[
                    f(p.omega),
                    dir.clone(),
                    class.clone(),
                    k.clone(),
                    l.clone(),
                    m.to_string(),
                    f(y[0]),
                    f(y[self.n]),
                ]);
            }
        }
        csv.into_bytes()
    }

    fn svg(&self, curve: Option<&ModelCurve>) -> Result<String, String> {
        let dots = |dir: gearsim::bifurcation::Direction, label, colour| Dots {
            label,
            colour,
            size: 1,
            points: self
                .points
                .iter()
                .filter(|p| p.direction == dir)
                .flat_map(|p| p.samples.iter().map(|y| (p.omega, y[0])))
                .collect(),
        };
        let d = [
            dots(gearsim::bifurcation::Direction::Up, "RK45 sweep up", RGBColor(30, 90, 200)),
            dots(gearsim::bifurcation::Direction::Down, "RK45 sweep down", RGBColor(230, 120, 20)),
        ];
        let mut lines = Vec::new();
        if let Some(c) = curve {
            let x0 = |p: &ihbm::mdof_frc::ModelCurvePoint| {
                (p.omega, state_at_zero(&p.coeffs, self.n, c.harmonics, p.omega, c.nu)[0])
            };
            let mut segs: Vec<(bool, Vec<(f64, f64)>)> = Vec::new();
            for p in &c.points {
                match segs.last_mut() {
                    Some((s, pts)) if *s == p.stable => pts.push(x0(p)),
                    // a change of stability: the new segment starts where the last ended
                    last => {
                        let joint = last.and_then(|(_, pts)| pts.last().copied());
                        segs.push((p.stable, joint.into_iter().chain([x0(p)]).collect()));
                    }
                }
            }
            for (stable, points) in segs {
                let (label, dashed) =
                    if stable { ("IHBM period-1, stable", false) } else { ("IHBM period-1, unstable", true) };
                lines.push(Line { label, colour: RGBColor(0, 0, 0), dashed, points });
            }
        }
        let title = format!("{}: stroboscopic samples x(kT)", self.name);
        cloud_svg(&Axes { title: &title, x: "Omega", y: "x(kT) (coordinate 0)" }, &d, &lines)
    }
}

fn md_runs(md: &mut String, label: &str, points: &[BifurcationPoint]) {
    let r: Vec<String> = runs(points)
        .iter()
        .map(|(l, a, b)| if a == b { format!("{l} at {a:.4}") } else { format!("{l} {a:.4} .. {b:.4}") })
        .collect();
    let _ = writeln!(md, "- sweep {label}: {}", r.join("; "));
}

/// Frequencies where the two sweeps end on different responses (coexisting
/// attractors): another class or period, or for two periodic responses a
/// down-sweep point farther than 1e-4 from every up-sweep sample.
fn hysteresis(up: &[BifurcationPoint], down: &[BifurcationPoint]) -> Vec<f64> {
    let other_orbit = |u: &BifurcationPoint, d: &BifurcationPoint| match (u.period_multiple, d.samples.last()) {
        (Some(_), Some(y)) => u.samples.iter().all(|s| (s[0] - y[0]).abs() > 1e-4),
        _ => false,
    };
    up.iter()
        .filter_map(|u| {
            let d = down.iter().find(|d| d.omega == u.omega)?;
            let differ =
                u.period_multiple != d.period_multiple || u.classification != d.classification || other_orbit(u, d);
            differ.then_some(u.omega)
        })
        .collect()
}

struct BifurcationSpec {
    range: (f64, f64, usize),
    samples: usize,
    transient: usize,
    ihbm: bool,
    harmonics: usize,
}

fn bifurcation_study(model: &Model, name: &str, spec: &BifurcationSpec) -> Result<StudyOutput, StudyError> {
    let (a, b, k) = spec.range;
    let opts = BifurcationOptions {
        samples: spec.samples,
        transient: spec.transient,
        max_order: (spec.samples / 2).clamp(1, 16),
        ..Default::default()
    };
    let d = bifurcation_diagram(model, &linspace(a, b, k), &static_guess(model), &opts)
        .map_err(|e| map_err(name)(e.to_string()))?;
    let co = CurveOptions { harmonics: spec.harmonics, ..Default::default() };
    let mut failed = String::new();
    // traced up from half the lower end, where the linear guess converges, and cut to the range
    let (lo, hi) = (a.min(b), a.max(b));
    let start = (0.5 * lo).max(crate::config::OMEGA_MIN);
    let traced = spec.ihbm.then(|| trace_model(model, ModelParam::Omega, f64::NAN, start, hi, None, &co));
    let curve = match traced {
        Some(Ok(mut c)) => {
            let _ = writeln!(
                failed,
                "- the IHBM curve, traced from Omega = {start}, ended: {:?} after {} points",
                c.stop,
                c.points.len()
            );
            c.points.retain(|p| (lo..=hi).contains(&p.omega));
            Some(c)
        }
        Some(Err(e)) => {
            let _ = writeln!(failed, "- the IHBM curve could not be traced ({e}); the diagram is drawn without it");
            None
        }
        None => None,
    };
    let n = model.dof();
    let diagram = Diagram { name, points: d.up.iter().chain(&d.down).collect(), n };
    let mut md = format!("## {name}: bifurcation diagram, Omega {a} .. {b} ({k} frequencies each way, {} samples after at most {} transient periods)\n\n", spec.samples, spec.transient);
    md_runs(&mut md, "up", &d.up);
    md_runs(&mut md, "down", &d.down);
    let hyst = hysteresis(&d.up, &d.down);
    let _ = writeln!(
        md,
        "- the two sweeps end on different responses at {} of {k} frequencies{}",
        hyst.len(),
        match (hyst.first(), hyst.last()) {
            (Some(x), Some(y)) => format!(" (between {x:.4} and {y:.4}): coexisting attractors"),
            _ => String::new(),
        }
    );
    let chaotic = d.up.iter().chain(&d.down).filter(|p| p.classification == Classification::Chaotic);
    let lmax = chaotic
        .filter_map(|p| p.lambda_max.zip(p.lambda_max_error).map(|l| (p.omega, l)))
        .max_by(|x, y| x.1 .0.total_cmp(&y.1 .0));
    if let Some((w, (l, e))) = lmax {
        let _ = writeln!(md, "- largest exponent of a chaotic frequency: {l:.4} +- {e:.1e} at Omega = {w:.4}");
    }
    if let Some(c) = &curve {
        md_ihbm_agreement(&mut md, c, &diagram);
    }
    md.push_str(&failed);
    let svg = diagram.svg(curve.as_ref()).map_err(plot_err(name))?;
    let json = json!({"points": diagram.points.iter().map(|p| json!({"omega": p.omega, "direction": p.direction, "classification": name_of(p.classification), "period_multiple": p.period_multiple, "lambda_max": p.lambda_max, "lambda_max_error": p.lambda_max_error, "samples": p.samples.iter().map(|y| [y[0], y[n]]).collect::<Vec<_>>()})).collect::<Vec<_>>()});
    let _ = writeln!(md, "\nFiles: `{name}.csv` (every sample), `{name}.json`, `{name}.svg` (up blue, down orange, IHBM x(0) black: stable solid, unstable dashed).\n");
    let files = vec![
        (format!("{name}.csv"), diagram.csv()),
        (format!("{name}.json"), json.to_string().into_bytes()),
        (format!("{name}.svg"), svg.into_bytes()),
    ];
    Ok(output(name, md, files))
}

/// How far the stable IHBM branch's `x(0)` is from the samples of the period-1 sweep points.
fn md_ihbm_agreement(md: &mut String, curve: &ModelCurve, d: &Diagram<'_>) {
    let mut worst: Option<(f64, f64)> = None;
    let mut matched = 0;
    let p1 = d.points.iter().filter(|p| p.period_multiple == Some(1));
    for p in p1.clone() {
        let Some(x) = p.samples.last().map(|y| y[0]) else { continue };
        let best = branch_at(curve, p.omega, d.n)
            .into_iter()
            .filter(|b| b.1)
            .map(|b| (b.0 - x).abs())
            .fold(f64::INFINITY, f64::min);
        if best.is_finite() {
            matched += 1;
            if worst.is_none_or(|w| best > w.1) {
                worst = Some((p.omega, best));
            }
        }
    }
    let total = p1.count();
    match worst {
        Some((w, e)) => {
            let _ = writeln!(md, "- IHBM (N = {}): a stable branch crosses {matched} of the {total} period-1 sweep points; the largest gap between its x(0) (linear between curve points) and the sample is {e:.1e}, at Omega = {w:.4}", curve.harmonics);
        }
        None => {
            let _ = writeln!(
                md,
                "- IHBM (N = {}): no stable period-1 branch at the {total} period-1 sweep points",
                curve.harmonics
            );
        }
    }
}

// ----------------------------------------------------------------- basins

/// What a basin computation found, with the IHBM orbits it is matched to.
pub struct BasinResult {
    pub basins: Basins,
    pub orbits: Vec<IhbmOrbit>,
    /// `matches[i]`: the index in `orbits` of attractor `i`.
    pub matches: Vec<Option<usize>>,
    pub coordinate: usize,
    /// Why there are no IHBM orbits to match against, when the curve failed.
    pub ihbm_note: Option<String>,
}

/// Basins at `omega` over `(q_c, q_c')` in `x` x `v` on `grid = [nx, nv]` nodes,
/// the rest of the state at the static equilibrium.
pub fn basins_at(
    model: &Model,
    omega: f64,
    x: (f64, f64),
    v: (f64, f64),
    grid: [usize; 2],
    coordinate: usize,
    harmonics: usize,
) -> Result<BasinResult, String> {
    let n = model.dof();
    let g = BasinGrid { base: static_guess(model), axes: [coordinate, n + coordinate], ranges: [x, v], nodes: grid };
    let b = basins(model, omega, &g, &BasinOptions::default()).map_err(|e| e.to_string())?;
    let (orbits, ihbm_note) = match ihbm_orbits_at(model, omega, harmonics, 1) {
        Ok(o) => (o, None),
        Err(e) => (Vec::new(), Some(format!("the IHBM curve through Omega = {omega} could not be traced ({e})"))),
    };
    let cands: Vec<(usize, f64, f64)> = orbits.iter().map(|o| (1, o.x_max, o.x_min)).collect();
    let matches = b.attractors.iter().map(|a| match_attractor(a, &cands, MATCH_TOL)).collect();
    Ok(BasinResult { basins: b, orbits, matches, coordinate, ihbm_note })
}

impl BasinResult {
    /// The `spurgear basins --json` object.
    pub fn json(&self) -> Value {
        let b = &self.basins;
        let attractors: Vec<Value> = b.attractors.iter().zip(&self.matches).map(|(a, m)| json!({"id": a.id, "period_multiple": a.period_multiple, "x_max": a.x_max, "x_min": a.x_min, "ihbm_match": m, "strobe": a.strobe, "cells": a.cells, "captured": a.captured})).collect();
        let orbits: Vec<Value> = self.orbits.iter().enumerate().map(|(i, o)| json!({"index": i, "stable": o.stable, "x_max": o.x_max, "x_min": o.x_min, "state0": o.state0, "lambda_max": o.lambda_max})).collect();
        json!({"omega": b.omega, "coordinate": self.coordinate, "x": b.grid.ranges[0], "v": b.grid.ranges[1], "grid": b.grid.nodes,
               "attractors": attractors, "cells": b.cells, "fractions": b.fractions, "not_settled_fraction": b.not_settled_fraction, "ihbm_orbits": orbits, "ihbm_note": self.ihbm_note})
    }

    fn markdown(&self, name: &str) -> String {
        let b = &self.basins;
        let [nx, nv] = b.grid.nodes;
        let mut md = format!("## {name}: basins of attraction at Omega = {} ({nx} x {nv} initial states)\n\n", b.omega);
        md.push_str(
            "| attractor | period | x_max | x_min | share of the grid | IHBM orbit |\n|---|---|---|---|---|---|\n",
        );
        for ((a, frac), m) in b.attractors.iter().zip(&b.fractions).zip(&self.matches) {
            let ihbm = m.map_or("none (not a period-1 IHBM orbit)".into(), |i| {
                format!("#{i} ({})", if self.orbits[i].stable { "stable" } else { "unstable" })
            });
            let _ = writeln!(
                md,
                "| {} | {} | {:.6} | {:.6} | {:.4} | {ihbm} |",
                a.id, a.period_multiple, a.x_max, a.x_min, frac
            );
        }
        let _ = writeln!(md, "\nDid not settle within the bound: {:.4} of the grid.", b.not_settled_fraction);
        if let Some(note) = &self.ihbm_note {
            let _ = writeln!(md, "No attractor is matched: {note}.\n");
            return md;
        }
        let stable: Vec<usize> = (0..self.orbits.len()).filter(|&i| self.orbits[i].stable).collect();
        let missing: Vec<String> =
            stable.iter().filter(|i| !self.matches.contains(&Some(**i))).map(|i| format!("#{i}")).collect();
        let _ = writeln!(
            md,
            "The IHBM curve has {} period-1 orbits at this frequency, {} stable; {}.\n",
            self.orbits.len(),
            stable.len(),
            if missing.is_empty() {
                "every stable one has a basin on this grid".to_string()
            } else {
                format!("no cell of the grid reaches {}", missing.join(", "))
            }
        );
        md
    }

    fn svg(&self, name: &str) -> Result<String, String> {
        let g = &self.basins.grid;
        let xs: Vec<f64> = (0..g.nodes[0]).map(|k| g.node(0, k)).collect();
        let vs: Vec<f64> = (0..g.nodes[1]).map(|k| g.node(1, k)).collect();
        let labels: Vec<String> = self
            .basins
            .attractors
            .iter()
            .map(|a| format!("{}: P{} x_max {:.3}", a.id, a.period_multiple, a.x_max))
            .collect();
        let (c, n) = (self.coordinate, g.base.len() / 2);
        let marks: Vec<(f64, f64, bool)> =
            self.orbits.iter().map(|o| (o.state0[c], o.state0[n + c], o.stable)).collect();
        let title = format!("{name}: basins at Omega = {}", self.basins.omega);
        let (xl, vl) = (format!("q{c}(0)"), format!("q{c}'(0)"));
        basins_svg(&Axes { title: &title, x: &xl, y: &vl }, &xs, &vs, &self.basins.cells, &labels, &marks)
    }
}

fn basins_study(
    model: &Model,
    name: &str,
    omega: f64,
    x: [f64; 2],
    v: [f64; 2],
    grid: [usize; 2],
    coordinate: usize,
    harmonics: usize,
) -> Result<StudyOutput, StudyError> {
    let r = basins_at(model, omega, (x[0], x[1]), (v[0], v[1]), grid, coordinate, harmonics).map_err(map_err(name))?;
    let mut csv = Csv::new(&["row", "column", "x", "v", "attractor"]);
    for (row, cells) in r.basins.cells.iter().enumerate() {
        for (col, id) in cells.iter().enumerate() {
            csv.row(&[
                row.to_string(),
                col.to_string(),
                f(r.basins.grid.node(0, col)),
                f(r.basins.grid.node(1, row)),
                id.to_string(),
            ]);
        }
    }
    let svg = r.svg(name).map_err(plot_err(name))?;
    let mut md = r.markdown(name);
    let _ = writeln!(
        md,
        "Files: `{name}.json`, `{name}_cells.csv` (attractor id per cell, -1 not settled), `{name}.svg`.\n"
    );
    let files = vec![
        (format!("{name}.json"), r.json().to_string().into_bytes()),
        (format!("{name}_cells.csv"), csv.into_bytes()),
        (format!("{name}.svg"), svg.into_bytes()),
    ];
    Ok(output(name, md, files))
}

// --------------------------------------------------------------- Poincare

/// The smallest period `k <= max_k` with which the whole section repeats
/// (`|p_i - p_{i-k}| <= tol (1 + |p_i|)` for every `i >= k`, max norm); the
/// section must hold at least two periods, so `2 k <= points`.
fn section_period(points: &[Vec<f64>], max_k: usize, tol: f64) -> Option<usize> {
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * (1.0 + x.abs()));
    (1..=max_k.min(points.len() / 2)).find(|&k| (k..points.len()).all(|i| close(&points[i], &points[i - k])))
}

fn poincare_study(
    model: &Model,
    name: &str,
    omega: f64,
    periods: usize,
    transient: usize,
) -> Result<StudyOutput, StudyError> {
    use gearsim::spectrum::{amplitude_spectrum, phase_portrait, poincare_section};
    let (sim, y0, n) = (gearsim::SimOptions::default(), static_guess(model), model.dof());
    let e = map_err(name);
    let section = poincare_section(model, omega, &y0, transient, periods, sim).map_err(|x| e(x.to_string()))?;
    let portrait = phase_portrait(model, omega, &y0, transient, 20, 200, sim).map_err(|x| e(x.to_string()))?;
    let spectrum = amplitude_spectrum(model, omega, &y0, transient, 64, 64, sim).map_err(|x| e(x.to_string()))?;
    let mut md = format!("## {name}: Poincare section, phase portrait and spectrum at Omega = {omega}\n\n");
    let max_k = 64.min(periods / 2);
    let shape = match section_period(&section.points, max_k, 1e-6) {
        Some(k) => format!("repeating with period {k} (to 1e-6 relative): a period-{k} response"),
        None => format!(
            "no repetition of period <= {max_k} (to 1e-6 relative): not periodic of period <= {max_k}, or not settled"
        ),
    };
    let _ = writeln!(md, "- section: {periods} stroboscopic points after {transient} periods, {shape}");
    let amp = &spectrum.coordinates[0];
    let mut lines: Vec<usize> = (1..amp.len()).collect();
    lines.sort_by(|a, b| amp[*b].total_cmp(&amp[*a]));
    let top: Vec<String> =
        lines.iter().take(5).map(|&m| format!("{:.4} Omega ({:.3e})", spectrum.frequency[m], amp[m])).collect();
    let _ = writeln!(
        md,
        "- largest spectral lines of coordinate 0 (frequency in multiples of Omega, amplitude): {}",
        top.join(", ")
    );
    let mut csv = Csv::new(&["k", "state"]);
    for (i, y) in section.points.iter().enumerate() {
        csv.row(&[i.to_string(), y.iter().map(|v| f(*v)).collect::<Vec<_>>().join(" ")]);
    }
    let mut sp = Csv::new(&["frequency_over_omega", "amplitude_q0"]);
    for (w, a) in spectrum.frequency.iter().zip(amp) {
        sp.row(&[f(*w), f(*a)]);
    }
    let dot = |label, points| Dots { label, colour: RGBColor(30, 90, 200), points, size: 2 };
    let sec: Vec<(f64, f64)> = section.points.iter().map(|y| (y[0], y[n])).collect();
    let pp: Vec<(f64, f64)> = portrait.states.iter().map(|y| (y[0], y[n])).collect();
    let ax = |t: &str| format!("{name}: {t} at Omega = {omega}");
    let (t1, t2, t3) = (ax("Poincare section"), ax("phase portrait (20 periods)"), ax("amplitude spectrum of q0"));
    let svg1 = cloud_svg(&Axes { title: &t1, x: "x(kT)", y: "v(kT)" }, &[dot("stroboscopic points", sec)], &[])
        .map_err(plot_err(name))?;
    let line = Line { label: "", colour: RGBColor(30, 90, 200), dashed: false, points: pp };
    let svg2 = cloud_svg(&Axes { title: &t2, x: "x", y: "v" }, &[], &[line]).map_err(plot_err(name))?;
    let logamp: Vec<(f64, f64)> =
        spectrum.frequency.iter().zip(amp).filter(|(_, a)| **a > 0.0).map(|(w, a)| (*w, a.log10())).collect();
    let line = Line { label: "", colour: RGBColor(30, 90, 200), dashed: false, points: logamp };
    let svg3 = cloud_svg(&Axes { title: &t3, x: "frequency / Omega", y: "log10 amplitude" }, &[], &[line])
        .map_err(plot_err(name))?;
    let _ = writeln!(md, "\nFiles: `{name}_section.csv`, `{name}_spectrum.csv`, `{name}_section.svg`, `{name}_phase.svg`, `{name}_spectrum.svg`.\n");
    let files = vec![
        (format!("{name}_section.csv"), csv.into_bytes()),
        (format!("{name}_spectrum.csv"), sp.into_bytes()),
        (format!("{name}_section.svg"), svg1.into_bytes()),
        (format!("{name}_phase.svg"), svg2.into_bytes()),
        (format!("{name}_spectrum.svg"), svg3.into_bytes()),
    ];
    Ok(output(name, md, files))
}

/// Run a beyond-periodic study (`bifurcation`, `lyapunov`, `basins`, `poincare`) on `model`.
pub fn run_study(model: &Model, harmonics: usize, study: &crate::config::Study) -> Result<StudyOutput, StudyError> {
    use crate::config::Study;
    match study {
        Study::Bifurcation { name, from, to, points, samples, transient, ihbm } => {
            let spec = BifurcationSpec {
                range: (*from, *to, *points),
                samples: *samples,
                transient: *transient,
                ihbm: *ihbm,
                harmonics,
            };
            bifurcation_study(model, name, &spec)
        }
        Study::Lyapunov { name, omegas, periods, transient } => {
            lyapunov_study(model, name, omegas, *periods, *transient)
        }
        Study::Basins { name, omega, x, v, grid, coordinate } => {
            basins_study(model, name, *omega, *x, *v, *grid, *coordinate, harmonics)
        }
        Study::Poincare { name, omega, periods, transient } => {
            poincare_study(model, name, *omega, *periods, *transient)
        }
        other => Err(map_err(other.name())("not a beyond-periodic study kind".into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chaos_model() -> Model {
        gearmodel::GearParams { mu: 0.5, f0: 0.1, ste: vec![0.2], ..gearmodel::GearParams::baseline() }.to_model()
    }

    /// The IHBM branch's stroboscopic point equals the RK45 steady state's at a
    /// period-1 frequency of the chaos set (single-sided orbit at 0.7, RK45
    /// `x(0) = 1.40573017`), and the orbits found at 0.7 include it, stable.
    #[test]
    fn ihbm_stroboscopic_point_is_the_rk45_one() {
        let model = chaos_model();
        let so = gearsim::SteadyOptions { tol: 1e-10, ..Default::default() };
        let st = gearsim::steady_state_model(&model, 0.7, &static_guess(&model), &so).unwrap();
        let co = CurveOptions { harmonics: 11, ..Default::default() };
        let c = trace_model(&model, ModelParam::Omega, f64::NAN, 0.3, 0.9, None, &co).unwrap();
        let xs = branch_at(&c, 0.7, 1);
        let best = xs.iter().filter(|x| x.1).map(|x| (x.0 - st.y[0]).abs()).fold(f64::INFINITY, f64::min);
        assert!(best < 1e-2, "branch x(0) {xs:?} vs RK45 {}", st.y[0]);
        let orbits = ihbm_orbits_at(&model, 0.7, 32, 1).unwrap();
        let near = orbits.iter().find(|o| (o.state0[0] - st.y[0]).abs() < 1e-4 && (o.state0[1] - st.y[1]).abs() < 1e-4);
        assert!(near.is_some_and(|o| o.stable), "{orbits:?} vs {:?}", st.y);
    }
}
