//! Shared test helpers (each test file uses some of them).

use ihbm::continuation::BranchMonitor;
use ihbm::{HbSystem, SystemError};

/// Assert that the Jacobian and `dr/dlambda` of `sys` at `(y, lambda)` match
/// central differences with step `h` to `tol * (1 + |fd|)`.
#[allow(dead_code)]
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

/// `r = a - lambda` in one unknown, counting the points the continuation
/// accepts and remembering the last one's `lambda`. With `kink = Some((at,
/// reach))`, evaluations past `lambda = at` farther than `reach` from the last
/// accepted `lambda` fail, so there only steps shorter than that succeed.
#[derive(Clone, Default)]
#[allow(dead_code)]
pub struct Line {
    pub accepted: usize,
    pub last: f64,
    pub kink: Option<(f64, f64)>,
}

impl HbSystem for Line {
    fn dim(&self) -> usize {
        1
    }

    fn evaluate(
        &mut self,
        a: &[f64],
        lambda: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), SystemError> {
        if self.kink.is_some_and(|(at, reach)| lambda > at && (lambda - self.last).abs() > reach) {
            return Err(SystemError::NonFinite("beyond the kink's reach".into()));
        }
        r[0] = a[0] - lambda;
        if let Some(j) = jac {
            j[0] = 1.0;
        }
        if let Some(d) = dr_dl {
            d[0] = -1.0;
        }
        Ok(())
    }

    fn accept(&mut self, _a: &[f64], lambda: f64) {
        self.accepted += 1;
        self.last = lambda;
    }
}

/// A monitor without test functions.
#[allow(dead_code)]
pub struct Silent;

impl BranchMonitor for Silent {
    fn count(&self) -> usize {
        0
    }

    fn tests(&mut self, _a: &[f64], _lambda: f64, _tangent: &[f64], _out: &mut [f64]) {}
}
