//! All roots in `[0, 2 pi)` of `x(tau) = c` for a trigonometric polynomial of any degree.
//!
//! # Method: certified subdivision with derivative bounds
//!
//! Write `p(tau) = x(tau) - c`, of degree `N`. With `r_n = sqrt(a_n^2 + b_n^2)` the
//! numbers `L_k = sum_n n^k r_n` bound `|p^(k)|` everywhere. On an interval
//! `[l, r]` of width `h` the values and derivatives at the two ends decide:
//!
//! 1. **no root**: `p(l)`, `p(r)` of one sign and `|p(l)| + |p(r)| > L_1 h`
//!    (a Lipschitz function cannot reach zero in between);
//! 2. **monotone**: `p'(l)`, `p'(r)` of one sign and `|p'(l)| + |p'(r)| > L_2 h`,
//!    so there is exactly one root if `p` changes sign and none otherwise;
//! 3. **unimodal**: the same test on `p''` with `L_3` shows `p'` has at most
//!    one root `t*` in the interval; it is polished, and `p(l), p(t*), p(r)`
//!    decide between zero, one or two crossings, or a tangential (double) root
//!    when `|p(t*)|` is below the tangency tolerance;
//! 4. otherwise the interval is bisected.
//!
//! Every exclusion is a proof (up to the rounding slack added to the bounds),
//! so a pair of close roots cannot be missed: the subdivision keeps going until
//! the pair is separated or certified to be a tangency. Near a double root the
//! depth grows only logarithmically. The initial grid has `2N + 2` cells, which
//! is also the maximal number of roots, so well-separated problems need almost no
//! bisection. Bracketed roots are polished by Newton's method safeguarded by
//! bisection, to the rounding level of `p` (or a bracket of a few ulps), i.e.
//! ~1e-15 for simple roots.
//!
//! Roots whose pair of crossings encloses a region where `|p| <= tangent_tol`
//! everywhere are merged into one [`RootKind::Tangent`] root: rounding cannot
//! tell them apart from a touch, and the contact state does not change there.

use crate::series::{HarmonicIter, SeriesView};
use crate::TWO_PI;

pub mod extrema;
pub mod tracking;

pub use tracking::{RootTracker, TrackingStats};

/// How the graph of `x` meets the level.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RootKind {
    /// `x` crosses the level from below.
    Rising,
    /// `x` crosses the level from above.
    Falling,
    /// `x` touches the level without crossing (a double root, or a pair too
    /// close to separate in floating point).
    Tangent,
}

/// One root `tau` in `[0, 2 pi)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Root {
    pub tau: f64,
    pub kind: RootKind,
}

/// Tuning of [`RootFinder`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootOptions {
    /// `|x - c| <= tangent_tol * scale` at a critical point counts as a touch,
    /// where `scale = |a0 - c| + sum_n r_n`.
    pub tangent_tol: f64,
    /// Intervals narrower than this are not bisected further (a safety net; the
    /// certified tests normally decide long before).
    pub min_width: f64,
}

impl Default for RootOptions {
    fn default() -> Self {
        RootOptions { tangent_tol: 1e-13, min_width: 1e-13 }
    }
}

/// Reusable root finder: owns its scratch so repeated calls do not allocate
/// once the buffers have grown to the problem size.
#[derive(Debug, Default, Clone)]
pub struct RootFinder {
    opts: RootOptions,
    stack: Vec<Cell>,
    raw: Vec<Root>,
    /// When set, every final cell of the subdivision and what decided it is
    /// kept in `leaves` (the certificate [`tracking::RootTracker`] reuses).
    record: bool,
    leaves: Vec<Leaf>,
    grid: GridTable,
}

