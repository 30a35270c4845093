//! Harmonic balance of the generic model (docs/theory.md section 7) in `n`
//! coordinates and any number of elements.
//!
//! Slow time `tau_s = w t`, `w = Omega / nu`, every coordinate a series of `N`
//! harmonics; the unknowns are stacked coordinate by coordinate,
//! `a = [q_0 (2N+1 coefficients), q_1, ...]`, `dim = n (2N + 1)`. The residual
//! is the Galerkin projection of the equation error onto `phi_p` for every
//! coordinate `i`:
//!
//! ```text
//! r_i = sum_l [ M_il w^2 (q_l'')_p + C_il w (q_l')_p + K_il (q_l)_p ]           linear part
//!     + sum_e w_{e,i} [ c_e w (u_e')_p + (G_e u_e)_p - b_e (P_e)_p ]          elements
//!     - (F_i)_p                                                               forcing
//! ```
//!
//! with `u_e = w_e^T q - s_e` (its coefficients are a linear map of `a`), the
//! element Gram table `G_e[p, q] = sum_m int_{I_m} g_e phi_p phi_q` and
//! projection `P_e[p] = sum_m s_m int_{I_m} g_e phi_p` over the contact
//! intervals `I_m` of `|u_e| > b_e` (sign `s_m`), in closed form from the
//! interval moments and the weight `g_e` with its harmonics and phases
//! ([`fourier::TrigMoments::general_weighted_into`]). An element without a gap
//! is in contact all period and needs no roots. The Jacobian is the linear
//! part plus `sum_e w_e w_e^T (x) G_e`. `dr/dlambda` is analytic for `omega`,
//! loads, forcing entries, gaps and the spur pair's `f0`, `backlash`, `f_j`;
//! for the other parameters (matrix entries, element stiffness, damping,
//! stiffness harmonics, STE, `mu`, `eps`) it is a central difference quotient
//! of the residual (step `1e-6 max(1, |lambda|)`).

use crate::gear::Assembly;
use crate::system::{HbSystem, SystemError};
use backlash::roots::TrackingStats;
use backlash::{ContactFinder, ContactInterval, ContactState};
use fourier::{add_projection_from_weighted, set_gram_from_weighted, SeriesView, TrigMoments, WeightTerm, TWO_PI};
use gearmodel::{ElementField, Model, ModelParam, SpurAlias};
use std::f64::consts::PI;
use std::sync::atomic::{AtomicU64, Ordering};

/// Scratch and results of one element.
#[derive(Debug, Clone)]
pub struct ElementState {
    finder: ContactFinder,
    /// Contact intervals of `u_e` at the last evaluation (one full-period
    /// interval for an element without a gap).
    pub intervals: Vec<ContactInterval>,
    m_all: TrigMoments,
    m_sign: TrigMoments,
    terms: Vec<WeightTerm>,
    /// Slow-time coefficients of `s_e`.
    ste: Vec<f64>,
    /// Coefficients of `u_e` at the last evaluation.
    pub deflection: Vec<f64>,
    gram: Vec<f64>,
    proj: Vec<f64>,
    y: Vec<f64>,
}

impl ElementState {
    /// `u_e = w_e^T q - s_e` from the stacked coefficients `a` of `n` coordinates.
    fn deflection_from(&mut self, e: &gearmodel::Element, a: &[f64], n: usize) {
        let d1 = self.deflection.len();
        self.deflection.iter_mut().zip(&self.ste).for_each(|(u, s)| *u = -s);
        for l in 0..n {
            let wl = e.direction[l];
            if wl != 0.0 {
                for (u, al) in self.deflection.iter_mut().zip(&a[l * d1..(l + 1) * d1]) {
                    *u += wl * al;
                }
            }
        }
    }
}

/// The generic harmonic-balance system for `N` harmonics and subharmonic order `nu`.
#[derive(Debug, Clone)]
pub struct ModelHb {
    model: Model,
    harmonics: usize,
    nu: usize,
    pub assembly: Assembly,
    parameter: ModelParam,
    /// Frequency used when the continuation parameter is not `omega`.
    pub omega: f64,
    mass: Vec<f64>,
    damping: Vec<f64>,
    stiffness: Vec<f64>,
    elements: Vec<ElementState>,
    cw: Vec<f64>,
    sw: Vec<f64>,
    r_fd: Vec<f64>,
    /// The continuation value last written into the model (`None`: not yet).
    applied: Option<f64>,
    /// Counts the writes into the model ([`ModelHb::model_version`]).
    model_version: u64,
    /// The coefficients and assembly the element states belong to (`None`:
    /// stale): an evaluation at the same point reuses them.
    elements_at: Option<ElementsAt>,
}

/// The point the element states belong to, and how much of them.
#[derive(Debug, Clone)]
struct ElementsAt {
    a: Vec<f64>,
    assembly: Assembly,
    /// Deflections and contact intervals only ([`ModelHb::contacts_at`]), or
    /// everything an evaluation needs.
    contacts_only: bool,
}

/// Evaluations with a Jacobian by any [`ModelHb`] in this process (each is
/// followed by one LU solve in the Newton and continuation drivers): a
/// diagnostic for benchmarks that state the linear-algebra cost per point.
pub static JACOBIAN_EVALUATIONS: AtomicU64 = AtomicU64::new(0);

/// Root-finder calls (one per element and level) by any [`ModelHb`] in this
/// process answered by tracking, and by the certified finder: a diagnostic.
pub static ROOTS_TRACKED: AtomicU64 = AtomicU64::new(0);
pub static ROOTS_CERTIFIED: AtomicU64 = AtomicU64::new(0);

fn element_terms(e: &gearmodel::Element, nu: usize) -> Vec<WeightTerm> {
    e.stiffness_harmonics.iter().map(|h| WeightTerm::new(h.harmonic * nu, h.eps, h.phase)).collect()
}

