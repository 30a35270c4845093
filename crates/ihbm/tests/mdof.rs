//! The generic model in harmonic balance against independent truth: the spur
//! pair's own solver, exact linear time-invariant solutions, uncoupled copies,
//! central differences of the residual, AFT.

use gearmodel::{Element, Forcing, Model, ModelParam, SteHarmonic, StiffnessHarmonic};
use ihbm::mdof::{solve_model, ModelSolveOptions};
use ihbm::{solve_point, Assembly, GearParams, HbSystem, ModelHb, NewtonOptions, SolveOptions};
use std::f64::consts::PI;

fn newton() -> NewtonOptions {
    NewtonOptions { step_tol: 1e-13, residual_tol: 1e-12, ..Default::default() }
}

fn mopts(n: usize) -> ModelSolveOptions {
    ModelSolveOptions { harmonics: n, newton: newton(), ..Default::default() }
}

fn sorted(mut m: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    ihbm::mdof_floquet::sort_multipliers(&mut m);
    m
}

/// The spur pair through the generic path gives the spur solver's numbers.
#[test]
fn spur_pair_as_generic_model_equals_the_spur_solver() {
    let p = GearParams::baseline();
    let model = p.to_model();
    for &(omega, n) in &[(0.5, 11usize), (1.0, 11), (1.6, 11), (0.8, 32), (1.3, 64)] {
        let old =
            solve_point(&p, omega, &SolveOptions { harmonics: n, newton: newton(), ..Default::default() }).unwrap();
        let new = solve_model(&model, omega, None, &mopts(n)).unwrap();
        for (k, (a, b)) in old.solution.coeffs.iter().zip(&new.coeffs).enumerate() {
            assert!((a - b).abs() < 1e-12, "omega {omega} N {n} coeff {k}: {a} vs {b}");
        }
        assert!((old.solution.x_max() - new.elements[0].u_max).abs() < 1e-12);
        assert!((old.solution.x_min() - new.elements[0].u_min).abs() < 1e-12);
        let om = sorted(old.floquet.multipliers.to_vec());
        for (a, b) in om.iter().zip(&new.floquet.multipliers) {
            assert!((a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12, "omega {omega}: {a:?} vs {b:?}");
        }
        assert!(new.floquet.liouville_error < 1e-10);
        assert_eq!(old.floquet.stable, new.floquet.stable);
    }
}

/// Two uncoupled spur pairs (different parameters) in one block-diagonal model.
#[test]
fn uncoupled_copies_give_each_blocks_numbers() {
    let p1 = GearParams::baseline();
    let p2 = GearParams { eps: 0.06, mu: 0.25, f0: 1.2, ste: vec![0.04], backlash: 0.8 };
    let (m1, m2) = (p1.to_model(), p2.to_model());
    let mut mesh2 = m2.elements[0].clone();
    mesh2.name = "mesh2".into();
    mesh2.direction = vec![0.0, 1.0];
    let mut mesh1 = m1.elements[0].clone();
    mesh1.direction = vec![1.0, 0.0];
    let forcing = vec![
        Forcing { harmonic: 1, cos: vec![], sin: vec![], omega2_cos: vec![-0.05, -0.04], omega2_sin: vec![] },
        Forcing { harmonic: 2, cos: vec![], sin: vec![], omega2_cos: vec![-4.0 * 0.02, 0.0], omega2_sin: vec![] },
        Forcing { harmonic: 3, cos: vec![], sin: vec![], omega2_cos: vec![-9.0 * 0.01, 0.0], omega2_sin: vec![] },
    ];
    let both = Model {
        mass: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
        damping: vec![vec![p1.damping(), 0.0], vec![0.0, p2.damping()]],
        stiffness: vec![],
        load: vec![p1.f0, p2.f0],
        forcing,
        elements: vec![mesh1, mesh2],
        spur_mu: None,
    };
    let n = 16;
    for omega in [0.5, 1.0, 1.6] {
        let s1 = solve_model(&m1, omega, None, &mopts(n)).unwrap();
        let s2 = solve_model(&m2, omega, None, &mopts(n)).unwrap();
        let s = solve_model(&both, omega, None, &mopts(n)).unwrap();
        for (blk, single) in [(0usize, &s1), (1, &s2)] {
            for (a, b) in s.coordinate(blk).iter().zip(&single.coeffs) {
                assert!((a - b).abs() < 1e-11, "omega {omega} block {blk}: {a} vs {b}");
            }
        }
        let mut want: Vec<(f64, f64)> = s1.floquet.multipliers.iter().chain(&s2.floquet.multipliers).copied().collect();
        want = sorted(want);
        for (a, b) in want.iter().zip(&s.floquet.multipliers) {
            assert!((a.0 - b.0).abs() < 1e-10 && (a.1.abs() - b.1.abs()).abs() < 1e-10, "{a:?} vs {b:?}");
        }
    }
}

fn mat_cplx_solve(a: &[Vec<(f64, f64)>], b: &[(f64, f64)]) -> Vec<(f64, f64)> {
    // Gaussian elimination on complex numbers, partial pivoting
    let n = b.len();
    let mut m: Vec<Vec<(f64, f64)>> = a.to_vec();
    let mut r = b.to_vec();
    let mul = |x: (f64, f64), y: (f64, f64)| (x.0 * y.0 - x.1 * y.1, x.0 * y.1 + x.1 * y.0);
    let div = |x: (f64, f64), y: (f64, f64)| {
        let d = y.0 * y.0 + y.1 * y.1;
        ((x.0 * y.0 + x.1 * y.1) / d, (x.1 * y.0 - x.0 * y.1) / d)
    };
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| m[i][c].0.hypot(m[i][c].1).total_cmp(&m[j][c].0.hypot(m[j][c].1))).unwrap();
        m.swap(p, c);
        r.swap(p, c);
        for i in c + 1..n {
            let f = div(m[i][c], m[c][c]);
            for j in c..n {
                let t = mul(f, m[c][j]);
                m[i][j] = (m[i][j].0 - t.0, m[i][j].1 - t.1);
            }
            let t = mul(f, r[c]);
            r[i] = (r[i].0 - t.0, r[i].1 - t.1);
        }
    }
    let mut x = vec![(0.0, 0.0); n];
    for i in (0..n).rev() {
        let mut s = r[i];
        for j in i + 1..n {
            let t = mul(m[i][j], x[j]);
            s = (s.0 - t.0, s.1 - t.1);
        }
        x[i] = div(s, m[i][i]);
    }
    x
}

