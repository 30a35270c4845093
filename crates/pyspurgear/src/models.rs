//! The model classes: the spur pair, the generic model and its parts, and the
//! named physical systems mapped onto it.

use crate::arrays::{arr1, arr2};
use crate::errors::{config_error, model_error, Failure};
use crate::run::call;
use gearmodel::{GearParams, Model, ModelParam};
use pyo3::prelude::*;

/// The dimensionless spur pair with backlash (the paper's model):
/// `x'' + 2 eps mu x' + (1 + 2 eps cos(Omega t)) f(x) = f0 - sum_j (j Omega)^2 f_j cos(j Omega t)`.
///
/// Defaults are the paper's baseline. Every field is checked as the CLI checks
/// it (`InputError` naming the field: `mu`, `ste[1]`, ...).
#[pyclass(module = "spurgear._spurgear", frozen, from_py_object)]
#[derive(Clone, Debug)]
pub struct SpurPair {
    pub params: GearParams,
    /// `(equivalent mass, natural frequency)` of a physical pair.
    pub physical: Option<(f64, f64)>,
}

/// Check a spur pair as `spurgear solve` checks its flags; the field without `model.`.
pub fn check_spur(p: &GearParams, source: &str) -> Result<(), Failure> {
    validate::config::check_params(p, source).map_err(|e| config_error(e, "model."))
}

#[pymethods]
impl SpurPair {
    #[new]
    #[pyo3(signature = (eps=0.05, mu=0.2, f0=0.9, ste=vec![0.05, 0.02, 0.01], backlash=1.0))]
    fn new(py: Python<'_>, eps: f64, mu: f64, f0: f64, ste: Vec<f64>, backlash: f64) -> PyResult<Self> {
        let params = GearParams { eps, mu, f0, ste, backlash };
        call(py, || check_spur(&params, "SpurPair").map(|_| SpurPair { params, physical: None }))
    }

    /// A spur pair from physical units (the `[model.physical]` table): inertias,
    /// base radii, mesh stiffness `k` and its variation amplitude `dk`, mesh
    /// damping, driving torque, STE amplitudes and half-backlash (length).
    /// Scaled by the half-backlash and `omega_n = sqrt(k / m0)`.
    #[staticmethod]
    #[pyo3(signature = (*, inertia_a, inertia_b, radius_a, radius_b, mesh_stiffness, stiffness_variation, damping, torque_a, backlash, ste=vec![]))]
    fn from_physical(
        py: Python<'_>,
        inertia_a: f64,
        inertia_b: f64,
        radius_a: f64,
        radius_b: f64,
        mesh_stiffness: f64,
        stiffness_variation: f64,
        damping: f64,
        torque_a: f64,
        backlash: f64,
        ste: Vec<f64>,
    ) -> PyResult<Self> {
        let phys = validate::config::PhysicalModel {
            inertia_a,
            inertia_b,
            radius_a,
            radius_b,
            mesh_stiffness,
            stiffness_variation,
            damping,
            torque_a,
            ste,
            backlash,
        };
        call(py, || {
            let m = phys.to_dimensionless("SpurPair.from_physical").map_err(|e| config_error(e, "model.physical."))?;
            check_spur(&m.params, "SpurPair.from_physical")?;
            Ok(SpurPair { params: m.params, physical: Some((m.equivalent_mass, m.natural_frequency)) })
        })
    }

    #[getter]
    fn eps(&self) -> f64 {
        self.params.eps
    }
    #[getter]
    fn mu(&self) -> f64 {
        self.params.mu
    }
    #[getter]
    fn f0(&self) -> f64 {
        self.params.f0
    }
    #[getter]
    fn backlash(&self) -> f64 {
        self.params.backlash
    }
    /// STE amplitudes `f_1..f_L`, float64 array of shape `(L,)`.
    #[getter]
    fn ste<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        arr1(py, &self.params.ste)
    }
    /// Equivalent mass `m0` of a pair made by `from_physical` (else `None`).
    #[getter]
    fn equivalent_mass(&self) -> Option<f64> {
        self.physical.map(|p| p.0)
    }
    /// Natural frequency `omega_n` (rad/s) of a pair made by `from_physical` (else `None`).
    #[getter]
    fn natural_frequency(&self) -> Option<f64> {
        self.physical.map(|p| p.1)
    }

    /// A copy with one parameter changed (`mu`, `f0`, `eps`, `backlash`, `ste1`, ...).
    fn with_param(&self, py: Python<'_>, name: &str, value: f64) -> PyResult<Self> {
        call(py, || {
            let par = spur_parameter(name)?;
            let mut p = self.params.clone();
            p.set(par, value);
            check_spur(&p, "SpurPair").map(|_| SpurPair { params: p, physical: self.physical })
        })
    }

    /// The same pair as a `GeneralModel` (one coordinate, one element `mesh`).
    fn to_general(&self) -> GeneralModel {
        GeneralModel { model: self.params.to_model(), kind: "spur_pair".into(), mapping: Vec::new() }
    }

    fn __repr__(&self) -> String {
        let p = &self.params;
        format!("SpurPair(eps={}, mu={}, f0={}, ste={:?}, backlash={})", p.eps, p.mu, p.f0, p.ste, p.backlash)
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyRef<SpurPair>>().is_ok_and(|o| o.params == self.params)
    }
}