impl ModelHb {
    /// `harmonics >= 1`, `nu >= 1`, a model that passes [`Model::validated`];
    /// every STE harmonic `h` of an element needs `h nu <= N`.
    pub fn new(model: Model, harmonics: usize, nu: usize) -> Result<Self, SystemError> {
        let model = model.validated()?;
        if harmonics == 0 {
            return Err(SystemError::InvalidParameter("harmonics N must be >= 1".into()));
        }
        if nu == 0 {
            return Err(SystemError::InvalidParameter("subharmonic order nu must be >= 1".into()));
        }
        let d1 = 2 * harmonics + 1;
        let mut elements = Vec::with_capacity(model.elements.len());
        for e in &model.elements {
            if let Some(h) = e.ste.iter().find(|h| h.harmonic * nu > harmonics) {
                return Err(SystemError::InvalidParameter(format!(
                    "element {}: STE harmonic {} needs N >= {} harmonics",
                    e.name,
                    h.harmonic,
                    h.harmonic * nu
                )));
            }
            let terms = element_terms(e, nu);
            let mmax = terms.iter().map(|t| t.m).max().unwrap_or(0);
            elements.push(ElementState {
                finder: ContactFinder::default(),
                intervals: Vec::new(),
                m_all: TrigMoments::new(2 * harmonics + mmax),
                m_sign: TrigMoments::new(2 * harmonics + mmax),
                terms,
                ste: vec![0.0; d1],
                deflection: vec![0.0; d1],
                gram: vec![0.0; d1 * d1],
                proj: vec![0.0; d1],
                y: vec![0.0; d1],
            });
        }
        let n = model.dof();
        let mut sys = ModelHb {
            model,
            harmonics,
            nu,
            assembly: Assembly::ClosedForm,
            parameter: ModelParam::Omega,
            omega: f64::NAN,
            mass: vec![0.0; n * n],
            damping: vec![0.0; n * n],
            stiffness: vec![0.0; n * n],
            elements,
            cw: vec![0.0; d1],
            sw: vec![0.0; d1],
            r_fd: vec![0.0; n * d1],
            applied: None,
            model_version: 0,
            elements_at: None,
        };
        sys.refresh();
        Ok(sys)
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn harmonics(&self) -> usize {
        self.harmonics
    }

    pub fn nu(&self) -> usize {
        self.nu
    }

    pub fn dof(&self) -> usize {
        self.model.dof()
    }

    pub fn parameter(&self) -> ModelParam {
        self.parameter
    }

    /// Changes whenever a continuation value is written into the model, so
    /// what was computed from its matrices at one version holds while it stays.
    pub fn model_version(&self) -> u64 {
        self.model_version
    }

    /// Continue in `p` at fixed frequency `omega` (ignored for `p = omega`).
    pub fn set_parameter(&mut self, p: ModelParam, omega: f64) {
        self.parameter = p;
        self.omega = omega;
        self.applied = None;
    }

    pub fn with_assembly(mut self, assembly: Assembly) -> Self {
        self.assembly = assembly;
        self
    }

    /// Root-finder calls of all elements so far: answered by tracking, or by the certified finder.
    pub fn root_tracking_stats(&self) -> TrackingStats {
        self.elements.iter().fold(TrackingStats::default(), |acc, e| {
            let s = e.finder.stats();
            TrackingStats { tracked: acc.tracked + s.tracked, certified: acc.certified + s.certified }
        })
    }

    /// Per-element results of the last evaluation.
    pub fn element_states(&self) -> &[ElementState] {
        &self.elements
    }

    /// Recompute the flattened matrices, weight terms and STE coefficients from the model.
    fn refresh(&mut self) {
        self.elements_at = None;
        let n = self.model.dof();
        let ct = self.model.total_damping();
        for i in 0..n {
            for j in 0..n {
                self.mass[i * n + j] = self.model.mass[i][j];
                self.stiffness[i * n + j] = self.model.stiffness[i][j];
            }
        }
        self.damping.copy_from_slice(&ct);
        let (nh, nu) = (self.harmonics, self.nu);
        for (st, e) in self.elements.iter_mut().zip(&self.model.elements) {
            st.terms.clear();
            st.terms.extend(e.stiffness_harmonics.iter().map(|h| WeightTerm::new(h.harmonic * nu, h.eps, h.phase)));
            let mmax = st.terms.iter().map(|t| t.m).max().unwrap_or(0);
            if st.m_all.kmax() < 2 * nh + mmax {
                st.m_all = TrigMoments::new(2 * nh + mmax);
                st.m_sign = TrigMoments::new(2 * nh + mmax);
            }
            st.ste.iter_mut().for_each(|v| *v = 0.0);
            for h in &e.ste {
                let k = h.harmonic * nu;
                if k <= nh {
                    st.ste[k] += h.cos;
                    st.ste[nh + k] += h.sin;
                }
            }
        }
    }

    /// Frequency at continuation value `lambda` (writes a model parameter in place).
    fn apply_lambda(&mut self, lambda: f64) -> Result<f64, SystemError> {
        if self.parameter == ModelParam::Omega {
            return Ok(lambda);
        }
        if self.applied != Some(lambda) {
            self.applied = None;
            self.model_version += 1;
            self.model.set(self.parameter, lambda);
            self.model.check_value(self.parameter)?;
            self.refresh();
            self.applied = Some(lambda);
        }
        Ok(self.omega)
    }

    /// Per element: `u_e`, contact intervals, `G_e`, `P_e`, `y_e = G_e u_e - b_e P_e`
    /// (kept from the last call at the same `a`: they do not depend on `omega`;
    /// after [`ModelHb::contacts_at`] there, the contact intervals are).
    fn elements_nonlinear(&mut self, a: &[f64]) -> Result<(), SystemError> {
        let known = self.states_at(a);
        if known == Some(false) {
            return Ok(());
        }
        let contacts_known = known == Some(true);
        let at = self.elements_at.take();
        self.compute_elements(a, contacts_known)?;
        self.elements_at = Some(self.elements_record(at, a, false));
        Ok(())
    }

    /// Whether the element states belong to `a` and the current assembly:
    /// `Some(contacts_only)`, `None` when they do not.
    fn states_at(&self, a: &[f64]) -> Option<bool> {
        self.elements_at.as_ref().filter(|at| at.a == a && at.assembly == self.assembly).map(|at| at.contacts_only)
    }

    /// The record of states at `a` (reusing the buffer of `old`).
    fn elements_record(&self, old: Option<ElementsAt>, a: &[f64], contacts_only: bool) -> ElementsAt {
        let mut v = old.map_or_else(Vec::new, |at| at.a);
        v.clear();
        v.extend_from_slice(a);
        ElementsAt { a: v, assembly: self.assembly, contacts_only }
    }

    /// The element states at `a`; with `contacts_known` the deflections and
    /// contact intervals are already those of `a`.
    fn compute_elements(&mut self, a: &[f64], contacts_known: bool) -> Result<(), SystemError> {
        let nh = self.harmonics;
        let n = self.model.dof();
        for (st, e) in self.elements.iter_mut().zip(&self.model.elements) {
            if !contacts_known {
                st.deflection_from(e, a, n);
            }
            match self.assembly {
                Assembly::ClosedForm => {
                    if !contacts_known {
                        find_contacts(st, e)?;
                    }
                    closed_form(st, e, nh, &mut self.cw, &mut self.sw);
                }
                Assembly::Aft { samples } => aft(st, e, nh, self.nu, samples.max(2 * (2 * nh + 1))),
            }
            // G_e is symmetric (exactly in closed form, to rounding by AFT):
            // its column p is read as the contiguous row p
            crate::dense::row_dots(&st.gram, &st.deflection, &mut st.y);
            for (y, p) in st.y.iter_mut().zip(&st.proj) {
                *y -= e.gap * p;
            }
        }
        Ok(())
    }

    /// Per element: `u_e` and its contact intervals at `(a, lambda)`, what a
    /// branch monitor reads in [`ModelHb::element_states`], without the Gram
    /// tables, projections and residual of an evaluation (an evaluation at
    /// `a` after it adds them to these intervals). The roots are found as
    /// [`HbSystem::evaluate`] finds them, tracked from the same certificates,
    /// which they then replace: the evaluations after it are those after an
    /// evaluation at `a`. Refuses what an evaluation refuses.
    pub fn contacts_at(&mut self, a: &[f64], lambda: f64) -> Result<(), SystemError> {
        self.checked_omega(a, lambda)?;
        if self.states_at(a).is_some() {
            return Ok(());
        }
        let at = self.elements_at.take();
        let n = self.model.dof();
        for (st, e) in self.elements.iter_mut().zip(&self.model.elements) {
            st.deflection_from(e, a, n);
            match self.assembly {
                Assembly::ClosedForm => find_contacts(st, e)?,
                Assembly::Aft { .. } => st.intervals.clear(),
            }
        }
        self.elements_at = Some(self.elements_record(at, a, true));
        Ok(())
    }

    /// The frequency at `lambda` (the model set to it) after the checks of an evaluation at `a`.
    fn checked_omega(&mut self, a: &[f64], lambda: f64) -> Result<f64, SystemError> {
        let dim = self.dim();
        if a.len() != dim {
            return Err(SystemError::Dimension { got: a.len(), want: dim });
        }
        if !lambda.is_finite() || a.iter().any(|v| !v.is_finite()) {
            return Err(SystemError::NonFinite(format!("lambda = {lambda} or a coefficient")));
        }
        let omega = self.apply_lambda(lambda)?;
        if !(omega > 0.0) {
            return Err(SystemError::InvalidParameter(format!("omega = {omega}: must be > 0")));
        }
        Ok(omega)
    }

    /// `r += ` the linear part, the element dampers on `s_e'` and minus the forcing.
    fn add_linear(&self, a: &[f64], omega: f64, r: &mut [f64]) {
        let (nh, d1, n) = (self.harmonics, 2 * self.harmonics + 1, self.model.dof());
        let w = omega / self.nu as f64;
        for i in 0..n {
            let ri = &mut r[i * d1..(i + 1) * d1];
            for l in 0..n {
                let (m, c, k) = (self.mass[i * n + l], self.damping[i * n + l], self.stiffness[i * n + l]);
                let al = &a[l * d1..(l + 1) * d1];
                ri[0] += TWO_PI * k * al[0];
                for h in 1..=nh {
                    let hf = h as f64;
                    let (ah, bh) = (al[h], al[nh + h]);
                    ri[h] += PI * (-w * w * hf * hf * m * ah + c * w * hf * bh + k * ah);
                    ri[nh + h] += PI * (-w * w * hf * hf * m * bh - c * w * hf * ah + k * bh);
                }
            }
        }
        for (st, e) in self.elements.iter().zip(&self.model.elements) {
            if e.damping == 0.0 {
                continue;
            }
            for h in 1..=nh {
                let f = PI * e.damping * w * h as f64;
                let (sc, ss) = (st.ste[h], st.ste[nh + h]);
                for i in 0..n {
                    let wi = e.direction[i];
                    r[i * d1 + h] -= wi * f * ss;
                    r[i * d1 + nh + h] += wi * f * sc;
                }
            }
        }
        self.add_forcing(omega, 1.0, r);
    }

    /// `r -= scale * ` the Galerkin projection of `F`.
    fn add_forcing(&self, omega: f64, scale: f64, r: &mut [f64]) {
        let (nh, d1) = (self.harmonics, 2 * self.harmonics + 1);
        let o2 = omega * omega;
        for (i, f0) in self.model.load.iter().enumerate() {
            r[i * d1] -= scale * TWO_PI * f0;
        }
        for f in &self.model.forcing {
            let h = f.harmonic * self.nu;
            if h > nh {
                continue;
            }
            for i in 0..self.model.dof() {
                let e = |v: &[f64]| gearmodel::Forcing::entry(v, i);
                r[i * d1 + h] -= scale * PI * (e(&f.cos) + o2 * e(&f.omega2_cos));
                r[i * d1 + nh + h] -= scale * PI * (e(&f.sin) + o2 * e(&f.omega2_sin));
            }
        }
    }

    fn fill_jacobian(&self, omega: f64, jac: &mut [f64]) {
        let (nh, d1, n) = (self.harmonics, 2 * self.harmonics + 1, self.model.dof());
        let dim = n * d1;
        let w = omega / self.nu as f64;
        // block (i, l) = sum_e w_ei w_el G_e, summed from 0 in element order
        // (the first term written as 0 + term, bit for bit the sum into zeros)
        for l in 0..n {
            for i in 0..n {
                let block_col = |q: usize| (l * d1 + q) * dim + i * d1;
                let mut written = false;
                for (st, e) in self.elements.iter().zip(&self.model.elements) {
                    let wil = e.direction[i] * e.direction[l];
                    if wil == 0.0 {
                        continue;
                    }
                    for (q, g) in st.gram.chunks_exact(d1).enumerate() {
                        let col = &mut jac[block_col(q)..block_col(q) + d1];
                        if written {
                            col.iter_mut().zip(g).for_each(|(c, g)| *c += wil * g);
                        } else {
                            col.iter_mut().zip(g).for_each(|(c, g)| *c = 0.0 + wil * g);
                        }
                    }
                    written = true;
                }
                if !written {
                    (0..d1).for_each(|q| jac[block_col(q)..block_col(q) + d1].iter_mut().for_each(|c| *c = 0.0));
                }
            }
        }
        for i in 0..n {
            for l in 0..n {
                let (m, c, k) = (self.mass[i * n + l], self.damping[i * n + l], self.stiffness[i * n + l]);
                let at = |row: usize, col: usize| (l * d1 + col) * dim + i * d1 + row;
                jac[at(0, 0)] += TWO_PI * k;
                for h in 1..=nh {
                    let hf = h as f64;
                    let (ch, sh) = (h, nh + h);
                    jac[at(ch, ch)] += PI * (-w * w * hf * hf * m + k);
                    jac[at(ch, sh)] += PI * c * w * hf;
                    jac[at(sh, sh)] += PI * (-w * w * hf * hf * m + k);
                    jac[at(sh, ch)] -= PI * c * w * hf;
                }
            }
        }
    }

    fn residual_into(&mut self, a: &[f64], omega: f64, r: &mut [f64]) -> Result<(), SystemError> {
        self.elements_nonlinear(a)?;
        let (d1, n) = (2 * self.harmonics + 1, self.model.dof());
        r.iter_mut().for_each(|v| *v = 0.0);
        for (st, e) in self.elements.iter().zip(&self.model.elements) {
            for i in 0..n {
                let wi = e.direction[i];
                if wi != 0.0 {
                    for (ri, y) in r[i * d1..(i + 1) * d1].iter_mut().zip(&st.y) {
                        *ri += wi * y;
                    }
                }
            }
        }
        self.add_linear(a, omega, r);
        Ok(())
    }

    /// `dr/domega` (analytic).
    fn omega_derivative(&self, a: &[f64], omega: f64, d: &mut [f64]) {
        let (nh, d1, n) = (self.harmonics, 2 * self.harmonics + 1, self.model.dof());
        let nuf = self.nu as f64;
        let w = omega / nuf;
        for i in 0..n {
            for l in 0..n {
                let (m, c) = (self.mass[i * n + l], self.damping[i * n + l]);
                let al = &a[l * d1..(l + 1) * d1];
                for h in 1..=nh {
                    let hf = h as f64;
                    let (ah, bh) = (al[h], al[nh + h]);
                    d[i * d1 + h] += PI / nuf * (-2.0 * w * hf * hf * m * ah + c * hf * bh);
                    d[i * d1 + nh + h] += PI / nuf * (-2.0 * w * hf * hf * m * bh - c * hf * ah);
                }
            }
        }
        for (st, e) in self.elements.iter().zip(&self.model.elements) {
            for h in 1..=nh {
                let f = PI * e.damping * h as f64 / nuf;
                for i in 0..n {
                    d[i * d1 + h] -= e.direction[i] * f * st.ste[nh + h];
                    d[i * d1 + nh + h] += e.direction[i] * f * st.ste[h];
                }
            }
        }
        for f in &self.model.forcing {
            let h = f.harmonic * self.nu;
            if h <= nh {
                for i in 0..n {
                    let e = |v: &[f64]| gearmodel::Forcing::entry(v, i);
                    d[i * d1 + h] -= PI * 2.0 * omega * e(&f.omega2_cos);
                    d[i * d1 + nh + h] -= PI * 2.0 * omega * e(&f.omega2_sin);
                }
            }
        }
    }

    /// `dr/dlambda` for a model parameter: analytic where the residual is
    /// linear in it with a known coefficient, else a central difference.
    fn parameter_derivative(&mut self, a: &[f64], lambda: f64, omega: f64, d: &mut [f64]) -> Result<(), SystemError> {
        let (nh, d1) = (self.harmonics, 2 * self.harmonics + 1);
        match self.parameter {
            ModelParam::Load(i) => d[i * d1] = -TWO_PI,
            ModelParam::Spur(SpurAlias::F0) => d[0] = -TWO_PI,
            ModelParam::Forcing { entry, part, coord } => {
                let h = self.model.forcing[entry].harmonic * self.nu;
                if h <= nh {
                    use gearmodel::ForcingPart as P;
                    let (row, f) = match part {
                        P::Cos => (h, 1.0),
                        P::Sin => (nh + h, 1.0),
                        P::Omega2Cos => (h, omega * omega),
                        P::Omega2Sin => (nh + h, omega * omega),
                    };
                    d[coord * d1 + row] = -PI * f;
                }
            }
            ModelParam::Element { element, field: ElementField::Gap } => self.gap_derivative(element, a, d)?,
            ModelParam::Spur(SpurAlias::Backlash) => self.gap_derivative(0, a, d)?,
            ModelParam::Spur(SpurAlias::Ste(j)) => {
                let h = j * self.nu;
                if h <= nh {
                    let jo = j as f64 * omega;
                    d[h] = PI * jo * jo;
                }
            }
            _ => self.central_difference(a, lambda, d)?,
        }
        Ok(())
    }

    /// `dr/db_e = -w_e (x) P_e`. At a gap of 0 the element is a linear spring
    /// without a projection, and the derivative is the one from above (a gap
    /// cannot be negative): `P_e` of the element at the smallest positive gap,
    /// the projection of `k_e(t) sign(u_e)`.
    fn gap_derivative(&mut self, element: usize, a: &[f64], d: &mut [f64]) -> Result<(), SystemError> {
        if !self.model.elements[element].has_gap() {
            self.model.elements[element].gap = f64::MIN_POSITIVE;
            let states = self.compute_elements(a, false);
            self.model.elements[element].gap = 0.0;
            // the states belong to the gap just above 0: the residual recomputes its own
            self.elements_at = None;
            states?;
        }
        let d1 = 2 * self.harmonics + 1;
        let (st, e) = (&self.elements[element], &self.model.elements[element]);
        for (i, wi) in e.direction.iter().enumerate() {
            for (di, p) in d[i * d1..(i + 1) * d1].iter_mut().zip(&st.proj) {
                *di -= wi * p;
            }
        }
        Ok(())
    }

    fn central_difference(&mut self, a: &[f64], lambda: f64, d: &mut [f64]) -> Result<(), SystemError> {
        let h = 1e-6 * lambda.abs().max(1.0);
        let mut r_fd = std::mem::take(&mut self.r_fd);
        let result = (|| {
            let om = self.apply_lambda(lambda + h)?;
            self.residual_into(a, om, d)?;
            let om = self.apply_lambda(lambda - h)?;
            self.residual_into(a, om, &mut r_fd)?;
            for (di, rm) in d.iter_mut().zip(&r_fd) {
                *di = (*di - rm) / (2.0 * h);
            }
            Ok(())
        })();
        self.r_fd = r_fd;
        let om = self.apply_lambda(lambda)?;
        // restore the element states of lambda itself for the caller
        let mut tmp = std::mem::take(&mut self.r_fd);
        self.residual_into(a, om, &mut tmp)?;
        self.r_fd = tmp;
        result
    }
}

/// Closed form: moments over the contact intervals (found before), then `G_e` and `P_e`.
fn closed_form(st: &mut ElementState, e: &gearmodel::Element, nh: usize, cw: &mut [f64], sw: &mut [f64]) {
    let d1 = 2 * nh + 1;
    if e.has_gap() {
        crate::gear::contact_moments(&st.intervals, &mut st.m_all, &mut st.m_sign);
    } else {
        st.m_all.set_full_period();
        st.m_sign.clear();
    }
    st.proj.iter_mut().for_each(|v| *v = 0.0);
    st.m_all.general_weighted_into(e.stiffness, &st.terms, d1, cw, sw);
    set_gram_from_weighted(cw, sw, nh, 1.0, &mut st.gram, d1);
    if e.has_gap() {
        st.m_sign.general_weighted_into(e.stiffness, &st.terms, nh + 1, cw, sw);
        add_projection_from_weighted(cw, sw, nh, 1.0, &mut st.proj);
    }
}

/// The contact intervals of `|u_e| > b_e` from the deflection (tracked roots;
/// one full-period interval for an element without a gap).
fn find_contacts(st: &mut ElementState, e: &gearmodel::Element) -> Result<(), SystemError> {
    if !e.has_gap() {
        st.intervals.clear();
        st.intervals.push(ContactInterval { start: 0.0, end: TWO_PI, state: ContactState::Drive });
        return Ok(());
    }
    let u = SeriesView::new(&st.deflection).map_err(|err| SystemError::NonFinite(err.to_string()))?;
    let before = st.finder.stats();
    st.finder
        .find_into(u, e.gap, &mut st.intervals)
        .map_err(|err| SystemError::InvalidParameter(format!("element {}: {err}", e.name)))?;
    let after = st.finder.stats();
    ROOTS_TRACKED.fetch_add(after.tracked - before.tracked, Ordering::Relaxed);
    ROOTS_CERTIFIED.fetch_add(after.certified - before.certified, Ordering::Relaxed);
    Ok(())
}

/// AFT: `K` uniform samples, `G_e = (2 pi / K) sum_k g_k H_k phi phi^T`, `P_e = (2 pi / K) sum_k g_k s_k phi`.
fn aft(st: &mut ElementState, e: &gearmodel::Element, nh: usize, nu: usize, k: usize) {
    let d1 = 2 * nh + 1;
    st.gram.iter_mut().for_each(|v| *v = 0.0);
    st.proj.iter_mut().for_each(|v| *v = 0.0);
    let q = TWO_PI / k as f64;
    let mut phi = vec![0.0; d1];
    for s in 0..k {
        let t = TWO_PI * s as f64 / k as f64;
        phi[0] = 1.0;
        for h in 1..=nh {
            let (sn, cs) = (h as f64 * t).sin_cos();
            phi[h] = cs;
            phi[nh + h] = sn;
        }
        let u: f64 = phi.iter().zip(&st.deflection).map(|(p, c)| p * c).sum();
        let sign = if !e.has_gap() || u > e.gap {
            1.0
        } else if u < -e.gap {
            -1.0
        } else {
            continue;
        };
        let g = q * e.stiffness_at(nu as f64 * t);
        for j in 0..d1 {
            let f = g * phi[j];
            st.proj[j] += sign * f;
            for (c, p) in st.gram[j * d1..(j + 1) * d1].iter_mut().zip(&phi) {
                *c += f * p;
            }
        }
    }
    st.intervals.clear();
}

impl HbSystem for ModelHb {
    fn dim(&self) -> usize {
        self.model.dof() * (2 * self.harmonics + 1)
    }

