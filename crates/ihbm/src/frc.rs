//! Frequency-response curves and parameter studies of the gear pair.
//!
//! Pseudo-arclength continuation ([`crate::continuation`]) of the
//! [`GearHb`] system in `Omega` or any [`Parameter`], with at every point the
//! extrema, the impact regime and the Floquet multipliers, and located events:
//!
//! | test function | event |
//! |---|---|
//! | `dlambda/ds` | fold (limit point; a jump in a sweep) |
//! | `det(M + I)` | period doubling (a real multiplier through -1) |
//! | `x_min - b`, `x_min + b`, `x_max - b` | grazing: impact-regime boundaries |

use crate::continuation::{
    sign_before, Branch, BranchMonitor, BranchPoint, BranchProgress, Continuation, ContinuationError,
    ContinuationOptions, LocatedEvent, StopReason,
};
use crate::floquet::{floquet_multipliers, MonodromyOptions};
use crate::gear::{resolve_parameter, GearHb, GearParams, Parameter};
use crate::pipeline::RunStart;
use crate::solution::Regime;
use crate::system::HbSystem;
use crate::system::SharedSystem;
use backlash::ContactInterval;
use fourier::SeriesView;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::rc::Rc;

/// Kind of a located event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    Fold,
    PeriodDoubling,
    Grazing,
}

/// One located event on a curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurveEvent {
    pub kind: EventKind,
    /// What happens, e.g. `x_min = -b`, or for folds `jump_up` / `jump_down`
    /// (the turning point a sweep up / down jumps from).
    pub detail: String,
    /// Value of the continuation parameter (`Omega` for an FRC).
    pub lambda: f64,
    pub omega: f64,
    pub x_max: f64,
    pub x_min: f64,
    pub coeffs: Vec<f64>,
}

/// One point of a curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    pub lambda: f64,
    pub omega: f64,
    pub x_max: f64,
    pub x_min: f64,
    pub a0: f64,
    pub half_peak_to_peak: f64,
    pub harmonic_amplitudes: Vec<f64>,
    pub stable: bool,
    pub multipliers: [(f64, f64); 2],
    pub regime: Regime,
    pub coeffs: Vec<f64>,
}

/// A traced curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    pub parameter: Parameter,
    pub nu: usize,
    pub harmonics: usize,
    pub points: Vec<CurvePoint>,
    pub events: Vec<CurveEvent>,
    pub stop: StopReason,
    /// The coefficient size at which this curve would stop with
    /// [`StopReason::NormLimit`] (the branch itself goes on beyond it).
    #[serde(default)]
    pub norm_limit: f64,
}

/// Options of a curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurveOptions {
    pub harmonics: usize,
    pub nu: usize,
    pub continuation: ContinuationOptions,
    pub monodromy: MonodromyOptions,
    /// Largest `max |a|` before a branch counts as running off to infinity;
    /// `None`: `20 (b + |f0| + 1)` for the largest `f0`, `b` along the curve.
    #[serde(default)]
    pub amplitude_limit: Option<f64>,
    /// Generic model only: the multipliers of every point on switching times
    /// refined on the exact flow (`mdof_refine`), the series' where that fails.
    #[serde(default)]
    pub refine_switching: bool,
    /// Threads that evaluate the branch monitor (multipliers, extrema, event
    /// location) while the corrector runs ahead ([`crate::pipeline`]); `0`:
    /// the sequential run; `None`: one, or two for the generic model's
    /// refined multipliers (where the monitor is most of the work). The same
    /// points, the test values and events to rounding with one thread (with
    /// more, state a monitor carries between points, the warm start of
    /// refined multipliers, comes from that many points back, and results
    /// that depend on it depend on the count); less wall time where cores
    /// are free. Set `0` where curves already run in parallel.
    #[serde(default)]
    pub monitor_threads: Option<usize>,
}

impl Default for CurveOptions {
    fn default() -> Self {
        CurveOptions {
            harmonics: 11,
            nu: 1,
            continuation: ContinuationOptions::default(),
            monodromy: MonodromyOptions::default(),
            amplitude_limit: None,
            refine_switching: false,
            monitor_threads: None,
        }
    }
}

