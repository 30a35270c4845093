//! The certified extrema against the values of `x` at every root of `x'`
//! (the certified root finder on the derivative series) and against dense
//! sampling.

use fourier::roots::find_roots;
use fourier::{FourierSeries, SeriesView, TWO_PI};
use proptest::prelude::*;

/// `(max, min)` over `x(0)` and `x` at all critical points.
fn over_critical_points(x: SeriesView<'_>) -> (f64, f64) {
    let d = x.derivative();
    let values = find_roots(d.view(), 0.0).into_iter().map(|r| x.eval(r.tau)).chain(std::iter::once(x.eval(0.0)));
    values.fold((f64::NEG_INFINITY, f64::INFINITY), |(mx, mn), v| (mx.max(v), mn.min(v)))
}

fn series(mut coeffs: Vec<f64>, decay: f64) -> FourierSeries {
    if coeffs.len().is_multiple_of(2) {
        coeffs.pop();
    }
    let n = (coeffs.len() - 1) / 2;
    for k in 1..=n {
        let d = (k as f64).powf(-decay);
        coeffs[k] *= d;
        coeffs[n + k] *= d;
    }
    FourierSeries::from_coeffs(coeffs).unwrap()
}

fn check(x: SeriesView<'_>) -> Result<(), TestCaseError> {
    let e = x.extrema();
    let (mx, mn) = over_critical_points(x);
    let scale = x.a0().abs() + x.derivative_bound(0);
    let tol = 1e-14 * scale;
    prop_assert!((e.max - mx).abs() <= tol, "max {} vs {} (diff {:e})", e.max, mx, e.max - mx);
    prop_assert!((e.min - mn).abs() <= tol, "min {} vs {} (diff {:e})", e.min, mn, e.min - mn);
    prop_assert!((x.eval(e.tau_max) - e.max).abs() <= tol && (x.eval(e.tau_min) - e.min).abs() <= tol);
    prop_assert!((0.0..TWO_PI).contains(&e.tau_max) && (0.0..TWO_PI).contains(&e.tau_min));
    for k in 0..2000 {
        let v = x.eval(TWO_PI * k as f64 / 2000.0);
        prop_assert!(v <= e.max + tol && v >= e.min - tol, "sample {} outside [{}, {}]", v, e.min, e.max);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Random series of 1 .. 32 harmonics, from smooth to rough spectra.
    #[test]
    fn extrema_equal_the_best_critical_point(
        coeffs in prop::collection::vec(-1.0f64..1.0, 3..66),
        decay in 0.0f64..2.5,
    ) {
        check(series(coeffs, decay).view())?;
    }

    /// Two maxima of nearly equal height: the certified bound must not drop the higher one.
    #[test]
    fn near_ties_keep_the_higher_maximum(k in 2usize..9, lift in -1e-6f64..1e-6, phase in 0.0f64..1.0) {
        // cos(k t) has k equal maxima; the small first harmonic lifts one of them
        let n = k;
        let mut c = vec![0.0; 2 * n + 1];
        c[k] = 1.0;
        c[1] = lift * phase.cos();
        c[n + 1] = lift * phase.sin();
        check(SeriesView::new(&c).unwrap())?;
    }
}

#[test]
fn known_extrema() {
    // x = cos(tau) + 0.25 cos(2 tau): max 1.25 at 0, min -0.75 at pi
    let x = FourierSeries::from_parts(0.0, &[1.0, 0.25], &[0.0, 0.0]).unwrap();
    let e = x.view().extrema();
    assert!((e.max - 1.25).abs() < 1e-15 && (e.min + 0.75).abs() < 1e-15, "{e:?}");
    assert!((e.tau_min - std::f64::consts::PI).abs() < 1e-7, "{e:?}");
    // a steep narrow peak between grid points: 2N + 2 = 26 cells, the peak of
    // a Dirichlet-like kernel centred off the grid
    let n = 12;
    let centre: f64 = 0.1234;
    let mut c = vec![0.0; 2 * n + 1];
    for k in 1..=n {
        c[k] = (k as f64 * centre).cos();
        c[n + k] = (k as f64 * centre).sin();
    }
    let e = SeriesView::new(&c).unwrap().extrema();
    assert!((e.max - n as f64).abs() < 1e-12 && (e.tau_max - centre).abs() < 1e-7, "{e:?}");
    // a constant
    let e = FourierSeries::from_parts(2.0, &[0.0], &[0.0]).unwrap().view().extrema();
    assert_eq!((e.max, e.min), (2.0, 2.0));
}
