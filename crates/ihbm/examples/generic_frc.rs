//! A frequency-response curve through the generic path, as `spurgear bench`
//! traces it: the entry point for profiling the generic solvers
//! (`valgrind --tool=callgrind --separate-threads=yes` on the release example).
//!
//! `cargo run --release -p ihbm --example generic_frc [N] [monitor_threads] [repeats] [model]`
//!
//! `model`: `spur` (the baseline pair as a `Model`, Omega 0.2 .. 2.0, the
//! default), `rotor3` (the 3-DOF model with three elements, 0.5 .. 2.0) or
//! `idler` (the 2-DOF idler, 0.5 .. 2.0, multipliers on refined switching
//! times); `repeats` traces of the curve, for a sampling profiler.

use gearmodel::{Model, ModelParam};
use ihbm::mdof_frc::trace_model;
use ihbm::{CurveOptions, GearParams};

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(11);
    let monitor_threads: Option<usize> = args.next().and_then(|s| s.parse().ok());
    let repeats: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(1).max(1);
    let name = args.next().unwrap_or_else(|| "spur".into());
    let (model, (from, to), refine_switching): (Model, _, _) = match name.as_str() {
        "spur" => (GearParams::baseline().to_model(), (0.2, 2.0), false),
        "rotor3" => (gearmodel::reference::rotor_3dof(), (0.5, 2.0), false),
        "idler" => (gearmodel::reference::idler_2dof(), (0.5, 2.0), true),
        other => {
            eprintln!("unknown model `{other}`: spur, rotor3 or idler");
            std::process::exit(2);
        }
    };
    let opts = CurveOptions { harmonics: n, monitor_threads, refine_switching, ..Default::default() };
    let (t, cpu0) = (std::time::Instant::now(), thread_cpu_s());
    let trace = || trace_model(&model, ModelParam::Omega, f64::NAN, from, to, None, &opts).expect("curve");
    let mut c = trace();
    for _ in 1..repeats {
        c = trace();
    }
    let (wall, cpu) = (t.elapsed().as_secs_f64(), thread_cpu_s().map(|c| c - cpu0.unwrap_or(c)));
    println!(
        "{name}, N = {n}: {} points, {} events, stop {:?}, {:.2} ms per curve, calling thread busy {}",
        c.points.len(),
        c.events.len(),
        c.stop,
        wall * 1e3 / repeats as f64,
        cpu.map_or("?".into(), |c| format!("{:.0} %", 100.0 * c / wall))
    );
    for e in &c.events {
        println!("  {:>16?} Omega = {:.12}", e.kind, e.point.omega);
    }
}

/// CPU time of the calling thread (user + system, clock ticks of 10 ms) from
/// `/proc/thread-self/stat`, where there is one.
fn thread_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // the fields after the parenthesised name; utime and stime are the 12th and 13th of them
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}
