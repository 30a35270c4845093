//! Running the studies of a config: each produces a report section, files and
//! (for validation studies) a pass/fail verdict.

use crate::checkpoint::Checkpoint;
use crate::config::{parse_parameter, Study, Validated};
use crate::output::{f, Csv};
use crate::plot::{curve_svg, SweepOverlay};
use gearsim::periodic::{shoot, steady_state, ShootingOptions, SteadyOptions};
use gearsim::sweep::sweep_from;
use ihbm::{trace, Curve, CurveOptions, GearParams, Parameter, PointResult, SolveOptions};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum StudyError {
    #[error("study `{study}`: IHBM solve at Omega = {omega} failed: {source}")]
    Solve { study: String, omega: f64, source: ihbm::SolveError },
    #[error("study `{study}`: continuation failed: {source}")]
    Continuation { study: String, source: ihbm::continuation::ContinuationError },
    #[error("study `{study}`: time integration failed: {source}")]
    Simulation { study: String, source: gearsim::PeriodicError },
    #[error("study `{study}`: time integration failed: {source}")]
    ModelSimulation { study: String, source: gearsim::ModelPeriodicError },
    #[error("study `{study}`: map failed: {message}")]
    Map { study: String, message: String },
    #[error("study `{study}`: {message}")]
    Compute { study: String, message: String },
    #[error("study `{study}`: plot failed: {message}")]
    Plot { study: String, message: String },
    #[error("study `{study}`: {source}")]
    Checkpoint { study: String, source: crate::checkpoint::CheckpointError },
}

/// What one study produced.
pub struct StudyOutput {
    pub name: String,
    pub markdown: String,
    /// `(file name, contents)` relative to the output directory.
    pub files: Vec<(String, Vec<u8>)>,
    /// `Some(false)` when a validation bound failed.
    pub passed: Option<bool>,
    /// The study's checkpoint, to be removed once `files` are written.
    pub checkpoint: Option<Checkpoint>,
}

/// Where studies keep checkpoints and draw progress.
pub struct RunContext {
    /// Output directory (checkpoints go to `<out>/.checkpoint/<study>`); `None`: no checkpoints.
    pub out: Option<std::path::PathBuf>,
    /// Reuse the checkpoints of an interrupted run.
    pub resume: bool,
    pub progress: indicatif::MultiProgress,
}

impl Default for RunContext {
    fn default() -> Self {
        RunContext {
            out: None,
            resume: false,
            progress: indicatif::MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::hidden()),
        }
    }
}

/// Points between two checkpoints of a frequency-response continuation.
const CURVE_PROGRESS_EVERY: usize = 20;

/// `f()`, or its result stored as `unit` in the checkpoint by an interrupted run.
fn cached<T: Serialize + DeserializeOwned>(
    ck: Option<&Checkpoint>,
    study: &str,
    unit: &str,
    f: impl FnOnce() -> Result<T, StudyError>,
) -> Result<T, StudyError> {
    if let Some(v) = ck.and_then(|c| c.load(unit)) {
        return Ok(v);
    }
    let v = f()?;
    if let Some(c) = ck {
        c.store(unit, &v).map_err(|source| StudyError::Checkpoint { study: study.into(), source })?;
    }
    Ok(v)
}

pub(crate) fn json<T: Serialize>(v: &T) -> Vec<u8> {
    let mut s = serde_json::to_vec_pretty(v).expect("serialisable results");
    s.push(b'\n');
    s
}