/// The initial grid's trigonometric table for one number of harmonics `N`:
/// `cos k tau_j`, `sin k tau_j` at the `2N + 3` ends `tau_j` of the `2N + 2`
/// cells, from the rotation recurrence [`SeriesView::eval_derivs`] runs, so
/// that the values of `p, p', p''` summed from it equal `eval_derivs` bit for
/// bit (at the last point, `2 pi`, those at `0`), without a `sin_cos` and a
/// chain of rotations per point (and with the points in independent lanes).
#[derive(Debug, Default, Clone)]
pub(crate) struct GridTable {
    harmonics: usize,
    /// Points `2 pi k / (2N + 2)` (the extrema's grid) instead of `h k`.
    uniform: bool,
    pub(crate) taus: Vec<f64>,
    /// Harmonic-major: `cos[(k - 1) * points + j] = cos(k tau_j)`.
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// `p, p', p''` at the grid points of the last [`GridTable::evaluate`].
    values: [Vec<f64>; 3],
}

impl GridTable {
    /// The table for `n` harmonics at the root finder's cell ends `h k`,
    /// `h = 2 pi / (2N + 2)` (kept while `n` stays the same).
    fn prepare(&mut self, n: usize) {
        self.prepare_grid(n, false);
    }

    /// The table for `n` harmonics at the extrema's grid `2 pi k / (2N + 2)`.
    pub(crate) fn prepare_uniform(&mut self, n: usize) {
        self.prepare_grid(n, true);
    }

    fn prepare_grid(&mut self, n: usize, uniform: bool) {
        if self.harmonics == n && self.uniform == uniform && !self.taus.is_empty() {
            return;
        }
        let cells = 2 * n + 2;
        self.harmonics = n;
        self.uniform = uniform;
        self.taus.clear();
        self.taus.extend((0..=cells).map(|k| grid_tau(k, cells, uniform)));
        let points = self.taus.len();
        for table in [&mut self.cos, &mut self.sin] {
            table.clear();
            table.resize(n * points, 0.0);
        }
        for (j, &t) in self.taus.iter().enumerate() {
            // the last point, 2 pi, is the first one a period on: its values
            // are those at 0 (`sin(2 pi)` rounds to -2.4e-16, not 0), so a
            // root on the wrap point shows one sign to the cells on both sides
            let t = if j == cells { 0.0 } else { t };
            for (k, (c, s)) in HarmonicIter::new(t).take(n).enumerate() {
                self.cos[k * points + j] = c;
                self.sin[k * points + j] = s;
            }
        }
    }

    /// `p = x - level`, `p'`, `p''` at every grid point into `values`, each
    /// summed over the harmonics in the order of [`SeriesView::eval_derivs`].
    pub(crate) fn evaluate(&mut self, x: SeriesView<'_>, level: f64) {
        debug_assert_eq!(x.harmonics(), self.harmonics, "grid table of another order");
        let (n, points) = (self.harmonics, self.taus.len());
        let c = x.coeffs();
        let [p0, p1, p2] = &mut self.values;
        p0.clear();
        p0.resize(points, c[0]);
        p1.clear();
        p1.resize(points, 0.0);
        p2.clear();
        p2.resize(points, 0.0);
        for k in 0..n {
            let m = (k + 1) as f64;
            let (a, b) = (c[1 + k], c[n + 1 + k]);
            let (cr, sr) = (&self.cos[k * points..(k + 1) * points], &self.sin[k * points..(k + 1) * points]);
            for j in 0..points {
                let (cj, sj) = (cr[j], sr[j]);
                let v = a * cj + b * sj;
                p0[j] += v;
                p1[j] += m * (b * cj - a * sj);
                p2[j] -= m * m * v;
            }
        }
        p0.iter_mut().for_each(|v| *v -= level);
    }

    pub(crate) fn at(&self, j: usize) -> [f64; 3] {
        [self.values[0][j], self.values[1][j], self.values[2][j]]
    }
}

/// Point `k` of a grid of `cells` cells over one period: the root finder's
/// `h k` with `h = 2 pi / cells`, or the extrema's `2 pi k / cells`
/// (`uniform`), the last one `2 pi` exactly either way.
pub(crate) fn grid_tau(k: usize, cells: usize, uniform: bool) -> f64 {
    match (k == cells, uniform) {
        (true, _) => TWO_PI,
        (false, true) => TWO_PI * k as f64 / cells as f64,
        (false, false) => TWO_PI / cells as f64 * k as f64,
    }
}

