//! Fold and grazing curves of the baseline over mu in [0.05, 0.6] from the folds at mu = 0.2.
use ihbm::{frequency_response, plane, CurveOptions, EventKind, GearParams, Parameter};

fn main() {
    let base = GearParams::baseline();
    let c = frequency_response(&base, 0.2, 2.0, &CurveOptions::default()).unwrap();
    for ev in &c.events {
        let t0 = std::time::Instant::now();
        if ev.kind == EventKind::PeriodDoubling {
            continue;
        }
        let res = plane::trace_event_through(&base, Parameter::Mu, 0.2, ev, 1, (0.05, 0.6), &[], Default::default());
        match res {
            Ok(cv) => {
                let (f, l) = (cv.points[0], cv.points[cv.points.len() - 1]);
                let pmax = cv.points.iter().map(|q| q.p).fold(f64::MIN, f64::max);
                let pmin = cv.points.iter().map(|q| q.p).fold(f64::MAX, f64::min);
                println!(
                    "{:?} {} at {:.6}: {} points, ends ({:.4},{:.6}) {:?} / ({:.4},{:.6}) {:?}, p in [{pmin:.4},{pmax:.4}] {:.3}s",
                    ev.kind, ev.detail, ev.omega, cv.points.len(), f.p, f.omega, cv.stops[0], l.p, l.omega, cv.stops[1],
                    t0.elapsed().as_secs_f64()
                );
            }
            Err(e) => println!("{:?} {} at {:.6}: {e}", ev.kind, ev.detail, ev.omega),
        }
    }
}