fn three_dof_linear() -> Model {
    let el = |name: &str, w: Vec<f64>, k: f64, c: f64, ste: Vec<SteHarmonic>| Element {
        name: name.into(),
        direction: w,
        stiffness: k,
        gap: 0.0,
        damping: c,
        stiffness_harmonics: vec![],
        ste,
    };
    Model {
        mass: vec![vec![2.0, 0.3, 0.0], vec![0.3, 1.0, 0.1], vec![0.0, 0.1, 1.5]],
        damping: vec![vec![0.02, 0.0, 0.0], vec![0.0, 0.01, 0.0], vec![0.0, 0.0, 0.03]],
        stiffness: vec![vec![0.5, -0.1, 0.0], vec![-0.1, 0.4, 0.0], vec![0.0, 0.0, 0.2]],
        load: vec![0.3, -0.2, 0.5],
        forcing: vec![
            Forcing {
                harmonic: 1,
                cos: vec![0.1, 0.0, 0.2],
                sin: vec![0.0, 0.05, 0.0],
                omega2_cos: vec![0.0, -0.03, 0.0],
                omega2_sin: vec![0.02, 0.0, 0.0],
            },
            Forcing {
                harmonic: 2,
                cos: vec![0.0, 0.07, 0.0],
                sin: vec![0.04, 0.0, 0.0],
                omega2_cos: vec![],
                omega2_sin: vec![0.0, 0.0, 0.01],
            },
        ],
        elements: vec![
            el("mesh", vec![1.0, -1.0, 0.0], 1.0, 0.02, vec![SteHarmonic { harmonic: 1, cos: 0.05, sin: 0.01 }]),
            el("shaft", vec![0.0, 1.0, -1.0], 0.7, 0.0, vec![]),
            el("bearing", vec![0.0, 0.0, 1.0], 1.2, 0.01, vec![SteHarmonic { harmonic: 2, cos: 0.0, sin: 0.02 }]),
        ],
        spur_mu: None,
    }
}

