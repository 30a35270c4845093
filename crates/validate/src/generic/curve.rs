//! `kind = "frc"` and `kind = "param"` on a generic model: the curve by
//! continuation with every element's extrema and regime, the events, the
//! period-2 branches switched at the period doublings, the RK45 sweep overlay.

use super::*;
use crate::studies::period2::Reach;
use rayon::prelude::*;

/// Column headers per element: `NAME_u_max, NAME_u_min, NAME_regime`.
pub(super) fn element_headers(model: &Model) -> Vec<String> {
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
    md_test_jumps(md, branches, pname);
}

/// Where a multiplier test changed sign by a jump (not an event).
fn md_test_jumps(md: &mut String, branches: &[ModelCurve], pname: &str) {
    let jumps: Vec<(usize, &ihbm::mdof_frc::ModelTestJump)> =
        branches.iter().enumerate().flat_map(|(b, c)| c.test_jumps.iter().map(move |j| (b, j))).collect();
    if jumps.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "At {} point(s) a multiplier test changed sign by a jump instead of passing through zero: no multiplier \
         passes -1 or the unit circle there, so these are not events. Such jumps arise where the refined multipliers \
         give way to the series' (they differ most next to folds) and at corners of the branch; the stability right \
         at them is uncertain.\n\n| branch | test | {pname} |\n|---|---|---|",
        jumps.len()
    );
    for (b, j) in jumps {
        let _ = writeln!(md, "| {b} | {} | {} |", j.kind.as_str(), f(j.lambda));
    }
    md.push('\n');
}

/// What a curve study does besides the continuation: an RK45 sweep over
/// `sweep_points` frequencies (0: none), the start on the stable orbit of
/// largest `u_max` (`worst_stable`, parameter curves), and branch switching at
/// up to `period2_branches` period doublings (frequency curves).
#[derive(Debug, Clone, Copy)]
pub(super) struct CurveExtras {
    pub sweep_points: usize,
    pub worst_stable: bool,
    pub period2_branches: usize,
}

pub(super) fn curve_study(
    v: &Validated,
    g: &GenericModel,
    (name, ck): (&str, Option<&Checkpoint>),
    parameter: ModelParam,
    omega: f64,
    range: (f64, f64),
    harmonics: Option<usize>,
    CurveExtras { sweep_points, worst_stable, period2_branches }: CurveExtras,
) -> Result<StudyOutput, StudyError> {
    let co = curve_opts(v, harmonics, false);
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
    let first = cached_unit(ck, name, "branch0", || trace(range.0, range.1, guess.as_deref()))?;
    let mut branches = vec![first];
    // a branch that turns back at a fold and leaves through its start does not
    // cover the range: a second branch is traced from the other end
    let farthest = branches[0].points.iter().map(|p| p.lambda).fold(range.0, |f, l| {
        if (l - range.0).abs() > (f - range.0).abs() {
            l
        } else {
            f
        }
    });
    let short = (farthest - range.0).abs() < 0.999 * (range.1 - range.0).abs();
    if short {
        let guess2 = if parameter == ModelParam::Omega {
            None
        } else {
            let mut end = g.model.clone();
            end.set(parameter, range.1);
            continued_guess(&end, omega, co.harmonics, co.nu)
        };
        let second = cached_unit(ck, name, "branch1", || Ok(trace(range.1, range.0, guess2.as_deref()).ok()))?;
        branches.extend(second);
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
        let folds = branches[0].events.iter().filter(|e| e.kind == ihbm::mdof_frc::ModelEventKind::Fold).count();
        let why = if branches[0].stop == ihbm::StopReason::RangeEnd && folds > 0 {
            format!("turns back at a fold ({folds} located on it) and leaves through the start of the range")
        } else {
            format!("ends short of the far end (stop {:?})", branches[0].stop)
        };
        let _ = writeln!(md, "The branch from the start {why}; branch 1 is traced from the other end.\n");
    } else if short {
        let _ = writeln!(
            md,
            "The branch from the start reaches {pname} = {farthest:.6} at the farthest (stop {:?}), and no branch \
             could be traced from {pname} = {}: the range between them is not covered.\n",
            branches[0].stop, range.1
        );
    }
    if parameter != ModelParam::Omega {
        let _ = writeln!(md, "At Omega = {omega}.\n");
    }
    md.push_str(&start_note);
    if parameter == ModelParam::Omega {
        let (period2, lines) = cached_unit(ck, name, "period2", || {
            let mut lines = String::new();
            Ok((period2_branches_of(&g.model, &branches, range, (&co, period2_branches), &mut lines), lines))
        })?;
        md.push_str(&lines);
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
        let (su, sd) = super::sweep::sweeps_up_and_down(&g.model, (name, ck), &up, &down)?;
        files.push((format!("{name}_sweep.csv"), super::sweep::sweep_csv(&g.model, &su, &sd)));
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

/// Points per period-2 branch at most at the default largest step (each is a
/// continuation with twice the harmonics; near grazing a period-2 branch can
/// crawl in tiny steps); a shorter `[solver] max_step` raises it in
/// proportion, up to the curve's own point limit.
const MAX_PERIOD2_POINTS: usize = 1000;

/// The report line of period-2 branch number `index`, switched at `at`.
fn switched_line(b: &ModelCurve, at: f64, index: usize) -> String {
    let stable = b.points.iter().filter(|p| p.stable).count();
    // runs of a single stable point are left out of the ranges
    let runs: Vec<(f64, f64)> = stable_ranges(&b.points, |_| true).into_iter().filter(|r| r.0 != r.1).collect();
    let ranges = fmt_ranges(&runs);
    let (wmin, wmax) =
        b.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, z), p| (a.min(p.omega), z.max(p.omega)));
    let stable_text = match (stable, runs.is_empty()) {
        (0, _) => "no stable point".to_string(),
        (k, true) => format!("{k} isolated stable points"),
        (k, false) => format!("{k} stable points, stable for Omega in {ranges}"),
    };
    format!(
        "- Omega = {at:.6}: period-{} branch {index} ({} points over Omega {wmin:.4} .. {wmax:.4}, {stable_text}; {} event{}; stop {:?}).",
        b.nu,
        b.points.len(),
        b.events.len(),
        if b.events.len() == 1 { "" } else { "s" },
        b.stop
    )
}

