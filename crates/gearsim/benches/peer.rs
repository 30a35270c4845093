//! Our Dormand-Prince against the `ode_solvers` crate on the same ODE and
//! tolerances, measured side by side in one run: steps, evaluations, time.
//!
//! `cargo bench -p gearsim --features peer-bench --bench peer`
//!
//! `.../peer-<hash> count ours|peer RTOL REPS` runs only one side, `REPS`
//! solves, for instruction counts under `valgrind --tool=callgrind`.

use gearsim::dopri::{Dopri5, Dopri5Options, OdeSystem};
use gearsim::reference::{arenstorf_rhs, ARENSTORF_PERIOD, ARENSTORF_Y0};
use ode_solvers::{System, Vector4};
use std::time::Instant;

struct Ours;
impl OdeSystem for Ours {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        arenstorf_rhs(y, dy);
    }
}

struct Peer;
impl System<f64, Vector4<f64>> for Peer {
    fn system(&self, _x: f64, y: &Vector4<f64>, dy: &mut Vector4<f64>) {
        let mut d = [0.0; 4];
        arenstorf_rhs(y.as_slice(), &mut d);
        dy.copy_from_slice(&d);
    }
}

/// One solve of one side; returns the accepted steps.
fn solve_once(peer: bool, tol: f64) -> usize {
    if peer {
        let mut s = peer_solver(tol);
        s.integrate().unwrap().accepted_steps as usize
    } else {
        let mut o = Dopri5Options::new(4, tol, tol);
        o.h_init = 1e-4;
        let mut y = ARENSTORF_Y0;
        Dopri5::new(o).solve(&mut Ours, 0.0, &mut y, ARENSTORF_PERIOD).unwrap().accepted
    }
}

/// The peer on the same problem; `dx = t_end`: no intermediate dense output, like our solve.
fn peer_solver(tol: f64) -> ode_solvers::Dopri5<f64, Vector4<f64>, Peer> {
    let t_end = ARENSTORF_PERIOD;
    ode_solvers::Dopri5::from_param(
        Peer,
        0.0,
        t_end,
        t_end,
        Vector4::from_column_slice(&ARENSTORF_Y0),
        tol,
        tol,
        0.9,
        0.04,
        0.2,
        10.0,
        t_end,
        1e-4,
        100_000,
        1000,
        ode_solvers::dop_shared::OutputType::Sparse,
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("count") {
        let peer = args.get(2).map(String::as_str) == Some("peer");
        let tol: f64 = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(1e-10);
        let reps: usize = args.get(4).and_then(|a| a.parse().ok()).unwrap_or(10);
        let steps: usize = (0..reps).map(|_| solve_once(peer, std::hint::black_box(tol))).sum();
        println!("{} rtol {tol:e}: {reps} solves, {steps} accepted steps", if peer { "peer" } else { "ours" });
        return;
    }
    let y0 = ARENSTORF_Y0;
    let t_end = ARENSTORF_PERIOD;
    println!("Arenstorf orbit, one period, h0 = 1e-4; time per solve (best of 20)");
    println!(
        "{:>8} | {:>7} {:>7} {:>8} {:>10} | {:>7} {:>7} {:>8} {:>10} | time ratio peer/ours",
        "rtol", "steps", "rej", "f evals", "time", "steps", "rej", "f evals", "time"
    );
    for tol in [1e-7, 1e-10, 1e-12] {
        let mut best_ours = f64::INFINITY;
        let mut ours_stats = None;
        let mut y_ours = y0;
        for _ in 0..20 {
            let mut o = Dopri5Options::new(4, tol, tol);
            o.h_init = 1e-4;
            let mut s = Dopri5::new(o);
            let mut y = y0;
            let t = Instant::now();
            let st = s.solve(&mut Ours, 0.0, &mut y, t_end).unwrap();
            best_ours = best_ours.min(t.elapsed().as_secs_f64());
            ours_stats = Some(st);
            y_ours = y;
        }
        let mut best_peer = f64::INFINITY;
        let mut peer_stats = None;
        let mut y_peer = [0.0; 4];
        for _ in 0..20 {
            let mut s = peer_solver(tol);
            let t = Instant::now();
            let st = s.integrate().unwrap();
            best_peer = best_peer.min(t.elapsed().as_secs_f64());
            y_peer.copy_from_slice(s.y_out().last().unwrap().as_slice());
            peer_stats = Some(st);
        }
        let (o, p) = (ours_stats.unwrap(), peer_stats.unwrap());
        println!(
            "{:>8.0e} | {:>7} {:>7} {:>8} {:>8.1}us | {:>7} {:>7} {:>8} {:>8.1}us | {:.2}   (|y_ours - y_peer| = {:.1e})",
            tol,
            o.accepted,
            o.rejected,
            o.function_evals,
            best_ours * 1e6,
            p.accepted_steps,
            p.rejected_steps,
            p.num_eval,
            best_peer * 1e6,
            best_peer / best_ours,
            y_ours.iter().zip(&y_peer).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
        );
    }
}
