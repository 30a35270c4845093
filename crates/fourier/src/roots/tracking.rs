//! Roots of a slowly changing series, tracked from a certified run.
//!
//! A Newton iterate or a continuation step moves `p(tau) = x(tau) - c` only a
//! little, so the subdivision of the certified finder ([`super::RootFinder`])
//! for an earlier series `p` usually still decides every cell for the new
//! series `p~ = p + q`. With `Q_k >= max |q^(k)|` from the coefficients of `q`
//! (`Q_0 = |q_0| + sum r_n(q)`, `Q_k = sum n^k r_n(q)`), each final cell of the
//! earlier run carries a claim that survives the perturbation when its margins
//! exceed `Q_k` (docs/theory.md section 3.9.8):
//!
//! * a cell with no root of `p` and `|p| >= v` on it has no root of `p~` when
//!   `v > Q_0` (plus rounding slack and the tangency tolerance of `p~`);
//! * a cell where `|p'| >= d` (or `|p''| >= e`) and `|p| >= v` at the ends of
//!   its brackets keeps exactly one simple root of `p~` in each bracket when
//!   `d > Q_1` (`e > Q_2`) and `v > Q_0`.
//!
//! When every cell's claim survives, the roots are polished inside their
//! brackets from the earlier roots and cleaned up as the finder does; when one
//! fails (or the earlier run left a tangency or a cell of minimal width) the
//! certified finder runs on `p~` and its subdivision becomes the new
//! certificate. The result is the finder's root set either way.

use super::{polish_from, Leaf, Problem, Root, RootFinder, RootOptions, Shape};
use crate::series::SeriesView;

/// How often [`RootTracker::find_into`] tracked and how often it ran the finder.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TrackingStats {
    /// Calls answered from the certificate.
    pub tracked: u64,
    /// Calls that ran the certified finder (no certificate, or one that failed).
    pub certified: u64,
}

/// One root of `p~` known to be alone and simple in `[lo, hi]`.
#[derive(Debug, Clone, Copy)]
struct Bracket {
    lo: f64,
    hi: f64,
    lo_negative: bool,
    /// The earlier series' root in the bracket: the Newton start.
    guess: f64,
}

/// What one final cell of the earlier run proves about `p`.
#[derive(Debug, Clone, Copy)]
struct Claim {
    /// `|p| >= value` on the whole cell if it has no root, else at the ends of every bracket.
    value: f64,
    /// The derivative order `k` (1 or 2) with `|p^(k)| >= deriv` on the cell (used with roots only).
    order: usize,
    deriv: f64,
    roots: [Option<Bracket>; 2],
}

impl Claim {
    const FAILS: Claim = Claim { value: f64::NEG_INFINITY, order: 1, deriv: 0.0, roots: [None, None] };

    fn has_roots(&self) -> bool {
        self.roots.iter().any(Option::is_some)
    }
}

/// The certificate: the earlier series `p` (level folded into `a0`) and the claims of its cells.
#[derive(Debug, Clone, Default)]
struct Certificate {
    p: Vec<f64>,
    claims: Vec<Claim>,
}

/// All roots of `x = c` like [`RootFinder::find_into`], tracked from the last
/// certified subdivision when its margins allow; owns its scratch.
#[derive(Debug, Clone, Default)]
pub struct RootTracker {
    finder: RootFinder,
    cert: Option<Certificate>,
    pub stats: TrackingStats,
}

/// Lower bound of `|p^(k)|` on a cell of width `h` whose end values of `p^(k)`
/// share one sign (the Lipschitz bound `L_{k+1}` of `p^(k)`), minus rounding.
fn lipschitz_floor(prob: &Problem<'_>, leaf: &Leaf, k: usize) -> f64 {
    let (a, b) = (leaf.pl[k], leaf.pr[k]);
    if a * b <= 0.0 {
        return f64::NEG_INFINITY;
    }
    0.5 * (a.abs() + b.abs() - prob.bound[k + 1] * (leaf.r - leaf.l)) - prob.slack[k]
}

fn bracket(lo: f64, hi: f64, p_lo: f64, root: Option<f64>) -> Option<Bracket> {
    root.map(|guess| Bracket { lo, hi, lo_negative: p_lo < 0.0, guess })
}

