//! Design maps: impact regimes over (Omega, p) for one other parameter p.
//!
//! For every value of p (a row) the frequency-response curve over the Omega
//! range is traced by continuation (with stability), and each grid frequency
//! of the row collects *every* branch segment that crosses it, so coexisting
//! responses are counted, not only the one a sweep lands on. A cell records
//! the number of stable responses, the worst and best regime among them, the
//! largest peak-to-peak `x_max - x_min`, and whether a stable period-2 response
//! (from branch switching at a period doubling) exists. The row's located
//! fold and grazing events are the boundary points at that p, to solver
//! accuracy in Omega.
//!
//! Rows are independent: they run in parallel (rayon) and are written in row
//! order, so the output does not depend on the thread count; `--shard K/N`
//! runs rows `i` with `i % N == K - 1`, and merging the shards' CSVs sorted by
//! row reproduces the unsharded files byte for byte.
//!
//! Between the rows, the grazing boundaries (x_min = b: impacts begin;
//! x_min = -b: back-side impacts begin) and the folds (jumps) are traced as
//! curves in the (Omega, p) plane by two-parameter continuation
//! ([`ihbm::grazing`], [`ihbm::fold`]) over the whole p range, each with a
//! point corrected exactly onto every row, so a curve can be checked against
//! the row's located events ([`curve_agreement`]).

use crate::checkpoint::Checkpoint;
use crate::output::{f, Csv};
use ihbm::continuation::StopReason;
use ihbm::{Curve, CurveOptions, EventKind, GearParams, Parameter, Regime};
use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One cell of the map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    pub row: usize,
    pub col: usize,
    pub p: f64,
    pub omega: f64,
    pub stable_count: usize,
    pub worst: Option<Regime>,
    pub best: Option<Regime>,
    pub max_peak_to_peak: f64,
    pub stable_period2: bool,
}

pub use ihbm::map_row::{curve_agreement, nearest_on_curves, BoundaryCurve, BoundaryPoint};

/// The rows' results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RowResult {
    pub cells: Vec<Cell>,
    pub boundary: Vec<BoundaryPoint>,
}

/// Stable responses of `curve` at `omega`: `(regime, peak-to-peak)` per crossing
/// segment (linear interpolation between the two stable ends).
fn crossings(curve: &Curve, omega: f64, b: f64) -> Vec<(Regime, f64)> {
    ihbm::map_row::stable_segments(&curve.points, omega, |q| (q.omega, q.stable))
        .into_iter()
        .map(|(p0, p1, t)| {
            let x_min = p0.x_min + t * (p1.x_min - p0.x_min);
            let x_max = p0.x_max + t * (p1.x_max - p0.x_max);
            (Regime::classify(x_min, b), x_max - x_min)
        })
        .collect()
}

/// Compute one row.
pub fn row(
    params: &GearParams,
    parameter: Parameter,
    p: f64,
    row: usize,
    omegas: &[f64],
    opts: &CurveOptions,
) -> Result<RowResult, String> {
    let mut par = params.clone();
    par.set(parameter, p);
    // rows run in parallel: their curves keep their monitors on their own threads
    let opts = &CurveOptions { monitor_threads: Some(0), ..*opts };
    let (lo, hi) = (omegas[0], omegas[omegas.len() - 1]);
    let curve = ihbm::frequency_response(&par, lo, hi, opts)
        .map_err(|e| format!("row {row} ({} = {p}): {e}", parameter.name()))?;
    let mut period2: Vec<Curve> = Vec::new();
    if let Some(pd) = curve.events.iter().find(|e| e.kind == EventKind::PeriodDoubling) {
        if let Ok(c2) = ihbm::switch_at_period_doubling(&par, pd, opts.nu, lo, hi, opts) {
            period2.push(c2);
        }
    }
    let b = par.backlash;
    let cells = omegas
        .iter()
        .enumerate()
        .map(|(col, &w)| {
            let resp = crossings(&curve, w, b);
            let stable2 = period2.iter().any(|c| !crossings(c, w, b).is_empty());
            let worst = resp.iter().map(|r| r.0).max();
            let best = resp.iter().map(|r| r.0).min();
            let max_pp = resp.iter().map(|r| r.1).fold(0.0f64, f64::max);
            Cell {
                row,
                col,
                p,
                omega: w,
                stable_count: resp.len(),
                worst,
                best,
                max_peak_to_peak: max_pp,
                stable_period2: stable2,
            }
        })
        .collect();
    Ok(RowResult { cells, boundary: ihbm::map_row::spur_row_boundary(&curve, row, p) })
}

