//! The studies of a config whose model is not the spur pair: the same study
//! kinds on the generic solvers (`ihbm::mdof*` for harmonic balance,
//! `gearsim::model_*` for the time domain), with results per element.
//!
//! Every finding stated in a report is computed from the study's own data.

use crate::config::{GenericModel, Study, Validated};
use crate::output::{f, Csv};
use crate::studies::{StudyError, StudyOutput};
use gearmodel::{Model, ModelParam};
use gearsim::model_periodic::{shoot_model, steady_state_model};
use gearsim::{ShootingOptions, SimOptions, SteadyOptions};
use ihbm::frc::CurveOptions;
use ihbm::mdof::{solve_model, ElementRegime, ModelPoint, ModelSolveOptions};
use ihbm::mdof_frc::{trace_model, ModelCurve, ModelCurvePoint};
use ihbm::mdof_pd::switch_model_at_period_doubling;
use std::fmt::Write as _;

use crate::generic_map::map_study;
pub use crate::generic_map::{map_row, MapRow};

fn solve_opts(v: &Validated, harmonics: Option<usize>) -> ModelSolveOptions {
    let s = &v.solve;
    ModelSolveOptions {
        harmonics: harmonics.unwrap_or(s.harmonics),
        nu: s.nu,
        assembly: s.assembly,
        newton: s.newton,
        monodromy: s.monodromy,
    }
}

pub(crate) fn curve_opts(v: &Validated, harmonics: Option<usize>) -> CurveOptions {
    CurveOptions {
        harmonics: harmonics.unwrap_or(v.solve.harmonics),
        nu: v.solve.nu,
        amplitude_limit: v.config.solver.amplitude_limit,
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

/// Column headers per element: `NAME_u_max, NAME_u_min, NAME_regime`.
fn element_headers(model: &Model) -> Vec<String> {
    model.elements.iter().flat_map(|e| ["u_max", "u_min", "regime"].map(|c| format!("{}_{c}", e.name))).collect()
}

fn curve_csv(model: &Model, branches: &[ModelCurve], pname: &str) -> Vec<u8> {
    // a frequency curve has one frequency column, a parameter curve the parameter and the frequency
    let in_omega = pname == "omega";
    let mut head: Vec<String> = vec!["branch".into(), "nu".into()];
    if !in_omega {
        head.push(pname.into());
    }
    head.extend(["omega".to_string(), "stable".into(), "spectral_radius".into()]);
    head.extend(element_headers(model));
    let refs: Vec<&str> = head.iter().map(String::as_str).collect();
    let mut csv = Csv::new(&refs);
    for (b, c, p) in branches.iter().enumerate().flat_map(|(b, c)| c.points.iter().map(move |p| (b, c, p))) {
        let rho = p.multipliers.first().map_or(f64::NAN, |m| m.0.hypot(m.1));
        let mut row = vec![b.to_string(), c.nu.to_string()];
        if !in_omega {
            row.push(f(p.lambda));
        }
        row.extend([f(p.omega), p.stable.to_string(), f(rho)]);
        for e in &p.elements {
            row.extend([f(e.u_max), f(e.u_min), e.regime.as_str().to_string()]);
        }
        csv.row(&row);
    }
    csv.into_bytes()
}

fn events_csv(branches: &[ModelCurve], pname: &str) -> Vec<u8> {
    let mut csv = Csv::new(&["branch", "nu", "kind", "element", "detail", pname, "omega"]);
    for (b, c, e) in branches.iter().enumerate().flat_map(|(b, c)| c.events.iter().map(move |e| (b, c, e))) {
        csv.row(&[
            b.to_string(),
            c.nu.to_string(),
            e.kind.as_str().into(),
            e.element.clone().unwrap_or_default(),
            e.detail.clone(),
            f(e.point.lambda),
            f(e.point.omega),
        ]);
    }
    csv.into_bytes()
}

/// Maximal runs of stable points where `pred` holds, as `(from, to)` in lambda.
fn stable_ranges(points: &[ModelCurvePoint], pred: impl Fn(&ModelCurvePoint) -> bool) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut open: Option<(f64, f64)> = None;
    for p in points {
        if p.stable && pred(p) {
            open = Some(match open {
                Some((a, _)) => (a, p.lambda),
                None => (p.lambda, p.lambda),
            });
        } else if let Some(r) = open.take() {
            out.push(r);
        }
    }
    out.extend(open);
    out
}

/// Ranges sorted and merged where they overlap (a branch through folds visits a range more than once).
fn fmt_ranges(r: &[(f64, f64)]) -> String {
    let mut v: Vec<(f64, f64)> = r.iter().map(|&(a, b)| (a.min(b), a.max(b))).collect();
    v.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut merged: Vec<(f64, f64)> = Vec::new();
    for (a, b) in v {
        match merged.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => merged.push((a, b)),
        }
    }
    merged.iter().map(|(a, b)| format!("{a:.4} .. {b:.4}")).collect::<Vec<_>>().join(", ")
}

