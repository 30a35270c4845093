//! Hill's method for the generic model against the monodromy multipliers:
//! the spur pair through the generic path (equal to the spur pair's own Hill
//! and monodromy), two uncoupled spur pairs in one block-diagonal model (each
//! block's multipliers), and a 3-DOF rotor with three elements losing contact
//! (agreement improving with N).

use gearmodel::{Forcing, Model, ModelParam};
use ihbm::frc::CurveOptions;
use ihbm::mdof::{solve_model, ModelPoint, ModelSolveOptions};
use ihbm::mdof_floquet::sort_multipliers;
use ihbm::mdof_frc::trace_model;
use ihbm::mdof_hill::hill_multipliers;
use ihbm::{GearHb, GearParams, ModelHb, MonodromyOptions, NewtonOptions};

/// A fine monodromy step: the comparison is then limited by the harmonic truncation, not by Magnus.
fn opts(n: usize) -> ModelSolveOptions {
    ModelSolveOptions {
        harmonics: n,
        monodromy: MonodromyOptions { max_step: 0.002 },
        newton: NewtonOptions { step_tol: 1e-13, residual_tol: 1e-12, ..Default::default() },
        ..Default::default()
    }
}

/// Largest distance between two multiplier lists matched in order (both sorted the same way).
fn dist(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x.0 - y.0).hypot(x.1 - y.1)).fold(0.0, f64::max)
}

fn resized(a: &[f64], n: usize, from: usize, to: usize) -> Vec<f64> {
    let (d0, d1) = (2 * from + 1, 2 * to + 1);
    let mut out = vec![0.0; n * d1];
    for i in 0..n {
        let m = from.min(to);
        out[i * d1] = a[i * d0];
        out[i * d1 + 1..=i * d1 + m].copy_from_slice(&a[i * d0 + 1..=i * d0 + m]);
        out[i * d1 + to + 1..=i * d1 + to + m].copy_from_slice(&a[i * d0 + from + 1..=i * d0 + from + m]);
    }
    out
}

fn hill(model: &Model, p: &ModelPoint) -> Vec<(f64, f64)> {
    let mut sys = ModelHb::new(model.clone(), p.harmonics, p.nu).unwrap();
    hill_multipliers(&mut sys, &p.coeffs, p.omega).unwrap()
}

#[test]
fn spur_pair_through_the_generic_path_equals_the_spur_hill_and_monodromy() {
    let p = GearParams::baseline();
    let model = p.to_model();
    let curve = trace_model(&model, ModelParam::Omega, f64::NAN, 0.6, 1.2, None, &CurveOptions::default()).unwrap();
    let unstable = curve.points.iter().find(|q| !q.stable).unwrap();
    // (omega, guess, tolerance against the monodromy): without contact loss to
    // rounding; with contact loss the two estimates differ by the truncation at N = 64
    let cases = [(0.5, None, 1e-11), (1.0, None, 2e-6), (unstable.omega, Some(unstable.coeffs.clone()), 2e-6)];
    let n = 64;
    for (omega, guess, tol) in cases {
        let g = guess.map(|g| resized(&g, 1, 11, n));
        let pt = solve_model(&model, omega, g.as_deref(), &opts(n)).unwrap();
        let h = hill(&model, &pt);
        let mut spur = ihbm::hill::hill_multipliers(&mut GearHb::new(p.clone(), n, 1).unwrap(), &pt.coeffs, omega)
            .unwrap()
            .to_vec();
        sort_multipliers(&mut spur);
        // the same Jacobian to rounding: the eigenvalues of the companion matrix agree to 1e-11
        assert!(dist(&h, &spur) < 1e-11, "Omega {omega}: generic {h:?} spur {spur:?}");
        let d = dist(&h, &pt.floquet.multipliers);
        assert!(d < tol, "Omega {omega}: hill {h:?} monodromy {:?}", pt.floquet.multipliers);
        assert_eq!(h[0].0.hypot(h[0].1) < 1.0, pt.floquet.stable);
    }
}