    fn evaluate(
        &mut self,
        a: &[f64],
        lambda: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), SystemError> {
        let omega = self.checked_omega(a, lambda)?;
        if let Some(d) = dr_dl {
            d.iter_mut().for_each(|v| *v = 0.0);
            self.elements_nonlinear(a)?;
            if self.parameter == ModelParam::Omega {
                self.omega_derivative(a, omega, d);
            } else {
                self.parameter_derivative(a, lambda, omega, d)?;
            }
        }
        self.residual_into(a, omega, r)?;
        if let Some(jac) = jac {
            JACOBIAN_EVALUATIONS.fetch_add(1, Ordering::Relaxed);
            self.fill_jacobian(omega, jac);
        }
        Ok(())
    }
}

impl ModelHb {
    /// Replace every gap element's contact by full-period contact on side `s_e`
    /// (`None`: the true contact). With all sides forced the residual is linear in `a`.
    fn linear_step(&mut self, omega: f64, sides: &[f64]) -> Result<Vec<f64>, SolveError> {
        let dim = self.dim();
        let d1 = 2 * self.harmonics + 1;
        let a = vec![0.0; dim];
        let mut r = vec![0.0; dim];
        // the element states below belong to forced contact, not to any `a`
        self.elements_at = None;
        r.iter_mut().for_each(|v| *v = 0.0);
        // residual at a = 0 with forced sides: only -b_e s_e int g_e phi and the forcing
        for (k, st) in self.elements.iter_mut().enumerate() {
            let e = &self.model.elements[k];
            st.m_all.set_full_period();
            st.m_all.general_weighted_into(e.stiffness, &st.terms, d1, &mut self.cw, &mut self.sw);
            st.proj.iter_mut().for_each(|v| *v = 0.0);
            set_gram_from_weighted(&self.cw, &self.sw, self.harmonics, 1.0, &mut st.gram, d1);
            add_projection_from_weighted(&self.cw, &self.sw, self.harmonics, sides[k], &mut st.proj);
            for p in 0..d1 {
                let row = &st.gram[p * d1..(p + 1) * d1];
                let dot: f64 = row.iter().zip(&st.ste).map(|(g, s)| g * -s).sum();
                st.y[p] = dot - e.gap * st.proj[p];
            }
        }
        let n = self.model.dof();
        for (st, e) in self.elements.iter().zip(&self.model.elements) {
            for i in 0..n {
                for (ri, y) in r[i * d1..(i + 1) * d1].iter_mut().zip(&st.y) {
                    *ri += e.direction[i] * y;
                }
            }
        }
        self.add_linear(&a, omega, &mut r);
        let mut jac = vec![0.0; dim * dim];
        self.fill_jacobian(omega, &mut jac);
        let mut lu = crate::dense::DenseLu::new(dim);
        lu.solve(&jac, &mut r, 1e-14).map_err(|source| crate::NewtonError::Linear {
            iteration: 0,
            source,
            report: crate::NewtonReport::default(),
        })?;
        Ok(r.iter().map(|v| -v).collect())
    }

