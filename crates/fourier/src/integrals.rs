//! Closed-form integrals of trigonometric products over arbitrary intervals.
//!
//! Everything reduces, by product-to-sum, to the moments
//!
//! ```text
//! C_k = int_{t1}^{t2} cos(k tau) dtau = 2 cos(k m) sin(k d) / k      (C_0 = t2 - t1)
//! S_k = int_{t1}^{t2} sin(k tau) dtau = 2 sin(k m) sin(k d) / k      (S_0 = 0)
//! ```
//!
//! with midpoint `m = (t1 + t2) / 2` and half-width `d = (t2 - t1) / 2`. This
//! midpoint form has no cancellation for short intervals. For the basis
//! `phi_p` of [`crate::series`] and a weight `w(tau) = 1 + 2 eps cos(nu tau)`:
//!
//! ```text
//! int w cos(i) cos(j) = (Cw_{i-j} + Cw_{i+j}) / 2      int w cos(i) sin(j) = (Sw_{j+i} + Sw_{j-i}) / 2
//! int w sin(i) cos(j) = (Sw_{i+j} + Sw_{i-j}) / 2      int w sin(i) sin(j) = (Cw_{i-j} - Cw_{i+j}) / 2
//! Cw_k = C_k + eps (C_{k-nu} + C_{k+nu}),   Sw_k = S_k + eps (S_{k+nu} + S_{k-nu})
//! ```
//!
//! using `C_{-k} = C_k`, `S_{-k} = -S_k`. The index `0` is `cos(0 tau) = 1`, so
//! the constant basis function needs no special case. Because all entries are
//! linear in the moments, the moments of several intervals can be summed first
//! (`O(N)` per interval) and the `(2N+1)^2` table filled once (`O(N^2)`):
//! [`TrigMoments::add_interval`] then [`TrigMoments::add_weighted_gram`].
//!
//! The seed paper's named antiderivatives (`A .. F` and the starred `eps`
//! variants, e.g. `A_ij(theta) = int_0^theta cos(i t) cos(j t) dt`) are in
//! [`seed`]: one entry at a time, for reference and cross-checks.

use crate::series::HarmonicIter;

/// `int cos(k tau)` over `[t1, t2]` (`k = 0` gives the length).
pub fn integral_cos(k: i64, t1: f64, t2: f64) -> f64 {
    let (m, d) = (0.5 * (t1 + t2), 0.5 * (t2 - t1));
    if k == 0 {
        return 2.0 * d;
    }
    let kf = k as f64;
    2.0 * (kf * m).cos() * (kf * d).sin() / kf
}

/// `int sin(k tau)` over `[t1, t2]` (`k = 0` gives zero).
pub fn integral_sin(k: i64, t1: f64, t2: f64) -> f64 {
    let (m, d) = (0.5 * (t1 + t2), 0.5 * (t2 - t1));
    if k == 0 {
        return 0.0;
    }
    let kf = k as f64;
    2.0 * (kf * m).sin() * (kf * d).sin() / kf
}

/// A basis function of the series layout: `Cos(n)` (with `Cos(0) = 1`) or `Sin(n)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BasisFunction {
    Cos(usize),
    Sin(usize),
}

impl BasisFunction {
    /// The basis function at layout index `p` for `harmonics` = N.
    pub fn at(p: usize, harmonics: usize) -> Self {
        if p <= harmonics {
            BasisFunction::Cos(p)
        } else {
            BasisFunction::Sin(p - harmonics)
        }
    }

    /// Its value at `tau`.
    pub fn eval(self, tau: f64) -> f64 {
        match self {
            BasisFunction::Cos(n) => (n as f64 * tau).cos(),
            BasisFunction::Sin(n) => (n as f64 * tau).sin(),
        }
    }
}

/// Accumulated moments `C_k`, `S_k` (`k = 0..=kmax`) of a weighted union of intervals.
#[derive(Debug, Clone, Default)]
pub struct TrigMoments {
    c: Vec<f64>,
    s: Vec<f64>,
}

impl TrigMoments {
    /// Moments up to `kmax` (use `2N + nu` for the weighted Gram of `N` harmonics).
    pub fn new(kmax: usize) -> Self {
        TrigMoments { c: vec![0.0; kmax + 1], s: vec![0.0; kmax + 1] }
    }

