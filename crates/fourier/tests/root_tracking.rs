//! Root tracking against the certified finder: for every series of a sequence
//! (random perturbations of every size, Newton-like contractions, a level
//! swept through a grazing minimum) the tracker returns the finder's root set.

use fourier::roots::{find_roots, Root, RootKind, RootOptions, RootTracker};
use fourier::{FourierSeries, SeriesView, TWO_PI};
use proptest::prelude::*;

fn wrap_dist(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TWO_PI);
    d.min(TWO_PI - d)
}

/// The tracker's roots equal the finder's: same number, same kinds, and each
/// position within its conditioning (a few ulps of the scale over the slope).
fn assert_same(x: SeriesView<'_>, c: f64, tracked: &[Root]) -> Result<(), TestCaseError> {
    let want = find_roots(x, c);
    prop_assert_eq!(tracked.len(), want.len(), "tracked {:?} finder {:?}", tracked, want);
    let scale = (x.a0() - c).abs() + x.derivative_bound(0);
    for (t, w) in tracked.iter().zip(&want) {
        prop_assert_eq!(t.kind, w.kind, "tracked {:?} finder {:?}", tracked, want);
        let slope = x.eval_derivs(w.tau)[1].abs();
        let tol = if w.kind == RootKind::Tangent { 1e-6 } else { 64.0 * f64::EPSILON * scale / slope + 1e-14 };
        prop_assert!(wrap_dist(t.tau, w.tau) <= tol, "root {} vs {} (tol {})", t.tau, w.tau, tol);
    }
    Ok(())
}

/// A decaying spectrum like a physical response, from raw draws in [-1, 1].
fn response(mut coeffs: Vec<f64>) -> FourierSeries {
    if coeffs.len().is_multiple_of(2) {
        coeffs.pop();
    }
    let n = (coeffs.len() - 1) / 2;
    for k in 1..=n {
        let d = 1.0 / (k as f64).powf(1.2);
        coeffs[k] *= d;
        coeffs[n + k] *= d;
    }
    FourierSeries::from_coeffs(coeffs).unwrap()
}

fn shifted(base: &FourierSeries, dir: &[f64], eps: f64) -> FourierSeries {
    FourierSeries::from_coeffs(base.coeffs().iter().zip(dir).map(|(a, d)| a + eps * d).collect()).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Random series and level; perturbations of sizes 1e-14 .. 1e-1 in a
    /// random direction, each from the same tracker (certificates carried over).
    #[test]
    fn tracking_equals_the_finder_on_random_perturbations(
        coeffs in prop::collection::vec(-1.0f64..1.0, 3..65),
        dir in prop::collection::vec(-1.0f64..1.0, 65),
        c in -1.0f64..1.0,
        exps in prop::collection::vec(-14.0f64..-1.0, 1..24),
    ) {
        let base = response(coeffs);
        let dir = &dir[..base.coeffs().len()];
        let mut tracker = RootTracker::new(RootOptions::default());
        let mut out = Vec::new();
        tracker.find_into(base.view(), c, &mut out);
        assert_same(base.view(), c, &out)?;
        for e in exps {
            let x = shifted(&base, dir, 10f64.powf(e));
            tracker.find_into(x.view(), c, &mut out);
            assert_same(x.view(), c, &out)?;
        }
    }

    /// The level swept through the minimum of the series (grazing): from two
    /// crossings through a tangency to none, with steps down to 1e-15.
    #[test]
    fn tracking_equals_the_finder_through_grazing(
        coeffs in prop::collection::vec(-1.0f64..1.0, 3..41),
        dir in prop::collection::vec(-1.0f64..1.0, 41),
        tilt in -1e-6f64..1e-6,
    ) {
        let base = response(coeffs);
        let dir = &dir[..base.coeffs().len()];
        let min = base.view().extrema().min;
        let mut tracker = RootTracker::new(RootOptions::default());
        let mut out = Vec::new();
        // offsets +-10^-k for k = 1 .. 15, then exactly zero, and back
        let mut offsets: Vec<f64> = (1..=15).map(|k| 10f64.powi(-k)).collect();
        offsets.push(0.0);
        offsets.extend((1..=15).rev().map(|k| -(10f64.powi(-k))));
        for (j, d) in offsets.iter().enumerate() {
            let x = shifted(&base, dir, tilt * j as f64);
            let level = min + d;
            tracker.find_into(x.view(), level, &mut out);
            assert_same(x.view(), level, &out)?;
        }
    }
}

