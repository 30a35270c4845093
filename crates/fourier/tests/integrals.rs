//! Closed-form interval integrals against adaptive quadrature.

use fourier::integrals::{integral_cos, integral_sin, seed};
use fourier::quadrature::integrate;
use fourier::{BasisFunction, TrigMoments, TWO_PI};
use proptest::prelude::*;

const TOL: f64 = 1e-12;

fn quad(f: impl FnMut(f64) -> f64, t1: f64, t2: f64) -> f64 {
    integrate(f, t1, t2, 1e-15)
}

/// Closed-form weighted Gram and projection over one interval, by the table builder.
fn tables(n: usize, eps: f64, nu: usize, t1: f64, t2: f64) -> (Vec<f64>, Vec<f64>) {
    let dim = 2 * n + 1;
    let mut m = TrigMoments::new(2 * n + nu);
    m.add_interval(t1, t2, 1.0);
    // junk in the output must be added to, not overwritten: start from a known offset
    let mut gram = vec![0.25; dim * dim];
    let (mut cw, mut sw) = (vec![f64::NAN; dim], vec![f64::NAN; dim]);
    m.add_weighted_gram(eps, nu, n, 1.0, &mut gram, dim, &mut cw, &mut sw);
    gram.iter_mut().for_each(|v| *v -= 0.25);
    let mut proj = vec![0.0; dim];
    m.add_weighted_projection(eps, nu, n, 1.0, &mut proj);
    (gram, proj)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn moments_match_quadrature(k in 0i64..40, t1 in -7.0f64..7.0, len in 0.0f64..7.0) {
        let t2 = t1 + len;
        let c = quad(|t| (k as f64 * t).cos(), t1, t2);
        let s = quad(|t| (k as f64 * t).sin(), t1, t2);
        prop_assert!((integral_cos(k, t1, t2) - c).abs() < TOL);
        prop_assert!((integral_sin(k, t1, t2) - s).abs() < TOL);
        prop_assert!((integral_cos(-k, t1, t2) - c).abs() < TOL);
        prop_assert!((integral_sin(-k, t1, t2) + s).abs() < TOL);
    }

    #[test]
    fn gram_table_matches_quadrature(n in 1usize..9, nu in 1usize..4, eps in -0.3f64..0.3,
                                     t1 in 0.0f64..TWO_PI, len in 0.0f64..TWO_PI,
                                     i in 0usize..17, j in 0usize..17) {
        let t2 = t1 + len;
        let dim = 2 * n + 1;
        let (i, j) = (i % dim, j % dim);
        let (gram, proj) = tables(n, eps, nu, t1, t2);
        let (pi, pj) = (BasisFunction::at(i, n), BasisFunction::at(j, n));
        let w = |t: f64| 1.0 + 2.0 * eps * (nu as f64 * t).cos();
        let g = quad(|t| w(t) * pi.eval(t) * pj.eval(t), t1, t2);
        let p = quad(|t| w(t) * pi.eval(t), t1, t2);
        prop_assert!((gram[j * dim + i] - g).abs() < TOL, "gram ({i},{j}) {} vs {g}", gram[j * dim + i]);
        prop_assert!((proj[i] - p).abs() < TOL);
    }

    #[test]
    fn seed_functions_match_quadrature(i in 0usize..12, j in 0usize..12, nu in 1usize..4,
                                       theta in 0.0f64..TWO_PI) {
        let (fi, fj) = (i as f64, j as f64);
        let c = |k: f64, t: f64| (k * t).cos();
        let s = |k: f64, t: f64| (k * t).sin();
        let w = |t: f64| 2.0 * c(nu as f64, t);
        let checks = [
            (seed::a(i, j, theta), quad(|t| c(fi, t) * c(fj, t), 0.0, theta)),
            (seed::b(i, j, theta), quad(|t| c(fi, t) * s(fj, t), 0.0, theta)),
            (seed::c(i, j, theta), quad(|t| s(fi, t) * c(fj, t), 0.0, theta)),
            (seed::d(i, j, theta), quad(|t| s(fi, t) * s(fj, t), 0.0, theta)),
            (seed::e(i, theta), quad(|t| c(fi, t), 0.0, theta)),
            (seed::f(i, theta), quad(|t| s(fi, t), 0.0, theta)),
            (seed::a_star(i, j, nu, theta), quad(|t| w(t) * c(fi, t) * c(fj, t), 0.0, theta)),
            (seed::b_star(i, j, nu, theta), quad(|t| w(t) * c(fi, t) * s(fj, t), 0.0, theta)),
            (seed::c_star(i, j, nu, theta), quad(|t| w(t) * s(fi, t) * c(fj, t), 0.0, theta)),
            (seed::d_star(i, j, nu, theta), quad(|t| w(t) * s(fi, t) * s(fj, t), 0.0, theta)),
            (seed::e_star(i, nu, theta), quad(|t| w(t) * c(fi, t), 0.0, theta)),
            (seed::f_star(i, nu, theta), quad(|t| w(t) * s(fi, t), 0.0, theta)),
        ];
        for (k, (got, want)) in checks.iter().enumerate() {
            prop_assert!((got - want).abs() < TOL, "function #{k}: {got} vs {want}");
        }
    }
}

