//! Hill's method for the generic model (docs/theory.md section 4.2.5): the
//! Floquet multipliers of an IHBM orbit from the harmonic-balance Jacobian.
//!
//! A perturbation `y = e^{s t} p(tau)` of the orbit, `p` `2 pi`-periodic in
//! `tau = w t` (`w = Omega / nu`), of the variational equation
//! `M y'' + C_total y' + K(t) y = 0` satisfies
//! `s^2 M p + s (2 w M p_tau + C_total p) + (w^2 M p_tau_tau + w C_total p_tau + K(t) p) = 0`.
//! Its Galerkin projection on the stacked series basis (coordinate by
//! coordinate, `2N + 1` coefficients each) is the quadratic eigenproblem
//!
//! ```text
//! (s^2 (M (x) G) + s (2 w M (x) G D + C_total (x) G) + J) q = 0
//! ```
//!
//! with `J` the IHBM Jacobian of [`ModelHb`], `G = diag(2 pi, pi, ..., pi)`
//! the Gram matrix of one coordinate and `D` the matrix of `d/dtau` on its
//! coefficients. It is solved in companion form,
//!
//! ```text
//! s z = [[0, I], [-(M^-1 (x) G^-1) J, -(2 w I (x) D + M^-1 C_total (x) I)]] z,    z = (q, s q),
//! ```
//!
//! of size `2 n (2N + 1)`. Every exponent appears with copies `s + i k w`
//! (`k` integer, the same multiplier). The `2n` physical ones are taken in
//! the order of increasing `|Im s|`, one per family: a candidate differing from
//! an accepted exponent by `i k w` (`k != 0`, to `1e-3 w`) is a copy and
//! skipped. A family that is its own conjugate (`Im s` a multiple of `w / 2`)
//! is a real multiplier and is reported real. The multipliers are
//! `exp(s T)`, `T = 2 pi / w`.

use crate::dense::eigenvalues;
use crate::gear::Assembly;
use crate::hill::HillError;
use crate::mdof::ModelHb;
use crate::mdof_floquet::{inverse, matmul, sort_multipliers};
use crate::system::HbSystem;
use gearmodel::ModelParam;
use std::f64::consts::PI;

/// Relative tolerance (in units of `w`) for two exponents to be copies of
/// each other: truncated copies agree only to the harmonic truncation error,
/// so it is far above rounding. A complex pair of multipliers within about
/// `pi 1e-3` of the negative real axis is reported as one real multiplier.
const COPY_TOL: f64 = 1e-3;

/// The Hill companion matrix (column-major, order `2 n (2N + 1)`) of `sys` at
/// the coefficients `a`, evaluated with the closed-form assembly.
pub fn hill_matrix(sys: &mut ModelHb, a: &[f64], omega: f64) -> Result<Vec<f64>, HillError> {
    let (n, nh) = (sys.dof(), sys.harmonics());
    let d1 = 2 * nh + 1;
    let dim = n * d1;
    let w = omega / sys.nu() as f64;
    let mut r = vec![0.0; dim];
    let mut jac = vec![0.0; dim * dim];
    let lambda = if sys.parameter() == ModelParam::Omega { omega } else { sys.model().get(sys.parameter()) };
    let saved = sys.assembly;
    sys.assembly = Assembly::ClosedForm;
    let done = sys.evaluate(a, lambda, &mut r, Some(&mut jac), None);
    sys.assembly = saved;
    done?;
    let model = sys.model();
    let minv = inverse(&model.mass.iter().flatten().copied().collect::<Vec<_>>(), n);
    let mc = matmul(&minv, &model.total_damping(), n);
    let gram = |p: usize| if p == 0 { 2.0 * PI } else { PI };
    let big = 2 * dim;
    let mut comp = vec![0.0; big * big];
    for k in 0..dim {
        comp[(dim + k) * big + k] = 1.0;
    }
    // -(M^-1 (x) G^-1) J, column by column
    for (c, col) in jac.chunks_exact(dim).enumerate() {
        let out = &mut comp[c * big + dim..c * big + 2 * dim];
        for i in 0..n {
            for l in 0..n {
                let m = minv[i * n + l];
                if m != 0.0 {
                    for p in 0..d1 {
                        out[i * d1 + p] -= m * col[l * d1 + p] / gram(p);
                    }
                }
            }
        }
    }
    // -(M^-1 C_total (x) I) on the velocity block
    for i in 0..n {
        for l in 0..n {
            let c = mc[i * n + l];
            for p in 0..d1 {
                comp[(dim + l * d1 + p) * big + dim + i * d1 + p] -= c;
            }
        }
    }
    // -2 w (I (x) D): d/dtau maps (a_k, b_k) to (k b_k, -k a_k)
    for i in 0..n {
        for k in 1..=nh {
            let (ck, sk) = (dim + i * d1 + k, dim + i * d1 + nh + k);
            let kf = k as f64;
            comp[sk * big + ck] -= 2.0 * w * kf;
            comp[ck * big + sk] += 2.0 * w * kf;
        }
    }
    Ok(comp)
}

/// The `2n` physical exponents among the Hill eigenvalues `ev` (see the module
/// doc), with a flag for a family that is its own conjugate (a real multiplier).
pub fn physical_exponents(ev: &[(f64, f64)], w: f64, count: usize) -> Vec<((f64, f64), bool)> {
    let mut order: Vec<usize> = (0..ev.len()).collect();
    order.sort_by(|&x, &y| ev[x].1.abs().total_cmp(&ev[y].1.abs()));
    let scale = |s: (f64, f64)| w + s.0.abs();
    // s2 = s1 + i k w with k != 0?
    let copy = |s1: (f64, f64), s2: (f64, f64)| {
        let k = (s2.1 - s1.1) / w;
        (s2.0 - s1.0).abs() < COPY_TOL * scale(s1) && k.round() != 0.0 && (k - k.round()).abs() < COPY_TOL
    };
    let mut kept: Vec<(f64, f64)> = Vec::with_capacity(count);
    let mut skipped = Vec::new();
    for &i in &order {
        if kept.len() == count {
            break;
        }
        if kept.iter().any(|&s| copy(s, ev[i])) {
            skipped.push(ev[i]);
        } else {
            kept.push(ev[i]);
        }
    }
    // fewer families than exponents (a degenerate spectrum): fill in order
    kept.extend(skipped.into_iter().take(count.saturating_sub(kept.len())));
    kept.into_iter()
        .map(|s| {
            let self_conjugate = copy(s, (s.0, -s.1));
            (s, self_conjugate)
        })
        .collect()
}

/// Floquet multipliers `(re, im)` of the orbit `a` of `sys` by Hill's method,
/// all `2n`, largest modulus first.
pub fn hill_multipliers(sys: &mut ModelHb, a: &[f64], omega: f64) -> Result<Vec<(f64, f64)>, HillError> {
    let comp = hill_matrix(sys, a, omega)?;
    let ev = eigenvalues(&comp, 2 * sys.dof() * (2 * sys.harmonics() + 1))?;
    let w = omega / sys.nu() as f64;
    let period = 2.0 * PI / w;
    let mut out: Vec<(f64, f64)> = physical_exponents(&ev, w, 2 * sys.dof())
        .into_iter()
        .map(|(s, real)| {
            let mag = (s.0 * period).exp();
            let (sn, cs) = (s.1 * period).sin_cos();
            if real {
                (mag * cs.signum(), 0.0)
            } else {
                (mag * cs, mag * sn)
            }
        })
        .collect();
    sort_multipliers(&mut out);
    Ok(out)
}