/// The norm limit of a curve in `parameter` over `from .. to`: the option, or
/// the automatic limit for the parameters at the start, at both ends and the
/// base (a continuation in `f0` or `backlash` far from its start would
/// otherwise stop spuriously at a limit set by the base parameters).
pub fn norm_limit(params: &GearParams, parameter: Parameter, from: f64, to: f64, opts: &CurveOptions) -> f64 {
    let limit = opts.amplitude_limit.unwrap_or_else(|| {
        let at = |v: f64| {
            let mut p = params.clone();
            p.set(parameter, v);
            amplitude_limit(&p)
        };
        let ends = if parameter == Parameter::Omega { amplitude_limit(params) } else { at(from).max(at(to)) };
        ends.max(amplitude_limit(params))
    });
    opts.continuation.max_norm.min(limit)
}

/// Responses beyond this coefficient size are far outside gear practice
/// (tens of backlash widths): branches running off to infinity stop there.
fn amplitude_limit(p: &GearParams) -> f64 {
    20.0 * (p.backlash + p.f0.abs() + 1.0)
}

/// Test functions of the gear branch.
struct GearMonitor {
    params: GearParams,
    parameter: Parameter,
    omega: f64,
    nu: usize,
    mono: MonodromyOptions,
    /// The system the monitor shares with its event trials ([`SharedSystem`];
    /// the continuation's own in the sequential run, whose contact finder then
    /// tracks the accepted point's roots from the corrector's last iterate).
    sys: Rc<RefCell<GearHb>>,
    intervals: Vec<ContactInterval>,
}

const TEST_FOLD: usize = 0;
const TEST_PD: usize = 1;

/// No pairs of zeros of the fold test (`d lambda / ds`) are probed where it
/// comes below this ([`BranchMonitor::resolution`]): a branch that nearly
/// touches vertical without a sign change has no fold to find.
pub(crate) const VERTICAL_TANGENT: f64 = 1e-6;

/// A fold test below this is the rounding noise of a branch that is vertical
/// identically (the linear family leaving a period doubling before contact
/// is lost; its `d lambda / ds` measures 1e-17 .. 7e-15 on the shipped
/// configs): a sign flip with such a value at either end of its step is no
/// fold. A real fold's step can end much closer to it than
/// [`VERTICAL_TANGENT`] (8e-8 .. 3e-6 seen), so the threshold for dropping
/// one is this, far below.
pub(crate) const VERTICAL_NOISE: f64 = 1e-10;

/// Is the located fold `ev` a sign flip of rounding noise on a vertical
/// family ([`VERTICAL_NOISE`] at either end of its step)?
pub(crate) fn vertical_noise(points: &[BranchPoint], ev: &LocatedEvent) -> bool {
    let dim = points[ev.after_point].tangent.len() - 1;
    let around = [ev.after_point, (ev.after_point + 1).min(points.len() - 1)];
    around.iter().any(|&i| points[i].tangent[dim].abs() < VERTICAL_NOISE)
}

const GRAZING: [&str; 3] = ["x_min = b", "x_min = -b", "x_max = b"];

impl GearMonitor {
    /// The monitor of a curve and the system it shares ([`SharedSystem`]),
    /// built from a clone of `sys` (fresh from its constructor) at each call.
    fn factory(
        params: &GearParams,
        parameter: Parameter,
        omega: f64,
        opts: &CurveOptions,
        sys: GearHb,
    ) -> impl Fn() -> (SharedSystem<GearHb>, GearMonitor) + Sync {
        let (params, nu, mono) = (params.clone(), opts.nu, opts.monodromy);
        move || {
            let sys = SharedSystem(Rc::new(RefCell::new(sys.clone())));
            let params = params.clone();
            let mon = GearMonitor { params, parameter, omega, nu, mono, sys: Rc::clone(&sys.0), intervals: Vec::new() };
            (sys, mon)
        }
    }

    fn resolve(&self, lambda: f64) -> (f64, GearParams) {
        resolve_parameter(&self.params, self.parameter, self.omega, lambda)
    }
}

impl BranchMonitor for GearMonitor {
    fn count(&self) -> usize {
        5
    }

    /// `x_max`, `x_min`, trace and determinant of the monodromy matrix.
    fn payload(&self) -> usize {
        4
    }

    fn tests(&mut self, a: &[f64], lambda: f64, tangent: &[f64], out: &mut [f64]) {
        let (omega, p) = self.resolve(lambda);
        let x = SeriesView::new(a).expect("layout");
        let e = x.extrema();
        let _ = self.sys.borrow_mut().contact_intervals_into(x, p.backlash, &mut self.intervals);
        let f = floquet_multipliers(&p, omega, self.nu, &self.intervals, self.mono);
        let m = f.monodromy;
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        out[TEST_FOLD] = tangent[tangent.len() - 1];
        out[TEST_PD] = period_doubling_test(&m);
        out[2..5].copy_from_slice(&grazing_tests(e, p.backlash));
        out[5] = e.max;
        out[6] = e.min;
        out[7] = m[0][0] + m[1][1];
        out[8] = det;
    }

