//! Basins of attraction of the generic model over a grid of initial states
//! (docs/theory.md 8.5).
//!
//! Two components `a`, `b` of the state `y = (q, q')` at `t = 0` run over a
//! grid of nodes `y_a = a_0 + c (a_1 - a_0) / (n_a - 1)`,
//! `y_b = b_0 + r (b_1 - b_0) / (n_b - 1)` (column `c`, row `r`), the others
//! fixed at a base state. Every cell is integrated through the stroboscopic
//! map `y_{m+1} = P(y_m)` until it settles on a period-`p` orbit
//! (`|y_m - y_{m-p}| < tol` for the last `p` points, `p <= max_order`, the
//! detection of [`crate::periodic`]) or the bound of `max_periods` runs out.
//! A settled cell is described by `(p, x_max, x_min)`, the extrema over `p`
//! periods of the deflection `u_0` of element 0 (of the coordinate `q_0`
//! when the model has no element), and the cells are clustered, in row-major
//! order, into distinct attractors: a cell joins the first attractor with the
//! same `p` and both extrema within `cluster_tol`, else founds a new one.
//!
//! Settling to `tol` costs most of a cell's periods: from a distance `d` a
//! stable orbit with largest multiplier modulus `r` needs `log(tol/d)/log r`
//! more. So a survey (every `s`-th node in both directions) is settled in
//! full first, and every other cell is assigned to a surveyed attractor as
//! soon as its stroboscopic state comes within the capture radius
//! `capture (1 + max|y*|)` of the attractor's nearest point `y*` for two
//! periods running, the distance falling at each; cells that are never captured are settled in
//! full and clustered as above (so attractors the survey missed are found).
//! Capture assumes the capture ball lies inside the basin, true for a stable
//! orbit away from a bifurcation; `capture = 0` settles every cell in full.
//!
//! Cells run in parallel (rayon); each is a deterministic function of its
//! initial state and the clustering is sequential, so the result is the same
//! for any thread count.

use crate::model_ode::ModelOde;
use crate::model_periodic::ModelPeriodicError;
use crate::model_sim::ModelSim;
use crate::periodic::detect_period;
use crate::sim::SimOptions;
use gearmodel::Model;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use thiserror::Error;

/// The cell id of a cell that did not settle within the bound.
pub const NOT_SETTLED: i64 = -1;

/// Failures of a basin computation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BasinError {
    #[error("basin grid `{field}`: {reason}")]
    Grid { field: &'static str, reason: String },
    #[error("basin option `{field}`: {reason}")]
    Option { field: &'static str, reason: String },
    #[error("cell (row {row}, column {column}): {source}")]
    Cell { row: usize, column: usize, source: ModelPeriodicError },
}

/// The grid of initial states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BasinGrid {
    /// The state `y(0)` every cell starts from, except its two varied components.
    pub base: Vec<f64>,
    /// The varied components: `axes[0]` along a row (columns), `axes[1]` down the rows.
    pub axes: [usize; 2],
    /// `[from, to]` of each varied component.
    pub ranges: [(f64, f64); 2],
    /// Nodes along each axis `[columns, rows]`.
    pub nodes: [usize; 2],
}

impl BasinGrid {
    /// The spur-pair-style grid over `(q_0, q_0')` of a model of `n` coordinates, rest at zero.
    pub fn position_velocity(n: usize, x: (f64, f64), v: (f64, f64), nodes: [usize; 2]) -> Self {
        BasinGrid { base: vec![0.0; 2 * n], axes: [0, n], ranges: [x, v], nodes }
    }

    /// The value of node `k` of axis `a`.
    pub fn node(&self, a: usize, k: usize) -> f64 {
        let (lo, hi) = self.ranges[a];
        if self.nodes[a] <= 1 {
            return 0.5 * (lo + hi);
        }
        lo + (hi - lo) * k as f64 / (self.nodes[a] - 1) as f64
    }

    /// The initial state of cell `(row, column)`.
    pub fn state(&self, row: usize, column: usize) -> Vec<f64> {
        let mut y = self.base.clone();
        y[self.axes[0]] = self.node(0, column);
        y[self.axes[1]] = self.node(1, row);
        y
    }

    fn check(&self, model: &Model) -> Result<(), BasinError> {
        let bad = |field, reason: String| Err(BasinError::Grid { field, reason });
        let d = 2 * model.dof();
        if self.base.len() != d {
            return bad("base", format!("{} entries, the state has {d}", self.base.len()));
        }
        if self.axes.iter().any(|&a| a >= d) || self.axes[0] == self.axes[1] {
            return bad("axes", format!("{:?}: two different components below {d}", self.axes));
        }
        if self.nodes.contains(&0) {
            return bad("nodes", "every axis needs at least one node".into());
        }
        if self.ranges.iter().any(|(a, b)| !(a.is_finite() && b.is_finite())) {
            return bad("ranges", "must be finite".into());
        }
        Ok(())
    }
}

