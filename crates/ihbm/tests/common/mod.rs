//! Shared test helpers.

use ihbm::HbSystem;

/// Assert that the Jacobian and `dr/dlambda` of `sys` at `(y, lambda)` match
/// central differences with step `h` to `tol * (1 + |fd|)`.
pub fn assert_derivatives_match_differences<S: HbSystem>(sys: &mut S, y: &[f64], lambda: f64, h: f64, tol: f64) {
    let m = sys.dim();
    let (mut r, mut jac, mut dl) = (vec![0.0; m], vec![0.0; m * m], vec![0.0; m]);
    sys.evaluate(y, lambda, &mut r, Some(&mut jac), Some(&mut dl)).unwrap();
    let (mut rp, mut rm) = (vec![0.0; m], vec![0.0; m]);
    for j in 0..m {
        let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
        yp[j] += h;
        ym[j] -= h;
        sys.evaluate(&yp, lambda, &mut rp, None, None).unwrap();
        sys.evaluate(&ym, lambda, &mut rm, None, None).unwrap();
        for i in 0..m {
            let fd = (rp[i] - rm[i]) / (2.0 * h);
            assert!((fd - jac[j * m + i]).abs() < tol * (1.0 + fd.abs()), "J[{i},{j}] {} vs {fd}", jac[j * m + i]);
        }
    }
    sys.evaluate(y, lambda + h, &mut rp, None, None).unwrap();
    sys.evaluate(y, lambda - h, &mut rm, None, None).unwrap();
    for i in 0..m {
        let fd = (rp[i] - rm[i]) / (2.0 * h);
        assert!((fd - dl[i]).abs() < tol * (1.0 + fd.abs()), "dr/dlambda[{i}] {} vs {fd}", dl[i]);
    }
}
