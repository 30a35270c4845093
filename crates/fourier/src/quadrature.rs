//! Adaptive Gauss-Kronrod (7, 15) quadrature.
//!
//! The independent oracle for every closed-form integral in the workspace:
//! tests compare the exact interval integrals against it. Not used on any hot
//! path.

const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
const WG: [f64; 4] =
    [0.129_484_966_168_869_7, 0.279_705_391_489_276_7, 0.381_830_050_505_118_9, 0.417_959_183_673_469_4];

/// `(Kronrod value, |Kronrod - Gauss|, int |f|)` on `[a, b]`.
fn gk15(f: &mut impl FnMut(f64) -> f64, a: f64, b: f64) -> (f64, f64, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = WGK[7] * fc;
    let mut g = WG[3] * fc;
    let mut abs = WGK[7] * fc.abs();
    for j in 0..7 {
        let x = h * XGK[j];
        let (fl, fr) = (f(c - x), f(c + x));
        k += WGK[j] * (fl + fr);
        abs += WGK[j] * (fl.abs() + fr.abs());
        if j % 2 == 1 {
            g += WG[j / 2] * (fl + fr);
        }
    }
    (k * h, ((k - g) * h).abs(), (abs * h).abs())
}

/// `int_a^b f` to absolute accuracy about `tol`, by recursive bisection.
///
/// A piece is accepted when its Gauss/Kronrod difference is below its share of
/// `tol` (proportional to its length) or at the rounding level of `int |f|` on it;
/// the Kronrod value is then far more accurate than that difference.
pub fn integrate(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    fn rec(f: &mut impl FnMut(f64) -> f64, a: f64, b: f64, density: f64, whole: (f64, f64, f64), depth: u32) -> f64 {
        let share = density * (b - a).abs();
        if whole.1 <= share.max(50.0 * f64::EPSILON * whole.2) || depth == 0 {
            return whole.0;
        }
        let m = 0.5 * (a + b);
        let l = gk15(f, a, m);
        let r = gk15(f, m, b);
        rec(f, a, m, density, l, depth - 1) + rec(f, m, b, density, r, depth - 1)
    }
    if a == b {
        return 0.0;
    }
    let whole = gk15(&mut f, a, b);
    rec(&mut f, a, b, tol / (b - a).abs(), whole, 30)
}

#[cfg(test)]
mod tests {
    #[test]
    fn polynomial_and_oscillatory_integrals() {
        let v = super::integrate(|x| x * x * x, 0.0, 2.0, 1e-14);
        assert!((v - 4.0).abs() < 1e-13);
        let w = super::integrate(|x| (50.0 * x).cos(), 0.0, 1.0, 1e-14);
        assert!((w - 50f64.sin() / 50.0).abs() < 1e-13);
    }
}
