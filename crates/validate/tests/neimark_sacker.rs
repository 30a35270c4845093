//! Neimark-Sacker points located on branches of 2-DOF models, checked in the
//! time domain: RK45 stroboscopic samples settle on a fixed point before them;
//! beyond a subcritical one they jump away, beyond a supercritical one they
//! settle on a small closed invariant curve (quasi-periodic motion).

use gearmodel::{Model, ModelParam};
use gearsim::lyapunov::{lyapunov_model, BenettinOptions, LyapunovOptions};
use gearsim::spectrum::poincare_section;
use gearsim::{ModelOde, ModelSim, SimOptions};
use ihbm::frc::CurveOptions;
use ihbm::mdof::ElementRegime;
use ihbm::mdof_frc::{trace_model, ModelCurveEvent, ModelEventKind};
use std::f64::consts::{PI, TAU};

/// Stroboscopic samples `(q_0, q_0')` of periods `keep_from..periods` from a state next to the orbit.
fn stroboscopic(model: &Model, omega: f64, periods: usize, keep_from: usize) -> Vec<(f64, f64)> {
    let ode = ModelOde::new(model.clone(), omega).unwrap();
    let mut sim = ModelSim::new(ode, SimOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() });
    let period = TAU / omega;
    let (mut y, mut t, mut samples) = (vec![1.6 + 1e-3, 1.6, 0.0, 0.0], 0.0, Vec::new());
    for k in 0..periods {
        y = sim.run(t, &y, t + period, f64::INFINITY).unwrap().y;
        t += period;
        if k >= keep_from {
            samples.push((y[0], y[2]));
        }
    }
    samples
}

fn spread(samples: &[(f64, f64)]) -> f64 {
    let (x0, v0) = samples[samples.len() - 1];
    samples.iter().map(|s| (s.0 - x0).hypot(s.1 - v0)).fold(0.0, f64::max)
}

/// The located Neimark-Sacker point separates, in the independent time-domain
/// code, a stroboscopic fixed point (before it) from motion that leaves the
/// orbit (just after it). Here the bifurcation is subcritical: the motion
/// jumps to a large attractor with contact loss instead of a small torus.
#[test]
fn rk45_confirms_the_stability_change_at_the_neimark_sacker_point() {
    let model = gearmodel::reference::idler_2dof_light(std::f64::consts::FRAC_PI_2);
    let opts = CurveOptions { harmonics: 16, ..Default::default() };
    let c = trace_model(&model, ModelParam::Omega, f64::NAN, 2.3, 3.2, None, &opts).unwrap();
    let ns: Vec<f64> =
        c.events.iter().filter(|e| e.kind == ModelEventKind::NeimarkSacker).map(|e| e.point.omega).collect();
    assert_eq!(ns.len(), 2);
    let before = stroboscopic(&model, ns[0] - 0.01, 6000, 5900);
    assert!(spread(&before) < 1e-6, "before the NS point the orbit attracts: spread {}", spread(&before));
    let after = stroboscopic(&model, ns[0] + 0.004, 6000, 4000);
    let s = spread(&after);
    eprintln!("spread of the stroboscopic samples just beyond the NS point: {s}");
    assert!(s > 0.05, "beyond the NS point the motion leaves the orbit: spread {s}");
    // and the samples do not repeat with a short period (no period-k cycle)
    for k in 1..=12 {
        let d = after.iter().zip(&after[k..]).map(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1)).fold(0.0, f64::max);
        assert!(d > 1e-3, "period-{k} cycle: {d}");
    }
}

/// The two-mesh model with a transmission error on the first mesh large
/// enough that this mesh loses contact once per period: the orbit at the
/// Neimark-Sacker point already crosses a contact surface, so the section
/// map is smooth there and the contact-loss nonlinearity bounds the torus.
fn torus_model() -> Model {
    gearmodel::reference::torus_2dof()
}

/// `(q, q')` at `t = 0` of a period-1 IHBM orbit.
fn orbit_state(coeffs: &[f64], n: usize, harmonics: usize, omega: f64) -> Vec<f64> {
    validate::generic::state_at_zero(coeffs, n, harmonics, omega, 1)
}

/// The first Neimark-Sacker event of the IHBM branch over 2.2 .. 2.5.
fn first_ns(model: &Model) -> ModelCurveEvent {
    let opts = CurveOptions { harmonics: 16, ..Default::default() };
    let c = trace_model(model, ModelParam::Omega, f64::NAN, 2.2, 2.5, None, &opts).unwrap();
    c.events
        .into_iter()
        .find(|e| e.kind == ModelEventKind::NeimarkSacker)
        .expect("a Neimark-Sacker point in 2.2 .. 2.5")
}

/// What the section points say about the curve they lie on, in the `(q_0, q_0')` plane.
struct Section {
    points: Vec<(f64, f64)>,
    centroid: (f64, f64),
    /// Root-mean-square distance of the states from their mean in `R^2n`.
    radius: f64,
}