/// Compute the rows of a shard (`shard = (k, n)`, 1-based k) in parallel, in row order.
pub fn compute(
    params: &GearParams,
    parameter: Parameter,
    ps: &[f64],
    omegas: &[f64],
    opts: &CurveOptions,
    shard: (usize, usize),
) -> Result<Vec<RowResult>, String> {
    compute_with(params, parameter, ps, omegas, opts, shard, None, &ProgressBar::hidden())
}

/// [`compute`] with a checkpoint (each finished row is stored as `row<i>`, and
/// rows already stored are loaded instead of computed) and a row progress bar.
pub fn compute_with(
    params: &GearParams,
    parameter: Parameter,
    ps: &[f64],
    omegas: &[f64],
    opts: &CurveOptions,
    shard: (usize, usize),
    checkpoint: Option<&Checkpoint>,
    progress: &ProgressBar,
) -> Result<Vec<RowResult>, String> {
    let rows: Vec<usize> = (0..ps.len()).filter(|i| i % shard.1 == shard.0 - 1).collect();
    progress.set_length(rows.len() as u64);
    rows.par_iter()
        .map(|&i| {
            let unit = format!("row{i}");
            if let Some(r) = checkpoint.and_then(|c| c.load::<RowResult>(&unit)) {
                progress.inc(1);
                return Ok(r);
            }
            let r = row(params, parameter, ps[i], i, omegas, opts)?;
            if let Some(c) = checkpoint {
                c.store(&unit, &r).map_err(|e| e.to_string())?;
            }
            progress.inc(1);
            Ok(r)
        })
        .collect()
}

fn parse_regime(s: &str) -> Result<Option<Regime>, String> {
    match s {
        "none" => Ok(None),
        "no_impact" => Ok(Some(Regime::NoImpact)),
        "single_sided" => Ok(Some(Regime::SingleSided)),
        "double_sided" => Ok(Some(Regime::DoubleSided)),
        other => Err(format!("unknown regime {other:?}")),
    }
}

/// Read the cells and boundary CSVs (as written by [`cells_csv`] and
/// [`boundary_csv`], floats lossless) back into rows.
pub fn parse_rows(cells: &str, boundary: &str) -> Result<Vec<RowResult>, String> {
    let mut rows: Vec<RowResult> = Vec::new();
    let bad = |what: &str, l: &str| format!("bad {what} line {l:?}");
    for l in cells.lines().skip(1) {
        let v: Vec<&str> = l.split(',').collect();
        if v.len() != 9 {
            return Err(bad("cells", l));
        }
        let num = |k: usize| v[k].parse::<f64>().map_err(|_| bad("cells", l));
        let int = |k: usize| v[k].parse::<usize>().map_err(|_| bad("cells", l));
        let cell = Cell {
            row: int(0)?,
            col: int(1)?,
            p: num(2)?,
            omega: num(3)?,
            stable_count: int(4)?,
            worst: parse_regime(v[5])?,
            best: parse_regime(v[6])?,
            max_peak_to_peak: num(7)?,
            stable_period2: v[8].parse().map_err(|_| bad("cells", l))?,
        };
        match rows.last_mut() {
            Some(r) if r.cells[0].row == cell.row => r.cells.push(cell),
            _ => rows.push(RowResult { cells: vec![cell], boundary: Vec::new() }),
        }
    }
    for l in boundary.lines().skip(1) {
        let v: Vec<&str> = l.split(',').collect();
        if v.len() != 5 {
            return Err(bad("boundary", l));
        }
        let b = BoundaryPoint {
            row: v[0].parse().map_err(|_| bad("boundary", l))?,
            p: v[1].parse().map_err(|_| bad("boundary", l))?,
            kind: v[2].to_string(),
            detail: v[3].to_string(),
            omega: v[4].parse().map_err(|_| bad("boundary", l))?,
            element: None,
        };
        let r =
            rows.iter_mut().find(|r| r.cells[0].row == b.row).ok_or_else(|| bad("boundary (row without cells)", l))?;
        r.boundary.push(b);
    }
    Ok(rows)
}

