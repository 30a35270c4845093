//! Scalar parameters of a [`Model`] addressable by name, for continuation and maps.
//!
//! | name | meaning |
//! |---|---|
//! | `omega` | the mesh frequency (not a model field; solvers treat it apart) |
//! | `load[i]` | `F0_i` |
//! | `mass[i][j]`, `damping[i][j]`, `stiffness[i][j]` | matrix entries; off the diagonal both `(i, j)` and `(j, i)` are set, so symmetry is kept |
//! | `forcing[k].cos[i]` (`sin`, `omega2_cos`, `omega2_sin`) | entry `i` of forcing harmonic entry `k` |
//! | `E.gap`, `E.k`, `E.damping` | half-gap, mean stiffness, damper of element `E` |
//! | `E.epsH`, `E.phaseH` | stiffness variation of element `E` at harmonic `H` |
//! | `ste.E.cosH`, `ste.E.sinH` | STE of element `E` at harmonic `H` |
//! | `mu`, `f0`, `eps`, `backlash`, `fJ` (or `steJ`) | the spur pair's own names ([`crate::Model::spur_pair`] only) |
//!
//! Setting a harmonic an element does not have yet adds it (value zero before).

use crate::error::ModelError;
use crate::model::{Forcing, Model, SteHarmonic, StiffnessHarmonic};
use serde::{Deserialize, Serialize};

/// Which of the four forcing vectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForcingPart {
    Cos,
    Sin,
    Omega2Cos,
    Omega2Sin,
}

/// A field of one element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ElementField {
    Gap,
    Stiffness,
    Damping,
    /// `eps` of stiffness harmonic `h`.
    Eps(usize),
    /// phase of stiffness harmonic `h`.
    Phase(usize),
    SteCos(usize),
    SteSin(usize),
}

/// The spur pair's parameter names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpurAlias {
    Mu,
    F0,
    Eps,
    Backlash,
    /// STE amplitude `f_j`, `j >= 1`.
    Ste(usize),
}

/// An addressable scalar of a model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelParam {
    Omega,
    Load(usize),
    Mass(usize, usize),
    Damping(usize, usize),
    Stiffness(usize, usize),
    Forcing { entry: usize, part: ForcingPart, coord: usize },
    Element { element: usize, field: ElementField },
    Spur(SpurAlias),
}

fn unknown(name: &str, reason: impl Into<String>) -> ModelError {
    ModelError::UnknownParameter { name: name.into(), reason: reason.into() }
}

/// `[i]` indices at the start of `s`, e.g. `[0][1]` -> `[0, 1]`, and the rest.
fn indices(s: &str) -> Option<(Vec<usize>, &str)> {
    let mut out = Vec::new();
    let mut rest = s;
    while let Some(r) = rest.strip_prefix('[') {
        let close = r.find(']')?;
        out.push(r[..close].trim().parse().ok()?);
        rest = &r[close + 1..];
    }
    Some((out, rest))
}

fn harmonic_suffix(s: &str, prefix: &str) -> Option<usize> {
    s.strip_prefix(prefix).and_then(|h| h.parse().ok()).filter(|&h| h >= 1)
}

impl ModelParam {
    /// Parse a parameter name against `model` (indices and element names are checked).
    pub fn parse(name: &str, model: &Model) -> Result<ModelParam, ModelError> {
        let n = model.dof();
        let p = Self::parse_unchecked(name, model)?;
        let in_range = |i: usize| i < n;
        let ok = match p {
            ModelParam::Load(i) => in_range(i),
            ModelParam::Mass(i, j) | ModelParam::Damping(i, j) | ModelParam::Stiffness(i, j) => {
                in_range(i) && in_range(j)
            }
            ModelParam::Forcing { entry, coord, .. } => entry < model.forcing.len() && in_range(coord),
            ModelParam::Spur(_) => model.spur_mu.is_some(),
            _ => true,
        };
        if ok {
            Ok(p)
        } else if let ModelParam::Spur(_) = p {
            Err(unknown(name, "the spur-pair names (mu, f0, eps, backlash, fJ) apply only to the spur pair"))
        } else {
            Err(unknown(name, format!("index out of range for a model with {n} coordinates")))
        }
    }

