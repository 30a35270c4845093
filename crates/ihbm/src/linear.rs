//! Exact solutions when the teeth never separate (`x > b` throughout).
//!
//! Then `f(x) = x - b` and the model is the linear Hill equation
//! `x'' + c x' + (1 + 2 eps cos(Omega t)) (x - b) = f0 - sum_j (j Omega)^2 f_j cos(j Omega t)`.

use crate::gear::GearParams;
use fourier::FourierSeries;

/// The closed-form steady state for `eps = 0` (no parametric excitation), in the
/// slow time of order `nu` with `harmonics` = N (harmonics beyond N are dropped):
///
/// ```text
/// x = b + f0 + sum_j Re(X_j e^{i j Omega t}),   X_j = -(j Omega)^2 f_j / (1 - (j Omega)^2 + i c j Omega)
/// ```
///
/// `eps` in `params` is ignored except through the damping `c = 2 eps mu`.
pub fn linear_response_eps0(params: &GearParams, omega: f64, nu: usize, harmonics: usize) -> FourierSeries {
    let n = harmonics;
    let mut c = vec![0.0; 2 * n + 1];
    c[0] = params.backlash + params.f0;
    let damp = params.damping();
    for (j, fj) in params.ste.iter().enumerate() {
        let h = (j + 1) * nu;
        if h > n {
            continue;
        }
        let jo = (j + 1) as f64 * omega;
        let (re, im) = (1.0 - jo * jo, damp * jo);
        let den = re * re + im * im;
        // X = -jo^2 f_j (re - i im) / den; Re(X e^{i th}) = Xr cos th - Xi sin th
        let xr = -jo * jo * fj * re / den;
        let xi = jo * jo * fj * im / den;
        c[h] = xr;
        c[n + h] = -xi;
    }
    FourierSeries::from_coeffs(c).expect("finite parameters")
}

/// The dimensionless per-harmonic amplitude of the linear response (docs/theory.md section 1.4):
/// `(j Omega)^2 f_j / sqrt((1 - (j Omega)^2)^2 + (c j Omega)^2)`.
pub fn linear_harmonic_amplitude(params: &GearParams, omega: f64, j: usize) -> f64 {
    let fj = params.ste.get(j - 1).copied().unwrap_or(0.0);
    let jo = j as f64 * omega;
    jo * jo * fj.abs() / ((1.0 - jo * jo).powi(2) + (params.damping() * jo).powi(2)).sqrt()
}
