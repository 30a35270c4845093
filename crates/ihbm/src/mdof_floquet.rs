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
use crate::floquet::MonodromyOptions;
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
    for i in 0..n {
        for k in 0..n {
            let aik = a[i * n + k];
            if aik != 0.0 {
                for j in 0..n {
                    c[i * n + j] += aik * b[k * n + j];
                }
            }
        }
    }
    c
}

/// `exp(A)` by scaling and squaring with a degree-18 Taylor polynomial
/// (truncation below `1e-25` relative once `||A||_1 / 2^s <= 1/4`).
pub fn expm(a: &[f64], n: usize) -> Vec<f64> {
    let norm = (0..n).map(|j| (0..n).map(|i| a[i * n + j].abs()).sum::<f64>()).fold(0.0, f64::max);
    let s = if norm > 0.25 { (norm / 0.25).log2().ceil() as i32 } else { 0 };
    let scale = 0.5f64.powi(s);
    let x: Vec<f64> = a.iter().map(|v| v * scale).collect();
    let mut sum = vec![0.0; n * n];
    let mut term = vec![0.0; n * n];
    for i in 0..n {
        sum[i * n + i] = 1.0;
        term[i * n + i] = 1.0;
    }
    for k in 1..=18 {
        term = matmul(&term, &x, n);
        let inv = 1.0 / k as f64;
        term.iter_mut().for_each(|v| *v *= inv);
        sum.iter_mut().zip(&term).for_each(|(s, t)| *s += t);
    }
    for _ in 0..s {
        sum = matmul(&sum, &sum, n);
    }
    sum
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

/// The pieces of the variational equation of one orbit.
struct Tangent<'a> {
    model: &'a Model,
    n: usize,
    omega: f64,
    minv: Vec<f64>,
    /// `-M^-1 C_total`, row-major `n x n`.
    damp: Vec<f64>,
}

impl<'a> Tangent<'a> {
    fn new(model: &'a Model, omega: f64) -> Self {
        let n = model.dof();
        let m: Vec<f64> = model.mass.iter().flatten().copied().collect();
        let minv = inverse(&m, n);
        let ct = model.total_damping();
        let mut damp = matmul(&minv, &ct, n);
        damp.iter_mut().for_each(|v| *v = -*v);
        Tangent { model, n, omega, minv, damp }
    }

    /// `A(t)` for the contact set `active` (row-major `2n x 2n`).
    fn matrix(&self, t: f64, active: &[bool]) -> Vec<f64> {
        let n = self.n;
        let mut k: Vec<f64> = self.model.stiffness.iter().flatten().copied().collect();
        for (e, &on) in self.model.elements.iter().zip(active) {
            if on {
                let g = e.stiffness_at(self.omega * t);
                for i in 0..n {
                    for j in 0..n {
                        k[i * n + j] += g * e.direction[i] * e.direction[j];
                    }
                }
            }
        }
        let mk = matmul(&self.minv, &k, n);
        let d = 2 * n;
        let mut a = vec![0.0; d * d];
        for i in 0..n {
            a[i * d + n + i] = 1.0;
            for j in 0..n {
                a[(n + i) * d + j] = -mk[i * n + j];
                a[(n + i) * d + n + j] = self.damp[i * n + j];
            }
        }
        a
    }

    /// Transition matrix over `[t0, t1]` with the contact set fixed.
    fn segment(&self, t0: f64, t1: f64, active: &[bool], opts: MonodromyOptions) -> Vec<f64> {
        let d = 2 * self.n;
        let len = t1 - t0;
        let varying = self.model.elements.iter().zip(active).any(|(e, &on)| on && !e.stiffness_harmonics.is_empty());
        if !varying {
            let a: Vec<f64> = self.matrix(t0, active).iter().map(|v| v * len).collect();
            return expm(&a, d);
        }
        let g = 3f64.sqrt() / 6.0;
        let steps = (len / opts.max_step).ceil().max(1.0) as usize;
        let h = len / steps as f64;
        let f = 3f64.sqrt() / 12.0 * h * h;
        let mut phi = expm(&vec![0.0; d * d], d);
        for s in 0..steps {
            let ts = t0 + h * s as f64;
            let a1 = self.matrix(ts + (0.5 - g) * h, active);
            let a2 = self.matrix(ts + (0.5 + g) * h, active);
            let (p, q) = (matmul(&a2, &a1, d), matmul(&a1, &a2, d));
            let om: Vec<f64> = (0..d * d).map(|k| 0.5 * h * (a1[k] + a2[k]) + f * (p[k] - q[k])).collect();
            phi = matmul(&expm(&om, d), &phi, d);
        }
        phi
    }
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
    let w = omega / nu as f64;
    let tangent = Tangent::new(model, omega);
    let d = 2 * model.dof();
    let mut cuts: Vec<f64> = vec![0.0, fourier::TWO_PI];
    for ivs in element_intervals {
        cuts.extend(ivs.iter().map(|iv| iv.start).chain(ivs.iter().map(|iv| iv.end)));
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut phi = expm(&vec![0.0; d * d], d);
    let mut active = vec![false; element_intervals.len()];
    for win in cuts.windows(2) {
        let (a, b) = (win[0], win[1]);
        if b <= a {
            continue;
        }
        let mid = 0.5 * (a + b);
        for (on, ivs) in active.iter_mut().zip(element_intervals) {
            *on = in_contact(ivs, mid);
        }
        let seg = tangent.segment(a / w, b / w, &active, opts);
        phi = matmul(&seg, &phi, d);
    }
    phi
}

/// Floquet multipliers of an orbit of the generic model; stable means `max |lambda| < 1`.
pub fn floquet_multipliers(
    model: &Model,
    omega: f64,
    nu: usize,
    element_intervals: &[&[ContactInterval]],
    opts: MonodromyOptions,
) -> Result<ModelFloquet, DenseError> {
    let d = 2 * model.dof();
    let phi = monodromy(model, omega, nu, element_intervals, opts);
    // the eigenvalues of the transpose are those of the matrix: row-major is fine
    let mut mult = eigenvalues(&phi, d)?;
    sort_multipliers(&mut mult);
    let rho = mult.first().map_or(0.0, |m| m.0.hypot(m.1));
    let n = model.dof();
    let minv = inverse(&model.mass.iter().flatten().copied().collect::<Vec<_>>(), n);
    let mc = matmul(&minv, &model.total_damping(), n);
    let trace: f64 = (0..n).map(|i| mc[i * n + i]).sum();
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

/// Largest modulus first; ties by real part, then imaginary part (descending).
pub fn sort_multipliers(m: &mut [(f64, f64)]) {
    m.sort_by(|a, b| {
        let (ma, mb) = (a.0.hypot(a.1), b.0.hypot(b.1));
        mb.total_cmp(&ma).then(b.0.total_cmp(&a.0)).then(b.1.total_cmp(&a.1))
    });
}