    /// Largest `k` held.
    pub fn kmax(&self) -> usize {
        self.c.len() - 1
    }

    /// Resize (keeps the allocation when shrinking) and zero.
    pub fn reset(&mut self, kmax: usize) {
        self.c.clear();
        self.s.clear();
        self.c.resize(kmax + 1, 0.0);
        self.s.resize(kmax + 1, 0.0);
    }

    /// The moments of the whole period `[0, 2 pi)` exactly: `C_0 = 2 pi`, all others zero.
    pub fn set_full_period(&mut self) {
        self.clear();
        self.c[0] = crate::TWO_PI;
    }

    /// Zero all moments.
    pub fn clear(&mut self) {
        self.c.iter_mut().for_each(|v| *v = 0.0);
        self.s.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Add `weight * int_{t1}^{t2} (cos k tau, sin k tau)` for all `k`: `O(kmax)`
    /// with two `sin_cos` calls plus re-seeding.
    pub fn add_interval(&mut self, t1: f64, t2: f64, weight: f64) {
        add_interval_weighted([self], t1, t2, [weight]);
    }

    /// [`TrigMoments::add_interval`] of one interval into `self` with weight
    /// `weight` and into `other` with `other_weight`, the trigonometric values
    /// computed once (each set's moments bit for bit those of its own
    /// `add_interval`). Both sets must have the same `kmax`.
    pub fn add_interval_to_both(&mut self, other: &mut TrigMoments, t1: f64, t2: f64, weight: f64, other_weight: f64) {
        assert_eq!(self.kmax(), other.kmax(), "moment sets of different orders");
        add_interval_weighted([self, other], t1, t2, [weight, other_weight]);
    }

    /// `C_k` for any integer `k` within range (`C_{-k} = C_k`).
    #[inline]
    pub fn cos(&self, k: i64) -> f64 {
        self.c[k.unsigned_abs() as usize]
    }

    /// `S_k` for any integer `k` within range (`S_{-k} = -S_k`).
    #[inline]
    pub fn sin(&self, k: i64) -> f64 {
        let v = self.s[k.unsigned_abs() as usize];
        if k < 0 {
            -v
        } else {
            v
        }
    }

    /// Weighted moments `int (1 + 2 eps cos(nu tau)) (cos, sin)(k tau)` for `k = 0..=kmax - nu`,
    /// into `cw`, `sw` (each of length at least `len`).
    pub fn weighted_into(&self, eps: f64, nu: usize, len: usize, cw: &mut [f64], sw: &mut [f64]) {
        assert!(len + nu <= self.kmax() + 1, "moments up to {} needed, have {}", len - 1 + nu, self.kmax());
        let nu = nu as i64;
        for k in 0..len {
            let ki = k as i64;
            cw[k] = self.cos(ki) + eps * (self.cos(ki - nu) + self.cos(ki + nu));
            sw[k] = self.sin(ki) + eps * (self.sin(ki + nu) + self.sin(ki - nu));
        }
    }

    /// `out[p] += scale * int w(tau) phi_p(tau)` for the `2N + 1` basis functions,
    /// `w = 1 + 2 eps cos(nu tau)`. Needs `kmax >= N + nu`.
    pub fn add_weighted_projection(&self, eps: f64, nu: usize, harmonics: usize, scale: f64, out: &mut [f64]) {
        let n = harmonics;
        let nu = nu as i64;
        for k in 0..=n {
            let ki = k as i64;
            out[k] += scale * (self.cos(ki) + eps * (self.cos(ki - nu) + self.cos(ki + nu)));
            if k >= 1 {
                out[n + k] += scale * (self.sin(ki) + eps * (self.sin(ki + nu) + self.sin(ki - nu)));
            }
        }
    }

    /// `out[(i, j)] += scale * int w(tau) phi_i phi_j` for all `2N+1` by `2N+1`
    /// entries, with `out` column-major with leading dimension `ld`.
    /// Needs `kmax >= 2N + nu`. `cw`/`sw` are caller scratch of length `2N + 1`.
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
    pub fn add_weighted_gram(
        &self,
        eps: f64,
        nu: usize,
        harmonics: usize,
        scale: f64,
        out: &mut [f64],
        ld: usize,
        cw: &mut [f64],
        sw: &mut [f64],
    ) {
        let dim = 2 * harmonics + 1;
        self.weighted_into(eps, nu, dim, cw, sw);
        add_gram_from_weighted(cw, sw, harmonics, scale, out, ld);
    }
}

/// `weights[i] * int_{t1}^{t2} (cos k tau, sin k tau)` into `sets[i]` for
/// all `k` up to the first set's `kmax`, the trigonometric values of the
/// interval computed once for all sets (each set's arithmetic that of one).
fn add_interval_weighted<const W: usize>(mut sets: [&mut TrigMoments; W], t1: f64, t2: f64, weights: [f64; W]) {
    let (m, d) = (0.5 * (t1 + t2), 0.5 * (t2 - t1));
    for (set, w) in sets.iter_mut().zip(weights) {
        set.c[0] += w * 2.0 * d;
    }
    let kmax = sets[0].kmax();
    let rot_m = HarmonicIter::new(m);
    let rot_d = HarmonicIter::new(d);
    for (k, ((cm, sm), (_, sd))) in rot_m.zip(rot_d).take(kmax).enumerate() {
        let kk = (k + 1) as f64;
        for (set, w) in sets.iter_mut().zip(weights) {
            let f = w * 2.0 * sd / kk;
            set.c[k + 1] += f * cm;
            set.s[k + 1] += f * sm;
        }
    }
}

/// One term `2 eps cos(m tau + phase)` of a general weight, with the phase
/// stored as `(cos phase, sin phase)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightTerm {
    pub m: usize,
    pub eps: f64,
    pub cos_phase: f64,
    pub sin_phase: f64,
}

