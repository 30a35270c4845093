//! The ODE of the generic model [`gearmodel::Model`] for any number `n` of
//! coordinates, in first-order form with the state `y = (q, q')` of dimension
//! `2n` and slow time `tau = Omega t`:
//!
//! ```text
//! M q'' = F(tau) - C q' - K q - sum_e w_e [ g_e(tau) f_{b_e}(u_e) + c_e u_e' ]
//! u_e   = w_e^T q  - s_e(tau)
//! u_e'  = w_e^T q' - Omega ds_e/dtau
//! ```
//!
//! (`g_e` the element stiffness with its harmonics, `s_e` its STE, `f_b` the
//! dead zone of half-gap `b`; `f(u) = u` without a gap). `M^-1` is formed once.
//! Optionally the variational equation `Phi' = A(t) Phi`,
//!
//! ```text
//! A = [[0, I], [-M^-1 (K + sum_e g_e(tau) H_e w_e w_e^T), -M^-1 C_total]],
//! C_total = C + sum_e c_e w_e w_e^T,   H_e = 1 in contact, 0 separated,
//! ```
//!
//! is appended column by column (`2n x 2n`, column `j` at `2n + 2n j`).
//! The field is only piecewise smooth; [`ModelOde::piece`] locks every
//! element to one contact law so an integrator that stops at the surfaces
//! `u_e = ±b_e` and switches that element's law sees a smooth field on every
//! step. Elements without a gap are always in contact.

use crate::dopri::OdeSystem;
use backlash::ContactState;
use gearmodel::{Element, Model, ModelError, Phasors};
use thiserror::Error;

/// A model the ODE cannot be built from.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelOdeError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("omega = {0}: must be finite and > 0")]
    Omega(f64),
    #[error("the mass matrix is singular to working precision")]
    SingularMass,
    #[error("state has {got} entries, the system needs {want}")]
    StateLength { got: usize, want: usize },
}

/// The generic model's ODE at mesh frequency `omega`.
#[derive(Debug, Clone)]
pub struct ModelOde {
    model: Model,
    omega: f64,
    /// `Some(states)`: every element uses that contact law regardless of `u_e`
    /// (event-restart mode; entries of gap-free elements are ignored);
    /// `None`: the true piecewise law.
    pub piece: Option<Vec<ContactState>>,
    /// Integrate the `2n x 2n` variational equation as well (dimension `2n + 4n^2`).
    pub variational: bool,
    /// Without `variational`: integrate this many tangent vectors `Y' = A(t) Y`
    /// after the state (dimension `2n + 2n k`, vector `j` at `2n + 2n j`), for
    /// Lyapunov exponents ([`crate::lyapunov`]).
    pub tangents: usize,
    n: usize,
    /// `M^-1`, `C_total`, `K`, row-major `n x n`.
    minv: Vec<f64>,
    c_total: Vec<f64>,
    k: Vec<f64>,
    /// Scratch: the force balance (length `n`) and the contact stiffness (`n x n`).
    rhs_buf: Vec<f64>,
    k_eff: Vec<f64>,
    tmp: Vec<f64>,
    /// Stiffness, STE and forcing at one time from one trigonometric table.
    phasors: Phasors,
}

/// `A^-1` of a row-major `n x n` matrix, column by column.
fn inverse(a: &[Vec<f64>]) -> Option<Vec<f64>> {
    let n = a.len();
    let col_major: Vec<f64> = (0..n * n).map(|k| a[k % n][k / n]).collect();
    let mut inv = vec![0.0; n * n];
    for j in 0..n {
        let e: Vec<f64> = (0..n).map(|i| f64::from(u8::from(i == j))).collect();
        let x = crate::linalg::solve(&col_major, &e, n)?;
        for i in 0..n {
            inv[i * n + j] = x[i];
        }
    }
    Some(inv)
}

impl ModelOde {
    /// Validate `model` and precompute `M^-1` and `C_total`.
    pub fn new(model: Model, omega: f64) -> Result<Self, ModelOdeError> {
        if !(omega.is_finite() && omega > 0.0) {
            return Err(ModelOdeError::Omega(omega));
        }
        let model = model.validated()?;
        let n = model.dof();
        let minv = inverse(&model.mass).ok_or(ModelOdeError::SingularMass)?;
        let c_total = model.total_damping();
        let k = model.stiffness.iter().flatten().copied().collect();
        Ok(ModelOde {
            omega,
            piece: None,
            variational: false,
            tangents: 0,
            n,
            minv,
            c_total,
            k,
            rhs_buf: vec![0.0; n],
            k_eff: vec![0.0; n * n],
            tmp: vec![0.0; n],
            phasors: Phasors::new(&model),
            model,
        })
    }

