//! The one place this crate calls faer: dense partial-pivot LU with reusable scratch.
//!
//! faer 0.24 never reports a singular matrix (it returns inf/NaN), so the
//! factorisation here checks the pivots `|U_ii|` and the solution for
//! finiteness itself and reports both as typed errors.
//!
//! Up to order [`SMALL_ORDER`] (a harmonic-balance system of one to three
//! coordinates at N = 11, of one up to N = 35) the factorisation is a plain
//! unblocked right-looking `PA = LU` with the row interchanges kept as a
//! pivot sequence, taken two elimination steps per sweep over the later
//! columns (bit for bit the one-step factors), in an AVX2 build where the
//! CPU has it (`fourier::wide`: the same factors bit for bit). At these sizes
//! faer's recursive blocking costs more than it saves: factor and solve, best
//! of interleaved runs, unblocked against faer, 1.8 / 3.1 us at order 24,
//! 7.6 / 10.8 us at 47, 19.5 / 22.6 us at 70, even at ~80, and faer ahead from
//! ~85 (46 / 42 us at 93, 365 / 232 us at 196). Larger systems use faer.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::{MatMut, MatRef, Par};
use std::sync::atomic::{AtomicU64, Ordering};
use thiserror::Error;

/// Failure of a dense solve.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DenseError {
    #[error("matrix of size {dim} contains a non-finite entry")]
    NonFiniteMatrix { dim: usize },
    #[error("LU factorisation is singular: smallest pivot {min_pivot:e} against largest {max_pivot:e}")]
    Singular { min_pivot: f64, max_pivot: f64 },
    #[error("solve produced a non-finite solution")]
    NonFiniteSolution,
    #[error("solve requested without a successful factorisation")]
    NotFactored,
}

/// Pivot statistics of one factorisation: `min |U_ii| / max |U_ii|` is a cheap
/// (lower-bound style) indicator of ill-conditioning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PivotInfo {
    pub min_pivot: f64,
    pub max_pivot: f64,
}

/// Orders up to this are factored by the unblocked LU of this module.
pub const SMALL_ORDER: usize = 72;

/// Dense LU workspace for `n x n` systems; all buffers are allocated once.
pub struct DenseLu {
    n: usize,
    lu: Vec<f64>,
    /// Row interchanges of the unblocked LU: step `k` swapped rows `k` and `pivots[k]`.
    pivots: Vec<usize>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    mem: MemBuffer,
    factored: bool,
}

/// A copy with the same factors and a workspace of its own.
impl Clone for DenseLu {
    fn clone(&self) -> Self {
        DenseLu {
            n: self.n,
            lu: self.lu.clone(),
            pivots: self.pivots.clone(),
            perm: self.perm.clone(),
            perm_inv: self.perm_inv.clone(),
            mem: Self::workspace(self.n),
            factored: self.factored,
        }
    }
}

impl std::fmt::Debug for DenseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DenseLu").field("n", &self.n).finish()
    }
}

impl DenseLu {
    pub fn new(n: usize) -> Self {
        DenseLu {
            n,
            lu: vec![0.0; n * n],
            pivots: vec![0; n],
            perm: vec![0; n],
            perm_inv: vec![0; n],
            mem: Self::workspace(n),
            factored: false,
        }
    }