impl WeightTerm {
    pub fn new(m: usize, eps: f64, phase: f64) -> Self {
        let (sin_phase, cos_phase) = phase.sin_cos();
        WeightTerm { m, eps, cos_phase, sin_phase }
    }
}

impl TrigMoments {
    /// Weighted moments for the general weight `w = scale (1 + sum_t 2 eps_t cos(m_t tau + phi_t))`:
    ///
    /// ```text
    /// Cw_k = scale [C_k + sum_t eps_t (cos phi_t (C_{k-m} + C_{k+m}) - sin phi_t (S_{k+m} - S_{k-m}))]
    /// Sw_k = scale [S_k + sum_t eps_t (cos phi_t (S_{k+m} + S_{k-m}) - sin phi_t (C_{k-m} - C_{k+m}))]
    /// ```
    ///
    /// for `k = 0..len`, into `cw`, `sw`. Needs `kmax >= len - 1 + max m`.
    /// With one term, `scale = 1` and zero phase this is [`TrigMoments::weighted_into`] bit for bit.
    pub fn general_weighted_into(&self, scale: f64, terms: &[WeightTerm], len: usize, cw: &mut [f64], sw: &mut [f64]) {
        let mmax = terms.iter().map(|t| t.m).max().unwrap_or(0);
        assert!(len + mmax <= self.kmax() + 1, "moments up to {} needed, have {}", len - 1 + mmax, self.kmax());
        for k in 0..len {
            let ki = k as i64;
            let (mut c, mut s) = (self.cos(ki), self.sin(ki));
            for t in terms {
                let m = t.m as i64;
                let (cm, cp) = (self.cos(ki - m), self.cos(ki + m));
                let (sm, sp) = (self.sin(ki - m), self.sin(ki + m));
                c += t.eps * (t.cos_phase * (cm + cp) - t.sin_phase * (sp - sm));
                s += t.eps * (t.cos_phase * (sp + sm) - t.sin_phase * (cm - cp));
            }
            cw[k] = scale * c;
            sw[k] = scale * s;
        }
    }
}

/// `out[(i, j)] += scale * int w phi_i phi_j` for the `2N + 1` basis functions,
/// from weighted moments `cw`, `sw` of length `>= 2N + 1` (column-major, leading dimension `ld`).
pub fn add_gram_from_weighted(cw: &[f64], sw: &[f64], harmonics: usize, scale: f64, out: &mut [f64], ld: usize) {
    gram_from_weighted::<false>(cw, sw, harmonics, scale, out, ld);
}

