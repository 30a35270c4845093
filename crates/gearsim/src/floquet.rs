//! Floquet multipliers: the eigenvalues `lambda` of a monodromy matrix `Phi(T)`,
//! `det(Phi(T) - lambda I) = 0`, as `(re, im)` pairs sorted by modulus, largest first.
//!
//! * [`eigenvalues2`]: closed form for `2 x 2` (`lambda^2 - tr lambda + det = 0`),
//!   the spur pair's monodromy;
//! * [`multipliers`]: any size, by faer's dense eigenvalue solver (Hessenberg QR).

use faer::MatRef;
use thiserror::Error;

/// Failure of the dense eigenvalue solve.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EigenError {
    #[error("monodromy of size {dim} has a non-finite entry")]
    NonFinite { dim: usize },
    #[error("monodromy of size {dim}: the eigenvalue iteration did not converge")]
    NoConvergence { dim: usize },
    #[error("monodromy has {len} entries, not {dim} x {dim}")]
    Shape { len: usize, dim: usize },
}

/// Eigenvalues `(re, im)` of a 2x2 matrix, the one of larger modulus first.
pub fn eigenvalues2(m: &[[f64; 2]; 2]) -> [(f64, f64); 2] {
    let tr = m[0][0] + m[1][1];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let disc = 0.25 * tr * tr - det;
    let mut ev = if disc >= 0.0 {
        let s = disc.sqrt();
        // avoid cancellation: larger root first, the other from the product
        let l1 = 0.5 * tr + s.copysign(tr);
        let l2 = if l1 != 0.0 { det / l1 } else { 0.5 * tr - s.copysign(tr) };
        [(l1, 0.0), (l2, 0.0)]
    } else {
        let s = (-disc).sqrt();
        [(0.5 * tr, s), (0.5 * tr, -s)]
    };
    if ev[1].0.hypot(ev[1].1) > ev[0].0.hypot(ev[0].1) {
        ev.swap(0, 1);
    }
    ev
}

/// Sort `(re, im)` pairs by modulus, largest first (ties: larger real part, then imaginary).
pub fn sort_by_modulus(ev: &mut [(f64, f64)]) {
    ev.sort_by(|a, b| {
        let (ma, mb) = (a.0.hypot(a.1), b.0.hypot(b.1));
        mb.total_cmp(&ma).then(b.0.total_cmp(&a.0)).then(b.1.total_cmp(&a.1))
    });
}

/// All eigenvalues of the column-major `dim x dim` matrix `phi`, largest modulus first.
pub fn multipliers(phi: &[f64], dim: usize) -> Result<Vec<(f64, f64)>, EigenError> {
    if phi.len() != dim * dim {
        return Err(EigenError::Shape { len: phi.len(), dim });
    }
    if phi.iter().any(|v| !v.is_finite()) {
        return Err(EigenError::NonFinite { dim });
    }
    if dim == 2 {
        // the closed form, so the spur pair gets the same numbers on either path
        return Ok(eigenvalues2(&[[phi[0], phi[2]], [phi[1], phi[3]]]).to_vec());
    }
    let m = MatRef::from_column_major_slice(phi, dim, dim);
    let ev = m.eigenvalues().map_err(|_| EigenError::NoConvergence { dim })?;
    let mut ev: Vec<(f64, f64)> = ev.iter().map(|c| (c.re, c.im)).collect();
    sort_by_modulus(&mut ev);
    Ok(ev)
}
