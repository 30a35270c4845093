//! Branch switching at the period doubling of the baseline near Omega = 2.
use ihbm::{frequency_response, switch_at_period_doubling, CurveOptions, EventKind, GearParams};
fn main() {
    let p = GearParams::baseline();
    let o = CurveOptions::default();
    let c = frequency_response(&p, 1.5, 2.4, &o).unwrap();
    for e in &c.events {
        println!("nu=1 {:?} {} at {:.10}", e.kind, e.detail, e.omega);
    }
    let pd = c.events.iter().find(|e| e.kind == EventKind::PeriodDoubling).unwrap();
    let b = switch_at_period_doubling(&p, pd, 1, 1.0, 2.4, &o).unwrap();
    println!("nu=2 branch: {} points, stop {:?}", b.points.len(), b.stop);
    for q in b.points.iter().step_by((b.points.len() / 15).max(1)) {
        println!("  Omega {:.5} x_max {:.6} x_min {:.6} stable {} {:?}", q.omega, q.x_max, q.x_min, q.stable, q.regime);
    }
    for e in &b.events {
        println!("  {:?} {} at {:.10} x_max {:.6} x_min {:.6}", e.kind, e.detail, e.omega, e.x_max, e.x_min);
    }
}
