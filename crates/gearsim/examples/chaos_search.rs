//! Search the spur pair's parameters for a period-doubling cascade into chaos.
//!
//! `cargo run -p gearsim --example chaos_search` scans a list of parameter
//! sets (light damping `mu`, strong first STE harmonic `f1`, mesh stiffness
//! variation `eps`, mean load `f0`) with coarse stroboscopic sweeps up and
//! down, ranks them by the number of chaotic frequencies (largest Lyapunov
//! exponent beyond three error bars), then sweeps the best set finely over
//! its chaotic range and prints the classification along `Omega`.
//!
//! `... --example chaos_search -- detail EPS MU F0 F1 FROM TO POINTS` runs only the fine sweep;
//! `... -- lyapunov EPS MU F0 F1 OMEGA...` prints the largest exponent at each frequency.

use gearmodel::GearParams;
use gearsim::bifurcation::{bifurcation_diagram, BifurcationOptions, BifurcationPoint, Classification};
use gearsim::lyapunov::{lyapunov_model, BenettinOptions, LyapunovOptions};
use std::process::ExitCode;

#[derive(Debug, Clone, Copy)]
struct Set {
    eps: f64,
    mu: f64,
    f0: f64,
    f1: f64,
}

impl Set {
    fn params(&self) -> GearParams {
        GearParams { eps: self.eps, mu: self.mu, f0: self.f0, ste: vec![self.f1], backlash: 1.0 }
    }
}

fn grid(from: f64, to: f64, points: usize) -> Vec<f64> {
    (0..points).map(|k| from + (to - from) * k as f64 / (points - 1).max(1) as f64).collect()
}

fn label(p: &BifurcationPoint) -> String {
    match (p.classification, p.period_multiple) {
        (Classification::Periodic, Some(k)) => format!("P{k}"),
        (c, _) => format!("{c:?}"),
    }
}

/// One sweep pair; prints every point when `verbose`; returns the chaotic points.
fn sweep(set: Set, omegas: &[f64], opts: &BifurcationOptions, verbose: bool) -> Vec<BifurcationPoint> {
    let p = set.params();
    let y0 = [p.backlash + p.f0, 0.0];
    let d = match bifurcation_diagram(&p.to_model(), omegas, &y0, opts) {
        Ok(d) => d,
        Err(e) => {
            println!("  {set:?}: {e}");
            return Vec::new();
        }
    };
    if verbose {
        println!("{:>8} {:>12} {:>24} {:>12} {:>24}", "omega", "up", "lambda_up", "down", "lambda_down");
        for (u, w) in d.up.iter().zip(d.down.iter().rev()) {
            let lam = |p: &BifurcationPoint| match (p.lambda_max, p.lambda_max_error) {
                (Some(l), Some(e)) => format!("{l:+.5} +- {e:.5}"),
                _ => String::new(),
            };
            println!("{:>8.4} {:>12} {:>24} {:>12} {:>24}", u.omega, label(u), lam(u), label(w), lam(w));
        }
    }
    d.up.into_iter().chain(d.down).filter(|p| p.classification == Classification::Chaotic).collect()
}

fn scan() -> Option<(Set, f64, f64)> {
    let base = BifurcationOptions::default();
    let opts =
        BifurcationOptions { transient: 400, lyapunov: BenettinOptions { intervals: 240, ..base.lyapunov }, ..base };
    let omegas = grid(0.3, 3.0, 28);
    let mut best: Option<(Set, Vec<BifurcationPoint>)> = None;
    for eps in [0.05, 0.1] {
        for mu in [0.1, 0.5] {
            for f0 in [0.1, 0.5] {
                for f1 in [0.2, 0.6] {
                    let set = Set { eps, mu, f0, f1 };
                    let chaotic = sweep(set, &omegas, &opts, false);
                    let omegas: Vec<String> = chaotic
                        .iter()
                        .map(|p| format!("{:.2} ({:.4})", p.omega, p.lambda_max.unwrap_or(f64::NAN)))
                        .collect();
                    println!("{set:?}: {} chaotic points {omegas:?}", chaotic.len());
                    if chaotic.len() > best.as_ref().map_or(0, |b| b.1.len()) {
                        best = Some((set, chaotic));
                    }
                }
            }
        }
    }
    let (set, chaotic) = best?;
    let lo = chaotic.iter().map(|p| p.omega).fold(f64::INFINITY, f64::min);
    let hi = chaotic.iter().map(|p| p.omega).fold(f64::NEG_INFINITY, f64::max);
    Some((set, lo, hi))
}

/// The largest exponent at each of `omegas` from the static state, after a 600-period transient.
fn exponents(set: Set, omegas: &[f64]) {
    let p = set.params();
    let mut opts = LyapunovOptions::largest();
    opts.benettin.transient = 600;
    for &omega in omegas {
        match lyapunov_model(&p.to_model(), omega, &[p.backlash + p.f0, 0.0], &opts) {
            Ok(s) => println!("omega {omega}: lambda_max {:+.5} +- {:.5}", s.exponents[0], s.errors[0]),
            Err(e) => println!("omega {omega}: {e}"),
        }
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("lyapunov") {
        let v: Vec<f64> = args[1..].iter().filter_map(|a| a.parse().ok()).collect();
        if v.len() < 5 {
            eprintln!("usage: chaos_search lyapunov EPS MU F0 F1 OMEGA...");
            return ExitCode::from(2);
        }
        exponents(Set { eps: v[0], mu: v[1], f0: v[2], f1: v[3] }, &v[4..]);
        return ExitCode::SUCCESS;
    }
    let (set, from, to, points) = if args.first().map(String::as_str) == Some("detail") {
        let v: Vec<f64> = args[1..].iter().filter_map(|a| a.parse().ok()).collect();
        if v.len() != 7 {
            eprintln!("usage: chaos_search detail EPS MU F0 F1 FROM TO POINTS");
            return ExitCode::from(2);
        }
        (Set { eps: v[0], mu: v[1], f0: v[2], f1: v[3] }, v[4], v[5], v[6] as usize)
    } else {
        let Some((set, lo, hi)) = scan() else {
            println!("no chaotic frequency found");
            return ExitCode::from(1);
        };
        let pad = 0.1 * (hi - lo).max(0.2);
        (set, (lo - 3.0 * pad).max(0.1), hi + 3.0 * pad, 80)
    };
    println!("\nfine sweep of {set:?} over [{from}, {to}], {points} points");
    let start = std::time::Instant::now();
    let chaotic = sweep(set, &grid(from, to, points), &BifurcationOptions::default(), true);
    println!("{} chaotic points, {:.1} s", chaotic.len(), start.elapsed().as_secs_f64());
    ExitCode::SUCCESS
}
