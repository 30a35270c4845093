//! Floquet stability of a periodic orbit of the generic model (docs/theory.md
//! sections 4 and 7).
//!
//! The variational equation in the state `y = (dq, dq')` of dimension `2n`:
//!
//! ```text
//! y' = A(t) y,   A(t) = [[0, I], [-M^-1 K(t), -M^-1 C_total]]
//! K(t) = K + sum_{e in contact at t} g_e(Omega t) w_e w_e^T,   C_total = C + sum_e c_e w_e w_e^T
//! ```
//!
//! Every `f_b` is continuous, so the flow needs no saltation at the switching
//! times, which are the union of all elements' contact-interval ends. On each
//! piece between switching times the contact set is fixed: a piece whose
//! active elements have no stiffness variation has constant `A` and the exact
//! flow `exp(A h)`; otherwise fourth-order Magnus steps with two Gauss points.
//! The monodromy `Phi(T)`, `T = 2 pi nu / Omega`, has the `2n` Floquet
//! multipliers as eigenvalues; Liouville's formula
//! `det Phi(T) = exp(-trace(M^-1 C_total) T)` checks the bookkeeping.

use crate::dense::{eigenvalues, DenseError};
use crate::floquet::{expm2, Magnus2, MonodromyOptions};
use backlash::ContactInterval;
use gearmodel::Model;
use serde::{Deserialize, Serialize};

/// Floquet multipliers of an orbit of the generic model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFloquet {
    /// `Phi(T)`, row-major `2n x 2n`.
    pub monodromy: Vec<f64>,
    /// All `2n` multipliers `(re, im)`, largest modulus first.
    pub multipliers: Vec<(f64, f64)>,
    pub spectral_radius: f64,
    /// `|det Phi - exp(-trace(M^-1 C_total) T)| / exp(-trace(M^-1 C_total) T)`.
    pub liouville_error: f64,
    pub stable: bool,
}

/// Row-major square matrix product `a b` of order `n`.
pub fn matmul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    matmul_into(a, b, n, &mut c);
    c
}

fourier::avx2_build! {
    /// `c = a b` (row-major, order `n`) into a caller buffer; the orders of one
    /// to four coordinates (`2n`) and of their augmented flows (`2n + 1`,
    /// `mdof_refine`) with their sizes known at compile time (an AVX2 build,
    /// `fourier::wide`).
    pub(crate) fn matmul_into(a: &[f64], b: &[f64], n: usize, c: &mut [f64]) => matmul_into_body;
}

#[inline(always)]
fn matmul_into_body(a: &[f64], b: &[f64], n: usize, c: &mut [f64]) {
    match n {
        2 => matmul_fixed::<2>(a, b, c),
        3 => matmul_fixed::<3>(a, b, c),
        4 => matmul_fixed::<4>(a, b, c),
        5 => matmul_fixed::<5>(a, b, c),
        6 => matmul_fixed::<6>(a, b, c),
        7 => matmul_fixed::<7>(a, b, c),
        8 => matmul_fixed::<8>(a, b, c),
        9 => matmul_fixed::<9>(a, b, c),
        _ => matmul_dyn(a, b, n, c),
    }
}

#[inline(always)]
fn matmul_fixed<const N: usize>(a: &[f64], b: &[f64], c: &mut [f64]) {
    let (a, b, c) = (&a[..N * N], &b[..N * N], &mut c[..N * N]);
    for i in 0..N {
        let mut row = [0.0; N];
        for k in 0..N {
            let aik = a[i * N + k];
            for j in 0..N {
                row[j] += aik * b[k * N + j];
            }
        }
        c[i * N..(i + 1) * N].copy_from_slice(&row);
    }
}

/// Is the last row of the row-major `a` of order `n` `(0, .., 0, c)`? (An
/// augmented affine flow `[[A, g], [0, 0]]` of `mdof_refine`, its powers and
/// transition matrices.)
fn affine_shape(a: &[f64], n: usize) -> bool {
    a[(n - 1) * n..n * n - 1].iter().all(|&v| v == 0.0)
}

fourier::avx2_build! {
    /// [`matmul_into`] for two matrices of [`affine_shape`]: the product keeps
    /// that shape, so its last row is `(0, .., 0, c_a c_b)` and the other rows
    /// skip the last row of `b` but its corner. The same sums in the same order
    /// as the full product, without the terms that are exact zeros.
    fn matmul_affine_into(a: &[f64], b: &[f64], n: usize, c: &mut [f64]) => matmul_affine_into_body;
}

#[inline(always)]
fn matmul_affine_into_body(a: &[f64], b: &[f64], n: usize, c: &mut [f64]) {
    match n {
        3 => matmul_affine::<3>(a, b, c),
        4 => matmul_affine::<4>(a, b, c),
        5 => matmul_affine::<5>(a, b, c),
        6 => matmul_affine::<6>(a, b, c),
        7 => matmul_affine::<7>(a, b, c),
        8 => matmul_affine::<8>(a, b, c),
        9 => matmul_affine::<9>(a, b, c),
        _ => matmul_into(a, b, n, c),
    }
}

#[inline(always)]
fn matmul_affine<const N: usize>(a: &[f64], b: &[f64], c: &mut [f64]) {
    let (a, b, c) = (&a[..N * N], &b[..N * N], &mut c[..N * N]);
    let last = N - 1;
    for i in 0..last {
        let mut row = [0.0; N];
        for k in 0..last {
            let aik = a[i * N + k];
            for j in 0..N {
                row[j] += aik * b[k * N + j];
            }
        }
        row[last] += a[i * N + last] * b[last * N + last];
        c[i * N..(i + 1) * N].copy_from_slice(&row);
    }
    c[last * N..].iter_mut().for_each(|v| *v = 0.0);
    c[last * N + last] = a[last * N + last] * b[last * N + last];
}

#[inline(always)]
fn matmul_dyn(a: &[f64], b: &[f64], n: usize, c: &mut [f64]) {
    c.iter_mut().for_each(|v| *v = 0.0);
    for (ci, ai) in c.chunks_exact_mut(n).zip(a.chunks_exact(n)) {
        for (&aik, bk) in ai.iter().zip(b.chunks_exact(n)) {
            if aik != 0.0 {
                ci.iter_mut().zip(bk).for_each(|(cij, bkj)| *cij += aik * bkj);
            }
        }
    }
}