/// No gaps, no stiffness harmonics: the model is LTI, and each harmonic solves
/// `(K_lin - (j Omega)^2 M + i j Omega C_total) X_j = F_j` with the element STE
/// moved to the right-hand side.
#[test]
fn linear_time_invariant_model_matches_the_exact_harmonic_solution() {
    let model = three_dof_linear().validated().unwrap();
    let n = model.dof();
    let ct = model.total_damping();
    let mut kl = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..n {
            kl[i][j] = model.stiffness[i][j]
                + model.elements.iter().map(|e| e.stiffness * e.direction[i] * e.direction[j]).sum::<f64>();
        }
    }
    for &omega in &[0.37, 0.9, 1.7] {
        let sol = solve_model(&model, omega, None, &mopts(5)).unwrap();
        // mean: K_lin X0 = F0
        let x0 = mat_cplx_solve(
            &kl.iter().map(|r| r.iter().map(|&v| (v, 0.0)).collect()).collect::<Vec<_>>(),
            &model.load.iter().map(|&v| (v, 0.0)).collect::<Vec<_>>(),
        );
        for i in 0..n {
            assert!((sol.coordinate(i)[0] - x0[i].0).abs() < 1e-12, "mean {i}");
        }
        for j in 1..=3usize {
            let jw = j as f64 * omega;
            let a: Vec<Vec<(f64, f64)>> = (0..n)
                .map(|r| (0..n).map(|c| (kl[r][c] - jw * jw * model.mass[r][c], jw * ct[r * n + c])).collect())
                .collect();
            // F_j as complex amplitude: f = Re(F e^{i j Omega t}), F = P - i Q (cos, sin parts)
            let mut f = vec![(0.0, 0.0); n];
            for fo in model.forcing.iter().filter(|fo| fo.harmonic == j) {
                for i in 0..n {
                    let e = |v: &[f64]| Forcing::entry(v, i);
                    f[i].0 += e(&fo.cos) + omega * omega * e(&fo.omega2_cos);
                    f[i].1 -= e(&fo.sin) + omega * omega * e(&fo.omega2_sin);
                }
            }
            for e in &model.elements {
                for h in e.ste.iter().filter(|h| h.harmonic == j) {
                    // k w s + c w s', s = Re(S e^{i j Omega t}), S = cos - i sin
                    let s = (h.cos, -h.sin);
                    let amp = (e.stiffness * s.0 - e.damping * jw * s.1, e.stiffness * s.1 + e.damping * jw * s.0);
                    for i in 0..n {
                        f[i].0 += e.direction[i] * amp.0;
                        f[i].1 += e.direction[i] * amp.1;
                    }
                }
            }
            let x = mat_cplx_solve(&a, &f);
            let nh = sol.harmonics;
            for i in 0..n {
                let q = sol.coordinate(i);
                let (gc, gs) = (q[j], q[nh + j]);
                assert!((gc - x[i].0).abs() < 1e-12, "omega {omega} j {j} coord {i}: cos {gc} vs {}", x[i].0);
                assert!((gs + x[i].1).abs() < 1e-12, "omega {omega} j {j} coord {i}: sin {gs} vs {}", -x[i].1);
            }
        }
    }
}

/// A 3-DOF model with three gap elements, one with two stiffness harmonics and a phase.
fn three_dof_gaps() -> Model {
    let mut m = three_dof_linear();
    m.elements[0].gap = 0.4;
    m.elements[0].stiffness_harmonics = vec![
        StiffnessHarmonic { harmonic: 1, eps: 0.08, phase: 0.3 },
        StiffnessHarmonic { harmonic: 2, eps: 0.03, phase: -1.1 },
    ];
    m.elements[1].gap = 0.2;
    m.elements[1].stiffness_harmonics = vec![StiffnessHarmonic { harmonic: 1, eps: 0.05, phase: 0.0 }];
    m.elements[2].gap = 0.25;
    m.validated().unwrap()
}

