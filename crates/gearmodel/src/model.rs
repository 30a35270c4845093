//! The generic piecewise-linear gear model (docs/theory.md section 7).
//!
//! In `n` coordinates `q`, with `tau = Omega t` and `'` the derivative in `t`:
//!
//! ```text
//! M q'' + C q' + K q + sum_e w_e [ g_e(tau) f_{b_e}(u_e) + c_e u_e' ] = F(tau)
//! u_e      = w_e^T q - s_e(tau)
//! g_e(tau) = k_e (1 + sum_h 2 eps_{e,h} cos(h tau + phi_{e,h}))
//! s_e(tau) = sum_h [ s^c_{e,h} cos(h tau) + s^s_{e,h} sin(h tau) ]
//! F(tau)   = F0 + sum_j [P_j cos j tau + Q_j sin j tau] + Omega^2 sum_j [U_j cos j tau + V_j sin j tau]
//! ```
//!
//! `f_b` is the dead zone of half-gap `b >= 0` (`b = 0`: the linear spring
//! `f(u) = u`). The serde layout of [`Model`] is the `[model.general]` table of
//! the configuration files, a contract other tools write.

use crate::error::ModelError;
use serde::{Deserialize, Serialize};

/// One harmonic of an element's stiffness variation: `2 eps cos(harmonic tau + phase)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessHarmonic {
    pub harmonic: usize,
    pub eps: f64,
    #[serde(default)]
    pub phase: f64,
}

/// One harmonic of an element's internal displacement `s_e` (its STE).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteHarmonic {
    pub harmonic: usize,
    #[serde(default)]
    pub cos: f64,
    #[serde(default)]
    pub sin: f64,
}

/// A clearance element (a mesh, a bearing clearance) or, with `gap = 0`, a spring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Element {
    pub name: String,
    /// `w_e`: the deflection is `w_e^T q - s_e`.
    pub direction: Vec<f64>,
    /// `k_e`, the mean stiffness.
    pub stiffness: f64,
    /// Half-gap `b_e >= 0`.
    pub gap: f64,
    /// `c_e`, a damper on the deflection rate `u_e'` (acts in and out of contact).
    #[serde(default)]
    pub damping: f64,
    #[serde(default)]
    pub stiffness_harmonics: Vec<StiffnessHarmonic>,
    #[serde(default)]
    pub ste: Vec<SteHarmonic>,
}

impl Element {
    /// `g_e(tau)`.
    pub fn stiffness_at(&self, tau: f64) -> f64 {
        let var: f64 =
            self.stiffness_harmonics.iter().map(|h| 2.0 * h.eps * (h.harmonic as f64 * tau + h.phase).cos()).sum();
        self.stiffness * (1.0 + var)
    }

    /// `s_e(tau)` and `d s_e / d tau`.
    pub fn ste_at(&self, tau: f64) -> (f64, f64) {
        self.ste.iter().fold((0.0, 0.0), |(s, ds), h| {
            let hf = h.harmonic as f64;
            let (sn, cs) = (hf * tau).sin_cos();
            (s + h.cos * cs + h.sin * sn, ds + hf * (h.sin * cs - h.cos * sn))
        })
    }

    /// `true` for a clearance (`b_e > 0`), `false` for a linear spring.
    pub fn has_gap(&self) -> bool {
        self.gap > 0.0
    }

    /// `f_b(u)`: the dead zone, or `u` itself without a gap.
    pub fn force(&self, u: f64) -> f64 {
        let b = self.gap;
        if u > b {
            u - b
        } else if u < -b {
            u + b
        } else {
            0.0
        }
    }
}

/// One harmonic `j` of the forcing: `P cos + Q sin + Omega^2 (U cos + V sin)`, each a vector over coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Forcing {
    pub harmonic: usize,
    #[serde(default)]
    pub cos: Vec<f64>,
    #[serde(default)]
    pub sin: Vec<f64>,
    #[serde(default)]
    pub omega2_cos: Vec<f64>,
    #[serde(default)]
    pub omega2_sin: Vec<f64>,
}

impl Forcing {
    /// Entry `i` of one of the four vectors (an empty vector is zero).
    pub fn entry(v: &[f64], i: usize) -> f64 {
        v.get(i).copied().unwrap_or(0.0)
    }
}

/// The generic model. Build it by deserialising or by hand, then call
/// [`Model::validated`] once: it fills omitted matrices with zeros and checks
/// every field, so solvers may index without checks afterwards.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    pub mass: Vec<Vec<f64>>,
    #[serde(default)]
    pub damping: Vec<Vec<f64>>,
    #[serde(default)]
    pub stiffness: Vec<Vec<f64>>,
    pub load: Vec<f64>,
    #[serde(default)]
    pub forcing: Vec<Forcing>,
    #[serde(default, rename = "element")]
    pub elements: Vec<Element>,
    /// The spur pair's `mu` when this model is [`Model::spur_pair`]: the
    /// aliases `mu` and `eps` keep `C = 2 eps mu` consistent.
    #[serde(skip)]
    pub spur_mu: Option<f64>,
}

impl Model {
    /// Number of coordinates `n`.
    pub fn dof(&self) -> usize {
        self.mass.len()
    }

    /// Index of the element called `name`.
    pub fn element_index(&self, name: &str) -> Option<usize> {
        self.elements.iter().position(|e| e.name == name)
    }

    /// `C_total = C + sum_e c_e w_e w_e^T`, row-major `n x n`.
    pub fn total_damping(&self) -> Vec<f64> {
        let n = self.dof();
        let mut c = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                c[i * n + j] = self.damping[i][j];
            }
        }
        for e in &self.elements {
            for i in 0..n {
                for j in 0..n {
                    c[i * n + j] += e.damping * e.direction[i] * e.direction[j];
                }
            }
        }
        c
    }

    /// `F(tau)` at frequency `omega`, into `out` (length `n`).
    pub fn forcing_at(&self, omega: f64, tau: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.load);
        let o2 = omega * omega;
        for f in &self.forcing {
            let (sn, cs) = (f.harmonic as f64 * tau).sin_cos();
            for (i, o) in out.iter_mut().enumerate() {
                let e = |v: &[f64]| Forcing::entry(v, i);
                *o += e(&f.cos) * cs + e(&f.sin) * sn + o2 * (e(&f.omega2_cos) * cs + e(&f.omega2_sin) * sn);
            }
        }
    }

    /// Largest harmonic (in `tau`) of any stiffness variation, STE or forcing.
    pub fn max_harmonic(&self) -> usize {
        let el = self
            .elements
            .iter()
            .flat_map(|e| e.stiffness_harmonics.iter().map(|h| h.harmonic).chain(e.ste.iter().map(|h| h.harmonic)));
        el.chain(self.forcing.iter().map(|f| f.harmonic)).max().unwrap_or(0)
    }

    /// Fill omitted `damping` / `stiffness` with zeros and check every field.
    pub fn validated(mut self) -> Result<Model, ModelError> {
        let n = self.dof();
        if n == 0 {
            return Err(ModelError::field("mass", "must have at least one row"));
        }
        for m in [&mut self.damping, &mut self.stiffness] {
            if m.is_empty() {
                *m = vec![vec![0.0; n]; n];
            }
        }
        crate::check::check_model(&self)?;
        Ok(self)
    }
}
