//! Branch switching at a period doubling of a curve of the generic model
//! (docs/theory.md section 4.3.2).
//!
//! At a located period doubling of a branch of order `nu` (`N` harmonics) a
//! multiplier of the `2n x 2n` monodromy `Phi` is `-1`. Its eigenvector `e`,
//! carried by the variational flow `y(t) = Phi(t) e` over two periods, is the
//! critical perturbation: `y(t + T) = -y(t)`. The position part of every
//! coordinate, sampled and projected on the basis of the doubled period with
//! `2N` harmonics, gives the direction `q` (unit length, the parameter
//! component zero). The old orbit is embedded in the doubled slow time
//! (harmonic `k` becomes `2k` in every coordinate); the corrector starts at
//! `y_old + delta q`, `delta = 0.05 sum_i sum_k r_{i,k}` (the harmonic
//! amplitudes of the old orbit), within the hyperplane through it normal to
//! `q`, so it cannot fall back onto the old orbit; the continuation of the
//! order-`2 nu` branch then leaves away from it, with its own Floquet
//! multipliers (over the doubled period) and events.

use crate::continuation::{BranchMonitor, BranchPoint, Continuation, ContinuationError};
use crate::frc::CurveOptions;
use crate::mdof::ModelHb;
use crate::mdof_floquet::{eigenvalue_nearest, floquet_multipliers, real_eigenvector, variational_samples};
use crate::mdof_frc::{amplitude_limit, ModelCurve, ModelCurveEvent, ModelEventKind, ModelMonitor};
use crate::system::{HbSystem, SharedSystem};
use gearmodel::{Model, ModelParam};
use std::cell::RefCell;
use std::rc::Rc;

/// The start of a period-`2 nu` branch next to a period doubling: the old
/// orbit embedded in the doubled slow time with the parameter appended
/// (`y`, length `dim2 + 1`) and the unit direction `q` of the critical
/// perturbation in the same layout.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodDoublingStart {
    pub embedded: Vec<f64>,
    pub direction: Vec<f64>,
    /// The multiplier of the old orbit nearest `-1` at the event.
    pub multiplier: f64,
}

/// `sys` evaluated at the event: the parameter applied and the contact intervals of every element.
fn evaluated(
    model: &Model,
    parameter: ModelParam,
    omega: f64,
    event: &ModelCurveEvent,
    nu: usize,
    harmonics: usize,
) -> Result<ModelHb, ContinuationError> {
    let mut sys = ModelHb::new(model.clone(), harmonics, nu)?;
    sys.set_parameter(parameter, omega);
    let mut r = vec![0.0; sys.dim()];
    sys.evaluate(&event.point.coeffs, event.point.lambda, &mut r, None, None)?;
    Ok(sys)
}

/// The embedded old orbit and the direction of the period-`2 nu` branch at
/// a period-doubling event of a curve of `model` (order `nu`) in `parameter`
/// (at fixed `omega` unless the parameter is `omega`).
pub fn period_doubling_start(
    model: &Model,
    parameter: ModelParam,
    omega: f64,
    event: &ModelCurveEvent,
    nu: usize,
    opts: &CurveOptions,
) -> Result<PeriodDoublingStart, ContinuationError> {
    if event.kind != ModelEventKind::PeriodDoubling {
        return Err(ContinuationError::Options("branch switching needs a period-doubling event".into()));
    }
    let n = model.dof();
    let coeffs = &event.point.coeffs;
    if n == 0 || !coeffs.len().is_multiple_of(n) || (coeffs.len() / n).is_multiple_of(2) {
        return Err(ContinuationError::Options(format!("{} coefficients do not fit {n} coordinates", coeffs.len())));
    }
    let n1 = (coeffs.len() / n - 1) / 2;
    let sys = evaluated(model, parameter, omega, event, nu, n1)?;
    let w_omega = event.point.omega;
    let ivs: Vec<&[backlash::ContactInterval]> = sys.element_states().iter().map(|s| s.intervals.as_slice()).collect();
    let fl = floquet_multipliers(sys.model(), w_omega, nu, &ivs, opts.monodromy).map_err(ContinuationError::Tangent)?;
    let d = 2 * n;
    let lam = eigenvalue_nearest(&fl.multipliers, (-1.0, 0.0)).0;
    let e = real_eigenvector(&fl.monodromy, d, lam).map_err(ContinuationError::Tangent)?;
    let n2 = 2 * n1;
    let (d1, d2) = (2 * n1 + 1, 2 * n2 + 1);
    let k = 8 * n2 + 16;
    let ys = variational_samples(sys.model(), w_omega, nu, &ivs, &e, 2, k, opts.monodromy);
    let dim2 = n * d2;
    let mut q = vec![0.0; dim2 + 1];
    for (j, y) in ys.iter().enumerate() {
        let tau = fourier::TWO_PI * j as f64 / k as f64;
        for i in 0..n {
            let qi = &mut q[i * d2..(i + 1) * d2];
            qi[0] += y[i] / k as f64;
            for h in 1..=n2 {
                let (sn, cs) = (h as f64 * tau).sin_cos();
                qi[h] += 2.0 * y[i] * cs / k as f64;
                qi[n2 + h] += 2.0 * y[i] * sn / k as f64;
            }
        }
    }
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.iter_mut().for_each(|v| *v /= norm);
    let mut y = vec![0.0; dim2 + 1];
    for i in 0..n {
        let (src, dst) = (&coeffs[i * d1..(i + 1) * d1], &mut y[i * d2..(i + 1) * d2]);
        dst[0] = src[0];
        for h in 1..=n1 {
            dst[2 * h] = src[h];
            dst[n2 + 2 * h] = src[n1 + h];
        }
    }
    y[dim2] = event.point.lambda;
    Ok(PeriodDoublingStart { embedded: y, direction: q, multiplier: lam })
}