/// A state where every element's deflection crosses both `±b_e` at some tau.
fn rough_state(n_h: usize, dofs: usize) -> Vec<f64> {
    let d1 = 2 * n_h + 1;
    let mut a = vec![0.0; dofs * d1];
    for i in 0..dofs {
        a[i * d1] = 0.1 * (i as f64 - 1.0);
        a[i * d1 + 1] = 0.9 * (1.0 + i as f64);
        a[i * d1 + n_h + 1] = -0.6 + 0.2 * i as f64;
        a[i * d1 + 2] = 0.3;
        a[i * d1 + n_h + 3] = 0.15 * (i as f64 + 0.5);
    }
    a
}

#[test]
fn jacobian_and_parameter_derivatives_match_central_differences() {
    let model = three_dof_gaps();
    let nh = 6;
    let a = rough_state(nh, 3);
    let omega = 0.83;
    let mut sys = ModelHb::new(model.clone(), nh, 1).unwrap();
    let dim = sys.dim();
    let mut r = vec![0.0; dim];
    let mut jac = vec![0.0; dim * dim];
    sys.evaluate(&a, omega, &mut r, Some(&mut jac), None).unwrap();
    for st in sys.element_states() {
        assert!(st.intervals.len() >= 3, "every element must switch contact at this state");
    }
    let h = 1e-6;
    let (mut rp, mut rm) = (vec![0.0; dim], vec![0.0; dim]);
    for j in 0..dim {
        let mut ap = a.clone();
        ap[j] += h;
        let mut am = a.clone();
        am[j] -= h;
        sys.evaluate(&ap, omega, &mut rp, None, None).unwrap();
        sys.evaluate(&am, omega, &mut rm, None, None).unwrap();
        for i in 0..dim {
            let fd = (rp[i] - rm[i]) / (2.0 * h);
            let an = jac[j * dim + i];
            assert!((fd - an).abs() < 1e-6 * (1.0 + an.abs()), "J[{i},{j}]: {an} vs fd {fd}");
        }
    }
    for name in [
        "omega",
        "load[1]",
        "mesh.gap",
        "bearing.gap",
        "shaft.k",
        "mesh.eps2",
        "mesh.phase1",
        "mass[0][1]",
        "forcing[0].omega2_sin[0]",
        "ste.mesh.cos1",
    ] {
        let p = ModelParam::parse(name, &model).unwrap();
        let mut s = ModelHb::new(model.clone(), nh, 1).unwrap();
        s.set_parameter(p, omega);
        let lam = if p == ModelParam::Omega { omega } else { model.get(p) };
        let mut d = vec![0.0; dim];
        s.evaluate(&a, lam, &mut r, None, Some(&mut d)).unwrap();
        let hl = 1e-6 * lam.abs().max(1.0);
        s.evaluate(&a, lam + hl, &mut rp, None, None).unwrap();
        s.evaluate(&a, lam - hl, &mut rm, None, None).unwrap();
        let scale = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 1e-6, "{name}: derivative must not vanish here");
        for i in 0..dim {
            let fd = (rp[i] - rm[i]) / (2.0 * hl);
            assert!((fd - d[i]).abs() < 1e-6 * (1.0 + scale), "{name} row {i}: {} vs fd {fd}", d[i]);
        }
    }
}

