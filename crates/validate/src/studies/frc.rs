//! `kind = "frc"`: the frequency-response curve of the spur pair by
//! continuation in Omega, with Floquet stability and located events, an
//! optional RK45 sweep up and down drawn over it, the period-2 branches
//! switched at its period doublings (the first only by default), and IHBM
//! branches seeded from sweep attractors that lie on no traced branch.

use super::curve_out::{curve_files, md_events, stop_sentence, CurvePlot};
use super::period2::{reach, Reach};
use super::sweep::{run_sweeps, Sweeps};
use super::{Runner, Section, StudyError};
use crate::output::{f, Csv};
use crate::plot::SweepOverlay;
use ihbm::{Curve, CurveOptions, Parameter};
use std::fmt::Write as _;

/// Points between two checkpoints of a frequency-response continuation.
const CURVE_PROGRESS_EVERY: usize = 20;

/// The curve over `[from, to]`, from the checkpoint when an interrupted run
/// finished it; the continuation itself is checkpointed every few points, so a
/// long curve (large N) resumes where it was interrupted.
fn trace_curve(r: &Runner, (from, to): (f64, f64), co: &CurveOptions) -> Result<Curve, StudyError> {
    r.cached("curve", || {
        let saved = r.ck.and_then(|c| c.load::<ihbm::continuation::BranchProgress>("curve_progress"));
        let mut store_err = None;
        let c = ihbm::trace_resumable(r.params(), Parameter::Omega, f64::NAN, from, to, None, co, saved, |pr| {
            if let (Some(c), None) = (r.ck, &store_err) {
                if pr.points.len() % CURVE_PROGRESS_EVERY == 0 {
                    if let Err(e) = c.store("curve_progress", pr) {
                        store_err = Some(e);
                    }
                }
            }
        })
        .map_err(|source| StudyError::Continuation { study: r.name.into(), source })?;
        match store_err {
            Some(source) => Err(r.checkpoint_error(source)),
            None => Ok(c),
        }
    })
}

/// The jump frequencies the folds imply, if the curve has folds.
fn md_jumps(md: &mut String, curve: &Curve) {
    let at = |detail: &str| {
        let list: Vec<String> = curve
            .events
            .iter()
            .filter(|e| e.kind == ihbm::EventKind::Fold && e.detail == detail)
            .map(|e| format!("{:.6}", e.omega))
            .collect();
        list.join(", ")
    };
    if curve.events.iter().any(|e| e.kind == ihbm::EventKind::Fold) {
        let _ = writeln!(md, "Jump frequencies from the folds: sweeping up the response can jump at Omega = {}; sweeping down at Omega = {}.\n", at("jump_up"), at("jump_down"));
    }
}

/// Omega, x_max, x_min, a0, stability and regime of every point of a side branch.
fn branch_points_csv(c: &Curve) -> Vec<u8> {
    let mut pts = Csv::new(&["omega", "x_max", "x_min", "a0", "stable", "regime"]);
    for q in &c.points {
        pts.row(&[f(q.omega), f(q.x_max), f(q.x_min), f(q.a0), q.stable.to_string(), q.regime.as_str().into()]);
    }
    pts.into_bytes()
}

/// Does the period-2 branch `b` reach the period doubling `pd` (ends there or passes through it)?
fn reaches(b: &Curve, pd: &ihbm::CurveEvent) -> bool {
    let rejoined = b.stop == ihbm::StopReason::Rejoined;
    let orbit = [(pd.x_max, pd.x_min)];
    reach(&b.points, rejoined, (pd.omega, &orbit), |p| p.omega, |p, _| (p.x_max, p.x_min)) != Reach::Misses
}