/// Solve at each listed frequency from the linear guess (independent points;
/// curves through folds are the `frc` study's job).
fn solve_list(
    study: &str,
    p: &GearParams,
    omegas: &[f64],
    opts: &SolveOptions,
) -> Result<Vec<PointResult>, StudyError> {
    let mut out: Vec<PointResult> = Vec::with_capacity(omegas.len());
    for &w in omegas {
        let r = ihbm::solve_point(p, w, opts).map_err(|source| StudyError::Solve {
            study: study.into(),
            omega: w,
            source,
        })?;
        out.push(r);
    }
    Ok(out)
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

fn curve_files(
    name: &str,
    curve: &Curve,
    extra: &[&Curve],
    b: f64,
    xlabel: &str,
    overlay: Option<SweepOverlay<'_>>,
) -> Result<Vec<(String, Vec<u8>)>, StudyError> {
    let mut pts = Csv::new(&[
        "lambda",
        "omega",
        "x_max",
        "x_min",
        "a0",
        "half_peak_to_peak",
        "stable",
        "regime",
        "mult1_re",
        "mult1_im",
        "mult2_re",
        "mult2_im",
    ]);
    for p in &curve.points {
        pts.row(&[
            f(p.lambda),
            f(p.omega),
            f(p.x_max),
            f(p.x_min),
            f(p.a0),
            f(p.half_peak_to_peak),
            p.stable.to_string(),
            p.regime.as_str().into(),
            f(p.multipliers[0].0),
            f(p.multipliers[0].1),
            f(p.multipliers[1].0),
            f(p.multipliers[1].1),
        ]);
    }
    let mut ev = Csv::new(&["kind", "detail", "lambda", "omega", "x_max", "x_min"]);
    for e in &curve.events {
        ev.row(&[kind_name(e.kind).into(), e.detail.clone(), f(e.lambda), f(e.omega), f(e.x_max), f(e.x_min)]);
    }
    let svg = curve_svg(curve, extra, b, name, xlabel, overlay)
        .map_err(|message| StudyError::Plot { study: name.into(), message })?;
    let all: Vec<&Curve> = std::iter::once(curve).chain(extra.iter().copied()).collect();
    Ok(vec![
        (format!("{name}_branches.csv"), branches_csv(&all)),
        (format!("{name}_points.csv"), pts.into_bytes()),
        (format!("{name}_events.csv"), ev.into_bytes()),
        (format!("{name}.json"), json(curve)),
        (format!("{name}.svg"), svg.into_bytes()),
    ])
}

fn kind_name(k: ihbm::EventKind) -> &'static str {
    match k {
        ihbm::EventKind::Fold => "fold",
        ihbm::EventKind::PeriodDoubling => "period_doubling",
        ihbm::EventKind::Grazing => "grazing",
    }
}

/// Why a branch ended, in words.
pub fn stop_sentence(curve: &Curve) -> String {
    use ihbm::StopReason as S;
    match curve.stop {
        S::RangeEnd => "it reached the end of the range".into(),
        S::NormLimit => format!(
            "**cut at the amplitude limit** max|a| = {} (the branch goes on beyond it; raise `[solver] amplitude_limit` to follow it)",
            curve.norm_limit
        ),
        S::StepBelowMinimum => "the step fell below its minimum (a point the corrector cannot pass)".into(),
        S::PointLimit => "the point limit was reached".into(),
    }
}

/// One row per branch: why it stopped and where.
fn branches_csv(curves: &[&Curve]) -> Vec<u8> {
    let mut csv = Csv::new(&["branch", "nu", "points", "stop", "norm_limit", "last_omega", "last_x_max", "last_x_min"]);
    for (i, c) in curves.iter().enumerate() {
        let last = c.points.last();
        csv.row(&[
            i.to_string(),
            c.nu.to_string(),
            c.points.len().to_string(),
            crate::map::stop_name(c.stop).into(),
            f(c.norm_limit),
            last.map_or(String::new(), |p| f(p.omega)),
            last.map_or(String::new(), |p| f(p.x_max)),
            last.map_or(String::new(), |p| f(p.x_min)),
        ]);
    }
    csv.into_bytes()
}

fn md_events(md: &mut String, curve: &Curve, pname: &str) {
    let _ = writeln!(
        md,
        "{} points, {} unstable; the branch ended because {}.\n",
        curve.points.len(),
        curve.points.iter().filter(|p| !p.stable).count(),
        stop_sentence(curve)
    );
    md.push_str(&format!("| event | detail | {pname} | x_max | x_min |\n|---|---|---|---|---|\n"));
    for e in &curve.events {
        let _ = writeln!(md, "| {:?} | {} | {:.10} | {:.6} | {:.6} |", e.kind, e.detail, e.lambda, e.x_max, e.x_min);
    }
    md.push('\n');
}

/// Continuation options carrying the solver's N, nu, monodromy settings and amplitude limit.
fn curve_options(v: &Validated) -> CurveOptions {
    let opts = &v.solve;
    CurveOptions {
        harmonics: opts.harmonics,
        nu: opts.nu,
        monodromy: opts.monodromy,
        amplitude_limit: v.config.solver.amplitude_limit,
        ..Default::default()
    }
}

