//! Fold (jump) curves in the (Omega, p) plane by two-parameter continuation.
//!
//! A fold of the frequency response is a solution at which the Jacobian
//! `J = dr/da` is singular. In the minimally augmented form (Govaerts) the
//! scalar `g` is defined by the bordered system
//!
//! ```text
//! [ J    b ] [ v ]   [ 0 ]          [ J^T  c ] [ w ]   [ 0 ]
//! [ c^T  0 ] [ g ] = [ 1 ],         [ b^T  0 ] [ g ] = [ 1 ]
//! ```
//!
//! and `g = 0` exactly where `J` is singular (with `v`, `w` its right and left
//! null vectors), so the fold curve is `r(a; Omega, p) = 0, g(a; Omega, p) = 0`:
//! `2N + 2` equations in the unknowns `y = (a, Omega)` for each `p`. Its
//! derivatives are `g_z = -w^T J_z v`; the second derivatives of `r` they need
//! are taken as a central difference of the analytic Jacobian along `v`,
//! `J_a[v] ~ (J(a + h v) - J(a - h v)) / 2h`, which by symmetry of the
//! Hessian also gives `w^T J_a v` as the row `w^T J_a[v]`. The borders are
//! reset to the current null vectors at every accepted point, so the bordered
//! matrix stays well conditioned along the curve. Only the corrector's
//! Jacobian is approximate; the located curve solves `r = 0, g = 0` to the
//! corrector tolerance.
//!
//! The system is generic over [`PlaneHb`], a harmonic-balance system in the
//! two parameters `(Omega, p)`: [`SpurPlane`] for the spur pair, and
//! [`crate::mdof_plane::ModelPlane`] for the generic model.
//!
//! Where a fold curve meets a grazing curve the closed-form `J` is not
//! differentiable (a contact interval is born); the trace stops there
//! (`StepBelowMinimum`).

use crate::continuation::ContinuationError;
use crate::dense::DenseLu;
use crate::frc::{CurveEvent, EventKind};
use crate::gear::{GearHb, GearParams, Parameter};
use crate::system::{HbSystem, SystemError};

/// Relative step of the difference quotient of `J` along the null vector.
const FD_STEP: f64 = 1e-5;

/// A harmonic-balance system `r(a; Omega, p)` in two parameters.
pub trait PlaneHb {
    /// Number of unknowns `a`.
    fn dim(&self) -> usize;
    /// `r`, `J = dr/da` and `r_Omega` at `(a, Omega, p)`, and `r_p` when asked.
    fn eval_plane(
        &mut self,
        a: &[f64],
        omega: f64,
        p: f64,
        r: &mut [f64],
        jac: &mut [f64],
        r_omega: &mut [f64],
        r_p: Option<&mut [f64]>,
    ) -> Result<(), SystemError>;
}

/// The spur pair with `p` one of its [`Parameter`]s.
#[derive(Clone)]
pub struct SpurPlane {
    hb: GearHb,
    parameter: Parameter,
    scratch: Vec<f64>,
}

impl SpurPlane {
    pub fn new(params: GearParams, harmonics: usize, nu: usize, parameter: Parameter) -> Result<Self, SystemError> {
        let hb = GearHb::new(params, harmonics, nu)?;
        let scratch = vec![0.0; hb.dim()];
        Ok(SpurPlane { hb, parameter, scratch })
    }
}

impl PlaneHb for SpurPlane {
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
        self.hb.params.set(self.parameter, p);
        self.hb.set_parameter(Parameter::Omega, omega);
        self.hb.evaluate(a, omega, r, Some(jac), Some(r_omega))?;
        if let Some(r_p) = r_p {
            self.hb.set_parameter(self.parameter, omega);
            self.hb.evaluate(a, p, &mut self.scratch, None, Some(r_p))?;
        }
        Ok(())
    }
}

/// The minimally augmented fold system with `p` as continuation parameter.
#[derive(Clone)]
pub struct FoldSystem<H: PlaneHb = SpurPlane> {
    hb: H,
    /// Border column `b` (approximate left null vector) and row `c` (right).
    b: Vec<f64>,
    c: Vec<f64>,
    lu: DenseLu,
    bordered: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
    r: Vec<f64>,
    jac: Vec<f64>,
    r_omega: Vec<f64>,
    r_p: Vec<f64>,
    // at a +- h v
    jac_pm: [Vec<f64>; 2],
    r_omega_pm: [Vec<f64>; 2],
    r_p_pm: [Vec<f64>; 2],
    scratch_a: Vec<f64>,
    scratch_r: Vec<f64>,
}

