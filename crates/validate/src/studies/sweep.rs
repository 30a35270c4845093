//! `kind = "sweep"`: the brute-force RK45 sweep up and down in Omega, each
//! frequency started from the previous one's final state and integrated to a
//! steady state; every finished frequency is a checkpoint unit.

use super::{Runner, Section, StudyError};
use crate::checkpoint::Checkpoint;
use crate::output::{f, Csv};
use gearsim::periodic::SteadyOptions;
use gearsim::sweep::{sweep_from, SweepPoint};
use ihbm::GearParams;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// `(omega, x_max, x_min)` of every sweep point.
pub(super) type SweepRows = Vec<(f64, f64, f64)>;

/// Both sweep directions: rows for plots, the CSV, the points themselves.
pub(super) struct Sweeps {
    pub up: SweepRows,
    pub down: SweepRows,
    pub csv: Vec<u8>,
    /// The sweep points up and down.
    pub points: (Vec<SweepPoint>, Vec<SweepPoint>),
}

/// One finished sweep frequency and the state the next one starts from (a checkpoint unit).
#[derive(Serialize, Deserialize)]
struct SweepStep {
    point: SweepPoint,
    y: [f64; 2],
}

/// The points of an interrupted sweep stored in `ck`, for the leading frequencies of `omegas`.
fn resumed_points(ck: &Checkpoint, omegas: &[f64], unit: &str) -> (Vec<SweepPoint>, Option<[f64; 2]>) {
    let mut points = Vec::new();
    let mut y = None;
    while let Some(step) = omegas
        .get(points.len())
        .and_then(|w| ck.load::<SweepStep>(&format!("{unit}_{}", points.len())).filter(|s| s.point.omega == *w))
    {
        y = Some(step.y);
        points.push(step.point);
    }
    (points, y)
}

/// One sweep direction, continued from its checkpoint (unit `<unit>_<k>` for
/// frequency `k`, stored as soon as it is done).
fn sweep_direction(r: &Runner, omegas: &[f64], so: &SteadyOptions, unit: &str) -> Result<Vec<SweepPoint>, StudyError> {
    let p: &GearParams = r.params();
    let (mut points, resumed_y) = r.ck.map_or((Vec::new(), None), |c| resumed_points(c, omegas, unit));
    let y0 = resumed_y.unwrap_or([p.backlash + p.f0, 0.0]);
    let first = points.len();
    let mut store_err = None;
    let rest = sweep_from(p, &omegas[first..], y0, so, |new, y| {
        if let (Some(c), None, Some(point)) = (r.ck, &store_err, new.last()) {
            let name = format!("{unit}_{}", first + new.len() - 1);
            if let Err(e) = c.store(&name, &SweepStep { point: point.clone(), y }) {
                store_err = Some(e);
            }
        }
    })
    .map_err(|source| StudyError::Simulation { study: r.name.into(), source })?;
    if let Some(source) = store_err {
        return Err(r.checkpoint_error(source));
    }
    points.extend(rest);
    Ok(points)
}

/// The sweep CSV (one line per frequency and direction) and the plot rows.
fn sweep_table(up: &[SweepPoint], down: &[SweepPoint]) -> (SweepRows, SweepRows, Vec<u8>) {
    let mut csv = Csv::new(&["direction", "omega", "order", "x_max", "x_min", "periods"]);
    let mut rows = |dir: &str, pts: &[SweepPoint]| -> SweepRows {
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
    let u = rows("up", up);
    let d = rows("down", down);
    (u, d, csv.into_bytes())
}

/// Sweep up and down over `n` frequencies between `from` and `to`.
pub(super) fn run_sweeps(r: &Runner, from: f64, to: f64, n: usize) -> Result<Sweeps, StudyError> {
    let (lo, hi) = (from.min(to), from.max(to));
    let up_w = crate::generic::linspace(lo, hi, n);
    let down_w: Vec<f64> = up_w.iter().rev().cloned().collect();
    let so = SteadyOptions {
        sim: gearsim::SimOptions { rtol: 1e-9, atol: 1e-11, ..Default::default() },
        tol: 1e-7,
        ..Default::default()
    };
    // the two directions are independent: one thread each (faer stays sequential inside)
    let (up, down) =
        rayon::join(|| sweep_direction(r, &up_w, &so, "sweep_up"), || sweep_direction(r, &down_w, &so, "sweep_down"));
    let (up, down) = (up?, down?);
    let (u, d, csv) = sweep_table(&up, &down);
    Ok(Sweeps { up: u, down: d, csv, points: (up, down) })
}

pub(super) fn run(r: &Runner, from: f64, to: f64, points: usize) -> Result<Section, StudyError> {
    let s = run_sweeps(r, from, to, points)?;
    let mut md = format!("## {}: RK45 sweep up and down, Omega {from} .. {to}\n\n", r.name);
    md.push_str("| Omega | x_max up | x_min up | x_max down | x_min down |\n|---|---|---|---|---|\n");
    for (a, b) in s.up.iter().zip(s.down.iter().rev()) {
        let _ = writeln!(md, "| {:.5} | {:.6} | {:.6} | {:.6} | {:.6} |", a.0, a.1, a.2, b.1, b.2);
    }
    md.push('\n');
    Ok(Section { markdown: md, files: vec![(format!("{}.csv", r.name), s.csv)], passed: None })
}
