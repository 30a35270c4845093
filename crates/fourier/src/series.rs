//! Truncated Fourier series `x(tau) = a0 + sum_{n=1..N} a_n cos(n tau) + b_n sin(n tau)`.
//!
//! # Coefficient layout
//!
//! One layout is used everywhere in the workspace, and it is the order of the
//! IHBM unknown vector:
//!
//! ```text
//! index:  0    1 .. N       N+1 .. 2N
//! coeff:  a0   a1 .. aN     b1  .. bN
//! ```
//!
//! so a series with `N` harmonics has `2N + 1` coefficients. [`cos_index`] and
//! [`sin_index`] give the positions. The basis function at index `p` is
//! `phi_p = cos(p tau)` for `p <= N` (with `phi_0 = 1`) and `sin((p - N) tau)`
//! for `p > N`.

use crate::{roots, FourierError, TWO_PI};

/// Position of `a_n` (`n = 0..=N`) in the coefficient vector.
#[inline]
pub fn cos_index(n: usize) -> usize {
    n
}

/// Position of `b_n` (`n = 1..=N`) in the coefficient vector of a series with `harmonics` = N.
#[inline]
pub fn sin_index(n: usize, harmonics: usize) -> usize {
    debug_assert!(n >= 1 && n <= harmonics);
    harmonics + n
}

/// Number of harmonics `N` of a coefficient vector of length `2N + 1`.
#[inline]
pub fn harmonics_of_len(len: usize) -> Option<usize> {
    (len % 2 == 1).then_some((len - 1) / 2)
}

/// `(cos(n t), sin(n t))` for `n = 1, 2, ...` by complex rotation, re-seeded from
/// `sin_cos` every [`RESEED`] steps so the rounding error stays at a few ulps.
#[derive(Clone, Copy)]
pub(crate) struct HarmonicIter {
    t: f64,
    step: (f64, f64),
    cur: (f64, f64),
    n: usize,
}

pub(crate) const RESEED: usize = 16;

impl HarmonicIter {
    #[inline]
    pub(crate) fn new(t: f64) -> Self {
        let (s, c) = t.sin_cos();
        HarmonicIter { t, step: (c, s), cur: (1.0, 0.0), n: 0 }
    }
}

impl Iterator for HarmonicIter {
    type Item = (f64, f64);
    #[inline]
    fn next(&mut self) -> Option<(f64, f64)> {
        self.n += 1;
        if self.n.is_multiple_of(RESEED) {
            let (s, c) = (self.n as f64 * self.t).sin_cos();
            self.cur = (c, s);
        } else {
            let (c, s) = self.cur;
            let (c1, s1) = self.step;
            self.cur = (c * c1 - s * s1, s * c1 + c * s1);
        }
        Some(self.cur)
    }
}

/// Global maximum and minimum of a series over one period, with where they occur.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extrema {
    pub max: f64,
    pub tau_max: f64,
    pub min: f64,
    pub tau_min: f64,
}

/// A borrowed series: the coefficient slice in the layout of this module.
#[derive(Debug, Clone, Copy)]
pub struct SeriesView<'a> {
    coeffs: &'a [f64],
    harmonics: usize,
}

impl<'a> SeriesView<'a> {
    /// Borrow a coefficient slice of odd length `2N + 1`.
    pub fn new(coeffs: &'a [f64]) -> Result<Self, FourierError> {
        let harmonics = harmonics_of_len(coeffs.len()).ok_or(FourierError::EvenLength { len: coeffs.len() })?;
        Ok(SeriesView { coeffs, harmonics })
    }

    /// The number of harmonics `N`.
    #[inline]
    pub fn harmonics(&self) -> usize {
        self.harmonics
    }