/// A spur-pair parameter name as the configs spell it (not `omega`).
pub fn spur_parameter(name: &str) -> Result<ihbm::Parameter, Failure> {
    match validate::config::parse_parameter(name) {
        Some(ihbm::Parameter::Omega) | None => Err(Failure::input(
            "parameter",
            format!("parameter `{name}`: expected mu, f0, eps, backlash or ste1..ste64"),
        )),
        Some(p) => Ok(p),
    }
}

/// A clearance element (a mesh, a bearing clearance) or, with `gap = 0`, a
/// linear spring, acting on the deflection `u = direction . q - s(tau)`.
///
/// `stiffness_harmonics`: `(harmonic, eps)` or `(harmonic, eps, phase)` tuples,
/// the variation `k (1 + sum 2 eps cos(h tau + phase))`; `ste`: `(harmonic, cos, sin)`.
#[pyclass(module = "spurgear._spurgear", frozen, from_py_object)]
#[derive(Clone, Debug)]
pub struct Element {
    pub inner: gearmodel::Element,
}

#[pymethods]
impl Element {
    #[new]
    #[pyo3(signature = (name, direction, stiffness, gap, damping=0.0, stiffness_harmonics=vec![], ste=vec![]))]
    fn new(
        name: String,
        direction: Vec<f64>,
        stiffness: f64,
        gap: f64,
        damping: f64,
        stiffness_harmonics: Vec<Vec<f64>>,
        ste: Vec<(usize, f64, f64)>,
    ) -> PyResult<Self> {
        let mut sh = Vec::new();
        for (k, h) in stiffness_harmonics.iter().enumerate() {
            let harmonic = match h.first() {
                Some(&v) if v >= 1.0 && v.fract() == 0.0 && (2..=3).contains(&h.len()) => v as usize,
                _ => {
                    let msg = format!("stiffness_harmonics[{k}]: expected (harmonic >= 1, eps[, phase]), got {h:?}");
                    return Python::attach(|py| {
                        Err(Failure::input(format!("stiffness_harmonics[{k}]"), msg).into_pyerr(py))
                    });
                }
            };
            sh.push(gearmodel::StiffnessHarmonic { harmonic, eps: h[1], phase: h.get(2).copied().unwrap_or(0.0) });
        }
        let ste = ste.into_iter().map(|(harmonic, cos, sin)| gearmodel::SteHarmonic { harmonic, cos, sin }).collect();
        Ok(Element {
            inner: gearmodel::Element { name, direction, stiffness, gap, damping, stiffness_harmonics: sh, ste },
        })
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }
    #[getter]
    fn direction<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        arr1(py, &self.inner.direction)
    }
    #[getter]
    fn stiffness(&self) -> f64 {
        self.inner.stiffness
    }
    #[getter]
    fn gap(&self) -> f64 {
        self.inner.gap
    }
    #[getter]
    fn damping(&self) -> f64 {
        self.inner.damping
    }
    fn __repr__(&self) -> String {
        let e = &self.inner;
        format!("Element(name={:?}, direction={:?}, stiffness={}, gap={})", e.name, e.direction, e.stiffness, e.gap)
    }
}

/// One harmonic `j` of the forcing, vectors over the coordinates:
/// `cos cos(j tau) + sin sin(j tau) + Omega^2 (omega2_cos cos(j tau) + omega2_sin sin(j tau))`.
#[pyclass(module = "spurgear._spurgear", frozen, from_py_object)]
#[derive(Clone, Debug)]
pub struct Forcing {
    pub inner: gearmodel::Forcing,
}

