//! Small dense linear algebra on column-major `n x n` slices (entry `(i, j)` at
//! `j n + i`): Gaussian elimination with partial pivoting for `A x = b` and
//! `det A`, the Newton step of shooting and the Liouville check. Sizes are the
//! state dimension `2n` of the gear models, so no blocking is needed.

/// LU factors of `A` in place (`P A = L U`): the row permutation and the sign of `P`;
/// `None` when a pivot is exactly zero or not finite.
fn factor(a: &mut [f64], n: usize) -> Option<(Vec<usize>, f64)> {
    let mut perm: Vec<usize> = (0..n).collect();
    let mut sign = 1.0;
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[c * n + i].abs().total_cmp(&a[c * n + j].abs()))?;
        let d = a[c * n + p];
        if d == 0.0 || !d.is_finite() {
            return None;
        }
        if p != c {
            for k in 0..n {
                a.swap(k * n + p, k * n + c);
            }
            perm.swap(p, c);
            sign = -sign;
        }
        for i in c + 1..n {
            let f = a[c * n + i] / d;
            a[c * n + i] = f;
            for k in c + 1..n {
                a[k * n + i] -= f * a[k * n + c];
            }
        }
    }
    Some((perm, sign))
}

/// `det A`; `0` for a matrix with an exactly zero pivot.
pub fn determinant(a: &[f64], n: usize) -> f64 {
    let mut m = a.to_vec();
    match factor(&mut m, n) {
        Some((_, sign)) => (0..n).fold(sign, |d, i| d * m[i * n + i]),
        None => 0.0,
    }
}

/// Solve `A x = b`; `None` when `A` is singular to working precision
/// (`min |U_ii| <= 1e-14 max |U_ii|`) or the solution is not finite.
pub fn solve(a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut m = a.to_vec();
    let (perm, _) = factor(&mut m, n)?;
    let piv = (0..n).map(|i| m[i * n + i].abs());
    let (lo, hi) = piv.fold((f64::INFINITY, 0.0f64), |(lo, hi), p| (lo.min(p), hi.max(p)));
    if lo <= 1e-14 * hi {
        return None;
    }
    let mut x: Vec<f64> = perm.iter().map(|&p| b[p]).collect();
    for i in 0..n {
        for k in 0..i {
            x[i] -= m[k * n + i] * x[k];
        }
    }
    for i in (0..n).rev() {
        for k in i + 1..n {
            x[i] -= m[k * n + i] * x[k];
        }
        x[i] /= m[i * n + i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_and_takes_determinants() {
        // column-major [[0, 2, 1], [1, 1, 0], [3, 0, 1]]: needs a pivot swap
        let a = [0.0, 1.0, 3.0, 2.0, 1.0, 0.0, 1.0, 0.0, 1.0];
        let x = [1.0, -2.0, 0.5];
        let b: Vec<f64> = (0..3).map(|i| (0..3).map(|j| a[j * 3 + i] * x[j]).sum()).collect();
        let got = solve(&a, &b, 3).unwrap();
        for i in 0..3 {
            assert!((got[i] - x[i]).abs() < 1e-14, "{got:?}");
        }
        // det = 0 (1 - 0) - 2 (1 - 0) + 1 (0 - 3) = -5
        assert!((determinant(&a, 3) + 5.0).abs() < 1e-14);
        assert!(solve(&[1.0, 2.0, 2.0, 4.0], &[1.0, 1.0], 2).is_none());
    }
}