/// The p values of a map's rows and the Omega values of its columns.
fn map_grid(p: (f64, f64, usize), omega: (f64, f64, usize)) -> (Vec<f64>, Vec<f64>) {
    let ps = if p.2 == 1 { vec![p.0] } else { linspace(p.0, p.1, p.2) };
    (ps, linspace(omega.0, omega.1, omega.2))
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect()
}

type SweepRows = Vec<(f64, f64, f64)>;
/// The sweep points up and down.
type SweepPoints = (Vec<gearsim::sweep::SweepPoint>, Vec<gearsim::sweep::SweepPoint>);

/// One finished sweep frequency and the state the next one starts from (a checkpoint unit).
#[derive(Serialize, Deserialize)]
struct SweepStep {
    point: gearsim::sweep::SweepPoint,
    y: [f64; 2],
}

/// One sweep direction, continued from its checkpoint (unit `<unit>_<k>` for
/// frequency `k`, stored as soon as it is done).
fn sweep_direction(
    study: &str,
    p: &GearParams,
    omegas: &[f64],
    so: &SteadyOptions,
    ck: Option<&Checkpoint>,
    unit: &str,
) -> Result<Vec<gearsim::sweep::SweepPoint>, StudyError> {
    let mut points = Vec::new();
    let mut y0 = [p.backlash + p.f0, 0.0];
    if let Some(c) = ck {
        while let Some(step) = omegas
            .get(points.len())
            .and_then(|w| c.load::<SweepStep>(&format!("{unit}_{}", points.len())).filter(|s| s.point.omega == *w))
        {
            y0 = step.y;
            points.push(step.point);
        }
    }
    let first = points.len();
    let mut store_err = None;
    let rest = sweep_from(p, &omegas[first..], y0, so, |new, y| {
        if let (Some(c), None, Some(point)) = (ck, &store_err, new.last()) {
            let name = format!("{unit}_{}", first + new.len() - 1);
            if let Err(e) = c.store(&name, &SweepStep { point: point.clone(), y }) {
                store_err = Some(e);
            }
        }
    })
    .map_err(|source| StudyError::Simulation { study: study.into(), source })?;
    if let Some(source) = store_err {
        return Err(StudyError::Checkpoint { study: study.into(), source });
    }
    points.extend(rest);
    Ok(points)
}

/// The markdown of a branch seeded from a sweep attractor.
fn md_seeded(md: &mut String, s: &crate::seed::Seeded) {
    let _ = writeln!(
        md,
        "### Period-{} branch seeded from the RK45 sweep {} at Omega = {:.6} (x_max {:.6}), on no traced branch\n",
        s.period, s.direction, s.omega, s.x_max
    );
    for c in &s.curves {
        let (lo, hi) =
            c.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q.omega), b.max(q.omega)));
        let end = c.points.last().map_or(f64::NAN, |q| q.omega);
        let stable: Vec<(f64, f64)> = stable_runs(c);
        let runs: Vec<String> = stable.iter().map(|(x, y)| format!("{x:.4} .. {y:.4}")).collect();
        let _ = writeln!(
            md,
            "- continued over Omega {lo:.6} .. {hi:.6} (last point at {end:.6}): {} points, {}; stable over {}",
            c.points.len(),
            stop_sentence(c),
            if runs.is_empty() { "none of it".into() } else { runs.join(", ") }
        );
    }
    md.push('\n');
}

/// Omega ranges of consecutive stable points of a curve.
fn stable_runs(c: &Curve) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut prev_stable = false;
    for q in &c.points {
        match (q.stable, prev_stable, out.last_mut()) {
            (true, true, Some(r)) => r.1 = q.omega,
            (true, _, _) => out.push((q.omega, q.omega)),
            _ => {}
        }
        prev_stable = q.stable;
    }
    out
}

fn seeded_csv(c: &Curve) -> Vec<u8> {
    let mut pts = Csv::new(&["omega", "x_max", "x_min", "a0", "stable", "regime"]);
    for q in &c.points {
        pts.row(&[f(q.omega), f(q.x_max), f(q.x_min), f(q.a0), q.stable.to_string(), q.regime.as_str().into()]);
    }
    pts.into_bytes()
}

