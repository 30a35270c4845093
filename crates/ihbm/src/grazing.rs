//! Grazing curves in the (Omega, p) plane by two-parameter continuation.
//!
//! A grazing orbit touches a switching surface at its extremum: with `tau*`
//! the time of the minimum (or maximum),
//!
//! ```text
//! r(a; Omega, p) = 0,   x'(tau*) = 0,   x(tau*) = ±b
//! ```
//!
//! is `2N + 3` equations in the `2N + 3` unknowns `(a, tau*, Omega)` for each
//! value of `p`. [`GrazingSystem`] wraps them as an [`HbSystem`] with `p` as
//! the continuation parameter, so the pseudo-arclength driver traces the
//! regime boundary (an impact-regime edge of a design map) as a curve to
//! solver accuracy, through turning points in `p`.

use crate::continuation::ContinuationError;
use crate::frc::CurveEvent;
use crate::gear::{GearHb, GearParams, Parameter};
use crate::system::{HbSystem, SystemError};
use fourier::SeriesView;

/// The extended system for one grazing condition.
#[derive(Clone)]
pub struct GrazingSystem {
    hb: GearHb,
    parameter: Parameter,
    /// `+1` for the surface `x = +b`, `-1` for `x = -b`.
    side: f64,
    r: Vec<f64>,
    jac: Vec<f64>,
    d_omega: Vec<f64>,
    d_p: Vec<f64>,
}

impl GrazingSystem {
    pub fn new(
        params: GearParams,
        harmonics: usize,
        nu: usize,
        parameter: Parameter,
        side: f64,
    ) -> Result<Self, SystemError> {
        let dim = 2 * harmonics + 1;
        Ok(GrazingSystem {
            hb: GearHb::new(params, harmonics, nu)?,
            parameter,
            side,
            r: vec![0.0; dim],
            jac: vec![0.0; dim * dim],
            d_omega: vec![0.0; dim],
            d_p: vec![0.0; dim],
        })
    }
}

/// `(phi_j(tau), phi_j'(tau))` for the series layout with `n` harmonics.
pub(crate) fn basis(j: usize, n: usize, tau: f64) -> (f64, f64) {
    if j == 0 {
        (1.0, 0.0)
    } else if j <= n {
        let k = j as f64;
        ((k * tau).cos(), -k * (k * tau).sin())
    } else {
        let k = (j - n) as f64;
        ((k * tau).sin(), k * (k * tau).cos())
    }
}

impl HbSystem for GrazingSystem {
    fn dim(&self) -> usize {
        self.hb.dim() + 2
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
        let n = self.hb.harmonics();
        let m = dim + 2;
        if y.len() != m {
            return Err(SystemError::Dimension { got: y.len(), want: m });
        }
        let (a, tau, omega) = (&y[..dim], y[dim], y[dim + 1]);
        // r, J and dr/dOmega at parameter value lambda
        self.hb.params.set(self.parameter, lambda);
        self.hb.set_parameter(Parameter::Omega, omega);
        self.hb.evaluate(a, omega, &mut self.r, Some(&mut self.jac), Some(&mut self.d_omega))?;
        let x = SeriesView::new(a).map_err(|e| SystemError::NonFinite(e.to_string()))?;
        let d = x.eval_derivs(tau);
        let level = self.side * self.hb.params.backlash;
        out[..dim].copy_from_slice(&self.r);
        out[dim] = d[1];
        out[dim + 1] = d[0] - level;
        if let Some(jm) = jac {
            jm.iter_mut().for_each(|v| *v = 0.0);
            for j in 0..dim {
                jm[j * m..j * m + dim].copy_from_slice(&self.jac[j * dim..(j + 1) * dim]);
                let (phi, dphi) = basis(j, n, tau);
                jm[j * m + dim] = dphi;
                jm[j * m + dim + 1] = phi;
            }
            jm[dim * m + dim] = d[2];
            jm[dim * m + dim + 1] = d[1];
            jm[(dim + 1) * m..(dim + 1) * m + dim].copy_from_slice(&self.d_omega);
        }
        if let Some(dl) = dr_dl {
            self.hb.set_parameter(self.parameter, omega);
            self.hb.evaluate(a, lambda, &mut self.r, None, Some(&mut self.d_p))?;
            dl[..dim].copy_from_slice(&self.d_p);
            dl[dim] = 0.0;
            dl[dim + 1] = if self.parameter == Parameter::Backlash { -self.side } else { 0.0 };
        }
        Ok(())
    }
}

/// The grazing system and its start point `(a, tau*, Omega)` at a grazing
/// event of an `Omega`-curve computed at parameter value `p0`.
pub fn start(
    params: &GearParams,
    parameter: Parameter,
    p0: f64,
    event: &CurveEvent,
    nu: usize,
) -> Result<(GrazingSystem, Vec<f64>), ContinuationError> {
    let n = (event.coeffs.len() - 1) / 2;
    let x = SeriesView::new(&event.coeffs).map_err(|e| ContinuationError::Options(e.to_string()))?;
    let e = x.extrema();
    let (tau, side) = match event.detail.as_str() {
        "x_min = b" => (e.tau_min, 1.0),
        "x_min = -b" => (e.tau_min, -1.0),
        "x_max = b" => (e.tau_max, 1.0),
        other => return Err(ContinuationError::Options(format!("not a grazing event: {other}"))),
    };
    let mut base = params.clone();
    base.set(parameter, p0);
    let sys = GrazingSystem::new(base, n, nu, parameter, side)?;
    let mut y = event.coeffs.clone();
    y.push(tau);
    y.push(event.omega);
    Ok((sys, y))
}
