//! Two gear systems in physical units mapped onto the generic [`Model`]
//! (docs/theory.md section 7), made dimensionless so that the solvers see
//! numbers of order one.
//!
//! **Idler set** (driver 1, idler 2, driven 3): with `q_1 = r1 th1 - r2 th2`,
//! `q_2 = r2 th2 - r3 th3` and mesh forces `F_i = k_i(t) f(q_i - e_i) + c_i (q_i - e_i)'`,
//! the rigid rotation drops out and
//!
//! ```text
//! A^-1 q'' + F = A^-1 p,   A = [[r1^2/I1 + r2^2/I2, -r2^2/I2], [-r2^2/I2, r2^2/I2 + r3^2/I3]],
//! p = (r1 T1 / I1, -r3 T3 / I3)
//! ```
//!
//! Scaled by the length `b_1` (mesh 1 half-backlash) and the time
//! `1 / omega_n`, `omega_n^2 = k_1 A_11`: `M = A^-1 A_11`, element `i`
//! stiffness `k_i / k_1`, gap `b_i / b_1`, damper `c_i omega_n / k_1`, STE
//! `e_i / b_1`, load `A^-1 p / (k_1 b_1)`; mesh 2's stiffness variation leads
//! mesh 1's by the mesh phase.
//!
//! **Geared rotor on bearings** (pinion p, gear g): transverse displacements
//! `y_p, y_g` along the line of action and `u = r_p th_p - r_g th_g`; mesh
//! deflection `y_p - y_g + u - e(t)`:
//!
//! ```text
//! m_p y_p'' + F_bp(y_p) + F_m = 0,   m_g y_g'' + F_bg(y_g) - F_m = 0,   m_e u'' + F_m = F_T
//! m_e = I_p I_g / (I_p r_g^2 + I_g r_p^2),   F_T = m_e (r_p T_p / I_p + r_g T_g / I_g)
//! ```
//!
//! with bearing forces `k_b f_{c_b}(y) + c_b y'` (radial clearance `c_b`) and the
//! mesh force `k_m(t) f_b(.) + c_m (.)'`. Scaled by the backlash `b` and
//! `omega_n^2 = k_m / m_e`: `M = diag(m_p, m_g, m_e) / m_e`, bearing stiffness
//! `k_b / k_m`, gaps over `b`, dampers `c omega_n / k_m`, load `F_T / (k_m b)`.

use crate::error::ModelError;
use crate::model::{Element, Model, SteHarmonic, StiffnessHarmonic};
use serde::{Deserialize, Serialize};

/// STE of one mesh in length units: harmonic `h` of the mesh frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteTerm {
    pub harmonic: usize,
    #[serde(default)]
    pub cos: f64,
    #[serde(default)]
    pub sin: f64,
}

/// The `[model.idler]` table: driver, idler and driven gear.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdlerSet {
    /// Polar inertias `I1, I2, I3` (kg m^2).
    pub inertia: [f64; 3],
    /// Base radii `r1, r2, r3` (m).
    pub base_radius: [f64; 3],
    /// Mean mesh stiffnesses `k1, k2` (N/m).
    pub mesh_stiffness: [f64; 2],
    /// Amplitudes `dk1, dk2` (N/m) of the mesh stiffness variations `k + dk cos(Omega t + phase)`
    /// (so `eps = dk / (2 k)`), as in the spur pair's `[model.physical]`.
    pub stiffness_variation: [f64; 2],
    /// Phase of mesh 2's stiffness variation relative to mesh 1 (rad).
    #[serde(default)]
    pub mesh_phase: f64,
    /// Mesh dampings `c1, c2` (N s/m).
    pub mesh_damping: [f64; 2],
    /// Input torque `T1` on the driver (N m).
    pub input_torque: f64,
    /// Torque `T3` on the driven gear (N m); default: the static balance `-T1 r3 / r1`.
    #[serde(default)]
    pub output_torque: Option<f64>,
    /// Half-backlash of each mesh (m).
    pub backlash: [f64; 2],
    /// STE of mesh 1 and mesh 2 (m).
    #[serde(default)]
    pub ste: [Vec<SteTerm>; 2],
}

/// The `[model.geared_rotor]` table: pinion and gear on bearings with clearances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearedRotor {
    /// Masses `m_p, m_g` (kg).
    pub mass: [f64; 2],
    /// Polar inertias `I_p, I_g` (kg m^2).
    pub inertia: [f64; 2],
    /// Base radii `r_p, r_g` (m).
    pub base_radius: [f64; 2],
    /// Bearing stiffness of pinion and gear (N/m).
    pub bearing_stiffness: [f64; 2],
    /// Bearing damping (N s/m).
    pub bearing_damping: [f64; 2],
    /// Radial bearing clearance (half-gap, m); 0: no clearance.
    pub bearing_clearance: [f64; 2],
    /// Mean mesh stiffness `k_m` (N/m) and the amplitude `dk` (N/m) of its variation
    /// `k_m + dk cos(Omega t)` (`eps = dk / (2 k_m)`).
    pub mesh_stiffness: f64,
    pub stiffness_variation: f64,
    /// Mesh damping (N s/m).
    pub mesh_damping: f64,
    /// Half-backlash (m).
    pub backlash: f64,
    /// Torques `T_p, T_g` (N m); the load is `F_T = m_e (r_p T_p / I_p + r_g T_g / I_g)`.
    pub torque: [f64; 2],
    #[serde(default)]
    pub ste: Vec<SteTerm>,
}