    /// The linear initial guess: every gap element in contact all period on the
    /// side of its mean deflection, the side taken from the linear solution
    /// with every gap closed (`b_e = 0`). For the spur pair under a positive
    /// load this is drive-side contact, the linear Hill solution.
    pub fn linear_guess(&mut self, omega: f64) -> Result<Vec<f64>, SolveError> {
        let ne = self.model.elements.len();
        let closed = self.linear_step(omega, &vec![0.0; ne])?;
        let d1 = 2 * self.harmonics + 1;
        let sides: Vec<f64> = self
            .model
            .elements
            .iter()
            .zip(&self.elements)
            .map(|(e, st)| {
                let mean: f64 =
                    e.direction.iter().enumerate().map(|(i, w)| w * closed[i * d1]).sum::<f64>() - st.ste[0];
                if mean < 0.0 {
                    -1.0
                } else {
                    1.0
                }
            })
            .collect();
        self.linear_step(omega, &sides)
    }
}

use crate::mdof_floquet::{floquet_multipliers, ModelFloquet};
use crate::mdof_refine::{refine_switching_times, RefineError, SwitchingRefinement};
use crate::{MonodromyOptions, NewtonOptions, NewtonReport, NewtonSolver, SolveError};
use serde::{Deserialize, Serialize};

/// The contact regime of one element over a period.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum ElementRegime {
    /// In contact on one side all period (always, for an element without gap).
    NoContactLoss,
    /// Contact on one side only, lost part of the period.
    SingleSided,
    /// Contact on both sides within one period (back-side impacts).
    DoubleSided,
    /// Never in contact (inside the clearance all period).
    NoContact,
}