    /// faer's scratch for the factorisation and both solves of order `n`.
    fn workspace(n: usize) -> MemBuffer {
        let req = factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq))
            .or(solve::solve_transpose_in_place_scratch::<usize, f64>(n, 1, Par::Seq));
        MemBuffer::new(req)
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    /// Solve `A x = rhs` in place (`A` column-major `n x n`, left untouched).
    /// A pivot below `singular_rtol * max pivot` is reported as singular.
    pub fn solve(&mut self, a: &[f64], rhs: &mut [f64], singular_rtol: f64) -> Result<PivotInfo, DenseError> {
        let info = self.factor(a, singular_rtol)?;
        self.solve_factored(rhs, false)?;
        Ok(info)
    }

    /// Factor `A` (column-major `n x n`, left untouched) for later
    /// [`DenseLu::solve_factored`] calls. A pivot below `singular_rtol * max pivot`
    /// is reported as singular (and the factorisation must not be used).
    pub fn factor(&mut self, a: &[f64], singular_rtol: f64) -> Result<PivotInfo, DenseError> {
        let n = self.n;
        assert_eq!(a.len(), n * n);
        self.factored = false;
        if !all_finite(a) {
            return Err(DenseError::NonFiniteMatrix { dim: n });
        }
        self.lu.copy_from_slice(a);
        FACTORIZATIONS.fetch_add(1, Ordering::Relaxed);
        if n <= SMALL_ORDER {
            unblocked_lu(&mut self.lu, n, &mut self.pivots);
        } else {
            let m = MatMut::from_column_major_slice_mut(&mut self.lu, n, n);
            let stack = MemStack::new(&mut self.mem);
            factor::lu_in_place(m, &mut self.perm, &mut self.perm_inv, Par::Seq, stack, Default::default());
        }
        let (mut min_pivot, mut max_pivot) = (f64::INFINITY, 0.0f64);
        for i in 0..n {
            let p = self.lu[i * n + i].abs();
            min_pivot = min_pivot.min(p);
            max_pivot = max_pivot.max(p);
        }
        if !(min_pivot > singular_rtol * max_pivot) || !min_pivot.is_finite() {
            return Err(DenseError::Singular { min_pivot, max_pivot });
        }
        self.factored = true;
        Ok(PivotInfo { min_pivot, max_pivot })
    }

    /// Solve `A x = rhs` (or `A^T x = rhs` when `transpose`) in place with the
    /// last successful [`DenseLu::factor`].
    pub fn solve_factored(&mut self, rhs: &mut [f64], transpose: bool) -> Result<(), DenseError> {
        let n = self.n;
        assert_eq!(rhs.len(), n);
        if !self.factored {
            return Err(DenseError::NotFactored);
        }
        if n <= SMALL_ORDER {
            if transpose {
                unblocked_solve_transpose(&self.lu, n, &self.pivots, rhs);
            } else {
                unblocked_solve(&self.lu, n, &self.pivots, rhs);
            }
            return if rhs.iter().all(|v| v.is_finite()) { Ok(()) } else { Err(DenseError::NonFiniteSolution) };
        }
        let lu = MatRef::from_column_major_slice(&self.lu, n, n);
        let perm = PermRef::new_checked(&self.perm, &self.perm_inv, n);
        let x = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.mem);
        if transpose {
            solve::solve_transpose_in_place(lu, lu, perm, x, Par::Seq, stack);
        } else {
            solve::solve_in_place(lu, lu, perm, x, Par::Seq, stack);
        }
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err(DenseError::NonFiniteSolution);
        }
        Ok(())
    }
}

/// LU factorisations by any [`DenseLu`] in this process: a diagnostic for
/// benchmarks that state the linear-algebra cost per continuation point.
pub static FACTORIZATIONS: AtomicU64 = AtomicU64::new(0);

/// Whether every entry is finite: `0 v` is `0` for a finite `v` and NaN
/// otherwise, summed in four lanes without a branch per entry.
fn all_finite(a: &[f64]) -> bool {
    let mut lanes = [0.0f64; 4];
    let mut chunks = a.chunks_exact(4);
    for c in &mut chunks {
        lanes.iter_mut().zip(c).for_each(|(s, v)| *s += v * 0.0);
    }
    chunks.remainder().iter().for_each(|v| lanes[0] += v * 0.0);
    lanes.iter().sum::<f64>() == 0.0
}

fourier::avx2_build! {
    /// `PA = LU` in place (column-major `n x n`; unit `L` below the diagonal, `U`
    /// on and above it), the largest entry of each column as its pivot.
    ///
    /// The right-looking elimination taken two steps at a time: step `k` is
    /// applied to column `k + 1` alone, which then gives step `k + 1` its pivot,
    /// and every later column gets both steps in one sweep (each entry is loaded
    /// and stored once for two updates instead of twice). Every entry sees the
    /// same subtractions in the same order as one step at a time: step `k + 1`'s
    /// row interchange touches rows below `k` only and moves their multipliers of
    /// step `k` with them, so it commutes with step `k`'s update of the later columns.
    fn unblocked_lu(a: &mut [f64], n: usize, pivots: &mut [usize]) => unblocked_lu_body;
}