/// How a named model was scaled: the units of the generic model's numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mapping {
    /// Length unit (m): deflections are in multiples of it.
    pub length_unit: f64,
    /// Natural frequency `omega_n` (rad/s): `Omega = 1` is a mesh frequency of `omega_n`.
    pub omega_n: f64,
    /// One line per entry of the mapping, for reports.
    pub lines: Vec<String>,
}

fn positive(field: &str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ModelError::field(field, format!("must be finite and > 0, got {v}")))
    }
}

fn non_negative(field: &str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ModelError::field(field, format!("must be finite and >= 0, got {v}")))
    }
}

fn finite(field: &str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ModelError::field(field, format!("must be finite, got {v}")))
    }
}

fn ste_terms(field: &str, terms: &[SteTerm], scale: f64) -> Result<Vec<SteHarmonic>, ModelError> {
    terms
        .iter()
        .enumerate()
        .map(|(k, t)| {
            if t.harmonic == 0 {
                return Err(ModelError::field(format!("{field}[{k}].harmonic"), "must be >= 1"));
            }
            finite(&format!("{field}[{k}].cos"), t.cos)?;
            finite(&format!("{field}[{k}].sin"), t.sin)?;
            Ok(SteHarmonic { harmonic: t.harmonic, cos: t.cos / scale, sin: t.sin / scale })
        })
        .collect()
}

fn mesh_element(
    name: &str,
    dir: Vec<f64>,
    k: f64,
    eps: f64,
    phase: f64,
    gap: f64,
    c: f64,
    ste: Vec<SteHarmonic>,
) -> Element {
    let stiffness_harmonics = if eps != 0.0 { vec![StiffnessHarmonic { harmonic: 1, eps, phase }] } else { Vec::new() };
    Element { name: name.into(), direction: dir, stiffness: k, gap, damping: c, stiffness_harmonics, ste }
}

impl IdlerSet {
    fn check(&self) -> Result<(), ModelError> {
        for i in 0..3 {
            positive(&format!("inertia[{i}]"), self.inertia[i])?;
            positive(&format!("base_radius[{i}]"), self.base_radius[i])?;
        }
        for i in 0..2 {
            positive(&format!("mesh_stiffness[{i}]"), self.mesh_stiffness[i])?;
            finite(&format!("stiffness_variation[{i}]"), self.stiffness_variation[i])?;
            non_negative(&format!("mesh_damping[{i}]"), self.mesh_damping[i])?;
            positive(&format!("backlash[{i}]"), self.backlash[i])?;
        }
        for i in 0..2 {
            if !(self.stiffness_variation[i].abs() < self.mesh_stiffness[i]) {
                return Err(ModelError::field(
                    format!("stiffness_variation[{i}]"),
                    format!(
                        "|dk| = {} must be < the mean stiffness {}",
                        self.stiffness_variation[i], self.mesh_stiffness[i]
                    ),
                ));
            }
        }
        finite("mesh_phase", self.mesh_phase)?;
        finite("input_torque", self.input_torque)?;
        if let Some(t) = self.output_torque {
            finite("output_torque", t)?;
        }
        Ok(())
    }

    /// The generic model and its scaling.
    pub fn to_model(&self) -> Result<(Model, Mapping), ModelError> {
        self.check()?;
        let [i1, i2, i3] = self.inertia;
        let [r1, r2, r3] = self.base_radius;
        let a = [[r1 * r1 / i1 + r2 * r2 / i2, -r2 * r2 / i2], [-r2 * r2 / i2, r2 * r2 / i2 + r3 * r3 / i3]];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let ainv = [[a[1][1] / det, -a[0][1] / det], [-a[1][0] / det, a[0][0] / det]];
        let t3 = self.output_torque.unwrap_or(-self.input_torque * r3 / r1);
        let p = [r1 * self.input_torque / i1, -r3 * t3 / i3];
        let (k1, b1) = (self.mesh_stiffness[0], self.backlash[0]);
        let wn = (k1 * a[0][0]).sqrt();
        let mass =
            vec![vec![ainv[0][0] * a[0][0], ainv[0][1] * a[0][0]], vec![ainv[1][0] * a[0][0], ainv[1][1] * a[0][0]]];
        let load: Vec<f64> = (0..2).map(|i| (ainv[i][0] * p[0] + ainv[i][1] * p[1]) / (k1 * b1)).collect();
        let mut elements = Vec::new();
        for i in 0..2 {
            let phase = if i == 1 { self.mesh_phase } else { 0.0 };
            let ste = ste_terms(&format!("ste[{i}]"), &self.ste[i], b1)?;
            let mut dir = vec![0.0, 0.0];
            dir[i] = 1.0;
            elements.push(mesh_element(
                &format!("mesh{}", i + 1),
                dir,
                self.mesh_stiffness[i] / k1,
                self.stiffness_variation[i] / (2.0 * self.mesh_stiffness[i]),
                phase,
                self.backlash[i] / b1,
                self.mesh_damping[i] * wn / k1,
                ste,
            ));
        }
        let model = Model { mass, damping: vec![], stiffness: vec![], load, forcing: vec![], elements, spur_mu: None }
            .validated()?;
        let lines = vec![
            format!("q = (r1 th1 - r2 th2, r2 th2 - r3 th3) / b1, b1 = {b1:e} m"),
            format!("time unit 1 / omega_n, omega_n = sqrt(k1 A11) = {wn:.6e} rad/s"),
            format!("M = A^-1 A11 = {:?}", model.mass),
            format!("load = A^-1 p / (k1 b1) = {:?} (T3 = {t3:e} N m)", model.load),
            format!(
                "mesh1: k = 1, gap = 1, c = {:.6e}; mesh2: k = {:.6e}, gap = {:.6e}, c = {:.6e}, phase {}",
                model.elements[0].damping,
                model.elements[1].stiffness,
                model.elements[1].gap,
                model.elements[1].damping,
                self.mesh_phase
            ),
        ];
        Ok((model, Mapping { length_unit: b1, omega_n: wn, lines }))
    }
}

