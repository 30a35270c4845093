//! The baseline frequency-response curve with its events.
//!
//! `cargo run --release -p ihbm --example frc [N]`

use ihbm::{frequency_response, CurveOptions, GearParams};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(11);
    let p = GearParams::baseline();
    let opts = CurveOptions { harmonics: n, ..Default::default() };
    for (from, to) in [(0.2, 2.0), (2.0, 0.2)] {
        let t = std::time::Instant::now();
        let c = frequency_response(&p, from, to, &opts).expect("curve");
        let dt = t.elapsed();
        let unstable = c.points.iter().filter(|p| !p.stable).count();
        println!(
            "Omega {from} -> {to}, N = {n}: {} points ({unstable} unstable), stop {:?}, {:.1} ms",
            c.points.len(),
            c.stop,
            dt.as_secs_f64() * 1e3
        );
        for e in &c.events {
            println!(
                "  {:>16?} {:>12} Omega = {:.12}  x_max = {:.9}  x_min = {:.9}",
                e.kind, e.detail, e.omega, e.x_max, e.x_min
            );
        }
    }
}