/// Two uncoupled spur pairs (different parameters) as one 2-DOF model.
fn two_copies(p1: &GearParams, p2: &GearParams) -> Model {
    let (m1, m2) = (p1.to_model(), p2.to_model());
    let mut mesh1 = m1.elements[0].clone();
    mesh1.direction = vec![1.0, 0.0];
    let mut mesh2 = m2.elements[0].clone();
    mesh2.name = "mesh2".into();
    mesh2.direction = vec![0.0, 1.0];
    let harmonics = m1.forcing.iter().chain(&m2.forcing).map(|f| f.harmonic).max().unwrap_or(0);
    let entry = |m: &Model, j: usize| m.forcing.iter().find(|f| f.harmonic == j).map_or(0.0, |f| f.omega2_cos[0]);
    let forcing = (1..=harmonics)
        .map(|j| Forcing {
            harmonic: j,
            cos: vec![],
            sin: vec![],
            omega2_cos: vec![entry(&m1, j), entry(&m2, j)],
            omega2_sin: vec![],
        })
        .collect();
    Model {
        mass: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
        damping: vec![vec![m1.damping[0][0], 0.0], vec![0.0, m2.damping[0][0]]],
        stiffness: vec![],
        load: vec![p1.f0, p2.f0],
        forcing,
        elements: vec![mesh1, mesh2],
        spur_mu: None,
    }
}

#[test]
fn uncoupled_copies_give_each_blocks_hill_multipliers() {
    let p1 = GearParams::baseline();
    let p2 = GearParams { eps: 0.06, mu: 0.25, f0: 1.2, ste: vec![0.04], backlash: 0.8 };
    let both = two_copies(&p1, &p2);
    let n = 32;
    for omega in [0.5, 1.0, 1.6] {
        let s1 = solve_model(&p1.to_model(), omega, None, &opts(n)).unwrap();
        let s2 = solve_model(&p2.to_model(), omega, None, &opts(n)).unwrap();
        let s = solve_model(&both, omega, None, &opts(n)).unwrap();
        let mut want: Vec<(f64, f64)> =
            hill(&p1.to_model(), &s1).into_iter().chain(hill(&p2.to_model(), &s2)).collect();
        sort_multipliers(&mut want);
        let h = hill(&both, &s);
        assert!(dist(&h, &want) < 1e-10, "Omega {omega}: {h:?} vs blocks {want:?}");
        let d = dist(&h, &s.floquet.multipliers);
        assert!(d < 2e-5, "Omega {omega}: hill {h:?} monodromy {:?}", s.floquet.multipliers);
        println!("Omega {omega}: hill vs monodromy {d:.2e}");
    }
}

/// Orbits of the rotor with contact loss in two or three elements, stable and
/// unstable (a real multiplier above 1, one below -1): Hill and monodromy
/// approach each other as N grows (by a factor above 4 per doubling of N)
/// and agree to 5e-5 at N = 64.
#[test]
fn rotor_with_three_elements_hill_converges_to_the_monodromy() {
    let model = gearmodel::reference::rotor_3dof();
    let co = CurveOptions { harmonics: 16, ..Default::default() };
    let curve = trace_model(&model, ModelParam::Omega, f64::NAN, 0.5, 2.0, None, &co).unwrap();
    let lost = |q: &&ihbm::mdof_frc::ModelCurvePoint| {
        q.elements.iter().filter(|e| e.regime != ihbm::mdof::ElementRegime::NoContactLoss).count()
    };
    let pick = |f: &dyn Fn(&ihbm::mdof_frc::ModelCurvePoint) -> bool| {
        curve.points.iter().filter(|q| f(q)).max_by_key(|q| lost(q)).expect("such a point").clone()
    };
    let cases = [
        pick(&|q| q.stable && q.elements.iter().all(|e| e.regime != ihbm::mdof::ElementRegime::NoContactLoss)),
        pick(&|q| !q.stable && q.multipliers[0].0 > 1.0 && q.multipliers[0].1 == 0.0),
        pick(&|q| !q.stable && q.multipliers[0].0 < -1.0),
    ];
    for c in &cases {
        let mut errors = Vec::new();
        for n in [16usize, 32, 64] {
            let pt = solve_model(&model, c.omega, Some(&resized(&c.coeffs, 3, 16, n)), &opts(n)).unwrap();
            let regimes: Vec<_> = pt.elements.iter().map(|e| e.regime.as_str()).collect();
            let h = hill(&model, &pt);
            errors.push(dist(&h, &pt.floquet.multipliers));
            assert_eq!(h[0].0.hypot(h[0].1) < 1.0, pt.floquet.stable);
            println!("Omega {:.6} N {n} {regimes:?}: |hill - monodromy| = {:.2e}", c.omega, errors.last().unwrap());
        }
        // both estimates carry the truncation of the switching times; their
        // difference falls like N^-2.7 .. N^-3 here (factors 6 .. 8 per doubling)
        assert!(errors[0] > 4.0 * errors[1] && errors[1] > 4.0 * errors[2], "Omega {}: {errors:?}", c.omega);
        assert!(errors[2] < 5e-5, "Omega {}: {errors:?}", c.omega);
    }
}
