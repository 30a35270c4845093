//! Floquet stability of an IHBM orbit from the monodromy matrix.
//!
//! The variational equation along the periodic orbit `x0(t)` (docs/theory.md section 4.2):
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

/// `exp(M)` of a real row-major 2x2 matrix: `M = (t/2) I + N` with `N^2 = d I`,
/// `exp(M) = exp(t/2) (cosh(sqrt d) I + sinh(sqrt d)/sqrt d N)`. A Magnus step has `|d|` and `|t/2|`
/// small; there both factors are their Taylor polynomials (remainders below
/// `1e-19` relative), which spares the transcendental calls.
pub(crate) fn expm2(m: &[f64]) -> [f64; 4] {
    let half = 0.5 * (m[0] + m[3]);
    let nm = [m[0] - half, m[1], m[2], m[3] - half];
    let d = nm[0] * nm[0] + nm[1] * nm[2];
    // cosh(sqrt d) and sinh(sqrt d)/sqrt d, continued to d < 0 and d ~ 0
    let (ch, sh) = if d.abs() < SMALL_EXPONENT {
        (horner(&COSH_SQRT, d), horner(&SINH_SQRT, d))
    } else if d > 0.0 {
        let s = d.sqrt();
        (s.cosh(), s.sinh() / s)
    } else {
        let s = (-d).sqrt();
        (s.cos(), s.sin() / s)
    };
    let e = if half.abs() < SMALL_EXPONENT { horner(&EXP, half) } else { half.exp() };
    [e * (ch + sh * nm[0]), e * sh * nm[1], e * sh * nm[2], e * (ch + sh * nm[3])]
}

/// Below this `|d|` (and `|t/2|`) [`expm2`] uses the Taylor polynomials:
/// `x^8 / 16! < 2e-24`, `x^8 / 17! < 2e-25` and `x^10 / 10! < 3e-20` there.
const SMALL_EXPONENT: f64 = 0.05;

/// `cosh(sqrt x) = sum x^j / (2j)!`, `j <= 7`.
const COSH_SQRT: [f64; 8] = taylor_coefficients(0);
/// `sinh(sqrt x) / sqrt x = sum x^j / (2j + 1)!`, `j <= 7`.
const SINH_SQRT: [f64; 8] = taylor_coefficients(1);
/// `exp(x) = sum x^j / j!`, `j <= 9`.
const EXP: [f64; 10] = {
    let mut c = [1.0; 10];
    let mut j = 1;
    while j < 10 {
        c[j] = c[j - 1] / j as f64;
        j += 1;
    }
    c
};

/// `1 / (2j + offset)!` for `j = 0 .. 7`.
const fn taylor_coefficients(offset: usize) -> [f64; 8] {
    let mut c = [0.0; 8];
    let mut j = 0;
    while j < 8 {
        let mut f = 1.0;
        let mut k = 2;
        while k <= 2 * j + offset {
            f *= k as f64;
            k += 1;
        }
        c[j] = 1.0 / f;
        j += 1;
    }
    c
}

/// `sum c_j x^j` by Horner's rule.
fn horner(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &cj| acc * x + cj)
}

/// Options of the monodromy integration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MonodromyOptions {
    /// Largest Magnus step in dimensionless time.
    pub max_step: f64,
}

impl Default for MonodromyOptions {
    fn default() -> Self {
        MonodromyOptions { max_step: 0.04 }
    }
}

/// The located events of multiplier tests are polished on a monodromy with
/// steps this many times shorter ([`MonodromyOptions::precise`]).
pub const PRECISE_STEP_DIVISOR: f64 = 8.0;