fn regime_name(r: Option<Regime>) -> &'static str {
    r.map(|r| r.as_str()).unwrap_or("none")
}

/// Cells CSV (header + rows in row/column order).
pub fn cells_csv(rows: &[RowResult]) -> String {
    let mut csv = Csv::new(&[
        "row",
        "col",
        "p",
        "omega",
        "stable_count",
        "worst_regime",
        "best_regime",
        "max_peak_to_peak",
        "stable_period2",
    ]);
    for c in rows.iter().flat_map(|r| r.cells.iter()) {
        csv.row(&[
            c.row.to_string(),
            c.col.to_string(),
            f(c.p),
            f(c.omega),
            c.stable_count.to_string(),
            regime_name(c.worst).into(),
            regime_name(c.best).into(),
            f(c.max_peak_to_peak),
            c.stable_period2.to_string(),
        ]);
    }
    csv.into_string()
}

/// Boundary-point CSV.
pub fn boundary_csv(rows: &[RowResult]) -> String {
    let mut csv = Csv::new(&["row", "p", "kind", "detail", "omega"]);
    for b in rows.iter().flat_map(|r| r.boundary.iter()) {
        csv.row(&[b.row.to_string(), f(b.p), b.kind.clone(), b.detail.clone(), f(b.omega)]);
    }
    csv.into_string()
}

/// Merge shard CSVs (same header) into the unsharded file: data lines sorted
/// by their leading row (and column) numbers, stable otherwise.
pub fn merge_csv(parts: &[String]) -> Result<String, String> {
    let header = parts.first().and_then(|p| p.lines().next()).ok_or("no shard files")?.to_string();
    let mut lines: Vec<(usize, usize, usize, String)> = Vec::new();
    for (k, part) in parts.iter().enumerate() {
        let mut it = part.lines();
        if it.next() != Some(header.as_str()) {
            return Err(format!("shard {k} has a different header"));
        }
        for l in it {
            let mut fields = l.split(',');
            let row: usize = fields.next().and_then(|v| v.parse().ok()).ok_or(format!("shard {k}: bad line {l:?}"))?;
            let second: usize = fields.next().and_then(|v| v.parse().ok()).unwrap_or(0);
            lines.push((row, if header.starts_with("row,col") { second } else { 0 }, lines.len(), l.to_string()));
        }
    }
    lines.sort_by_key(|l| (l.0, l.1, l.2));
    let mut out = header;
    out.push('\n');
    for l in lines {
        out.push_str(&l.3);
        out.push('\n');
    }
    Ok(out)
}

/// Fold and grazing curves through the map ([`ihbm::map_row::boundary_curves`]
/// with the rows' frequency responses); `boundary` holds the rows' located
/// events (all rows), so the result does not depend on sharding.
pub fn boundary_curves(
    params: &GearParams,
    parameter: Parameter,
    ps: &[f64],
    omegas: &[f64],
    opts: &CurveOptions,
    boundary: &[BoundaryPoint],
) -> Result<Vec<BoundaryCurve>, String> {
    let omega_range = (omegas[0], omegas[omegas.len() - 1]);
    let seeder = ihbm::map_row::SpurSeeder { params, parameter, omega_range, opts };
    ihbm::map_row::boundary_curves(&seeder, ps, boundary)
}

pub fn stop_name(s: StopReason) -> &'static str {
    match s {
        StopReason::RangeEnd => "range_end",
        StopReason::StepBelowMinimum => "step_below_minimum",
        StopReason::PointLimit => "point_limit",
        StopReason::NormLimit => "norm_limit",
        StopReason::Closed => "closed",
        StopReason::Rejoined => "rejoined",
    }
}

/// Boundary-curve CSV: one line per point; `row` is the map row a point lies
/// exactly on (empty between rows).
pub fn curves_csv(curves: &[BoundaryCurve]) -> String {
    let mut csv = Csv::new(&["curve", "kind", "detail", "seed_row", "start_stop", "end_stop", "row", "p", "omega"]);
    for c in curves {
        for q in &c.points {
            csv.row(&[
                c.id.to_string(),
                c.kind.into(),
                c.detail.clone(),
                c.seed_row.to_string(),
                stop_name(c.stops[0]).into(),
                stop_name(c.stops[1]).into(),
                q.station.map(|r| r.to_string()).unwrap_or_default(),
                f(q.p),
                f(q.omega),
            ]);
        }
    }
    csv.into_string()
}

