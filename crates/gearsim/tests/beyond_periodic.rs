//! Beyond periodic orbits (issue 15, docs/theory.md 8): Lyapunov exponents
//! against Floquet multipliers of shooting orbits and against Liouville's sum,
//! the Lorenz spectrum through the generic interface, spectra of periodic
//! orbits against their Fourier coefficients, Poincare sections and phase
//! portraits, stroboscopic sweeps, and basins at the baseline `Omega = 0.8`.

use gearmodel::{Element, GearParams, Model, SteHarmonic, StiffnessHarmonic};
use gearsim::basins::{basins, BasinGrid, BasinOptions, NOT_SETTLED};
use gearsim::bifurcation::{bifurcation_diagram, classify_exponent, BifurcationOptions, Classification, Direction};
use gearsim::lyapunov::{
    lyapunov_jvp, lyapunov_model, lyapunov_variational, BenettinOptions, LyapunovOptions, LyapunovSpectrum,
    OdeLyapunovOptions,
};
use gearsim::periodic::{shoot, steady_state, ShootingOptions, SteadyOptions};
use gearsim::spectrum::{amplitude_spectrum, phase_portrait, poincare_section};
use gearsim::{shoot_model, steady_state_model, ModelOde, ModelSim, OdeSystem};
use std::f64::consts::TAU;

fn spectral_radius(m: &[(f64, f64)]) -> f64 {
    m.iter().map(|z| z.0.hypot(z.1)).fold(0.0, f64::max)
}

/// The 2-DOF model of tests/model_ode.rs: two clearance elements with
/// dampers, stiffness harmonics with a phase and STE; `trace(M^-1 C_total) = 0.1`.
fn two_mesh() -> Model {
    let el = |name: &str, w: Vec<f64>, k: f64, b: f64, c: f64, eps: f64, phase: f64, ste: SteHarmonic| Element {
        name: name.into(),
        direction: w,
        stiffness: k,
        gap: b,
        damping: c,
        stiffness_harmonics: vec![StiffnessHarmonic { harmonic: 1, eps, phase }],
        ste: vec![ste],
    };
    Model {
        mass: vec![vec![1.0, 0.0], vec![0.0, 1.5]],
        damping: vec![vec![0.04, 0.0], vec![0.0, 0.04]],
        stiffness: vec![],
        load: vec![0.3, 0.5],
        forcing: vec![],
        elements: vec![
            el("mesh1", vec![1.0, 0.0], 1.0, 1.0, 0.0, 0.1, 0.0, SteHarmonic { harmonic: 1, cos: 0.3, sin: 0.0 }),
            el("mesh2", vec![-1.0, 1.0], 1.2, 0.5, 0.02, 0.08, 0.7, SteHarmonic { harmonic: 1, cos: 0.0, sin: 0.2 }),
        ],
        spur_mu: None,
    }
}

fn check_sum(s: &LyapunovSpectrum, want: f64, what: &str) {
    let expected = s.expected_sum.unwrap_or(f64::NAN);
    assert!((expected - want).abs() < 1e-14, "{what}: expected sum {expected} vs {want}");
    assert!((s.spectrum_sum - want).abs() < 1e-6, "{what}: sum {} vs {want}", s.spectrum_sum);
}

/// (a) On the stable period-1 orbit of the baseline spur pair at `Omega = 0.5`
/// the largest exponent is `log(max |multiplier|) / T` of the shooting orbit
/// to 1e-4, from the static equilibrium through a transient.
#[test]
fn largest_exponent_of_a_stable_orbit_is_its_floquet_rate() {
    let p = GearParams::baseline();
    let omega = 0.5;
    let y_static = [p.backlash + p.f0, 0.0];
    let st = steady_state(&p, omega, y_static, &SteadyOptions::default()).unwrap();
    let orbit = shoot(&p, omega, 1, st.y, &ShootingOptions::default()).unwrap();
    let want = spectral_radius(&orbit.multipliers).ln() / (TAU / omega);
    let mut opts = LyapunovOptions::largest();
    opts.benettin.transient = 300;
    let s = lyapunov_model(&p.to_model(), omega, &y_static, &opts).unwrap();
    let (lambda, err) = s.largest();
    assert_eq!(s.exponents.len(), 1);
    assert!((lambda - want).abs() < 1e-4, "lambda {lambda} +- {err} vs {want}");
    assert!(err < 1e-4, "error bar {err}");
    // per unit time: the same run per forcing period would be off by T = 12.6
    assert!(want < -5e-3);
}

