//! The one place this crate calls faer: dense partial-pivot LU with reusable scratch.
//!
//! faer 0.24 never reports a singular matrix (it returns inf/NaN), so the
//! factorisation here checks the pivots `|U_ii|` and the solution for
//! finiteness itself and reports both as typed errors.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::{MatMut, MatRef, Par};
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

/// Dense LU workspace for `n x n` systems; all buffers are allocated once.
pub struct DenseLu {
    n: usize,
    lu: Vec<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    mem: MemBuffer,
    factored: bool,
}

impl std::fmt::Debug for DenseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DenseLu").field("n", &self.n).finish()
    }
}

impl DenseLu {
    pub fn new(n: usize) -> Self {
        let req = factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq))
            .or(solve::solve_transpose_in_place_scratch::<usize, f64>(n, 1, Par::Seq));
        DenseLu {
            n,
            lu: vec![0.0; n * n],
            perm: vec![0; n],
            perm_inv: vec![0; n],
            mem: MemBuffer::new(req),
            factored: false,
        }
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
        if a.iter().any(|v| !v.is_finite()) {
            return Err(DenseError::NonFiniteMatrix { dim: n });
        }
        self.lu.copy_from_slice(a);
        let mut m = MatMut::from_column_major_slice_mut(&mut self.lu, n, n);
        let stack = MemStack::new(&mut self.mem);
        factor::lu_in_place(m.as_mut(), &mut self.perm, &mut self.perm_inv, Par::Seq, stack, Default::default());
        let (mut min_pivot, mut max_pivot) = (f64::INFINITY, 0.0f64);
        for i in 0..n {
            let p = m[(i, i)].abs();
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

    #[test]
    fn solves_a_random_system_and_detects_singularity() {
        let n = 23;
        let a: Vec<f64> = (0..n * n)
            .map(|k| (((k * 7919) % 101) as f64 / 50.0 - 1.0) + if k % (n + 1) == 0 { 3.0 } else { 0.0 })
            .collect();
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
            assert!((b[i] - x[i]).abs() < 1e-11);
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
            assert!((bt[i] - x[i]).abs() < 1e-11, "transpose solve {i}: {} vs {}", bt[i], x[i]);
        }
        let mut s = a.clone();
        for i in 0..n {
            s[3 * n + i] = 2.0 * s[5 * n + i];
        }
        let mut rhs = vec![1.0; n];
        assert!(matches!(lu.solve(&s, &mut rhs, 1e-12), Err(DenseError::Singular { .. })));
        assert!(matches!(lu.solve_factored(&mut rhs, false), Err(DenseError::NotFactored)));
        let mut nan = a.clone();
        nan[7] = f64::NAN;
        assert!(matches!(lu.solve(&nan, &mut rhs, 1e-12), Err(DenseError::NonFiniteMatrix { .. })));
    }
}
