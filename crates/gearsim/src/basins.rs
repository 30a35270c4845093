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
//! Cells run in parallel (rayon); each is a deterministic function of its
//! initial state and the clustering is sequential, so the result is the same
//! for any thread count.

use crate::model_periodic::{steady_state_model, ModelPeriodicError};
use crate::periodic::SteadyOptions;
use crate::sim::SimOptions;
use gearmodel::Model;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The cell id of a cell that did not settle within the bound.
pub const NOT_SETTLED: i64 = -1;

/// Failures of a basin computation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BasinError {
    #[error("basin grid `{field}`: {reason}")]
    Grid { field: &'static str, reason: String },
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
}

impl Default for BasinOptions {
    fn default() -> Self {
        BasinOptions {
            sim: SimOptions { rtol: 1e-9, atol: 1e-11, ..SimOptions::default() },
            max_periods: 1500,
            tol: 1e-7,
            max_order: 8,
            cluster_tol: 1e-4,
        }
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
    pub cells: usize,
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
}

/// Where one cell ended.
#[derive(Debug, Clone, PartialEq)]
enum CellOutcome {
    Settled { period: usize, x_max: f64, x_min: f64, strobe: Vec<f64> },
    NotSettled,
}

fn run_cell(model: &Model, omega: f64, y0: &[f64], opts: &BasinOptions) -> Result<CellOutcome, ModelPeriodicError> {
    let so = SteadyOptions { sim: opts.sim, max_periods: opts.max_periods, tol: opts.tol, max_order: opts.max_order };
    match steady_state_model(model, omega, y0, &so) {
        Ok(st) => {
            let (x_max, x_min) = match (st.u_max.first(), st.u_min.first()) {
                (Some(a), Some(b)) => (*a, *b),
                _ => (st.q_max[0], st.q_min[0]),
            };
            Ok(CellOutcome::Settled { period: st.order, x_max, x_min, strobe: st.y })
        }
        Err(ModelPeriodicError::NotPeriodic { .. }) => Ok(CellOutcome::NotSettled),
        Err(e) => Err(e),
    }
}

/// Basins of attraction of `model` at `omega` over `grid`, in parallel over the cells.
pub fn basins(model: &Model, omega: f64, grid: &BasinGrid, opts: &BasinOptions) -> Result<Basins, BasinError> {
    grid.check(model)?;
    let [nc, nr] = grid.nodes;
    let outcomes: Vec<Result<CellOutcome, BasinError>> = (0..nr * nc)
        .into_par_iter()
        .map(|k| {
            let (row, column) = (k / nc, k % nc);
            run_cell(model, omega, &grid.state(row, column), opts).map_err(|source| BasinError::Cell {
                row,
                column,
                source,
            })
        })
        .collect();
    let mut attractors: Vec<Attractor> = Vec::new();
    let mut cells = vec![vec![NOT_SETTLED; nc]; nr];
    for (k, outcome) in outcomes.into_iter().enumerate() {
        if let CellOutcome::Settled { period, x_max, x_min, strobe } = outcome? {
            let id = cluster(&mut attractors, period, x_max, x_min, strobe, opts.cluster_tol);
            cells[k / nc][k % nc] = id as i64;
        }
    }
    let total = (nr * nc) as f64;
    let fractions: Vec<f64> = attractors.iter().map(|a| a.cells as f64 / total).collect();
    let settled: usize = attractors.iter().map(|a| a.cells).sum();
    let not_settled_fraction = (nr * nc - settled) as f64 / total;
    Ok(Basins { omega, grid: grid.clone(), attractors, cells, fractions, not_settled_fraction })
}

/// The id of the attractor `(period, x_max, x_min)` belongs to, founding a new one if none is within `tol`.
fn cluster(
    attractors: &mut Vec<Attractor>,
    period: usize,
    x_max: f64,
    x_min: f64,
    strobe: Vec<f64>,
    tol: f64,
) -> usize {
    let same =
        |a: &Attractor| a.period_multiple == period && (a.x_max - x_max).abs() <= tol && (a.x_min - x_min).abs() <= tol;
    if let Some(a) = attractors.iter_mut().find(|a| same(a)) {
        a.cells += 1;
        return a.id;
    }
    let id = attractors.len();
    attractors.push(Attractor { id, period_multiple: period, x_max, x_min, strobe, cells: 1 });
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
        Attractor { id: 0, period_multiple: p, x_max: hi, x_min: lo, strobe: vec![], cells: 1 }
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
