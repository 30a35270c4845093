//! A Neimark-Sacker point located on a branch of a 2-DOF model, checked in the
//! time domain: RK45 stroboscopic samples settle on a fixed point before it and
//! leave the orbit beyond it.

use gearmodel::{Element, Model, ModelParam, StiffnessHarmonic};
use gearsim::{ModelOde, ModelSim, SimOptions};
use ihbm::frc::CurveOptions;
use ihbm::mdof_frc::{trace_model, ModelEventKind};
use std::f64::consts::TAU;

/// Modes 1 and sqrt 3, mesh stiffness variations a quarter period apart.
fn idler_like() -> Model {
    let mesh = |name: &str, w: Vec<f64>, ph: f64| Element {
        name: name.into(),
        direction: w,
        stiffness: 1.0,
        gap: 1.0,
        damping: 0.01,
        stiffness_harmonics: vec![StiffnessHarmonic { harmonic: 1, eps: 0.1, phase: ph }],
        ste: vec![],
    };
    Model {
        mass: vec![vec![2.0 / 3.0, 1.0 / 3.0], vec![1.0 / 3.0, 2.0 / 3.0]],
        damping: vec![],
        stiffness: vec![],
        load: vec![0.6, 0.6],
        forcing: vec![],
        elements: vec![mesh("mesh1", vec![1.0, 0.0], 0.0), mesh("mesh2", vec![0.0, 1.0], std::f64::consts::FRAC_PI_2)],
        spur_mu: None,
    }
}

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
    let model = idler_like();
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