fn run_sweeps(
    study: &str,
    p: &GearParams,
    from: f64,
    to: f64,
    n: usize,
    ck: Option<&Checkpoint>,
) -> Result<(SweepRows, SweepRows, Vec<u8>, SweepPoints), StudyError> {
    let (lo, hi) = (from.min(to), from.max(to));
    let up_w = linspace(lo, hi, n);
    let down_w: Vec<f64> = up_w.iter().rev().cloned().collect();
    let so = SteadyOptions {
        sim: gearsim::SimOptions { rtol: 1e-9, atol: 1e-11, ..Default::default() },
        tol: 1e-7,
        ..Default::default()
    };
    // the two directions are independent: one thread each (faer stays sequential inside)
    let (up, down) = rayon::join(
        || sweep_direction(study, p, &up_w, &so, ck, "sweep_up"),
        || sweep_direction(study, p, &down_w, &so, ck, "sweep_down"),
    );
    let (up, down) = (up?, down?);
    let mut csv = Csv::new(&["direction", "omega", "order", "x_max", "x_min", "periods"]);
    let mut rows = |dir: &str, pts: &[gearsim::sweep::SweepPoint]| -> SweepRows {
        pts.iter()
            .map(|q| {
                csv.row(&[
                    dir.into(),
                    f(q.omega),
                    q.order.map(|o| o.to_string()).unwrap_or_else(|| "none".into()),
                    f(q.x_max),
                    f(q.x_min),
                    q.periods.to_string(),
                ]);
                (q.omega, q.x_max, q.x_min)
            })
            .collect()
    };
    let u = rows("up", &up);
    let d = rows("down", &down);
    Ok((u, d, csv.into_bytes(), (up, down)))
}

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

/// Run one study.
pub fn run_study(v: &Validated, study: &Study) -> Result<StudyOutput, StudyError> {
    run_study_in(v, study, &RunContext::default())
}

/// The checkpoint directory name of a study: per shard, so the tasks of a job
/// array sharing one output directory never touch one another's checkpoints.
fn checkpoint_name(study: &str, shard: (usize, usize)) -> String {
    match shard {
        (_, 1) => study.to_string(),
        (k, n) => format!("{study}.shard{k}of{n}"),
    }
}