crate::avx2_build! {
    /// [`add_gram_from_weighted`] into a block of zeros, without the zeros:
    /// `out[(i, j)] = 0 + scale * int w phi_i phi_j` (the `0 +` keeps the sum's
    /// signed zeros, so the entries are those of the sum bit for bit). Rows
    /// `2N + 1 .. ld` of each column are left as they are. An AVX2 build
    /// ([`crate::wide`]).
    pub fn set_gram_from_weighted(cw: &[f64], sw: &[f64], harmonics: usize, scale: f64, out: &mut [f64], ld: usize)
        => set_gram_body;
}

/// [`set_gram_from_weighted`] in the baseline build.
#[inline(always)]
pub fn set_gram_body(cw: &[f64], sw: &[f64], harmonics: usize, scale: f64, out: &mut [f64], ld: usize) {
    gram_from_weighted::<true>(cw, sw, harmonics, scale, out, ld);
}

/// Every entry of the `2N + 1` square block is one run's element: added to
/// (`SET = false`) or written (`SET = true`).
#[inline(always)]
fn gram_from_weighted<const SET: bool>(
    cw: &[f64],
    sw: &[f64],
    harmonics: usize,
    scale: f64,
    out: &mut [f64],
    ld: usize,
) {
    let n = harmonics;
    let dim = 2 * n + 1;
    let h = 0.5 * scale;
    // C_{-k} = C_k and S_{-k} = -S_k: each entry is a sum of two moments; the
    // rows are split at the column index j so that |i - j| and the sign of
    // S_{i-j} are fixed within each piece, whose moments are then contiguous
    // runs (descending below j)
    for j in 0..=n {
        let (cos_rows, sin_rows) = out[j * ld..j * ld + dim].split_at_mut(n + 1);
        let (below, rest) = cos_rows.split_at_mut(j);
        // cos column: C_{i-j} + C_{i+j} (rows 0..=n), S_{i+j} + S_{i-j} (rows 1..=n)
        add_runs::<SET>(below, cw[1..=j].iter().rev(), &cw[j..], h, 1.0);
        add_runs::<SET>(rest, cw.iter(), &cw[2 * j..], h, 1.0);
        let first = j.max(1);
        let (below, rest) = sin_rows.split_at_mut(first - 1);
        // S_{i+j} - S_{j-i} = -(S_{j-i} - S_{i+j}), exactly
        add_runs::<SET>(below, sw[1..first].iter().rev(), &sw[j + 1..], -h, -1.0);
        add_runs::<SET>(rest, sw[first + j..].iter(), &sw[first - j..], h, 1.0);
    }
    for j in 1..=n {
        let (cos_rows, sin_rows) = out[(n + j) * ld..(n + j) * ld + dim].split_at_mut(n + 1);
        let (below, rest) = cos_rows.split_at_mut(j);
        // sin column: S_{j+i} + S_{j-i} (rows 0..=n), C_{i-j} - C_{i+j} (rows 1..=n)
        add_runs::<SET>(below, sw[1..=j].iter().rev(), &sw[j..], h, 1.0);
        add_runs::<SET>(rest, sw[2 * j..].iter(), sw, h, -1.0);
        let (below, rest) = sin_rows.split_at_mut(j - 1);
        add_runs::<SET>(below, cw[1..j].iter().rev(), &cw[j + 1..], h, -1.0);
        add_runs::<SET>(rest, cw.iter(), &cw[2 * j..], h, -1.0);
    }
}

/// `out[k] += h (a_k + sign b_k)` over `out`'s length (`SET`: `out[k] = 0 + ...`).
#[inline(always)]
fn add_runs<'a, const SET: bool>(out: &mut [f64], a: impl Iterator<Item = &'a f64>, b: &[f64], h: f64, sign: f64) {
    if SET {
        out.iter_mut().zip(a).zip(b).for_each(|((o, x), y)| *o = 0.0 + h * (x + sign * y));
    } else {
        out.iter_mut().zip(a).zip(b).for_each(|((o, x), y)| *o += h * (x + sign * y));
    }
}

/// `out[p] += scale * int w phi_p` from weighted moments (`cw`, `sw` of length `>= N + 1`).
pub fn add_projection_from_weighted(cw: &[f64], sw: &[f64], harmonics: usize, scale: f64, out: &mut [f64]) {
    let n = harmonics;
    for k in 0..=n {
        out[k] += scale * cw[k];
        if k >= 1 {
            out[n + k] += scale * sw[k];
        }
    }
}