/// `exp(A)` by scaling and squaring with a Taylor polynomial (truncation below
/// `1e-18` once `||A||_1 / 2^s <= 1/4`); 2x2 matrices in closed form.
pub fn expm(a: &[f64], n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n * n];
    expm_into(a, n, &mut out, &mut std::array::from_fn(|_| vec![0.0; n * n]));
    out
}

/// Smallest Taylor degree `k` whose remainder bound
/// `x^(k+1) / (k+1)! / (1 - x)` for `||X||_1 = x <= 1/4` is below `1e-18`.
fn taylor_degree(x: f64) -> usize {
    let mut term = x;
    for k in 1..18 {
        term *= x / (k + 1) as f64;
        if term / (1.0 - x) < 1e-18 {
            return k;
        }
    }
    18
}

fourier::avx2_build! {
    /// [`expm`] into `out` with four scratch matrices of order `n`.
    ///
    /// The Taylor polynomial by Paterson-Stockmeyer in blocks of three,
    /// `sum_i Y^i B_i` with `Y = X^3`, `B_i = c_3i I + c_3i+1 X + c_3i+2 X^2`:
    /// `2 + k / 3` products for degree `k` instead of `k`.
    pub(crate) fn expm_into(a: &[f64], n: usize, out: &mut [f64], scratch: &mut [Vec<f64>; 4]) => expm_into_body;
}

#[inline(always)]
fn expm_into_body(a: &[f64], n: usize, out: &mut [f64], scratch: &mut [Vec<f64>; 4]) {
    if n == 2 {
        out.copy_from_slice(&expm2(a));
        return;
    }
    let norm = (0..n).map(|j| (0..n).map(|i| a[i * n + j].abs()).sum::<f64>()).fold(0.0, f64::max);
    let s = if norm > 0.25 { (norm / 0.25).log2().ceil() as i32 } else { 0 };
    let scale = 0.5f64.powi(s);
    let k = taylor_degree(norm * scale);
    let mut c = [1.0f64; 19];
    (1..=k).for_each(|j| c[j] = c[j - 1] / j as f64);
    let [x, x2, x3, t] = scratch;
    x.iter_mut().zip(a).for_each(|(x, a)| *x = a * scale);
    // an augmented affine flow [[A, g], [0, 0]]: every product below keeps its shape
    let matmul_into = if (3..=9).contains(&n) && affine_shape(a, n) { matmul_affine_into } else { matmul_into };
    matmul_into(x, x, n, x2);
    matmul_into(x2, x, n, x3);
    // m += c_3i I + c_3i+1 X + c_3i+2 X^2 (terms beyond the degree left out)
    let block = |i: usize, m: &mut [f64]| taylor_block(3 * i, k, &c, (x, x2), n, m);
    let blocks = k / 3 + 1;
    out.iter_mut().for_each(|v| *v = 0.0);
    block(blocks - 1, out);
    // each product goes into the other buffer (no copies); `in_out` says
    // whether the latest result is in `out`
    let (mut cur, mut spare): (&mut [f64], &mut [f64]) = (out, t);
    let mut in_out = true;
    for i in (0..blocks - 1).rev() {
        matmul_into(x3, cur, n, spare);
        block(i, spare);
        std::mem::swap(&mut cur, &mut spare);
        in_out = !in_out;
    }
    for _ in 0..s {
        matmul_into(cur, cur, n, spare);
        std::mem::swap(&mut cur, &mut spare);
        in_out = !in_out;
    }
    if !in_out {
        spare.copy_from_slice(cur);
    }
}

/// `m += c_j I + c_j+1 X + c_j+2 X^2`, the terms beyond the degree `k` left
/// out (`m`, `x`, `x2` of one order `n`): a block of [`expm_into`]'s
/// polynomial, inlined into its AVX2 build.
#[inline(always)]
fn taylor_block(j: usize, k: usize, c: &[f64; 19], (x, x2): (&[f64], &[f64]), n: usize, m: &mut [f64]) {
    if j <= k {
        (0..n).for_each(|d| m[d * n + d] += c[j]);
    }
    if j + 2 <= k {
        m.iter_mut().zip(x.iter().zip(x2.iter())).for_each(|(m, (p, q))| {
            *m += c[j + 1] * p;
            *m += c[j + 2] * q;
        });
    } else if j < k {
        m.iter_mut().zip(x.iter()).for_each(|(m, p)| *m += c[j + 1] * p);
    }
}

/// Determinant of a row-major matrix by Gaussian elimination with partial pivoting.
pub fn determinant(a: &[f64], n: usize) -> f64 {
    let mut m = a.to_vec();
    let mut det = 1.0;
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| m[i * n + c].abs().total_cmp(&m[j * n + c].abs())).unwrap_or(c);
        if m[p * n + c] == 0.0 {
            return 0.0;
        }
        if p != c {
            for j in 0..n {
                m.swap(p * n + j, c * n + j);
            }
            det = -det;
        }
        det *= m[c * n + c];
        for i in c + 1..n {
            let f = m[i * n + c] / m[c * n + c];
            for j in c..n {
                m[i * n + j] -= f * m[c * n + j];
            }
        }
    }
    det
}

/// Inverse of a symmetric positive definite row-major matrix (Gauss-Jordan; `M` is validated SPD).
pub fn inverse(a: &[f64], n: usize) -> Vec<f64> {
    let mut m = a.to_vec();
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        inv[i * n + i] = 1.0;
    }
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| m[i * n + c].abs().total_cmp(&m[j * n + c].abs())).unwrap_or(c);
        for j in 0..n {
            m.swap(p * n + j, c * n + j);
            inv.swap(p * n + j, c * n + j);
        }
        let d = m[c * n + c];
        for j in 0..n {
            m[c * n + j] /= d;
            inv[c * n + j] /= d;
        }
        for i in 0..n {
            if i != c {
                let f = m[i * n + c];
                for j in 0..n {
                    m[i * n + j] -= f * m[c * n + j];
                    inv[i * n + j] -= f * inv[c * n + j];
                }
            }
        }
    }
    inv
}