#[pymethods]
impl Forcing {
    #[new]
    #[pyo3(signature = (harmonic, cos=vec![], sin=vec![], omega2_cos=vec![], omega2_sin=vec![]))]
    fn new(harmonic: usize, cos: Vec<f64>, sin: Vec<f64>, omega2_cos: Vec<f64>, omega2_sin: Vec<f64>) -> Self {
        Forcing { inner: gearmodel::Forcing { harmonic, cos, sin, omega2_cos, omega2_sin } }
    }
    #[getter]
    fn harmonic(&self) -> usize {
        self.inner.harmonic
    }
    fn __repr__(&self) -> String {
        format!("{:?}", self.inner)
    }
}

/// The generic piecewise-linear model in `n` coordinates (docs/theory.md section 7):
/// `M q'' + C q' + K q + sum_e w_e [g_e(tau) f_b(u_e) + c_e u_e'] = F(tau)`.
///
/// `mass`, `damping`, `stiffness`: `(n, n)` array-likes (damping and stiffness
/// default to zero); `load`: `(n,)`; `elements`: `Element`s; `forcing`: `Forcing`s.
/// Checked on construction (`InputError` naming the field, e.g. `element[1].direction`).
#[pyclass(module = "spurgear._spurgear", frozen, from_py_object)]
#[derive(Clone, Debug)]
pub struct GeneralModel {
    pub model: Model,
    /// `general`, `idler`, `geared_rotor` or `spur_pair`.
    pub kind: String,
    /// How a physical model was scaled (empty for `general`).
    pub mapping: Vec<String>,
}

#[pymethods]
impl GeneralModel {
    #[new]
    #[pyo3(signature = (mass, load, damping=None, stiffness=None, elements=vec![], forcing=vec![]))]
    fn new(
        py: Python<'_>,
        mass: Vec<Vec<f64>>,
        load: Vec<f64>,
        damping: Option<Vec<Vec<f64>>>,
        stiffness: Option<Vec<Vec<f64>>>,
        elements: Vec<Element>,
        forcing: Vec<Forcing>,
    ) -> PyResult<Self> {
        let model = Model {
            mass,
            damping: damping.unwrap_or_default(),
            stiffness: stiffness.unwrap_or_default(),
            load,
            forcing: forcing.into_iter().map(|f| f.inner).collect(),
            elements: elements.into_iter().map(|e| e.inner).collect(),
            spur_mu: None,
        };
        call(py, || model.validated().map_err(model_error)).map(|model| GeneralModel {
            model,
            kind: "general".into(),
            mapping: Vec::new(),
        })
    }

    /// Number of coordinates `n`.
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }
    /// `general`, `idler`, `geared_rotor` or `spur_pair`.
    #[getter]
    fn kind(&self) -> String {
        self.kind.clone()
    }
    /// How a physical model was made dimensionless, one line per entry.
    #[getter]
    fn mapping(&self) -> Vec<String> {
        self.mapping.clone()
    }
    /// Element names, in order (the columns of per-element results).
    #[getter]
    fn element_names(&self) -> Vec<String> {
        self.model.elements.iter().map(|e| e.name.clone()).collect()
    }
    #[getter]
    fn mass<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.model.mass)
    }
    #[getter]
    fn damping<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.model.damping)
    }
    #[getter]
    fn stiffness<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, &self.model.stiffness)
    }
    #[getter]
    fn load<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        arr1(py, &self.model.load)
    }
    /// The elements as `Element` objects.
    #[getter]
    fn elements(&self) -> Vec<Element> {
        self.model.elements.iter().map(|e| Element { inner: e.clone() }).collect()
    }

    /// The value of an addressable parameter (`load[0]`, `mesh1.gap`, `mass[0][1]`, ...).
    fn get(&self, py: Python<'_>, name: &str) -> PyResult<f64> {
        call(py, || ModelParam::parse(name, &self.model).map(|p| self.model.get(p)).map_err(model_error))
    }

    /// A copy with one addressable parameter changed, checked again.
    fn with_param(&self, py: Python<'_>, name: &str, value: f64) -> PyResult<Self> {
        call(py, || {
            let p = ModelParam::parse(name, &self.model).map_err(model_error)?;
            let mut m = self.model.clone();
            m.set(p, value);
            let model = m.validated().map_err(model_error)?;
            Ok(GeneralModel { model, kind: self.kind.clone(), mapping: self.mapping.clone() })
        })
    }

    /// The model as the JSON of a `[model.general]` table (the serde layout).
    fn to_json(&self, py: Python<'_>) -> PyResult<String> {
        call(py, || serde_json::to_string(&self.model).map_err(|e| Failure::Solver(e.to_string())))
    }

    fn __repr__(&self) -> String {
        format!("GeneralModel(kind={:?}, dof={}, elements={:?})", self.kind, self.model.dof(), self.element_names())
    }
}

