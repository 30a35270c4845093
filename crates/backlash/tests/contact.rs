//! Contact intervals against dense sampling.

use backlash::{contact_intervals, Backlash, ContactFinder, ContactState};
use fourier::{FourierSeries, TWO_PI};
use proptest::prelude::*;

fn check_partition(iv: &[backlash::ContactInterval]) {
    assert!(!iv.is_empty());
    assert_eq!(iv[0].start, 0.0);
    assert_eq!(iv.last().unwrap().end, TWO_PI);
    for w in iv.windows(2) {
        assert_eq!(w[0].end, w[1].start);
        assert_ne!(w[0].state, w[1].state, "adjacent intervals must differ");
    }
    let total: f64 = iv.iter().map(|i| i.len()).sum();
    assert!((total - TWO_PI).abs() < 1e-13);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The state at dense sample points matches the interval they fall in
    /// (away from the cut points by more than the root accuracy).
    #[test]
    fn states_match_dense_sampling(coeffs in prop::collection::vec(-1.5f64..1.5, 3..41), a0 in -1.0f64..2.0, b in 0.1f64..1.5) {
        let mut coeffs = coeffs;
        if coeffs.len() % 2 == 0 { coeffs.pop(); }
        coeffs[0] = a0;
        let n = (coeffs.len() - 1) / 2;
        for k in 1..=n { let d = 1.0 / k as f64; coeffs[k] *= d; coeffs[n + k] *= d; }
        let x = FourierSeries::from_coeffs(coeffs).unwrap();
        let iv = contact_intervals(x.view(), b).unwrap();
        check_partition(&iv);
        let law = Backlash::new(b).unwrap();
        for k in 0..4000 {
            let t = TWO_PI * (k as f64 + 0.5) / 4000.0;
            let here = iv.iter().find(|i| i.start <= t && t < i.end).unwrap();
            if t - here.start < 1e-9 || here.end - t < 1e-9 { continue; }
            prop_assert_eq!(law.state(x.view().eval(t)), here.state, "t = {}", t);
        }
        // every interior cut is a root of x = +-b
        for i in &iv[1..] {
            let v = x.view().eval(i.start);
            prop_assert!((v.abs() - b).abs() < 1e-12, "cut at {} has x = {}", i.start, v);
        }
    }
}

#[test]
fn entirely_inside_the_backlash() {
    let x = FourierSeries::from_parts(0.1, &[0.3, 0.2], &[0.1, -0.2]).unwrap();
    let iv = contact_intervals(x.view(), 1.0).unwrap();
    assert_eq!(iv.len(), 1);
    assert_eq!(iv[0].state, ContactState::Separated);
    check_partition(&iv);
}

#[test]
fn always_in_drive_contact() {
    let x = FourierSeries::from_parts(1.9, &[0.3], &[0.1]).unwrap();
    let iv = contact_intervals(x.view(), 1.0).unwrap();
    assert_eq!(iv.len(), 1);
    assert_eq!(iv[0].state, ContactState::Drive);
}

#[test]
fn tangential_touch_of_plus_b_does_not_split() {
    // x = 2 - cos(tau + 0.4) has min exactly 1 = b at tau = -0.4 (mod 2 pi)
    let (c, s) = (0.4f64.cos(), 0.4f64.sin());
    let x = FourierSeries::from_parts(2.0, &[-c], &[s]).unwrap();
    let iv = contact_intervals(x.view(), 1.0).unwrap();
    assert_eq!(iv.len(), 1, "{iv:?}");
    assert_eq!(iv[0].state, ContactState::Drive);
    // a hair lower: a separated interval appears, centred on the touch point
    let x = FourierSeries::from_parts(2.0 - 1e-6, &[-c], &[s]).unwrap();
    let iv = contact_intervals(x.view(), 1.0).unwrap();
    assert_eq!(iv.len(), 3, "{iv:?}");
    assert_eq!(iv[1].state, ContactState::Separated);
    let mid = 0.5 * (iv[1].start + iv[1].end);
    assert!((mid - (TWO_PI - 0.4)).abs() < 1e-9);
    // width 2 acos(1 - 1e-6) ~ 2 sqrt(2e-6)
    assert!((iv[1].len() - 2.0 * (1.0f64 - 1e-6).acos()).abs() < 1e-9);
}

