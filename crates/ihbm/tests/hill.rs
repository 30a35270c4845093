//! Hill's method against the monodromy matrix, at stable and unstable points.

use ihbm::hill::hill_multipliers;
use ihbm::{frequency_response, solve_from, CurveOptions, GearHb, GearParams, SolveOptions};

fn dist(a: [(f64, f64); 2], b: [(f64, f64); 2]) -> f64 {
    let d = |x: (f64, f64), y: (f64, f64)| (x.0 - y.0).hypot(x.1 - y.1);
    d(a[0], b[0]).max(d(a[1], b[1])).min(d(a[0], b[1]).max(d(a[1], b[0])))
}

#[test]
fn hill_agrees_with_monodromy() {
    let p = GearParams::baseline();
    let curve = frequency_response(&p, 0.6, 1.2, &CurveOptions::default()).unwrap();
    let unstable = curve.points.iter().find(|q| !q.stable).unwrap().clone();
    // (omega, guess, tolerance): linear (no contact loss) points agree to rounding,
    // contact-loss points to the truncation level of N = 64 (both estimates converge
    // like the switching times, ~N^-2)
    let cases = [(0.5, None, 1e-11), (1.0, None, 2e-6), (unstable.omega, Some(unstable.coeffs.clone()), 2e-6)];
    for (omega, guess, tol) in cases {
        let n = 64;
        let g = guess.map(|g: Vec<f64>| fourier::FourierSeries::from_coeffs(g).unwrap().resized(n).coeffs().to_vec());
        // a fine monodromy step so the comparison is limited by Hill's truncation, not by Magnus
        let fine = ihbm::MonodromyOptions { max_step: 0.002 };
        let r =
            solve_from(&p, omega, g.as_deref(), &SolveOptions { harmonics: n, monodromy: fine, ..Default::default() })
                .unwrap();
        let mut sys = GearHb::new(p.clone(), n, 1).unwrap();
        let h = hill_multipliers(&mut sys, &r.solution.coeffs, omega).unwrap();
        let d = dist(h, r.floquet.multipliers);
        assert!(d < tol, "Omega {omega}: hill {h:?} monodromy {:?}", r.floquet.multipliers);
        // both classify stability the same way
        assert_eq!(h[0].0.hypot(h[0].1) < 1.0, r.floquet.stable);
    }
}
