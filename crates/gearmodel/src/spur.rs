//! The seed model: a torsional spur pair with backlash, time-varying mesh
//! stiffness and STE (docs/theory.md section 1), and its instance of the
//! generic [`Model`]:
//!
//! ```text
//! x'' + 2 eps mu x' + (1 + 2 eps cos(Omega t)) f_b(x) = f0 - sum_j (j Omega)^2 f_j cos(j Omega t)
//! ```
//!
//! is `n = 1, M = 1, C = 2 eps mu, K = 0`, one element `mesh` with `w = 1`,
//! `k = 1`, `eps_1 = eps`, gap `b`, `s = 0`, `F0 = f0`, `U_j = -j^2 f_j`.

use crate::error::ModelError;
use crate::model::{Element, Forcing, Model, StiffnessHarmonic};
use crate::params::SpurAlias;
use serde::{Deserialize, Serialize};

/// Dimensionless model parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GearParams {
    /// Mesh-stiffness variation `eps` (stiffness `1 + 2 eps cos(Omega t)`).
    pub eps: f64,
    /// Damping `mu` (damping coefficient `2 eps mu`).
    pub mu: f64,
    /// Mean load `f0`.
    pub f0: f64,
    /// STE amplitudes `f_1..f_L`.
    pub ste: Vec<f64>,
    /// Half-backlash `b > 0`.
    pub backlash: f64,
}

impl GearParams {
    /// The source paper's baseline: `eps = 0.05, mu = 0.2, f0 = 0.9, f = [0.05, 0.02, 0.01], b = 1`.
    pub fn baseline() -> Self {
        GearParams { eps: 0.05, mu: 0.2, f0: 0.9, ste: vec![0.05, 0.02, 0.01], backlash: 1.0 }
    }

    /// Check every field: finite, `mu >= 0`, `b > 0`, `eps` with `1 - 2|eps| > 0`.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |name: &str, v: f64, want: &str| ModelError::InvalidParameter(format!("{name} = {v}: {want}"));
        for (name, v) in [("eps", self.eps), ("mu", self.mu), ("f0", self.f0), ("backlash", self.backlash)] {
            if !v.is_finite() {
                return Err(ModelError::NonFinite(format!("{name} = {v}")));
            }
        }
        if let Some((j, v)) = self.ste.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ModelError::NonFinite(format!("ste[{j}] = {v}")));
        }
        if self.mu < 0.0 {
            return Err(bad("mu", self.mu, "damping must be >= 0"));
        }
        if self.backlash <= 0.0 {
            return Err(bad("backlash", self.backlash, "half-backlash must be > 0"));
        }
        if !(2.0 * self.eps.abs() < 1.0) {
            return Err(bad("eps", self.eps, "|eps| must be < 1/2 so the mesh stiffness 1 + 2 eps cos stays positive"));
        }
        Ok(())
    }

    /// Damping coefficient `2 eps mu` of the dimensionless equation.
    pub fn damping(&self) -> f64 {
        2.0 * self.eps * self.mu
    }

    /// Value of a scalar parameter.
    pub fn get(&self, p: Parameter) -> f64 {
        match p {
            Parameter::Omega => f64::NAN,
            Parameter::Mu => self.mu,
            Parameter::F0 => self.f0,
            Parameter::Eps => self.eps,
            Parameter::Backlash => self.backlash,
            Parameter::Ste(j) => self.ste.get(j - 1).copied().unwrap_or(0.0),
        }
    }

    /// Set a scalar parameter (`Omega` is not a model parameter and is ignored).
    pub fn set(&mut self, p: Parameter, v: f64) {
        match p {
            Parameter::Omega => {}
            Parameter::Mu => self.mu = v,
            Parameter::F0 => self.f0 = v,
            Parameter::Eps => self.eps = v,
            Parameter::Backlash => self.backlash = v,
            Parameter::Ste(j) => {
                if self.ste.len() < j {
                    self.ste.resize(j, 0.0);
                }
                self.ste[j - 1] = v;
            }
        }
    }
}

/// The frequency and model parameters at continuation value `lambda`: `lambda`
/// is `Omega` itself for [`Parameter::Omega`], else the value of `parameter`
/// at the fixed frequency `omega`.
pub fn resolve_parameter(params: &GearParams, parameter: Parameter, omega: f64, lambda: f64) -> (f64, GearParams) {
    let mut p = params.clone();
    if parameter == Parameter::Omega {
        (lambda, p)
    } else {
        p.set(parameter, lambda);
        (omega, p)
    }
}

/// A scalar the gear system can be continued in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// Mesh frequency `Omega`.
    Omega,
    Mu,
    F0,
    Eps,
    Backlash,
    /// STE amplitude `f_j` (`j >= 1`).
    Ste(usize),
}

impl Parameter {
    /// The generic parameter this spur-pair name addresses on [`Model::spur_pair`].
    pub fn to_model_param(self) -> crate::params::ModelParam {
        use crate::params::ModelParam;
        match self {
            Parameter::Omega => ModelParam::Omega,
            Parameter::Mu => ModelParam::Spur(SpurAlias::Mu),
            Parameter::F0 => ModelParam::Spur(SpurAlias::F0),
            Parameter::Eps => ModelParam::Spur(SpurAlias::Eps),
            Parameter::Backlash => ModelParam::Spur(SpurAlias::Backlash),
            Parameter::Ste(j) => ModelParam::Spur(SpurAlias::Ste(j)),
        }
    }