    /// One test alone, for the event trials: the fold test needs only the
    /// tangent, the grazing tests only the extrema, the period-doubling test
    /// only the monodromy.
    fn test(&mut self, k: usize, a: &[f64], lambda: f64, tangent: &[f64]) -> f64 {
        if k == TEST_FOLD {
            return tangent[tangent.len() - 1];
        }
        let (omega, p) = self.resolve(lambda);
        let Ok(x) = SeriesView::new(a) else { return f64::NAN };
        if k == TEST_PD {
            let _ = self.sys.borrow_mut().contact_intervals_into(x, p.backlash, &mut self.intervals);
            return period_doubling_test(
                &floquet_multipliers(&p, omega, self.nu, &self.intervals, self.mono).monodromy,
            );
        }
        grazing_tests(x.extrema(), p.backlash)[k - 2]
    }

    fn resolution(&self, k: usize) -> f64 {
        fold_resolution(k, TEST_FOLD)
    }

    /// All tests on the finer monodromy where `k` is the period-doubling test.
    fn precise_tests(&mut self, k: usize, a: &[f64], lambda: f64, tangent: &[f64], out: &mut [f64]) -> bool {
        let multiplier = k == TEST_PD;
        if multiplier {
            on_precise_monodromy(self, |m| &mut m.mono, |m| m.tests(a, lambda, tangent, out));
        }
        multiplier
    }
}

/// [`BranchMonitor::resolution`] of a monitor whose fold test is `fold`.
pub(crate) fn fold_resolution(k: usize, fold: usize) -> f64 {
    if k == fold {
        VERTICAL_TANGENT
    } else {
        0.0
    }
}

/// `test` of monitor `m` with its monodromy options (`mono`) set to
/// [`MonodromyOptions::precise`] for the call.
pub(crate) fn on_precise_monodromy<M, T>(
    m: &mut M,
    mono: impl Fn(&mut M) -> &mut MonodromyOptions,
    test: impl FnOnce(&mut M) -> T,
) -> T {
    let coarse = *mono(m);
    *mono(m) = coarse.precise();
    let value = test(m);
    *mono(m) = coarse;
    value
}

/// `det M + tr M + 1 = (1 + mu_1)(1 + mu_2)`: zero where a multiplier passes -1.
fn period_doubling_test(m: &[[f64; 2]; 2]) -> f64 {
    m[0][0] * m[1][1] - m[0][1] * m[1][0] + m[0][0] + m[1][1] + 1.0
}

/// The grazing tests in the order of [`GRAZING`]: `x_min - b`, `x_min + b`, `x_max - b`.
fn grazing_tests(e: fourier::Extrema, b: f64) -> [f64; 3] {
    [e.min - b, e.min + b, e.max - b]
}

/// A curve point from a branch point and the monitor's payload (no recomputation).
fn curve_point(params: &GearParams, parameter: Parameter, omega_fixed: f64, bp: &BranchPoint) -> CurvePoint {
    let (omega, p) = resolve_parameter(params, parameter, omega_fixed, bp.lambda);
    let x = SeriesView::new(&bp.a).expect("layout");
    let (x_max, x_min, tr, det) = (bp.tests[5], bp.tests[6], bp.tests[7], bp.tests[8]);
    // eigenvalues depend on trace and determinant only
    let multipliers = crate::floquet::eigenvalues2(&[[tr, -det], [1.0, 0.0]]);
    CurvePoint {
        lambda: bp.lambda,
        omega,
        x_max,
        x_min,
        a0: x.a0(),
        half_peak_to_peak: 0.5 * (x_max - x_min),
        harmonic_amplitudes: (0..=x.harmonics()).map(|n| x.amplitude(n)).collect(),
        stable: multipliers[0].0.hypot(multipliers[0].1) < 1.0,
        multipliers,
        regime: Regime::classify(x_min, p.backlash),
        coeffs: bp.a.clone(),
    }
}

