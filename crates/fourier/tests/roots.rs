//! Root finder against dense sampling plus bisection, and against series with known roots.

use fourier::roots::{find_roots, RootKind};
use fourier::{FourierSeries, SeriesView, TWO_PI};
use proptest::prelude::*;

/// Sign changes of `x - c` on a dense grid, each refined by bisection.
fn sampled_roots(x: SeriesView<'_>, c: f64, m: usize) -> Vec<f64> {
    let f = |t: f64| x.eval(t) - c;
    let mut out = Vec::new();
    let mut prev = f(0.0);
    for k in 1..=m {
        let (l, r) = (TWO_PI * (k - 1) as f64 / m as f64, TWO_PI * k as f64 / m as f64);
        let cur = f(r);
        if prev == 0.0 {
            out.push(l);
        } else if prev * cur < 0.0 {
            let (mut a, mut b, fa) = (l, r, prev);
            for _ in 0..80 {
                let mid = 0.5 * (a + b);
                if f(mid) * fa > 0.0 {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            out.push(0.5 * (a + b));
        }
        prev = cur;
    }
    out
}

/// `prod_k sin((tau - r_k)/2)` for an even number of roots is a trigonometric
/// polynomial of degree `K/2` with exactly those simple roots: build its
/// coefficients by multiplying out in the exponential basis.
fn series_with_roots(roots: &[f64]) -> FourierSeries {
    assert!(roots.len().is_multiple_of(2));
    // sin((t - r)/2) = (e^{i(t-r)/2} - e^{-i(t-r)/2}) / (2i); product over pairs gives
    // integer frequencies. Represent as coefficients of e^{i m t / 2}, m in -K..K.
    let k = roots.len();
    let mut re = vec![0.0; 2 * k + 1];
    let mut im = vec![0.0; 2 * k + 1];
    re[k] = 1.0;
    for &r in roots {
        let (mut nre, mut nim) = (vec![0.0; 2 * k + 1], vec![0.0; 2 * k + 1]);
        // factor: (e^{-i r/2} z - e^{i r/2} z^{-1}) / (2i), z = e^{i t/2}
        let (c, s) = ((r / 2.0).cos(), (r / 2.0).sin());
        for m in 0..2 * k + 1 {
            if re[m] == 0.0 && im[m] == 0.0 {
                continue;
            }
            // times e^{-i r/2}/(2i) -> shift up
            let (ar, ai) = (c, -s); // e^{-ir/2}
            let (pr, pi) = (re[m] * ar - im[m] * ai, re[m] * ai + im[m] * ar);
            // divide by 2i: (pr + i pi)/(2i) = (pi - i pr)/2
            if m + 1 < 2 * k + 1 {
                nre[m + 1] += pi / 2.0;
                nim[m + 1] -= pr / 2.0;
            }
            let (br, bi) = (c, s); // e^{ir/2}, with a minus sign
            let (qr, qi) = (re[m] * br - im[m] * bi, re[m] * bi + im[m] * br);
            if m >= 1 {
                nre[m - 1] -= qi / 2.0;
                nim[m - 1] += qr / 2.0;
            }
        }
        re = nre;
        im = nim;
    }
    // Only even offsets (integer frequencies n = (m - k)/2) survive.
    let deg = k / 2;
    let mut a = vec![0.0; deg];
    let mut b = vec![0.0; deg];
    let a0 = re[k];
    for n in 1..=deg {
        let (p, q) = (k + 2 * n, k - 2 * n);
        // c_n e^{int} + c_{-n} e^{-int}: real part = 2 Re(c_n) cos - 2 Im(c_n) sin (c_{-n} = conj c_n)
        a[n - 1] = re[p] + re[q];
        b[n - 1] = -(im[p] - im[q]);
    }
    FourierSeries::from_parts(a0, &a, &b).unwrap()
}

fn wrap_dist(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TWO_PI);
    d.min(TWO_PI - d)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Random series of degree up to 40: every sampled root is found to 1e-12,
    /// and no root is reported where sampling saw none (tangencies aside).
    #[test]
    fn random_series_match_sampling(coeffs in prop::collection::vec(-1.0f64..1.0, 3..81), c in -1.0f64..1.0) {
        let mut coeffs = coeffs;
        if coeffs.len() % 2 == 0 { coeffs.pop(); }
        let n = (coeffs.len() - 1) / 2;
        // decaying spectrum like a physical response
        for k in 1..=n {
            let d = 1.0 / (k as f64).powf(1.2);
            coeffs[k] *= d;
            coeffs[n + k] *= d;
        }
        let x = FourierSeries::from_coeffs(coeffs).unwrap();
        let found: Vec<f64> = find_roots(x.view(), c).iter().filter(|r| r.kind != RootKind::Tangent).map(|r| r.tau).collect();
        let sampled = sampled_roots(x.view(), c, 20_000);
        prop_assert_eq!(found.len(), sampled.len(), "found {:?} sampled {:?}", found, sampled);
        for s in &sampled {
            prop_assert!(found.iter().any(|f| wrap_dist(*f, *s) < 1e-12), "missing root {}", s);
        }
        for r in find_roots(x.view(), c) {
            prop_assert!((x.view().eval(r.tau) - c).abs() < 1e-13 * (1.0 + x.view().derivative_bound(0)));
            prop_assert!((0.0..TWO_PI).contains(&r.tau));
        }
    }

    /// Series built from known roots, including close pairs.
    #[test]
    fn known_roots_are_recovered(mut roots in prop::collection::vec(0.0f64..TWO_PI, 1..12), gap in 1e-5f64..1e-3) {
        if roots.len() % 2 == 1 { let r0 = roots[0]; roots.push((r0 + gap).rem_euclid(TWO_PI)); }
        roots.sort_by(f64::total_cmp);
        // reject draws with accidental near-duplicates below the pair gap we test
        let min_sep = roots.windows(2).map(|w| w[1] - w[0]).fold(f64::MAX, f64::min);
        prop_assume!(min_sep > 5e-6);
        let x = series_with_roots(&roots);
        // A pair is only resolvable if |x| between its roots rises above the
        // tangency tolerance (1e-13 of the coefficient scale); skip draws below 100x that.
        let scale = x.view().a0().abs() + x.view().derivative_bound(0);
        let resolvable = roots.windows(2).all(|w| x.view().eval(0.5 * (w[0] + w[1])).abs() > 1e-11 * scale);
        prop_assume!(resolvable);
        let found = find_roots(x.view(), 0.0);
        prop_assert_eq!(found.len(), roots.len(), "found {:?} want {:?}", found, roots);
        // Accuracy is bounded by conditioning: evaluation error (a few ulps of the
        // coefficient scale) over the slope at the root.
        for r in &roots {
            let nearest = found.iter().map(|f| wrap_dist(f.tau, *r)).fold(f64::MAX, f64::min);
            let slope = x.view().eval_derivs(*r)[1].abs();
            let bound = 64.0 * f64::EPSILON * scale / slope + 1e-14;
            prop_assert!(nearest < bound, "{} missed by {} (bound {})", r, nearest, bound);
        }
    }
}

/// A crossing on the wrap point, `tau = 0`, among eleven others (a pair
/// 1e-5 apart at 4.853), the case the property test above shrank to: the
/// values at 0 and at 2 pi differed by rounding (`sin(2 pi)` is -2.4e-16),
/// so each cell next to the wrap point saw the crossing on the other side
/// and neither reported it.
#[test]
fn a_crossing_on_the_wrap_point_is_found_once() {
    let mut roots = vec![
        4.8531466153169065,
        1.2493646404198144,
        2.403296382024514,
        3.6100873748566276,
        5.846428328434908,
        0.0,
        3.932733540023506,
        1.6169222942271098,
        0.7631622958639203,
        5.293607146059127,
        1.4046483289323326,
    ];
    roots.push(roots[0] + 1e-5);
    roots.sort_by(f64::total_cmp);
    let x = series_with_roots(&roots);
    let found = find_roots(x.view(), 0.0);
    assert_eq!(found.len(), roots.len(), "found {found:?}");
    // to the conditioning bound of the property test
    let scale = x.view().a0().abs() + x.view().derivative_bound(0);
    for r in &roots {
        let nearest = found.iter().map(|f| wrap_dist(f.tau, *r)).fold(f64::MAX, f64::min);
        let bound = 64.0 * f64::EPSILON * scale / x.view().eval_derivs(*r)[1].abs() + 1e-14;
        assert!(nearest < bound, "{r} missed by {nearest} (bound {bound})");
    }
}

/// Degree 256 with a pair of roots 2.8e-6 apart: `(1 - cos(t - 4)) g(t) - delta`
/// with `g > 0` oscillating at harmonics 150 and 255, `delta = 1e-12`.
#[test]
fn close_pair_at_degree_256() {
    let n = 256;
    let mut g = vec![0.0; 2 * n + 1];
    g[0] = 1.0;
    g[n + 150] = 0.3;
    g[255] = 0.2;
    let delta = 1e-12;
    // multiply by 1 - cos(t - 4) = 1 - cos4 cos t - sin4 sin t: evaluate the product directly
    // through its coefficients, built by the convolution of the two spectra.
    let (c4, s4) = (4f64.cos(), 4f64.sin());
    let mut p = vec![0.0; 2 * n + 1];
    let gv = FourierSeries::from_coeffs(g).unwrap();
    let gv = gv.view();
    let a = |k: usize| {
        if k == 0 {
            gv.a0()
        } else if k <= n {
            gv.cos_coeff(k)
        } else {
            0.0
        }
    };
    let b = |k: usize| if k == 0 || k > n { 0.0 } else { gv.sin_coeff(k) };
    for k in 0..=n {
        // (a_k cos k + b_k sin k)(-c4 cos 1 - s4 sin 1) contributes to k-1 and k+1
        let (ak, bk) = (a(k), b(k));
        let add = |p: &mut Vec<f64>, m: usize, ca: f64, sb: f64| {
            if m <= n {
                p[m] += ca;
                if m >= 1 {
                    p[n + m] += sb;
                }
            }
        };
        add(&mut p, k, ak, bk);
        // cos k cos 1 = (cos(k+1) + cos(k-1))/2 ; sin k sin 1 = (cos(k-1) - cos(k+1))/2
        // cos k sin 1 = (sin(k+1) - sin(k-1))/2 ; sin k cos 1 = (sin(k+1) + sin(k-1))/2
        let up_c = -c4 * ak / 2.0 + s4 * bk / 2.0;
        let up_s = -c4 * bk / 2.0 - s4 * ak / 2.0;
        let dn_c = -c4 * ak / 2.0 - s4 * bk / 2.0;
        let dn_s = -c4 * bk / 2.0 + s4 * ak / 2.0;
        add(&mut p, k + 1, up_c, up_s);
        match k {
            // cos(-1) = cos 1, sin(-1) = -sin 1
            0 => add(&mut p, 1, dn_c, -dn_s),
            1 => p[0] += dn_c,
            _ => add(&mut p, k - 1, dn_c, dn_s),
        }
    }
    let x = FourierSeries::from_coeffs(p).unwrap();
    // sanity: the product is what we meant
    for &t in &[0.3, 4.0 + 1e-3, 5.5] {
        let want = (1.0 - (t - 4.0f64).cos()) * gv.eval(t);
        assert!((x.view().eval(t) - want).abs() < 1e-13);
    }
    let found = find_roots(x.view(), delta);
    assert_eq!(found.len(), 2, "{found:?}");
    // reference: bisection of the factored form, which is well conditioned
    let f = |t: f64| 2.0 * ((t - 4.0f64) / 2.0).sin().powi(2) * gv.eval(t) - delta;
    let bisect = |mut l: f64, mut r: f64| {
        let fl = f(l);
        for _ in 0..100 {
            let m = 0.5 * (l + r);
            if f(m) * fl > 0.0 {
                l = m
            } else {
                r = m
            }
        }
        0.5 * (l + r)
    };
    let want = [bisect(4.0 - 1e-4, 4.0), bisect(4.0, 4.0 + 1e-4)];
    assert!((want[1] - want[0] - 2.0 * (2.0 * delta / gv.eval(4.0)).sqrt()).abs() < 1e-9);
    // The expanded degree-256 form carries an evaluation error of a few ulps of
    // its coefficient sum; divided by the slope at the root that is the best any
    // method can do on it. Measure both at the reference root and hold the finder to it.
    for (r, w) in found.iter().zip(want) {
        let eval_err = (x.view().eval(w) - delta - f(w)).abs().max(4.0 * f64::EPSILON * 3.0);
        let slope = x.view().eval_derivs(w)[1].abs();
        assert!((r.tau - w).abs() <= 4.0 * eval_err / slope + 1e-13, "{} vs {w}: cond {}", r.tau, eval_err / slope);
        assert!((x.view().eval(r.tau) - delta).abs() < 1e-14);
    }
    assert_eq!((found[0].kind, found[1].kind), (RootKind::Falling, RootKind::Rising));
}

#[test]
fn random_degree_256() {
    let n = 256;
    let mut s: u64 = 0x9E3779B97F4A7C15;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let coeffs: Vec<f64> = (0..2 * n + 1).map(|k| rnd() / (1.0 + (k % (n + 1)) as f64).sqrt()).collect();
    let x = FourierSeries::from_coeffs(coeffs).unwrap();
    let found = find_roots(x.view(), 0.1);
    let sampled = sampled_roots(x.view(), 0.1, 400_000);
    assert_eq!(found.len(), sampled.len());
    for (f, r) in found.iter().zip(&sampled) {
        assert!((f.tau - r).abs() < 1e-11);
    }
}

#[test]
fn tangential_touch_and_no_roots() {
    // x = 2 + cos(t) - 0.1 cos(2t): max at t=0 is 2.9, touching level 2.9 there.
    let x = FourierSeries::from_parts(2.0, &[1.0, -0.1], &[0.0, 0.0]).unwrap();
    let r = find_roots(x.view(), 2.9);
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(r[0].kind, RootKind::Tangent);
    // interior tangency: shift by a phase so the touch is not at a grid point
    let (c, s) = (0.7f64.cos(), 0.7f64.sin());
    let (c2, s2) = (1.4f64.cos(), 1.4f64.sin());
    let y = FourierSeries::from_parts(2.0, &[c, -0.1 * c2], &[s, -0.1 * s2]).unwrap();
    let r = find_roots(y.view(), 2.9);
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(r[0].kind, RootKind::Tangent);
    assert!((r[0].tau - 0.7).abs() < 1e-7);
    // entirely above / below
    assert!(find_roots(x.view(), 3.5).is_empty());
    assert!(find_roots(x.view(), 0.0).is_empty());
    // just below the touch: two roots, close together
    let r = find_roots(y.view(), 2.9 - 1e-8);
    assert_eq!(r.len(), 2, "{r:?}");
    assert_eq!((r[0].kind, r[1].kind), (RootKind::Rising, RootKind::Falling));
}
