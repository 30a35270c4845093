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
//! x_min = -b: back-side impacts begin) are traced as curves in the (Omega, p)
//! plane by two-parameter continuation ([`ihbm::grazing`]), from the events
//! of the middle row to both ends of the p range. Fold curves are not traced
//! yet (their located points per row are in the boundary CSV).

use crate::output::f;
use ihbm::{Curve, CurveOptions, EventKind, GearParams, Parameter, Regime};
use rayon::prelude::*;

/// One cell of the map.
#[derive(Debug, Clone, PartialEq)]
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

/// A boundary point: a located event of a row.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryPoint {
    pub row: usize,
    pub p: f64,
    pub kind: &'static str,
    pub detail: String,
    pub omega: f64,
}

/// The rows' results.
pub struct RowResult {
    pub cells: Vec<Cell>,
    pub boundary: Vec<BoundaryPoint>,
}

/// Stable responses of `curve` at `omega`: `(regime, peak-to-peak)` per crossing
/// segment (linear interpolation between the two stable ends).
fn crossings(curve: &Curve, omega: f64, b: f64) -> Vec<(Regime, f64)> {
    let mut out = Vec::new();
    for w in curve.points.windows(2) {
        let (p0, p1) = (&w[0], &w[1]);
        if (p0.omega - omega) * (p1.omega - omega) <= 0.0 && p0.omega != p1.omega && p0.stable && p1.stable {
            let t = (omega - p0.omega) / (p1.omega - p0.omega);
            let x_min = p0.x_min + t * (p1.x_min - p0.x_min);
            let x_max = p0.x_max + t * (p1.x_max - p0.x_max);
            out.push((Regime::classify(x_min, b), x_max - x_min));
        }
    }
    out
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
    let boundary = curve
        .events
        .iter()
        .filter(|e| e.kind != EventKind::PeriodDoubling)
        .map(|e| BoundaryPoint {
            row,
            p,
            kind: if e.kind == EventKind::Fold { "fold" } else { "grazing" },
            detail: e.detail.clone(),
            omega: e.omega,
        })
        .collect();
    Ok(RowResult { cells, boundary })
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
    let rows: Vec<usize> = (0..ps.len()).filter(|i| i % shard.1 == shard.0 - 1).collect();
    rows.par_iter().map(|&i| row(params, parameter, ps[i], i, omegas, opts)).collect()
}

fn regime_name(r: Option<Regime>) -> &'static str {
    r.map(|r| r.as_str()).unwrap_or("none")
}

/// Cells CSV (header + rows in row/column order).
pub fn cells_csv(rows: &[RowResult]) -> String {
    let mut s = String::from("row,col,p,omega,stable_count,worst_regime,best_regime,max_peak_to_peak,stable_period2\n");
    for r in rows {
        for c in &r.cells {
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{},{}\n",
                c.row,
                c.col,
                f(c.p),
                f(c.omega),
                c.stable_count,
                regime_name(c.worst),
                regime_name(c.best),
                f(c.max_peak_to_peak),
                c.stable_period2
            ));
        }
    }
    s
}

/// Boundary-point CSV.
pub fn boundary_csv(rows: &[RowResult]) -> String {
    let mut s = String::from("row,p,kind,detail,omega\n");
    for r in rows {
        for b in &r.boundary {
            s.push_str(&format!("{},{},{},{},{}\n", b.row, f(b.p), b.kind, b.detail, f(b.omega)));
        }
    }
    s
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

/// A grazing boundary traced as a curve: `(p, Omega)` points, ordered along it.
pub struct BoundaryCurve {
    pub id: usize,
    pub detail: String,
    pub points: Vec<ihbm::grazing::GrazingPoint>,
}

/// Grazing curves through the grazing events of the row at `ps[mid]`, traced to both ends.
pub fn grazing_curves(
    params: &GearParams,
    parameter: Parameter,
    ps: &[f64],
    omegas: &[f64],
    opts: &CurveOptions,
) -> Result<Vec<BoundaryCurve>, String> {
    let mid = ps.len() / 2;
    let mut par = params.clone();
    par.set(parameter, ps[mid]);
    let (lo, hi) = (omegas[0], omegas[omegas.len() - 1]);
    let curve = ihbm::frequency_response(&par, lo, hi, opts).map_err(|e| e.to_string())?;
    let (pmin, pmax) = (ps[0].min(ps[ps.len() - 1]), ps[0].max(ps[ps.len() - 1]));
    let mut out = Vec::new();
    for (id, ev) in curve.events.iter().filter(|e| e.kind == EventKind::Grazing).enumerate() {
        let mut pts = Vec::new();
        for end in [pmin, pmax] {
            if end == ps[mid] {
                continue;
            }
            let half = ihbm::grazing::trace_grazing(params, parameter, ps[mid], ev, opts.nu, end, opts.continuation)
                .map_err(|e| e.to_string())?;
            if end == pmin {
                pts.extend(half.into_iter().rev());
            } else {
                pts.extend(half.into_iter().skip(usize::from(!pts.is_empty())));
            }
        }
        out.push(BoundaryCurve { id, detail: ev.detail.clone(), points: pts });
    }
    Ok(out)
}

/// Grazing-curve CSV.
pub fn curves_csv(curves: &[BoundaryCurve]) -> String {
    let mut s = String::from("curve,detail,p,omega\n");
    for c in curves {
        for p in &c.points {
            s.push_str(&format!("{},{},{},{}\n", c.id, c.detail, f(p.p), f(p.omega)));
        }
    }
    s
}