    fn parse_unchecked(name: &str, model: &Model) -> Result<ModelParam, ModelError> {
        let s = name.trim();
        match s {
            "omega" => return Ok(ModelParam::Omega),
            "mu" => return Ok(ModelParam::Spur(SpurAlias::Mu)),
            "f0" => return Ok(ModelParam::Spur(SpurAlias::F0)),
            "eps" => return Ok(ModelParam::Spur(SpurAlias::Eps)),
            "backlash" => return Ok(ModelParam::Spur(SpurAlias::Backlash)),
            _ => {}
        }
        if let Some(j) = harmonic_suffix(s, "ste").or_else(|| harmonic_suffix(s, "f")) {
            return Ok(ModelParam::Spur(SpurAlias::Ste(j)));
        }
        for (key, make) in [("load", 1usize), ("mass", 2), ("damping", 2), ("stiffness", 2)] {
            if let Some(rest) = s.strip_prefix(key) {
                let (ix, tail) = indices(rest).ok_or_else(|| unknown(name, "bad index"))?;
                if ix.len() != make || !tail.is_empty() {
                    return Err(unknown(name, format!("`{key}` takes {make} index(es)")));
                }
                return Ok(match key {
                    "load" => ModelParam::Load(ix[0]),
                    "mass" => ModelParam::Mass(ix[0], ix[1]),
                    "damping" => ModelParam::Damping(ix[0], ix[1]),
                    _ => ModelParam::Stiffness(ix[0], ix[1]),
                });
            }
        }
        if let Some(rest) = s.strip_prefix("forcing") {
            return Self::parse_forcing(name, rest);
        }
        if let Some(rest) = s.strip_prefix("ste.") {
            let (el, field) = rest.rsplit_once('.').ok_or_else(|| unknown(name, "want ste.ELEMENT.cosH"))?;
            let element = model.element_index(el).ok_or_else(|| unknown(name, format!("no element `{el}`")))?;
            let field = if let Some(h) = harmonic_suffix(field, "cos") {
                ElementField::SteCos(h)
            } else if let Some(h) = harmonic_suffix(field, "sin") {
                ElementField::SteSin(h)
            } else {
                return Err(unknown(name, "want ste.ELEMENT.cosH or ste.ELEMENT.sinH"));
            };
            return Ok(ModelParam::Element { element, field });
        }
        let (el, field) = s.rsplit_once('.').ok_or_else(|| unknown(name, "not a known name"))?;
        let element = model.element_index(el).ok_or_else(|| unknown(name, format!("no element `{el}`")))?;
        let field = match field {
            "gap" => ElementField::Gap,
            "k" | "stiffness" => ElementField::Stiffness,
            "damping" | "c" => ElementField::Damping,
            f => {
                if let Some(h) = harmonic_suffix(f, "eps") {
                    ElementField::Eps(h)
                } else if let Some(h) = harmonic_suffix(f, "phase") {
                    ElementField::Phase(h)
                } else {
                    return Err(unknown(name, "element fields are gap, k, damping, epsH, phaseH"));
                }
            }
        };
        Ok(ModelParam::Element { element, field })
    }