/// AFT of the same residual converges to the closed form as the samples grow.
#[test]
fn aft_converges_to_the_closed_form_for_three_coordinates() {
    let model = three_dof_gaps();
    let nh = 6;
    let a = rough_state(nh, 3);
    let mut exact = ModelHb::new(model.clone(), nh, 1).unwrap();
    let dim = exact.dim();
    let mut r0 = vec![0.0; dim];
    exact.evaluate(&a, 0.83, &mut r0, None, None).unwrap();
    let mut errs = Vec::new();
    for k in [256usize, 4096, 65536] {
        let mut aft = ModelHb::new(model.clone(), nh, 1).unwrap().with_assembly(Assembly::Aft { samples: k });
        let mut r = vec![0.0; dim];
        aft.evaluate(&a, 0.83, &mut r, None, None).unwrap();
        errs.push(r.iter().zip(&r0).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max));
    }
    assert!(errs[2] < 1e-3 && errs[2] < errs[0] / 20.0, "AFT errors {errs:?}");
    let _ = PI;
}

fn refined(model: &Model, omega: f64, n: usize, max_step: f64) -> ihbm::mdof::ModelPoint {
    let monodromy = ihbm::MonodromyOptions { max_step };
    solve_model(model, omega, None, &ModelSolveOptions { refine_switching: true, monodromy, ..mopts(n) }).unwrap()
}

fn multiplier_gap(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x.0 - y.0).hypot(x.1 - y.1)).fold(0.0, f64::max)
}

/// Without switching times (springs only, stiffness harmonics with a phase,
/// STE, element dampers, forcing with and without `Omega^2`) the series orbit
/// (geometric convergence, N = 40) is the exact orbit: the refinement's affine
/// flow of the piece closes on the series' state up to the Magnus steps' own
/// error, which falls at fourth order in the step (measured ratios 15.9 .. 16.0).
#[test]
fn refinement_of_an_orbit_without_switching_moves_nothing() {
    let mut model = three_dof_linear();
    model.elements[0].stiffness_harmonics = vec![
        StiffnessHarmonic { harmonic: 1, eps: 0.08, phase: 0.3 },
        StiffnessHarmonic { harmonic: 2, eps: 0.03, phase: -1.1 },
    ];
    let model = model.validated().unwrap();
    for omega in [0.35, 0.9, 1.7] {
        let shifts: Vec<f64> = [0.04, 0.02, 0.01, 0.0025]
            .iter()
            .map(|&h| {
                let p = refined(&model, omega, 40, h);
                let r = p.refinement.as_ref().expect("refined");
                assert!(r.switching_times.iter().all(Vec::is_empty) && r.max_shift == 0.0);
                assert!(multiplier_gap(&r.floquet.multipliers, &p.floquet.multipliers) < 1e-9);
                // the extrema of the integrated orbit are the series' (Magnus error aside)
                for (e, (mx, mn)) in p.elements.iter().zip(&r.extrema) {
                    assert!((e.u_max - mx).abs() < 1e-7 && (e.u_min - mn).abs() < 1e-7, "{e:?} vs {mx}, {mn}");
                }
                r.state_shift
            })
            .collect();
        eprintln!("omega {omega}: state moved by {shifts:?}");
        assert!(shifts[3] < 1e-12, "omega {omega}: the state moved by {:e}", shifts[3]);
        // halving the step (above rounding) divides the error by 16
        for w in shifts[..3].windows(2).filter(|w| w[1] > 1e-13) {
            assert!((12.0..20.0).contains(&(w[0] / w[1])), "omega {omega}: not fourth order: {shifts:?}");
        }
        assert!(shifts[1] > 1e-13, "omega {omega}: the order must be measurable: {shifts:?}");
    }
}

