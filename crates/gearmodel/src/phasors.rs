//! The model's time functions at one slow time `tau` from one trigonometric
//! table `(cos k tau, sin k tau)`, `k = 1 ..= K` (`K` the model's largest
//! harmonic): one `sin_cos` and the angle-addition recurrence
//!
//! ```text
//! cos (k+1) tau = cos k tau cos tau - sin k tau sin tau,
//! sin (k+1) tau = sin k tau cos tau + cos k tau sin tau,
//! ```
//!
//! instead of a trigonometric call per harmonic and function. A stiffness
//! harmonic's phase enters through `cos(k tau + phi) = cos k tau cos phi -
//! sin k tau sin phi`, with `cos phi`, `sin phi` computed once. The values
//! equal [`Element::stiffness_at`], [`Element::ste_at`] and
//! [`Model::forcing_at`] to rounding.

use crate::model::{Element, Forcing, Model};

/// The table, every element's stiffness harmonics as
/// `(k, 2 eps cos phase, 2 eps sin phase)`, and the load and forcing
/// harmonics: built for one validated model (harmonics `>= 1`), whose
/// stiffness harmonics, load and forcing it keeps; rebuild it after changing
/// one of them in that model.
#[derive(Debug, Clone)]
pub struct Phasors {
    table: Vec<(f64, f64)>,
    stiffness: Vec<Vec<(usize, f64, f64)>>,
    load: Vec<f64>,
    /// Every forcing harmonic as `(k, [cos, sin, omega2_cos, omega2_sin])`
    /// per coordinate, the entries of an omitted vector 0.
    forcing: Vec<(usize, Vec<[f64; 4]>)>,
}

impl Phasors {
    pub fn new(model: &Model) -> Self {
        let stiffness = model
            .elements
            .iter()
            .map(|e| {
                let terms = e.stiffness_harmonics.iter();
                terms.map(|h| (h.harmonic, 2.0 * h.eps * h.phase.cos(), 2.0 * h.eps * h.phase.sin())).collect()
            })
            .collect();
        let rows = |f: &Forcing| {
            let e = |v: &[f64], i: usize| Forcing::entry(v, i);
            (0..model.dof()).map(|i| [e(&f.cos, i), e(&f.sin, i), e(&f.omega2_cos, i), e(&f.omega2_sin, i)]).collect()
        };
        let forcing = model.forcing.iter().map(|f| (f.harmonic, rows(f))).collect();
        Phasors { table: vec![(1.0, 0.0); model.max_harmonic()], stiffness, load: model.load.clone(), forcing }
    }

    /// The table at `tau`.
    #[inline]
    pub fn set(&mut self, tau: f64) {
        let (s, c) = tau.sin_cos();
        self.set_phasor((c, s));
    }

    /// The table at the `tau` of `(cos tau, sin tau)` (a phasor the caller
    /// rotated to `tau`).
    #[inline]
    pub fn set_phasor(&mut self, (c1, s1): (f64, f64)) {
        let mut p = (c1, s1);
        for slot in &mut self.table {
            *slot = p;
            p = (p.0 * c1 - p.1 * s1, p.1 * c1 + p.0 * s1);
        }
    }

    /// `(cos k tau, sin k tau)`, `1 <= k <= K`.
    #[inline]
    fn at(&self, k: usize) -> (f64, f64) {
        assert!((1..=self.table.len()).contains(&k), "harmonic {k} outside the table's 1 ..= {}", self.table.len());
        self.table[k - 1]
    }

    /// `g_e(tau)` of element `e` (`el` the model's element `e`).
    #[inline]
    pub fn stiffness(&self, e: usize, el: &Element) -> f64 {
        debug_assert_eq!(self.stiffness[e].len(), el.stiffness_harmonics.len(), "Phasors built for another model");
        let var: f64 = self.stiffness[e]
            .iter()
            .map(|&(k, a_cos, a_sin)| {
                let (c, s) = self.at(k);
                a_cos * c - a_sin * s
            })
            .sum();
        el.stiffness * (1.0 + var)
    }

    /// `(s_e(tau), d s_e / d tau)`.
    #[inline]
    pub fn ste(&self, el: &Element) -> (f64, f64) {
        el.ste.iter().fold((0.0, 0.0), |(v, dv), h| {
            let (c, s) = self.at(h.harmonic);
            (v + h.cos * c + h.sin * s, dv + h.harmonic as f64 * (h.sin * c - h.cos * s))
        })
    }

    /// The forcing `F(tau)` (load and harmonics, `omega^2` parts at `omega`)
    /// of the model this table was built for into `out`.
    #[inline]
    pub fn forcing(&self, omega: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.load);
        let o2 = omega * omega;
        for (k, rows) in &self.forcing {
            let (c, s) = self.at(*k);
            for (o, [fc, fs, gc, gs]) in out.iter_mut().zip(rows) {
                *o += fc * c + fs * s + o2 * (gc * c + gs * s);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{SteHarmonic, StiffnessHarmonic};

    /// The table's values equal the model's own (direct `cos`, `sin_cos`) to
    /// rounding: harmonics 1 .. 5 with phases, STE, forcing with `omega^2`
    /// parts, over many periods; fails with a phase term's sign flipped.
    #[test]
    fn phasors_equal_the_model_functions() {
        let mut model = crate::reference::rotor_3dof();
        model.elements[0].stiffness_harmonics = vec![
            StiffnessHarmonic { harmonic: 1, eps: 0.1, phase: 0.4 },
            StiffnessHarmonic { harmonic: 3, eps: 0.04, phase: -2.1 },
        ];
        model.elements[1].ste = vec![SteHarmonic { harmonic: 5, cos: 0.01, sin: 0.03 }];
        model.forcing = vec![Forcing {
            harmonic: 2,
            cos: vec![0.1, 0.0, 0.2],
            sin: vec![],
            omega2_cos: vec![0.0, -0.05, 0.0],
            omega2_sin: vec![0.02, 0.0, 0.0],
        }];
        let model = model.validated().unwrap();
        let mut ph = Phasors::new(&model);
        let n = model.dof();
        let (mut want, mut got) = (vec![0.0; n], vec![0.0; n]);
        for k in 0..400 {
            let tau = -30.0 + 0.173 * k as f64;
            ph.set(tau);
            for (e, el) in model.elements.iter().enumerate() {
                assert!((ph.stiffness(e, el) - el.stiffness_at(tau)).abs() < 1e-14, "stiffness {e} at {tau}");
                let ((a, da), (b, db)) = (ph.ste(el), el.ste_at(tau));
                assert!((a - b).abs() < 1e-15 && (da - db).abs() < 1e-14, "ste {e} at {tau}");
            }
            model.forcing_at(0.7, tau, &mut want);
            ph.forcing(0.7, &mut got);
            assert!(want.iter().zip(&got).all(|(w, g)| (w - g).abs() < 1e-15), "forcing at {tau}");
        }
    }
}
