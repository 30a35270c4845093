//! The spur-gear pair in harmonic balance.
//!
//! Dimensionless equation (docs/theory.md sections 1.1 and 3.1), period `T = 2 pi nu / Omega`,
//! slow time `tau = w t` with `w = Omega / nu`:
//!
//! ```text
//! w^2 x'' + 2 eps mu w x' + (1 + 2 eps cos(nu tau)) f(x) = f0 - sum_j (j Omega)^2 f_j cos(j nu tau)
//! ```
//!
//! with the dead-zone `f` of half-backlash `b`. The residual is the Galerkin
//! projection `r_i = int_0^{2 pi} phi_i E(tau) dtau` of the equation error `E`.
//! Linear part (`n >= 1`):
//!
//! ```text
//! r_{cos n} += pi (-w^2 n^2 a_n + 2 eps mu w n b_n)     r_{sin n} += pi (-w^2 n^2 b_n - 2 eps mu w n a_n)
//! r_0 -= 2 pi f0                                          r_{cos j nu} += pi (j Omega)^2 f_j
//! ```
//!
//! Nonlinear part, exact: over the contact intervals `I_m` of `x(tau)` with sign `s_m`,
//!
//! ```text
//! r_i += sum_m int_{I_m} w(tau) phi_i (x - s_m b)   = (G a)_i - b p_i
//! J   += G,   G_ij = sum_m int_{I_m} w phi_i phi_j,   p_i = sum_m s_m int_{I_m} w phi_i
//! ```
//!
//! (`w(tau) = 1 + 2 eps cos(nu tau)`; no boundary terms since `f` is continuous).
//! The moments of all intervals are summed first, so one evaluation costs
//! `O(N)` per root plus one `O(N^2)` table fill. The [`Assembly::Aft`]
//! alternative samples `K` points instead.

use crate::system::{HbSystem, SystemError};
use backlash::{Backlash, ContactFinder, ContactInterval};
use fourier::{set_gram_from_weighted, SeriesView, TrigMoments, TWO_PI};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

pub use gearmodel::{resolve_parameter, GearParams, Parameter};

/// How the nonlinear Galerkin terms are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Assembly {
    /// Exact integrals over the contact intervals.
    ClosedForm,
    /// Alternating frequency/time: `samples` uniform points, trapezoidal projection.
    Aft { samples: usize },
}

/// The spur-gear harmonic-balance system for `N` harmonics and subharmonic order `nu`.
///
/// The continuation parameter `lambda` of [`HbSystem::evaluate`] is `Omega` when
/// [`GearHb::parameter`] is [`Parameter::Omega`]; otherwise it is that model
/// parameter and the frequency is [`GearHb::omega`].
#[derive(Debug, Clone)]
pub struct GearHb {
    pub params: GearParams,
    harmonics: usize,
    nu: usize,
    pub assembly: Assembly,
    parameter: Parameter,
    /// Frequency used when the continuation parameter is not `Omega`.
    pub omega: f64,
    // scratch
    finder: ContactFinder,
    intervals: Vec<ContactInterval>,
    m_all: TrigMoments,
    m_sign: TrigMoments,
    gram: Vec<f64>,
    proj: Vec<f64>,
    cw: Vec<f64>,
    sw: Vec<f64>,
    gram_save: Vec<f64>,
    proj_save: Vec<f64>,
    aft_basis: Vec<f64>,
}

impl GearHb {
    /// `harmonics >= 1`, `nu >= 1`, valid parameters.
    pub fn new(params: GearParams, harmonics: usize, nu: usize) -> Result<Self, SystemError> {
        params.validate()?;
        if harmonics == 0 {
            return Err(SystemError::InvalidParameter("harmonics N must be >= 1".into()));
        }
        if nu == 0 {
            return Err(SystemError::InvalidParameter("subharmonic order nu must be >= 1".into()));
        }
        let dim = 2 * harmonics + 1;
        let kmax = 2 * harmonics + nu;
        Ok(GearHb {
            params,
            harmonics,
            nu,
            assembly: Assembly::ClosedForm,
            parameter: Parameter::Omega,
            omega: f64::NAN,
            finder: ContactFinder::default(),
            intervals: Vec::new(),
            m_all: TrigMoments::new(kmax),
            m_sign: TrigMoments::new(kmax),
            gram: vec![0.0; dim * dim],
            proj: vec![0.0; dim],
            cw: vec![0.0; dim],
            sw: vec![0.0; dim],
            gram_save: vec![0.0; dim * dim],
            proj_save: vec![0.0; dim],
            aft_basis: Vec::new(),
        })
    }

    pub fn harmonics(&self) -> usize {
        self.harmonics
    }

    pub fn nu(&self) -> usize {
        self.nu
    }

    pub fn parameter(&self) -> Parameter {
        self.parameter
    }

    /// Continue in `p` at fixed frequency `omega` (ignored for `p = Omega`).
    pub fn set_parameter(&mut self, p: Parameter, omega: f64) {
        self.parameter = p;
        self.omega = omega;
    }