impl MonodromyOptions {
    /// The options for a located multiplier event: steps
    /// [`PRECISE_STEP_DIVISOR`] times shorter, so the fourth-order Magnus
    /// error is 4096 times smaller. Where a multiplier only grazes -1 or the
    /// unit circle (the tip of an instability tongue) its slope along the
    /// branch is small, and the default step's error of ~1e-9 in the
    /// multiplier moves the event by up to ~1e-6 in the parameter.
    pub fn precise(self) -> MonodromyOptions {
        MonodromyOptions { max_step: self.max_step / PRECISE_STEP_DIVISOR }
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

/// Transition matrix of the variational equation over `[t0, t1]` (dimensionless
/// time) with the contact state fixed: exact when separated, Magnus-4 in contact.
pub fn segment_flow(params: &GearParams, omega: f64, t0: f64, t1: f64, in_contact: bool, opts: MonodromyOptions) -> M2 {
    let c = params.damping();
    let len = t1 - t0;
    if len <= 0.0 {
        return [[1.0, 0.0], [0.0, 1.0]];
    }
    if !in_contact {
        let e = (-c * len).exp();
        let q = if c * len > 1e-8 { (1.0 - e) / c } else { len * (1.0 - 0.5 * c * len) };
        return [[1.0, q], [0.0, e]];
    }
    let eps = params.eps;
    let g = 3f64.sqrt() / 6.0;
    let steps = (len / opts.max_step).ceil().max(1.0) as usize;
    let h = len / steps as f64;
    // cos(Omega t) at the two Gauss points of successive steps: phasors
    // rotated by Omega h per step instead of evaluating cos
    let (sr, cr) = (omega * h).sin_cos();
    let phasor = |t: f64| {
        let (s, c) = (omega * t).sin_cos();
        (c, s)
    };
    let (mut p1, mut p2) = (phasor(t0 + (0.5 - g) * h), phasor(t0 + (0.5 + g) * h));
    let rotate = |(c, s): (f64, f64)| (c * cr - s * sr, s * cr + c * sr);
    // A_i = [[0, 1], [-k_i, -c]] = B + delta_i E with B = [[0, 1], [0, -c]], delta_i = -k_i
    let step = Magnus2::new([0.0, 1.0, 0.0, -c], h);
    let mut phi = [1.0, 0.0, 0.0, 1.0];
    for _ in 0..steps {
        let (k1, k2) = (1.0 + 2.0 * eps * p1.0, 1.0 + 2.0 * eps * p2.0);
        step.advance(-k1, -k2, &mut phi);
        (p1, p2) = (rotate(p1), rotate(p2));
    }
    [[phi[0], phi[1]], [phi[2], phi[3]]]
}

/// Magnus-4 steps of one coordinate, `A_i = B + delta_i E` at the two Gauss
/// points (`E` the unit matrix at row 1, column 0), the step exponent in
/// closed form: `h/2 (A1 + A2) = h B + h/2 (delta_1 + delta_2) E` and
/// `[A2, A1] = (delta_1 - delta_2) [B, E]`, `[B, E] = [[b01, 0], [b11 - b00, -b01]]`
/// (row-major `2 x 2` throughout).
pub(crate) struct Magnus2 {
    b: [f64; 4],
    commutator: [f64; 4],
    h: f64,
    /// `sqrt(3)/12 h^2`.
    f: f64,
}

impl Magnus2 {
    pub(crate) fn new(b: [f64; 4], h: f64) -> Self {
        Magnus2 { b, commutator: [b[1], 0.0, b[3] - b[0], -b[1]], h, f: 3f64.sqrt() / 12.0 * h * h }
    }

    /// `phi = exp(Omega) phi` for the step with `delta_1`, `delta_2`.
    pub(crate) fn advance(&self, d1: f64, d2: f64, phi: &mut [f64; 4]) {
        let (b, c, h) = (&self.b, &self.commutator, self.h);
        let s = self.f * (d1 - d2);
        let om = [h * b[0] + s * c[0], h * b[1], h * b[2] + 0.5 * h * (d1 + d2) + s * c[2], h * b[3] + s * c[3]];
        let e = expm2(&om);
        *phi = [
            e[0] * phi[0] + e[1] * phi[2],
            e[0] * phi[1] + e[1] * phi[3],
            e[2] * phi[0] + e[3] * phi[2],
            e[2] * phi[1] + e[3] * phi[3],
        ];
    }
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
    let mut phi: M2 = [[1.0, 0.0], [0.0, 1.0]];
    for iv in intervals {
        let m = segment_flow(params, omega, iv.start / w, iv.end / w, iv.state.in_contact(), opts);
        phi = mul(&m, &phi);
    }
    phi
}

/// The solution `y(t) = Phi(t) y0` of the variational equation along an orbit of
/// period `T = 2 pi nu / Omega` (contact intervals in its slow time), sampled at
/// `t_k = periods T k / samples`, `k = 0..samples`: the `x` components.
pub fn variational_samples(
    params: &GearParams,
    omega: f64,
    nu: usize,
    intervals: &[ContactInterval],
    y0: [f64; 2],
    periods: usize,
    samples: usize,
    opts: MonodromyOptions,
) -> Vec<f64> {
    let w = omega / nu as f64;
    let period = fourier::TWO_PI / w;
    let mut cuts: Vec<(f64, bool)> = Vec::new();
    for p in 0..periods {
        for iv in intervals {
            cuts.push((p as f64 * period + iv.start / w, iv.state.in_contact()));
        }
    }
    let state_at = |t: f64| {
        let mut st = cuts[0].1;
        for &(c, s) in &cuts {
            if c <= t {
                st = s;
            } else {
                break;
            }
        }
        st
    };
    let mut breaks: Vec<f64> = cuts.iter().map(|c| c.0).collect();
    let t_end = periods as f64 * period;
    breaks.extend((0..samples).map(|k| t_end * k as f64 / samples as f64));
    breaks.push(t_end);
    breaks.sort_by(f64::total_cmp);
    breaks.dedup();
    let mut y = y0;
    let mut out = Vec::with_capacity(samples);
    let mut next = 0;
    for win in breaks.windows(2) {
        let (a, b) = (win[0], win[1]);
        while next < samples && t_end * next as f64 / samples as f64 <= a + 1e-12 * period {
            out.push(y[0]);
            next += 1;
        }
        let m = segment_flow(params, omega, a, b, state_at(0.5 * (a + b)), opts);
        y = [m[0][0] * y[0] + m[0][1] * y[1], m[1][0] * y[0] + m[1][1] * y[1]];
    }
    out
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
            let e = expm2(&[m[0][0], m[0][1], m[1][0], m[1][1]]);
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
                    assert!((e[2 * r + c] - sum[r][c]).abs() < 1e-14, "{m:?}");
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

    /// The transition matrix of `y' = [[0, 1], [-(1 + 2 eps cos(Omega t)), -c]] y`
    /// by classical RK4 with `steps` steps.
    fn rk4_flow(p: &GearParams, omega: f64, t0: f64, t1: f64, steps: usize) -> M2 {
        let c = p.damping();
        let rhs = |t: f64, y: [f64; 2]| [y[1], -(1.0 + 2.0 * p.eps * (omega * t).cos()) * y[0] - c * y[1]];
        let h = (t1 - t0) / steps as f64;
        let mut cols = [[1.0, 0.0], [0.0, 1.0]];
        for y in &mut cols {
            for s in 0..steps {
                let t = t0 + h * s as f64;
                let add = |y: [f64; 2], k: [f64; 2], f: f64| [y[0] + f * k[0], y[1] + f * k[1]];
                let k1 = rhs(t, *y);
                let k2 = rhs(t + 0.5 * h, add(*y, k1, 0.5 * h));
                let k3 = rhs(t + 0.5 * h, add(*y, k2, 0.5 * h));
                let k4 = rhs(t + h, add(*y, k3, h));
                *y = [0, 1].map(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
            }
        }
        [[cols[0][0], cols[1][0]], [cols[0][1], cols[1][1]]]
    }

    /// A contact interval with a strongly varying stiffness: the Magnus steps
    /// (closed-form exponent, rotated phasors) converge to the RK4 flow at
    /// fourth order.
    #[test]
    fn contact_flow_converges_to_rk4_at_fourth_order() {
        let p = GearParams { eps: 0.3, mu: 0.2, f0: 0.1, ste: vec![], backlash: 1.0 };
        let (omega, t0, t1) = (1.7, 0.4, 5.3);
        let truth = rk4_flow(&p, omega, t0, t1, 40_000);
        let err = |max_step: f64| {
            let m = segment_flow(&p, omega, t0, t1, true, MonodromyOptions { max_step });
            (0..4).map(|i| (m[i / 2][i % 2] - truth[i / 2][i % 2]).abs()).fold(0.0, f64::max)
        };
        let (coarse, fine) = (err(0.2), err(0.1));
        let order = (coarse / fine).log2();
        assert!((3.7..4.3).contains(&order), "order {order}: errors {coarse:e}, {fine:e}");
        assert!(err(0.01) < 1e-9, "{:e}", err(0.01));
    }
}