/// The special index cases named in the issue, over a few fixed intervals:
/// `i = j`, `i + j = nu`, `|i - j| = nu`, zero length and full period.
#[test]
fn special_index_cases_and_intervals() {
    let n = 6;
    let dim = 2 * n + 1;
    let eps = 0.17;
    for &(t1, t2) in &[(0.3, 0.3), (0.0, TWO_PI), (1.1, 1.1 + 1e-9), (5.0, 9.5), (-2.0, 0.5)] {
        for nu in 1..=4 {
            let (gram, proj) = tables(n, eps, nu, t1, t2);
            let w = |t: f64| 1.0 + 2.0 * eps * (nu as f64 * t).cos();
            for i in 0..dim {
                for j in 0..dim {
                    let (pi, pj) = (BasisFunction::at(i, n), BasisFunction::at(j, n));
                    let g = quad(|t| w(t) * pi.eval(t) * pj.eval(t), t1, t2);
                    assert!((gram[j * dim + i] - g).abs() < TOL, "[{t1},{t2}] nu={nu} ({i},{j})");
                }
                let p = quad(|t| w(t) * BasisFunction::at(i, n).eval(t), t1, t2);
                assert!((proj[i] - p).abs() < TOL);
            }
            if t1 == t2 {
                assert!(gram.iter().all(|&v| v == 0.0) && proj.iter().all(|&v| v == 0.0));
            }
        }
    }
}

/// Orthogonality over a full period: the unweighted Gram is `diag(2 pi, pi, ..., pi)`,
/// and the weighted one couples exactly the harmonics `nu` apart with `eps pi`.
#[test]
fn orthogonality_over_a_period() {
    let n = 10;
    let dim = 2 * n + 1;
    let (gram, _) = tables(n, 0.0, 1, 0.0, TWO_PI);
    for i in 0..dim {
        for j in 0..dim {
            let want = if i != j {
                0.0
            } else if i == 0 {
                TWO_PI
            } else {
                std::f64::consts::PI
            };
            assert!((gram[j * dim + i] - want).abs() < 1e-13, "({i},{j})");
        }
    }
    let eps = 0.2;
    let nu = 3;
    let (gram, _) = tables(n, eps, nu, 0.0, TWO_PI);
    let pi = std::f64::consts::PI;
    // int 2 eps cos(3t) cos(2t) cos(5t) = eps pi; int 2 eps cos(3t) * 1 * cos(3t) = 2 eps pi
    assert!((gram[5 * dim + 2] - eps * pi).abs() < 1e-13);
    assert!((gram[3 * dim] - 2.0 * eps * pi).abs() < 1e-13);
    // sin(2t) sin(5t) 2 eps cos(3t) -> eps pi/... : int sin2 sin5 cos3 *2 = pi (cos(3)-cos(7)) part -> pi
    assert!((gram[(n + 5) * dim + n + 2] - eps * pi).abs() < 1e-13);
    // sin(1) sin(2) cos(3)*2: sin1 sin2 = (cos1 - cos3)/2 -> -pi/2 * 2 eps /... = -eps pi
    assert!((gram[(n + 2) * dim + n + 1] + eps * pi).abs() < 1e-13);
}