/// Options of [`basins`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BasinOptions {
    pub sim: SimOptions,
    /// Most forcing periods per cell.
    pub max_periods: usize,
    /// Stroboscopic settling tolerance (max norm).
    pub tol: f64,
    pub max_order: usize,
    /// Two settled cells are on the same attractor when `p` agrees and both extrema are this close.
    pub cluster_tol: f64,
    /// Capture radius, relative to `1 + max |y*|` of the stroboscopic point
    /// `y*` it is measured from; `0` settles every cell in full.
    pub capture: f64,
    /// Survey stride `s`: cells with `row % s == 0` and `column % s == 0` are
    /// settled in full first; `0` picks `s` so the survey has about 16 x 16 cells.
    pub survey_stride: usize,
}

impl Default for BasinOptions {
    fn default() -> Self {
        BasinOptions {
            sim: SimOptions { rtol: 1e-9, atol: 1e-11, ..SimOptions::default() },
            max_periods: 1500,
            tol: 1e-7,
            max_order: 8,
            cluster_tol: 1e-4,
            capture: 5e-2,
            survey_stride: 0,
        }
    }
}

impl BasinOptions {
    fn check(&self) -> Result<(), BasinError> {
        let bad = |field, reason: String| Err(BasinError::Option { field, reason });
        if !(self.capture >= 0.0 && self.capture.is_finite()) {
            return bad("capture", format!("{}: must be finite and >= 0", self.capture));
        }
        if !(self.tol > 0.0 && self.tol.is_finite() && self.cluster_tol > 0.0 && self.cluster_tol.is_finite()) {
            return bad("tol", format!("tol {} and cluster_tol {} must be finite and > 0", self.tol, self.cluster_tol));
        }
        if self.max_order == 0 || self.max_periods == 0 {
            return bad("max_order", "max_order and max_periods must be at least 1".into());
        }
        Ok(())
    }

    fn stride(&self, nodes: [usize; 2]) -> usize {
        if self.survey_stride > 0 {
            return self.survey_stride;
        }
        ((nodes[0].max(nodes[1]) as f64 / 16.0).round() as usize).max(1)
    }
}

/// A distinct attractor found on the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attractor {
    pub id: usize,
    pub period_multiple: usize,
    /// Extrema of element 0's deflection (coordinate 0 without elements), from its first cell.
    pub x_max: f64,
    pub x_min: f64,
    /// The stroboscopic state `y(m T)` its first cell settled at.
    pub strobe: Vec<f64>,
    /// All `period_multiple` stroboscopic states of the orbit, `strobe` first.
    pub points: Vec<Vec<f64>>,
    pub cells: usize,
    /// Of `cells`, those assigned by capture (the rest settled in full).
    pub captured: usize,
}

/// The basins on a grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Basins {
    pub omega: f64,
    pub grid: BasinGrid,
    pub attractors: Vec<Attractor>,
    /// `cells[row][column]`: the attractor id, or [`NOT_SETTLED`].
    pub cells: Vec<Vec<i64>>,
    /// `fractions[i]`: share of the grid in the basin of `attractors[i]`.
    pub fractions: Vec<f64>,
    /// Share of the grid that did not settle within the bound.
    pub not_settled_fraction: f64,
    /// The survey stride used.
    pub survey_stride: usize,
}

/// Where one cell ended.
#[derive(Debug, Clone, PartialEq)]
enum CellOutcome {
    Settled {
        period: usize,
        x_max: f64,
        x_min: f64,
        points: Vec<Vec<f64>>,
    },
    /// Came within the capture radius of this surveyed attractor, approaching it.
    Captured(usize),
    NotSettled,
}

/// An attractor a cell can be captured by: its id and stroboscopic points.
struct Target<'a> {
    id: usize,
    points: &'a [Vec<f64>],
}

/// Tracks the distance of one trajectory to every target.
struct Capture<'a> {
    targets: &'a [Target<'a>],
    radius: f64,
    /// Distance to each target one and two periods before.
    last: Vec<[f64; 2]>,
}