    pub fn model(&self) -> &Model {
        &self.model
    }
    pub fn omega(&self) -> f64 {
        self.omega
    }
    /// Number of coordinates `n`.
    pub fn dof(&self) -> usize {
        self.n
    }
    /// Number of tangent columns integrated after the state: `2n` with
    /// `variational`, else `tangents`.
    pub fn tangent_columns(&self) -> usize {
        if self.variational {
            2 * self.n
        } else {
            self.tangents
        }
    }
    /// `C_total`, row-major.
    pub fn total_damping(&self) -> &[f64] {
        &self.c_total
    }

    /// `trace(M^-1 C_total)`: Liouville's `det Phi(T) = exp(-trace T)`.
    pub fn damping_trace(&self) -> f64 {
        let n = self.n;
        (0..n).map(|i| (0..n).map(|j| self.minv[i * n + j] * self.c_total[j * n + i]).sum::<f64>()).sum()
    }

    /// `(u_e, u_e')` of element `e` at time `t` and state `y = (q, q', ...)`.
    #[inline]
    pub fn deflection(&self, e: usize, t: f64, y: &[f64]) -> (f64, f64) {
        element_deflection(&self.model.elements[e], self.omega, t, y, self.n)
    }

    /// The field at `(t, y)` for any number `n` of coordinates into `dy`:
    ///
    /// ```text
    /// r  = F(tau) - C_total q' - K q - sum_e w_e [g_e f(u_e) - c_e Omega ds_e],
    /// dy = (q', M^-1 r),   and for every tangent column (p, p'):
    /// dp = (p', -M^-1 ((K + sum_e g_e H_e w_e w_e^T) p + C_total p')),
    /// ```
    ///
    /// `H_e = df/du` of the element's law. The [`OdeSystem::rhs`] of more than
    /// four coordinates; public for the test that compares it with the
    /// unrolled builds of fewer ([`ModelOde::rhs_fixed`]).
    #[doc(hidden)]
    pub fn rhs_any(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let (n, omega, cols) = (self.n, self.omega, self.tangent_columns());
        let (q, v) = (&y[..n], &y[n..2 * n]);
        self.phasors.set(omega * t);
        let r = &mut self.rhs_buf[..n];
        self.phasors.forcing(omega, r);
        let (c, k, k_eff) = (&self.c_total[..n * n], &self.k[..n * n], &mut self.k_eff[..n * n]);
        for (i, ri) in r.iter_mut().enumerate() {
            *ri -= (0..n).map(|j| c[i * n + j] * v[j] + k[i * n + j] * q[j]).sum::<f64>();
        }
        if cols > 0 {
            k_eff.copy_from_slice(k);
        }
        for (e, el) in self.model.elements.iter().enumerate() {
            let (s, ds) = self.phasors.ste(el);
            let w = &el.direction[..n];
            let u = w.iter().zip(q).map(|(w, x)| w * x).sum::<f64>() - s;
            let g = self.phasors.stiffness(e, el);
            let (f, h) = law(self.piece.as_deref(), e, el, u);
            let load = g * f - el.damping * omega * ds;
            r.iter_mut().zip(w).for_each(|(ri, w)| *ri -= w * load);
            if cols > 0 && h != 0.0 {
                for i in 0..n {
                    for j in 0..n {
                        k_eff[i * n + j] += g * h * w[i] * w[j];
                    }
                }
            }
        }
        let minv = &self.minv[..n * n];
        let times_minv = |x: &[f64], i: usize| (0..n).map(|j| minv[i * n + j] * x[j]).sum::<f64>();
        dy[..n].copy_from_slice(v);
        for i in 0..n {
            dy[n + i] = times_minv(r, i);
        }
        // column `j` of the tangents at `2n + 2n j`, in chunks of `2n`
        let tmp = &mut self.tmp[..n];
        let columns = y[2 * n..].chunks_exact(2 * n).zip(dy[2 * n..].chunks_exact_mut(2 * n));
        for (yc, dc) in columns.take(cols) {
            let (p, pv) = (&yc[..n], &yc[n..]);
            for (i, ti) in tmp.iter_mut().enumerate() {
                *ti = -(0..n).map(|j| k_eff[i * n + j] * p[j] + c[i * n + j] * pv[j]).sum::<f64>();
            }
            dc[..n].copy_from_slice(pv);
            for i in 0..n {
                dc[n + i] = times_minv(tmp, i);
            }
        }
    }