impl GearedRotor {
    fn check(&self) -> Result<(), ModelError> {
        for i in 0..2 {
            positive(&format!("mass[{i}]"), self.mass[i])?;
            positive(&format!("inertia[{i}]"), self.inertia[i])?;
            positive(&format!("base_radius[{i}]"), self.base_radius[i])?;
            positive(&format!("bearing_stiffness[{i}]"), self.bearing_stiffness[i])?;
            non_negative(&format!("bearing_damping[{i}]"), self.bearing_damping[i])?;
            non_negative(&format!("bearing_clearance[{i}]"), self.bearing_clearance[i])?;
            finite(&format!("torque[{i}]"), self.torque[i])?;
        }
        positive("mesh_stiffness", self.mesh_stiffness)?;
        finite("stiffness_variation", self.stiffness_variation)?;
        non_negative("mesh_damping", self.mesh_damping)?;
        positive("backlash", self.backlash)?;
        if !(self.stiffness_variation.abs() < self.mesh_stiffness) {
            return Err(ModelError::field(
                "stiffness_variation",
                format!("|dk| = {} must be < the mean stiffness {}", self.stiffness_variation, self.mesh_stiffness),
            ));
        }
        Ok(())
    }

    /// The generic model and its scaling.
    pub fn to_model(&self) -> Result<(Model, Mapping), ModelError> {
        self.check()?;
        let [ip, ig] = self.inertia;
        let [rp, rg] = self.base_radius;
        let me = ip * ig / (ip * rg * rg + ig * rp * rp);
        let ft = me * (rp * self.torque[0] / ip + rg * self.torque[1] / ig);
        let (km, b) = (self.mesh_stiffness, self.backlash);
        let wn = (km / me).sqrt();
        let mass = vec![vec![self.mass[0] / me, 0.0, 0.0], vec![0.0, self.mass[1] / me, 0.0], vec![0.0, 0.0, 1.0]];
        let mut elements = Vec::new();
        for (i, name) in ["bearing_p", "bearing_g"].iter().enumerate() {
            let mut dir = vec![0.0; 3];
            dir[i] = 1.0;
            let (k, c, gap) = (self.bearing_stiffness[i], self.bearing_damping[i], self.bearing_clearance[i]);
            elements.push(mesh_element(name, dir, k / km, 0.0, 0.0, gap / b, c * wn / km, vec![]));
        }
        let ste = ste_terms("ste", &self.ste, b)?;
        let (eps, cm) = (self.stiffness_variation / (2.0 * km), self.mesh_damping * wn / km);
        elements.push(mesh_element("mesh", vec![1.0, -1.0, 1.0], 1.0, eps, 0.0, 1.0, cm, ste));
        let load = vec![0.0, 0.0, ft / (km * b)];
        let model = Model { mass, damping: vec![], stiffness: vec![], load, forcing: vec![], elements, spur_mu: None }
            .validated()?;
        let lines = vec![
            format!("q = (y_p, y_g, r_p th_p - r_g th_g) / b, b = {b:e} m"),
            format!("m_e = {me:.6e} kg, time unit 1 / omega_n, omega_n = sqrt(k_m / m_e) = {wn:.6e} rad/s"),
            format!("M = diag(m_p, m_g, m_e) / m_e = {:?}", model.mass),
            format!("load F_T / (k_m b) = {:.6e} on the torsional coordinate", model.load[2]),
            format!(
                "bearings: k = {:.6e}, {:.6e}; gap = {:.6e}, {:.6e}; mesh c = {cm:.6e}",
                model.elements[0].stiffness, model.elements[1].stiffness, model.elements[0].gap, model.elements[1].gap
            ),
        ];
        Ok((model, Mapping { length_unit: b, omega_n: wn, lines }))
    }
}