/// Branch switching at the period-doubling `event` of a curve of `model` of
/// order `nu` in `parameter` (fixed `omega` unless the parameter is `omega`):
/// the branch of order `2 nu` with twice the harmonics, traced within
/// `[lo, hi]` of the parameter, with its multipliers and events.
#[allow(clippy::too_many_arguments)]
pub fn switch_model_at_period_doubling(
    model: &Model,
    parameter: ModelParam,
    omega: f64,
    event: &ModelCurveEvent,
    nu: usize,
    lo: f64,
    hi: f64,
    opts: &CurveOptions,
) -> Result<ModelCurve, ContinuationError> {
    let start = period_doubling_start(model, parameter, omega, event, nu, opts)?;
    let n = model.dof();
    let d1 = event.point.coeffs.len() / n;
    let n1 = (d1 - 1) / 2;
    let amp: f64 = event
        .point
        .coeffs
        .chunks_exact(d1)
        .map(|c| (1..=n1).map(|h| c[h].hypot(c[n1 + h])).sum::<f64>())
        .sum::<f64>()
        .max(1e-3);
    let delta = 0.05 * amp;
    let mut sys = ModelHb::new(model.clone(), 2 * n1, 2 * nu)?;
    sys.set_parameter(parameter, omega);
    let mut co = opts.continuation;
    co.lambda_min = lo;
    co.lambda_max = hi;
    co.max_norm = co.max_norm.min(opts.amplitude_limit.unwrap_or_else(|| amplitude_limit(model)));
    let dim2 = sys.dim();
    let mut cont = Continuation::new(dim2, co);
    let (y, q) = (&start.embedded, &start.direction);
    let mut first: Vec<f64> = y.iter().zip(q).map(|(a, b)| a + delta * b).collect();
    if cont.correct_on(&mut sys, &mut first, q).is_none() {
        return Err(ContinuationError::NoSwitchedBranch {
            order: 2 * nu,
            parameter: parameter.name(model),
            at: event.point.lambda,
        });
    }
    let mut sys = SharedSystem(Rc::new(RefCell::new(sys)));
    let mut mon = ModelMonitor::new(&sys.0, opts.monodromy, opts.refine_switching);
    let away: Vec<f64> = first.iter().zip(y).map(|(a, b)| a - b).collect();
    let mut watch = RejoinWatch { inner: &mut mon, dof: n, odd: vec![0.0; n * (2 * n1 + 1)] };
    let branch = cont.run_from(&mut sys, &mut watch, first, &away)?;
    Ok(mon.curve(&branch, parameter.name(model)))
}

/// The test functions of a period-`2 nu` branch, ending it where it comes back
/// to the branch of order `nu` it was switched from. The subharmonic part of
/// the orbit (the odd harmonics of the doubled slow time, `o(y)`) vanishes on
/// that branch: continuation either runs onto it (`|o| -> 0`) or straight
/// through it onto the time-shifted copy of the period-2 orbit, where `o`
/// changes sign (`o(y_k) . o(y_{k-1}) <= 0`). Either ends the branch; without
/// this it goes round the loop period-2 branch, period-1 branch, period-2 copy
/// to the point limit.
struct RejoinWatch<'a> {
    inner: &'a mut ModelMonitor,
    dof: usize,
    /// Workspace: the odd part of the previous point.
    odd: Vec<f64>,
}

/// The odd-harmonic coefficients of every coordinate of `a` (`dof` blocks of `[a0, a_k.., b_k..]`) into `out`.
fn odd_part(a: &[f64], dof: usize, out: &mut Vec<f64>) {
    out.clear();
    let d = a.len() / dof;
    let harmonics = (d - 1) / 2;
    for c in a.chunks_exact(d) {
        for k in (1..=harmonics).step_by(2) {
            out.push(c[k]);
            out.push(c[harmonics + k]);
        }
    }
}

impl BranchMonitor for RejoinWatch<'_> {
    fn count(&self) -> usize {
        self.inner.count()
    }

    fn payload(&self) -> usize {
        self.inner.payload()
    }

    fn tests(&mut self, a: &[f64], lambda: f64, tangent: &[f64], out: &mut [f64]) {
        self.inner.tests(a, lambda, tangent, out)
    }

    fn test(&mut self, k: usize, a: &[f64], lambda: f64, tangent: &[f64]) -> f64 {
        self.inner.test(k, a, lambda, tangent)
    }

    fn resolution(&self, k: usize) -> f64 {
        self.inner.resolution(k)
    }

    fn precise_tests(&mut self, k: usize, a: &[f64], lambda: f64, tangent: &[f64], out: &mut [f64]) -> bool {
        self.inner.precise_tests(k, a, lambda, tangent, out)
    }

    fn may_end_branch(&self) -> bool {
        true
    }

    fn ends_branch(&mut self, previous: &BranchPoint, point: &BranchPoint) -> bool {
        let mut now = Vec::with_capacity(self.odd.len());
        odd_part(&point.a, self.dof, &mut now);
        odd_part(&previous.a, self.dof, &mut self.odd);
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let scale = norm(&point.a).max(1.0);
        let dot: f64 = now.iter().zip(&self.odd).map(|(x, y)| x * y).sum();
        norm(&now) <= 1e-9 * scale || dot <= 0.0
    }
}