#[test]
fn tangential_touch_of_minus_b() {
    // x = -cos(tau) * 1.0 - 0.0 touches -1 at tau = 0 and +1 at pi: with b = 1 all separated
    let x = FourierSeries::from_parts(0.0, &[-1.0], &[0.0]).unwrap();
    let iv = contact_intervals(x.view(), 1.0).unwrap();
    assert_eq!(iv.len(), 1, "{iv:?}");
    assert_eq!(iv[0].state, ContactState::Separated);
}

#[test]
fn wrap_across_two_pi() {
    // drive contact around tau = 0 wraps: first and last pieces are Drive
    let x = FourierSeries::from_parts(0.5, &[2.0], &[0.0]).unwrap();
    let iv = contact_intervals(x.view(), 1.0).unwrap();
    check_partition(&iv);
    assert_eq!(iv.first().unwrap().state, ContactState::Drive);
    assert_eq!(iv.last().unwrap().state, ContactState::Drive);
    let states: Vec<_> = iv.iter().map(|i| i.state).collect();
    use ContactState::*;
    assert_eq!(states, vec![Drive, Separated, Back, Separated, Drive]);
    // drive: cos > 0.25 -> total 2 acos(0.25); back: cos < -0.75 -> 2 (pi - acos(-0.75))... = 2 acos(0.75)
    let drive: f64 = iv.iter().filter(|i| i.state == Drive).map(|i| i.len()).sum();
    let back: f64 = iv.iter().filter(|i| i.state == Back).map(|i| i.len()).sum();
    assert!((drive - 2.0 * 0.25f64.acos()).abs() < 1e-14);
    assert!((back - 2.0 * 0.75f64.acos()).abs() < 1e-14);
}

