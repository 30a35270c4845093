//! Wall-clock timings of the beyond-periodic computations on the baseline
//! spur pair (BENCHMARKS.md): a bifurcation diagram of `FREQS` frequencies
//! (up and down, `Omega` in [0.2, 2.0]) and a basin grid of `NODES x NODES`
//! cells at `Omega = 0.8` over `x in [-4, 6]`, `v in [-6, 6]`, on the default
//! rayon pool (all cores).
//!
//! `cargo run --release -p gearsim --example beyond_timing -- [FREQS [NODES [full] [capture=C]]]` (defaults 400, 200;
//! `full` also times the grid with every cell settled in full, no capture, and checks both agree).

use gearmodel::GearParams;
use gearsim::basins::{basins, BasinGrid, BasinOptions};
use gearsim::bifurcation::{bifurcation_diagram, BifurcationOptions, Classification};
use std::process::ExitCode;
use std::time::Instant;

fn main() -> ExitCode {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let (freqs, nodes) = (args.first().copied().unwrap_or(400), args.get(1).copied().unwrap_or(200));
    let p = GearParams::baseline();
    let model = p.to_model();
    println!("threads: {}", rayon::current_num_threads());
    let omegas: Vec<f64> = (0..freqs).map(|k| 0.2 + 1.8 * k as f64 / (freqs - 1).max(1) as f64).collect();
    let start = Instant::now();
    let d = match bifurcation_diagram(&model, &omegas, &[p.backlash + p.f0, 0.0], &BifurcationOptions::default()) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("bifurcation diagram: {e}");
            return ExitCode::from(3);
        }
    };
    let periodic = d.up.iter().chain(&d.down).filter(|q| q.classification == Classification::Periodic).count();
    println!(
        "bifurcation diagram, {freqs} frequencies x 2 directions: {:.1} s ({periodic} periodic points)",
        start.elapsed().as_secs_f64()
    );
    let grid = BasinGrid::position_velocity(1, (-4.0, 6.0), (-6.0, 6.0), [nodes, nodes]);
    let start = Instant::now();
    let capture = std::env::args().find_map(|a| a.strip_prefix("capture=").and_then(|v| v.parse().ok()));
    let opts = BasinOptions { capture: capture.unwrap_or(BasinOptions::default().capture), ..BasinOptions::default() };
    let b = match basins(&model, 0.8, &grid, &opts) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("basins: {e}");
            return ExitCode::from(3);
        }
    };
    let fast = start.elapsed().as_secs_f64();
    println!("basins {nodes} x {nodes} at Omega = 0.8: {fast:.1} s (survey stride {})", b.survey_stride);
    if std::env::args().any(|a| a == "full") {
        let start = Instant::now();
        let full = match basins(&model, 0.8, &grid, &BasinOptions { capture: 0.0, ..BasinOptions::default() }) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("basins: {e}");
                return ExitCode::from(3);
            }
        };
        let slow = start.elapsed().as_secs_f64();
        let differ = full.cells.iter().flatten().zip(b.cells.iter().flatten()).filter(|(a, c)| a != c).count();
        println!("  without capture: {slow:.1} s ({:.2}x), cells labelled differently: {differ}", slow / fast);
    }
    for (a, f) in b.attractors.iter().zip(&b.fractions) {
        println!("  attractor {} P{} x_max {:.6} x_min {:.6}: {:.4}", a.id, a.period_multiple, a.x_max, a.x_min, f);
    }
    println!("  not settled: {:.4}", b.not_settled_fraction);
    ExitCode::SUCCESS
}
