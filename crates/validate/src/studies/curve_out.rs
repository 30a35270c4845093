//! What the curve studies (`frc`, `param`) write for a continued branch: the
//! points, events and branches CSVs, the JSON, the plot, and the report lines
//! saying how the branch ended.

use super::{json, serde_name, StudyError};
use crate::output::{f, Csv};
use crate::plot::{curve_svg, SweepOverlay};
use ihbm::Curve;
use std::fmt::Write as _;

/// Curve files of a study: `curve` with `extra` branches drawn beside it.
pub(super) struct CurvePlot<'a> {
    pub name: &'a str,
    pub backlash: f64,
    pub xlabel: &'a str,
    pub overlay: Option<SweepOverlay<'a>>,
}

pub(super) fn curve_files(
    plot: CurvePlot,
    curve: &Curve,
    extra: &[&Curve],
) -> Result<Vec<(String, Vec<u8>)>, StudyError> {
    let name = plot.name;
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
        ev.row(&[serde_name(&e.kind), e.detail.clone(), f(e.lambda), f(e.omega), f(e.x_max), f(e.x_min)]);
    }
    let svg = curve_svg(curve, extra, plot.backlash, name, plot.xlabel, plot.overlay)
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
        S::Closed => "it came back to its start (a closed curve)".into(),
        S::Rejoined => "it came back to the branch it was switched from (its subharmonic part vanished)".into(),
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
            serde_name(&c.stop),
            f(c.norm_limit),
            last.map_or(String::new(), |p| f(p.omega)),
            last.map_or(String::new(), |p| f(p.x_max)),
            last.map_or(String::new(), |p| f(p.x_min)),
        ]);
    }
    csv.into_bytes()
}

pub(super) fn md_events(md: &mut String, curve: &Curve, pname: &str) {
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
