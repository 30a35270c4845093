//! Boundary curves of the generic model in the (Omega, p) plane, for any
//! addressable parameter `p` (docs/theory.md section 4.4).
//!
//! Fold curves are the minimally augmented system of [`crate::fold`] over the
//! generic harmonic balance ([`ModelPlane`]): `r(a; Omega, p) = 0, g = 0` in
//! `(a, Omega)`, `dim = n (2N + 1) + 1`. The grazing curve of element `e` on
//! the surface `u_e = s b_e` (`s = ±1`) at an extremum `tau*` of the deflection
//! `u_e = w_e^T q - s_e` is
//!
//! ```text
//! r(a; Omega, p) = 0,   u_e'(tau*) = 0,   u_e(tau*) = s b_e
//! ```
//!
//! in `y = (a, tau*, Omega)` ([`ModelGrazingSystem`]); both keep `Omega` last,
//! so [`crate::plane::trace_through`] follows them through turning points in `p`.
//! `u_e` is linear in `a` (`du_e/da_{l,j} = w_{e,l} phi_j`); the extra rows'
//! `p`-derivatives are nonzero only when `p` is the gap `b_e` or an STE
//! coefficient of element `e` (`s_e` is linear in them).

use crate::continuation::{ContinuationError, ContinuationOptions};
use crate::fold::{FoldSystem, PlaneHb};
use crate::mdof::ModelHb;
use crate::mdof_frc::{ModelCurveEvent, ModelEventKind};
use crate::plane::{trace_through, PlaneCurve};
use crate::system::{HbSystem, SystemError};
use fourier::SeriesView;
use gearmodel::{ElementField, Model, ModelParam, SpurAlias};

/// The generic model with `p` one of its [`ModelParam`]s (not `omega`).
#[derive(Clone)]
pub struct ModelPlane {
    hb: ModelHb,
    parameter: ModelParam,
    scratch: Vec<f64>,
}

impl ModelPlane {
    pub fn new(model: Model, harmonics: usize, nu: usize, parameter: ModelParam) -> Result<Self, SystemError> {
        if parameter == ModelParam::Omega {
            return Err(SystemError::InvalidParameter("the second parameter of a plane must not be omega".into()));
        }
        let hb = ModelHb::new(model, harmonics, nu)?;
        let scratch = vec![0.0; hb.dim()];
        Ok(ModelPlane { hb, parameter, scratch })
    }

    /// The model with the last evaluated `p` written into it.
    pub fn model(&self) -> &Model {
        self.hb.model()
    }

    pub fn harmonics(&self) -> usize {
        self.hb.harmonics()
    }

    pub fn nu(&self) -> usize {
        self.hb.nu()
    }
}

impl PlaneHb for ModelPlane {
    fn dim(&self) -> usize {
        self.hb.dim()
    }

    fn eval_plane(
        &mut self,
        a: &[f64],
        omega: f64,
        p: f64,
        r: &mut [f64],
        jac: &mut [f64],
        r_omega: &mut [f64],
        r_p: Option<&mut [f64]>,
    ) -> Result<(), SystemError> {
        // continuing in p at fixed omega writes p into the model; the omega pass keeps it there
        self.hb.set_parameter(self.parameter, omega);
        self.hb.evaluate(a, p, r, Some(jac), r_p)?;
        self.hb.set_parameter(ModelParam::Omega, f64::NAN);
        self.hb.evaluate(a, omega, &mut self.scratch, None, Some(r_omega))
    }
}

/// The fold system of the generic model.
pub type ModelFoldSystem = FoldSystem<ModelPlane>;

/// Slow-time coefficients of `s_e` for `N` harmonics and order `nu`, and of `ds_e/dp`.
fn ste_coeffs(model: &Model, element: usize, n: usize, nu: usize, out: &mut [f64]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    for h in &model.elements[element].ste {
        let k = h.harmonic * nu;
        if k <= n {
            out[k] += h.cos;
            out[n + k] += h.sin;
        }
    }
}