#[inline(always)]
fn unblocked_lu_body(a: &mut [f64], n: usize, pivots: &mut [usize]) {
    let mut k = 0;
    while k < n {
        if !pivot_step(a, n, k, pivots) || k + 1 == n {
            k += 1;
            continue;
        }
        let (done, later) = a.split_at_mut((k + 1) * n);
        eliminate(&mut later[..n], k, &done[k * n + k + 1..]);
        let second = pivot_step(a, n, k + 1, pivots);
        let (done, later) = a.split_at_mut((k + 2) * n);
        let (lk, lk1) = (&done[k * n + k + 1..(k + 1) * n], &done[(k + 1) * n + k + 2..]);
        for cj in later.chunks_exact_mut(n) {
            eliminate_two(cj, k, lk, second.then_some(lk1));
        }
        k += 2;
    }
}

/// Step `k`'s pivot: the first largest `|a_ik|`, `i >= k`, its row swapped
/// with row `k` in every column, the multipliers below it scaled; `false`
/// (nothing to eliminate) when that pivot is 0.
#[inline(always)]
fn pivot_step(a: &mut [f64], n: usize, k: usize, pivots: &mut [usize]) -> bool {
    let col = &a[k * n + k..(k + 1) * n];
    let (mut p, mut best) = (0, col[0].abs());
    for (i, v) in col.iter().enumerate().skip(1) {
        if v.abs() > best {
            (p, best) = (i, v.abs());
        }
    }
    let p = k + p;
    pivots[k] = p;
    if p != k {
        a.chunks_exact_mut(n).for_each(|c| c.swap(k, p));
    }
    let pivot = a[k * n + k];
    if pivot == 0.0 {
        return false;
    }
    let inv = 1.0 / pivot;
    a[k * n + k + 1..(k + 1) * n].iter_mut().for_each(|v| *v *= inv);
    true
}

/// Step `k` on column `c`: rows below `k` minus the multipliers `lk` times its
/// row-`k` entry (skipped when that is 0).
#[inline(always)]
fn eliminate(c: &mut [f64], k: usize, lk: &[f64]) {
    let ukj = c[k];
    if ukj != 0.0 {
        c[k + 1..].iter_mut().zip(lk).for_each(|(v, l)| *v -= l * ukj);
    }
}

/// Steps `k` and (with its multipliers `lk1`) `k + 1` on column `c`, the
/// rows below `k + 1` in one sweep; each step skipped where its row entry is 0.
#[inline(always)]
fn eliminate_two(c: &mut [f64], k: usize, lk: &[f64], lk1: Option<&[f64]>) {
    let u0 = c[k];
    if u0 != 0.0 {
        c[k + 1] -= lk[0] * u0;
    }
    let u1 = c[k + 1];
    let (rows, l0) = (&mut c[k + 2..], &lk[1..]);
    match lk1.filter(|_| u1 != 0.0) {
        Some(l1) if u0 != 0.0 => {
            for ((v, a0), a1) in rows.iter_mut().zip(l0).zip(l1) {
                *v -= a0 * u0;
                *v -= a1 * u1;
            }
        }
        Some(l1) => rows.iter_mut().zip(l1).for_each(|(v, l)| *v -= l * u1),
        None if u0 != 0.0 => rows.iter_mut().zip(l0).for_each(|(v, l)| *v -= l * u0),
        None => {}
    }
}

fourier::avx2_build! {
    /// `x = A^-1 b` in place from [`unblocked_lu`]'s factors.
    ///
    /// Both substitutions take four columns at a time: the four unknowns of a
    /// block are resolved among themselves, then every entry outside the block
    /// gets the block's four updates in one sweep (loaded and stored once for
    /// four). Every entry sees the same subtractions in the same order as one
    /// column at a time ([`unit_lower_step`], [`upper_step`]), so the result is
    /// the same bit for bit.
    fn unblocked_solve(lu: &[f64], n: usize, pivots: &[usize], x: &mut [f64]) => unblocked_solve_body;
}