/// Moments of several intervals sum: the union equals the merged interval.
#[test]
fn moments_are_additive_over_intervals() {
    let mut a = TrigMoments::new(30);
    a.add_interval(0.2, 1.0, 1.0);
    a.add_interval(1.0, 2.5, 1.0);
    let mut b = TrigMoments::new(30);
    b.add_interval(0.2, 2.5, 1.0);
    for k in 0..=30 {
        assert!((a.cos(k) - b.cos(k)).abs() < 1e-14);
        assert!((a.sin(k) - b.sin(k)).abs() < 1e-14);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The general weight `k (1 + sum 2 eps cos(m tau + phi))`, several terms with phases, against quadrature.
    #[test]
    fn general_weighted_gram_and_projection_match_quadrature(
        t1 in 0.0f64..3.0, len in 0.01f64..3.2, k in 0.2f64..3.0,
        e1 in -0.2f64..0.2, e2 in -0.1f64..0.1, p1 in -3.0f64..3.0, p2 in -3.0f64..3.0,
        m1 in 1usize..4, m2 in 1usize..6,
    ) {
        use fourier::{add_gram_from_weighted, add_projection_from_weighted, WeightTerm};
        let n = 4;
        let dim = 2 * n + 1;
        let t2 = t1 + len;
        let terms = [WeightTerm::new(m1, e1, p1), WeightTerm::new(m2, e2, p2)];
        let mut m = TrigMoments::new(2 * n + m1.max(m2));
        m.add_interval(t1, t2, 1.0);
        let (mut cw, mut sw) = (vec![0.0; dim], vec![0.0; dim]);
        m.general_weighted_into(k, &terms, dim, &mut cw, &mut sw);
        let mut gram = vec![0.0; dim * dim];
        add_gram_from_weighted(&cw, &sw, n, 1.0, &mut gram, dim);
        let mut proj = vec![0.0; dim];
        add_projection_from_weighted(&cw, &sw, n, 1.0, &mut proj);
        let w = |t: f64| k * (1.0 + terms.iter().map(|tt| 2.0 * tt.eps * (tt.m as f64 * t + p_of(tt)).cos()).sum::<f64>());
        for i in 0..dim {
            let bi = BasisFunction::at(i, n);
            let want = quad(|t| w(t) * bi.eval(t), t1, t2);
            prop_assert!((proj[i] - want).abs() < TOL, "proj {}: {} vs {}", i, proj[i], want);
            for j in 0..dim {
                let bj = BasisFunction::at(j, n);
                let want = quad(|t| w(t) * bi.eval(t) * bj.eval(t), t1, t2);
                prop_assert!((gram[j * dim + i] - want).abs() < TOL, "gram {},{}: {} vs {}", i, j, gram[j * dim + i], want);
                // exactly symmetric: the systems read column i as row i
                prop_assert_eq!(gram[j * dim + i].to_bits(), gram[i * dim + j].to_bits(), "gram {},{} not symmetric", i, j);
            }
        }
    }
}

proptest! {
    /// Writing the Gram block gives the entries of adding it to zeros bit for
    /// bit (signed zeros included: moments of zero weight give both), every
    /// entry of the block written (the block starts as NaN), the rows below it
    /// (`ld > 2N + 1`) untouched; its baseline and AVX2 builds agree.
    #[test]
    fn set_gram_is_the_gram_added_to_zeros(
        n in 0usize..14, extra in 0usize..3, seed in 0u64..1_000_000, zeros in 0usize..4,
    ) {
        use fourier::{add_gram_from_weighted, set_gram_from_weighted};
        let dim = 2 * n + 1;
        let ld = dim + extra;
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        // some moments exactly +0 or -0, as over an empty contact set
        let mut draw = |k: usize| match (k + zeros) % 4 { 0 if zeros > 0 => -0.0, 1 if zeros > 1 => 0.0, _ => next() };
        let cw: Vec<f64> = (0..dim).map(&mut draw).collect();
        let sw: Vec<f64> = (0..dim).map(&mut draw).collect();
        let mut added = vec![0.0; dim * ld];
        add_gram_from_weighted(&cw, &sw, n, 0.75, &mut added, ld);
        let mut set = vec![f64::NAN; dim * ld];
        for j in 0..dim {
            set[j * ld + dim..(j + 1) * ld].iter_mut().for_each(|v| *v = 7.0);
        }
        set_gram_from_weighted(&cw, &sw, n, 0.75, &mut set, ld);
        // the baseline build (where the call above ran the AVX2 build) alike
        let mut baseline = set.clone();
        fourier::integrals::set_gram_body(&cw, &sw, n, 0.75, &mut baseline, ld);
        prop_assert_eq!(
            baseline.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            set.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        for j in 0..dim {
            for i in 0..ld {
                let (s, a) = (set[j * ld + i], added[j * ld + i]);
                if i < dim {
                    prop_assert_eq!(s.to_bits(), a.to_bits(), "entry {},{}: {} vs {}", i, j, s, a);
                } else {
                    prop_assert_eq!(s, 7.0, "row {} below the block written", i);
                }
            }
        }
    }
}

fn p_of(t: &fourier::WeightTerm) -> f64 {
    t.sin_phase.atan2(t.cos_phase)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// One interval added to two moment sets at once gives each set the
    /// moments of its own `add_interval`, bit for bit (orders below and beyond
    /// the recurrence's reseeding every 16 harmonics).
    #[test]
    fn interval_added_to_both_sets_equals_two_single_adds(kmax in 1usize..40, t1 in 0.0f64..TWO_PI,
                                                          len in 0.0f64..TWO_PI, w in -2.0f64..2.0,
                                                          v in -2.0f64..2.0) {
        let (mut a, mut b) = (TrigMoments::new(kmax), TrigMoments::new(kmax));
        let (mut a1, mut b1) = (TrigMoments::new(kmax), TrigMoments::new(kmax));
        for m in [&mut a, &mut b, &mut a1, &mut b1] {
            m.add_interval(0.1, 0.7, 0.5);
        }
        a.add_interval_to_both(&mut b, t1, t1 + len, w, v);
        a1.add_interval(t1, t1 + len, w);
        b1.add_interval(t1, t1 + len, v);
        for k in -(kmax as i64)..=kmax as i64 {
            prop_assert_eq!(a.cos(k).to_bits(), a1.cos(k).to_bits());
            prop_assert_eq!(a.sin(k).to_bits(), a1.sin(k).to_bits());
            prop_assert_eq!(b.cos(k).to_bits(), b1.cos(k).to_bits());
            prop_assert_eq!(b.sin(k).to_bits(), b1.sin(k).to_bits());
        }
    }
}