impl ElementRegime {
    pub fn classify(u_max: f64, u_min: f64, gap: f64) -> ElementRegime {
        if gap == 0.0 || u_min > gap || u_max < -gap {
            ElementRegime::NoContactLoss
        } else if u_max > gap && u_min < -gap {
            ElementRegime::DoubleSided
        } else if u_max > gap || u_min < -gap {
            ElementRegime::SingleSided
        } else {
            ElementRegime::NoContact
        }
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            ElementRegime::NoContactLoss => "no_contact_loss",
            ElementRegime::SingleSided => "single_sided",
            ElementRegime::DoubleSided => "double_sided",
            ElementRegime::NoContact => "no_contact",
        }
    }
}

/// One element's deflection over the orbit.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementResponse {
    pub name: String,
    /// Slow-time coefficients of `u_e`.
    pub deflection: Vec<f64>,
    pub u_max: f64,
    pub u_min: f64,
    pub regime: ElementRegime,
    pub intervals: Vec<ContactInterval>,
}

/// A periodic orbit of the generic model with its stability.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelPoint {
    pub omega: f64,
    pub nu: usize,
    pub harmonics: usize,
    /// Stacked coefficients, coordinate by coordinate.
    pub coeffs: Vec<f64>,
    pub elements: Vec<ElementResponse>,
    /// Multipliers of the series' switching times (off by `O(N^-3)` where impacts are strong).
    pub floquet: ModelFloquet,
    pub report: NewtonReport,
    /// The orbit with its switching times refined on the exact piecewise-linear
    /// flow and the multipliers on them (when [`ModelSolveOptions::refine_switching`] asks).
    pub refinement: Option<SwitchingRefinement>,
    /// Why the refinement asked for could not be done (the series' multipliers stand).
    pub refinement_failure: Option<RefineError>,
}

