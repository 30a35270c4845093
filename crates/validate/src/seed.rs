//! IHBM branches seeded from the attractors an RK45 sweep reaches
//! (docs/theory.md 8.1: every sweep point should lie on a branch).
//!
//! A sweep point settled on a period-`k` orbit (`k` forcing periods) lies on a
//! traced branch when a branch of the same period crosses its frequency with
//! `x_max` within `ON_BRANCH_TOL (1 + |x_max|)` of the sweep's (linear
//! between the two branch points around it). A periodic point on no branch is
//! an attractor the continuation has not found (born at a bifurcation outside
//! the range, or on an isolated branch). Its orbit is shot from the sweep's
//! stroboscopic state (Newton on the period-`k` map), the shot orbit's
//! Fourier coefficients in the slow time `Omega t / k` are the IHBM guess,
//! and the branch is continued from that frequency to both ends of the range.

use gearmodel::{GearParams, Parameter};
use gearsim::sweep::SweepPoint;
use gearsim::{shoot, ShootingOptions};
use ihbm::frc::{trace, CurveOptions};
use ihbm::Curve;

/// Relative `x_max` distance within which a sweep point lies on a branch.
pub const ON_BRANCH_TOL: f64 = 0.05;

/// Largest period multiple seeded (a sweep point of a longer period is left as it is).
pub const MAX_SEED_PERIOD: usize = 4;

/// A branch seeded from one sweep point.
pub struct Seeded {
    /// `"up"` or `"down"`: the sweep the attractor was reached in.
    pub direction: &'static str,
    pub omega: f64,
    pub period: usize,
    pub x_max: f64,
    /// The branch continued from `omega` towards the lower and the upper end (either may be missing at an end).
    pub curves: Vec<Curve>,
}

/// `x_max` of the branches of period `k` at `omega`, linear between their points.
fn branch_x_max(curves: &[&Curve], omega: f64, k: usize) -> Vec<f64> {
    curves
        .iter()
        .filter(|c| c.nu == k)
        .flat_map(|c| c.points.windows(2))
        .filter(|w| (w[0].omega - omega) * (w[1].omega - omega) <= 0.0 && w[0].omega != w[1].omega)
        .map(|w| {
            let t = (omega - w[0].omega) / (w[1].omega - w[0].omega);
            w[0].x_max + t * (w[1].x_max - w[0].x_max)
        })
        .collect()
}

/// Whether a period-`k` response with this `x_max` at `omega` lies on one of `curves`.
pub fn on_branch(curves: &[&Curve], omega: f64, k: usize, x_max: f64) -> bool {
    branch_x_max(curves, omega, k).iter().any(|x| (x - x_max).abs() <= ON_BRANCH_TOL * (1.0 + x_max.abs()))
}

/// Seed branches from the periodic sweep points `sweep` (in order) that lie on
/// none of `traced` nor of a branch seeded before them, at most `max_seeds`;
/// the notes say what could not be seeded and why.
pub fn seed_branches(
    p: &GearParams,
    sweep: &[(&'static str, &SweepPoint)],
    traced: &[&Curve],
    (lo, hi): (f64, f64),
    opts: &CurveOptions,
    max_seeds: usize,
) -> (Vec<Seeded>, Vec<String>) {
    let mut seeded: Vec<Seeded> = Vec::new();
    let mut notes = Vec::new();
    // a period whose seeding failed once is not retried at every later point of its family
    let mut failed: Vec<usize> = Vec::new();
    for &(direction, q) in sweep {
        let Some(k) = q.order.filter(|k| *k <= MAX_SEED_PERIOD && !failed.contains(k)) else { continue };
        let mut all: Vec<&Curve> = traced.to_vec();
        all.extend(seeded.iter().flat_map(|s| s.curves.iter()));
        if on_branch(&all, q.omega, k, q.x_max) {
            continue;
        }
        if seeded.len() == max_seeds {
            notes.push(format!(
                "the sweep {direction} reaches a period-{k} response at Omega = {:.6} (x_max {:.6}) on no traced branch; not seeded (at most {max_seeds} seeds)",
                q.omega, q.x_max
            ));
            break;
        }
        match seed_one(p, q, k, (lo, hi), opts) {
            Ok(curves) => seeded.push(Seeded { direction, omega: q.omega, period: k, x_max: q.x_max, curves }),
            Err(e) => {
                failed.push(k);
                notes.push(format!(
                    "the sweep {direction} reaches a period-{k} response at Omega = {:.6} (x_max {:.6}) on no traced branch; seeding failed ({e}), so no other period-{k} point is seeded",
                    q.omega, q.x_max
                ));
            }
        }
    }
    (seeded, notes)
}

/// Shoot the orbit of sweep point `q` and continue its IHBM branch to both ends.
fn seed_one(
    p: &GearParams,
    q: &SweepPoint,
    k: usize,
    (lo, hi): (f64, f64),
    opts: &CurveOptions,
) -> Result<Vec<Curve>, String> {
    let y0 = *q.strobe.first().ok_or("the sweep point has no stroboscopic state")?;
    let so = ShootingOptions { harmonics: opts.harmonics, ..ShootingOptions::default() };
    let orbit = shoot(p, q.omega, k, y0, &so).map_err(|e| format!("shooting: {e}"))?;
    let co = CurveOptions { nu: k, ..*opts };
    let mut curves = Vec::new();
    for end in [lo, hi] {
        if (end - q.omega).abs() > 1e-9 * (1.0 + end.abs()) {
            let c = trace(p, Parameter::Omega, f64::NAN, q.omega, end, Some(&orbit.coeffs), &co)
                .map_err(|e| format!("continuation towards Omega = {end}: {e}"))?;
            curves.push(c);
        }
    }
    Ok(curves)
}
