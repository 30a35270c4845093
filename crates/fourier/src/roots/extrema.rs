//! The global maximum and minimum of a trigonometric polynomial, certified
//! by bounds instead of by all its critical points (docs/theory.md 3.9.6).
//!
//! With `L_k = sum_n n^k r_n >= max |x^(k)|`, a cell `[l, r]` of width `h`
//! with end values `x_l, x_r` and slopes `d_l, d_r` satisfies, for
//! `s = t - l in [0, h]`,
//!
//! ```text
//! x(t) <= A(s) = x_l + d_l s + L_2 s^2 / 2,     x(t) <= B(s) = x_r - d_r (h - s) + L_2 (h - s)^2 / 2.
//! ```
//!
//! `A - B` is linear in `s` (the squares cancel), so `min(A, B)` is largest at
//! an end of the cell or where the two parabolas cross: that is the cell's
//! upper bound. For the maximum, the grid's cells are taken highest bound
//! first, the halves of a bisected cell next (depth first):
//!
//! 1. a cell whose bound exceeds the best value found so far by no more than
//!    the rounding slack of `x` is settled (the result is the maximum to
//!    rounding; this also ends the refinement at a degenerate extremum);
//! 2. a cell where `x'` keeps a certified sign (`|d_l| + |d_r| > L_2 h`, one
//!    sign) has its maximum at an end, already a candidate;
//! 3. a cell where `x''` keeps a certified sign (`L_3`) holds at most one
//!    critical point; if `x'` falls through zero it is a maximum, polished by
//!    Newton on `x'` and evaluated;
//! 4. any other cell is bisected, its midpoint a new candidate.
//!
//! The minimum is the maximum of `-x`. The result is the largest value of `x`
//! at a critical point, as the search over all critical points would find it,
//! at a fraction of the cost: only the cells near the two extrema are refined,
//! and only their two critical points polished.

use super::{derivative_bounds, grid_tau, polish, GridTable, Problem};
use crate::series::{Extrema, SeriesView};
use crate::TWO_PI;

/// Cells narrower than this are not bisected further (a safety net; the
/// certified tests decide long before).
const MIN_WIDTH: f64 = 1e-13;

thread_local! {
    /// The grid table of the last order taken on this thread ([`extrema`]
    /// has no finder object of its own to keep it in).
    static GRID: std::cell::RefCell<GridTable> = std::cell::RefCell::new(GridTable::default());
}

/// One cell with `sign * (x, x', x'')` at its ends.
#[derive(Debug, Clone, Copy)]
struct Cell {
    l: f64,
    r: f64,
    pl: [f64; 3],
    pr: [f64; 3],
    bound: f64,
}

/// Upper bound of `v` on `[l, l + h]` from the end values and slopes, with
/// `L_2 = prob.bound[2]` and the rounding slack of `x`.
fn cell_bound(prob: &Problem<'_>, h: f64, pl: [f64; 3], pr: [f64; 3]) -> f64 {
    let l2 = prob.bound[2];
    let ends = pl[0].max(pr[0]);
    // A(s) - B(s) = c0 + c1 s
    let c1 = pl[1] - pr[1] + l2 * h;
    let c0 = pl[0] - pr[0] + pr[1] * h - 0.5 * l2 * h * h;
    let at_crossing = if c1 > 0.0 {
        let s = -c0 / c1;
        (s > 0.0 && s < h).then(|| pl[0] + pl[1] * s + 0.5 * l2 * s * s)
    } else {
        None
    };
    at_crossing.map_or(ends, |v| v.max(ends)) + prob.slack[0]
}