/// The two leading principal axes of centred points in `R^d` (orthogonal
/// iteration on their covariance), the plane that carries the invariant curve
/// near its birth (the critical eigenvectors' plane).
fn principal_plane(x: &[Vec<f64>]) -> [Vec<f64>; 2] {
    let d = x[0].len();
    let cov: Vec<f64> = (0..d * d).map(|ij| x.iter().map(|p| p[ij / d] * p[ij % d]).sum::<f64>()).collect();
    let mut q = [
        (0..d).map(|i| (i == 0) as u8 as f64 + 0.1).collect::<Vec<_>>(),
        (0..d).map(|i| (i == 2) as u8 as f64 - 0.1).collect(),
    ];
    for _ in 0..500 {
        for v in q.iter_mut() {
            *v = (0..d).map(|i| (0..d).map(|j| cov[i * d + j] * v[j]).sum()).collect();
        }
        let n0 = q[0].iter().map(|v| v * v).sum::<f64>().sqrt();
        q[0].iter_mut().for_each(|v| *v /= n0);
        let dot: f64 = q[0].iter().zip(&q[1]).map(|(a, b)| a * b).sum();
        let q0 = q[0].clone();
        q[1].iter_mut().zip(&q0).for_each(|(v, a)| *v -= dot * a);
        let n1 = q[1].iter().map(|v| v * v).sum::<f64>().sqrt();
        q[1].iter_mut().for_each(|v| *v /= n1);
    }
    q
}

impl Section {
    /// The states centred, projected on their principal plane and whitened
    /// there (Cholesky factor of the 2x2 covariance), so the curve becomes
    /// close to a circle about the origin.
    fn new(states: &[Vec<f64>]) -> Self {
        let (m, d) = (states.len() as f64, states[0].len());
        let mean: Vec<f64> = (0..d).map(|i| states.iter().map(|y| y[i]).sum::<f64>() / m).collect();
        let centred: Vec<Vec<f64>> = states.iter().map(|y| y.iter().zip(&mean).map(|(a, b)| a - b).collect()).collect();
        let radius = (centred.iter().map(|p| p.iter().map(|v| v * v).sum::<f64>()).sum::<f64>() / m).sqrt();
        let axes = principal_plane(&centred);
        let dot = |p: &[f64], a: &[f64]| p.iter().zip(a).map(|(x, y)| x * y).sum::<f64>();
        let raw: Vec<(f64, f64)> = centred.iter().map(|p| (dot(p, &axes[0]), dot(p, &axes[1]))).collect();
        let cov = |f: &dyn Fn(&(f64, f64)) -> f64| raw.iter().map(f).sum::<f64>() / m;
        let (sxx, sxv, svv) = (cov(&|p| p.0 * p.0), cov(&|p| p.0 * p.1), cov(&|p| p.1 * p.1));
        let l11 = sxx.sqrt();
        let l21 = sxv / l11;
        let l22 = (svv - l21 * l21).sqrt();
        let points = raw.iter().map(|p| (p.0 / l11, (p.1 - l21 * p.0 / l11) / l22)).collect();
        Section { points, centroid: (0.0, 0.0), radius }
    }

    fn angle(&self, p: (f64, f64)) -> f64 {
        (p.1 - self.centroid.1).atan2(p.0 - self.centroid.0)
    }

    /// Smallest over `k = 1..=kmax` of the largest distance between point `i` and point `i + k`.
    fn closest_period(&self, kmax: usize) -> f64 {
        let p = &self.points;
        (1..=kmax)
            .map(|k| p.iter().zip(&p[k..]).map(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1)).fold(0.0, f64::max))
            .fold(f64::INFINITY, f64::min)
    }

    /// Largest gap between consecutive angles about the centroid (sorted, with the wrap).
    fn largest_angle_gap(&self) -> f64 {
        let mut th: Vec<f64> = self.points.iter().map(|&p| self.angle(p)).collect();
        th.sort_by(f64::total_cmp);
        let wrap = th[0] + TAU - th[th.len() - 1];
        th.windows(2).map(|w| w[1] - w[0]).fold(wrap, f64::max)
    }

    /// Largest distance between neighbours in angle order: small on a closed curve.
    fn largest_neighbour_step(&self) -> f64 {
        let mut p = self.points.clone();
        p.sort_by(|a, b| self.angle(*a).total_cmp(&self.angle(*b)));
        let first = p[0];
        p.push(first);
        p.windows(2).map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1)).fold(0.0, f64::max)
    }

    /// Mean turn per period about the centroid, in turns (`(-1/2, 1/2]`).
    fn rotation_number(&self) -> f64 {
        let turns: f64 = self
            .points
            .windows(2)
            .map(|w| {
                let d = self.angle(w[1]) - self.angle(w[0]);
                d - TAU * ((d + PI) / TAU).floor()
            })
            .sum();
        turns / TAU / (self.points.len() - 1) as f64
    }
}

