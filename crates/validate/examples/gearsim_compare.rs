//! IHBM vs shooting vs transient integration at a few frequencies, and the
//! effect of event restarts on x_max/x_min accuracy.
//!
//! `cargo run --release -p validate --example gearsim_compare`

use gearsim::periodic::{shoot, steady_state, ShootingOptions, SteadyOptions};
use gearsim::sim::{GearSim, SimOptions};
use gearsim::GearOde;
use ihbm::{solve_from, GearParams, SolveOptions};

fn main() {
    let p = GearParams::baseline();
    let opts = SolveOptions { harmonics: 64, ..Default::default() };
    println!(
        "{:>6} {:>16} {:>16} {:>10} {:>10} {:>12} {:>12}",
        "Omega", "x_max IHBM", "x_min IHBM", "dmax", "dmin", "rho IHBM", "rho shoot"
    );
    let mut guess: Option<Vec<f64>> = None;
    for k in 0..=60 {
        let omega = 0.6 + 0.02 * k as f64;
        let hb = match solve_from(&p, omega, guess.as_deref(), &opts) {
            Ok(r) => r,
            Err(e) => {
                println!("{omega:6.3} IHBM failed: {e}");
                guess = None;
                continue;
            }
        };
        guess = Some(hb.solution.coeffs.clone());
        let sh = shoot(&p, omega, 1, hb.solution.state_at(0.0), &ShootingOptions::default());
        match sh {
            Ok(s) => println!(
                "{:6.3} {:16.10} {:16.10} {:10.2e} {:10.2e} {:12.8} {:12.8}",
                omega,
                hb.solution.x_max(),
                hb.solution.x_min(),
                s.x_max - hb.solution.x_max(),
                s.x_min - hb.solution.x_min(),
                hb.floquet.spectral_radius,
                s.multipliers[0].0.hypot(s.multipliers[0].1)
            ),
            Err(e) => println!("{omega:6.3} shooting failed: {e}"),
        }
    }
    let omega = 1.0;
    let st = steady_state(&p, omega, [1.9, 0.0], &SteadyOptions::default()).unwrap();
    println!(
        "\nsteady state at 1.0: order {} after {} periods, x_max {} x_min {}",
        st.order, st.periods_integrated, st.x_max, st.x_min
    );
    let orbit = shoot(&p, omega, 1, st.y, &ShootingOptions::default()).unwrap();
    println!("shooting: x_max {} x_min {}", orbit.x_max, orbit.x_min);
    println!("\nrtol   restart: x_max err   x_min err   | no restart: x_max err   x_min err");
    for tol in [1e-6, 1e-8, 1e-10, 1e-12] {
        let mut row = format!("{tol:6.0e}");
        for restart in [true, false] {
            let so = SimOptions { rtol: tol, atol: tol, restart_at_switch: restart, ..Default::default() };
            let mut sim = GearSim::new(GearOde::new(p.clone(), omega), so).unwrap();
            let t = std::f64::consts::TAU / omega;
            let r = sim.run(0.0, &orbit.y0, t, 0.0, &[]).unwrap();
            row += &format!("   {:12.3e} {:12.3e}", r.x_max - orbit.x_max, r.x_min - orbit.x_min);
        }
        println!("{row}");
    }
}