/// What decided a final cell of the subdivision (values `p, p', p''` at the ends kept in [`Leaf`]).
#[derive(Debug, Clone, Copy)]
enum Shape {
    /// Test 1: `p` keeps its sign.
    NoRoot,
    /// Test 2: `p'` keeps its sign; `root` is the crossing if `p` changes sign.
    Monotone { root: Option<f64> },
    /// Test 3 with `p'` changing sign: the critical point `ts`, `p, p', p''` there.
    Unimodal { ts: f64, at: [f64; 3], roots: [Option<f64>; 2] },
    /// Test 3 with `p'` of one sign at both ends (may vanish at an end).
    UnimodalMonotone { root: Option<f64> },
    /// A tangency, a root exactly on a cell end, or the minimal width.
    Other,
}

#[derive(Debug, Clone, Copy)]
struct Leaf {
    l: f64,
    r: f64,
    pl: [f64; 3],
    pr: [f64; 3],
    shape: Shape,
}

#[derive(Debug, Clone, Copy)]
struct Cell {
    l: f64,
    r: f64,
    pl: [f64; 3],
    pr: [f64; 3],
}

struct Problem<'a> {
    x: SeriesView<'a>,
    level: f64,
    /// `L_1, L_2, L_3`.
    bound: [f64; 4],
    /// Rounding slack for values of `p`, `p'`, `p''`.
    slack: [f64; 3],
    tangent_abs: f64,
}

impl<'a> Problem<'a> {
    /// `bound = [sum r_n, L_1, L_2, L_3]`.
    fn new(x: SeriesView<'a>, level: f64, bound: [f64; 4], tangent_tol: f64) -> Self {
        let scale = (x.a0() - level).abs() + bound[0];
        let ulp = f64::EPSILON * (x.harmonics() as f64 + 2.0) * 4.0;
        Problem {
            x,
            level,
            bound,
            slack: [ulp * scale, ulp * bound[1], ulp * bound[2]],
            tangent_abs: tangent_tol * scale,
        }
    }

    #[inline]
    fn eval(&self, t: f64) -> [f64; 3] {
        let mut v = self.x.eval_derivs(t);
        v[0] -= self.level;
        v
    }

    /// `(p, p')` at `t`: the first two of [`Problem::eval`], bit for bit.
    #[inline]
    fn value_and_slope(&self, t: f64) -> (f64, f64) {
        let [v, d] = self.x.eval_slope(t);
        (v - self.level, d)
    }

    /// Certified: `p^(k)` keeps one strict sign on a cell of width `h`.
    #[inline]
    fn keeps_sign(&self, k: usize, a: f64, b: f64, h: f64) -> bool {
        a * b > 0.0 && a.abs() + b.abs() > self.bound[k + 1] * h + 2.0 * self.slack[k]
    }
}

/// `[sum r_n, L_1, L_2, L_3]` with `L_k = sum_n n^k r_n`, from one pass over the amplitudes.
fn derivative_bounds(x: SeriesView<'_>) -> [f64; 4] {
    let mut bound = [0.0f64; 4];
    for k in 1..=x.harmonics() {
        let (a, b) = (x.cos_coeff(k), x.sin_coeff(k));
        let r = (a * a + b * b).sqrt();
        let kf = k as f64;
        bound[0] += r;
        bound[1] += kf * r;
        bound[2] += kf * kf * r;
        bound[3] += kf * kf * kf * r;
    }
    bound
}

impl RootFinder {
    pub fn new(opts: RootOptions) -> Self {
        RootFinder {
            opts,
            stack: Vec::new(),
            raw: Vec::new(),
            record: false,
            leaves: Vec::new(),
            grid: GridTable::default(),
        }
    }

    pub fn options(&self) -> RootOptions {
        self.opts
    }