impl ModelPoint {
    /// The best multipliers available: on the refined switching times when
    /// refined, else on the series' ones.
    pub fn stability(&self) -> &ModelFloquet {
        self.refinement.as_ref().map_or(&self.floquet, |r| &r.floquet)
    }

    /// Where [`ModelPoint::stability`] comes from, for reports.
    pub fn multipliers_from(&self) -> &'static str {
        match (&self.refinement, &self.refinement_failure) {
            (Some(_), _) => "refined switching times",
            (None, Some(_)) => "series switching times (refinement failed)",
            (None, None) => "series switching times",
        }
    }

    /// The coefficients truncated to 11 harmonics (the layout of a default curve point).
    pub fn coeffs_n11(&self) -> Vec<f64> {
        self.truncated(11)
    }

    /// The coefficients truncated (or zero-padded) to `nh` harmonics per coordinate.
    pub fn truncated(&self, nh: usize) -> Vec<f64> {
        let (d1, h) = (2 * self.harmonics + 1, self.harmonics);
        let n = self.coeffs.len() / d1;
        let mut out = vec![0.0; n * (2 * nh + 1)];
        for i in 0..n {
            let (src, dst) = (&self.coeffs[i * d1..(i + 1) * d1], &mut out[i * (2 * nh + 1)..(i + 1) * (2 * nh + 1)]);
            dst[0] = src[0];
            let m = nh.min(h);
            dst[1..=m].copy_from_slice(&src[1..=m]);
            dst[nh + 1..=nh + m].copy_from_slice(&src[h + 1..=h + m]);
        }
        out
    }

    /// Coefficients of coordinate `i`.
    pub fn coordinate(&self, i: usize) -> &[f64] {
        let d1 = 2 * self.harmonics + 1;
        &self.coeffs[i * d1..(i + 1) * d1]
    }
}

/// Options of [`solve_model`].
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSolveOptions {
    pub harmonics: usize,
    pub nu: usize,
    pub assembly: Assembly,
    pub newton: NewtonOptions,
    pub monodromy: MonodromyOptions,
    /// Refine the switching times on the exact flow (`mdof_refine`) and give
    /// the multipliers on them besides the series' ones.
    pub refine_switching: bool,
}

impl Default for ModelSolveOptions {
    fn default() -> Self {
        let s = crate::SolveOptions::default();
        ModelSolveOptions {
            harmonics: s.harmonics,
            nu: s.nu,
            assembly: s.assembly,
            newton: s.newton,
            monodromy: s.monodromy,
            refine_switching: false,
        }
    }
}