/// With impacts the series' multipliers move with N (order N^-3), the refined
/// ones do not: N = 24 and N = 96 give the same refined multipliers and
/// switching times, for the spur pair and the 3-DOF model with three gaps
/// (two losing contact).
#[test]
fn refined_multipliers_do_not_depend_on_the_number_of_harmonics() {
    let spur = GearParams::baseline().to_model();
    for (model, omega) in [(&spur, 1.0), (&three_dof_gaps(), 0.3)] {
        let (lo, hi) = (refined(model, omega, 24, 0.005), refined(model, omega, 96, 0.005));
        let (a, b) = (lo.refinement.as_ref().unwrap(), hi.refinement.as_ref().unwrap());
        let series = multiplier_gap(&lo.floquet.multipliers, &hi.floquet.multipliers);
        let refined = multiplier_gap(&a.floquet.multipliers, &b.floquet.multipliers);
        let mut switching = 0.0f64;
        for (x, y) in a.switching_times.iter().zip(&b.switching_times) {
            assert_eq!(x.len(), y.len());
            switching = x.iter().zip(y).map(|(s, t)| (s - t).abs()).fold(switching, f64::max);
        }
        // the series' switching times converge to the refined ones (about N^-3: 64x for 4x the harmonics)
        let (e24, e96) = (series_switching_error(&lo, a), series_switching_error(&hi, a));
        eprintln!(
            "omega {omega}: N 24 vs 96: series {series:.2e}, refined {refined:.2e}, switching {switching:.2e}; \
             series switching times off by {e24:.2e} (N = 24), {e96:.2e} (N = 96)"
        );
        assert!(e96 < e24 / 20.0 && e96 < 1e-5, "omega {omega}: series switching times {e24:e}, {e96:e}");
        assert!(a.max_shift > 0.0, "omega {omega}: the orbit must switch");
        assert!(refined < 1e-9 && switching < 1e-10, "omega {omega}: refined {refined:e}, switching {switching:e}");
        assert!(series > 100.0 * refined, "omega {omega}: series {series:e} against refined {refined:e}");
    }
}

/// A refinement started from a nearby orbit's correction (`refine_orbit_from`)
/// finds the orbit the series' start finds, to Newton's tolerance, in fewer
/// iterations (which corrections apply: the unit test in `mdof_refine`).
#[test]
fn refinement_from_a_neighbour_finds_the_same_orbit_sooner() {
    use ihbm::mdof_refine::{refine_orbit_from, Orbit};
    let model = three_dof_gaps();
    let mono = ihbm::MonodromyOptions::default();
    let refine = |p: &ihbm::mdof::ModelPoint, warm| {
        let ivs: Vec<&[backlash::ContactInterval]> = p.elements.iter().map(|e| e.intervals.as_slice()).collect();
        let orbit = Orbit { omega: p.omega, nu: p.nu, harmonics: p.harmonics, coeffs: &p.coeffs };
        refine_orbit_from(&model, &orbit, &ivs, mono, warm).expect("refined")
    };
    let (near, here) = (solve_model(&model, 0.3, None, &mopts(11)).unwrap(), 0.30001);
    let point = solve_model(&model, here, Some(&near.coeffs), &mopts(11)).unwrap();
    let (_, correction) = refine(&near, None);
    let ((cold, _), (warm, _)) = (refine(&point, None), refine(&point, Some(&correction)));
    eprintln!("iterations: cold {}, warm {}", cold.iterations, warm.iterations);
    assert!(warm.iterations < cold.iterations, "cold {} vs warm {}", cold.iterations, warm.iterations);
    assert!(multiplier_gap(&cold.floquet.multipliers, &warm.floquet.multipliers) < 1e-11);
    for (a, b) in cold.switching_times.iter().flatten().zip(warm.switching_times.iter().flatten()) {
        assert!((a - b).abs() < 1e-12, "switching time {a} vs {b}");
    }
}

