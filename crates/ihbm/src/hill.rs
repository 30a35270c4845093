//! Hill's method: Floquet multipliers from the harmonic-balance Jacobian.
//!
//! A perturbation `y = e^{s t} p(tau)` of the orbit, `p` periodic in
//! `tau = w t` (`w = Omega / nu`), satisfies
//! `s^2 p + s (2 w p_tau + c p) + (w^2 p_tau_tau + c w p_tau + k(t) H p) = 0`.
//! Its Galerkin projection on the series basis is the quadratic eigenproblem
//!
//! ```text
//! (s^2 M + s (2 w D + c M) + J) q = 0
//! ```
//!
//! with `J` the IHBM Jacobian, `M = diag(2 pi, pi, ..., pi)` the Gram matrix and
//! `D` the Galerkin matrix of `d/dtau`. It is solved in companion form. Each
//! exponent appears with copies `s + i k w`; the two with the smallest
//! `|Im s|` are kept, and the multipliers are `exp(s T)`, `T = 2 pi / w`. A
//! frequency-domain alternative to [`crate::floquet`]: it converges with `N`
//! only as fast as the harmonic truncation, so it is a cross-check, not the default.

use crate::dense::{eigenvalues, DenseError};
use crate::gear::GearHb;
use crate::system::{HbSystem, SystemError};
use std::f64::consts::PI;
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum HillError {
    #[error(transparent)]
    System(#[from] SystemError),
    #[error(transparent)]
    Dense(#[from] DenseError),
}

/// Floquet multipliers `(re, im)` by Hill's method, largest modulus first.
pub fn hill_multipliers(sys: &mut GearHb, a: &[f64], omega: f64) -> Result<[(f64, f64); 2], HillError> {
    let n = sys.harmonics();
    let dim = 2 * n + 1;
    let w = omega / sys.nu() as f64;
    let c = sys.params.damping();
    let mut r = vec![0.0; dim];
    let mut jac = vec![0.0; dim * dim];
    let lambda = if sys.parameter() == crate::gear::Parameter::Omega { omega } else { sys.params.get(sys.parameter()) };
    sys.evaluate(a, lambda, &mut r, Some(&mut jac), None)?;
    let m = |i: usize| if i == 0 { 2.0 * PI } else { PI };
    // companion matrix A = [[0, I], [-M^-1 J, -M^-1 (2 w D + c M)]], size 2 dim, column-major
    let big = 2 * dim;
    let mut comp = vec![0.0; big * big];
    for i in 0..dim {
        comp[(dim + i) * big + i] = 1.0;
    }
    for j in 0..dim {
        for i in 0..dim {
            comp[j * big + dim + i] = -jac[j * dim + i] / m(i);
        }
    }
    for i in 0..dim {
        comp[(dim + i) * big + dim + i] -= c;
    }
    for k in 1..=n {
        // D: d/dtau cos(k) = -k sin(k): entry (sin k, cos k) = -k pi; d/dtau sin(k) = k cos(k): (cos k, sin k) = k pi
        let (ck, sk) = (k, n + k);
        let kf = k as f64;
        comp[(dim + ck) * big + dim + sk] -= 2.0 * w * (-kf * PI) / PI;
        comp[(dim + sk) * big + dim + ck] -= 2.0 * w * (kf * PI) / PI;
    }
    let mut ev = eigenvalues(&comp, big)?;
    ev.sort_by(|x, y| x.1.abs().total_cmp(&y.1.abs()));
    let period = 2.0 * PI / w;
    let mult = |s: (f64, f64)| {
        let mag = (s.0 * period).exp();
        (mag * (s.1 * period).cos(), mag * (s.1 * period).sin())
    };
    let mut out = [mult(ev[0]), mult(ev[1])];
    if out[1].0.hypot(out[1].1) > out[0].0.hypot(out[0].1) {
        out.swap(0, 1);
    }
    Ok(out)
}