/// Columns the substitutions of [`unblocked_solve`] take in one sweep.
const SOLVE_BLOCK: usize = 4;

#[inline(always)]
fn unblocked_solve_body(lu: &[f64], n: usize, pivots: &[usize], x: &mut [f64]) {
    for (k, &p) in pivots.iter().enumerate() {
        x.swap(k, p);
    }
    let mut k = 0;
    while k + SOLVE_BLOCK <= n {
        unit_lower_block(lu, n, k, x);
        let xs = [x[k], x[k + 1], x[k + 2], x[k + 3]];
        let start = k + SOLVE_BLOCK;
        if xs.iter().all(|v| *v != 0.0) {
            let col = |j: usize| &lu[j * n + start..(j + 1) * n];
            let (c0, c1, c2, c3) = (col(k), col(k + 1), col(k + 2), col(k + 3));
            for ((((v, a0), a1), a2), a3) in x[start..].iter_mut().zip(c0).zip(c1).zip(c2).zip(c3) {
                *v -= a0 * xs[0];
                *v -= a1 * xs[1];
                *v -= a2 * xs[2];
                *v -= a3 * xs[3];
            }
        } else {
            (k..start).for_each(|j| unit_lower_step(lu, n, j, start..n, x));
        }
        k = start;
    }
    (k..n).for_each(|j| unit_lower_step(lu, n, j, j + 1..n, x));
    let mut end = n;
    while end >= SOLVE_BLOCK {
        let k = end - SOLVE_BLOCK;
        upper_block(lu, n, k, x);
        let xs = [x[k + 3], x[k + 2], x[k + 1], x[k]];
        let col = |j: usize| &lu[j * n..j * n + k];
        let (c0, c1, c2, c3) = (col(k + 3), col(k + 2), col(k + 1), col(k));
        for ((((v, a0), a1), a2), a3) in x[..k].iter_mut().zip(c0).zip(c1).zip(c2).zip(c3) {
            *v -= a0 * xs[0];
            *v -= a1 * xs[1];
            *v -= a2 * xs[2];
            *v -= a3 * xs[3];
        }
        end = k;
    }
    for j in (0..end).rev() {
        upper_step(lu, n, j, 0, x);
    }
}

/// Forward substitution's step `j` on `rows` (below `j`): minus the unit
/// lower factor's column `j` times `x_j` (skipped when `x_j` is 0).
#[inline(always)]
fn unit_lower_step(lu: &[f64], n: usize, j: usize, rows: std::ops::Range<usize>, x: &mut [f64]) {
    let xj = x[j];
    if xj != 0.0 {
        let col = &lu[j * n + rows.start..j * n + rows.end];
        x[rows].iter_mut().zip(col).for_each(|(v, l)| *v -= l * xj);
    }
}

/// Forward substitution inside the block of rows and columns `k .. k + 4`:
/// [`unit_lower_step`] for its first three columns, on the block's rows only.
#[inline(always)]
fn unit_lower_block(lu: &[f64], n: usize, k: usize, x: &mut [f64]) {
    let xb: &mut [f64; SOLVE_BLOCK] = (&mut x[k..k + SOLVE_BLOCK]).try_into().expect("a block of four");
    for j in 0..SOLVE_BLOCK - 1 {
        let col: &[f64; SOLVE_BLOCK] =
            lu[(k + j) * n + k..(k + j) * n + k + SOLVE_BLOCK].try_into().expect("a block of four");
        let xj = xb[j];
        if xj != 0.0 {
            for i in j + 1..SOLVE_BLOCK {
                xb[i] -= col[i] * xj;
            }
        }
    }
}