/// Along a curve the refinement takes the monodromy `Phi(t0 + T, t0)` from
/// Newton's last Jacobian instead of flowing `Phi(T, 0)` once more: another
/// matrix (another start), the same multipliers, to the Magnus steps'
/// accuracy; with steps 8x shorter both agree to rounding.
#[test]
fn the_monodromy_from_newtons_jacobian_has_the_multipliers_of_the_flowed_one() {
    use ihbm::mdof_refine::{refine_orbit, refine_orbit_from, Orbit};
    let spur = GearParams::baseline().to_model();
    for (model, omega) in [(&spur, 1.0), (&three_dof_gaps(), 0.3)] {
        let p = solve_model(model, omega, None, &mopts(11)).unwrap();
        let ivs: Vec<&[backlash::ContactInterval]> = p.elements.iter().map(|e| e.intervals.as_slice()).collect();
        let orbit = Orbit { omega: p.omega, nu: p.nu, harmonics: p.harmonics, coeffs: &p.coeffs };
        let mut gaps = Vec::new();
        for mono in [ihbm::MonodromyOptions::default(), ihbm::MonodromyOptions::default().precise()] {
            let flowed = refine_orbit(model, &orbit, &ivs, None, mono).expect("refined");
            let (newton, _) = refine_orbit_from(model, &orbit, &ivs, mono, None).expect("refined");
            assert_eq!(flowed.monodromy_start, 0.0);
            assert!(newton.monodromy_start > 0.0, "omega {omega}: the start t0 is inside the period");
            let matrix_gap = flowed
                .floquet
                .monodromy
                .iter()
                .zip(&newton.floquet.monodromy)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                matrix_gap > 1e-3,
                "omega {omega}: the monodromies from 0 and t0 are other matrices ({matrix_gap:e})"
            );
            assert!(
                newton.floquet.liouville_error < 1e-9,
                "omega {omega}: Liouville {:e}",
                newton.floquet.liouville_error
            );
            gaps.push(multiplier_gap(&flowed.floquet.multipliers, &newton.floquet.multipliers));
        }
        eprintln!(
            "omega {omega}: multipliers from 0 and from t0 differ by {:.1e} (steps 0.04), {:.1e} (0.005)",
            gaps[0], gaps[1]
        );
        assert!(gaps[0] < 1e-10 && gaps[1] < 1e-12, "omega {omega}: {gaps:?}");
    }
}

/// Largest distance of the series' switching times (ends of the contact
/// intervals where the state changes) from the refined ones.
fn series_switching_error(p: &ihbm::mdof::ModelPoint, r: &ihbm::mdof_refine::SwitchingRefinement) -> f64 {
    let mut worst = 0.0f64;
    for (e, refined) in p.elements.iter().zip(&r.switching_times) {
        let ivs = &e.intervals;
        let mut ends: Vec<f64> = (0..ivs.len())
            .filter(|&i| ivs[i].state != ivs[(i + 1) % ivs.len()].state)
            .map(|i| ivs[i].end.rem_euclid(2.0 * PI))
            .collect();
        ends.sort_by(f64::total_cmp);
        assert_eq!(ends.len(), refined.len());
        worst = ends.iter().zip(refined).map(|(a, b)| (a - b).abs()).fold(worst, f64::max);
    }
    worst
}

/// Bits of an evaluation: residual, Jacobian, and every element's intervals.
fn evaluation_bits(sys: &mut ModelHb, a: &[f64], lambda: f64) -> (Vec<u64>, Vec<(u64, u64)>) {
    let dim = sys.dim();
    let (mut r, mut jac) = (vec![0.0; dim], vec![0.0; dim * dim]);
    sys.evaluate(a, lambda, &mut r, Some(&mut jac), None).unwrap();
    (r.iter().chain(&jac).map(|v| v.to_bits()).collect(), interval_bits(sys))
}

fn interval_bits(sys: &ModelHb) -> Vec<(u64, u64)> {
    sys.element_states().iter().flat_map(|s| s.intervals.iter().map(|i| (i.start.to_bits(), i.end.to_bits()))).collect()
}

