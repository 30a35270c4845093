//! IHBM against independent truth: exact linear solutions, finite differences, AFT.

use ihbm::dense::DenseError;
use ihbm::linear::linear_response_eps0;
use ihbm::{
    solve_from, solve_point, Assembly, GearHb, GearParams, HbSystem, NewtonError, NewtonOptions, Parameter, SolveError,
    SolveOptions,
};
use proptest::prelude::*;
use std::f64::consts::PI;

fn opts(n: usize) -> SolveOptions {
    SolveOptions {
        harmonics: n,
        newton: NewtonOptions { step_tol: 1e-13, residual_tol: 1e-12, ..Default::default() },
        ..Default::default()
    }
}

/// eps = 0 and no contact loss: IHBM equals the closed-form linear response.
#[test]
fn matches_closed_form_linear_solution_eps0() {
    // eps = 0 means no damping either (c = 2 eps mu): stay off the resonances k Omega = 1, k <= N.
    let params = GearParams { eps: 0.0, mu: 0.0, f0: 0.9, ste: vec![0.05, 0.02, 0.01], backlash: 1.0 };
    for &omega in &[0.27, 0.41, 0.63, 1.3] {
        for n in [1usize, 3, 11, 256] {
            let r = solve_point(&params, omega, &opts(n)).unwrap();
            let want = linear_response_eps0(&params, omega, 1, n);
            assert!(r.solution.x_min() > params.backlash, "must stay in contact");
            for (k, (g, w)) in r.solution.coeffs.iter().zip(want.coeffs()).enumerate() {
                assert!((g - w).abs() < 1e-12, "omega {omega} N {n} coeff {k}: {g} vs {w}");
            }
        }
    }
}

/// eps > 0 and no contact loss: IHBM equals the directly solved linear Hill system,
/// assembled here independently from the full-period orthogonality relations.
#[test]
fn matches_direct_linear_hill_system() {
    let p = GearParams::baseline();
    for &(omega, nu) in &[(0.25, 1usize), (1.0 / 3.0, 1), (0.5, 1), (0.7, 2)] {
        for n in [4usize, 11, 40] {
            let dim = 2 * n + 1;
            let w = omega / nu as f64;
            let c = p.damping();
            // A a = rhs for x'' c x' (1 + 2 eps cos nu tau)(x - b) = f0 - forcing
            let mut a = vec![0.0; dim * dim];
            let idx = |k: usize, sin: bool| {
                if k == 0 {
                    0
                } else if sin {
                    n + k
                } else {
                    k
                }
            };
            let mut add = |i: usize, j: usize, v: f64| a[j * dim + i] += v;
            // stiffness 1: diag (2 pi, pi, ...); parametric 2 eps cos(nu tau):
            // <1, 2eps cos(nu) cos(k)> = 2 eps pi [k = nu]; <cos i, 2 eps cos nu cos j> = eps pi ([i-j| = nu] + [i+j = nu])
            add(0, 0, 2.0 * PI);
            for k in 1..=n {
                add(idx(k, false), idx(k, false), PI * (1.0 - w * w * (k * k) as f64));
                add(idx(k, true), idx(k, true), PI * (1.0 - w * w * (k * k) as f64));
                add(idx(k, false), idx(k, true), PI * c * w * k as f64);
                add(idx(k, true), idx(k, false), -PI * c * w * k as f64);
            }
            for i in 0..=n {
                for j in 0..=n {
                    let (ii, jj) = (i as i64, j as i64);
                    let v = nu as i64;
                    let mut cc = 0.0;
                    let mut ss = 0.0;
                    // int 2 cos(v) cos(i) cos(j) = pi/2 * sum over sign combos of [i +- j +- v = 0] (with 2 pi for all-zero)
                    for (s1, s2) in [(1, 1), (1, -1), (-1, 1), (-1, -1)] {
                        let k = ii + s1 * jj + s2 * v;
                        if k == 0 {
                            cc += 1.0;
                        }
                    }
                    if i == 0 && j == 0 {
                        cc = 0.0; // int 2 cos(v) = 0
                    }
                    if i == 0 || j == 0 {
                        // <1, 2 cos v cos k> = 2 pi [k = v] -> cc in units of pi: 2 [k = v]
                        let k = i.max(j);
                        cc = if k == nu { 2.0 } else { 0.0 };
                    }
                    add(idx(i, false), idx(j, false), p.eps * PI * cc);
                    if i >= 1 && j >= 1 {
                        // 2 cos v sin i sin j = cos v (cos(i-j) - cos(i+j)) -> pi/2 ([|i-j| = v] *2? ) computed directly:
                        let m1 = if (ii - jj).abs() == v { 1.0 } else { 0.0 };
                        let m2 = if ii + jj == v { 1.0 } else { 0.0 };
                        ss += m1 - m2;
                        add(idx(i, true), idx(j, true), p.eps * PI * ss);
                    }
                }
            }
            let mut rhs = vec![0.0; dim];
            rhs[0] = 2.0 * PI * (p.f0 + p.backlash);
            // the constant b in (x - b) also meets the parametric term: <cos nu, 2 eps cos nu> b
            if nu <= n {
                rhs[nu] += p.backlash * 2.0 * p.eps * PI;
            }
            for (j, fj) in p.ste.iter().enumerate() {
                let h = (j + 1) * nu;
                if h <= n {
                    rhs[h] -= PI * ((j + 1) as f64 * omega).powi(2) * fj;
                }
            }
            let mat = faer::Mat::from_fn(dim, dim, |i, j| a[j * dim + i]);
            let b = faer::Mat::from_fn(dim, 1, |i, _| rhs[i]);
            use faer::linalg::solvers::Solve;
            let x = mat.partial_piv_lu().solve(&b);
            let o = SolveOptions { nu, ..opts(n) };
            let r = solve_point(&p, omega, &o).unwrap();
            assert!(r.solution.x_min() > p.backlash);
            for k in 0..dim {
                assert!(
                    (r.solution.coeffs[k] - x[(k, 0)]).abs() < 1e-12,
                    "omega {omega} nu {nu} N {n} k {k}: {} vs {}",
                    r.solution.coeffs[k],
                    x[(k, 0)]
                );
            }
        }
    }
}