/// One periodic orbit of `model` at `omega` from `guess` (or the linear guess).
pub fn solve_model(
    model: &Model,
    omega: f64,
    guess: Option<&[f64]>,
    opts: &ModelSolveOptions,
) -> Result<ModelPoint, SolveError> {
    if !(omega.is_finite() && omega > 0.0) {
        return Err(SystemError::InvalidParameter(format!("omega = {omega}: must be finite and > 0")).into());
    }
    let mut sys = ModelHb::new(model.clone(), opts.harmonics, opts.nu)?.with_assembly(opts.assembly);
    let dim = sys.dim();
    let mut a = match guess {
        Some(g) if g.len() == dim => g.to_vec(),
        Some(g) => return Err(SolveError::GuessLength { got: g.len(), want: dim }),
        None => sys.linear_guess(omega)?,
    };
    let mut newton = NewtonSolver::new(dim, opts.newton);
    let report = newton.solve(&mut sys, &mut a, omega)?;
    let mut point = finish_model(&mut sys, omega, a, report, opts.monodromy)?;
    if opts.refine_switching {
        match refine_switching_times(model, &point, opts.monodromy) {
            Ok(r) => point.refinement = Some(r),
            Err(e) => point.refinement_failure = Some(e),
        }
    }
    Ok(point)
}

/// Post-process converged coefficients: element deflections, regimes, Floquet multipliers.
pub fn finish_model(
    sys: &mut ModelHb,
    omega: f64,
    coeffs: Vec<f64>,
    report: NewtonReport,
    monodromy: MonodromyOptions,
) -> Result<ModelPoint, SolveError> {
    // one closed-form evaluation at the solution gives the exact contact intervals
    let saved = sys.assembly;
    sys.assembly = Assembly::ClosedForm;
    let lambda = if sys.parameter == ModelParam::Omega { omega } else { sys.model.get(sys.parameter) };
    let mut r = vec![0.0; sys.dim()];
    sys.evaluate(&coeffs, lambda, &mut r, None, None)?;
    sys.assembly = saved;
    let elements: Vec<ElementResponse> = sys
        .elements
        .iter()
        .zip(&sys.model.elements)
        .map(|(st, e)| {
            let ex = SeriesView::new(&st.deflection).map(|u| u.extrema());
            let (u_max, u_min) = ex.map_or((f64::NAN, f64::NAN), |x| (x.max, x.min));
            ElementResponse {
                name: e.name.clone(),
                deflection: st.deflection.clone(),
                u_max,
                u_min,
                regime: ElementRegime::classify(u_max, u_min, e.gap),
                intervals: st.intervals.clone(),
            }
        })
        .collect();
    let ivs: Vec<&[ContactInterval]> = elements.iter().map(|e| e.intervals.as_slice()).collect();
    let floquet = floquet_multipliers(&sys.model, omega, sys.nu, &ivs, monodromy).map_err(|source| {
        crate::NewtonError::Linear { iteration: report.iterations, source, report: report.clone() }
    })?;
    Ok(ModelPoint {
        omega,
        nu: sys.nu,
        harmonics: sys.harmonics,
        coeffs,
        elements,
        floquet,
        report,
        refinement: None,
        refinement_failure: None,
    })
}

#[cfg(test)]
mod curve_regression {
    //! The benchmarked curves of the generic path keep their located events:
    //! count, kind, element, detail and frequency to 1e-9 against the values
    //! recorded before the issue 19 speedups (commit 31dae29), except where
    //! event location itself got more accurate since: the period-doubling
    //! pair found inside one step (pair probes) and the multiplier events
    //! polished on the precise monodromy (moved by up to 5.7e-9; their
    //! values no longer depend on the Magnus step, see the test below).
    use crate::frc::CurveOptions;
    use crate::mdof_frc::trace_model;
    use crate::mdof_frc::ModelEventKind::{self as K, Fold, Grazing, NeimarkSacker, PeriodDoubling};
    use gearmodel::{Model, ModelParam};

    /// The 3-DOF rotor of `benches/mdof.rs`.
    pub(crate) fn rotor() -> Model {
        gearmodel::reference::rotor_3dof()
    }

    /// The 2-DOF idler-type model of `benches/mdof.rs`.
    pub(crate) fn idler() -> Model {
        gearmodel::reference::idler_2dof()
    }

    const ROTOR: &[(K, Option<&str>, &str, f64)] = &[
        (Grazing, Some("bearing_p"), "u_max = -b", 0.6753718852801569),
        (Fold, None, "jump_up", 0.6753949812141518),
        (Grazing, Some("bearing_g"), "u_min = b", 0.6666468726477505),
        (Fold, None, "jump_down", 0.5829495547875252),
        (Grazing, Some("bearing_g"), "u_min = b", 0.661172752411924),
        (Grazing, Some("bearing_p"), "u_max = -b", 0.7013900266259367),
        // a period-doubling window 0.0059 wide inside one step, found by the
        // pair probe (docs/theory.md 4.1.4); sign changes alone find the same
        // two at ds_max <= 0.004
        (PeriodDoubling, None, "multiplier -1", 0.8925665876826637),
        (PeriodDoubling, None, "multiplier -1", 0.8984292253397723),
        (Grazing, Some("mesh"), "u_min = b", 1.3906194843264006),
        (Fold, None, "jump_up", 1.39289582175199),
        (Grazing, Some("bearing_p"), "u_max = -b", 1.2682630995774289),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 2.438405", 1.015485976848295),
        (Grazing, Some("bearing_g"), "u_min = b", 0.9858147027993268),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 2.430423", 0.983456833588323),
        (Fold, None, "jump_down", 0.9730230284952188),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 2.385812", 0.9957798892323149),
        (Grazing, Some("bearing_g"), "u_min = b", 0.995966888039815),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 2.382186", 1.0016170644106492),
        (PeriodDoubling, None, "multiplier -1", 1.1670283594427635),
        (PeriodDoubling, None, "multiplier -1", 1.3042278116195802),
        (PeriodDoubling, None, "multiplier -1", 1.3326501051760815),
        (Grazing, Some("bearing_p"), "u_max = -b", 1.337607463789327),
        (PeriodDoubling, None, "multiplier -1", 1.3776624816047374),
        (Grazing, Some("mesh"), "u_min = b", 1.6444063811112348),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 1.451584", 1.9305017884345355),
    ];