    pub fn name(&self) -> String {
        match self {
            Parameter::Omega => "omega".into(),
            Parameter::Mu => "mu".into(),
            Parameter::F0 => "f0".into(),
            Parameter::Eps => "eps".into(),
            Parameter::Backlash => "backlash".into(),
            Parameter::Ste(j) => format!("ste{j}"),
        }
    }

    /// The parameter [`Parameter::name`] names: `omega`, `mu`, `f0`, `eps`,
    /// `backlash` or `steJ` with `J >= 1`.
    pub fn from_name(s: &str) -> Option<Parameter> {
        let named = [Parameter::Omega, Parameter::Mu, Parameter::F0, Parameter::Eps, Parameter::Backlash];
        named.into_iter().find(|p| p.name() == s).or_else(|| {
            let j: usize = s.strip_prefix("ste")?.parse().ok()?;
            (j >= 1 && Parameter::Ste(j).name() == s).then_some(Parameter::Ste(j))
        })
    }
}

impl GearParams {
    /// This spur pair as an instance of the generic model.
    pub fn to_model(&self) -> Model {
        Model::spur_pair(self)
    }
}

impl Model {
    /// The spur pair of [`GearParams`] (validated parameters give a valid model).
    pub fn spur_pair(p: &GearParams) -> Model {
        let forcing = p
            .ste
            .iter()
            .enumerate()
            .map(|(j, fj)| {
                let jf = (j + 1) as f64;
                Forcing {
                    harmonic: j + 1,
                    cos: vec![],
                    sin: vec![],
                    omega2_cos: vec![-jf * jf * fj],
                    omega2_sin: vec![],
                }
            })
            .collect();
        let mesh = Element {
            name: "mesh".into(),
            direction: vec![1.0],
            stiffness: 1.0,
            gap: p.backlash,
            damping: 0.0,
            stiffness_harmonics: vec![StiffnessHarmonic { harmonic: 1, eps: p.eps, phase: 0.0 }],
            ste: vec![],
        };
        Model {
            mass: vec![vec![1.0]],
            damping: vec![vec![p.damping()]],
            stiffness: vec![vec![0.0]],
            load: vec![p.f0],
            forcing,
            elements: vec![mesh],
            spur_mu: Some(p.mu),
        }
    }

    fn spur_eps(&self) -> f64 {
        self.elements[0].stiffness_harmonics.iter().find(|h| h.harmonic == 1).map_or(0.0, |h| h.eps)
    }

    pub(crate) fn spur_get(&self, a: SpurAlias) -> f64 {
        match a {
            SpurAlias::Mu => self.spur_mu.unwrap_or(f64::NAN),
            SpurAlias::F0 => self.load[0],
            SpurAlias::Eps => self.spur_eps(),
            SpurAlias::Backlash => self.elements[0].gap,
            SpurAlias::Ste(j) => {
                let jf = j as f64;
                self.forcing
                    .iter()
                    .find(|f| f.harmonic == j)
                    .map_or(0.0, |f| -Forcing::entry(&f.omega2_cos, 0) / (jf * jf))
            }
        }
    }

    pub(crate) fn spur_set(&mut self, a: SpurAlias, v: f64) {
        let mu = self.spur_mu.unwrap_or(0.0);
        match a {
            SpurAlias::Mu => {
                self.spur_mu = Some(v);
                self.damping[0][0] = 2.0 * self.spur_eps() * v;
            }
            SpurAlias::F0 => self.load[0] = v,
            SpurAlias::Eps => {
                self.set_eps1(v);
                self.damping[0][0] = 2.0 * v * mu;
            }
            SpurAlias::Backlash => self.elements[0].gap = v,
            SpurAlias::Ste(j) => {
                let jf = j as f64;
                let u = -jf * jf * v;
                match self.forcing.iter_mut().find(|f| f.harmonic == j) {
                    Some(f) => f.omega2_cos = vec![u],
                    None => self.forcing.push(Forcing {
                        harmonic: j,
                        cos: vec![],
                        sin: vec![],
                        omega2_cos: vec![u],
                        omega2_sin: vec![],
                    }),
                }
            }
        }
    }

    fn set_eps1(&mut self, v: f64) {
        let e = &mut self.elements[0];
        match e.stiffness_harmonics.iter_mut().find(|h| h.harmonic == 1) {
            Some(h) => h.eps = v,
            None => e.stiffness_harmonics.push(StiffnessHarmonic { harmonic: 1, eps: v, phase: 0.0 }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Parameter;

    #[test]
    fn parameter_names_round_trip_and_nothing_else_parses() {
        let all = [
            Parameter::Omega,
            Parameter::Mu,
            Parameter::F0,
            Parameter::Eps,
            Parameter::Backlash,
            Parameter::Ste(1),
            Parameter::Ste(12),
        ];
        for p in all {
            assert_eq!(Parameter::from_name(&p.name()), Some(p), "{}", p.name());
        }
        for bad in ["", "Mu", "mu ", "ste", "ste0", "ste01", "ste-1", "f1", "omega2", "backlash1"] {
            assert_eq!(Parameter::from_name(bad), None, "{bad:?}");
        }
    }
}