/// `(d b_e/dp, d s_e(tau)/dp, d s_e'(tau)/dp)` in slow time.
fn element_p_derivatives(parameter: ModelParam, element: usize, nu: usize, tau: f64) -> (f64, f64, f64) {
    match parameter {
        ModelParam::Element { element: k, field } if k == element => match field {
            ElementField::Gap => (1.0, 0.0, 0.0),
            ElementField::SteCos(h) => {
                let w = (h * nu) as f64;
                (0.0, (w * tau).cos(), -w * (w * tau).sin())
            }
            ElementField::SteSin(h) => {
                let w = (h * nu) as f64;
                (0.0, (w * tau).sin(), w * (w * tau).cos())
            }
            _ => (0.0, 0.0, 0.0),
        },
        ModelParam::Spur(SpurAlias::Backlash) if element == 0 => (1.0, 0.0, 0.0),
        _ => (0.0, 0.0, 0.0),
    }
}

/// The extended system of one element's grazing condition.
#[derive(Clone)]
pub struct ModelGrazingSystem {
    plane: ModelPlane,
    element: usize,
    /// `+1` for the surface `u_e = +b_e`, `-1` for `u_e = -b_e`.
    side: f64,
    r: Vec<f64>,
    jac: Vec<f64>,
    r_omega: Vec<f64>,
    r_p: Vec<f64>,
    u: Vec<f64>,
}

impl ModelGrazingSystem {
    /// Element `element` on side `side` (`±1`); `p` must not be `omega`.
    pub fn new(
        model: Model,
        harmonics: usize,
        nu: usize,
        parameter: ModelParam,
        element: usize,
        side: f64,
    ) -> Result<Self, SystemError> {
        if element >= model.elements.len() {
            return Err(SystemError::InvalidParameter(format!("element index {element} out of range")));
        }
        let plane = ModelPlane::new(model, harmonics, nu, parameter)?;
        let dim = plane.dim();
        let z = |k: usize| vec![0.0; k];
        Ok(ModelGrazingSystem {
            plane,
            element,
            side,
            r: z(dim),
            jac: z(dim * dim),
            r_omega: z(dim),
            r_p: z(dim),
            u: z(2 * harmonics + 1),
        })
    }

    /// Coefficients of `u_e` at `a` for the model's current `p`.
    fn deflection(&mut self, a: &[f64]) {
        let (n, d1) = (self.plane.harmonics(), 2 * self.plane.harmonics() + 1);
        let model = self.plane.model();
        ste_coeffs(model, self.element, n, self.plane.nu(), &mut self.u);
        self.u.iter_mut().for_each(|v| *v = -*v);
        for (l, w) in model.elements[self.element].direction.iter().enumerate() {
            for (u, al) in self.u.iter_mut().zip(&a[l * d1..(l + 1) * d1]) {
                *u += w * al;
            }
        }
    }
}

impl HbSystem for ModelGrazingSystem {
    fn dim(&self) -> usize {
        self.plane.dim() + 2
    }

    fn evaluate(
        &mut self,
        y: &[f64],
        lambda: f64,
        out: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), SystemError> {
        let dim = self.plane.dim();
        let m = dim + 2;
        if y.len() != m {
            return Err(SystemError::Dimension { got: y.len(), want: m });
        }
        let (a, tau, omega) = (&y[..dim], y[dim], y[dim + 1]);
        let r_p = if dr_dl.is_some() { Some(&mut self.r_p[..]) } else { None };
        self.plane.eval_plane(a, omega, lambda, &mut self.r, &mut self.jac, &mut self.r_omega, r_p)?;
        self.deflection(a);
        let d = SeriesView::new(&self.u).map_err(|e| SystemError::NonFinite(e.to_string()))?.eval_derivs(tau);
        let gap = self.plane.model().elements[self.element].gap;
        out[..dim].copy_from_slice(&self.r);
        out[dim] = d[1];
        out[dim + 1] = d[0] - self.side * gap;
        let (n, d1) = (self.plane.harmonics(), 2 * self.plane.harmonics() + 1);
        if let Some(jm) = jac {
            jm.iter_mut().for_each(|v| *v = 0.0);
            let direction = &self.plane.model().elements[self.element].direction;
            for j in 0..dim {
                jm[j * m..j * m + dim].copy_from_slice(&self.jac[j * dim..(j + 1) * dim]);
                let w = direction[j / d1];
                let (phi, dphi) = crate::grazing::basis(j % d1, n, tau);
                jm[j * m + dim] = w * dphi;
                jm[j * m + dim + 1] = w * phi;
            }
            jm[dim * m + dim] = d[2];
            jm[dim * m + dim + 1] = d[1];
            jm[(dim + 1) * m..(dim + 1) * m + dim].copy_from_slice(&self.r_omega);
        }
        if let Some(dl) = dr_dl {
            let (db, ds, dds) = element_p_derivatives(self.plane.parameter, self.element, self.plane.nu(), tau);
            dl[..dim].copy_from_slice(&self.r_p);
            dl[dim] = -dds;
            dl[dim + 1] = -ds - self.side * db;
        }
        Ok(())
    }
}