/// Per element: where the stable responses lose contact, from the curve's points.
fn md_contact_findings(md: &mut String, model: &Model, branches: &[ModelCurve], pname: &str) {
    for (k, e) in model.elements.iter().enumerate() {
        if !e.has_gap() {
            continue;
        }
        let lost: Vec<(f64, f64)> = branches
            .iter()
            .flat_map(|c| {
                stable_ranges(&c.points, |p| {
                    !matches!(p.elements[k].regime, ElementRegime::NoContactLoss | ElementRegime::NoContact)
                })
            })
            .collect();
        let double: Vec<(f64, f64)> = branches
            .iter()
            .flat_map(|c| stable_ranges(&c.points, |p| p.elements[k].regime == ElementRegime::DoubleSided))
            .collect();
        if lost.is_empty() {
            let _ = writeln!(md, "- `{}`: no stable response on this curve loses contact.", e.name);
        } else {
            let _ = write!(md, "- `{}`: stable responses lose contact for {pname} in {}", e.name, fmt_ranges(&lost));
            if double.is_empty() {
                let _ = writeln!(md, "; never double-sided (no back-side impacts on the stable branch).");
            } else {
                let _ = writeln!(md, "; double-sided (back-side impacts) in {}.", fmt_ranges(&double));
            }
        }
    }
    let all: Vec<&ModelCurvePoint> = branches.iter().flat_map(|c| c.points.iter()).collect();
    let unstable = all.iter().filter(|p| !p.stable).count();
    let _ = writeln!(md, "- {} of {} points are unstable.\n", unstable, all.len());
}