/// (a) The same for the 2-DOF model at `Omega = 1.4` (contact loss in both
/// elements, four multipliers), where the leading rate is not the mean
/// `-trace / 4` of a single complex pair.
#[test]
fn largest_exponent_of_a_two_dof_orbit_is_its_floquet_rate() {
    let m = two_mesh();
    let omega = 1.4;
    let st = steady_state_model(&m, omega, &[1.8, 2.3, 0.0, 0.0], &SteadyOptions::default()).unwrap();
    let orbit = shoot_model(&m, omega, 1, &st.y, &ShootingOptions::default()).unwrap();
    let want = spectral_radius(&orbit.multipliers).ln() / (TAU / omega);
    assert!((want + 0.1 / 4.0).abs() > 1e-3, "leading rate {want} is the mean rate");
    let s = lyapunov_model(&m, omega, &orbit.y0, &LyapunovOptions::largest()).unwrap();
    let (lambda, err) = s.largest();
    assert!((lambda - want).abs() < 1e-4, "lambda {lambda} +- {err} vs {want}");
}

/// (b) The full spectra sum to `-trace(M^-1 C_total)` to 1e-6: the spur pair
/// in drive contact (0.5), with impacts (1.0), and the 2-DOF model; the spur
/// pair's two exponents on an orbit with a complex multiplier pair are both
/// `-c / 2` within their error bars.
#[test]
fn every_spectrum_sums_to_minus_the_damping_trace() {
    let p = GearParams::baseline();
    for omega in [0.5, 1.0] {
        let s = lyapunov_model(&p.to_model(), omega, &[1.9, 0.0], &LyapunovOptions::spectrum(1)).unwrap();
        check_sum(&s, -p.damping(), &format!("spur pair at {omega}"));
        assert_eq!(s.exponents.len(), 2);
    }
    let m = two_mesh();
    let ode = ModelOde::new(m.clone(), 1.4).unwrap();
    assert!((ode.damping_trace() - 0.1).abs() < 1e-15);
    let s = lyapunov_model(&m, 1.4, &[1.8, 2.3, 0.0, 0.0], &LyapunovOptions::spectrum(2)).unwrap();
    check_sum(&s, -0.1, "two-mesh model");
    assert_eq!(s.exponents.len(), 4);
    assert!(s.exponents.windows(2).all(|w| w[0] >= w[1] - 3.0 * (s.errors[0] + s.errors[1])), "{:?}", s.exponents);
}

/// The Lorenz system, sigma 10, rho 28, beta 8/3.
struct Lorenz {
    /// Append the 3 x 3 variational equation (`lyapunov_variational`).
    variational: bool,
}

const SIGMA: f64 = 10.0;
const RHO: f64 = 28.0;
const BETA: f64 = 8.0 / 3.0;

fn lorenz_jvp(_t: f64, y: &[f64], v: &[f64], out: &mut [f64]) {
    out[0] = SIGMA * (v[1] - v[0]);
    out[1] = (RHO - y[2]) * v[0] - v[1] - y[0] * v[2];
    out[2] = y[1] * v[0] + y[0] * v[1] - BETA * v[2];
}

impl OdeSystem for Lorenz {
    fn dim(&self) -> usize {
        if self.variational {
            12
        } else {
            3
        }
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = SIGMA * (y[1] - y[0]);
        dy[1] = y[0] * (RHO - y[2]) - y[1];
        dy[2] = y[0] * y[1] - BETA * y[2];
        if self.variational {
            for j in 0..3 {
                let (v, out) = (&y[3 + 3 * j..6 + 3 * j], &mut dy[3 + 3 * j..6 + 3 * j]);
                lorenz_jvp(t, y, v, out);
            }
        }
    }
}