/// `contacts_at` (what a branch monitor reads) finds the deflections and
/// intervals an evaluation finds, bit for bit; an evaluation at the same
/// point afterwards completes the states on those intervals, and the
/// evaluations after it are those after an evaluation (the roots tracked from
/// the same certificates), also when the continuation value moves a gap.
#[test]
fn contacts_at_finds_what_an_evaluation_finds_and_changes_nothing_after_it() {
    let model = three_dof_gaps();
    let nh = 6;
    let a1 = rough_state(nh, 3);
    let near =
        |a: &[f64], s: f64| -> Vec<f64> { a.iter().enumerate().map(|(k, v)| v + s * ((k % 5) as f64 - 2.0)).collect() };
    let (a0, a2) = (near(&a1, -1e-4), near(&a1, 1e-4));
    let omega = 0.83;
    // the reference: evaluations only (a0 first, so that a1's roots are tracked)
    let mut full = ModelHb::new(model.clone(), nh, 1).unwrap();
    let zeroth = evaluation_bits(&mut full, &a0, omega);
    let first = evaluation_bits(&mut full, &a1, omega);
    let deflections: Vec<Vec<f64>> = full.element_states().iter().map(|s| s.deflection.clone()).collect();
    let second = evaluation_bits(&mut full, &a2, omega);
    assert!(first.1.len() >= 9, "every element switches contact: {} intervals", first.1.len());
    assert_ne!(first.1, second.1, "the second point moves the switches");
    let tracked = full.root_tracking_stats();
    assert!(tracked.tracked >= 6, "roots of a1 and a2 tracked: {tracked:?}");
    // contacts first, then an evaluation at the same point and at the next
    let mut sys = ModelHb::new(model.clone(), nh, 1).unwrap();
    assert_eq!(evaluation_bits(&mut sys, &a0, omega), zeroth);
    sys.contacts_at(&a1, omega).unwrap();
    assert_eq!(interval_bits(&sys), first.1);
    for (s, want) in sys.element_states().iter().zip(&deflections) {
        assert_eq!(&s.deflection, want);
    }
    assert_eq!(evaluation_bits(&mut sys, &a1, omega), first);
    assert_eq!(evaluation_bits(&mut sys, &a2, omega), second);
    assert_eq!(sys.root_tracking_stats(), tracked);
    // contacts, then straight to the next point
    let mut sys = ModelHb::new(model.clone(), nh, 1).unwrap();
    assert_eq!(evaluation_bits(&mut sys, &a0, omega), zeroth);
    sys.contacts_at(&a1, omega).unwrap();
    assert_eq!(evaluation_bits(&mut sys, &a2, omega), second);
    assert_eq!(sys.root_tracking_stats(), tracked);
    // continuation in a gap: the contacts at one gap, the evaluation at another
    let gap = ModelParam::parse("mesh.gap", &model).unwrap();
    let (b1, b2) = (model.get(gap), model.get(gap) * 1.01);
    let mut full = ModelHb::new(model.clone(), nh, 1).unwrap();
    full.set_parameter(gap, omega);
    let at_b1 = evaluation_bits(&mut full, &a1, b1);
    let at_b2 = evaluation_bits(&mut full, &a1, b2);
    assert_ne!(at_b1.1, at_b2.1);
    let mut sys = ModelHb::new(model, nh, 1).unwrap();
    sys.set_parameter(gap, omega);
    sys.contacts_at(&a1, b1).unwrap();
    assert_eq!(interval_bits(&sys), at_b1.1);
    assert_eq!(evaluation_bits(&mut sys, &a1, b2), at_b2);
    // what an evaluation refuses
    assert!(sys.contacts_at(&a1[1..], b1).is_err());
    let mut bad = a1.clone();
    bad[4] = f64::NAN;
    assert!(sys.contacts_at(&bad, b1).is_err());
}

/// The Jacobian is written whole: into a buffer of NaN it is bit for bit the
/// one into zeros, also in the blocks no element couples (the idler's two
/// meshes act on one coordinate each).
#[test]
fn the_jacobian_overwrites_its_buffer() {
    for (model, omega) in [(gearmodel::reference::idler_2dof(), 0.8), (three_dof_gaps(), 0.83)] {
        let nh = 6;
        let mut sys = ModelHb::new(model.clone(), nh, 1).unwrap();
        let dim = sys.dim();
        let a = rough_state(nh, model.dof());
        let mut r = vec![0.0; dim];
        let (mut zeros, mut nans) = (vec![0.0; dim * dim], vec![f64::NAN; dim * dim]);
        sys.evaluate(&a, omega, &mut r, Some(&mut zeros), None).unwrap();
        sys.evaluate(&a, omega, &mut r, Some(&mut nans), None).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&nans), bits(&zeros));
        assert!(zeros.iter().filter(|v| **v == 0.0).count() > 0, "blocks without an element are zero");
    }
}