fn md_events(md: &mut String, branches: &[ModelCurve], pname: &str) {
    if branches.iter().all(|c| c.events.is_empty()) {
        md.push_str("No fold, period-doubling, Neimark-Sacker or grazing event on this curve.\n\n");
        return;
    }
    let _ = writeln!(md, "| branch | nu | event | element | detail | {pname} |\n|---|---|---|---|---|---|");
    for (b, c) in branches.iter().enumerate() {
        for e in &c.events {
            let el = e.element.as_deref().unwrap_or("");
            let (kind, detail, at) = (e.kind.as_str(), &e.detail, f(e.point.lambda));
            let _ = writeln!(md, "| {b} | {} | {kind} | {el} | {detail} | {at} |", c.nu);
        }
    }
    md.push('\n');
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
/// padded to `harmonics`.
fn continued_guess(model: &Model, omega: f64, harmonics: usize, nu: usize) -> Option<Vec<f64>> {
    let co = CurveOptions { harmonics: 11, nu, ..Default::default() };
    let c = trace_model(model, ModelParam::Omega, f64::NAN, 0.25 * omega, omega, None, &co).ok()?;
    let near = c.points.iter().min_by(|a, b| (a.omega - omega).abs().total_cmp(&(b.omega - omega).abs()))?;
    ((near.omega - omega).abs() < 0.02 * omega).then(|| resize_coeffs(&near.coeffs, model.dof(), 11, harmonics))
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

fn point_study(v: &Validated, g: &GenericModel, name: &str, omegas: &[f64]) -> Result<StudyOutput, StudyError> {
    let opts = solve_opts(v, None);
    let mut md = format!("## {name}: IHBM periodic solutions of the {} model (N = {})\n\n", g.kind, opts.harmonics);
    let mut head = vec!["omega".to_string(), "stable".into(), "spectral_radius".into(), "iterations".into()];
    head.extend(element_headers(&g.model));
    let refs: Vec<&str> = head.iter().map(String::as_str).collect();
    let mut csv = Csv::new(&refs);
    md.push_str("| Omega | stable | max abs multiplier | elements (u_min .. u_max, regime) |\n|---|---|---|---|\n");
    let (mut files, mut plots) = (Vec::new(), String::new());
    for &w in omegas {
        let p = orbit_at(&g.model, w, &opts).map_err(|source| StudyError::Solve {
            study: name.into(),
            omega: w,
            source,
        })?;
        let els: Vec<String> = p
            .elements
            .iter()
            .map(|e| format!("{}: {:.6} .. {:.6} {}", e.name, e.u_min, e.u_max, e.regime.as_str()))
            .collect();
        let _ = writeln!(md, "| {w} | {} | {:.6} | {} |", p.floquet.stable, p.floquet.spectral_radius, els.join("; "));
        let mut row =
            vec![f(w), p.floquet.stable.to_string(), f(p.floquet.spectral_radius), p.report.iterations.to_string()];
        for e in &p.elements {
            row.extend([f(e.u_max), f(e.u_min), e.regime.as_str().to_string()]);
        }
        csv.row(&row);
        let fname = format!("{name}_point{}.svg", files.len());
        let title = format!("{name}: Omega = {w} (IHBM N = {} vs RK45), every coordinate", opts.harmonics);
        let (svg, dev) =
            orbit_plot(&g.model, &p, &title).map_err(|message| StudyError::Plot { study: name.into(), message })?;
        let _ = writeln!(plots, "- Omega = {w}: largest |q_IHBM - q_RK45| over one period (RK45 from the IHBM state at t = 0): {dev:.1e}\n\n![{fname}]({fname})\n");
        files.push((fname, svg.into_bytes()));
    }
    md.push('\n');
    md.push_str(&plots);
    md.push('\n');
    files.insert(0, (format!("{name}.csv"), csv.into_bytes()));
    Ok(output(name, md, files, None))
}

/// The IHBM series of every coordinate of `p` over one orbit period against
/// RK45 started from the series' state at `t = 0` (sampled at the same 121
/// times), and the largest coordinate difference between the two.
fn orbit_plot(model: &Model, p: &ModelPoint, title: &str) -> Result<(String, f64), String> {
    let n = model.dof();
    let w = p.omega / p.nu as f64;
    let period = std::f64::consts::TAU / w;
    // the last sample exactly at the period (the run's end, not an ulp beyond it)
    let times: Vec<f64> = (0..=120).map(|k| (period * k as f64 / 120.0).min(period)).collect();
    let ihbm: Vec<crate::plot::Trace> = (0..n)
        .map(|i| {
            let a = p.coordinate(i);
            let h = p.harmonics;
            times
                .iter()
                .map(|&t| {
                    let (mut q, mut v) = (a[0], 0.0);
                    for k in 1..=h {
                        let (sn, cs) = (k as f64 * w * t).sin_cos();
                        q += a[k] * cs + a[h + k] * sn;
                        v += k as f64 * w * (a[h + k] * cs - a[k] * sn);
                    }
                    (t, q, v)
                })
                .collect()
        })
        .collect();
    let y0 = state_at_zero(&p.coeffs, n, p.harmonics, p.omega, p.nu);
    let ode = gearsim::ModelOde::new(model.clone(), p.omega).map_err(|e| e.to_string())?;
    let mut sim = gearsim::ModelSim::new(ode, SimOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() });
    let (_, states) = sim.run_sampled(0.0, &y0, period, f64::INFINITY, &times).map_err(|e| e.to_string())?;
    let rk45: Vec<crate::plot::Trace> =
        (0..n).map(|i| times.iter().zip(&states).map(|(t, y)| (*t, y[i], y[n + i])).collect()).collect();
    let dev =
        ihbm.iter().zip(&rk45).flat_map(|(a, b)| a.iter().zip(b)).map(|(x, y)| (x.1 - y.1).abs()).fold(0.0, f64::max);
    Ok((crate::plot::orbit_svg(title, &ihbm, &rk45)?, dev))
}

pub(crate) fn output(name: &str, markdown: String, files: Vec<(String, Vec<u8>)>, passed: Option<bool>) -> StudyOutput {
    StudyOutput { name: name.into(), markdown, files, passed, checkpoint: None }
}

fn curve_study(
    v: &Validated,
    g: &GenericModel,
    name: &str,
    parameter: ModelParam,
    omega: f64,
    range: (f64, f64),
    harmonics: Option<usize>,
    sweep_points: usize,
    worst_stable: bool,
) -> Result<StudyOutput, StudyError> {
    let co = curve_opts(v, harmonics);
    let mut start_note = String::new();
    // a parameter curve starts on the response continued in frequency up to its
    // Omega, or with `worst_stable` on the stable orbit of largest u_max of element 0
    let guess = if parameter == ModelParam::Omega {
        None
    } else {
        let mut start = g.model.clone();
        start.set(parameter, range.0);
        if worst_stable {
            let orbits = crate::beyond::ihbm_orbits_at(&start, omega, co.harmonics, co.nu)
                .map_err(|source| StudyError::Continuation { study: name.into(), source })?;
            let worst = orbits.into_iter().filter(|o| o.stable).max_by(|a, b| a.x_max.total_cmp(&b.x_max));
            let Some(w) = worst else {
                return Err(StudyError::Compute {
                    study: name.into(),
                    message: format!("start = \"worst_stable\": no stable period-1 orbit at Omega = {omega}"),
                });
            };
            let el = &g.model.elements[0].name;
            start_note =
                format!("Started on the stable orbit of largest {el} u_max = {:.6} at Omega = {omega}.\n\n", w.x_max);
            Some(w.coeffs)
        } else {
            continued_guess(&start, omega, co.harmonics, co.nu)
        }
    };
    let trace = |from: f64, to: f64, guess: Option<&[f64]>| {
        trace_model(&g.model, parameter, omega, from, to, guess, &co)
            .map_err(|source| StudyError::Continuation { study: name.into(), source })
    };
    let first = trace(range.0, range.1, guess.as_deref())?;
    let mut branches = vec![first];
    // a branch that turns back at a fold and leaves through its start does not
    // cover the range: a second branch is traced from the other end
    let reached = branches[0].points.iter().map(|p| (p.lambda - range.0).abs()).fold(0.0, f64::max);
    if reached < 0.999 * (range.1 - range.0).abs() {
        let guess2 = if parameter == ModelParam::Omega {
            None
        } else {
            let mut end = g.model.clone();
            end.set(parameter, range.1);
            continued_guess(&end, omega, co.harmonics, co.nu)
        };
        if let Ok(second) = trace(range.1, range.0, guess2.as_deref()) {
            branches.push(second);
        }
    }
    let pname = parameter.name(&g.model);
    let counts: Vec<String> =
        branches.iter().map(|c| format!("{} points, stop {:?}", c.points.len(), c.stop)).collect();
    let mut md = format!(
        "## {name}: {} model, continuation in {pname} from {} to {} (N = {}; {} branch(es): {})\n\n",
        g.kind,
        range.0,
        range.1,
        co.harmonics,
        branches.len(),
        counts.join("; ")
    );
    if branches.len() > 1 {
        md.push_str("The branch from the start turns back at a fold; branch 1 is traced from the other end.\n\n");
    }
    if parameter != ModelParam::Omega {
        let _ = writeln!(md, "At Omega = {omega}.\n");
    }
    md.push_str(&start_note);
    if parameter == ModelParam::Omega {
        let period2 = period2_branches(&g.model, &branches, range, &co, &mut md);
        branches.extend(period2);
    }
    md_contact_findings(&mut md, &g.model, &branches, &pname);
    md_events(&mut md, &branches, &pname);
    let mut files = vec![
        (format!("{name}.csv"), curve_csv(&g.model, &branches, &pname)),
        (format!("{name}_events.csv"), events_csv(&branches, &pname)),
    ];
    let sweep = if sweep_points > 0 && parameter == ModelParam::Omega {
        let up = linspace(range.0.min(range.1), range.0.max(range.1), sweep_points);
        let down: Vec<f64> = up.iter().rev().copied().collect();
        let (su, sd) = rayon::join(|| sweep_model(&g.model, &up), || sweep_model(&g.model, &down));
        files.push((format!("{name}_sweep.csv"), sweep_csv(&g.model, &su, &sd)));
        let _ = writeln!(md, "RK45 sweep up and down over {sweep_points} frequencies drawn over the curve.\n");
        Some((su, sd))
    } else {
        None
    };
    let title = format!("{name}: element deflections against {pname}");
    let svg = crate::plot::elements_svg(
        &g.model,
        &branches,
        sweep.as_ref().map(|(u, d)| (u.as_slice(), d.as_slice())),
        &title,
        &pname,
    )
    .map_err(|message| StudyError::Plot { study: name.into(), message })?;
    files.push((format!("{name}.svg"), svg.into_bytes()));
    files.push((format!("{name}.json"), crate::studies::json(&branches)));
    Ok(output(name, md, files, None))
}

/// Period-doubling points switched per frequency curve at most, and points
/// per period-2 branch at most (each is a continuation with twice the
/// harmonics; near grazing a period-2 branch can crawl in tiny steps).
const MAX_PERIOD2: usize = 3;
const MAX_PERIOD2_POINTS: usize = 1000;

/// Does the traced period-2 branch `c` pass through the period-1 orbit of the
/// period doubling `pd`? Between two consecutive points that bracket its
/// frequency, the element extrema interpolated linearly to it agree with the
/// orbit's to 1e-2 (relative to max(|u|, 1)). A period-2 branch born at one
/// period doubling often ends at another.
fn passes_through(c: &ModelCurve, pd: &ihbm::mdof_frc::ModelCurveEvent) -> bool {
    let w = pd.point.omega;
    let near = |a: f64, want: f64| (a - want).abs() < 1e-2 * want.abs().max(1.0);
    // a branch that came back to the period-1 branch ends next to the period
    // doubling it came back at (on the side of the period-2 orbits, so no two of
    // its points bracket that frequency)
    let rejoins_here = c.stop == ihbm::StopReason::Rejoined
        && c.points.last().is_some_and(|p| {
            near(p.omega, w)
                && p.elements
                    .iter()
                    .zip(&pd.point.elements)
                    .all(|(a, o)| near(a.u_max, o.u_max) && near(a.u_min, o.u_min))
        });
    rejoins_here
        || c.points.windows(2).any(|s| {
            let (p, q) = (&s[0], &s[1]);
            if (p.omega - w) * (q.omega - w) > 0.0 || p.omega == q.omega {
                return false;
            }
            let t = (w - p.omega) / (q.omega - p.omega);
            let near = |a: f64, b: f64, want: f64| (a + t * (b - a) - want).abs() < 1e-2 * want.abs().max(1.0);
            p.elements
                .iter()
                .zip(&q.elements)
                .zip(&pd.point.elements)
                .all(|((a, b), o)| near(a.u_max, b.u_max, o.u_max) && near(a.u_min, b.u_min, o.u_min))
        })
}

/// The period-`2 nu` branches switched at the period doublings of the
/// frequency curves `branches` inside `range` (the same point on two curves
/// once, a point on an already traced period-2 branch not again, at most
/// [`MAX_PERIOD2`]), each traced over the range; the report says what was done.
fn period2_branches(
    model: &Model,
    branches: &[ModelCurve],
    range: (f64, f64),
    co: &CurveOptions,
    md: &mut String,
) -> Vec<ModelCurve> {
    use ihbm::mdof_frc::ModelEventKind;
    let (lo, hi) = (range.0.min(range.1), range.0.max(range.1));
    let mut pds: Vec<(&ModelCurve, &ihbm::mdof_frc::ModelCurveEvent)> = Vec::new();
    for c in branches {
        for e in c.events.iter().filter(|e| e.kind == ModelEventKind::PeriodDoubling) {
            let inside = (lo..=hi).contains(&e.point.omega);
            if inside && !pds.iter().any(|(_, p)| (p.point.omega - e.point.omega).abs() < 1e-9) {
                pds.push((c, e));
            }
        }
    }
    if pds.is_empty() {
        return Vec::new();
    }
    let mut out: Vec<ModelCurve> = Vec::new();
    let mut lines = Vec::new();
    for (c, pd) in &pds {
        let at = pd.point.omega;
        if let Some(k) = out.iter().position(|b| passes_through(b, pd)) {
            lines.push(format!("- Omega = {at:.6}: on the period-{} branch already traced from an earlier period doubling (branch {}), not switched again.", out[k].nu, branches.len() + k));
            continue;
        }
        if out.len() == MAX_PERIOD2 {
            lines.push(format!("- Omega = {at:.6}: not switched (at most {MAX_PERIOD2} per curve)."));
            continue;
        }
        let mut co2 = *co;
        co2.continuation.max_points = co2.continuation.max_points.min(MAX_PERIOD2_POINTS);
        match switch_model_at_period_doubling(model, ModelParam::Omega, f64::NAN, pd, c.nu, lo, hi, &co2) {
            Ok(b) => {
                let stable = b.points.iter().filter(|p| p.stable).count();
                // runs of a single stable point are left out of the ranges
                let runs: Vec<(f64, f64)> =
                    stable_ranges(&b.points, |_| true).into_iter().filter(|r| r.0 != r.1).collect();
                let ranges = fmt_ranges(&runs);
                let (wmin, wmax) = b
                    .points
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, z), p| (a.min(p.omega), z.max(p.omega)));
                let stable_text = match (stable, runs.is_empty()) {
                    (0, _) => "no stable point".to_string(),
                    (k, true) => format!("{k} isolated stable points"),
                    (k, false) => format!("{k} stable points, stable for Omega in {ranges}"),
                };
                lines.push(format!(
                    "- Omega = {at:.6}: period-{} branch {} ({} points over Omega {wmin:.4} .. {wmax:.4}, {stable_text}; {} events; stop {:?}).",
                    b.nu,
                    branches.len() + out.len(),
                    b.points.len(),
                    b.events.len(),
                    b.stop
                ));
                out.push(b);
            }
            Err(e) => lines.push(format!("- Omega = {at:.6}: branch switching failed: {e}.")),
        }
    }
    let _ = writeln!(md, "Branch switching at the {} period doubling(s) in range (multiplier -1; branches of order 2 nu with 2N harmonics, marked `nu` in the CSV files):\n", pds.len());
    for l in lines {
        let _ = writeln!(md, "{l}");
    }
    md.push('\n');
    out
}