/// Trace the gear response in `parameter` from `from` to `to` (either order),
/// at fixed `omega` unless the parameter is `Omega` itself. The start point is
/// solved from `guess` or from the linear guess.
pub fn trace(
    params: &GearParams,
    parameter: Parameter,
    omega: f64,
    from: f64,
    to: f64,
    guess: Option<&[f64]>,
    opts: &CurveOptions,
) -> Result<Curve, ContinuationError> {
    trace_resumable(params, parameter, omega, from, to, guess, opts, None, |_| {})
}

/// [`trace`] that can be interrupted and continued: `on_point` receives the
/// continuation's progress after every accepted point; passing a saved
/// progress as `progress` continues from it, with the same result as the
/// uninterrupted trace.
pub fn trace_resumable(
    params: &GearParams,
    parameter: Parameter,
    omega: f64,
    from: f64,
    to: f64,
    guess: Option<&[f64]>,
    opts: &CurveOptions,
    progress: Option<BranchProgress>,
    on_point: impl FnMut(&BranchProgress),
) -> Result<Curve, ContinuationError> {
    if !(from.is_finite() && to.is_finite()) || from == to {
        return Err(ContinuationError::Options(format!("range {from} .. {to} is empty or not finite")));
    }
    let mut sys = GearHb::new(params.clone(), opts.harmonics, opts.nu)?;
    sys.set_parameter(parameter, omega);
    let omega_start = if parameter == Parameter::Omega { from } else { omega };
    let mut start_params = params.clone();
    start_params.set(parameter, from);
    let a0 = match guess {
        Some(g) => g.to_vec(),
        None => crate::linear_guess(&start_params, omega_start, opts.harmonics, opts.nu).map_err(|e| match e {
            crate::SolveError::System(s) => ContinuationError::System(s),
            crate::SolveError::Newton(n) => ContinuationError::Start(n),
            other => ContinuationError::Options(other.to_string()),
        })?,
    };
    let mut co = opts.continuation;
    co.lambda_min = from.min(to);
    co.lambda_max = from.max(to);
    co.max_norm = norm_limit(params, parameter, from, to, opts);
    let mut cont = Continuation::new(sys.dim(), co);
    let monitor = GearMonitor::factory(params, parameter, omega, opts, sys.clone());
    let start = match progress {
        Some(p) => RunStart::Resume(p),
        None => RunStart::At { a0: &a0, lambda0: from, direction: (to - from).signum() },
    };
    let branch = cont.run_monitored(&mut sys, &monitor, opts.monitor_threads.unwrap_or(1), start, on_point)?;
    Ok(build_curve(params, parameter, omega, opts, &branch, co.max_norm))
}

fn build_curve(
    params: &GearParams,
    parameter: Parameter,
    omega: f64,
    opts: &CurveOptions,
    branch: &Branch,
    norm_limit: f64,
) -> Curve {
    let points: Vec<CurvePoint> = branch.points.iter().map(|bp| curve_point(params, parameter, omega, bp)).collect();
    let mut events = Vec::new();
    // the spur pair's multipliers are closed form, so a jump of one of its
    // tests is a real change at a corner of the branch (a change of the
    // contact structure): it stays an event
    for ev in &branch.events {
        let bp = &ev.point;
        let cp = curve_point(params, parameter, omega, bp);
        // where a vertical family ends, the branch bends one way from a noise of either sign
        if ev.index == TEST_FOLD && vertical_noise(&branch.points, ev) {
            continue;
        }
        let (kind, detail) = match ev.index {
            TEST_FOLD => {
                // the sign of d lambda/ds before the fold tells which end of the hysteresis it is
                let before = sign_before(&branch.points, &branch.events, ev);
                (EventKind::Fold, if before > 0.0 { "jump_up" } else { "jump_down" }.to_string())
            }
            TEST_PD => (EventKind::PeriodDoubling, "multiplier -1".to_string()),
            k => (EventKind::Grazing, GRAZING[k - 2].to_string()),
        };
        events.push(CurveEvent {
            kind,
            detail,
            lambda: bp.lambda,
            omega: cp.omega,
            x_max: cp.x_max,
            x_min: cp.x_min,
            coeffs: bp.a.clone(),
        });
    }
    Curve { parameter, nu: opts.nu, harmonics: opts.harmonics, points, events, stop: branch.stop, norm_limit }
}