    /// Select closed-form or AFT assembly.
    pub fn with_assembly(mut self, assembly: Assembly) -> Self {
        self.assembly = assembly;
        self
    }

    /// The contact intervals found at the last evaluation.
    pub fn last_intervals(&self) -> &[ContactInterval] {
        &self.intervals
    }

    /// The contact intervals of `x` against `±b` into `out`, by this system's
    /// finder: its roots are tracked from those of the last evaluation.
    pub(crate) fn contact_intervals_into(
        &mut self,
        x: SeriesView<'_>,
        b: f64,
        out: &mut Vec<ContactInterval>,
    ) -> Result<(), backlash::BacklashError> {
        self.finder.find_into(x, b, out)
    }

    /// Fills `self.gram` (G, without the linear part) and `self.proj` (p) for `a`.
    fn nonlinear_closed_form(&mut self, a: &[f64], eps: f64, b: f64) -> Result<(), SystemError> {
        let n = self.harmonics;
        let dim = 2 * n + 1;
        let x = SeriesView::new(a).map_err(|e| SystemError::NonFinite(e.to_string()))?;
        self.finder.find_into(x, b, &mut self.intervals).map_err(|e| SystemError::InvalidParameter(e.to_string()))?;
        contact_moments(&self.intervals, &mut self.m_all, &mut self.m_sign);
        self.proj.iter_mut().for_each(|v| *v = 0.0);
        self.m_all.weighted_into(eps, self.nu, dim, &mut self.cw, &mut self.sw);
        set_gram_from_weighted(&self.cw, &self.sw, n, 1.0, &mut self.gram, dim);
        self.m_sign.add_weighted_projection(eps, self.nu, n, 1.0, &mut self.proj);
        Ok(())
    }

    /// AFT: `G = (2 pi / K) sum_k w_k H_k phi(tau_k) phi(tau_k)^T`, `p = (2 pi / K) sum_k w_k s_k phi(tau_k)`.
    fn nonlinear_aft(&mut self, a: &[f64], eps: f64, b: f64, k: usize) {
        let n = self.harmonics;
        let dim = 2 * n + 1;
        if self.aft_basis.len() != k * dim {
            self.aft_basis.resize(k * dim, 0.0);
            for s in 0..k {
                let t = TWO_PI * s as f64 / k as f64;
                let row = &mut self.aft_basis[s * dim..(s + 1) * dim];
                row[0] = 1.0;
                for h in 1..=n {
                    let (sn, cs) = (h as f64 * t).sin_cos();
                    row[h] = cs;
                    row[n + h] = sn;
                }
            }
        }
        self.gram.iter_mut().for_each(|v| *v = 0.0);
        self.proj.iter_mut().for_each(|v| *v = 0.0);
        let law = Backlash::new(b).expect("validated backlash");
        let q = TWO_PI / k as f64;
        for s in 0..k {
            let row = &self.aft_basis[s * dim..(s + 1) * dim];
            let x: f64 = row.iter().zip(a).map(|(p, c)| p * c).sum();
            let st = law.state(x);
            if !st.in_contact() {
                continue;
            }
            let t = TWO_PI * s as f64 / k as f64;
            let wq = q * (1.0 + 2.0 * eps * (self.nu as f64 * t).cos());
            let sgn = st.sign();
            for j in 0..dim {
                let f = wq * row[j];
                self.proj[j] += sgn * f;
                let col = &mut self.gram[j * dim..(j + 1) * dim];
                for (c, p) in col.iter_mut().zip(row) {
                    *c += f * p;
                }
            }
        }
    }
}

/// The moments `int (cos k tau, sin k tau)` over the contact intervals into
/// `all` (weight 1) and `sign` (weight `+1` in drive, `-1` in back contact),
/// both cleared first.
pub(crate) fn contact_moments(intervals: &[ContactInterval], all: &mut TrigMoments, sign: &mut TrigMoments) {
    all.clear();
    sign.clear();
    for iv in intervals {
        let s = iv.state.sign();
        if s != 0.0 {
            all.add_interval_to_both(sign, iv.start, iv.end, 1.0, s);
        }
    }
}

impl HbSystem for GearHb {
    fn dim(&self) -> usize {
        2 * self.harmonics + 1
    }

    /// The contact finder's certificates are dropped at every accepted point:
    /// the next step starts from the certified finder, as a run resumed from
    /// that point does, so resumed and uninterrupted curves agree bit for bit
    /// (a tracked root and a certified one may differ in the last ulp).
    fn accept(&mut self, _a: &[f64], _lambda: f64) {
        self.finder.forget();
    }