/// Back substitution inside the block of rows and columns `k .. k + 4`:
/// [`upper_step`] for its four columns, on the block's rows only.
#[inline(always)]
fn upper_block(lu: &[f64], n: usize, k: usize, x: &mut [f64]) {
    let xb: &mut [f64; SOLVE_BLOCK] = (&mut x[k..k + SOLVE_BLOCK]).try_into().expect("a block of four");
    for j in (0..SOLVE_BLOCK).rev() {
        let col: &[f64; SOLVE_BLOCK] =
            lu[(k + j) * n + k..(k + j) * n + k + SOLVE_BLOCK].try_into().expect("a block of four");
        xb[j] /= col[j];
        let xj = xb[j];
        for i in 0..j {
            xb[i] -= col[i] * xj;
        }
    }
}

/// Back substitution's step `j`: `x_j` divided by its pivot, then rows
/// `from .. j` minus the upper factor's column `j` times `x_j`.
#[inline(always)]
fn upper_step(lu: &[f64], n: usize, j: usize, from: usize, x: &mut [f64]) {
    x[j] /= lu[j * n + j];
    let xj = x[j];
    x[from..j].iter_mut().zip(&lu[j * n + from..j * n + j]).for_each(|(v, u)| *v -= u * xj);
}

fourier::avx2_build! {
    /// `x = A^-T b` in place from [`unblocked_lu`]'s factors: `U^T L^T P x = b`.
    fn unblocked_solve_transpose(lu: &[f64], n: usize, pivots: &[usize], x: &mut [f64]) => unblocked_solve_transpose_body;
}

#[inline(always)]
fn unblocked_solve_transpose_body(lu: &[f64], n: usize, pivots: &[usize], x: &mut [f64]) {
    for k in 0..n {
        let dot: f64 = lu[k * n..k * n + k].iter().zip(&x[..k]).map(|(u, v)| u * v).sum();
        x[k] = (x[k] - dot) / lu[k * n + k];
    }
    for k in (0..n).rev() {
        let dot: f64 = lu[k * n + k + 1..(k + 1) * n].iter().zip(&x[k + 1..]).map(|(l, v)| l * v).sum();
        x[k] -= dot;
    }
    for (k, &p) in pivots.iter().enumerate().rev() {
        x.swap(k, p);
    }
}

/// `out[p] = sum_q m[p d + q] x[q]` (`d = x.len()`, `out.len()` blocks of
/// `d` in `m`): the products of a symmetric column-major matrix read by its
/// contiguous columns as rows. Each sum runs in the order and from the start
/// (`-0.0`) of `Iterator::sum`, so every entry is bit for bit
/// `m[p d..].iter().zip(x).map(|(a, b)| a * b).sum()`; four sums run side by
/// side, as one alone is a chain of dependent additions.
pub fn row_dots(m: &[f64], x: &[f64], out: &mut [f64]) {
    let d = x.len();
    assert_eq!(m.len(), d * out.len(), "row_dots: {} entries for {} rows of {d}", m.len(), out.len());
    if d == 0 {
        out.iter_mut().for_each(|o| *o = -0.0);
        return;
    }
    let mut blocks = m.chunks_exact(4 * d);
    let mut outs = out.chunks_exact_mut(4);
    for (block, o) in (&mut blocks).zip(&mut outs) {
        let (r0, rest) = block.split_at(d);
        let (r1, rest) = rest.split_at(d);
        let (r2, r3) = rest.split_at(d);
        let mut acc = [-0.0f64; 4];
        for q in 0..d {
            let xq = x[q];
            acc[0] += r0[q] * xq;
            acc[1] += r1[q] * xq;
            acc[2] += r2[q] * xq;
            acc[3] += r3[q] * xq;
        }
        o.copy_from_slice(&acc);
    }
    for (row, o) in blocks.remainder().chunks_exact(d).zip(outs.into_remainder()) {
        *o = row.iter().zip(x).map(|(a, b)| a * b).sum();
    }
}