/// Everything an unsharded (or merged) map writes besides the header: the band
/// table and curve agreement (markdown), and the files cells CSV, boundary CSV,
/// boundary-curve CSV and the map SVG.
pub fn full_outputs(
    name: &str,
    params: &GearParams,
    parameter: Parameter,
    pname: &str,
    ps: &[f64],
    omegas: &[f64],
    opts: &CurveOptions,
    rows: &[RowResult],
) -> Result<(String, crate::output::OutputFiles), String> {
    use std::fmt::Write as _;
    let mut md = String::new();
    // per row: where the worst stable regime changes, and how the parameter shrinks the impact band
    let _ = writeln!(md, "| {pname} | Omega range with double-sided impacts (worst stable) | with any impacts | cells with coexisting stable responses |\n|---|---|---|---|");
    for r in rows {
        let band = |pred: &dyn Fn(&Cell) -> bool| {
            let w: Vec<f64> = r.cells.iter().filter(|c| pred(c)).map(|c| c.omega).collect();
            match (w.first(), w.last()) {
                (Some(a), Some(b)) => format!("{a:.3} .. {b:.3} ({} cells)", w.len()),
                _ => "none".into(),
            }
        };
        let p_row = r.cells.first().map(|c| c.p).unwrap_or(f64::NAN);
        let _ = writeln!(
            md,
            "| {:.4} | {} | {} | {} |",
            p_row,
            band(&|c| c.worst == Some(Regime::DoubleSided)),
            band(&|c| c.worst.is_some_and(|w| w != Regime::NoImpact)),
            r.cells.iter().filter(|c| c.stable_count > 1).count()
        );
    }
    md.push('\n');
    let boundary: Vec<BoundaryPoint> = rows.iter().flat_map(|r| r.boundary.iter().cloned()).collect();
    let curves = boundary_curves(params, parameter, ps, omegas, opts, &boundary)?;
    let (on, all, worst) = curve_agreement(&curves, &boundary);
    let count = |k: &str| curves.iter().filter(|c| c.kind == k).count();
    let _ = writeln!(
        md,
        "{} fold and {} grazing boundaries traced as curves by two-parameter continuation (`{name}_curves.csv`); \
         {on} of the {all} fold/grazing events located on the rows lie on a curve, max |Omega_curve - Omega_row| = {worst:.1e}.\n",
        count("fold"),
        count("grazing"),
    );
    for c in &curves {
        let (pmin, pmax) =
            c.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q.p), b.max(q.p)));
        let _ = writeln!(
            md,
            "- curve {}: {} `{}` from row {}, {pname} {pmin:.4} .. {pmax:.4}, ends: {} / {}",
            c.id,
            c.kind,
            c.detail,
            c.seed_row,
            stop_name(c.stops[0]),
            stop_name(c.stops[1])
        );
    }
    md.push('\n');
    let svg = crate::plot::map_svg(name, pname, rows, &curves)?;
    let files = vec![
        (format!("{name}_cells.csv"), cells_csv(rows).into_bytes()),
        (format!("{name}_boundary.csv"), boundary_csv(rows).into_bytes()),
        (format!("{name}_curves.csv"), curves_csv(&curves).into_bytes()),
        (format!("{name}.svg"), svg.into_bytes()),
    ];
    let _ = writeln!(md, "![{name}]({name}.svg)\n");
    Ok((md, files))
}

/// The first of a merged map's output `files` whose cells or boundary table
/// is not byte for byte the table read back from the shards (`cells`,
/// `boundary`), if any.
pub(crate) fn unfaithful_table<'a>(files: &'a [(String, Vec<u8>)], cells: &str, boundary: &str) -> Option<&'a str> {
    files.iter().find_map(|(file, bytes)| {
        let expect = if file.ends_with("_cells.csv") {
            Some(cells)
        } else if file.ends_with("_boundary.csv") {
            Some(boundary)
        } else {
            None
        };
        expect.is_some_and(|e| e.as_bytes() != bytes.as_slice()).then_some(file.as_str())
    })
}