    fn evaluate(
        &mut self,
        a: &[f64],
        lambda: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), SystemError> {
        let n = self.harmonics;
        let dim = 2 * n + 1;
        if a.len() != dim {
            return Err(SystemError::Dimension { got: a.len(), want: dim });
        }
        if !lambda.is_finite() || a.iter().any(|v| !v.is_finite()) {
            return Err(SystemError::NonFinite(format!("lambda = {lambda} or a coefficient")));
        }
        // the continuation value is written into the parameters in place: no
        // allocation per evaluation
        let omega = if self.parameter == Parameter::Omega {
            lambda
        } else {
            self.params.set(self.parameter, lambda);
            self.params.validate()?;
            self.omega
        };
        if !(omega > 0.0) {
            return Err(SystemError::InvalidParameter(format!("omega = {omega}: must be > 0")));
        }
        let nu = self.nu;
        let w = omega / nu as f64;
        let (eps, mu, f0, b) = (self.params.eps, self.params.mu, self.params.f0, self.params.backlash);
        let c = 2.0 * eps * mu;
        match self.assembly {
            Assembly::ClosedForm => self.nonlinear_closed_form(a, eps, b)?,
            Assembly::Aft { samples } => self.nonlinear_aft(a, eps, b, samples.max(2 * dim)),
        }
        // r = G a - b p + linear + forcing
        // G is symmetric (exactly in closed form, to rounding by AFT): its
        // column i is read as the contiguous row i
        crate::dense::row_dots(&self.gram, a, r);
        for (ri, pi) in r.iter_mut().zip(&self.proj) {
            *ri -= b * pi;
        }
        r[0] -= TWO_PI * f0;
        for k in 1..=n {
            let kf = k as f64;
            let (ak, bk) = (a[k], a[n + k]);
            r[k] += PI * (-w * w * kf * kf * ak + c * w * kf * bk);
            r[n + k] += PI * (-w * w * kf * kf * bk - c * w * kf * ak);
        }
        for (j, fj) in self.params.ste.iter().enumerate() {
            let h = (j + 1) * nu;
            if h <= n {
                let jo = (j + 1) as f64 * omega;
                r[h] += PI * jo * jo * fj;
            }
        }
        if let Some(jac) = jac {
            jac.copy_from_slice(&self.gram);
            for k in 1..=n {
                let kf = k as f64;
                let (ck, sk) = (k, n + k);
                jac[ck * dim + ck] -= PI * w * w * kf * kf;
                jac[sk * dim + ck] += PI * c * w * kf;
                jac[sk * dim + sk] -= PI * w * w * kf * kf;
                jac[ck * dim + sk] -= PI * c * w * kf;
            }
        }
        if let Some(d) = dr_dl {
            d.iter_mut().for_each(|v| *v = 0.0);
            match self.parameter {
                Parameter::Omega => {
                    let dw = 1.0 / nu as f64;
                    for k in 1..=n {
                        let kf = k as f64;
                        let (ak, bk) = (a[k], a[n + k]);
                        d[k] = PI * dw * (-2.0 * w * kf * kf * ak + c * kf * bk);
                        d[n + k] = PI * dw * (-2.0 * w * kf * kf * bk - c * kf * ak);
                    }
                    for (j, fj) in self.params.ste.iter().enumerate() {
                        let h = (j + 1) * nu;
                        if h <= n {
                            let jj = (j + 1) as f64;
                            d[h] += PI * 2.0 * jj * jj * omega * fj;
                        }
                    }
                }
                Parameter::Mu => {
                    let dc = 2.0 * eps;
                    for k in 1..=n {
                        let kf = k as f64;
                        d[k] = PI * dc * w * kf * a[n + k];
                        d[n + k] = -PI * dc * w * kf * a[k];
                    }
                }
                Parameter::F0 => d[0] = -TWO_PI,
                Parameter::Backlash => {
                    for (di, pi) in d.iter_mut().zip(&self.proj) {
                        *di = -pi;
                    }
                }
                Parameter::Ste(j) => {
                    let h = j * nu;
                    if h <= n {
                        let jo = j as f64 * omega;
                        d[h] = PI * jo * jo;
                    }
                }
                Parameter::Eps => {
                    // linear in eps: d/deps of the parametric terms = (G(1) - G(0)) a - b (p(1) - p(0)),
                    // plus the damping 2 mu.
                    self.gram_save.copy_from_slice(&self.gram);
                    self.proj_save.copy_from_slice(&self.proj);
                    match self.assembly {
                        Assembly::ClosedForm => self.nonlinear_closed_form(a, eps + 1.0, b)?,
                        Assembly::Aft { samples } => self.nonlinear_aft(a, eps + 1.0, b, samples.max(2 * dim)),
                    }
                    for (i, di) in d.iter_mut().enumerate() {
                        let dot: f64 =
                            (0..dim).map(|j| (self.gram[i * dim + j] - self.gram_save[i * dim + j]) * a[j]).sum();
                        *di = dot - b * (self.proj[i] - self.proj_save[i]);
                    }
                    let dc = 2.0 * mu;
                    for k in 1..=n {
                        let kf = k as f64;
                        d[k] += PI * dc * w * kf * a[n + k];
                        d[n + k] -= PI * dc * w * kf * a[k];
                    }
                    self.gram.copy_from_slice(&self.gram_save);
                    self.proj.copy_from_slice(&self.proj_save);
                }
            }
        }
        Ok(())
    }
}