/// The partition from the certified root finder run on both levels, no
/// level skipped and nothing tracked: cuts at the crossings, each piece the
/// state at its midpoint, equal neighbours joined.
fn reference_intervals(x: fourier::SeriesView<'_>, b: f64) -> Vec<backlash::ContactInterval> {
    use backlash::roots::{find_roots, RootKind};
    let law = Backlash::new(b).unwrap();
    let mut cuts = vec![0.0, TWO_PI];
    for level in [b, -b] {
        cuts.extend(find_roots(x, level).iter().filter(|r| r.kind != RootKind::Tangent).map(|r| r.tau));
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut out: Vec<backlash::ContactInterval> = Vec::new();
    for w in cuts.windows(2).filter(|w| w[1] > w[0]) {
        let state = law.state(x.eval(0.5 * (w[0] + w[1])));
        match out.last_mut() {
            Some(last) if last.state == state => last.end = w[1],
            _ => out.push(backlash::ContactInterval { start: w[0], end: w[1], state }),
        }
    }
    out
}

/// Intervals of a reused finder (tracking its roots from earlier calls,
/// skipping levels the range clears) against [`reference_intervals`]: the
/// same states, the cuts to root accuracy.
fn assert_same_intervals(reused: &[backlash::ContactInterval], fresh: &[backlash::ContactInterval]) {
    assert_eq!(reused.len(), fresh.len(), "reused {reused:?} fresh {fresh:?}");
    for (r, f) in reused.iter().zip(fresh) {
        assert_eq!(r.state, f.state, "reused {reused:?} fresh {fresh:?}");
        assert!((r.start - f.start).abs() <= 1e-12 && (r.end - f.end).abs() <= 1e-12, "{r:?} vs {f:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// A sequence of series moving by steps from 1e-9 to 1e-2 of their size,
    /// the mean then swept across both levels so that contacts open and close.
    #[test]
    fn reused_finder_equals_the_unskipped_search(
        coeffs in prop::collection::vec(-1.0f64..1.0, 5..33),
        dir in prop::collection::vec(-1.0f64..1.0, 33),
        b in 0.1f64..1.0,
    ) {
        let mut base = coeffs;
        if base.len() % 2 == 0 { base.pop(); }
        let n = (base.len() - 1) / 2;
        for k in 1..=n { let d = 1.0 / (k * k) as f64; base[k] *= d; base[n + k] *= d; }
        base[1] = 0.5 + 0.5 * base[1].abs(); // a range wide enough to reach the levels
        let mut finder = ContactFinder::default();
        let mut reused = Vec::new();
        for step in 0..60usize {
            let eps = 10f64.powf(-9.0 + 7.0 * ((step * 7) % 60) as f64 / 60.0);
            let mut c: Vec<f64> = base.iter().zip(&dir).map(|(v, d)| v + eps * d).collect();
            // the mean rests for 20 steps, then sweeps from below -b to above +b
            c[0] = -1.5 * b + 3.0 * b * step.saturating_sub(20) as f64 / 39.0;
            let x = FourierSeries::from_coeffs(c).unwrap();
            finder.find_into(x.view(), b, &mut reused).unwrap();
            check_partition(&reused);
            assert_same_intervals(&reused, &reference_intervals(x.view(), b));
        }
        let stats = finder.stats();
        prop_assert!(stats.tracked > 0 && stats.certified > 0, "both paths exercised: {:?}", stats);
    }
}

/// Series whose range just clears, just reaches or crosses a level: the
/// finder (which skips cleared levels) against [`reference_intervals`].
#[test]
fn level_skip_equals_the_unskipped_search() {
    let mut seed = 12345u64;
    let mut next = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut skipped = 0;
    for case in 0..400 {
        let nh = 1 + case % 24;
        let mut u: Vec<f64> = (0..2 * nh + 1).map(|k| next() / (1 + k % (nh + 1)) as f64).collect();
        if case % 8 < 2 {
            // harmonics in phase at tau = 0: the range bound sum r_n is attained there
            (1..=nh).for_each(|k| (u[k], u[nh + k]) = (u[k].abs(), 0.0));
        }
        let amp: f64 = (1..=nh).map(|k| u[k].hypot(u[nh + k])).sum();
        let gap = 0.05 + next().abs();
        u[0] = match case % 4 {
            0 => gap + amp * (1.0 + 1e-12),
            1 => -gap - amp * (1.0 - 1e-9),
            2 => next() * gap,
            _ => 3.0 * next() * (gap + amp),
        };
        let x = FourierSeries::from_coeffs(u).unwrap();
        let mut finder = ContactFinder::default();
        let mut iv = Vec::new();
        finder.find_into(x.view(), gap, &mut iv).unwrap();
        assert_same_intervals(&iv, &reference_intervals(x.view(), gap));
        skipped += usize::from(finder.stats().certified < 2);
    }
    assert!(skipped > 50, "the level test skips levels: {skipped}");
}

/// A level the range clears by a hair is skipped; one it reaches by a hair is searched.
#[test]
fn level_skip_at_the_edge_of_the_range() {
    // min x = a0 - 0.9 at tau = pi: the range bound sum r_n is attained
    let amp = 0.9;
    for (a0, touches) in [(1.0 + amp * (1.0 + 1e-12), false), (1.0 + amp * (1.0 - 1e-9), true)] {
        let x = FourierSeries::from_parts(a0, &[0.6, 0.0, 0.3], &[0.0, 0.0, 0.0]).unwrap();
        let mut finder = ContactFinder::default();
        let mut iv = Vec::new();
        finder.find_into(x.view(), 1.0, &mut iv).unwrap();
        check_partition(&iv);
        assert_eq!(iv.len() > 1, touches, "a0 = {a0}: {iv:?}");
        let searched = finder.stats().certified;
        assert_eq!(searched, u64::from(touches), "a0 = {a0}: the lower level is always skipped here");
    }
}
