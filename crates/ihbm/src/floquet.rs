//! Floquet stability of an IHBM orbit from the monodromy matrix.
//!
//! The variational equation along the periodic orbit `x0(t)` (DESIGN.md section 4):
//!
//! ```text
//! y' = A(t) y,   A(t) = [[0, 1], [-(1 + 2 eps cos(Omega t)) H(|x0(t)| - b), -c]],   c = 2 eps mu
//! ```
//!
//! integrated over one period `T = 2 pi nu / Omega` gives the monodromy matrix
//! `Phi(T)`, whose eigenvalues are the Floquet multipliers. `f` is continuous,
//! so no saltation matrix is needed at the switching times, which are the
//! exact contact-interval ends of the IHBM solution. On a separated interval
//! (`H = 0`) the flow is exact; in contact it is integrated by the fourth-order
//! Magnus method with two Gauss points, whose 2x2 exponentials are closed form.
//! Liouville: `det Phi(T) = exp(-c T)`, which the Magnus method preserves; the
//! reported `liouville_error` checks the bookkeeping.

use crate::gear::GearParams;
use backlash::ContactInterval;
use serde::{Deserialize, Serialize};

type M2 = [[f64; 2]; 2];

fn mul(a: &M2, b: &M2) -> M2 {
    [
        [a[0][0] * b[0][0] + a[0][1] * b[1][0], a[0][0] * b[0][1] + a[0][1] * b[1][1]],
        [a[1][0] * b[0][0] + a[1][1] * b[1][0], a[1][0] * b[0][1] + a[1][1] * b[1][1]],
    ]
}

/// `exp(M)` of a real 2x2 matrix: `M = (t/2) I + N` with `N^2 = d I`.
fn expm2(m: &M2) -> M2 {
    let half = 0.5 * (m[0][0] + m[1][1]);
    let n = [[m[0][0] - half, m[0][1]], [m[1][0], m[1][1] - half]];
    let d = n[0][0] * n[0][0] + n[0][1] * n[1][0];
    // cosh(sqrt d) and sinh(sqrt d)/sqrt d, continued to d < 0 and d ~ 0
    let (ch, sh) = if d.abs() < 1e-6 {
        (1.0 + d / 2.0 + d * d / 24.0 + d * d * d / 720.0, 1.0 + d / 6.0 + d * d / 120.0 + d * d * d / 5040.0)
    } else if d > 0.0 {
        let s = d.sqrt();
        (s.cosh(), s.sinh() / s)
    } else {
        let s = (-d).sqrt();
        (s.cos(), s.sin() / s)
    };
    let e = half.exp();
    [[e * (ch + sh * n[0][0]), e * sh * n[0][1]], [e * sh * n[1][0], e * (ch + sh * n[1][1])]]
}

/// Options of the monodromy integration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MonodromyOptions {
    /// Largest Magnus step in dimensionless time.
    pub max_step: f64,
}

impl Default for MonodromyOptions {
    fn default() -> Self {
        MonodromyOptions { max_step: 0.01 }
    }
}

/// Floquet multipliers and the checks that come with them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloquetResult {
    pub monodromy: M2,
    /// The two multipliers as `(re, im)`, largest modulus first.
    pub multipliers: [(f64, f64); 2],
    /// `max |lambda|`.
    pub spectral_radius: f64,
    /// `|det Phi - exp(-c T)| / exp(-c T)`.
    pub liouville_error: f64,
    pub stable: bool,
}