/// The global maximum and minimum of `x` over one period.
pub fn extrema(x: SeriesView<'_>) -> Extrema {
    let x0 = x.eval(0.0);
    let bound = derivative_bounds(x);
    let n = x.harmonics();
    if n == 0 || bound[0] == 0.0 || !bound.iter().all(|b| b.is_finite()) {
        // a constant, or a series no bound can certify: the value at 0 stands for all
        return Extrema { max: x0, tau_max: 0.0, min: x0, tau_min: 0.0 };
    }
    // the root finder's problem for the level 0: its bounds, rounding slack and sign tests
    let b = Problem::new(x, 0.0, bound, 0.0);
    let cells = 2 * n + 2;
    // the grid's values from this thread's table (those of eval_derivs, bit for
    // bit, the last point's those at 0), or from eval_derivs itself while the
    // thread's locals are torn down
    let from_table = |g: &std::cell::RefCell<GridTable>| {
        let mut g = g.borrow_mut();
        g.prepare_uniform(n);
        g.evaluate(x, 0.0);
        g.taus.iter().enumerate().map(|(j, &t)| (t, g.at(j))).collect::<Vec<(f64, [f64; 3])>>()
    };
    let grid = GRID.try_with(from_table).unwrap_or_else(|_| {
        let at = |t: f64| x.eval_derivs(if t == TWO_PI { 0.0 } else { t });
        (0..=cells).map(|k| grid_tau(k, cells, true)).map(|t| (t, at(t))).collect()
    });
    let budget = 4 * cells + 64;
    match (largest(x, &b, &grid, 1.0, budget), largest(x, &b, &grid, -1.0, budget)) {
        (Some((max, tau_max, _)), Some((min, tau_min, _))) => Extrema { max, tau_max, min: -min, tau_min },
        _ => over_critical_points(x, x0),
    }
}

/// The extrema as the largest and smallest values at all roots of `x'`
/// (certified finder on the derivative series): the search of a degenerate
/// extremum (`x'' = 0` there), where the bounds of [`largest`] stay loose and
/// its bisection would go on long.
fn over_critical_points(x: SeriesView<'_>, x0: f64) -> Extrema {
    let mut best = Extrema { max: x0, tau_max: 0.0, min: x0, tau_min: 0.0 };
    let d = x.derivative();
    for r in super::find_roots(d.view(), 0.0) {
        let v = x.eval(r.tau);
        if v > best.max {
            (best.max, best.tau_max) = (v, r.tau);
        }
        if v < best.min {
            (best.min, best.tau_min) = (v, r.tau);
        }
    }
    best
}

/// `max sign * x`, where, and the evaluations it took beyond the grid of
/// `(t, [x, x', x''])`; `None` once they exceed `budget`.
fn largest(
    x: SeriesView<'_>,
    b: &Problem<'_>,
    grid: &[(f64, [f64; 3])],
    sign: f64,
    budget: usize,
) -> Option<(f64, f64, usize)> {
    search(x, b, grid, sign, budget, true)
}