fn sweep_csv(model: &Model, up: &[(f64, Vec<f64>, Vec<f64>)], down: &[(f64, Vec<f64>, Vec<f64>)]) -> Vec<u8> {
    let mut head = vec!["direction".to_string(), "omega".into()];
    head.extend(model.elements.iter().flat_map(|e| [format!("{}_u_max", e.name), format!("{}_u_min", e.name)]));
    let refs: Vec<&str> = head.iter().map(String::as_str).collect();
    let mut csv = Csv::new(&refs);
    for (dir, pts) in [("up", up), ("down", down)] {
        for (w, mx, mn) in pts {
            let mut row = vec![dir.to_string(), f(*w)];
            for (a, b) in mx.iter().zip(mn) {
                row.extend([f(*a), f(*b)]);
            }
            csv.row(&row);
        }
    }
    csv.into_bytes()
}

/// IHBM against RK45 shooting per element; passes when every relative error is within `rel_error`.
fn validate_study(
    v: &Validated,
    g: &GenericModel,
    name: &str,
    omegas: &[f64],
    rel_error: f64,
    harmonics: Option<usize>,
) -> Result<StudyOutput, StudyError> {
    let opts = solve_opts(v, harmonics);
    let n = g.model.dof();
    let so = ShootingOptions {
        sim: SimOptions { rtol: 1e-12, atol: 1e-14, ..Default::default() },
        tol: 1e-11,
        ..Default::default()
    };
    let mut md = format!(
        "## {name}: IHBM (N = {}) against RK45 shooting, {} model, bound {rel_error:e}\n\n| Omega | element | IHBM u_max | RK45 u_max | IHBM u_min | RK45 u_min | max rel. error |\n|---|---|---|---|---|---|---|\n",
        opts.harmonics, g.kind
    );
    let mut csv = Csv::new(&["omega", "element", "ihbm_u_max", "rk45_u_max", "ihbm_u_min", "rk45_u_min", "rel_error"]);
    let mut worst: f64 = 0.0;
    for &w in omegas {
        let hb: ModelPoint = orbit_at(&g.model, w, &opts).map_err(|source| StudyError::Solve {
            study: name.into(),
            omega: w,
            source,
        })?;
        let y0 = state_at_zero(&hb.coeffs, n, opts.harmonics, w, opts.nu);
        let orbit = shoot_model(&g.model, w, opts.nu, &y0, &so)
            .map_err(|source| StudyError::ModelSimulation { study: name.into(), source })?;
        for (k, e) in hb.elements.iter().enumerate() {
            let scale = e.u_max.abs().max(e.u_min.abs()).max(1.0);
            let err = ((e.u_max - orbit.u_max[k]).abs()).max((e.u_min - orbit.u_min[k]).abs()) / scale;
            worst = worst.max(err);
            let _ = writeln!(
                md,
                "| {w} | {} | {:.10} | {:.10} | {:.10} | {:.10} | {err:.2e} |",
                e.name, e.u_max, orbit.u_max[k], e.u_min, orbit.u_min[k]
            );
            csv.row(&[f(w), e.name.clone(), f(e.u_max), f(orbit.u_max[k]), f(e.u_min), f(orbit.u_min[k]), f(err)]);
        }
    }
    let ok = worst <= rel_error;
    let _ = writeln!(
        md,
        "\nLargest relative error {worst:.2e} (relative to max(|u|, 1)): {}.\n",
        if ok { "within the bound" } else { "**the bound fails**" }
    );
    Ok(output(name, md, vec![(format!("{name}.csv"), csv.into_bytes())], Some(ok)))
}