    fn parse_forcing(name: &str, rest: &str) -> Result<ModelParam, ModelError> {
        let (ix, tail) = indices(rest).ok_or_else(|| unknown(name, "bad index"))?;
        let tail = tail.strip_prefix('.').ok_or_else(|| unknown(name, "want forcing[k].cos[i]"))?;
        let (part, tail) = [
            ("omega2_cos", ForcingPart::Omega2Cos),
            ("omega2_sin", ForcingPart::Omega2Sin),
            ("cos", ForcingPart::Cos),
            ("sin", ForcingPart::Sin),
        ]
        .into_iter()
        .find_map(|(k, p)| tail.strip_prefix(k).map(|t| (p, t)))
        .ok_or_else(|| unknown(name, "forcing parts are cos, sin, omega2_cos, omega2_sin"))?;
        let (ci, t2) = indices(tail).ok_or_else(|| unknown(name, "bad index"))?;
        if ix.len() != 1 || ci.len() != 1 || !t2.is_empty() {
            return Err(unknown(name, "want forcing[k].cos[i]"));
        }
        Ok(ModelParam::Forcing { entry: ix[0], part, coord: ci[0] })
    }

    /// The name [`ModelParam::parse`] reads back.
    pub fn name(&self, model: &Model) -> String {
        let el = |e: usize| model.elements.get(e).map(|x| x.name.clone()).unwrap_or_default();
        match *self {
            ModelParam::Omega => "omega".into(),
            ModelParam::Load(i) => format!("load[{i}]"),
            ModelParam::Mass(i, j) => format!("mass[{i}][{j}]"),
            ModelParam::Damping(i, j) => format!("damping[{i}][{j}]"),
            ModelParam::Stiffness(i, j) => format!("stiffness[{i}][{j}]"),
            ModelParam::Forcing { entry, part, coord } => {
                let p = match part {
                    ForcingPart::Cos => "cos",
                    ForcingPart::Sin => "sin",
                    ForcingPart::Omega2Cos => "omega2_cos",
                    ForcingPart::Omega2Sin => "omega2_sin",
                };
                format!("forcing[{entry}].{p}[{coord}]")
            }
            ModelParam::Element { element, field } => match field {
                ElementField::Gap => format!("{}.gap", el(element)),
                ElementField::Stiffness => format!("{}.k", el(element)),
                ElementField::Damping => format!("{}.damping", el(element)),
                ElementField::Eps(h) => format!("{}.eps{h}", el(element)),
                ElementField::Phase(h) => format!("{}.phase{h}", el(element)),
                ElementField::SteCos(h) => format!("ste.{}.cos{h}", el(element)),
                ElementField::SteSin(h) => format!("ste.{}.sin{h}", el(element)),
            },
            ModelParam::Spur(a) => match a {
                SpurAlias::Mu => "mu".into(),
                SpurAlias::F0 => "f0".into(),
                SpurAlias::Eps => "eps".into(),
                SpurAlias::Backlash => "backlash".into(),
                SpurAlias::Ste(j) => format!("ste{j}"),
            },
        }
    }
}

fn forcing_vec(f: &mut Forcing, part: ForcingPart) -> &mut Vec<f64> {
    match part {
        ForcingPart::Cos => &mut f.cos,
        ForcingPart::Sin => &mut f.sin,
        ForcingPart::Omega2Cos => &mut f.omega2_cos,
        ForcingPart::Omega2Sin => &mut f.omega2_sin,
    }
}

impl Model {
    /// Value of `p` (`NaN` for `omega`, which is not a model field).
    pub fn get(&self, p: ModelParam) -> f64 {
        match p {
            ModelParam::Omega => f64::NAN,
            ModelParam::Load(i) => self.load[i],
            ModelParam::Mass(i, j) => self.mass[i][j],
            ModelParam::Damping(i, j) => self.damping[i][j],
            ModelParam::Stiffness(i, j) => self.stiffness[i][j],
            ModelParam::Forcing { entry, part, coord } => {
                let f = &self.forcing[entry];
                let v = match part {
                    ForcingPart::Cos => &f.cos,
                    ForcingPart::Sin => &f.sin,
                    ForcingPart::Omega2Cos => &f.omega2_cos,
                    ForcingPart::Omega2Sin => &f.omega2_sin,
                };
                Forcing::entry(v, coord)
            }
            ModelParam::Element { element, field } => self.element_field(element, field),
            ModelParam::Spur(a) => self.spur_get(a),
        }
    }