    /// The coefficient slice `[a0, a1..aN, b1..bN]`.
    #[inline]
    pub fn coeffs(&self) -> &'a [f64] {
        self.coeffs
    }

    /// The mean `a0`.
    #[inline]
    pub fn a0(&self) -> f64 {
        self.coeffs[0]
    }

    /// `a_n` for `n = 1..=N`.
    #[inline]
    pub fn cos_coeff(&self, n: usize) -> f64 {
        self.coeffs[cos_index(n)]
    }

    /// `b_n` for `n = 1..=N`.
    #[inline]
    pub fn sin_coeff(&self, n: usize) -> f64 {
        self.coeffs[sin_index(n, self.harmonics)]
    }

    /// Amplitude `sqrt(a_n^2 + b_n^2)` of harmonic `n` (`|a0|` for `n = 0`).
    pub fn amplitude(&self, n: usize) -> f64 {
        if n == 0 {
            self.coeffs[0].abs()
        } else {
            self.cos_coeff(n).hypot(self.sin_coeff(n))
        }
    }

    /// `x(tau)`.
    #[inline]
    pub fn eval(&self, tau: f64) -> f64 {
        let n = self.harmonics;
        let mut x = self.coeffs[0];
        for (k, (c, s)) in HarmonicIter::new(tau).take(n).enumerate() {
            x += self.coeffs[1 + k] * c + self.coeffs[n + 1 + k] * s;
        }
        x
    }

    /// `[x, x', x'']` at `tau` (derivatives with respect to `tau`).
    #[inline]
    pub fn eval_derivs(&self, tau: f64) -> [f64; 3] {
        let n = self.harmonics;
        let (mut x, mut d1, mut d2) = (self.coeffs[0], 0.0, 0.0);
        for (k, (c, s)) in HarmonicIter::new(tau).take(n).enumerate() {
            let m = (k + 1) as f64;
            let (a, b) = (self.coeffs[1 + k], self.coeffs[n + 1 + k]);
            let v = a * c + b * s;
            x += v;
            d1 += m * (b * c - a * s);
            d2 -= m * m * v;
        }
        [x, d1, d2]
    }

    /// `[x, x']` at `tau`: [`SeriesView::eval_derivs`] without `x''` (bit for
    /// bit its first two entries), for Newton steps on `x`.
    #[inline]
    pub fn eval_slope(&self, tau: f64) -> [f64; 2] {
        let n = self.harmonics;
        let (mut x, mut d1) = (self.coeffs[0], 0.0);
        for (k, (c, s)) in HarmonicIter::new(tau).take(n).enumerate() {
            let m = (k + 1) as f64;
            let (a, b) = (self.coeffs[1 + k], self.coeffs[n + 1 + k]);
            x += a * c + b * s;
            d1 += m * (b * c - a * s);
        }
        [x, d1]
    }

    /// Values at the `m` uniform points `tau_k = 2 pi k / m`, `k = 0..m`, into `out`.
    pub fn eval_grid_into(&self, out: &mut [f64]) {
        let m = out.len();
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.eval(TWO_PI * k as f64 / m as f64);
        }
    }

    /// Values at `m` uniform points over one period.
    pub fn eval_grid(&self, m: usize) -> Vec<f64> {
        let mut v = vec![0.0; m];
        self.eval_grid_into(&mut v);
        v
    }

    /// `x'(tau)` as a series in the same layout.
    pub fn derivative(&self) -> FourierSeries {
        let n = self.harmonics;
        let mut d = vec![0.0; 2 * n + 1];
        for k in 1..=n {
            let (a, b) = (self.cos_coeff(k), self.sin_coeff(k));
            d[cos_index(k)] = k as f64 * b;
            d[sin_index(k, n)] = -(k as f64) * a;
        }
        FourierSeries { coeffs: d }
    }

    /// `sum_n n^p sqrt(a_n^2 + b_n^2)`: a bound on `|x^(p)(tau)|` (`p >= 1`), and on
    /// `|x - a0|` for `p = 0`.
    pub fn derivative_bound(&self, p: i32) -> f64 {
        (1..=self.harmonics).map(|k| (k as f64).powi(p) * self.amplitude(k)).sum()
    }

    /// The global maximum and minimum over one period, located to rounding
    /// ([`roots::extrema`]: certified by derivative bounds, only the two
    /// extremal critical points polished).
    pub fn extrema(&self) -> Extrema {
        roots::extrema::extrema(*self)
    }
}

/// An owned series in the layout of this module.
#[derive(Debug, Clone, PartialEq)]
pub struct FourierSeries {
    coeffs: Vec<f64>,
}

impl FourierSeries {
    /// The zero series with `harmonics` = N.
    pub fn zeros(harmonics: usize) -> Self {
        FourierSeries { coeffs: vec![0.0; 2 * harmonics + 1] }
    }