/// The pieces of the variational equation that depend on the model's
/// matrices, not on `Omega` (kept by [`FloquetWorkspace`] while they stay).
#[derive(Debug, Clone)]
pub(crate) struct TangentParts {
    n: usize,
    /// `A` without the elements: `[[0, I], [-M^-1 K, -M^-1 C_total]]`, row-major `2n x 2n`.
    base: Vec<f64>,
    /// `(M^-1 w_e) w_e^T` for every element, row-major `n x n`.
    mww: Vec<Vec<f64>>,
    /// Elements whose stiffness varies in time (a harmonic with `eps != 0`).
    varying: Vec<bool>,
    /// `trace(M^-1 C_total)`, for Liouville's check.
    damping_trace: f64,
}

/// The variational equation of one orbit: the model's parts at `omega`.
pub(crate) struct Tangent<'a> {
    model: &'a Model,
    omega: f64,
    parts: std::borrow::Cow<'a, TangentParts>,
}

/// Scratch of the flow, all row-major `2n x 2n` (`2n + 1` for the augmented
/// flow of `mdof_refine`): the two Gauss-point matrices, the Magnus exponent,
/// its exponential.
pub(crate) struct FlowScratch {
    pub(crate) a1: Vec<f64>,
    pub(crate) a2: Vec<f64>,
    /// `D = K1 - K2` (`n x n`) and `df = f1 - f2` (`n`) of [`FlowScratch::magnus_step`].
    dk: Vec<f64>,
    df: Vec<f64>,
    om: Vec<f64>,
    pub(crate) e: Vec<f64>,
    tmp: Vec<f64>,
    exp: [Vec<f64>; 4],
}

impl Default for FlowScratch {
    fn default() -> Self {
        FlowScratch::deferred()
    }
}

impl FlowScratch {
    pub(crate) fn new(d: usize) -> Self {
        let z = || vec![0.0; d * d];
        FlowScratch {
            a1: z(),
            a2: z(),
            dk: vec![0.0; (d / 2) * (d / 2)],
            df: vec![0.0; d / 2],
            om: z(),
            e: z(),
            tmp: z(),
            exp: [z(), z(), z(), z()],
        }
    }

    /// A workspace allocated at its first use by [`Tangent::advance`]: the
    /// Magnus steps of one coordinate run without one. Also its `Default`.
    pub(crate) fn deferred() -> Self {
        let e = Vec::new;
        FlowScratch { a1: e(), a2: e(), dk: e(), df: e(), om: e(), e: e(), tmp: e(), exp: [e(), e(), e(), e()] }
    }

    /// Buffers of order `d`, allocated unless they are.
    fn ensure(&mut self, d: usize) {
        if self.a1.len() != d * d {
            *self = FlowScratch::new(d);
        }
    }

    /// The step flow of Magnus-4 over a step `h` into `e`, from the matrices
    /// at the two Gauss points in `a1`, `a2`:
    /// `exp(h/2 (A1 + A2) + sqrt(3)/12 h^2 [A2, A1])`.
    ///
    /// The matrices are those of the variational equation,
    /// `A_i = [[0, I], [-K_i, -C]]` (order `d = 2n`; `K_i = M^-1 K(t_i)`,
    /// `C = M^-1 C_total`), or of the augmented flow,
    /// `[[A_i, (0; f_i)], [0, 0]]` (order `2n + 1`), with the same `C`; then the
    /// commutator is `[[-D, 0, df], [C D, D, -C df], [0, 0, 0]]` with
    /// `D = K1 - K2` and `df = f1 - f2`: one `n x n` product instead of two
    /// of order `d`.
    pub(crate) fn magnus_step(&mut self, h: f64, d: usize) {
        // the exponent's loops compiled for the orders of one to four
        // coordinates as well (a constant order fixes their trip counts)
        match d {
            4 => self.magnus_step_of_order(h, 4),
            5 => self.magnus_step_of_order(h, 5),
            6 => self.magnus_step_of_order(h, 6),
            7 => self.magnus_step_of_order(h, 7),
            8 => self.magnus_step_of_order(h, 8),
            9 => self.magnus_step_of_order(h, 9),
            _ => self.magnus_step_of_order(h, d),
        }
    }

    #[inline(always)]
    fn magnus_step_of_order(&mut self, h: f64, d: usize) {
        let (n, augmented) = (d / 2, d % 2 == 1);
        let (a1, a2, om) = (&self.a1[..d * d], &self.a2[..d * d], &mut self.om[..d * d]);
        let (dk, df) = (&mut self.dk[..n * n], &mut self.df[..n]);
        debug_assert!(variational_shape(a1, a2, n, augmented), "magnus_step needs [[0, I], [-K, -C]] matrices");
        let f = 3f64.sqrt() / 12.0 * h * h;
        om.iter_mut().zip(a1.iter().zip(a2)).for_each(|(o, (x, y))| *o = 0.5 * h * (x + y));
        let lower = |a: &[f64], i: usize, j: usize| a[(n + i) * d + j];
        // D = K1 - K2, with -K_i the lower-left block of A_i
        for i in 0..n {
            for j in 0..n {
                dk[i * n + j] = lower(a2, i, j) - lower(a1, i, j);
            }
        }
        for i in 0..n {
            for j in 0..n {
                let dij = dk[i * n + j];
                om[i * d + j] -= f * dij;
                om[(n + i) * d + n + j] += f * dij;
                // (C D)_ij, with -C the lower-right block
                let cd: f64 = (0..n).map(|k| -lower(a1, i, n + k) * dk[k * n + j]).sum();
                om[(n + i) * d + j] += f * cd;
            }
        }
        if augmented {
            let last = 2 * n;
            df.iter_mut().enumerate().for_each(|(k, v)| *v = lower(a1, k, last) - lower(a2, k, last));
            for i in 0..n {
                om[i * d + last] += f * df[i];
                let cdf: f64 = (0..n).map(|k| lower(a1, i, n + k) * df[k]).sum();
                om[(n + i) * d + last] += f * cdf;
            }
        }
        expm_into(om, d, &mut self.e, &mut self.exp);
    }

    /// The Gauss points `(1/2 -+ sqrt(3)/6) h` of a step.
    pub(crate) fn gauss_points(h: f64) -> (f64, f64) {
        let g = 3f64.sqrt() / 6.0;
        ((0.5 - g) * h, (0.5 + g) * h)
    }