    fn element_field(&self, element: usize, field: ElementField) -> f64 {
        let e = &self.elements[element];
        let sh = |h: usize| e.stiffness_harmonics.iter().find(|s| s.harmonic == h);
        let st = |h: usize| e.ste.iter().find(|s| s.harmonic == h);
        match field {
            ElementField::Gap => e.gap,
            ElementField::Stiffness => e.stiffness,
            ElementField::Damping => e.damping,
            ElementField::Eps(h) => sh(h).map_or(0.0, |s| s.eps),
            ElementField::Phase(h) => sh(h).map_or(0.0, |s| s.phase),
            ElementField::SteCos(h) => st(h).map_or(0.0, |s| s.cos),
            ElementField::SteSin(h) => st(h).map_or(0.0, |s| s.sin),
        }
    }

    /// Set `p` (no-op for `omega`). Does not validate: call [`Model::check_value`].
    pub fn set(&mut self, p: ModelParam, v: f64) {
        let sym = |m: &mut Vec<Vec<f64>>, i: usize, j: usize| {
            m[i][j] = v;
            m[j][i] = v;
        };
        match p {
            ModelParam::Omega => {}
            ModelParam::Load(i) => self.load[i] = v,
            ModelParam::Mass(i, j) => sym(&mut self.mass, i, j),
            ModelParam::Damping(i, j) => sym(&mut self.damping, i, j),
            ModelParam::Stiffness(i, j) => sym(&mut self.stiffness, i, j),
            ModelParam::Forcing { entry, part, coord } => {
                let vec = forcing_vec(&mut self.forcing[entry], part);
                if vec.len() <= coord {
                    vec.resize(self.mass.len(), 0.0);
                }
                vec[coord] = v;
            }
            ModelParam::Element { element, field } => self.set_element_field(element, field, v),
            ModelParam::Spur(a) => self.spur_set(a, v),
        }
    }

    fn set_element_field(&mut self, element: usize, field: ElementField, v: f64) {
        let e = &mut self.elements[element];
        let sh = |e: &mut crate::model::Element, h: usize| -> usize {
            match e.stiffness_harmonics.iter().position(|s| s.harmonic == h) {
                Some(k) => k,
                None => {
                    e.stiffness_harmonics.push(StiffnessHarmonic { harmonic: h, eps: 0.0, phase: 0.0 });
                    e.stiffness_harmonics.len() - 1
                }
            }
        };
        let st = |e: &mut crate::model::Element, h: usize| -> usize {
            match e.ste.iter().position(|s| s.harmonic == h) {
                Some(k) => k,
                None => {
                    e.ste.push(SteHarmonic { harmonic: h, cos: 0.0, sin: 0.0 });
                    e.ste.len() - 1
                }
            }
        };
        match field {
            ElementField::Gap => e.gap = v,
            ElementField::Stiffness => e.stiffness = v,
            ElementField::Damping => e.damping = v,
            ElementField::Eps(h) => {
                let k = sh(e, h);
                e.stiffness_harmonics[k].eps = v
            }
            ElementField::Phase(h) => {
                let k = sh(e, h);
                e.stiffness_harmonics[k].phase = v
            }
            ElementField::SteCos(h) => {
                let k = st(e, h);
                e.ste[k].cos = v
            }
            ElementField::SteSin(h) => {
                let k = st(e, h);
                e.ste[k].sin = v
            }
        }
    }

    /// Check that the model is still admissible after [`Model::set`] of `p`
    /// (cheap for everything but mass entries, which re-check definiteness).
    pub fn check_value(&self, p: ModelParam) -> Result<(), ModelError> {
        match p {
            ModelParam::Omega | ModelParam::Load(_) | ModelParam::Forcing { .. } => Ok(()),
            ModelParam::Damping(..) | ModelParam::Stiffness(..) => Ok(()),
            _ => crate::check::check_model(self),
        }
    }
}