    /// All roots of `x(tau) = level` in `[0, 2 pi)`, sorted, into `out` (cleared first).
    pub fn find_into(&mut self, x: SeriesView<'_>, level: f64, out: &mut Vec<Root>) {
        out.clear();
        self.raw.clear();
        self.stack.clear();
        self.leaves.clear();
        let n = x.harmonics();
        let bound = derivative_bounds(x);
        let amp_sum = bound[0];
        if n == 0 || amp_sum == 0.0 {
            // A constant: roots only if identically equal, which has no isolated roots.
            return;
        }
        if !(bound.iter().all(|b| b.is_finite()) && level.is_finite() && x.a0().is_finite()) {
            // No test can certify a cell of a series that overflows (every comparison with
            // inf or NaN fails), so subdivision would go on to the minimal width everywhere:
            // such a series has no roots to report; its caller sees the non-finite values.
            return;
        }
        let prob = Problem::new(x, level, bound, self.opts.tangent_tol);
        self.grid.prepare(n);
        self.grid.evaluate(x, level);
        let g = &self.grid;
        for k in 0..g.taus.len() - 1 {
            self.stack.push(Cell { l: g.taus[k], r: g.taus[k + 1], pl: g.at(k), pr: g.at(k + 1) });
        }
        // Process left to right so raw roots come out nearly sorted.
        self.stack.reverse();
        while let Some(c) = self.stack.pop() {
            self.process(&prob, c);
        }
        self.finish(&prob, out);
    }

    fn process(&mut self, prob: &Problem<'_>, c: Cell) {
        let (pl, pr) = (c.pl, c.pr);
        let on_end = pl[0] == 0.0;
        if on_end {
            let kind = if pl[1] > 0.0 {
                RootKind::Rising
            } else if pl[1] < 0.0 {
                RootKind::Falling
            } else {
                RootKind::Tangent
            };
            self.raw.push(Root { tau: c.l, kind });
        }
        let Some(shape) = self.decide(prob, c) else { return };
        if self.record {
            let shape = if on_end || pr[0] == 0.0 { Shape::Other } else { shape };
            self.leaves.push(Leaf { l: c.l, r: c.r, pl, pr, shape });
        }
    }

    /// The three tests on one cell: its shape (roots pushed), or `None` after bisecting it.
    fn decide(&mut self, prob: &Problem<'_>, c: Cell) -> Option<Shape> {
        let h = c.r - c.l;
        let (pl, pr) = (c.pl, c.pr);
        // 1. no root
        if prob.keeps_sign(0, pl[0], pr[0], h) {
            return Some(Shape::NoRoot);
        }
        // 2. monotone
        if prob.keeps_sign(1, pl[1], pr[1], h) {
            let root = (pl[0] * pr[0] < 0.0).then(|| self.push_crossing(prob, c.l, c.r, pl[0], pr[0]));
            return Some(Shape::Monotone { root });
        }
        // 3. unimodal: p' monotone, so at most one critical point
        if prob.keeps_sign(2, pl[2], pr[2], h) {
            if pl[1] * pr[1] < 0.0 {
                let ts = polish(
                    |t| {
                        let v = prob.eval(t);
                        (v[1], v[2])
                    },
                    c.l,
                    c.r,
                    pl[1],
                    pr[1],
                    prob.slack[1],
                );
                let at = prob.eval(ts);
                let ps = at[0];
                if ps.abs() <= prob.tangent_abs {
                    self.raw.push(Root { tau: ts, kind: RootKind::Tangent });
                    return Some(Shape::Other);
                }
                let left = (pl[0] * ps < 0.0).then(|| self.push_crossing(prob, c.l, ts, pl[0], ps));
                let right = (ps * pr[0] < 0.0).then(|| self.push_crossing(prob, ts, c.r, ps, pr[0]));
                return Some(Shape::Unimodal { ts, at, roots: [left, right] });
            }
            // p' has one sign (it may vanish at an end): p is monotone
            let root = (pl[0] * pr[0] < 0.0).then(|| self.push_crossing(prob, c.l, c.r, pl[0], pr[0]));
            return Some(Shape::UnimodalMonotone { root });
        }
        // 4. bisect, or give up gracefully on a cell too narrow to split
        if h <= self.opts.min_width {
            let m = 0.5 * (c.l + c.r);
            if pl[0] * pr[0] < 0.0 {
                self.push_crossing(prob, c.l, c.r, pl[0], pr[0]);
            } else if prob.eval(m)[0].abs() <= prob.tangent_abs {
                self.raw.push(Root { tau: m, kind: RootKind::Tangent });
            }
            return Some(Shape::Other);
        }
        let m = 0.5 * (c.l + c.r);
        let pm = prob.eval(m);
        self.stack.push(Cell { l: m, r: c.r, pl: pm, pr });
        self.stack.push(Cell { l: c.l, r: m, pl, pr: pm });
        None
    }