/// How the traced period-2 branch `c` meets the period-1 orbit of the period
/// doubling `pd`, its elements' extrema compared with the orbit's.
fn reach(c: &ModelCurve, pd: &ihbm::mdof_frc::ModelCurveEvent) -> Reach {
    let orbit: Vec<(f64, f64)> = pd.point.elements.iter().map(|o| (o.u_max, o.u_min)).collect();
    let rejoined = c.stop == ihbm::StopReason::Rejoined;
    let extremum = |p: &ihbm::mdof_frc::ModelCurvePoint, i: usize| {
        p.elements.get(i).map_or((f64::NAN, f64::NAN), |e| (e.u_max, e.u_min))
    };
    crate::studies::period2::reach(&c.points, rejoined, (pd.point.omega, &orbit), |p| p.omega, extremum)
}

/// Does the traced period-2 branch `c` reach the period doubling `pd`?
fn passes_through(c: &ModelCurve, pd: &ihbm::mdof_frc::ModelCurveEvent) -> bool {
    reach(c, pd) != Reach::Misses
}

/// What branch switching did at one period doubling (branch numbers count
/// the period-2 branches from 0).
enum Switching {
    Switched(usize),
    /// On a period-2 branch traced from an earlier period doubling.
    OnTraced(usize),
    /// Not tried: the study's number of branches was traced before it came up.
    NotTried,
    Failed(ihbm::continuation::ContinuationError),
}