/// The claim of one final cell of the certified run on `prob`.
fn claim(prob: &Problem<'_>, leaf: &Leaf) -> Claim {
    let ends = leaf.pl[0].abs().min(leaf.pr[0].abs()) - prob.slack[0];
    match leaf.shape {
        Shape::NoRoot => Claim { value: lipschitz_floor(prob, leaf, 0), ..Claim::FAILS },
        Shape::Monotone { root } => Claim {
            value: ends,
            order: 1,
            deriv: lipschitz_floor(prob, leaf, 1),
            roots: [bracket(leaf.l, leaf.r, leaf.pl[0], root), None],
        },
        Shape::UnimodalMonotone { root } => Claim {
            value: ends,
            order: 2,
            deriv: lipschitz_floor(prob, leaf, 2),
            roots: [bracket(leaf.l, leaf.r, leaf.pl[0], root), None],
        },
        Shape::Unimodal { ts, at, roots } => {
            let e = lipschitz_floor(prob, leaf, 2);
            let roots = [bracket(leaf.l, ts, leaf.pl[0], roots[0]), bracket(ts, leaf.r, at[0], roots[1])];
            let has_roots = roots.iter().any(Option::is_some);
            let value = if has_roots {
                ends.min(at[0].abs() - prob.slack[0])
            } else if at[0] * at[2] > 0.0 {
                // |p| is smallest inside: p(t) >= p(ts) - p'(ts)^2 / (2 e) by convexity
                let d1 = at[1].abs() + prob.slack[1];
                if e > 0.0 {
                    ends.min(at[0].abs() - prob.slack[0] - d1 * d1 / (2.0 * e))
                } else {
                    f64::NEG_INFINITY
                }
            } else {
                // |p| is largest inside: its minimum is at an end
                ends
            };
            Claim { value, order: 2, deriv: e, roots }
        }
        Shape::Other => Claim::FAILS,
    }
}

/// `[Q_0, Q_1, Q_2]` for `q = (x - level) - p`, rounded up.
fn perturbation(x: SeriesView<'_>, level: f64, p: &[f64]) -> [f64; 3] {
    let n = x.harmonics();
    let mut q = [(x.a0() - level - p[0]).abs(), 0.0, 0.0];
    for k in 1..=n {
        let (a, b) = (x.cos_coeff(k) - p[k], x.sin_coeff(k) - p[n + k]);
        let r = (a * a + b * b).sqrt();
        let kf = k as f64;
        q[0] += r;
        q[1] += kf * r;
        q[2] += kf * kf * r;
    }
    let up = 1.0 + 8.0 * f64::EPSILON * (n as f64 + 2.0);
    q.map(|v| v * up)
}

impl RootTracker {
    pub fn new(opts: RootOptions) -> Self {
        RootTracker { finder: RootFinder::new(opts), cert: None, stats: TrackingStats::default() }
    }

    /// Drop the certificate: the next call runs the certified finder.
    pub fn forget(&mut self) {
        self.cert = None;
    }

    /// All roots of `x(tau) = level` in `[0, 2 pi)`, sorted, into `out`
    /// (cleared first): the certified finder's root set.
    pub fn find_into(&mut self, x: SeriesView<'_>, level: f64, out: &mut Vec<Root>) {
        if self.track(x, level, out) {
            self.stats.tracked += 1;
            return;
        }
        self.stats.certified += 1;
        self.finder.record = true;
        self.finder.find_into(x, level, out);
        self.finder.record = false;
        self.certify(x, level);
    }

    /// The certificate of the finder's last run on `x = level`.
    fn certify(&mut self, x: SeriesView<'_>, level: f64) {
        let opts = self.finder.options();
        let prob = Problem::new(x, level, super::derivative_bounds(x), opts.tangent_tol);
        let mut cert = self.cert.take().unwrap_or_default();
        cert.p.clear();
        cert.p.extend_from_slice(x.coeffs());
        cert.p[0] -= level;
        cert.claims.clear();
        cert.claims.extend(self.finder.leaves.iter().map(|leaf| claim(&prob, leaf)));
        // a constant series leaves no cells: nothing to certify
        self.cert = (!cert.claims.is_empty()).then_some(cert);
    }

    /// The roots from the certificate, or `false` if one claim does not survive.
    fn track(&mut self, x: SeriesView<'_>, level: f64, out: &mut Vec<Root>) -> bool {
        let Some(cert) = &self.cert else { return false };
        if cert.p.len() != x.coeffs().len() {
            return false;
        }
        let q = perturbation(x, level, &cert.p);
        let prob = Problem::new(x, level, super::derivative_bounds(x), self.finder.options().tangent_tol);
        let need_value = q[0] + prob.slack[0] + prob.tangent_abs;
        let survives =
            |c: &Claim| c.value > need_value && (!c.has_roots() || c.deriv > q[c.order] + prob.slack[c.order]);
        if !cert.claims.iter().all(survives) {
            return false;
        }
        let raw = &mut self.finder.raw;
        raw.clear();
        for b in cert.claims.iter().flat_map(|c| c.roots.iter().flatten()) {
            let t = polish_from(
                |t| prob.value_and_slope(t),
                b.lo,
                b.hi,
                if b.lo_negative { -1.0 } else { 1.0 },
                b.guess.clamp(b.lo, b.hi),
                prob.slack[0],
            );
            let kind = if b.lo_negative { super::RootKind::Rising } else { super::RootKind::Falling };
            raw.push(Root { tau: t, kind });
        }
        out.clear();
        self.finder.finish(&prob, out);
        true
    }
}