    /// The field for `N = n` coordinates known at compile time: the
    /// expressions of [`ModelOde::rhs_any`] in the same order (so bit for bit
    /// the same field), the state and force in registers and every loop over
    /// the coordinates unrolled. The sweeps, bifurcation diagrams, basins and
    /// Lyapunov spectra of the models of one to four coordinates integrate
    /// this field.
    #[inline(always)]
    fn rhs_fixed<const N: usize>(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let (omega, cols) = (self.omega, self.tangent_columns());
        let q: [f64; N] = std::array::from_fn(|i| y[i]);
        let v: [f64; N] = std::array::from_fn(|i| y[N + i]);
        self.phasors.set(omega * t);
        let mut r = [0.0; N];
        self.phasors.forcing(omega, &mut r);
        let (c, k, k_eff) = (&self.c_total[..N * N], &self.k[..N * N], &mut self.k_eff[..N * N]);
        for (i, ri) in r.iter_mut().enumerate() {
            *ri -= (0..N).map(|j| c[i * N + j] * v[j] + k[i * N + j] * q[j]).sum::<f64>();
        }
        if cols > 0 {
            k_eff.copy_from_slice(k);
        }
        for (e, el) in self.model.elements.iter().enumerate() {
            let (s, ds) = self.phasors.ste(el);
            let w: [f64; N] = std::array::from_fn(|i| el.direction[i]);
            let u = w.iter().zip(&q).map(|(w, x)| w * x).sum::<f64>() - s;
            let g = self.phasors.stiffness(e, el);
            let (f, h) = law(self.piece.as_deref(), e, el, u);
            let load = g * f - el.damping * omega * ds;
            r.iter_mut().zip(&w).for_each(|(ri, w)| *ri -= w * load);
            if cols > 0 && h != 0.0 {
                for i in 0..N {
                    for j in 0..N {
                        k_eff[i * N + j] += g * h * w[i] * w[j];
                    }
                }
            }
        }
        let minv = &self.minv[..N * N];
        let times_minv = |x: &[f64; N], i: usize| (0..N).map(|j| minv[i * N + j] * x[j]).sum::<f64>();
        for i in 0..N {
            dy[i] = v[i];
            dy[N + i] = times_minv(&r, i);
        }
        // column `j` of the tangents at `2N + 2N j`, in chunks of `2N`
        let columns = y[2 * N..].chunks_exact(2 * N).zip(dy[2 * N..].chunks_exact_mut(2 * N));
        for (yc, dc) in columns.take(cols) {
            let (p, pv): ([f64; N], [f64; N]) = (std::array::from_fn(|i| yc[i]), std::array::from_fn(|i| yc[N + i]));
            let tmp: [f64; N] =
                std::array::from_fn(|i| -(0..N).map(|j| k_eff[i * N + j] * p[j] + c[i * N + j] * pv[j]).sum::<f64>());
            for i in 0..N {
                dc[i] = pv[i];
                dc[N + i] = times_minv(&tmp, i);
            }
        }
    }
}

/// `(f, df/du)` of element `e` at deflection `u`: under `piece`'s law for
/// it where given ([`ModelOde::piece`]), else the piecewise law.
#[inline]
fn law(piece: Option<&[ContactState]>, e: usize, el: &Element, u: f64) -> (f64, f64) {
    if !el.has_gap() {
        return (u, 1.0);
    }
    let b = el.gap;
    let state = match piece {
        Some(p) => p[e],
        None => contact_state(u, b),
    };
    match state {
        ContactState::Drive => (u - b, 1.0),
        ContactState::Back => (u + b, 1.0),
        ContactState::Separated => (0.0, 0.0),
    }
}

/// The contact state of a deflection `u` for half-gap `b`.
#[inline]
pub fn contact_state(u: f64, b: f64) -> ContactState {
    if u > b {
        ContactState::Drive
    } else if u < -b {
        ContactState::Back
    } else {
        ContactState::Separated
    }
}

/// `(u_e, u_e')` of element `el` in a model of `n` coordinates.
#[inline]
pub fn element_deflection(el: &Element, omega: f64, t: f64, y: &[f64], n: usize) -> (f64, f64) {
    let (s, ds) = el.ste_at(omega * t);
    let w = &el.direction;
    let u = w.iter().zip(&y[..n]).map(|(w, x)| w * x).sum::<f64>() - s;
    let du = w.iter().zip(&y[n..2 * n]).map(|(w, v)| w * v).sum::<f64>() - omega * ds;
    (u, du)
}

/// `(q, q')` followed by the identity `2n x 2n`, column by column.
pub fn with_identity(y0: &[f64]) -> Vec<f64> {
    let d = y0.len();
    let mut y = Vec::with_capacity(d + d * d);
    y.extend_from_slice(y0);
    y.extend((0..d * d).map(|k| f64::from(u8::from(k % (d + 1) == 0))));
    y
}

impl OdeSystem for ModelOde {
    fn dim(&self) -> usize {
        let d = 2 * self.n;
        d + d * self.tangent_columns()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        match self.n {
            1 => self.rhs_fixed::<1>(t, y, dy),
            2 => self.rhs_fixed::<2>(t, y, dy),
            3 => self.rhs_fixed::<3>(t, y, dy),
            4 => self.rhs_fixed::<4>(t, y, dy),
            _ => self.rhs_any(t, y, dy),
        }
    }
}
