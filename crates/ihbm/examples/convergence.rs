//! Prints the paper's Table 1 points under this model and the convergence of
//! `x_max`, `x_min` with the number of harmonics at a contact-loss point.
//!
//! `cargo run --release -p ihbm --example convergence`

use ihbm::{solve_from, solve_point, GearParams, SolveOptions};

fn main() {
    let p = GearParams::baseline();
    println!("Baseline at the paper's Table 1 frequencies (N = 11):");
    println!(
        "{:>8} {:>24} {:>12} {:>12} {:>12} {:>12} {:>14} {:>8}",
        "Omega", "type", "x_max", "x_min", "mean", "half p-p", "regime", "stable"
    );
    for omega in [0.25, 1.0 / 3.0, 0.5] {
        let r = solve_point(&p, omega, &SolveOptions::default()).expect("solve");
        let s = &r.solution.summary;
        println!(
            "{:>8.5} {:>24} {:>12.8} {:>12.8} {:>12.8} {:>12.8} {:>14} {:>8}",
            omega,
            s.response_type(1),
            s.x_max,
            s.x_min,
            s.mean,
            s.half_peak_to_peak,
            s.regime.as_str(),
            r.floquet.stable
        );
    }
    let omega: f64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    println!("\nConvergence in N at Omega = {omega}:");
    println!("{:>5} {:>20} {:>20} {:>10} {:>10} {:>12}", "N", "x_max", "x_min", "iters", "residual", "rho");
    let mut guess: Option<Vec<f64>> = None;
    for n in [5, 8, 11, 16, 24, 32, 48, 64, 96, 128] {
        let opts = SolveOptions { harmonics: n, ..Default::default() };
        let g = guess
            .as_ref()
            .map(|c| fourier::FourierSeries::from_coeffs(c.clone()).unwrap().resized(n).coeffs().to_vec());
        let r = match solve_from(&p, omega, g.as_deref(), &opts) {
            Ok(r) => r,
            Err(e) => {
                println!("{n:>5} failed: {e}");
                continue;
            }
        };
        let s = &r.solution;
        println!(
            "{:>5} {:>20.14} {:>20.14} {:>10} {:>10.2e} {:>12.8}",
            n,
            s.x_max(),
            s.x_min(),
            s.report.iterations,
            s.report.final_residual,
            r.floquet.spectral_radius
        );
        guess = Some(s.coeffs.clone());
    }
}