/// The extended system of a fold or an element's grazing boundary.
#[derive(Clone)]
pub enum ModelBoundarySystem {
    Fold(Box<ModelFoldSystem>),
    Grazing(Box<ModelGrazingSystem>),
}

impl ModelBoundarySystem {
    /// The system for the boundary through `event` (a fold or grazing event of
    /// an `Omega`-curve of `model` computed with `p = p0`) and its start point.
    pub fn start(
        model: &Model,
        parameter: ModelParam,
        p0: f64,
        event: &ModelCurveEvent,
        nu: usize,
    ) -> Result<(Self, Vec<f64>), ContinuationError> {
        let mut base = model.clone();
        base.set(parameter, p0);
        let coeffs = &event.point.coeffs;
        let harmonics = (coeffs.len() / model.dof() - 1) / 2;
        let omega = event.point.omega;
        match event.kind {
            ModelEventKind::Fold => {
                let mut sys = FoldSystem::with_system(ModelPlane::new(base, harmonics, nu, parameter)?);
                sys.reset_borders(coeffs, omega, p0)?;
                let mut y = coeffs.clone();
                y.push(omega);
                Ok((ModelBoundarySystem::Fold(Box::new(sys)), y))
            }
            ModelEventKind::Grazing => {
                let name = event.element.as_deref().unwrap_or_default();
                let element =
                    model.elements.iter().position(|e| e.name == name).ok_or_else(|| {
                        ContinuationError::Options(format!("grazing event of unknown element `{name}`"))
                    })?;
                let (extremum, side) = match event.detail.as_str() {
                    "u_min = b" => (false, 1.0),
                    "u_min = -b" => (false, -1.0),
                    "u_max = b" => (true, 1.0),
                    "u_max = -b" => (true, -1.0),
                    other => return Err(ContinuationError::Options(format!("not a grazing event: {other}"))),
                };
                let mut sys = ModelGrazingSystem::new(base, harmonics, nu, parameter, element, side)?;
                sys.deflection(coeffs);
                let e = SeriesView::new(&sys.u).map_err(|e| ContinuationError::Options(e.to_string()))?.extrema();
                let mut y = coeffs.clone();
                y.push(if extremum { e.tau_max } else { e.tau_min });
                y.push(omega);
                Ok((ModelBoundarySystem::Grazing(Box::new(sys)), y))
            }
            other => Err(ContinuationError::Options(format!("{} curves are not traced in the plane", other.as_str()))),
        }
    }

    fn inner(&mut self) -> &mut dyn HbSystem {
        match self {
            ModelBoundarySystem::Fold(s) => s.as_mut(),
            ModelBoundarySystem::Grazing(s) => s.as_mut(),
        }
    }
}

impl HbSystem for ModelBoundarySystem {
    fn dim(&self) -> usize {
        match self {
            ModelBoundarySystem::Fold(s) => s.dim(),
            ModelBoundarySystem::Grazing(s) => s.dim(),
        }
    }

    fn evaluate(
        &mut self,
        y: &[f64],
        lambda: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), SystemError> {
        self.inner().evaluate(y, lambda, r, jac, dr_dl)
    }

    fn accept(&mut self, y: &[f64], lambda: f64) {
        self.inner().accept(y, lambda)
    }
}

/// The boundary curve (fold, or grazing of the event's element) through
/// `event`, an event of an `Omega`-curve of `model` at `p = p0`: traced over
/// `within` in both directions, with a point exactly on every station.
#[allow(clippy::too_many_arguments)]
pub fn trace_model_event_through(
    model: &Model,
    parameter: ModelParam,
    p0: f64,
    event: &ModelCurveEvent,
    nu: usize,
    within: (f64, f64),
    stations: &[f64],
    opts: ContinuationOptions,
) -> Result<PlaneCurve, ContinuationError> {
    let (mut sys, y) = ModelBoundarySystem::start(model, parameter, p0, event, nu)?;
    trace_through(&mut sys, &y, p0, within, stations, opts)
}