fn random_crossing_state(seed: &[f64], n: usize) -> Vec<f64> {
    // a response that crosses both +b and -b (b = 1): mean 0.3, first harmonic 2
    let dim = 2 * n + 1;
    let mut a = vec![0.0; dim];
    a[0] = 0.3 + 0.2 * seed[0];
    a[1] = 2.0 + 0.3 * seed[1];
    a[n + 1] = 0.5 * seed[2];
    for k in 2..=n {
        a[k] = 0.3 * seed[(k + 1) % seed.len()] / k as f64;
        a[n + k] = 0.3 * seed[(k + 4) % seed.len()] / k as f64;
    }
    a
}

/// How a column of the Jacobian is checked against differences of the residual.
#[derive(Clone, Copy, PartialEq)]
enum Residual {
    /// The closed-form residual is smooth in the coefficients: central differences.
    Smooth,
    /// The AFT residual is piecewise linear in the coefficients, with a kink wherever
    /// a sample crosses a switching surface. A central difference that straddles such
    /// a kink averages the two slopes; the Jacobian is then the exact slope on one
    /// side, so the column must equal one of the two one-sided differences instead.
    PiecewiseLinear,
}

fn check_jacobian(sys: &mut GearHb, a: &[f64], lambda: f64, tol: f64, residual: Residual) -> Result<(), TestCaseError> {
    let dim = sys.dim();
    let (mut r, mut jac, mut dl) = (vec![0.0; dim], vec![0.0; dim * dim], vec![0.0; dim]);
    sys.evaluate(a, lambda, &mut r, Some(&mut jac), Some(&mut dl)).unwrap();
    let h = 1e-6;
    let (mut rp, mut rm) = (vec![0.0; dim], vec![0.0; dim]);
    let scale = 1.0 + jac.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let close = |x: f64, y: f64| (x - y).abs() < tol * scale;
    for j in 0..dim {
        let (mut ap, mut am) = (a.to_vec(), a.to_vec());
        ap[j] += h;
        am[j] -= h;
        sys.evaluate(&ap, lambda, &mut rp, None, None).unwrap();
        sys.evaluate(&am, lambda, &mut rm, None, None).unwrap();
        let col = &jac[j * dim..(j + 1) * dim];
        let central = (0..dim).all(|i| close(col[i], (rp[i] - rm[i]) / (2.0 * h)));
        if central {
            continue;
        }
        let forward = (0..dim).all(|i| close(col[i], (rp[i] - r[i]) / h));
        let backward = (0..dim).all(|i| close(col[i], (r[i] - rm[i]) / h));
        let kink = (0..dim).any(|i| !close((rp[i] - r[i]) / h, (r[i] - rm[i]) / h));
        let one_sided = residual == Residual::PiecewiseLinear && kink && (forward || backward);
        let worst = (0..dim)
            .map(|i| (i, (rp[i] - rm[i]) / (2.0 * h)))
            .max_by(|x, y| (x.1 - col[x.0]).abs().total_cmp(&(y.1 - col[y.0]).abs()));
        let (i, fd) = worst.unwrap_or((0, f64::NAN));
        prop_assert!(
            one_sided,
            "J[{i},{j}] = {} vs central difference {fd} (one-sided: forward {forward}, backward {backward})",
            col[i]
        );
    }
    sys.evaluate(a, lambda + h, &mut rp, None, None).unwrap();
    sys.evaluate(a, lambda - h, &mut rm, None, None).unwrap();
    for i in 0..dim {
        let fd = (rp[i] - rm[i]) / (2.0 * h);
        prop_assert!((fd - dl[i]).abs() < tol * scale, "dr/dl[{i}] = {} vs fd {fd}", dl[i]);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Closed-form Jacobian and every parameter derivative against central differences.
    #[test]
    fn jacobian_matches_finite_differences(seed in prop::collection::vec(-1.0f64..1.0, 8), n in 1usize..12, nu in 1usize..3,
                                           omega in 0.2f64..2.0, which in 0usize..6) {
        let a = random_crossing_state(&seed, n);
        let mut sys = GearHb::new(GearParams::baseline(), n, nu).unwrap();
        let p = [Parameter::Omega, Parameter::Mu, Parameter::F0, Parameter::Eps, Parameter::Backlash, Parameter::Ste(2)][which];
        let lambda = if p == Parameter::Omega { omega } else { GearParams::baseline().get(p) };
        sys.set_parameter(p, omega);
        check_jacobian(&mut sys, &a, lambda, 1e-7, Residual::Smooth)?;
    }

    /// The AFT Jacobian is the exact slope of the piecewise-linear AFT residual: it
    /// matches central differences, or a one-sided one where a sample crosses a
    /// switching surface within the difference step.
    #[test]
    fn aft_jacobian_matches_finite_differences(seed in prop::collection::vec(-1.0f64..1.0, 8), n in 1usize..8, omega in 0.2f64..2.0) {
        let a = random_crossing_state(&seed, n);
        let mut sys = GearHb::new(GearParams::baseline(), n, 1).unwrap().with_assembly(Assembly::Aft { samples: 257 });
        check_jacobian(&mut sys, &a, omega, 1e-7, Residual::PiecewiseLinear)?;
    }
}

/// The AFT residual converges to the exact closed-form residual as K grows.
/// Observed: first order in 1/K (the sampled kink of f at the contact switches).
#[test]
fn aft_residual_converges_to_closed_form() {
    let n = 11;
    let a = random_crossing_state(&[0.3, -0.2, 0.5, 0.1, -0.7, 0.9, 0.2, -0.4], n);
    let dim = 2 * n + 1;
    let mut exact = GearHb::new(GearParams::baseline(), n, 1).unwrap();
    let mut r0 = vec![0.0; dim];
    exact.evaluate(&a, 0.9, &mut r0, None, None).unwrap();
    let mut errs = Vec::new();
    for k in [64usize, 256, 1024, 4096, 16384] {
        let mut aft = GearHb::new(GearParams::baseline(), n, 1).unwrap().with_assembly(Assembly::Aft { samples: k });
        let mut r = vec![0.0; dim];
        aft.evaluate(&a, 0.9, &mut r, None, None).unwrap();
        errs.push(r.iter().zip(&r0).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())));
    }
    // strictly decreasing overall and at least ~K^-1.5 on average over the range
    assert!(errs.windows(2).all(|w| w[1] < w[0]), "{errs:?}");
    let rate = (errs[0] / errs[4]).log2() / (16384f64 / 64.0).log2();
    assert!(rate > 1.5, "observed rate {rate}, errors {errs:?}");
}