    /// `phi = e phi`.
    pub(crate) fn apply_exp(&mut self, phi: &mut [f64], d: usize) {
        matmul_into(&self.e, phi, d, &mut self.tmp);
        phi.copy_from_slice(&self.tmp);
    }
}

impl TangentParts {
    pub(crate) fn new(model: &Model) -> Self {
        let n = model.dof();
        let minv = mass_inverse(model);
        let k: Vec<f64> = model.stiffness.iter().flatten().copied().collect();
        let (mk, mc) = (matmul(&minv, &k, n), matmul(&minv, &model.total_damping(), n));
        let d = 2 * n;
        let mut base = vec![0.0; d * d];
        for i in 0..n {
            base[i * d + n + i] = 1.0;
            for j in 0..n {
                base[(n + i) * d + j] = -mk[i * n + j];
                base[(n + i) * d + n + j] = -mc[i * n + j];
            }
        }
        let mww = model
            .elements
            .iter()
            .map(|e| {
                let mw: Vec<f64> = (0..n).map(|i| (0..n).map(|j| minv[i * n + j] * e.direction[j]).sum()).collect();
                (0..n * n).map(|ij| mw[ij / n] * e.direction[ij % n]).collect()
            })
            .collect();
        let varying = model.elements.iter().map(|e| e.stiffness_harmonics.iter().any(|h| h.eps != 0.0)).collect();
        TangentParts { n, base, mww, varying, damping_trace: damping_trace(&mc, n) }
    }
}

/// `M^-1`, row-major.
pub(crate) fn mass_inverse(model: &Model) -> Vec<f64> {
    inverse(&model.mass.iter().flatten().copied().collect::<Vec<_>>(), model.dof())
}

/// `trace(M^-1 C_total)` from the product `mc = M^-1 C_total` (order `n`).
fn damping_trace(mc: &[f64], n: usize) -> f64 {
    (0..n).map(|i| mc[i * n + i]).sum()
}

impl<'a> Tangent<'a> {
    pub(crate) fn new(model: &'a Model, omega: f64) -> Self {
        Tangent { model, omega, parts: std::borrow::Cow::Owned(TangentParts::new(model)) }
    }

    /// The variational equation at `omega` on `parts` made from `model`.
    pub(crate) fn with_parts(model: &'a Model, omega: f64, parts: &'a TangentParts) -> Self {
        Tangent { model, omega, parts: std::borrow::Cow::Borrowed(parts) }
    }

    /// `A(t)` for the contact set `active` into `a` (row-major `2n x 2n`):
    /// `-M^-1 K(t) = -M^-1 K - sum_e g_e(t) (M^-1 w_e) w_e^T`.
    pub(crate) fn matrix_into(&self, t: f64, active: &[bool], a: &mut [f64]) {
        let tau = self.omega * t;
        self.matrix_with(active, |e| self.model.elements[e].stiffness_at(tau), a);
    }

    /// `A` for the contact set `active` with element `e`'s stiffness `g(e)`.
    pub(crate) fn matrix_with(&self, active: &[bool], g: impl Fn(usize) -> f64, a: &mut [f64]) {
        self.matrix_in_rows(active, g, a, 2 * self.parts.n);
    }

    /// [`Tangent::matrix_with`] into the first `2n` entries of the first `2n`
    /// rows of `a`, whose rows have length `row_len` (the augmented flow's
    /// matrix of order `2n + 1`); the rest of `a` is left as it is.
    pub(crate) fn matrix_in_rows(&self, active: &[bool], g: impl Fn(usize) -> f64, a: &mut [f64], row_len: usize) {
        // compiled for one to four coordinates as well (constant trip counts)
        match self.parts.n {
            1 => self.matrix_in_rows_of(1, active, g, a, row_len),
            2 => self.matrix_in_rows_of(2, active, g, a, row_len),
            3 => self.matrix_in_rows_of(3, active, g, a, row_len),
            4 => self.matrix_in_rows_of(4, active, g, a, row_len),
            n => self.matrix_in_rows_of(n, active, g, a, row_len),
        }
    }

    #[inline(always)]
    fn matrix_in_rows_of(&self, n: usize, active: &[bool], g: impl Fn(usize) -> f64, a: &mut [f64], row_len: usize) {
        let d = 2 * n;
        for (row, base) in a.chunks_mut(row_len).zip(self.parts.base[..d * d].chunks_exact(d)) {
            row[..d].copy_from_slice(base);
        }
        for (e, (mww, _)) in self.parts.mww.iter().zip(active).enumerate().filter(|(_, (_, &on))| on) {
            let g = g(e);
            for (row, m) in a[n * row_len..].chunks_mut(row_len).zip(mww[..n * n].chunks_exact(n)) {
                row[..n].iter_mut().zip(m).for_each(|(a, m)| *a -= g * m);
            }
        }
    }

    /// `phi = Phi(t1, t0) phi` with the contact set fixed over `[t0, t1]`.
    fn advance(&self, t0: f64, t1: f64, active: &[bool], opts: MonodromyOptions, w: &mut FlowScratch, phi: &mut [f64]) {
        let d = 2 * self.parts.n;
        let len = t1 - t0;
        let varying = self.parts.varying.iter().zip(active).any(|(&v, &on)| v && on);
        if !varying {
            w.ensure(d);
            self.matrix_into(t0, active, &mut w.om);
            w.om.iter_mut().for_each(|v| *v *= len);
            expm_into(&w.om, d, &mut w.e, &mut w.exp);
            w.apply_exp(phi, d);
            return;
        }
        let steps = (len / opts.max_step).ceil().max(1.0) as usize;
        let h = len / steps as f64;
        let (g1, g2) = FlowScratch::gauss_points(h);
        // the stiffness at the Gauss points of successive steps by rotating phasors
        let wave = |at: f64| -> Vec<StiffnessWave> {
            let elements = self.model.elements.iter();
            elements.map(|e| StiffnessWave::new(e, self.omega * (t0 + at), self.omega * h)).collect()
        };
        let (mut w1, mut w2) = (wave(g1), wave(g2));
        if d == 2 {
            self.advance_one_coordinate(steps, h, active, (&w1, &w2), phi);
            return;
        }
        w.ensure(d);
        for _ in 0..steps {
            self.matrix_with(active, |e| w1[e].value(), &mut w.a1);
            self.matrix_with(active, |e| w2[e].value(), &mut w.a2);
            w.magnus_step(h, d);
            w.apply_exp(phi, d);
            w1.iter_mut().chain(w2.iter_mut()).for_each(StiffnessWave::step);
        }
    }