impl FoldSystem<SpurPlane> {
    /// A fold system of the spur pair for `harmonics`, `nu`; borders from [`FoldSystem::reset_borders`].
    pub fn new(params: GearParams, harmonics: usize, nu: usize, parameter: Parameter) -> Result<Self, SystemError> {
        Ok(FoldSystem::with_system(SpurPlane::new(params, harmonics, nu, parameter)?))
    }
}

impl<H: PlaneHb> FoldSystem<H> {
    /// The fold system of `hb`, borders the first unit vector until [`FoldSystem::reset_borders`].
    pub fn with_system(hb: H) -> Self {
        let dim = hb.dim();
        let z = || vec![0.0; dim];
        let mut c = z();
        c[0] = 1.0;
        FoldSystem {
            hb,
            b: c.clone(),
            c,
            lu: DenseLu::new(dim + 1),
            bordered: vec![0.0; (dim + 1) * (dim + 1)],
            v: vec![0.0; dim + 1],
            w: vec![0.0; dim + 1],
            r: z(),
            jac: vec![0.0; dim * dim],
            r_omega: z(),
            r_p: z(),
            jac_pm: [vec![0.0; dim * dim], vec![0.0; dim * dim]],
            r_omega_pm: [z(), z()],
            r_p_pm: [z(), z()],
            scratch_a: z(),
            scratch_r: z(),
        }
    }

    /// The right and left null vectors `(v, w)` of the last evaluation (length `2N + 1`).
    pub fn null_vectors(&self) -> (&[f64], &[f64]) {
        let dim = self.hb.dim();
        (&self.v[..dim], &self.w[..dim])
    }

    /// `r`, `J`, `r_Omega` and (when `with_p`) `r_p` at `(a, Omega, p)`: into
    /// `r`, `jac`, `r_omega`, `r_p`, or with `slot = Some(k)` into the `k`-th of
    /// the `_pm` buffers (the points `a +- h v`).
    fn eval_at(&mut self, a: &[f64], omega: f64, p: f64, slot: Option<usize>, with_p: bool) -> Result<(), SystemError> {
        let (r, jac, r_omega, r_p) = match slot {
            None => (&mut self.r, &mut self.jac, &mut self.r_omega, &mut self.r_p),
            Some(k) => (&mut self.scratch_r, &mut self.jac_pm[k], &mut self.r_omega_pm[k], &mut self.r_p_pm[k]),
        };
        self.hb.eval_plane(a, omega, p, r, jac, r_omega, if with_p { Some(r_p) } else { None })
    }

    /// Factor the bordered matrix of `self.jac` and solve for `(v, g)` and `(w, g)`.
    fn null_solve(&mut self) -> Result<f64, SystemError> {
        let dim = self.hb.dim();
        let m = dim + 1;
        for j in 0..dim {
            self.bordered[j * m..j * m + dim].copy_from_slice(&self.jac[j * dim..(j + 1) * dim]);
            self.bordered[j * m + dim] = self.c[j];
        }
        self.bordered[dim * m..dim * m + dim].copy_from_slice(&self.b);
        self.bordered[dim * m + dim] = 0.0;
        let singular = |e: crate::dense::DenseError| SystemError::NonFinite(format!("fold bordered system: {e}"));
        self.lu.factor(&self.bordered, 1e-15).map_err(singular)?;
        self.v.iter_mut().for_each(|x| *x = 0.0);
        self.v[dim] = 1.0;
        self.lu.solve_factored(&mut self.v, false).map_err(singular)?;
        self.w.iter_mut().for_each(|x| *x = 0.0);
        self.w[dim] = 1.0;
        self.lu.solve_factored(&mut self.w, true).map_err(singular)?;
        Ok(self.v[dim])
    }

    /// Set the borders to the null vectors of `J` at `(a, Omega, p)`: two steps of
    /// inverse iteration on `J` and `J^T` (nearly singular near a fold).
    pub fn reset_borders(&mut self, a: &[f64], omega: f64, p: f64) -> Result<(), SystemError> {
        let dim = self.hb.dim();
        self.eval_at(a, omega, p, None, false)?;
        let mut lu = DenseLu::new(dim);
        if lu.factor(&self.jac, 0.0).is_err() {
            // exactly singular to rounding: keep the current borders, the bordered system is regular
            return Ok(());
        }
        for (border, transpose) in [(0usize, false), (1, true)] {
            let mut x = vec![1.0; dim];
            for _ in 0..2 {
                if lu.solve_factored(&mut x, transpose).is_err() {
                    return Ok(());
                }
                let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
                x.iter_mut().for_each(|v| *v /= norm);
            }
            if border == 0 {
                self.c.copy_from_slice(&x);
            } else {
                self.b.copy_from_slice(&x);
            }
        }
        Ok(())
    }
}