fn settle(model: &Model, omega: f64, y0: &[f64], transient: usize, count: usize) -> Vec<Vec<f64>> {
    let sim = SimOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() };
    poincare_section(model, omega, y0, transient, count, sim).unwrap().points
}

/// Slightly beyond the first Neimark-Sacker point of the branch (where mesh1
/// already loses contact once per period) RK45 settles on a closed invariant
/// curve: the stroboscopic points are periodic with no period up to 50, fill
/// every angle about their centre in the plane of the curve, lie on a ring
/// (not a disc, not a point), the ring grows like `sqrt(Omega - Omega_NS)`
/// (supercritical), the rotation number is the critical multiplier's argument
/// over `2 pi`, and the Lyapunov spectrum is `(0, -, -, -)`.
#[test]
fn rk45_beyond_a_supercritical_neimark_sacker_point_settles_on_a_closed_invariant_curve() {
    let model = torus_model();
    let ns = first_ns(&model);
    let w_ns = ns.point.omega;
    assert_eq!(ns.point.elements[0].regime, ElementRegime::SingleSided, "mesh1 loses contact at the NS point");
    let crit = ns.point.multipliers.iter().copied().find(|z| z.1 > 0.0).expect("a complex critical pair");
    let arg_turns = crit.1.atan2(crit.0) / TAU;
    let mut y0 = orbit_state(&ns.point.coeffs, 2, 16, w_ns);
    y0[0] += 1e-3;
    let before = Section::new(&settle(&model, w_ns - 2e-3, &y0, 3000, 200));
    let mut radii = Vec::new();
    for d in [2e-3, 4e-3] {
        let s = Section::new(&settle(&model, w_ns + d, &y0, 8000, 600));
        let ring = s.points.iter().map(|p| p.0.hypot(p.1));
        let (rmin, rmax) = ring.fold((f64::INFINITY, 0.0f64), |(lo, hi), r| (lo.min(r), hi.max(r)));
        let (per, gap, step, rho) =
            (s.closest_period(50), s.largest_angle_gap(), s.largest_neighbour_step(), s.rotation_number());
        eprintln!(
            "Omega_NS + {d}: radius {:.5e}, whitened ring {rmin:.3} .. {rmax:.3}, closest period-k (k <= 50) {per:.3e}, \
             largest angle gap {gap:.3e}, largest neighbour step {step:.3e}, rotation number {rho:.5} (arg/2pi {arg_turns:.5})",
            s.radius
        );
        assert!(per > 0.05, "d {d}: the section repeats with some period k <= 50 ({per})");
        assert!(gap < 0.1 && step < 0.1, "d {d}: the points do not fill a closed curve (gap {gap}, step {step})");
        assert!(rmin > 0.8 && rmax < 2.0, "d {d}: not a ring about the centre ({rmin} .. {rmax})");
        assert!((rho - arg_turns).abs() < 2e-3, "d {d}: rotation number {rho} against arg/2pi {arg_turns}");
        radii.push(s.radius);
    }
    assert!(before.radius < 0.01 * radii[0], "before the NS point the orbit attracts: radius {}", before.radius);
    // r^2 = a (Omega - Omega_0): the ratio for a doubled distance is sqrt 2, and Omega_0 is the NS point
    let ratio = radii[1] / radii[0];
    let w0 = w_ns + 2e-3 - radii[0].powi(2) * 2e-3 / (radii[1].powi(2) - radii[0].powi(2));
    eprintln!(
        "radius ratio {ratio:.5} (sqrt 2 = {:.5}); Omega_0 of r^2 = a (Omega - Omega_0): {w0:.6}, NS {w_ns:.6}",
        2f64.sqrt()
    );
    assert!((ratio / 2f64.sqrt() - 1.0).abs() < 0.02, "the curve grows like sqrt(Omega - Omega_NS): ratio {ratio}");
    assert!((w0 - w_ns).abs() < 1e-4, "the curve is born at the NS point: {w0} vs {w_ns}");
    let start = settle(&model, w_ns + 4e-3, &y0, 8000, 1);
    let opts = LyapunovOptions {
        sim: SimOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() },
        benettin: BenettinOptions { exponents: 4, transient: 50, intervals: 3000, blocks: 10 },
    };
    let sp = lyapunov_model(&model, w_ns + 4e-3, &start[0], &opts).unwrap();
    let (l, e) = (&sp.exponents, &sp.errors);
    eprintln!("Lyapunov exponents {l:?} +- {e:?}, sum {} (expected {:?})", sp.spectrum_sum, sp.expected_sum);
    assert!(l[0].abs() < 3.0 * e[0], "largest exponent {} +- {} is not zero", l[0], e[0]);
    assert!(l[1] < -3.0 * e[1], "second exponent {} +- {} is not negative", l[1], e[1]);
}