    /// [`Tangent::advance`]'s Magnus steps for one coordinate (`2 x 2`) in
    /// closed form ([`Magnus2`]): `A_i = B + delta_i E` with
    /// `delta_i = -sum_e g_e(t_i) (M^-1 w_e) w_e` over the active elements.
    fn advance_one_coordinate(
        &self,
        steps: usize,
        h: f64,
        active: &[bool],
        (w1, w2): (&[StiffnessWave], &[StiffnessWave]),
        phi: &mut [f64],
    ) {
        let b = &self.parts.base;
        let step = Magnus2::new([b[0], b[1], b[2], b[3]], h);
        let (mut delta1, mut delta2) = (DeltaWave::new(self, active, w1), DeltaWave::new(self, active, w2));
        let mut p = [phi[0], phi[1], phi[2], phi[3]];
        for _ in 0..steps {
            step.advance(delta1.value(), delta2.value(), &mut p);
            delta1.step();
            delta2.step();
        }
        phi.copy_from_slice(&p);
    }
}

/// `delta(t) = -sum_e m_e g_e(t)` over the active elements of one coordinate
/// (`m_e = (M^-1 w_e) w_e`) at one Gauss point of successive steps: the
/// constant part and every stiffness harmonic's phasor in one flat list, so a
/// step costs one pass over the harmonics.
struct DeltaWave {
    constant: f64,
    /// `-m_e k_e 2 eps_h`, the phasor `(cos, sin)`, its rotation per step.
    terms: Vec<WaveTerm>,
}

impl DeltaWave {
    fn new(tangent: &Tangent<'_>, active: &[bool], waves: &[StiffnessWave]) -> Self {
        let mut constant = 0.0;
        let mut terms = Vec::new();
        for (e, wave) in waves.iter().enumerate().filter(|&(e, _)| active[e]) {
            let m = tangent.parts.mww[e][0] * wave.mean;
            constant -= m;
            terms.extend(wave.terms.iter().map(|&(a, phasor, rotation)| (-m * a, phasor, rotation)));
        }
        DeltaWave { constant, terms }
    }

    fn value(&self) -> f64 {
        self.constant + self.terms.iter().map(|(a, (c, _), _)| a * c).sum::<f64>()
    }

    fn step(&mut self) {
        rotate(&mut self.terms);
    }
}

/// `g_e(tau)` at `tau_0, tau_0 + dtau, ..` by rotating each harmonic's phasor
/// `(cos, sin)(h tau + phase)` by `h dtau` per step instead of evaluating `cos`
/// (the rotation's rounding grows like the number of steps: ~1e-13 after 1000).
struct StiffnessWave {
    mean: f64,
    terms: Vec<WaveTerm>,
}

/// One stiffness harmonic: `2 eps`, the phasor `(cos, sin)`, its rotation per step.
type WaveTerm = (f64, (f64, f64), (f64, f64));

impl StiffnessWave {
    fn new(e: &gearmodel::Element, tau0: f64, dtau: f64) -> Self {
        let terms = e
            .stiffness_harmonics
            .iter()
            .map(|h| {
                let hf = h.harmonic as f64;
                let (s, c) = (hf * tau0 + h.phase).sin_cos();
                let (sr, cr) = (hf * dtau).sin_cos();
                (2.0 * h.eps, (c, s), (cr, sr))
            })
            .collect();
        StiffnessWave { mean: e.stiffness, terms }
    }

    fn value(&self) -> f64 {
        self.mean * (1.0 + self.terms.iter().map(|(a, (c, _), _)| a * c).sum::<f64>())
    }

    fn step(&mut self) {
        rotate(&mut self.terms);
    }
}

/// Every phasor of `terms` rotated by one step.
fn rotate(terms: &mut [WaveTerm]) {
    for (_, (c, s), (cr, sr)) in terms {
        (*c, *s) = (*c * *cr - *s * *sr, *s * *cr + *c * *sr);
    }
}

/// Do `a1`, `a2` have the block shape [`FlowScratch::magnus_step`] relies on?
fn variational_shape(a1: &[f64], a2: &[f64], n: usize, augmented: bool) -> bool {
    let d = 2 * n + usize::from(augmented);
    let at = |a: &[f64], i: usize, j: usize| a[i * d + j];
    (0..d).all(|i| {
        (0..d).all(|j| {
            let (x, y) = (at(a1, i, j), at(a2, i, j));
            match (i < n, j < n, i == 2 * n || (i < n && j == 2 * n)) {
                (_, _, true) => x == 0.0 && y == 0.0,
                (true, true, _) => x == 0.0 && y == 0.0,
                (true, false, _) => x == y && x == f64::from(u8::from(j == n + i)),
                (false, false, _) if j < 2 * n => x == y,
                _ => true,
            }
        })
    })
}

/// Is slow time `tau` inside a contact interval of this element?
fn in_contact(intervals: &[ContactInterval], tau: f64) -> bool {
    intervals.iter().find(|iv| iv.start <= tau && tau < iv.end).is_some_and(|iv| iv.state.in_contact())
}

/// The monodromy matrix (row-major `2n x 2n`) over one period, from each
/// element's contact intervals in slow time `tau` (`w = Omega / nu`).
pub fn monodromy(
    model: &Model,
    omega: f64,
    nu: usize,
    element_intervals: &[&[ContactInterval]],
    opts: MonodromyOptions,
) -> Vec<f64> {
    let tangent = Tangent::new(model, omega);
    monodromy_on(&tangent, nu, element_intervals, opts, &mut MonodromyBuffers::default())
}

/// The buffers of one monodromy: the switching times, the contact set, the flow's workspace.
#[derive(Default)]
struct MonodromyBuffers {
    cuts: Vec<f64>,
    active: Vec<bool>,
    scratch: FlowScratch,
}