    const IDLER: &[(K, Option<&str>, &str, f64)] = &[
        (Grazing, Some("mesh1"), "u_min = b", 0.8314743346544748),
        (Fold, None, "jump_up", 0.8322766524757861),
        (Grazing, Some("mesh2"), "u_min = b", 0.8210911909551154),
        (Fold, None, "jump_down", 0.7845094218822705),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 0.332373", 0.7846431794001996),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 0.430653", 0.8926048466300651),
        (Fold, None, "jump_up", 0.8944432128486427),
        (PeriodDoubling, None, "multiplier -1", 0.8827133051893413),
        (Grazing, Some("mesh1"), "u_min = -b", 0.6843170165181218),
        (PeriodDoubling, None, "multiplier -1", 0.6838132546559018),
        (Fold, None, "jump_down", 0.6836017039113291),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 0.470184", 0.6837978049122657),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 0.541443", 0.6843005855573489),
        (Fold, None, "jump_up", 0.6854756495208911),
        (Fold, None, "jump_down", 0.6786217934945356),
        (Grazing, Some("mesh2"), "u_min = -b", 0.678694667092309),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 0.473455", 0.679150604400909),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 0.728049", 0.7232209061425485),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 0.406833", 0.8337555559120926),
        (NeimarkSacker, None, "complex pair |mu| = 1 at angle 0.361176", 0.8567543971842501),
        (Fold, None, "jump_up", 0.8833235779230338),
        (PeriodDoubling, None, "multiplier -1", 0.7288806166533329),
        (Fold, None, "jump_down", 0.7183320791233117),
        (Grazing, Some("mesh2"), "u_min = -b", 0.7186927075562288),
        (PeriodDoubling, None, "multiplier -1", 0.7382789557708376),
        (Grazing, Some("mesh1"), "u_min = -b", 0.7415154616311256),
        (PeriodDoubling, None, "multiplier -1", 0.8554910838247752),
        (PeriodDoubling, None, "multiplier -1", 1.0832635673265048),
        (Grazing, Some("mesh2"), "u_min = b", 1.084745719878781),
        (Grazing, Some("mesh1"), "u_min = b", 1.088450682759249),
        (Grazing, Some("mesh1"), "u_min = b", 1.6483344516411458),
        (Fold, None, "jump_up", 1.6500141465523301),
        (Grazing, Some("mesh2"), "u_min = b", 1.647849841835498),
        (PeriodDoubling, None, "multiplier -1", 1.6066505898875874),
        (Fold, None, "jump_down", 1.2713707408622774),
        (PeriodDoubling, None, "multiplier -1", 1.7996477361818064),
        (Grazing, Some("mesh2"), "u_min = b", 1.8008535587119785),
        (Grazing, Some("mesh1"), "u_min = b", 1.8128579772636557),
        (PeriodDoubling, None, "multiplier -1", 1.912115137084316),
    ];

    fn check(model: &Model, harmonics: usize, want: &[(K, Option<&str>, &str, f64)]) {
        let co = CurveOptions { harmonics, ..Default::default() };
        let c = trace_model(model, ModelParam::Omega, f64::NAN, 0.5, 2.0, None, &co).expect("curve");
        assert_eq!(c.events.len(), want.len(), "{:?}", c.events);
        for (e, (kind, element, detail, omega)) in c.events.iter().zip(want) {
            assert_eq!((e.kind, e.element.as_deref(), e.detail.as_str()), (*kind, *element, *detail));
            assert!((e.point.omega - omega).abs() < 1e-9, "{detail} at {} vs {omega}", e.point.omega);
        }
    }

    /// The multiplier events (period doubling, Neimark-Sacker) do not depend
    /// on the monodromy's Magnus step: polished on the precise monodromy, the
    /// idler curve's events at the default step and at a quarter of it agree
    /// to 1e-9 (unpolished they move by up to 5.7e-9).
    #[test]
    fn multiplier_events_do_not_depend_on_the_magnus_step() {
        let trace = |max_step: f64| {
            let monodromy = crate::MonodromyOptions { max_step };
            let co = CurveOptions { harmonics: 11, monodromy, ..Default::default() };
            trace_model(&idler(), ModelParam::Omega, f64::NAN, 0.5, 2.0, None, &co).expect("curve").events
        };
        let (coarse, fine) = (trace(0.04), trace(0.01));
        assert_eq!(coarse.len(), fine.len());
        let multiplier = |e: &&crate::mdof_frc::ModelCurveEvent| matches!(e.kind, PeriodDoubling | NeimarkSacker);
        assert!(coarse.iter().filter(multiplier).count() >= 10);
        for (c, f) in coarse.iter().zip(&fine).filter(|(c, _)| multiplier(c)) {
            assert_eq!(c.kind, f.kind);
            let d = (c.point.omega - f.point.omega).abs();
            assert!(d < 1e-9, "{:?} at {}: {d:e} apart", c.kind, c.point.omega);
        }
    }

    #[test]
    fn rotor_curve_at_n32_keeps_its_events() {
        check(&rotor(), 32, ROTOR);
    }

    #[test]
    fn idler_curve_at_n11_keeps_its_events() {
        check(&idler(), 11, IDLER);
    }

    /// Multiplier events (period doubling, Neimark-Sacker) of the idler curve
    /// with every point refined (`refine_switching`): N = 11 and N = 24 locate
    /// them at the same frequencies, where the series' N = 11 events are off by
    /// up to 4.7e-4 (the refined orbit is the exact one, whatever N).
    #[test]
    fn refined_multiplier_events_do_not_depend_on_the_number_of_harmonics() {
        let events = |harmonics: usize, refine: bool| -> Vec<(K, f64)> {
            let co = CurveOptions { harmonics, refine_switching: refine, ..Default::default() };
            let c = trace_model(&idler(), ModelParam::Omega, f64::NAN, 0.5, 2.0, None, &co).expect("curve");
            c.events
                .iter()
                .filter(|e| matches!(e.kind, PeriodDoubling | NeimarkSacker))
                .map(|e| (e.kind, e.point.omega))
                .collect()
        };
        let (series, lo, hi) = (events(11, false), events(11, true), events(24, true));
        assert!(lo.len() >= 10 && lo.len() == hi.len() && lo.len() == series.len(), "{lo:?} {hi:?} {series:?}");
        let gap = |a: &[(K, f64)], b: &[(K, f64)]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| {
                    assert_eq!(x.0, y.0);
                    (x.1 - y.1).abs()
                })
                .fold(0.0, f64::max)
        };
        let (refined, unrefined) = (gap(&lo, &hi), gap(&series, &hi));
        eprintln!("refined N = 11 vs 24: {refined:.2e}; series N = 11 vs refined N = 24: {unrefined:.2e}");
        assert!(refined < 1e-9, "refined events move by {refined:e} between N = 11 and 24");
        assert!(unrefined > 1e-4, "the series' events must be off: {unrefined:e}");
    }
}