fn sweep_study(g: &GenericModel, name: &str, from: f64, to: f64, points: usize) -> Result<StudyOutput, StudyError> {
    let up = linspace(from.min(to), from.max(to), points);
    let down: Vec<f64> = up.iter().rev().copied().collect();
    let (su, sd) = rayon::join(|| sweep_model(&g.model, &up), || sweep_model(&g.model, &down));
    let differ = su
        .iter()
        .zip(sd.iter().rev())
        .filter(|(a, b)| a.1.iter().zip(&b.1).any(|(x, y)| (x - y).abs() > 1e-3 * x.abs().max(1.0)))
        .count();
    let md = format!(
        "## {name}: RK45 sweep up and down, {} model, {points} frequencies\n\nThe two directions end on different responses at {differ} of {points} frequencies (coexisting attractors, hysteresis).\n\n",
        g.kind
    );
    Ok(output(name, md, vec![(format!("{name}.csv"), sweep_csv(&g.model, &su, &sd))], None))
}

/// Run one study of a generic model.
pub fn run_study(v: &Validated, g: &GenericModel, study: &Study) -> Result<StudyOutput, StudyError> {
    match study {
        Study::Point { name, omegas } => point_study(v, g, name, omegas),
        Study::Frc { name, from, to, sweep_points, harmonics } => {
            curve_study(v, g, name, ModelParam::Omega, f64::NAN, (*from, *to), *harmonics, *sweep_points, false)
        }
        Study::Param { name, parameter, omega, from, to, start } => {
            let par = ModelParam::parse(parameter, &g.model)
                .map_err(|e| StudyError::Map { study: name.clone(), message: e.to_string() })?;
            curve_study(v, g, name, par, *omega, (*from, *to), None, 0, *start == crate::config::Start::WorstStable)
        }
        Study::Sweep { name, from, to, points } => sweep_study(g, name, *from, *to, *points),
        Study::Validate { name, omegas, rel_error, harmonics, .. } => {
            validate_study(v, g, name, omegas, *rel_error, *harmonics)
        }
        Study::Map { name, parameter, from, to, rows, omega_from, omega_to, columns } => {
            map_study(v, g, name, parameter, (*from, *to, *rows), (*omega_from, *omega_to, *columns))
        }
        Study::Bifurcation { .. } | Study::Lyapunov { .. } | Study::Basins { .. } | Study::Poincare { .. } => {
            crate::beyond::run_study(&g.model, v.solve.harmonics, study)
        }
    }
}