/// A Newton-like sequence (perturbations shrinking by 1/4 each step) is
/// answered from the certificate after the first call, and still equals the
/// finder at every step; a jump of order one falls back to the finder.
#[test]
fn contracting_sequence_is_tracked() {
    let base = FourierSeries::from_parts(0.3, &[1.0, 0.4, -0.2, 0.05], &[0.2, -0.3, 0.1, 0.02]).unwrap();
    let dir = [0.5, -0.3, 0.7, 0.2, -0.1, 0.4, -0.6, 0.3, 0.2];
    let mut tracker = RootTracker::new(RootOptions::default());
    let mut out = Vec::new();
    for j in 0..12 {
        let x = shifted(&base, &dir, 0.002 * 0.25f64.powi(j));
        tracker.find_into(x.view(), 0.25, &mut out);
        assert_same(x.view(), 0.25, &out).unwrap();
        assert!(!out.is_empty());
    }
    assert_eq!(tracker.stats.certified, 1, "{:?}", tracker.stats);
    assert_eq!(tracker.stats.tracked, 11);
    let far = shifted(&base, &dir, 1.0);
    tracker.find_into(far.view(), 0.25, &mut out);
    assert_same(far.view(), 0.25, &out).unwrap();
    assert_eq!(tracker.stats.certified, 2, "{:?}", tracker.stats);
}

/// The certificate rejects a perturbation that creates a pair of roots where
/// the earlier series had none (a dip pushed through the level), however close
/// the pair is; the finder's answer with the new pair comes back.
#[test]
fn a_new_pair_is_never_missed() {
    // x = cos(tau) has its minimum -1 at pi; level -1 + delta
    let base = FourierSeries::from_parts(0.0, &[1.0, 0.0], &[0.0, 0.0]).unwrap();
    let mut tracker = RootTracker::new(RootOptions::default());
    let mut out = Vec::new();
    tracker.find_into(base.view(), -0.999, &mut out);
    assert_eq!(out.len(), 2);
    // lift: no roots at -1.001
    tracker.find_into(base.view(), -1.001, &mut out);
    assert!(out.is_empty());
    for k in 4..14 {
        let level = -1.0 + 10f64.powi(-k);
        tracker.find_into(base.view(), level, &mut out);
        assert_eq!(out.len(), 2, "level -1 + 1e-{k}: {out:?}");
        assert_same(base.view(), level, &out).unwrap();
    }
}

/// A perturbation small in value but steep (`0.15 sin 8 tau` on `cos tau`)
/// adds two crossings inside a cell whose single crossing the earlier run
/// certified by the sign of `p'`: the value margins still hold there, only the
/// derivative margin (`|p'| >= 0.81` against `Q_1 = 1.2`) rejects it.
#[test]
fn a_steep_wiggle_through_a_crossing_is_never_missed() {
    let mut cos = [0.0; 8];
    cos[0] = 1.0;
    let base = FourierSeries::from_parts(0.0, &cos, &[0.0; 8]).unwrap();
    let mut tracker = RootTracker::new(RootOptions::default());
    let mut out = Vec::new();
    tracker.find_into(base.view(), 0.0, &mut out);
    assert_eq!(out.len(), 2);
    let mut sin = [0.0; 8];
    sin[7] = 0.15;
    let wiggled = FourierSeries::from_parts(0.0, &cos, &sin).unwrap();
    tracker.find_into(wiggled.view(), 0.0, &mut out);
    // three crossings near pi/2 (x = 0 and sin x = 0.15 sin 8x at x ~ +-0.13), one near 3 pi/2
    assert_eq!(out.len(), 4, "{out:?}");
    assert_same(wiggled.view(), 0.0, &out).unwrap();
    assert_eq!(tracker.stats, fourier::roots::TrackingStats { tracked: 0, certified: 2 });
}

/// A repeated call on the same series is answered from the certificate, and
/// after `forget` the next one runs the certified finder again, with the same roots.
#[test]
fn forget_drops_the_certificate() {
    let coeffs = [0.3, 1.0, -0.2, 0.1, 0.4, 0.05, -0.1];
    let x = SeriesView::new(&coeffs).unwrap();
    let mut tracker = RootTracker::new(RootOptions::default());
    let (mut first, mut again, mut after) = (Vec::new(), Vec::new(), Vec::new());
    tracker.find_into(x, 0.1, &mut first);
    tracker.find_into(x, 0.1, &mut again);
    assert_eq!((tracker.stats.certified, tracker.stats.tracked), (1, 1));
    tracker.forget();
    tracker.find_into(x, 0.1, &mut after);
    assert_eq!((tracker.stats.certified, tracker.stats.tracked), (2, 1));
    assert!(!first.is_empty());
    for (a, b) in first.iter().zip(&again).chain(first.iter().zip(&after)) {
        assert_eq!(a.kind, b.kind);
        assert!((a.tau - b.tau).abs() < 1e-12, "{} vs {}", a.tau, b.tau);
    }
}