/// Eigenvalues `(re, im)` of a dense column-major `n x n` matrix.
pub fn eigenvalues(a: &[f64], n: usize) -> Result<Vec<(f64, f64)>, DenseError> {
    if a.iter().any(|v| !v.is_finite()) {
        return Err(DenseError::NonFiniteMatrix { dim: n });
    }
    let m = MatRef::from_column_major_slice(a, n, n);
    let ev = m.eigenvalues().map_err(|_| DenseError::Singular { min_pivot: f64::NAN, max_pivot: f64::NAN })?;
    Ok(ev.iter().map(|c| (c.re, c.im)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `len` pseudo-random numbers in `[-1, 1)` (a 64-bit linear congruential generator).
    fn uniform(len: usize) -> Vec<f64> {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        (0..len)
            .map(|_| {
                state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect()
    }

    /// `A x = b` and `A^T x = b` for a known `x`, singular and non-finite
    /// matrices reported; `diagonal` 0 needs row interchanges at most steps.
    fn check(n: usize, diagonal: f64) {
        let a: Vec<f64> =
            uniform(n * n).iter().enumerate().map(|(k, v)| v + if k % (n + 1) == 0 { diagonal } else { 0.0 }).collect();
        let x: Vec<f64> = (0..n).map(|i| i as f64 - 4.0).collect();
        let mut b = vec![0.0; n];
        for j in 0..n {
            for i in 0..n {
                b[i] += a[j * n + i] * x[j];
            }
        }
        let mut lu = DenseLu::new(n);
        lu.solve(&a, &mut b, 1e-14).unwrap();
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-10, "order {n}, solve {i}: {} vs {}", b[i], x[i]);
        }
        // the transposed system from the same factorisation
        let mut bt = vec![0.0; n];
        for j in 0..n {
            for i in 0..n {
                bt[j] += a[j * n + i] * x[i];
            }
        }
        lu.factor(&a, 1e-14).unwrap();
        lu.solve_factored(&mut bt, true).unwrap();
        for i in 0..n {
            assert!((bt[i] - x[i]).abs() < 1e-10, "order {n}, transpose solve {i}: {} vs {}", bt[i], x[i]);
        }
        let mut s = a.clone();
        for i in 0..n {
            s[3 * n + i] = 2.0 * s[5 * n + i];
        }
        let mut rhs = vec![1.0; n];
        assert!(matches!(lu.solve(&s, &mut rhs, 1e-12), Err(DenseError::Singular { .. })));
        assert!(matches!(lu.solve_factored(&mut rhs, false), Err(DenseError::NotFactored)));
        // in the first lane group, a full lane group and (order 23) the remainder
        for (at, bad) in [(7, f64::NAN), (n * n - 1, f64::INFINITY), (n * n - 2, f64::NEG_INFINITY)] {
            let mut m = a.clone();
            m[at] = bad;
            assert!(matches!(lu.solve(&m, &mut rhs, 1e-12), Err(DenseError::NonFiniteMatrix { .. })), "{bad} at {at}");
        }
    }

    /// The right-looking elimination one step at a time, as the reference.
    fn one_step_lu(a: &mut [f64], n: usize, pivots: &mut [usize]) {
        for k in 0..n {
            let col = &a[k * n + k..(k + 1) * n];
            let (mut p, mut best) = (0, col[0].abs());
            for (i, v) in col.iter().enumerate().skip(1) {
                if v.abs() > best {
                    (p, best) = (i, v.abs());
                }
            }
            pivots[k] = k + p;
            if p != 0 {
                a.chunks_exact_mut(n).for_each(|c| c.swap(k, k + p));
            }
            let pivot = a[k * n + k];
            if pivot == 0.0 {
                continue;
            }
            let inv = 1.0 / pivot;
            let (left, right) = a.split_at_mut((k + 1) * n);
            let lk = &mut left[k * n + k + 1..];
            lk.iter_mut().for_each(|v| *v *= inv);
            for cj in right.chunks_exact_mut(n) {
                let ukj = cj[k];
                if ukj != 0.0 {
                    cj[k + 1..].iter_mut().zip(&*lk).for_each(|(v, l)| *v -= l * ukj);
                }
            }
        }
    }

    /// Two steps at a time give the one-step factors and pivots bit for bit:
    /// every order the unblocked LU serves (odd and even), dense matrices, ones
    /// with many zero entries (the skipped updates) and with zero columns (zero pivots).
    #[test]
    fn two_step_elimination_equals_one_step_bit_for_bit() {
        for n in 1..=SMALL_ORDER {
            for variant in 0..3 {
                let mut a = uniform(n * n);
                if variant >= 1 {
                    a.iter_mut().enumerate().filter(|(k, _)| k % 3 == 1).for_each(|(_, v)| *v = 0.0);
                }
                if variant == 2 {
                    let j = n / 2;
                    a[j * n..(j + 1) * n].iter_mut().for_each(|v| *v = 0.0);
                }
                let (mut got, mut want) = (a.clone(), a);
                let (mut pg, mut pw) = (vec![0; n], vec![0; n]);
                unblocked_lu(&mut got, n, &mut pg);
                one_step_lu(&mut want, n, &mut pw);
                assert_eq!(pg, pw, "order {n}, variant {variant}: pivots");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "order {n}, variant {variant}: factors");
            }
        }
    }

    /// Both substitutions one column at a time, as the reference.
    fn one_column_solve(lu: &[f64], n: usize, pivots: &[usize], x: &mut [f64]) {
        for (k, &p) in pivots.iter().enumerate() {
            x.swap(k, p);
        }
        for k in 0..n {
            let xk = x[k];
            if xk != 0.0 {
                x[k + 1..].iter_mut().zip(&lu[k * n + k + 1..(k + 1) * n]).for_each(|(v, l)| *v -= l * xk);
            }
        }
        for k in (0..n).rev() {
            x[k] /= lu[k * n + k];
            let xk = x[k];
            x[..k].iter_mut().zip(&lu[k * n..k * n + k]).for_each(|(v, u)| *v -= u * xk);
        }
    }

    /// Four columns at a time give the one-column solution bit for bit: every
    /// order the unblocked solve serves, right-hand sides with zeros (which
    /// skip forward steps, in a block and in the remainder), and signed zeros.
    #[test]
    fn blocked_substitutions_equal_one_column_at_a_time_bit_for_bit() {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for n in 1..=SMALL_ORDER {
            let mut a = uniform(n * n);
            a.iter_mut().enumerate().filter(|(k, _)| k % 5 == 2).for_each(|(_, v)| *v = 0.0);
            let mut pivots = vec![0; n];
            unblocked_lu(&mut a, n, &mut pivots);
            let dense = uniform(n + 7)[7..].to_vec();
            let sparse: Vec<f64> = dense.iter().enumerate().map(|(i, v)| if i % 3 == 0 { 0.0 } else { *v }).collect();
            let signed: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { -0.0 } else { 0.0 }).collect();
            let unit_last: Vec<f64> = (0..n).map(|i| if i + 1 == n { 1.0 } else { 0.0 }).collect();
            for (name, rhs) in [("dense", dense), ("sparse", sparse), ("signed zeros", signed), ("e_n", unit_last)] {
                let (mut got, mut want) = (rhs.clone(), rhs);
                unblocked_solve_body(&a, n, &pivots, &mut got);
                one_column_solve(&a, n, &pivots, &mut want);
                assert_eq!(bits(&got), bits(&want), "order {n}, {name} right-hand side");
            }
        }
    }

    /// The AVX2 builds of the unblocked factorisation and both solves
    /// (`fourier::wide`) against the baseline builds, bit for bit, over the
    /// orders they serve, with zeros (skipped updates) and row interchanges.
    #[test]
    fn avx2_builds_equal_the_baseline_bit_for_bit() {
        if !fourier::wide::avx2() {
            eprintln!("this CPU has no AVX2: only the baseline builds run here");
            return;
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for n in 1..=SMALL_ORDER {
            for variant in 0..2 {
                let mut a = uniform(n * n);
                if variant == 1 {
                    a.iter_mut().enumerate().filter(|(k, _)| k % 3 == 1).for_each(|(_, v)| *v = 0.0);
                }
                let (mut wide, mut base) = (a.clone(), a);
                let (mut pw, mut pb) = (vec![0; n], vec![0; n]);
                unblocked_lu(&mut wide, n, &mut pw);
                unblocked_lu_body(&mut base, n, &mut pb);
                assert_eq!((&pw, bits(&wide)), (&pb, bits(&base)), "order {n}, variant {variant}: factors");
                let rhs = uniform(n + 5)[5..].to_vec();
                let (mut xw, mut xb) = (rhs.clone(), rhs.clone());
                unblocked_solve(&wide, n, &pw, &mut xw);
                unblocked_solve_body(&base, n, &pb, &mut xb);
                assert_eq!(bits(&xw), bits(&xb), "order {n}, variant {variant}: solve");
                let (mut xw, mut xb) = (rhs.clone(), rhs);
                unblocked_solve_transpose(&wide, n, &pw, &mut xw);
                unblocked_solve_transpose_body(&base, n, &pb, &mut xb);
                assert_eq!(bits(&xw), bits(&xb), "order {n}, variant {variant}: transposed solve");
            }
        }
    }

    /// Every entry of `row_dots` is its row's `Iterator::sum` bit for bit:
    /// orders 0 .. 30, row counts that are and are not multiples of four, and
    /// signed zeros (a sum of `-0.0` products is `-0.0`).
    #[test]
    fn row_dots_equal_iterator_sums_bit_for_bit() {
        for d in 0..30 {
            for rows in [1usize, 3, 4, 7, 8, 9] {
                let m = uniform(d * rows).iter().map(|v| v * 1e3).collect::<Vec<f64>>();
                let x = uniform(d + 3)[3..].to_vec();
                let mut out = vec![f64::NAN; rows];
                row_dots(&m, &x, &mut out);
                for p in 0..rows {
                    let want: f64 = m[p * d..(p + 1) * d].iter().zip(&x).map(|(a, b)| a * b).sum();
                    assert_eq!(out[p].to_bits(), want.to_bits(), "d = {d}, rows = {rows}, row {p}");
                }
            }
        }
        let (m, x) = (vec![0.0; 20], vec![-0.0; 4]);
        let mut out = vec![f64::NAN; 5];
        row_dots(&m, &x, &mut out);
        let want: f64 = m[..4].iter().zip(&x).map(|(a, b)| a * b).sum();
        assert!(out.iter().all(|v| v.to_bits() == want.to_bits()), "{out:?} vs {want:?}");
    }

    /// Both factorisations: the unblocked one (order 23 and `SMALL_ORDER`) and
    /// faer's (the order after it, and 80).
    #[test]
    fn solves_a_random_system_and_detects_singularity() {
        for n in [23, SMALL_ORDER, SMALL_ORDER + 1, 80] {
            check(n, 3.0);
            check(n, 0.0);
        }
    }

    /// The unblocked factors reproduce `P A`: `L U` against the row-swapped matrix.
    #[test]
    fn unblocked_factors_reproduce_the_permuted_matrix() {
        let n = 17;
        let a = uniform(n * n);
        let (mut lu, mut pivots) = (a.clone(), vec![0; n]);
        unblocked_lu(&mut lu, n, &mut pivots);
        let mut pa = a.clone();
        for (k, &p) in pivots.iter().enumerate() {
            (0..n).for_each(|j| pa.swap(j * n + k, j * n + p));
        }
        assert!(pivots.iter().enumerate().any(|(k, &p)| p != k), "the test needs row interchanges");
        for i in 0..n {
            for j in 0..n {
                let l = |i: usize, k: usize| {
                    if i == k {
                        1.0
                    } else if i > k {
                        lu[k * n + i]
                    } else {
                        0.0
                    }
                };
                let u = |k: usize, j: usize| if k <= j { lu[j * n + k] } else { 0.0 };
                let prod: f64 = (0..n).map(|k| l(i, k) * u(k, j)).sum();
                assert!((prod - pa[j * n + i]).abs() < 1e-13, "entry ({i}, {j}): {prod} vs {}", pa[j * n + i]);
                if i > j {
                    assert!(lu[j * n + i].abs() <= 1.0, "partial pivoting bounds |L| by 1");
                }
            }
        }
    }
}
