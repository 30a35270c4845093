//! Continuation in a model parameter at fixed Omega.
//!
//! `cargo run --release -p ihbm --example param -- mu 1.0 0.05 2.0`

use ihbm::{trace, CurveOptions, GearParams, Parameter};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let param = match args.get(1).map(String::as_str).unwrap_or("mu") {
        "mu" => Parameter::Mu,
        "f0" => Parameter::F0,
        "eps" => Parameter::Eps,
        "backlash" => Parameter::Backlash,
        _ => Parameter::Ste(1),
    };
    let num = |i: usize, d: f64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (omega, from, to) = (num(2, 1.0), num(3, 0.05), num(4, 2.0));
    let c = trace(&GearParams::baseline(), param, omega, from, to, None, &CurveOptions::default()).expect("trace");
    println!("{} from {from} to {to} at Omega = {omega}: {} points, stop {:?}", param.name(), c.points.len(), c.stop);
    for p in c.points.iter().step_by((c.points.len() / 12).max(1)) {
        println!(
            "  {} = {:.4}  x_max {:.5}  x_min {:.5}  {:?} stable {}",
            param.name(),
            p.lambda,
            p.x_max,
            p.x_min,
            p.regime,
            p.stable
        );
    }
    for e in &c.events {
        println!(
            "  {:?} {} at {} = {:.10}: x_max {:.6} x_min {:.6}",
            e.kind,
            e.detail,
            param.name(),
            e.lambda,
            e.x_max,
            e.x_min
        );
    }
}