impl<'a> Capture<'a> {
    fn new(targets: &'a [Target<'a>], radius: f64) -> Self {
        Capture { targets, radius, last: vec![[f64::INFINITY; 2]; targets.len()] }
    }

    /// The target `y` is captured by: within the radius of its nearest point
    /// for two periods running, the distance falling at both.
    fn check(&mut self, y: &[f64]) -> Option<usize> {
        let mut hit = None;
        for (t, last) in self.targets.iter().zip(self.last.iter_mut()) {
            let d = t.points.iter().map(|p| relative_distance(y, p)).fold(f64::INFINITY, f64::min);
            if d < last[0] && last[0] < last[1] && last[0] < self.radius && hit.is_none() {
                hit = Some(t.id);
            }
            *last = [d, last[0]];
        }
        hit
    }
}

fn relative_distance(y: &[f64], p: &[f64]) -> f64 {
    let scale = 1.0 + p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    y.iter().zip(p).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale
}

/// Iterate the stroboscopic map from `y0` until the cell is captured by one
/// of `targets` or settles on a period-`p` orbit (then its extrema over `p`
/// more periods), or the period bound runs out.
fn run_cell(
    model: &Model,
    omega: f64,
    y0: &[f64],
    targets: &[Target<'_>],
    opts: &BasinOptions,
) -> Result<CellOutcome, ModelPeriodicError> {
    let mut sim = ModelSim::new(ModelOde::new(model.clone(), omega)?, opts.sim);
    let period = TAU / omega;
    let mut capture = Capture::new(targets, opts.capture);
    // the distance of the start itself, so a capture needs two falls seen after it
    let _ = capture.check(y0);
    let mut strobe: Vec<Vec<f64>> = vec![y0.to_vec()];
    for k in 1..=opts.max_periods {
        let t0 = (k - 1) as f64 * period;
        let y = sim.run(t0, &strobe[strobe.len() - 1], k as f64 * period, f64::INFINITY)?.y;
        if let Some(id) = capture.check(&y) {
            return Ok(CellOutcome::Captured(id));
        }
        strobe.push(y);
        if let (Some(p), _) = detect_period(&strobe, opts.max_order, opts.tol) {
            let t0 = k as f64 * period;
            let r = sim.run(t0, &strobe[strobe.len() - 1], t0 + p as f64 * period, t0)?;
            let (x_max, x_min) = match (r.u_max.first(), r.u_min.first()) {
                (Some(a), Some(b)) => (*a, *b),
                _ => (r.q_max[0], r.q_min[0]),
            };
            let points = strobe.split_off(strobe.len() - p).into_iter().rev().collect();
            return Ok(CellOutcome::Settled { period: p, x_max, x_min, points });
        }
        if strobe.len() > 2 * opts.max_order + 2 {
            strobe.remove(0);
        }
    }
    Ok(CellOutcome::NotSettled)
}

/// Basins of attraction of `model` at `omega` over `grid`, in parallel over the cells.
///
/// Two passes: a survey of every `s`-th node in both directions settled in
/// full finds the attractors; every other cell then stops as soon as it
/// comes within the capture radius of a surveyed attractor's stroboscopic
/// point while approaching it, and is settled in full otherwise (which finds
/// attractors the survey missed). Both passes are deterministic and the
/// clustering runs in row-major order within each pass, so the result does
/// not depend on the thread count.
pub fn basins(model: &Model, omega: f64, grid: &BasinGrid, opts: &BasinOptions) -> Result<Basins, BasinError> {
    grid.check(model)?;
    opts.check()?;
    let [nc, nr] = grid.nodes;
    let s = opts.stride(grid.nodes);
    let (survey, rest): (Vec<usize>, Vec<usize>) = (0..nr * nc).partition(|k| (k / nc) % s == 0 && (k % nc) % s == 0);
    let mut attractors: Vec<Attractor> = Vec::new();
    let mut cells = vec![vec![NOT_SETTLED; nc]; nr];
    let first = run_cells(model, omega, grid, &survey, &[], opts)?;
    assign(&mut attractors, &mut cells, nc, first, opts.cluster_tol);
    let points: Vec<Vec<Vec<f64>>> = attractors.iter().map(|a| a.points.clone()).collect();
    let targets: Vec<Target<'_>> = points.iter().enumerate().map(|(id, p)| Target { id, points: p }).collect();
    let second = run_cells(model, omega, grid, &rest, &targets, opts)?;
    assign(&mut attractors, &mut cells, nc, second, opts.cluster_tol);
    let total = (nr * nc) as f64;
    let fractions: Vec<f64> = attractors.iter().map(|a| a.cells as f64 / total).collect();
    let settled: usize = attractors.iter().map(|a| a.cells).sum();
    let not_settled_fraction = (nr * nc - settled) as f64 / total;
    Ok(Basins { omega, grid: grid.clone(), attractors, cells, fractions, not_settled_fraction, survey_stride: s })
}

/// The outcomes of the cells `ks` (row-major indices), in parallel, in the order of `ks`.
fn run_cells(
    model: &Model,
    omega: f64,
    grid: &BasinGrid,
    ks: &[usize],
    targets: &[Target<'_>],
    opts: &BasinOptions,
) -> Result<Vec<(usize, CellOutcome)>, BasinError> {
    let nc = grid.nodes[0];
    ks.par_iter()
        .map(|&k| {
            let (row, column) = (k / nc, k % nc);
            run_cell(model, omega, &grid.state(row, column), targets, opts)
                .map(|o| (k, o))
                .map_err(|source| BasinError::Cell { row, column, source })
        })
        .collect()
}

/// Label the cells of `outcomes` (in their order), founding attractors as needed.
fn assign(
    attractors: &mut Vec<Attractor>,
    cells: &mut [Vec<i64>],
    nc: usize,
    outcomes: Vec<(usize, CellOutcome)>,
    tol: f64,
) {
    for (k, outcome) in outcomes {
        let id = match outcome {
            CellOutcome::Settled { period, x_max, x_min, points } => {
                cluster(attractors, period, x_max, x_min, points, tol)
            }
            CellOutcome::Captured(id) => {
                attractors[id].cells += 1;
                attractors[id].captured += 1;
                id
            }
            CellOutcome::NotSettled => continue,
        };
        cells[k / nc][k % nc] = id as i64;
    }
}

/// The id of the attractor `(period, x_max, x_min)` belongs to, founding a new one if none is within `tol`.
fn cluster(
    attractors: &mut Vec<Attractor>,
    period: usize,
    x_max: f64,
    x_min: f64,
    points: Vec<Vec<f64>>,
    tol: f64,
) -> usize {
    let same =
        |a: &Attractor| a.period_multiple == period && (a.x_max - x_max).abs() <= tol && (a.x_min - x_min).abs() <= tol;
    if let Some(a) = attractors.iter_mut().find(|a| same(a)) {
        a.cells += 1;
        return a.id;
    }
    let id = attractors.len();
    let strobe = points.first().cloned().unwrap_or_default();
    attractors.push(Attractor { id, period_multiple: period, x_max, x_min, strobe, points, cells: 1, captured: 0 });
    id
}

/// The index of the candidate `(period_multiple, x_max, x_min)` (e.g. the IHBM
/// orbits at the same frequency) that `attractor` is: same period multiple and
/// both extrema within `tol`, the nearest (max norm) if several are.
pub fn match_attractor(attractor: &Attractor, candidates: &[(usize, f64, f64)], tol: f64) -> Option<usize> {
    candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.0 == attractor.period_multiple)
        .map(|(i, c)| (i, (c.1 - attractor.x_max).abs().max((c.2 - attractor.x_min).abs())))
        .filter(|(_, d)| *d <= tol)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attractor(p: usize, hi: f64, lo: f64) -> Attractor {
        Attractor {
            id: 0,
            period_multiple: p,
            x_max: hi,
            x_min: lo,
            strobe: vec![],
            points: vec![],
            cells: 1,
            captured: 0,
        }
    }

    #[test]
    fn matching_needs_the_period_and_both_extrema() {
        let a = attractor(1, 3.0, 1.0);
        let c = [(2, 3.0, 1.0), (1, 3.0 + 5e-5, 1.0), (1, 3.0, 1.0 + 1e-5), (1, 3.5, 1.0)];
        assert_eq!(match_attractor(&a, &c, 1e-4), Some(2));
        assert_eq!(match_attractor(&a, &c[..2], 1e-4), Some(1));
        assert_eq!(match_attractor(&a, &c[..1], 1e-4), None);
        assert_eq!(match_attractor(&a, &c[3..], 1e-4), None);
    }

    #[test]
    fn clustering_is_by_first_member() {
        let mut at = Vec::new();
        assert_eq!(cluster(&mut at, 1, 2.0, 1.0, vec![], 1e-3), 0);
        assert_eq!(cluster(&mut at, 1, 2.0005, 1.0, vec![], 1e-3), 0);
        assert_eq!(cluster(&mut at, 2, 2.0, 1.0, vec![], 1e-3), 1);
        assert_eq!(cluster(&mut at, 1, 2.002, 1.0, vec![], 1e-3), 2);
        assert_eq!(at[0].cells, 2);
    }
}