/// [`largest`]; `leave_settled`: the grid cells its best value settles are
/// not put on the stack (the tests compare with keeping them).
fn search(
    x: SeriesView<'_>,
    b: &Problem<'_>,
    grid: &[(f64, [f64; 3])],
    sign: f64,
    budget: usize,
    leave_settled: bool,
) -> Option<(f64, f64, usize)> {
    let signed = |v: [f64; 3]| v.map(|c| sign * c);
    let evaluations = std::cell::Cell::new(0);
    let eval = |t: f64| {
        evaluations.set(evaluations.get() + 1);
        signed(x.eval_derivs(t))
    };
    // the grid's last point is tau = 2 pi, the first again: not a candidate of its own
    let (mut best, mut at) = (sign * grid[0].1[0], grid[0].0);
    for &(t, v) in &grid[..grid.len() - 1] {
        if sign * v[0] > best {
            (best, at) = (sign * v[0], t);
        }
    }
    let mut stack: Vec<Cell> = grid
        .windows(2)
        .map(|w| {
            let (pl, pr) = (signed(w[0].1), signed(w[1].1));
            Cell { l: w[0].0, r: w[1].0, pl, pr, bound: cell_bound(b, w[1].0 - w[0].0, pl, pr) }
        })
        .collect();
    // Cells the grid's best value settles already would be popped last and
    // skipped (best only grows, and their bounds are the lowest): they are
    // left out, and only the budget test they would have met is kept.
    let settled_cells = if !leave_settled || stack.iter().any(|c| c.bound.is_nan()) {
        0
    } else {
        let before = stack.len();
        stack.retain(|c| c.bound > best + 2.0 * b.slack[0]);
        before - stack.len()
    };
    // highest bound last: popped first
    stack.sort_by(|p, q| p.bound.total_cmp(&q.bound));
    while let Some(c) = stack.pop() {
        if evaluations.get() > budget {
            return None;
        }
        // a cell that cannot exceed the best value by more than rounding is
        // settled (its bound carries one slack already); near a degenerate
        // extremum (x'' = 0 there) many cells stay open all the same, and the
        // budget ends the search
        if c.bound <= best + 2.0 * b.slack[0] {
            continue;
        }
        let h = c.r - c.l;
        if b.keeps_sign(1, c.pl[1], c.pr[1], h) {
            continue;
        }
        if b.keeps_sign(2, c.pl[2], c.pr[2], h) {
            if c.pl[1] > 0.0 && c.pr[1] < 0.0 {
                let ts = polish(
                    |t| {
                        let v = eval(t);
                        (v[1], v[2])
                    },
                    c.l,
                    c.r,
                    c.pl[1],
                    c.pr[1],
                    b.slack[1],
                );
                let v = sign * x.eval(ts);
                evaluations.set(evaluations.get() + 1);
                if v > best {
                    (best, at) = (v, ts);
                }
            }
            continue;
        }
        let m = 0.5 * (c.l + c.r);
        let pm = eval(m);
        if pm[0] > best {
            (best, at) = (pm[0], m);
        }
        if h <= MIN_WIDTH {
            continue;
        }
        for (l, r, pl, pr) in [(c.l, m, c.pl, pm), (m, c.r, pm, c.pr)] {
            let bound = cell_bound(b, r - l, pl, pr);
            if bound > best + 2.0 * b.slack[0] {
                stack.push(Cell { l, r, pl, pr, bound });
            }
        }
    }
    if settled_cells > 0 && evaluations.get() > budget {
        return None;
    }
    Some((best, if at >= TWO_PI { at - TWO_PI } else { at }, evaluations.get()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `x = cos t + 0.25 cos 2t` has `x'' = 0` at its minimum `t = pi` (a
    /// quartic minimum, value -0.75); `cos t - k cos 2t / 4` nearly so. The
    /// bounds stay loose there, so the search gives up at its budget (it
    /// would bisect thousands of cells) and the critical points decide; a
    /// regular extremum settles well within the budget.
    #[test]
    fn degenerate_extrema_fall_back_to_the_critical_points() {
        for (k, regular) in [(-1.0, false), (-(1.0 - 1e-8), false), (-0.5, true)] {
            let c = [0.0, 1.0, -0.25 * k, 0.0, 0.0];
            let x = SeriesView::new(&c).unwrap();
            let b = Problem::new(x, 0.0, derivative_bounds(x), 0.0);
            let grid: Vec<(f64, [f64; 3])> =
                (0..=6).map(|j| TWO_PI * j as f64 / 6.0).map(|t| (t, x.eval_derivs(t))).collect();
            let searched = largest(x, &b, &grid, -1.0, 4 * 6 + 64);
            assert_eq!(searched.is_some(), regular, "k = {k}: {searched:?}");
            let want = -1.0 - 0.25 * k;
            let e = extrema(x);
            assert!((e.min - want).abs() < 1e-14, "k = {k}: min {} vs {want}", e.min);
            assert!((e.tau_min - std::f64::consts::PI).abs() < 1e-3, "k = {k}: at {}", e.tau_min);
        }
    }

    proptest::proptest! {
        /// Leaving out the grid cells that its best value settles changes
        /// nothing: the same maximum, where, after as many evaluations, and
        /// the same give-up at a budget (small budgets included, so that it
        /// runs out while settled cells would still wait on the stack).
        #[test]
        fn settled_cells_left_out_change_nothing(
            coeffs in proptest::collection::vec(-1.0f64..1.0, 3..41),
            decay in 0.0f64..1.5,
            budget in 0usize..120,
        ) {
            let n = (coeffs.len() - 1) / 2;
            let c: Vec<f64> = (0..=2 * n)
                .map(|k| coeffs[k] / (1.0 + (if k > n { k - n } else { k }) as f64).powf(decay))
                .collect();
            let x = SeriesView::new(&c).unwrap();
            let b = Problem::new(x, 0.0, derivative_bounds(x), 0.0);
            let cells = 2 * n + 2;
            let grid: Vec<(f64, [f64; 3])> =
                (0..=cells).map(|k| grid_tau(k, cells, true)).map(|t| (t, x.eval_derivs(t))).collect();
            for sign in [1.0, -1.0] {
                let (left_out, kept) = (search(x, &b, &grid, sign, budget, true), search(x, &b, &grid, sign, budget, false));
                proptest::prop_assert_eq!(left_out.map(|r| (r.0.to_bits(), r.1.to_bits(), r.2)), kept.map(|r| (r.0.to_bits(), r.1.to_bits(), r.2)));
            }
        }
    }
}