    /// Take a coefficient vector `[a0, a1..aN, b1..bN]`; every entry must be finite.
    pub fn from_coeffs(coeffs: Vec<f64>) -> Result<Self, FourierError> {
        harmonics_of_len(coeffs.len()).ok_or(FourierError::EvenLength { len: coeffs.len() })?;
        if let Some((index, &value)) = coeffs.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(FourierError::NonFinite { index, value });
        }
        Ok(FourierSeries { coeffs })
    }

    /// Build from the mean, the cosine coefficients `a1..aN` and the sine coefficients `b1..bN`.
    pub fn from_parts(a0: f64, a: &[f64], b: &[f64]) -> Result<Self, FourierError> {
        if a.len() != b.len() {
            return Err(FourierError::PartMismatch { cos: a.len(), sin: b.len() });
        }
        let mut c = Vec::with_capacity(2 * a.len() + 1);
        c.push(a0);
        c.extend_from_slice(a);
        c.extend_from_slice(b);
        Self::from_coeffs(c)
    }

    /// Borrow as a [`SeriesView`].
    #[inline]
    pub fn view(&self) -> SeriesView<'_> {
        SeriesView { coeffs: &self.coeffs, harmonics: (self.coeffs.len() - 1) / 2 }
    }

    /// The coefficients.
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// Mutable coefficients (the length is fixed).
    pub fn coeffs_mut(&mut self) -> &mut [f64] {
        &mut self.coeffs
    }

    /// The number of harmonics `N`.
    pub fn harmonics(&self) -> usize {
        (self.coeffs.len() - 1) / 2
    }

    /// The same series with `harmonics` = M, truncated or padded with zeros.
    pub fn resized(&self, harmonics: usize) -> FourierSeries {
        let v = self.view();
        let keep = harmonics.min(v.harmonics());
        let mut out = FourierSeries::zeros(harmonics);
        out.coeffs[0] = v.a0();
        for k in 1..=keep {
            out.coeffs[cos_index(k)] = v.cos_coeff(k);
            out.coeffs[sin_index(k, harmonics)] = v.sin_coeff(k);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn direct(c: &[f64], t: f64) -> [f64; 3] {
        let n = (c.len() - 1) / 2;
        let mut r = [c[0], 0.0, 0.0];
        for k in 1..=n {
            let kf = k as f64;
            let (s, co) = (kf * t).sin_cos();
            r[0] += c[k] * co + c[n + k] * s;
            r[1] += kf * (c[n + k] * co - c[k] * s);
            r[2] -= kf * kf * (c[k] * co + c[n + k] * s);
        }
        r
    }

    #[test]
    fn recurrence_evaluation_matches_direct_sums_for_many_harmonics() {
        let n = 256;
        let c: Vec<f64> = (0..2 * n + 1).map(|i| ((i * 7919) % 97) as f64 / 97.0 - 0.5).collect();
        let v = SeriesView::new(&c).unwrap();
        for &t in &[0.0, 0.3, 1.7, 3.1, 6.2] {
            let got = v.eval_derivs(t);
            let want = direct(&c, t);
            for p in 0..3 {
                let scale = v.derivative_bound(2 * p as i32).max(1.0);
                assert!((got[p] - want[p]).abs() < 1e-13 * scale, "p={p} t={t}");
            }
            assert!((v.eval(t) - want[0]).abs() < 1e-12);
            // the slope-only evaluation of Newton's polish: the same bits
            let [x, d] = v.eval_slope(t);
            assert_eq!((x.to_bits(), d.to_bits()), (got[0].to_bits(), got[1].to_bits()), "t={t}");
        }
    }

    #[test]
    fn extrema_of_a_known_series() {
        // x = cos(tau) + 0.25 cos(2 tau): max 1.25 at 0, min at cos(tau) = -1 -> 0.25 - 1 = -0.75.
        let x = FourierSeries::from_parts(0.0, &[1.0, 0.25], &[0.0, 0.0]).unwrap();
        let e = x.view().extrema();
        assert!((e.max - 1.25).abs() < 1e-15);
        assert!((e.min + 0.75).abs() < 1e-15);
        assert!(e.tau_max.abs() < 1e-12 || (e.tau_max - TWO_PI).abs() < 1e-12);
        assert!((e.tau_min - std::f64::consts::PI).abs() < 1e-7);
    }

    #[test]
    fn extrema_beat_a_dense_grid() {
        let c: Vec<f64> = (0..2 * 40 + 1).map(|i| (((i * 31) % 17) as f64 - 8.0) / (1.0 + i as f64)).collect();
        let v = SeriesView::new(&c).unwrap();
        let e = v.extrema();
        let grid = v.eval_grid(200_000);
        let gmax = grid.iter().cloned().fold(f64::MIN, f64::max);
        let gmin = grid.iter().cloned().fold(f64::MAX, f64::min);
        assert!(e.max >= gmax - 1e-14 && e.max - gmax < 1e-6);
        assert!(e.min <= gmin + 1e-14 && gmin - e.min < 1e-6);
        assert!(v.eval_derivs(e.tau_max)[1].abs() < 1e-10 * v.derivative_bound(1));
    }

    #[test]
    fn layout_errors() {
        assert_eq!(FourierSeries::from_coeffs(vec![1.0, 2.0]), Err(FourierError::EvenLength { len: 2 }));
        assert!(matches!(FourierSeries::from_coeffs(vec![f64::NAN]), Err(FourierError::NonFinite { index: 0, .. })));
        assert!(FourierSeries::from_parts(0.0, &[1.0], &[]).is_err());
        let x = FourierSeries::from_parts(1.0, &[2.0, 3.0], &[4.0, 5.0]).unwrap();
        assert_eq!(x.coeffs(), &[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(x.view().sin_coeff(2), 5.0);
        assert_eq!(x.resized(1).coeffs(), &[1.0, 2.0, 4.0]);
        assert_eq!(x.resized(3).coeffs(), &[1.0, 2.0, 3.0, 0.0, 4.0, 5.0, 0.0]);
    }
}