fn matrix<'py>(py: Python<'py>, m: &[Vec<f64>]) -> PyResult<Bound<'py, PyAny>> {
    arr2(py, &m.concat(), m.len())
}

/// STE terms `(harmonic, cos, sin)` as Python passes them.
type SteList = Vec<(usize, f64, f64)>;

fn ste_terms(terms: SteList) -> Vec<gearmodel::SteTerm> {
    terms.into_iter().map(|(harmonic, cos, sin)| gearmodel::SteTerm { harmonic, cos, sin }).collect()
}

fn named(
    py: Python<'_>,
    kind: &str,
    r: Result<(Model, gearmodel::Mapping), gearmodel::ModelError>,
) -> PyResult<GeneralModel> {
    call(py, || {
        let (model, map) = r.map_err(model_error)?;
        Ok(GeneralModel { model, kind: kind.into(), mapping: map.lines })
    })
}

/// An idler set (driver 1, idler 2, driven 3) in physical units, as a
/// `GeneralModel` (2 coordinates, elements `mesh1`, `mesh2`), scaled by mesh 1's
/// half-backlash and `omega_n = sqrt(k1 A11)`. `ste`: per mesh, `(harmonic, cos, sin)` in metres.
#[pyfunction(name = "Idler")]
#[pyo3(signature = (*, inertia, base_radius, mesh_stiffness, stiffness_variation, mesh_damping, input_torque, backlash, mesh_phase=0.0, output_torque=None, ste=(vec![], vec![])))]
pub fn idler(
    py: Python<'_>,
    inertia: [f64; 3],
    base_radius: [f64; 3],
    mesh_stiffness: [f64; 2],
    stiffness_variation: [f64; 2],
    mesh_damping: [f64; 2],
    input_torque: f64,
    backlash: [f64; 2],
    mesh_phase: f64,
    output_torque: Option<f64>,
    ste: (SteList, SteList),
) -> PyResult<GeneralModel> {
    let set = gearmodel::IdlerSet {
        inertia,
        base_radius,
        mesh_stiffness,
        stiffness_variation,
        mesh_phase,
        mesh_damping,
        input_torque,
        output_torque,
        backlash,
        ste: [ste_terms(ste.0), ste_terms(ste.1)],
    };
    named(py, "idler", set.to_model())
}

/// A geared rotor (pinion and gear on bearings with radial clearances) in
/// physical units, as a `GeneralModel` (3 coordinates `y_p, y_g, u`, elements
/// `bearing_p`, `bearing_g`, `mesh`), scaled by the backlash and `omega_n = sqrt(k_m / m_e)`.
#[pyfunction(name = "GearedRotor")]
#[pyo3(signature = (*, mass, inertia, base_radius, bearing_stiffness, bearing_damping, bearing_clearance, mesh_stiffness, stiffness_variation, mesh_damping, backlash, torque, ste=vec![]))]
pub fn geared_rotor(
    py: Python<'_>,
    mass: [f64; 2],
    inertia: [f64; 2],
    base_radius: [f64; 2],
    bearing_stiffness: [f64; 2],
    bearing_damping: [f64; 2],
    bearing_clearance: [f64; 2],
    mesh_stiffness: f64,
    stiffness_variation: f64,
    mesh_damping: f64,
    backlash: f64,
    torque: [f64; 2],
    ste: Vec<(usize, f64, f64)>,
) -> PyResult<GeneralModel> {
    let rotor = gearmodel::GearedRotor {
        mass,
        inertia,
        base_radius,
        bearing_stiffness,
        bearing_damping,
        bearing_clearance,
        mesh_stiffness,
        stiffness_variation,
        mesh_damping,
        backlash,
        torque,
        ste: ste_terms(ste),
    };
    named(py, "geared_rotor", rotor.to_model())
}

/// Either model, as the solvers take it.
#[derive(Clone, Debug)]
pub enum AnyModel {
    Spur(GearParams),
    General(Model),
}

impl AnyModel {
    /// The model behind a Python `SpurPair` or `GeneralModel`.
    pub fn from_py(obj: &Bound<'_, PyAny>) -> Result<AnyModel, Failure> {
        if let Ok(s) = obj.extract::<PyRef<SpurPair>>() {
            return Ok(AnyModel::Spur(s.params.clone()));
        }
        if let Ok(g) = obj.extract::<PyRef<GeneralModel>>() {
            return Ok(AnyModel::General(g.model.clone()));
        }
        Err(Failure::input("model", "model: expected a SpurPair or a GeneralModel (Idler, GearedRotor)"))
    }
}