/// The report line of the period doubling `pd`, once all branches `out` are
/// traced: where switching failed or was not tried, the line says which
/// traced branch passes through it, if any (a period doubling where switching
/// fails is often the far end of a branch switched at another one).
fn switching_line(
    pd: &ihbm::mdof_frc::ModelCurveEvent,
    outcome: Switching,
    (out, switched_at): (&[ModelCurve], &[f64]),
    first_index: usize,
    limit: usize,
) -> String {
    let at = pd.point.omega;
    let through = || out.iter().map(|b| reach(b, pd)).enumerate().find(|(_, r)| *r != Reach::Misses);
    let on = |(k, r): (usize, Reach)| {
        let how = if r == Reach::EndsHere { "which ends here" } else { "which passes through it" };
        format!("on period-{} branch {} (switched at Omega = {:.6}), {how}", out[k].nu, first_index + k, switched_at[k])
    };
    match outcome {
        Switching::Switched(k) => switched_line(&out[k], at, first_index + k),
        Switching::OnTraced(k) => format!("- Omega = {at:.6}: {}; not switched again.", on((k, reach(&out[k], pd)))),
        Switching::NotTried => match through() {
            Some(k) => format!("- Omega = {at:.6}: {}; not switched again.", on(k)),
            None => format!("- Omega = {at:.6}: not switched (at most {limit} per study: `period2_branches`)."),
        },
        Switching::Failed(e) => match through() {
            Some(k) => {
                let why = match e {
                    ihbm::continuation::ContinuationError::NoSwitchedBranch { .. } => {
                        "switching found no branch next to it".into()
                    }
                    other => format!("switching failed ({other})"),
                };
                format!("- Omega = {at:.6}: {why}; it is {}.", on(k))
            }
            None => format!("- Omega = {at:.6}: branch switching failed: {e}."),
        },
    }
}

/// The period-`2 nu` branches switched at the period doublings of the
/// frequency curves `branches` inside `range` (the same point on two curves
/// once, a point on an already traced period-2 branch not again, at most
/// `limit`), each traced over the range; the report says what was done.
fn period2_branches_of(
    model: &Model,
    branches: &[ModelCurve],
    range: (f64, f64),
    (co, limit): (&CurveOptions, usize),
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
    if limit == 0 {
        let _ = writeln!(md, "{} period doubling(s) in range, not switched (`period2_branches = 0`).\n", pds.len());
        return Vec::new();
    }
    let mut co2 = *co;
    let per_step = (ihbm::ContinuationOptions::default().ds_max / co.continuation.ds_max).max(1.0);
    co2.continuation.max_points = co2.continuation.max_points.min((MAX_PERIOD2_POINTS as f64 * per_step) as usize);
    let switch = |i: usize| {
        let (c, pd) = pds[i];
        switch_model_at_period_doubling(model, ModelParam::Omega, f64::NAN, pd, c.nu, lo, hi, &co2)
    };
    let mut out: Vec<ModelCurve> = Vec::new();
    let mut switched_at: Vec<f64> = Vec::new();
    let mut outcomes = Vec::with_capacity(pds.len());
    let mut traced = std::collections::BTreeMap::new();
    for (i, (_, pd)) in pds.iter().enumerate() {
        if let Some(k) = out.iter().position(|b| passes_through(b, pd)) {
            outcomes.push(Switching::OnTraced(k));
            continue;
        }
        if out.len() == limit {
            outcomes.push(Switching::NotTried);
            continue;
        }
        if !traced.contains_key(&i) {
            // this one and the next that would be switched as things stand, traced at
            // once; decided in order as above, so the result is the one-by-one result
            let slots = (limit - out.len()).max(2);
            let next: Vec<usize> =
                (i..pds.len()).filter(|&j| !out.iter().any(|b| passes_through(b, pds[j].1))).take(slots).collect();
            traced.extend(next.into_par_iter().map(|j| (j, switch(j))).collect::<Vec<_>>());
        }
        match traced.remove(&i).expect("traced above") {
            Ok(b) => {
                outcomes.push(Switching::Switched(out.len()));
                out.push(b);
                switched_at.push(pd.point.omega);
            }
            Err(e) => outcomes.push(Switching::Failed(e)),
        }
    }
    let first_index = branches.len();
    let lines: Vec<String> = pds
        .iter()
        .zip(outcomes)
        .map(|((_, pd), outcome)| switching_line(pd, outcome, (&out, &switched_at), first_index, limit))
        .collect();
    let _ = writeln!(md, "Branch switching at the {} period doubling(s) in range (multiplier -1; branches of order 2 nu with 2N harmonics, marked `nu` in the CSV files):\n", pds.len());
    for l in lines {
        let _ = writeln!(md, "{l}");
    }
    md.push('\n');
    out
}