/// [`monodromy`] of the variational equation `tangent`, in `buf`.
fn monodromy_on(
    tangent: &Tangent<'_>,
    nu: usize,
    element_intervals: &[&[ContactInterval]],
    opts: MonodromyOptions,
    buf: &mut MonodromyBuffers,
) -> Vec<f64> {
    let w = tangent.omega / nu as f64;
    let d = 2 * tangent.parts.n;
    let cuts = &mut buf.cuts;
    cuts.clear();
    cuts.extend([0.0, fourier::TWO_PI]);
    for ivs in element_intervals {
        cuts.extend(ivs.iter().map(|iv| iv.start).chain(ivs.iter().map(|iv| iv.end)));
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut phi = vec![0.0; d * d];
    (0..d).for_each(|i| phi[i * d + i] = 1.0);
    let scratch = &mut buf.scratch;
    buf.active.clear();
    buf.active.resize(element_intervals.len(), false);
    for win in cuts.windows(2) {
        let (a, b) = (win[0], win[1]);
        if b <= a {
            continue;
        }
        let mid = 0.5 * (a + b);
        for (on, ivs) in buf.active.iter_mut().zip(element_intervals) {
            *on = in_contact(ivs, mid);
        }
        tangent.advance(a / w, b / w, &buf.active, opts, scratch, &mut phi);
    }
    phi
}

/// What [`floquet_multipliers`] builds at every point and a branch's points
/// share: the parts of the variational equation that do not depend on Omega
/// (`M^-1 K`, `M^-1 C_total`, the element matrices; rebuilt when the model
/// changes, told by its version) and the monodromy's buffers.
#[derive(Default)]
pub struct FloquetWorkspace {
    parts: Option<(u64, TangentParts)>,
    buffers: MonodromyBuffers,
}

impl FloquetWorkspace {
    /// [`floquet_multipliers`] (bit for bit) of `model`, whose matrices are
    /// those of version `model_version` (a different version: they changed).
    pub fn floquet_multipliers(
        &mut self,
        model: &Model,
        model_version: u64,
        omega: f64,
        nu: usize,
        element_intervals: &[&[ContactInterval]],
        opts: MonodromyOptions,
    ) -> Result<ModelFloquet, DenseError> {
        if self.parts.as_ref().is_none_or(|(v, _)| *v != model_version) {
            self.parts = Some((model_version, TangentParts::new(model)));
        }
        let parts = &self.parts.as_ref().expect("set above").1;
        let tangent = Tangent::with_parts(model, omega, parts);
        let phi = monodromy_on(&tangent, nu, element_intervals, opts, &mut self.buffers);
        floquet_with_trace(2 * parts.n, parts.damping_trace, omega, nu, phi)
    }
}

/// The variational flow `y(t) = Phi(t) y0` sampled at `samples` equally
/// spaced times over `periods` orbit periods (`t_k = k periods T / samples`),
/// each sample the full state `(dq, dq')` of length `2n`. The pieces are the
/// union of every element's switching times, repeated in every period.
#[allow(clippy::too_many_arguments)]
pub fn variational_samples(
    model: &Model,
    omega: f64,
    nu: usize,
    element_intervals: &[&[ContactInterval]],
    y0: &[f64],
    periods: usize,
    samples: usize,
    opts: MonodromyOptions,
) -> Vec<Vec<f64>> {
    let w = omega / nu as f64;
    let period = fourier::TWO_PI / w;
    let tangent = Tangent::new(model, omega);
    let d = 2 * model.dof();
    let t_end = periods as f64 * period;
    let sample_time = |k: usize| t_end * k as f64 / samples as f64;
    let mut breaks: Vec<f64> = vec![t_end];
    for p in 0..periods {
        for ivs in element_intervals {
            breaks.extend(ivs.iter().flat_map(|iv| [iv.start, iv.end]).map(|tau| p as f64 * period + tau / w));
        }
    }
    breaks.extend((0..samples).map(sample_time));
    breaks.retain(|t| (0.0..=t_end).contains(t));
    breaks.sort_by(f64::total_cmp);
    breaks.dedup();
    let mut phi = vec![0.0; d * d];
    (0..d).for_each(|i| phi[i * d + i] = 1.0);
    let apply = |phi: &[f64]| -> Vec<f64> {
        phi.chunks_exact(d).map(|row| row.iter().zip(y0).map(|(a, b)| a * b).sum()).collect()
    };
    let mut scratch = FlowScratch::deferred();
    let mut active = vec![false; element_intervals.len()];
    let mut out = Vec::with_capacity(samples);
    for win in breaks.windows(2) {
        let (a, b) = (win[0], win[1]);
        while out.len() < samples && sample_time(out.len()) <= a + 1e-12 * period {
            out.push(apply(&phi));
        }
        if b <= a {
            continue;
        }
        // slow time of the midpoint, folded into one period
        let mid = (0.5 * (a + b) * w).rem_euclid(fourier::TWO_PI);
        for (on, ivs) in active.iter_mut().zip(element_intervals) {
            *on = in_contact(ivs, mid);
        }
        tangent.advance(a, b, &active, opts, &mut scratch, &mut phi);
    }
    while out.len() < samples {
        out.push(apply(&phi));
    }
    out
}

/// A unit eigenvector (largest component positive) of the row-major `d x d`
/// matrix `a` for its real eigenvalue `lambda`, by inverse iteration with a
/// shift `1e-10 (1 + |lambda|)` off the eigenvalue.
pub fn real_eigenvector(a: &[f64], d: usize, lambda: f64) -> Result<Vec<f64>, DenseError> {
    // column-major copy of a - (lambda + shift) I for the LU
    let mut shifted = vec![0.0; d * d];
    let mut lu = crate::dense::DenseLu::new(d);
    let mut shift = 1e-10 * (1.0 + lambda.abs());
    let mut v = vec![1.0 / (d as f64).sqrt(); d];
    for attempt in 0..4 {
        for i in 0..d {
            for j in 0..d {
                shifted[j * d + i] = a[i * d + j] - if i == j { lambda + shift } else { 0.0 };
            }
        }
        match lu.factor(&shifted, 0.0) {
            Ok(_) => break,
            Err(e) if attempt == 3 => return Err(e),
            Err(_) => shift *= 100.0,
        }
    }
    for _ in 0..4 {
        lu.solve_factored(&mut v, false)?;
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        v.iter_mut().for_each(|x| *x /= norm);
    }
    let big = v.iter().copied().fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
    if big < 0.0 {
        v.iter_mut().for_each(|x| *x = -*x);
    }
    Ok(v)
}

/// Floquet multipliers of an orbit of the generic model; stable means `max |lambda| < 1`.
pub fn floquet_multipliers(
    model: &Model,
    omega: f64,
    nu: usize,
    element_intervals: &[&[ContactInterval]],
    opts: MonodromyOptions,
) -> Result<ModelFloquet, DenseError> {
    let phi = monodromy(model, omega, nu, element_intervals, opts);
    floquet_from_monodromy(model, omega, nu, phi)
}

/// Multipliers, spectral radius and Liouville check of a monodromy `phi`
/// (row-major `2n x 2n`) over the period `2 pi nu / omega`.
pub fn floquet_from_monodromy(model: &Model, omega: f64, nu: usize, phi: Vec<f64>) -> Result<ModelFloquet, DenseError> {
    let n = model.dof();
    let mc = matmul(&mass_inverse(model), &model.total_damping(), n);
    floquet_with_trace(2 * n, damping_trace(&mc, n), omega, nu, phi)
}

/// [`floquet_from_monodromy`] of a `d x d` monodromy with `trace = trace(M^-1 C_total)`.
fn floquet_with_trace(d: usize, trace: f64, omega: f64, nu: usize, phi: Vec<f64>) -> Result<ModelFloquet, DenseError> {
    // the eigenvalues of the transpose are those of the matrix: row-major is fine
    let mut mult = eigenvalues(&phi, d)?;
    sort_multipliers(&mut mult);
    let rho = mult.first().map_or(0.0, |m| m.0.hypot(m.1));
    let period = fourier::TWO_PI * nu as f64 / omega;
    let want = (-trace * period).exp();
    let det = determinant(&phi, d);
    Ok(ModelFloquet {
        monodromy: phi,
        multipliers: mult,
        spectral_radius: rho,
        liouville_error: (det - want).abs() / want,
        stable: rho < 1.0,
    })
}

/// The multiplier of `mult` nearest `target` in the complex plane (`target` itself for an empty list).
pub fn eigenvalue_nearest(mult: &[(f64, f64)], target: (f64, f64)) -> (f64, f64) {
    let dist = |m: &(f64, f64)| (m.0 - target.0).hypot(m.1 - target.1);
    mult.iter().copied().min_by(|a, b| dist(a).total_cmp(&dist(b))).unwrap_or(target)
}

/// Largest modulus first; ties by real part, then imaginary part (descending).
pub fn sort_multipliers(m: &mut [(f64, f64)]) {
    m.sort_by(|a, b| {
        let (ma, mb) = (a.0.hypot(a.1), b.0.hypot(b.1));
        mb.total_cmp(&ma).then(b.0.total_cmp(&a.0)).then(b.1.total_cmp(&a.1))
    });
}

#[cfg(test)]
mod tests {
    use super::{expm, matmul, matmul_affine_into, matmul_dyn, matmul_into, FlowScratch, StiffnessWave};
    use gearmodel::{Element, StiffnessHarmonic};

    /// The Magnus step's block commutator against the full one, `A2 A1 - A1 A2`
    /// by products, for the variational (order 4, 6) and augmented (5, 7)
    /// shapes with random blocks; fails with a block of it dropped.
    #[test]
    fn magnus_step_commutator_equals_the_full_commutator() {
        let mut seed = 11u64;
        let mut next = || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for (n, augmented) in [(2, false), (2, true), (3, false), (3, true)] {
            let d = 2 * n + usize::from(augmented);
            let c: Vec<f64> = (0..n * n).map(|_| next()).collect();
            let mut mats = [vec![0.0; d * d], vec![0.0; d * d]];
            for a in &mut mats {
                for i in 0..n {
                    a[i * d + n + i] = 1.0;
                    for j in 0..n {
                        a[(n + i) * d + j] = -1.0 - next();
                        a[(n + i) * d + n + j] = -c[i * n + j];
                    }
                    if augmented {
                        a[(n + i) * d + 2 * n] = next();
                    }
                }
            }
            let h = 0.3;
            let mut w = FlowScratch::new(d);
            w.a1.copy_from_slice(&mats[0]);
            w.a2.copy_from_slice(&mats[1]);
            w.magnus_step(h, d);
            let (p, q) = (matmul(&mats[1], &mats[0], d), matmul(&mats[0], &mats[1], d));
            let f = 3f64.sqrt() / 12.0 * h * h;
            let om: Vec<f64> = (0..d * d).map(|k| 0.5 * h * (mats[0][k] + mats[1][k]) + f * (p[k] - q[k])).collect();
            let want = expm(&om, d);
            let err = want.iter().zip(&w.e).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(err < 1e-14, "n {n}, augmented {augmented}: {err:e}");
        }
    }

    /// The fixed-size products equal the dynamic one (same summation order).
    #[test]
    fn fixed_size_products_equal_the_dynamic_product() {
        for n in 1..=10 {
            let a: Vec<f64> = (0..n * n).map(|k| ((k * 37 + 11) % 17) as f64 / 8.0 - 1.0).collect();
            let b: Vec<f64> = (0..n * n).map(|k| ((k * 53 + 5) % 23) as f64 / 11.0 - 1.0).collect();
            // and the augmented-flow shape: last rows (0, .., 0, c)
            let affine = |m: &[f64], c: f64| {
                let mut m = m.to_vec();
                m[(n - 1) * n..].iter_mut().for_each(|v| *v = 0.0);
                m[n * n - 1] = c;
                m
            };
            let pairs = [
                (a.clone(), b.clone(), false),
                (affine(&a, 0.5), affine(&b, 0.7), true),
                (affine(&a, 1.0), affine(&b, 0.0), true),
            ];
            for (a, b, shaped) in pairs {
                let (mut fixed, mut dynamic) = (vec![0.0; n * n], vec![0.0; n * n]);
                if shaped && (3..=9).contains(&n) {
                    matmul_affine_into(&a, &b, n, &mut fixed);
                } else {
                    matmul_into(&a, &b, n, &mut fixed);
                }
                matmul_dyn(&a, &b, n, &mut dynamic);
                for (k, (x, y)) in fixed.iter().zip(&dynamic).enumerate() {
                    assert!((x - y).abs() < 1e-14, "order {n}, entry {k}: {x} vs {y}");
                }
            }
        }
    }

    /// The AVX2 builds of the products and the exponential against the
    /// baseline builds, bit for bit: full and augmented-flow shapes of every
    /// order the flows use and beyond, exponentials without and with squaring.
    #[test]
    fn avx2_kernels_equal_the_baseline_bit_for_bit() {
        use super::{expm_into, expm_into_body, matmul_affine_into_body, matmul_into_body};
        if !fourier::wide::avx2() {
            eprintln!("this CPU has no AVX2: only the baseline builds run here");
            return;
        }
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let bits = |m: &[f64]| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        for n in 2..=12 {
            for trial in 0..6 {
                let mut a: Vec<f64> = (0..n * n).map(|_| next()).collect();
                let mut b: Vec<f64> = (0..n * n).map(|_| next()).collect();
                let shaped = trial % 2 == 1;
                if shaped {
                    for m in [&mut a, &mut b] {
                        m[(n - 1) * n..n * n - 1].iter_mut().for_each(|v| *v = 0.0);
                    }
                }
                let (mut base, mut wide) = (vec![0.0; n * n], vec![0.0; n * n]);
                matmul_into_body(&a, &b, n, &mut base);
                matmul_into(&a, &b, n, &mut wide);
                assert_eq!(bits(&base), bits(&wide), "product, order {n}, trial {trial}");
                if shaped {
                    matmul_affine_into_body(&a, &b, n, &mut base);
                    matmul_affine_into(&a, &b, n, &mut wide);
                    assert_eq!(bits(&base), bits(&wide), "affine product, order {n}, trial {trial}");
                }
                // norms from below 1/4 (no squaring) to a few squarings
                let scale = [0.1, 0.5, 3.0][trial % 3];
                let x: Vec<f64> = a.iter().map(|v| v * scale).collect();
                let mut scratch = std::array::from_fn(|_| vec![0.0; n * n]);
                expm_into_body(&x, n, &mut base, &mut scratch);
                expm_into(&x, n, &mut wide, &mut scratch);
                assert_eq!(bits(&base), bits(&wide), "exponential, order {n}, trial {trial}");
            }
        }
    }

    /// The rotated phasors against `Element::stiffness_at` over 5000 steps.
    #[test]
    fn stiffness_wave_follows_the_stiffness() {
        let e = Element {
            name: "mesh".into(),
            direction: vec![1.0],
            stiffness: 1.7,
            gap: 1.0,
            damping: 0.0,
            stiffness_harmonics: vec![
                StiffnessHarmonic { harmonic: 1, eps: 0.2, phase: 0.3 },
                StiffnessHarmonic { harmonic: 3, eps: 0.05, phase: -2.0 },
            ],
            ste: vec![],
        };
        let (tau0, dtau) = (0.37, 0.0123);
        let mut w = StiffnessWave::new(&e, tau0, dtau);
        let mut worst = 0.0f64;
        for k in 0..5000 {
            worst = worst.max((w.value() - e.stiffness_at(tau0 + k as f64 * dtau)).abs());
            w.step();
        }
        eprintln!("largest difference over 5000 steps: {worst:.1e}");
        assert!(worst < 1e-12, "{worst:e}");
    }

    /// The 2x2 exponential on both sides of the Taylor threshold (in `d` and
    /// in `t/2`) against rotations and hyperbolic rotations with decay.
    #[test]
    fn expm2_matches_closed_forms_across_the_taylor_threshold() {
        for alpha in [-0.06, -0.049, 0.0, 0.03, 0.051] {
            for beta in [1e-5, 0.1, 0.2236, 0.2237, 0.5] {
                let (g, (s, c)) = (f64::exp(alpha), f64::sin_cos(beta));
                let rotation = super::expm2(&[alpha, beta, -beta, alpha]);
                let want = [g * c, g * s, -g * s, g * c];
                let hyperbolic = super::expm2(&[alpha, beta, beta, alpha]);
                let want_h = [g * beta.cosh(), g * beta.sinh(), g * beta.sinh(), g * beta.cosh()];
                for k in 0..4 {
                    assert!((rotation[k] - want[k]).abs() < 4e-16, "rotation {alpha} {beta} [{k}]");
                    assert!((hyperbolic[k] - want_h[k]).abs() < 4e-16, "hyperbolic {alpha} {beta} [{k}]");
                }
            }
        }
    }

    /// A 6x6 block-diagonal matrix with known exponential: a rotation, a Jordan
    /// block and two real eigenvalues, at norms on both sides of the scaling threshold.
    #[test]
    fn expm_matches_closed_forms() {
        for th in [1e-3f64, 0.1, 0.24, 0.3, 1.0, 7.5, 40.0] {
            let (c, s, g) = (th.cos(), th.sin(), (-th / 3.0).exp());
            let mut a = [0.0; 36];
            let mut want = [0.0; 36];
            let put = |m: &mut [f64; 36], i: usize, j: usize, v: f64| m[i * 6 + j] = v;
            [
                (0, 1, -th),
                (1, 0, th),
                (2, 2, -th / 3.0),
                (2, 3, 1.0),
                (3, 3, -th / 3.0),
                (4, 4, th / 5.0),
                (5, 5, -th / 7.0),
            ]
            .into_iter()
            .for_each(|(i, j, v)| put(&mut a, i, j, v));
            [(0, 0, c), (0, 1, -s), (1, 0, s), (1, 1, c), (2, 2, g), (2, 3, g), (3, 3, g)]
                .into_iter()
                .chain([(4, 4, (th / 5.0).exp()), (5, 5, (-th / 7.0).exp())])
                .for_each(|(i, j, v)| put(&mut want, i, j, v));
            let got = expm(&a, 6);
            for (k, (x, y)) in got.iter().zip(&want).enumerate() {
                assert!((x - y).abs() <= 1e-13 * y.abs().max(1.0), "theta {th}, entry {k}: {x} vs {y}");
            }
        }
    }
}