/// Eigenvalues of a real 2x2 matrix, largest modulus first.
pub fn eigenvalues2(m: &M2) -> [(f64, f64); 2] {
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

/// The monodromy matrix over one period given the contact intervals in slow
/// time `tau` (from the IHBM solution) and `w = Omega / nu`.
pub fn monodromy(
    params: &GearParams,
    omega: f64,
    nu: usize,
    intervals: &[ContactInterval],
    opts: MonodromyOptions,
) -> M2 {
    let w = omega / nu as f64;
    let c = params.damping();
    let eps = params.eps;
    let mut phi: M2 = [[1.0, 0.0], [0.0, 1.0]];
    let g = 3f64.sqrt() / 6.0;
    for iv in intervals {
        let (t0, t1) = (iv.start / w, iv.end / w);
        let len = t1 - t0;
        if len <= 0.0 {
            continue;
        }
        if !iv.state.in_contact() {
            let e = (-c * len).exp();
            let q = if c * len > 1e-8 { (1.0 - e) / c } else { len * (1.0 - 0.5 * c * len) };
            phi = mul(&[[1.0, q], [0.0, e]], &phi);
            continue;
        }
        let steps = (len / opts.max_step).ceil().max(1.0) as usize;
        let h = len / steps as f64;
        let k = |t: f64| 1.0 + 2.0 * eps * (omega * t).cos();
        for s in 0..steps {
            let ts = t0 + h * s as f64;
            let (k1, k2) = (k(ts + (0.5 - g) * h), k(ts + (0.5 + g) * h));
            // A_i = [[0, 1], [-k_i, -c]];  [A2, A1] = A2 A1 - A1 A2 = [[k1 - k2, 0], [c (k2 - k1)... ]]
            // [A2, A1]: with A = [[0,1],[-k,-c]]: A2 A1 = [[-k1, -c], [c k1, k2... ]] computed explicitly below
            let a1: M2 = [[0.0, 1.0], [-k1, -c]];
            let a2: M2 = [[0.0, 1.0], [-k2, -c]];
            let p = mul(&a2, &a1);
            let q = mul(&a1, &a2);
            let f = 3f64.sqrt() / 12.0 * h * h;
            let om: M2 = [
                [
                    0.5 * h * (a1[0][0] + a2[0][0]) + f * (p[0][0] - q[0][0]),
                    0.5 * h * (a1[0][1] + a2[0][1]) + f * (p[0][1] - q[0][1]),
                ],
                [
                    0.5 * h * (a1[1][0] + a2[1][0]) + f * (p[1][0] - q[1][0]),
                    0.5 * h * (a1[1][1] + a2[1][1]) + f * (p[1][1] - q[1][1]),
                ],
            ];
            phi = mul(&expm2(&om), &phi);
        }
    }
    phi
}

/// Floquet multipliers of an IHBM orbit; stable means `max |lambda| < 1`.
pub fn floquet_multipliers(
    params: &GearParams,
    omega: f64,
    nu: usize,
    intervals: &[ContactInterval],
    opts: MonodromyOptions,
) -> FloquetResult {
    let m = monodromy(params, omega, nu, intervals, opts);
    let mult = eigenvalues2(&m);
    let rho = mult[0].0.hypot(mult[0].1);
    let period = fourier::TWO_PI * nu as f64 / omega;
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let want = (-params.damping() * period).exp();
    FloquetResult {
        monodromy: m,
        multipliers: mult,
        spectral_radius: rho,
        liouville_error: (det - want).abs() / want,
        stable: rho < 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expm2_matches_series() {
        for m in [
            [[0.1, 0.7], [-0.3, 0.2]],
            [[0.0, 1.0], [-1.0, -0.1]],
            [[0.5, 2.0], [1.0, -0.5]],
            [[1e-5, 0.0], [0.0, 1e-5]],
        ] {
            let e = expm2(&m);
            // Taylor series to 30 terms
            let mut term: M2 = [[1.0, 0.0], [0.0, 1.0]];
            let mut sum = term;
            for k in 1..30 {
                term = mul(&term, &m);
                for r in 0..2 {
                    for c in 0..2 {
                        term[r][c] /= k as f64;
                    }
                }
                for r in 0..2 {
                    for c in 0..2 {
                        sum[r][c] += term[r][c];
                    }
                }
            }
            for r in 0..2 {
                for c in 0..2 {
                    assert!((e[r][c] - sum[r][c]).abs() < 1e-14, "{m:?}");
                }
            }
        }
    }

    #[test]
    fn constant_coefficient_oscillator_has_exact_multipliers() {
        // eps = 0, always in contact: y'' + c y' + y = 0, multipliers exp((-c/2 +- i sqrt(1 - c^2/4)) T)
        let p = GearParams { eps: 0.0, mu: 0.0, f0: 1.0, ste: vec![], backlash: 1.0 };
        let iv = [ContactInterval { start: 0.0, end: fourier::TWO_PI, state: backlash::ContactState::Drive }];
        let omega = 0.7;
        let r = floquet_multipliers(&p, omega, 1, &iv, MonodromyOptions::default());
        let t = fourier::TWO_PI / omega;
        let (re, im) = (t.cos(), t.sin().abs());
        assert!((r.multipliers[0].0 - re).abs() < 1e-12);
        assert!((r.multipliers[0].1.abs() - im).abs() < 1e-12);
        assert!(r.liouville_error < 1e-13);
    }
}