    /// Polish the crossing bracketed by `[l, r]` (values `pl`, `pr` of `p` there), push it and return it.
    fn push_crossing(&mut self, prob: &Problem<'_>, l: f64, r: f64, pl: f64, pr: f64) -> f64 {
        let t = polish(|t| prob.value_and_slope(t), l, r, pl, pr, prob.slack[0]);
        let kind = if pl < 0.0 { RootKind::Rising } else { RootKind::Falling };
        self.raw.push(Root { tau: t, kind });
        t
    }

    /// Wrap to `[0, 2 pi)`, sort, drop duplicates, merge unresolvable pairs into tangencies.
    fn finish(&mut self, prob: &Problem<'_>, out: &mut Vec<Root>) {
        for r in self.raw.iter_mut() {
            if r.tau >= TWO_PI {
                r.tau -= TWO_PI;
            }
            if r.tau < 0.0 {
                r.tau += TWO_PI;
            }
        }
        self.raw.sort_by(|a, b| a.tau.total_cmp(&b.tau));
        // Two crossings of one direction cannot be adjacent (an opposite one must lie
        // between), so adjacent same-kind roots this close are one root found from
        // two cells, e.g. on both sides of the wrap point.
        const DUP: f64 = 1e-9;
        for &r in &self.raw {
            if let Some(last) = out.last() {
                if (r.tau - last.tau).abs() < DUP && r.kind == last.kind {
                    continue;
                }
            }
            out.push(r);
        }
        if out.len() >= 2 {
            let (first, last) = (out[0], out[out.len() - 1]);
            if first.kind == last.kind && first.tau + TWO_PI - last.tau < DUP {
                out.pop();
            }
        }
        // A tangency found between two opposite crossings is the same unresolved
        // touch seen from different cells: keep the crossings and let the pair
        // merge below decide.
        let len = out.len();
        if len >= 3 {
            let keep: Vec<bool> = (0..len)
                .map(|i| {
                    let (a, t, b) = (out[(i + len - 1) % len], out[i], out[(i + 1) % len]);
                    let opposite = matches!(
                        (a.kind, b.kind),
                        (RootKind::Rising, RootKind::Falling) | (RootKind::Falling, RootKind::Rising)
                    );
                    let near = |u: f64, v: f64| (u - v).rem_euclid(TWO_PI).min((v - u).rem_euclid(TWO_PI)) < 1e-5;
                    !(t.kind == RootKind::Tangent && opposite && near(a.tau, t.tau) && near(t.tau, b.tau))
                })
                .collect();
            let mut k = 0;
            out.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
        // Merge adjacent opposite crossings that enclose only rounding noise.
        let mut i = 0;
        while out.len() >= 2 && i < out.len() {
            let j = (i + 1) % out.len();
            let (a, b) = (out[i], out[j]);
            let opposite = matches!(
                (a.kind, b.kind),
                (RootKind::Rising, RootKind::Falling) | (RootKind::Falling, RootKind::Rising)
            );
            let mut gap = b.tau - a.tau;
            if j == 0 {
                gap += TWO_PI;
            }
            if opposite && gap < 1e-5 && prob.eval(a.tau + 0.5 * gap)[0].abs() <= prob.tangent_abs {
                let mut t = a.tau + 0.5 * gap;
                if t >= TWO_PI {
                    t -= TWO_PI;
                }
                let merged = Root { tau: t, kind: RootKind::Tangent };
                if j == 0 {
                    out.remove(i);
                    out[0] = merged;
                    out.sort_by(|a, b| a.tau.total_cmp(&b.tau));
                } else {
                    out[i] = merged;
                    out.remove(j);
                }
                continue;
            }
            i += 1;
        }
    }
}

/// Root of `g` in `[l, r]` where `g(l) = gl` and `g(r) = gr` (already evaluated
/// by the caller) have opposite signs: Newton's method on `(g, g')` kept inside
/// the shrinking bracket. Stops early once `|g| <= vtol` (the rounding level of
/// `g`) after a Newton step.
fn polish(g: impl FnMut(f64) -> (f64, f64), l: f64, r: f64, gl: f64, gr: f64, vtol: f64) -> f64 {
    // start from the regula-falsi point of the bracket, not its midpoint: Newton
    // then stays inside and converges in a few steps
    let t = match (gl, gr) {
        (a, b) if a != b && a * b < 0.0 => (l - a * (r - l) / (b - a)).clamp(l, r),
        _ => 0.5 * (l + r),
    };
    polish_from(g, l, r, gl, t, vtol)
}

/// [`polish`] from the start `t` in `[l, r]` (e.g. the root of a nearby function).
fn polish_from(mut g: impl FnMut(f64) -> (f64, f64), mut l: f64, mut r: f64, gl: f64, mut t: f64, vtol: f64) -> f64 {
    let left_negative = gl < 0.0;
    for _ in 0..200 {
        let (v, d) = g(t);
        if v == 0.0 {
            return t;
        }
        if (v < 0.0) == left_negative {
            l = t;
        } else {
            r = t;
        }
        let newton = t - v / d;
        let inside = d != 0.0 && newton > l && newton < r;
        if v.abs() <= vtol {
            // one more Newton step from a rounding-level residual is the best
            // available; a step that leaves the bracket (it rounds onto an end,
            // or `p'` is ~0 or points the wrong way at this residual) leaves
            // `t`, a root to the rounding level already
            return if inside { newton } else { t };
        }
        let next = if inside { newton } else { 0.5 * (l + r) };
        if (next - t).abs() <= 2.0 * f64::EPSILON * t.abs().max(1.0) || r - l <= 4.0 * f64::EPSILON * r.abs().max(1.0) {
            return next;
        }
        t = next;
    }
    t
}

/// A root of a scalar function on a bracket `[lo, hi]` with `f(lo) f(hi) < 0`,
/// by the Illinois variant of regula falsi, to `tol` in the argument.
///
/// `g` returns the value and a by-product of the evaluation (so callers whose
/// evaluations are expensive, e.g. a corrected continuation point, keep it), or
/// `None` to abort. Returns the last evaluated argument and its by-product.
pub fn illinois<T>(
    mut g: impl FnMut(f64) -> Option<(f64, T)>,
    lo: f64,
    hi: f64,
    flo: f64,
    fhi: f64,
    tol: f64,
) -> Option<(f64, T)> {
    // (a, fa) is the retained end, (b, fb) the newest iterate
    let (mut a, mut fa, mut b, mut fb) = (lo, flo, hi, fhi);
    let mut last = None;
    for _ in 0..200 {
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let (fc, payload) = g(c)?;
        last = Some((c, payload));
        if fc == 0.0 {
            break;
        }
        if fc * fb < 0.0 {
            a = b;
            fa = fb;
        } else {
            // the retained end's value is halved so it cannot stall
            fa *= 0.5;
        }
        b = c;
        fb = fc;
        if (b - a).abs() <= tol {
            break;
        }
    }
    last
}

/// All roots of `x(tau) = level` in `[0, 2 pi)` with default options.
pub fn find_roots(x: SeriesView<'_>, level: f64) -> Vec<Root> {
    let mut out = Vec::new();
    RootFinder::new(RootOptions::default()).find_into(x, level, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FourierSeries;

    /// The grid table's `p, p', p''` are `eval_derivs`' bit for bit at every
    /// grid point (the last, `2 pi`, as at `0`), on both grids (the finder's and the extrema's), for orders
    /// below and beyond the recurrence's reseeding (every 16 harmonics), and
    /// the table follows a change of order or grid.
    #[test]
    fn grid_table_values_equal_eval_derivs_bit_for_bit() {
        let mut grid = GridTable::default();
        for (draw, n) in [1usize, 11, 11, 16, 17, 40, 11].into_iter().enumerate() {
            // a new series on every draw, also where the table of the order is kept
            let c: Vec<f64> = (0..2 * n + 1).map(|i| ((i * 7919 + 13 * draw + 5) % 101) as f64 / 50.0 - 1.0).collect();
            let x = SeriesView::new(&c).unwrap();
            for uniform in [false, false, true, true, false] {
                let (level, cells) = (if uniform { 0.0 } else { 0.3 }, 2 * n + 2);
                if uniform {
                    grid.prepare_uniform(n);
                } else {
                    grid.prepare(n);
                }
                grid.evaluate(x, level);
                assert_eq!(grid.taus.len(), cells + 1);
                for (j, &t) in grid.taus.iter().enumerate() {
                    let want_t = match (j == cells, uniform) {
                        (true, _) => TWO_PI,
                        (false, true) => TWO_PI * j as f64 / cells as f64,
                        (false, false) => TWO_PI / cells as f64 * j as f64,
                    };
                    assert_eq!(t.to_bits(), want_t.to_bits(), "N = {n}, point {j}, uniform {uniform}");
                    let mut want = x.eval_derivs(if j == cells { 0.0 } else { t });
                    want[0] -= level;
                    assert_eq!(grid.at(j).map(f64::to_bits), want.map(f64::to_bits), "N = {n}, point {j}");
                }
            }
        }
    }

    #[test]
    fn cosine_has_two_roots() {
        let x = FourierSeries::from_parts(0.0, &[1.0], &[0.0]).unwrap();
        let r = find_roots(x.view(), 0.0);
        assert_eq!(r.len(), 2);
        assert!((r[0].tau - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(r[0].kind, RootKind::Falling);
        assert!((r[1].tau - 1.5 * std::f64::consts::PI).abs() < 4e-15);
        assert_eq!(r[1].kind, RootKind::Rising);
    }

    #[test]
    fn tangent_at_zero_is_one_root() {
        // 1 - cos(tau) touches 0 at tau = 0 (wrap point).
        let x = FourierSeries::from_parts(1.0, &[-1.0], &[0.0]).unwrap();
        let r = find_roots(x.view(), 0.0);
        assert_eq!(r.len(), 1, "{r:?}");
        assert_eq!(r[0].kind, RootKind::Tangent);
        assert!(r[0].tau < 1e-6 || r[0].tau > TWO_PI - 1e-6);
    }

    /// A root within rounding of the bracket's end: the Newton step rounds
    /// onto the end, which must end the polish (it used to bisect the whole
    /// bracket down to a few ulps, ~50 evaluations).
    #[test]
    fn polish_stops_when_newton_rounds_onto_the_bracket_end() {
        let (l, r) = (0.5, 5.3);
        let mut evals = 0;
        let g = |t: f64| {
            evals += 1;
            (-(t - r) - 1e-17, -1.0)
        };
        let t = polish(g, l, r, r - l, -1e-17, 1e-15);
        assert!((t - r).abs() <= f64::EPSILON * r, "{t}");
        assert!(evals <= 3, "{evals} evaluations");
    }

    #[test]
    fn constant_has_no_roots() {
        let x = FourierSeries::from_parts(0.0, &[0.0], &[0.0]).unwrap();
        assert!(find_roots(x.view(), 0.0).is_empty());
        assert!(find_roots(FourierSeries::zeros(0).view(), 1.0).is_empty());
    }
}