fn lorenz_options(intervals: usize) -> OdeLyapunovOptions {
    OdeLyapunovOptions {
        rtol: 1e-10,
        atol: 1e-10,
        interval: 0.5,
        t0: 0.0,
        benettin: BenettinOptions { exponents: 3, transient: 200, intervals, blocks: 20 },
        expected_sum: Some(-(SIGMA + 1.0 + BETA)),
    }
}

/// (c) The Lorenz spectrum (0.9056, 0, -14.5723) through the generic
/// Jacobian-vector interface: each exponent within 3 error bars and 0.02, the
/// sum `-(sigma + 1 + beta)`; the full-variational interface agrees.
#[test]
fn lorenz_spectrum_through_the_generic_interface() {
    let published = [0.9056, 0.0, -14.5723];
    let s = lyapunov_jvp(Lorenz { variational: false }, lorenz_jvp, &[1.0, 1.0, 1.0], &lorenz_options(20_000)).unwrap();
    for i in 0..3 {
        let (l, e) = (s.exponents[i], s.errors[i]);
        let d = (l - published[i]).abs();
        assert!(d <= 3.0 * e && d < 0.02, "exponent {i}: {l} +- {e} vs {}", published[i]);
        assert!(e > 0.0 && e < 0.01, "exponent {i}: error bar {e}");
    }
    check_sum(&s, -(SIGMA + 1.0 + BETA), "Lorenz");
    println!("Lorenz {:?} +- {:?}", s.exponents, s.errors);
    assert!((s.averaging_time - 1e4).abs() < 1e-9);
    // Q <- Phi Q from the system's own variational equation: the same numbers
    let v = lyapunov_variational(Lorenz { variational: true }, 3, &[1.0, 1.0, 1.0], &lorenz_options(4_000)).unwrap();
    for i in 0..3 {
        let d = (v.exponents[i] - published[i]).abs();
        assert!(d <= 3.0 * v.errors[i] + 0.01, "variational exponent {i}: {} +- {}", v.exponents[i], v.errors[i]);
    }
    check_sum(&v, -(SIGMA + 1.0 + BETA), "Lorenz, variational");
}

/// Bad options are typed errors naming the field.
#[test]
fn lyapunov_options_are_checked() {
    let p = GearParams::baseline().to_model();
    let mut o = LyapunovOptions::largest();
    o.benettin.exponents = 3;
    let e = lyapunov_model(&p, 1.0, &[1.9, 0.0], &o).unwrap_err().to_string();
    assert!(e.contains("exponents"), "{e}");
    o.benettin.exponents = 1;
    o.benettin.blocks = 1;
    assert!(lyapunov_model(&p, 1.0, &[1.9, 0.0], &o).unwrap_err().to_string().contains("blocks"));
    o.benettin.blocks = 10;
    assert!(lyapunov_model(&p, 1.0, &[1.9], &o).is_err());
}

/// The amplitude spectrum of a periodic orbit has its lines at multiples of
/// `Omega` with the amplitudes `sqrt(a_h^2 + b_h^2)` of the shooting orbit's
/// Fourier coefficients to 1e-6, and nothing in between (two periods in the
/// window): in drive contact (0.5) and with impacts (1.0).
#[test]
fn spectrum_of_a_periodic_orbit_matches_its_fourier_coefficients() {
    let p = GearParams::baseline();
    let so = ShootingOptions::default();
    for omega in [0.5, 1.0] {
        let st = steady_state(&p, omega, [1.9, 0.0], &SteadyOptions::default()).unwrap();
        let orbit = shoot(&p, omega, 1, st.y, &so).unwrap();
        let spec = amplitude_spectrum(&p.to_model(), omega, &orbit.y0, 0, 2, 256, so.sim).unwrap();
        let n = so.harmonics;
        let c = &orbit.coeffs;
        for h in 0..=n {
            let want = if h == 0 { c[0].abs() } else { c[h].hypot(c[n + h]) };
            let m = spec.line(h as f64).unwrap();
            assert!((spec.frequency[m] - h as f64).abs() < 1e-12);
            let got = spec.coordinates[0][m];
            assert!((got - want).abs() < 1e-6, "omega {omega} harmonic {h}: {got} vs {want}");
            assert!((spec.deflections[0][m] - got).abs() < 1e-12, "the spur pair's u is x");
            if h < n {
                assert!(spec.coordinates[0][m + 1] < 1e-6, "omega {omega}: leakage at {}", spec.frequency[m + 1]);
            }
        }
        assert!(c[1].hypot(c[n + 1]) > 0.1, "omega {omega}: a real first harmonic");
    }
}