/// The source paper's antiderivatives, one entry at a time.
///
/// Each function is `int_0^theta (...) dt`; an integral over `[t1, t2]` is the
/// difference of its values, as in the paper's table (`A(th_{m+1}) - A(th_m)`).
/// The starred variants carry the parametric weight `2 cos(nu t)`.
///
/// | name | integrand |
/// |---|---|
/// | `a(i, j)` | `cos(i t) cos(j t)` |
/// | `b(i, j)` | `cos(i t) sin(j t)` |
/// | `c(i, j)` | `sin(i t) cos(j t)` |
/// | `d(i, j)` | `sin(i t) sin(j t)` |
/// | `e(i)` | `cos(i t)` |
/// | `f(i)` | `sin(i t)` |
///
/// Indices are harmonic numbers (`i = 0` is the constant for `a`, `b`, `e`).
pub mod seed {
    /// `int_0^theta cos(k t) dt`.
    fn ac(k: i64, theta: f64) -> f64 {
        if k == 0 {
            theta
        } else {
            (k as f64 * theta).sin() / k as f64
        }
    }
    /// `int_0^theta sin(k t) dt`.
    fn as_(k: i64, theta: f64) -> f64 {
        if k == 0 {
            0.0
        } else {
            (1.0 - (k as f64 * theta).cos()) / k as f64
        }
    }
    fn i(v: usize) -> i64 {
        v as i64
    }

    pub fn a(i1: usize, j1: usize, theta: f64) -> f64 {
        0.5 * (ac(i(i1) - i(j1), theta) + ac(i(i1) + i(j1), theta))
    }
    pub fn b(i1: usize, j2: usize, theta: f64) -> f64 {
        0.5 * (as_(i(j2) + i(i1), theta) + as_(i(j2) - i(i1), theta))
    }
    pub fn c(i2: usize, j1: usize, theta: f64) -> f64 {
        0.5 * (as_(i(i2) + i(j1), theta) + as_(i(i2) - i(j1), theta))
    }
    pub fn d(i2: usize, j2: usize, theta: f64) -> f64 {
        0.5 * (ac(i(i2) - i(j2), theta) - ac(i(i2) + i(j2), theta))
    }
    pub fn e(i1: usize, theta: f64) -> f64 {
        ac(i(i1), theta)
    }
    pub fn f(i2: usize, theta: f64) -> f64 {
        as_(i(i2), theta)
    }

    /// `int_0^theta 2 cos(nu t) cos(i t) cos(j t) dt`.
    pub fn a_star(i1: usize, j1: usize, nu: usize, theta: f64) -> f64 {
        let (p, q, v) = (i(i1), i(j1), i(nu));
        0.5 * (ac(p - q - v, theta) + ac(p - q + v, theta) + ac(p + q - v, theta) + ac(p + q + v, theta))
    }
    /// `int_0^theta 2 cos(nu t) cos(i t) sin(j t) dt`.
    pub fn b_star(i1: usize, j2: usize, nu: usize, theta: f64) -> f64 {
        let (p, q, v) = (i(i1), i(j2), i(nu));
        0.5 * (as_(q + p + v, theta) + as_(q + p - v, theta) + as_(q - p + v, theta) + as_(q - p - v, theta))
    }
    /// `int_0^theta 2 cos(nu t) sin(i t) cos(j t) dt`.
    pub fn c_star(i2: usize, j1: usize, nu: usize, theta: f64) -> f64 {
        b_star(j1, i2, nu, theta)
    }
    /// `int_0^theta 2 cos(nu t) sin(i t) sin(j t) dt`.
    pub fn d_star(i2: usize, j2: usize, nu: usize, theta: f64) -> f64 {
        let (p, q, v) = (i(i2), i(j2), i(nu));
        0.5 * (ac(p - q - v, theta) + ac(p - q + v, theta) - ac(p + q - v, theta) - ac(p + q + v, theta))
    }
    /// `int_0^theta 2 cos(nu t) cos(i t) dt`.
    pub fn e_star(i1: usize, nu: usize, theta: f64) -> f64 {
        ac(i(i1) - i(nu), theta) + ac(i(i1) + i(nu), theta)
    }
    /// `int_0^theta 2 cos(nu t) sin(i t) dt`.
    pub fn f_star(i2: usize, nu: usize, theta: f64) -> f64 {
        as_(i(i2) + i(nu), theta) + as_(i(i2) - i(nu), theta)
    }
}