/// A contact-loss solution: residual at rounding, x_max/x_min settle as N grows.
#[test]
fn contact_loss_solution_converges_in_n() {
    let p = GearParams::baseline();
    let mut prev: Option<(f64, f64)> = None;
    let mut diffs = Vec::new();
    for n in [8usize, 16, 32, 64, 128] {
        let r = solve_point(&p, 1.0, &opts(n)).unwrap();
        assert!(r.solution.report.final_residual < 1e-12);
        assert!(r.solution.x_min() < p.backlash, "Omega = 1 loses contact");
        if let Some((mx, mn)) = prev {
            diffs.push((r.solution.x_max() - mx).abs().max((r.solution.x_min() - mn).abs()));
        }
        prev = Some((r.solution.x_max(), r.solution.x_min()));
    }
    // doubling N shrinks the change (algebraic convergence: the kink at the switches)
    assert!(diffs.last().unwrap() < &1e-7, "{diffs:?}");
    assert!(diffs[diffs.len() - 1] < diffs[0] / 100.0, "{diffs:?}");
}

/// Non-convergence is a typed error with the history, never a panic.
#[test]
fn non_convergence_is_a_typed_error() {
    let p = GearParams::baseline();
    let o = SolveOptions { newton: NewtonOptions { max_iter: 1, ..Default::default() }, ..Default::default() };
    match solve_point(&p, 1.0, &o) {
        Err(SolveError::Newton(NewtonError::NotConverged { report })) => {
            assert_eq!(report.iterations, 1);
            assert_eq!(report.residual_history.len(), 2);
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
    // x = 0 lies inside the backlash over the whole period: f' = 0 there, so nothing
    // in the Jacobian acts on the mean a0 (its column is zero) and the very first LU
    // is exactly singular
    let bad = vec![0.0; 23];
    match solve_from(&p, 1.0, Some(&bad), &SolveOptions::default()) {
        Err(SolveError::Newton(NewtonError::Linear { iteration: 0, source: DenseError::Singular { .. }, report })) => {
            assert_eq!(report.iterations, 0);
            assert!(report.final_residual > 1.0, "the zero guess is far from a solution: {report:?}");
        }
        other => panic!("expected a singular Jacobian at iteration 0, got {other:?}"),
    }
    // wrong guess size and bad parameters
    assert!(matches!(
        solve_from(&p, 1.0, Some(&[1.0, 2.0, 3.0]), &SolveOptions::default()),
        Err(SolveError::GuessSize { .. })
    ));
    let neg = GearParams { mu: -0.1, ..p.clone() };
    assert!(matches!(solve_point(&neg, 1.0, &SolveOptions::default()), Err(SolveError::System(_))));
    assert!(solve_point(&p, f64::NAN, &SolveOptions::default()).is_err());
    assert!(solve_point(&p, 1.0, &SolveOptions { harmonics: 0, ..Default::default() }).is_err());
    assert!(solve_point(&p, 1.0, &SolveOptions { nu: 0, ..Default::default() }).is_err());
}

/// `linear_harmonic_amplitude` is the amplitude of harmonic j of the exact solution
/// while the teeth stay in contact: against IHBM at eps = 0 (undamped) and against
/// the closed-form series with damping.
#[test]
fn linear_harmonic_amplitude_matches_the_solved_harmonics() {
    use ihbm::linear::linear_harmonic_amplitude;
    let n = 11;
    let undamped = GearParams { eps: 0.0, mu: 0.0, f0: 0.9, ste: vec![0.05, 0.02, 0.01], backlash: 1.0 };
    for &omega in &[0.27, 0.41, 0.63, 1.3] {
        let c = solve_point(&undamped, omega, &opts(n)).unwrap().solution.coeffs;
        for j in 1..=4 {
            let (got, want) = (c[j].hypot(c[n + j]), linear_harmonic_amplitude(&undamped, omega, j));
            assert!((got - want).abs() < 1e-12, "Omega {omega} j {j}: {got} vs {want}");
        }
    }
    let damped = GearParams { mu: 2.0, eps: 0.1, ..undamped };
    for &omega in &[0.5, 1.0, 1.7] {
        let s = linear_response_eps0(&damped, omega, 1, n);
        let c = s.coeffs();
        for j in 1..=3 {
            let (got, want) = (c[j].hypot(c[n + j]), linear_harmonic_amplitude(&damped, omega, j));
            assert!((got - want).abs() < 1e-14 * (1.0 + want), "Omega {omega} j {j}: {got} vs {want}");
        }
    }
}

/// After an evaluation the system holds the contact intervals of its argument
/// (a partition of the period), and `contact_fractions` are their shares: both
/// against the share of samples of the solved orbit in each contact state.
#[test]
fn last_intervals_and_contact_fractions_match_the_sampled_orbit() {
    use ihbm::solution::contact_fractions;
    let p = GearParams::baseline();
    let b = p.backlash;
    let n = 32;
    for (omega, separates) in [(0.5, false), (1.0, true)] {
        let sol = solve_point(&p, omega, &opts(n)).unwrap().solution;
        let mut sys = GearHb::new(p.clone(), n, 1).unwrap();
        sys.set_parameter(Parameter::Omega, omega);
        let mut r = vec![0.0; 2 * n + 1];
        sys.evaluate(&sol.coeffs, omega, &mut r, None, None).unwrap();
        let iv = sys.last_intervals();
        assert!(iv[0].start.abs() < 1e-12 && (iv[iv.len() - 1].end - 2.0 * PI).abs() < 1e-12, "{iv:?}");
        assert!(iv.windows(2).all(|w| (w[0].end - w[1].start).abs() < 1e-12), "{iv:?}");
        let f = contact_fractions(iv);
        assert!((f.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{f:?}");
        let m = 200_000;
        let mut count = [0usize; 3];
        for k in 0..m {
            let x = sol.state_at(sol.period() * (k as f64 + 0.5) / m as f64)[0];
            count[if x > b {
                0
            } else if x >= -b {
                1
            } else {
                2
            }] += 1;
        }
        for (s, &c) in count.iter().enumerate() {
            assert!((f[s] - c as f64 / m as f64).abs() < 1e-4, "Omega {omega}: {f:?} vs {count:?}");
        }
        assert_eq!(f[1] > 0.0, separates, "Omega {omega}: {f:?}");
    }
}

/// A state drawn by the property test above where a sample lies within 1e-6 of a
/// switching surface: the central difference in a_0 straddles the kink and misses the
/// Jacobian by 9e-3, while the forward difference, which stays on the Jacobian's side,
/// matches it. The check must accept this state and only through the one-sided branch.
#[test]
fn the_aft_jacobian_at_a_sample_crossing_is_the_one_sided_slope() {
    let seed = [
        -0.34331864518751637,
        -0.4587734275098753,
        -0.8884747749056903,
        -0.47787910902611114,
        0.015542136513787008,
        0.5662268508493309,
        -0.7017315568865872,
        -0.4236099978500254,
    ];
    let a = random_crossing_state(&seed, 6);
    let mut sys = GearHb::new(GearParams::baseline(), 6, 1).unwrap().with_assembly(Assembly::Aft { samples: 257 });
    assert!(
        check_jacobian(&mut sys, &a, 0.2, 1e-7, Residual::Smooth).is_err(),
        "the central difference straddles no kink here"
    );
    check_jacobian(&mut sys, &a, 0.2, 1e-7, Residual::PiecewiseLinear).unwrap();
}