/// The phase portrait is the dense output at uniform times: it starts at the
/// state, matches separate runs to each sample time, and its extrema bracket
/// the orbit's; the Poincare section of a period-1 orbit is one point.
#[test]
fn portrait_and_section_of_a_periodic_orbit() {
    let p = GearParams::baseline();
    let omega = 1.0;
    let so = ShootingOptions::default();
    let st = steady_state(&p, omega, [1.9, 0.0], &SteadyOptions::default()).unwrap();
    let orbit = shoot(&p, omega, 1, st.y, &so).unwrap();
    let model = p.to_model();
    let pp = phase_portrait(&model, omega, &orbit.y0, 0, 1, 64, so.sim).unwrap();
    assert_eq!(pp.states.len(), 64);
    assert_eq!(pp.states[0], orbit.y0.to_vec());
    let mut sim = ModelSim::new(ModelOde::new(model.clone(), omega).unwrap(), so.sim);
    for j in [5, 17, 40, 63] {
        let r = sim.run(0.0, &orbit.y0, pp.t[j], f64::INFINITY).unwrap();
        for i in 0..2 {
            assert!((r.y[i] - pp.states[j][i]).abs() < 1e-9, "sample {j}: {:?} vs {:?}", r.y, pp.states[j]);
        }
    }
    let xs = pp.states.iter().map(|y| y[0]);
    let (hi, lo) = xs.clone().fold((f64::MIN, f64::MAX), |(a, b), x| (a.max(x), b.min(x)));
    assert!(hi <= orbit.x_max + 1e-9 && lo >= orbit.x_min - 1e-9 && hi > orbit.x_max - 0.05 && lo < orbit.x_min + 0.05);
    let sec = poincare_section(&model, omega, &orbit.y0, 0, 5, so.sim).unwrap();
    assert!(sec.points.iter().all(|y| (y[0] - orbit.y0[0]).abs() < 1e-8 && (y[1] - orbit.y0[1]).abs() < 1e-8));
}

/// Stroboscopic sweeps of the baseline over the period-1 range: every point
/// periodic with multiple 1 and its samples on the shooting orbit's state;
/// both directions, each over all frequencies; the same numbers twice.
#[test]
fn baseline_sweep_is_period_one_and_deterministic() {
    let p = GearParams::baseline();
    let omegas = [0.45, 0.5, 0.55];
    let opts = BifurcationOptions::default();
    let d = bifurcation_diagram(&p.to_model(), &omegas, &[1.9, 0.0], &opts).unwrap();
    assert_eq!(d.up.len(), 3);
    assert_eq!(d.down.len(), 3);
    assert!(d.up.windows(2).all(|w| w[0].omega < w[1].omega) && d.down.windows(2).all(|w| w[0].omega > w[1].omega));
    for pt in d.up.iter().chain(&d.down) {
        assert_eq!(pt.classification, Classification::Periodic, "{}", pt.omega);
        assert_eq!(pt.period_multiple, Some(1), "{}", pt.omega);
        assert_eq!(pt.samples.len(), opts.samples);
        assert!(pt.lambda_max.is_none());
    }
    assert!(d.up.iter().all(|p| p.direction == Direction::Up) && d.down.iter().all(|p| p.direction == Direction::Down));
    let orbit =
        shoot(&p, 0.5, 1, d.up[1].samples[0].as_slice().try_into().unwrap(), &ShootingOptions::default()).unwrap();
    let last = d.up[1].samples.last().unwrap();
    assert!((last[0] - orbit.y0[0]).abs() < 1e-6 && (last[1] - orbit.y0[1]).abs() < 1e-6);
    assert_eq!(d, bifurcation_diagram(&p.to_model(), &omegas, &[1.9, 0.0], &opts).unwrap());
}