/// Run one study with checkpoints and progress bars from `ctx`.
pub fn run_study_in(v: &Validated, study: &Study, ctx: &RunContext) -> Result<StudyOutput, StudyError> {
    if let Some(g) = &v.generic {
        return crate::generic::run_study(v, g, study);
    }
    let p = &v.params;
    let resumable = matches!(study, Study::Frc { .. } | Study::Sweep { .. } | Study::Map { .. });
    let checkpoint = match (&ctx.out, resumable) {
        (Some(out), true) => {
            // what the results depend on, including the program version
            let key =
                crate::checkpoint::key(&(env!("CARGO_PKG_VERSION"), study, &v.config.model, &v.config.solver, v.shard));
            Some(
                Checkpoint::open(out, &checkpoint_name(study.name(), v.shard), &key, ctx.resume)
                    .map_err(|source| StudyError::Checkpoint { study: study.name().into(), source })?,
            )
        }
        _ => None,
    };
    let ck = checkpoint.as_ref();
    let opts = &v.solve;
    let name = study.name().to_string();
    let mut md = String::new();
    let mut files = Vec::new();
    let mut passed = None;
    let curve_opts = curve_options(v);
    match study {
        Study::Point { omegas, .. } => {
            let rows = solve_list(&name, p, omegas, opts)?;
            let _ = writeln!(md, "## {name}: IHBM periodic solutions (N = {}, nu = {})\n", opts.harmonics, opts.nu);
            md_point_rows(&mut md, &rows, opts.nu);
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
            for r in &rows {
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
            files.push((format!("{name}.csv"), csv.into_bytes()));
        }
        Study::Frc { from, to, sweep_points, harmonics, .. } => {
            let curve_opts = CurveOptions { harmonics: harmonics.unwrap_or(opts.harmonics), ..curve_opts };
            let opts = &SolveOptions { harmonics: curve_opts.harmonics, ..opts.clone() };
            let t0 = std::time::Instant::now();
            let curve = cached(ck, &name, "curve", || {
                // the continuation itself is checkpointed every few points, so a long
                // curve (large N) resumes where it was interrupted
                let saved = ck.and_then(|c| c.load::<ihbm::continuation::BranchProgress>("curve_progress"));
                let mut store_err = None;
                let c =
                    ihbm::trace_resumable(p, Parameter::Omega, f64::NAN, *from, *to, None, &curve_opts, saved, |pr| {
                        if let (Some(c), None) = (ck, &store_err) {
                            if pr.points.len() % CURVE_PROGRESS_EVERY == 0 {
                                if let Err(e) = c.store("curve_progress", pr) {
                                    store_err = Some(e);
                                }
                            }
                        }
                    })
                    .map_err(|source| StudyError::Continuation { study: name.clone(), source })?;
                match store_err {
                    Some(source) => Err(StudyError::Checkpoint { study: name.clone(), source }),
                    None => Ok(c),
                }
            })?;
            let dt = t0.elapsed().as_secs_f64();
            let _ =
                writeln!(md, "## {name}: frequency-response curve, Omega {from} .. {to} (N = {})\n", opts.harmonics);
            let _ = writeln!(md, "IHBM continuation with Floquet stability and events: {:.3} s.\n", dt);
            md_events(&mut md, &curve, "Omega");
            let folds: Vec<_> = curve.events.iter().filter(|e| e.kind == ihbm::EventKind::Fold).collect();
            if !folds.is_empty() {
                let up = folds
                    .iter()
                    .filter(|e| e.detail == "jump_up")
                    .map(|e| format!("{:.6}", e.omega))
                    .collect::<Vec<_>>()
                    .join(", ");
                let down = folds
                    .iter()
                    .filter(|e| e.detail == "jump_down")
                    .map(|e| format!("{:.6}", e.omega))
                    .collect::<Vec<_>>()
                    .join(", ");
                let _ = writeln!(md, "Jump frequencies from the folds: sweeping up the response can jump at Omega = {up}; sweeping down at Omega = {down}.\n");
            }
            let overlay_data = if *sweep_points >= 2 {
                let t1 = std::time::Instant::now();
                let (u, d, csv, points) = run_sweeps(&name, p, *from, *to, *sweep_points, ck)?;
                let _ = writeln!(
                    md,
                    "RK45 brute-force sweep up and down, {} frequencies each: {:.3} s ({:.0}x the continuation).\n",
                    sweep_points,
                    t1.elapsed().as_secs_f64(),
                    t1.elapsed().as_secs_f64() / dt
                );
                files.push((format!("{name}_sweep.csv"), csv));
                Some((u, d, points))
            } else {
                None
            };
            // period-2 branch from the first period doubling, if any
            let mut extra = Vec::new();
            if let Some(pd) = curve.events.iter().find(|e| e.kind == ihbm::EventKind::PeriodDoubling) {
                let branch: Result<Curve, String> = cached(ck, &name, "period2", || {
                    Ok(ihbm::switch_at_period_doubling(p, pd, opts.nu, from.min(*to), from.max(*to), &curve_opts)
                        .map_err(|e| e.to_string()))
                })?;
                match branch {
                    Ok(b2) => {
                        let _ = writeln!(
                            md,
                            "### Period-{} branch from the period doubling at Omega = {:.10}\n",
                            b2.nu, pd.omega
                        );
                        md_events(&mut md, &b2, "Omega");
                        let mut pts = Csv::new(&["omega", "x_max", "x_min", "a0", "stable", "regime"]);
                        for q in &b2.points {
                            pts.row(&[
                                f(q.omega),
                                f(q.x_max),
                                f(q.x_min),
                                f(q.a0),
                                q.stable.to_string(),
                                q.regime.as_str().into(),
                            ]);
                        }
                        files.push((format!("{name}_nu{}_points.csv", b2.nu), pts.into_bytes()));
                        extra.push(b2);
                    }
                    Err(e) => {
                        let _ = writeln!(
                            md,
                            "Branch switching at the period doubling (Omega = {:.10}) failed: {e}\n",
                            pd.omega
                        );
                    }
                }
            }
            if let Some((_, _, (up, down))) = &overlay_data {
                let sweep: Vec<(&'static str, &gearsim::sweep::SweepPoint)> =
                    down.iter().map(|q| ("down", q)).chain(up.iter().map(|q| ("up", q))).collect();
                let traced: Vec<&Curve> = std::iter::once(&curve).chain(&extra).collect();
                let range = (from.min(*to), from.max(*to));
                let (seeded, notes) = crate::seed::seed_branches(p, &sweep, &traced, range, &curve_opts, 3);
                for (i, s) in seeded.into_iter().enumerate() {
                    md_seeded(&mut md, &s);
                    for c in &s.curves {
                        // the half continued towards the lower or the upper end of the range
                        let end = if c.points.last().is_some_and(|q| q.omega < s.omega) { "lower" } else { "upper" };
                        files.push((format!("{name}_seed{}_{end}_points.csv", i + 1), seeded_csv(c)));
                    }
                    extra.extend(s.curves);
                }
                for n in notes {
                    let _ = writeln!(md, "Note: {n}.\n");
                }
            }
            let extra_refs: Vec<&Curve> = extra.iter().collect();
            let overlay = overlay_data.as_ref().map(|(u, d, _)| SweepOverlay { up: u, down: d });
            files.extend(curve_files(&name, &curve, &extra_refs, p.backlash, "Omega", overlay)?);
            let _ = writeln!(md, "![{name}]({name}.svg)\n");
        }
        Study::Sweep { from, to, points, .. } => {
            let (u, d, csv, _) = run_sweeps(&name, p, *from, *to, *points, ck)?;
            let _ = writeln!(md, "## {name}: RK45 sweep up and down, Omega {from} .. {to}\n");
            md.push_str("| Omega | x_max up | x_min up | x_max down | x_min down |\n|---|---|---|---|---|\n");
            for (a, b) in u.iter().zip(d.iter().rev()) {
                let _ = writeln!(md, "| {:.5} | {:.6} | {:.6} | {:.6} | {:.6} |", a.0, a.1, a.2, b.1, b.2);
            }
            md.push('\n');
            files.push((format!("{name}.csv"), csv));
        }
        Study::Param { parameter, omega, from, to, start, .. } => {
            let par = parse_parameter(parameter).expect("validated");
            let mut start_params = p.clone();
            start_params.set(par, *from);
            let guess = if start == "worst_stable" {
                worst_stable(&name, &start_params, *omega, opts, &curve_opts)?
            } else {
                None
            };
            let curve = trace(p, par, *omega, *from, *to, guess.as_ref().map(|g| g.0.as_slice()), &curve_opts)
                .map_err(|source| StudyError::Continuation { study: name.clone(), source })?;
            let _ = writeln!(md, "## {name}: continuation in {parameter} from {from} to {to} at Omega = {omega}\n");
            if let Some((_, count, xmax)) = &guess {
                let _ = writeln!(md, "Started from the worst of {count} coexisting stable responses at {parameter} = {from} (x_max = {xmax:.6}).\n");
            }
            md_events(&mut md, &curve, parameter);
            md.push_str(&format!(
                "| {parameter} | x_max | x_min | mean | regime | stable |\n|---|---|---|---|---|---|\n"
            ));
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
            files.extend(curve_files(&name, &curve, &[], p.backlash, parameter, None)?);
            let _ = writeln!(md, "![{name}]({name}.svg)\n");
        }
        Study::Map { parameter, from, to, rows, omega_from, omega_to, columns, .. } => {
            let par = parse_parameter(parameter).expect("validated");
            let (ps, ws) = map_grid((*from, *to, *rows), (*omega_from, *omega_to, *columns));
            let t0 = std::time::Instant::now();
            let bar = ctx.progress.add(indicatif::ProgressBar::new(0));
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} map rows  {msg}  [{elapsed}, eta {eta}]")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_message(name.clone());
            let res = crate::map::compute_with(p, par, &ps, &ws, &curve_opts, v.shard, ck, &bar)
                .map_err(|message| StudyError::Map { study: name.clone(), message });
            bar.finish_and_clear();
            ctx.progress.remove(&bar);
            let res = res?;
            let (k, n) = v.shard;
            let _ = writeln!(
                md,
                "## {name}: design map, Omega {omega_from} .. {omega_to} ({columns} columns) x {parameter} {from} .. {to} ({rows} rows)\n"
            );
            let resumed = ck.map(|c| c.loaded()).unwrap_or(0);
            let _ = writeln!(
                md,
                "Shard {k} of {n}: {} rows in {:.2} s on {} threads{}.\n",
                res.len(),
                t0.elapsed().as_secs_f64(),
                rayon::current_num_threads(),
                if resumed > 0 {
                    format!(" ({resumed} rows from the checkpoint of an interrupted run)")
                } else {
                    String::new()
                }
            );
            if (k, n) == (1, 1) {
                let (text, map_files) = crate::map::full_outputs(&name, p, par, parameter, &ps, &ws, &curve_opts, &res)
                    .map_err(|message| StudyError::Map { study: name.clone(), message })?;
                md.push_str(&text);
                files.extend(map_files);
            } else {
                let suffix = format!(".shard{k}of{n}");
                files.push((format!("{name}_cells{suffix}.csv"), crate::map::cells_csv(&res).into_bytes()));
                files.push((format!("{name}_boundary{suffix}.csv"), crate::map::boundary_csv(&res).into_bytes()));
            }
        }
        Study::Validate { omegas, rel_error, paper_max, harmonics, .. } => {
            let opts = &SolveOptions { harmonics: harmonics.unwrap_or(opts.harmonics), ..opts.clone() };
            let rows = solve_list(&name, p, omegas, opts)?;
            let _ =
                writeln!(md, "## {name}: IHBM (N = {}) against RK45, bound {rel_error:e} relative\n", opts.harmonics);
            md.push_str("RK45 = shooting on the Dormand-Prince flow from the IHBM state (rtol 1e-12); transient = long integration from the static equilibrium x = b + f0.\n\n");
            md.push_str("| Omega | response type | IHBM x_max | RK45 x_max | rel. err | IHBM x_min | RK45 x_min | rel. err | mean | half p-p | regime | stable | transient x_max | paper max | pass |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
            let mut csv = Csv::new(&[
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
            ]);
            let mut all = true;
            let mut plots = String::new();
            let mut published = Vec::new();
            for (i, r) in rows.iter().enumerate() {
                let w = r.solution.omega;
                let err = |source| StudyError::Simulation { study: name.clone(), source };
                let sh = shoot(p, w, opts.nu, r.solution.state_at(0.0), &ShootingOptions::default()).map_err(err)?;
                let tr = steady_state(p, w, [p.backlash + p.f0, 0.0], &SteadyOptions::default()).map_err(err)?;
                let e_max = (r.solution.x_max() - sh.x_max).abs() / sh.x_max.abs();
                let e_min = (r.solution.x_min() - sh.x_min).abs() / sh.x_min.abs().max(1e-300);
                let ok = e_max <= *rel_error && e_min <= *rel_error;
                all &= ok;
                let s = &r.solution.summary;
                let paper = paper_max.get(i).map(|v| format!("{v}")).unwrap_or_else(|| "-".into());
                if let Some(&value) = paper_max.get(i) {
                    published.push(crate::paper::PaperRow {
                        omega: w,
                        x_max: s.x_max,
                        x_min: s.x_min,
                        mean: s.mean,
                        half_peak_to_peak: s.half_peak_to_peak,
                        published: value,
                    });
                }
                let _ = writeln!(
                    md,
                    "| {:.6} | {} | {:.6} | {:.6} | {:.1e} | {:.6} | {:.6} | {:.1e} | {:.6} | {:.6} | {} | {} | {:.6} | {} | {} |",
                    w,
                    s.response_type(opts.nu),
                    s.x_max,
                    sh.x_max,
                    e_max,
                    s.x_min,
                    sh.x_min,
                    e_min,
                    s.mean,
                    s.half_peak_to_peak,
                    s.regime.as_str(),
                    r.floquet.stable,
                    tr.x_max,
                    paper,
                    if ok { "yes" } else { "**NO**" }
                );
                csv.row(&[
                    f(w),
                    f(s.x_max),
                    f(sh.x_max),
                    f(e_max),
                    f(s.x_min),
                    f(sh.x_min),
                    f(e_min),
                    f(tr.x_max),
                    f(tr.x_min),
                    paper,
                    ok.to_string(),
                ]);
                // time history, phase portrait and spectrum: IHBM against the RK45 orbit
                let period = r.solution.period();
                let times: Vec<f64> = (0..=240).map(|k| period * k as f64 / 240.0).collect();
                let sim_err = |e: gearsim::OdeError| StudyError::Simulation { study: name.clone(), source: e.into() };
                let mut sim =
                    gearsim::GearSim::new(gearsim::GearOde::new(p.clone(), w), gearsim::SimOptions::default())
                        .map_err(sim_err)?;
                let run = sim.run(0.0, &sh.y0, period, 0.0, &times).map_err(sim_err)?;
                let title = format!("{name}: Omega = {w:.6} (IHBM N = {} vs RK45)", opts.harmonics);
                let svg = crate::plot::point_svg(&title, &r.solution, &run.samples, p.backlash)
                    .map_err(|message| StudyError::Plot { study: name.clone(), message })?;
                let fname = format!("{name}_point{i}.svg");
                let _ = writeln!(plots, "![{fname}]({fname})");
                files.push((fname, svg.into_bytes()));
            }
            md.push('\n');
            md.push_str(&plots);
            md.push('\n');
            md.push_str(&crate::paper::findings(p, &published));
            passed = Some(all);
            files.push((format!("{name}.csv"), csv.into_bytes()));
        }
        Study::Bifurcation { .. } | Study::Lyapunov { .. } | Study::Basins { .. } | Study::Poincare { .. } => {
            return crate::beyond::run_study(&p.to_model(), opts.harmonics, study);
        }
    }
    if let Some(n) = ck.map(|c| c.loaded()).filter(|&n| n > 0) {
        let _ = writeln!(
            md,
            "_Resumed: {n} finished parts of `{name}` loaded from the checkpoint of an interrupted run._\n"
        );
    }
    Ok(StudyOutput { name, markdown: md, files, passed, checkpoint })
}

/// Stitch the shards of map study `study` (their cells and boundary CSV texts,
/// shard 1 first) into the files an unsharded run writes: cells, boundary,
/// boundary curves, SVG and a markdown section. The merged CSVs are checked
/// against the rows re-serialised, so a damaged shard is an error.
pub fn merge_map(
    v: &Validated,
    study: &Study,
    cells: &[String],
    boundary: &[String],
) -> Result<(String, crate::output::OutputFiles), StudyError> {
    let Study::Map { name, parameter, from, to, rows, omega_from, omega_to, columns } = study else {
        return Err(StudyError::Map { study: study.name().into(), message: "not a map study".into() });
    };
    let err = |message: String| StudyError::Map { study: name.clone(), message };
    let par = parse_parameter(parameter).expect("validated");
    let (ps, ws) = map_grid((*from, *to, *rows), (*omega_from, *omega_to, *columns));
    let curve_opts = curve_options(v);
    let merged_cells = crate::map::merge_csv(cells).map_err(err)?;
    let merged_boundary = crate::map::merge_csv(boundary).map_err(err)?;
    let res = crate::map::parse_rows(&merged_cells, &merged_boundary).map_err(err)?;
    if res.len() != ps.len() || res.iter().enumerate().any(|(i, r)| r.cells[0].row != i || r.cells.len() != ws.len()) {
        return Err(err(format!(
            "the shards hold {} rows, the study has {} rows of {} columns (missing or extra shards?)",
            res.len(),
            ps.len(),
            ws.len()
        )));
    }
    let (text, files) =
        crate::map::full_outputs(name, &v.params, par, parameter, &ps, &ws, &curve_opts, &res).map_err(err)?;
    for (file, bytes) in &files {
        let expect = if file.ends_with("_cells.csv") {
            Some(&merged_cells)
        } else if file.ends_with("_boundary.csv") {
            Some(&merged_boundary)
        } else {
            None
        };
        if expect.is_some_and(|e| e.as_bytes() != bytes.as_slice()) {
            return Err(err(format!("{file}: the shards do not read back to the same table")));
        }
    }
    let md = format!(
        "## {name}: design map merged from {} shards, Omega {omega_from} .. {omega_to} ({columns} columns) x {parameter} {from} .. {to} ({rows} rows)\n\n{text}",
        cells.len()
    );
    Ok((md, files))
}