fn normalise_into(dst: &mut [f64], src: &[f64]) {
    let norm = src.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm > 0.0 && norm.is_finite() {
        dst.iter_mut().zip(src).for_each(|(d, s)| *d = s / norm);
    }
}

impl<H: PlaneHb> HbSystem for FoldSystem<H> {
    fn dim(&self) -> usize {
        self.hb.dim() + 1
    }

    fn evaluate(
        &mut self,
        y: &[f64],
        lambda: f64,
        out: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), SystemError> {
        let dim = self.hb.dim();
        let m = dim + 1;
        if y.len() != m {
            return Err(SystemError::Dimension { got: y.len(), want: m });
        }
        let (a, omega) = (&y[..dim], y[dim]);
        let need_derivs = jac.is_some() || dr_dl.is_some();
        self.eval_at(a, omega, lambda, None, dr_dl.is_some())?;
        let g = self.null_solve()?;
        out[..dim].copy_from_slice(&self.r);
        out[dim] = g;
        if !need_derivs {
            return Ok(());
        }
        // J, r_Omega, r_p at a +- h v
        let vmax = self.v[..dim].iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let amax = a.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        let h = FD_STEP * amax / vmax.max(f64::MIN_POSITIVE);
        for (k, sign) in [(0usize, 1.0), (1, -1.0)] {
            for i in 0..dim {
                self.scratch_a[i] = a[i] + sign * h * self.v[i];
            }
            let shifted = std::mem::take(&mut self.scratch_a);
            let res = self.eval_at(&shifted, omega, lambda, Some(k), dr_dl.is_some());
            self.scratch_a = shifted;
            res?;
        }
        let w = &self.w[..dim];
        let dot_diff = |plus: &[f64], minus: &[f64]| -> f64 {
            -w.iter().zip(plus.iter().zip(minus)).map(|(wi, (p, q))| wi * (p - q)).sum::<f64>() / (2.0 * h)
        };
        if let Some(jm) = jac {
            for j in 0..dim {
                jm[j * m..j * m + dim].copy_from_slice(&self.jac[j * dim..(j + 1) * dim]);
                let col = j * dim..(j + 1) * dim;
                jm[j * m + dim] = dot_diff(&self.jac_pm[0][col.clone()], &self.jac_pm[1][col]);
            }
            jm[dim * m..dim * m + dim].copy_from_slice(&self.r_omega);
            jm[dim * m + dim] = dot_diff(&self.r_omega_pm[0], &self.r_omega_pm[1]);
        }
        if let Some(dl) = dr_dl {
            dl[..dim].copy_from_slice(&self.r_p);
            dl[dim] = dot_diff(&self.r_p_pm[0], &self.r_p_pm[1]);
        }
        Ok(())
    }

    fn accept(&mut self, y: &[f64], lambda: f64) {
        let dim = self.hb.dim();
        if self.eval_at(&y[..dim], y[dim], lambda, None, false).is_ok() && self.null_solve().is_ok() {
            let (v, w) = (self.v[..dim].to_vec(), self.w[..dim].to_vec());
            normalise_into(&mut self.c, &v);
            normalise_into(&mut self.b, &w);
        }
    }
}

/// The fold system and its start point `(a, Omega)` at a fold event of an
/// `Omega`-curve computed at parameter value `p0`.
pub fn start(
    params: &GearParams,
    parameter: Parameter,
    p0: f64,
    event: &CurveEvent,
    nu: usize,
) -> Result<(FoldSystem, Vec<f64>), ContinuationError> {
    if event.kind != EventKind::Fold {
        return Err(ContinuationError::Options(format!("not a fold event: {:?} {}", event.kind, event.detail)));
    }
    let n = (event.coeffs.len() - 1) / 2;
    let mut base = params.clone();
    base.set(parameter, p0);
    let mut sys = FoldSystem::new(base, n, nu, parameter)?;
    sys.reset_borders(&event.coeffs, event.omega, p0)?;
    let mut y = event.coeffs.clone();
    y.push(event.omega);
    Ok((sys, y))
}
