//! A series whose values or derivative bounds overflow cannot be certified
//! anywhere; the finder must return at once (no roots) instead of subdividing
//! every cell down to the minimal width, which never ends in practice.

use fourier::roots::find_roots;
use fourier::SeriesView;

/// Runs `f` on a thread and fails the test if it has not returned after `secs`
/// (a guard against the hang itself, not a timing claim).
fn returns_within<T: Send + 'static>(secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(std::time::Duration::from_secs(secs)).expect("the root finder did not return")
}

#[test]
fn overflowing_and_non_finite_series_have_no_roots() {
    // the spur pair's response to an STE amplitude of 1e308: coefficients near the
    // largest double, so the amplitude sums L_k overflow to infinity
    let cases: Vec<(Vec<f64>, f64)> = vec![
        (vec![1.0, 1e308, 0.0, 1e308, 0.0], 1.0),
        (vec![1.0, f64::NAN, 0.5, 0.0, 0.2], 0.0),
        (vec![f64::INFINITY, 1.0, 0.0], 0.0),
        (vec![0.0, 1.0, 0.5], f64::NAN),
    ];
    for (coeffs, level) in cases {
        let shown = format!("{coeffs:?} at level {level}");
        let roots = returns_within(20, move || {
            let x = SeriesView::new(&coeffs).expect("odd length");
            find_roots(x, level)
        });
        assert!(roots.is_empty(), "{shown}: {roots:?}");
    }
}

#[test]
fn large_but_representable_series_still_get_their_roots() {
    // 1e150 cos t: the bounds (sums of amplitudes sqrt(a^2 + b^2)) stay finite, the
    // roots are at pi/2 and 3 pi/2
    let coeffs = vec![0.0, 1e150, 0.0];
    let roots = returns_within(20, move || find_roots(SeriesView::new(&coeffs).expect("odd length"), 0.0));
    assert_eq!(roots.len(), 2, "{roots:?}");
    assert!((roots[0].tau - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
}