/// The period-2 branches switched at the period doublings of `curve`, in
/// its order, at most `limit` of them; one that a traced branch reaches is
/// not switched again. The first branch's points go to `{name}_nu2_points.csv`,
/// the `k`-th's to `{name}_nu2_points_{k}.csv`.
fn period_twos(
    r: &Runner,
    curve: &Curve,
    range: (f64, f64),
    (co, limit): (&CurveOptions, usize),
    out: &mut Section,
) -> Result<Vec<Curve>, StudyError> {
    let pds: Vec<&ihbm::CurveEvent> =
        curve.events.iter().filter(|e| e.kind == ihbm::EventKind::PeriodDoubling).collect();
    let mut found: Vec<(f64, Curve)> = Vec::new();
    let mut tried = 0;
    for pd in &pds {
        let md = &mut out.markdown;
        if let Some((at, _)) = found.iter().find(|(_, b)| reaches(b, pd)) {
            let _ = writeln!(md, "The period doubling at Omega = {:.10} lies on the period-2 branch switched at Omega = {at:.10}; not switched again.\n", pd.omega);
            continue;
        }
        if found.len() == limit {
            let _ = writeln!(md, "The period doubling at Omega = {:.10} is not switched (at most {limit} per study: `period2_branches`).\n", pd.omega);
            continue;
        }
        tried += 1;
        let key = if tried == 1 { "period2".to_string() } else { format!("period2_{tried}") };
        let branch: Result<Curve, String> = r.cached(&key, || {
            Ok(ihbm::switch_at_period_doubling(r.params(), pd, r.v.solve.nu, range.0, range.1, co)
                .map_err(|e| e.to_string()))
        })?;
        let md = &mut out.markdown;
        match branch {
            Ok(b2) => {
                let _ =
                    writeln!(md, "### Period-{} branch from the period doubling at Omega = {:.10}\n", b2.nu, pd.omega);
                md_events(md, &b2, "Omega");
                let k = found.len() + 1;
                let file = if k == 1 {
                    format!("{}_nu{}_points.csv", r.name, b2.nu)
                } else {
                    format!("{}_nu{}_points_{k}.csv", r.name, b2.nu)
                };
                out.files.push((file, branch_points_csv(&b2)));
                found.push((pd.omega, b2));
            }
            Err(e) => {
                let _ =
                    writeln!(md, "Branch switching at the period doubling (Omega = {:.10}) failed: {e}\n", pd.omega);
            }
        }
    }
    Ok(found.into_iter().map(|(_, b)| b).collect())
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
        let runs: Vec<String> = stable_runs(c).iter().map(|(x, y)| format!("{x:.4} .. {y:.4}")).collect();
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

/// IHBM branches through the sweep attractors that lie on none of `traced` (at most three).
fn seeded_branches(
    r: &Runner,
    sweeps: &Sweeps,
    traced: &[&Curve],
    range: (f64, f64),
    co: &CurveOptions,
    out: &mut Section,
) -> Vec<Curve> {
    let (up, down) = &sweeps.points;
    let sweep: Vec<(&'static str, &gearsim::sweep::SweepPoint)> =
        down.iter().map(|q| ("down", q)).chain(up.iter().map(|q| ("up", q))).collect();
    let (seeded, notes) = crate::seed::seed_branches(r.params(), &sweep, traced, range, co, 3);
    let mut curves = Vec::new();
    for (i, s) in seeded.into_iter().enumerate() {
        md_seeded(&mut out.markdown, &s);
        for c in &s.curves {
            // the half continued towards the lower or the upper end of the range
            let end = if c.points.last().is_some_and(|q| q.omega < s.omega) { "lower" } else { "upper" };
            out.files.push((format!("{}_seed{}_{end}_points.csv", r.name, i + 1), branch_points_csv(c)));
        }
        curves.extend(s.curves);
    }
    for n in notes {
        let _ = writeln!(out.markdown, "Note: {n}.\n");
    }
    curves
}

pub(super) fn run(
    r: &Runner,
    (from, to): (f64, f64),
    sweep_points: usize,
    harmonics: Option<usize>,
    period2_branches: usize,
) -> Result<Section, StudyError> {
    let co = CurveOptions { harmonics: harmonics.unwrap_or(r.v.solve.harmonics), ..r.curve_options() };
    let range = (from.min(to), from.max(to));
    let t0 = std::time::Instant::now();
    let curve = trace_curve(r, (from, to), &co)?;
    let dt = t0.elapsed().as_secs_f64();
    let mut out = Section::default();
    let md = &mut out.markdown;
    let _ = writeln!(md, "## {}: frequency-response curve, Omega {from} .. {to} (N = {})\n", r.name, co.harmonics);
    let _ = writeln!(md, "IHBM continuation with Floquet stability and events: {:.3} s.\n", dt);
    md_events(md, &curve, "Omega");
    md_jumps(md, &curve);
    let sweeps = if sweep_points >= 2 {
        let t1 = std::time::Instant::now();
        let s = run_sweeps(r, from, to, sweep_points)?;
        let ts = t1.elapsed().as_secs_f64();
        let _ = writeln!(
            out.markdown,
            "RK45 brute-force sweep up and down, {sweep_points} frequencies each: {ts:.3} s ({:.0}x the continuation).\n",
            ts / dt
        );
        out.files.push((format!("{}_sweep.csv", r.name), s.csv.clone()));
        Some(s)
    } else {
        None
    };
    let mut extra: Vec<Curve> = period_twos(r, &curve, range, (&co, period2_branches), &mut out)?;
    if let Some(s) = &sweeps {
        let traced: Vec<&Curve> = std::iter::once(&curve).chain(&extra).collect();
        let seeded = seeded_branches(r, s, &traced, range, &co, &mut out);
        extra.extend(seeded);
    }
    let extra_refs: Vec<&Curve> = extra.iter().collect();
    let plot = CurvePlot {
        name: r.name,
        backlash: r.params().backlash,
        xlabel: "Omega",
        overlay: sweeps.as_ref().map(|s| SweepOverlay { up: &s.up, down: &s.down }),
    };
    out.files.extend(curve_files(plot, &curve, &extra_refs)?);
    let _ = writeln!(out.markdown, "![{0}]({0}.svg)\n", r.name);
    Ok(out)
}