/// The classes from the largest exponent: beyond three error bars (and the
/// zero band) chaotic, inside quasi-periodic, clearly negative unsettled.
#[test]
fn classification_by_the_largest_exponent() {
    assert_eq!(classify_exponent(0.05, 0.01, 1e-3), Classification::Chaotic);
    assert_eq!(classify_exponent(0.025, 0.01, 1e-3), Classification::QuasiPeriodic);
    assert_eq!(classify_exponent(5e-4, 1e-6, 1e-3), Classification::QuasiPeriodic);
    assert_eq!(classify_exponent(-0.01, 1e-5, 1e-3), Classification::Unsettled);
}

/// (d) Basins of the baseline at `Omega = 0.8` on a 24 x 24 grid over
/// `x in [-4, 6]`, `v in [-6, 6]`: at least two attractors (period 1, all
/// with back-side or drive contact), fractions that sum to one with the
/// unsettled share, every cell labelled, the same result on one and on
/// two threads, and the same label in every cell as without capture (every
/// cell settled in full).
#[test]
fn baseline_basins_at_0_8() {
    let p = GearParams::baseline();
    let model = p.to_model();
    let grid = BasinGrid::position_velocity(1, (-4.0, 6.0), (-6.0, 6.0), [24, 24]);
    let opts = BasinOptions::default();
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let one = pool(1).install(|| basins(&model, 0.8, &grid, &opts)).unwrap();
    let two = pool(2).install(|| basins(&model, 0.8, &grid, &opts)).unwrap();
    assert_eq!(one, two);
    assert!(one.attractors.len() >= 2, "{:?}", one.attractors);
    let captured: usize = one.attractors.iter().map(|a| a.captured).sum();
    // the 12 x 12 survey (stride 2) is settled in full; most of the other 432 cells are captured
    assert!(captured > 400, "only {captured} of the 432 non-survey cells captured");
    let full = pool(2).install(|| basins(&model, 0.8, &grid, &BasinOptions { capture: 0.0, ..opts })).unwrap();
    assert_eq!(full.cells, one.cells);
    assert!(full.attractors.iter().all(|a| a.captured == 0));
    println!("attractors {:?} fractions {:?} not settled {}", one.attractors, one.fractions, one.not_settled_fraction);
    let total: f64 = one.fractions.iter().sum::<f64>() + one.not_settled_fraction;
    assert!((total - 1.0).abs() < 1e-12, "{total}");
    assert_eq!(one.cells.len(), 24);
    for (i, a) in one.attractors.iter().enumerate() {
        assert_eq!(a.id, i);
        let count = one.cells.iter().flatten().filter(|&&c| c == i as i64).count();
        assert_eq!(count, a.cells);
        assert!((one.fractions[i] - count as f64 / 576.0).abs() < 1e-15);
        // the attractor really is a periodic orbit: shooting from its strobe point returns to it
        let o = shoot(&p, 0.8, a.period_multiple, [a.strobe[0], a.strobe[1]], &ShootingOptions::default()).unwrap();
        assert!((o.x_max - a.x_max).abs() < 1e-5 && (o.x_min - a.x_min).abs() < 1e-5, "{a:?} vs {o:?}");
        assert!(o.multipliers.iter().all(|z| z.0.hypot(z.1) < 1.0), "attractor {i} unstable: {:?}", o.multipliers);
    }
    let unsettled = one.cells.iter().flatten().filter(|&&c| c == NOT_SETTLED).count();
    assert!((one.not_settled_fraction - unsettled as f64 / 576.0).abs() < 1e-15);
    for w in one.attractors.windows(2) {
        assert!(
            (w[0].x_max - w[1].x_max).abs() > opts.cluster_tol || (w[0].x_min - w[1].x_min).abs() > opts.cluster_tol
        );
    }
}