/// Branch switching at a period doubling of an `Omega`-curve of order `nu`: the
/// new branch of order `2 nu` with `2N` harmonics leaves the bifurcation along
/// the critical Floquet vector (multiplier -1). Its time series over two
/// periods (the variational flow from the eigenvector of the monodromy matrix)
/// is projected on the doubled-period basis; the corrector starts a step
/// `delta` along it, in the hyperplane normal to it, so it cannot fall back
/// onto the old branch. The new branch is traced within `[lo, hi]` in `Omega`.
pub fn switch_at_period_doubling(
    params: &GearParams,
    event: &CurveEvent,
    nu: usize,
    lo: f64,
    hi: f64,
    opts: &CurveOptions,
) -> Result<Curve, ContinuationError> {
    if event.kind != EventKind::PeriodDoubling {
        return Err(ContinuationError::Options("branch switching needs a period-doubling event".into()));
    }
    let n1 = (event.coeffs.len() - 1) / 2;
    let omega = event.omega;
    let x1 = SeriesView::new(&event.coeffs).expect("layout");
    let iv = backlash::contact_intervals(x1, params.backlash).map_err(|e| ContinuationError::Options(e.to_string()))?;
    let m = crate::floquet::monodromy(params, omega, nu, &iv, opts.monodromy);
    // eigenvector for the real multiplier nearest -1
    let ev = crate::floquet::eigenvalues2(&m);
    let lam = if (ev[0].0 + 1.0).abs() < (ev[1].0 + 1.0).abs() { ev[0].0 } else { ev[1].0 };
    let e = if (m[0][1]).abs() > (m[1][0]).abs() { [m[0][1], lam - m[0][0]] } else { [lam - m[1][1], m[1][0]] };
    let n2 = 2 * n1;
    let k = 8 * n2 + 16;
    let xs = crate::floquet::variational_samples(params, omega, nu, &iv, e, 2, k, opts.monodromy);
    let dim2 = 2 * n2 + 1;
    let mut q = vec![0.0; dim2 + 1];
    for (j, xj) in xs.iter().enumerate() {
        let tau = fourier::TWO_PI * j as f64 / k as f64;
        q[0] += xj / k as f64;
        for h in 1..=n2 {
            let (sn, cs) = (h as f64 * tau).sin_cos();
            q[h] += 2.0 * xj * cs / k as f64;
            q[n2 + h] += 2.0 * xj * sn / k as f64;
        }
    }
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.iter_mut().for_each(|v| *v /= norm);
    // the old orbit in the doubled-period slow time: harmonic k -> 2k
    let mut y = vec![0.0; dim2 + 1];
    y[0] = event.coeffs[0];
    for h in 1..=n1 {
        y[2 * h] = event.coeffs[h];
        y[n2 + 2 * h] = event.coeffs[n1 + h];
    }
    y[dim2] = omega;
    let amp = (1..=n1).map(|h| x1.amplitude(h)).sum::<f64>().max(1e-3);
    let delta = 0.05 * amp;
    let opts2 = CurveOptions { harmonics: n2, nu: 2 * nu, ..*opts };
    let mut sys = GearHb::new(params.clone(), n2, 2 * nu)?;
    let mut co = opts.continuation;
    co.lambda_min = lo;
    co.lambda_max = hi;
    co.max_norm = norm_limit(params, Parameter::Omega, lo, hi, opts);
    let mut cont = Continuation::new(dim2, co);
    let mut start: Vec<f64> = y.iter().zip(&q).map(|(a, b)| a + delta * b).collect();
    if cont.correct_on(&mut sys, &mut start, &q).is_none() {
        return Err(ContinuationError::NoSwitchedBranch { order: 2 * nu, parameter: "Omega".into(), at: omega });
    }
    let mut sys = SharedSystem(Rc::new(RefCell::new(sys)));
    let mut mon = GearMonitor {
        params: params.clone(),
        parameter: Parameter::Omega,
        omega: f64::NAN,
        nu: 2 * nu,
        mono: opts.monodromy,
        sys: Rc::clone(&sys.0),
        intervals: Vec::new(),
    };
    // leave away from the old branch
    let away: Vec<f64> = start.iter().zip(&y).map(|(a, b)| a - b).collect();
    let branch = cont.run_from(&mut sys, &mut mon, start, &away)?;
    Ok(build_curve(params, Parameter::Omega, f64::NAN, &opts2, &branch, co.max_norm))
}

/// The frequency-response curve over `[from, to]` in `Omega`.
pub fn frequency_response(
    params: &GearParams,
    from: f64,
    to: f64,
    opts: &CurveOptions,
) -> Result<Curve, ContinuationError> {
    trace(params, Parameter::Omega, f64::NAN, from, to, None, opts)
}
