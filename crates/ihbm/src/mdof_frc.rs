//! Frequency-response curves and parameter studies of the generic model.
//!
//! Pseudo-arclength continuation ([`crate::continuation`]) of [`ModelHb`] in
//! `omega` or any addressable [`ModelParam`], with at every point each
//! element's extrema and regime and all `2n` Floquet multipliers, and located
//! events from the sign changes of these test functions:
//!
//! | test function | event |
//! |---|---|
//! | `dlambda/ds` | fold (a real multiplier through +1) |
//! | `det(Phi + I)` | period doubling (a real multiplier through -1) |
//! | `prod_{i<j} (mu_i mu_j - 1)` | Neimark-Sacker (a complex pair through the unit circle: a torus) |
//! | `u_min - b`, `u_min + b`, `u_max - b`, `u_max + b` per gap element | grazing of that element |
//!
//! The Neimark-Sacker function (the determinant of the bialternate product
//! `Phi (.) Phi - I`) also vanishes at a neutral saddle (two real multipliers
//! with product one); a located zero is kept as Neimark-Sacker only when a
//! complex pair lies on the unit circle there.

use crate::continuation::{
    sign_before, Branch, BranchMonitor, BranchPoint, Continuation, ContinuationError, LocatedEvent, StopReason,
};
use crate::frc::{fold_resolution, on_precise_monodromy, vertical_noise, CurveOptions};
use crate::mdof::{ElementRegime, ModelHb};
use crate::mdof_floquet::{determinant, FloquetWorkspace};
use crate::pipeline::RunStart;
use crate::system::{HbSystem, SharedSystem};
use gearmodel::{Model, ModelParam};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::rc::Rc;

/// Kind of a located event on a curve of the generic model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelEventKind {
    Fold,
    PeriodDoubling,
    NeimarkSacker,
    Grazing,
}

impl ModelEventKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            ModelEventKind::Fold => "fold",
            ModelEventKind::PeriodDoubling => "period_doubling",
            ModelEventKind::NeimarkSacker => "neimark_sacker",
            ModelEventKind::Grazing => "grazing",
        }
    }
}

/// One element at one curve point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElementPoint {
    pub name: String,
    pub u_max: f64,
    pub u_min: f64,
    pub regime: ElementRegime,
}

/// One point of a curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCurvePoint {
    pub lambda: f64,
    pub omega: f64,
    pub stable: bool,
    /// All `2n` multipliers, largest modulus first.
    pub multipliers: Vec<(f64, f64)>,
    pub elements: Vec<ElementPoint>,
    pub coeffs: Vec<f64>,
}

/// One located event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCurveEvent {
    pub kind: ModelEventKind,
    /// The element that grazes (`None` for the other kinds).
    pub element: Option<String>,
    /// e.g. `u_min = -b`, `jump_up`, `multiplier -1`, `complex pair |mu| = 1 at angle 0.83`.
    pub detail: String,
    pub point: ModelCurvePoint,
}

/// A traced curve of the generic model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCurve {
    pub parameter: String,
    pub nu: usize,
    pub harmonics: usize,
    pub points: Vec<ModelCurvePoint>,
    pub events: Vec<ModelCurveEvent>,
    pub stop: StopReason,
    /// Where a multiplier test (period doubling, Neimark-Sacker) changes sign
    /// by a jump instead of passing through zero (docs/theory.md 4.1.4): no
    /// multiplier passes -1 or the unit circle there, so these are not events.
    /// Such jumps arise where the refined multipliers give way to the series'
    /// (the refinement fails; the two differ most next to folds) and at
    /// corners of the branch. Jumps of the fold and grazing tests stay events
    /// (a turning point or a contact change at a corner).
    #[serde(default)]
    pub test_jumps: Vec<ModelTestJump>,
}

/// A jump of a test function across zero ([`ModelCurve::test_jumps`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelTestJump {
    /// `PeriodDoubling` or `NeimarkSacker`: the test that jumps.
    pub kind: ModelEventKind,
    pub omega: f64,
    /// The continuation parameter's value there.
    pub lambda: f64,
}

const TEST_FOLD: usize = 0;
const TEST_PD: usize = 1;
const TEST_NS: usize = 2;
const GRAZING: [&str; 4] = ["u_min = b", "u_min = -b", "u_max = b", "u_max = -b"];

/// Test functions of a branch of the generic model; the payload holds the
/// multipliers and the element extrema so curve points need no recomputation.
pub(crate) struct ModelMonitor {
    /// The continuation's system ([`SharedSystem`]).
    sys: Rc<RefCell<ModelHb>>,
    gaps: Vec<usize>,
    mono: crate::MonodromyOptions,
    /// Multipliers on refined switching times (`mdof_refine`) where the refinement succeeds.
    refine: bool,
    /// The last successful refinement's correction (an accepted point's, an
    /// event trial's or a pair probe's, or a polishing step's on the precise
    /// monodromy): the next one starts from it, so the refined multipliers
    /// depend on the order of the refinements to Newton's tolerance (module
    /// docs of `mdof_refine`).
    warm: Option<crate::mdof_refine::Correction>,
    /// The series' multipliers' model parts and buffers, shared by the points.
    floquet: FloquetWorkspace,
}

impl ModelMonitor {
    /// The monitor of a branch traced on `sys` (the same system evaluates the
    /// test functions). Watched for grazing: the elements with a gap, and the
    /// element whose gap is continued (from a gap of 0, it opens on the way).
    pub(crate) fn new(sys: &Rc<RefCell<ModelHb>>, mono: crate::MonodromyOptions, refine: bool) -> Self {
        let gaps = {
            let s = sys.borrow();
            let model = s.model();
            let continued = |e: usize| match s.parameter() {
                ModelParam::Element { element, field: gearmodel::ElementField::Gap } => element == e,
                ModelParam::Spur(gearmodel::SpurAlias::Backlash) => e == 0,
                _ => false,
            };
            (0..model.elements.len()).filter(|&e| model.elements[e].has_gap() || continued(e)).collect()
        };
        ModelMonitor { sys: Rc::clone(sys), gaps, mono, refine, warm: None, floquet: FloquetWorkspace::default() }
    }

    fn tests_len(&self) -> usize {
        3 + 4 * self.gaps.len()
    }

    /// The curve of a traced branch: points and classified events from the payloads.
    pub(crate) fn curve(&self, branch: &crate::continuation::Branch, parameter: String) -> ModelCurve {
        // each point's regimes against its own gaps (the system holds the last evaluation's parameter)
        let mut at = self.sys.borrow().model().clone();
        let points = branch.points.iter().map(|bp| self.curve_point(bp, &mut at)).collect();
        // a fold or grazing test that jumps across zero (at a corner of the
        // branch) still marks a turning point or a contact change
        let (jumps, located): (Vec<_>, Vec<_>) =
            branch.events.iter().partition(|ev| ev.jump && matches!(ev.index, TEST_PD | TEST_NS));
        let events = located.iter().filter_map(|ev| classify_event(self, branch, ev, &mut at)).collect();
        let test_jumps = jumps.into_iter().map(|ev| self.test_jump(ev, &mut at)).collect();
        let (nu, harmonics) = (self.sys.borrow().nu(), self.sys.borrow().harmonics());
        ModelCurve { parameter, nu, harmonics, points, events, stop: branch.stop, test_jumps }
    }

    /// A multiplier test's jump (`TEST_PD` or `TEST_NS`).
    fn test_jump(&self, ev: &LocatedEvent, at: &mut Model) -> ModelTestJump {
        let cp = self.curve_point(&ev.point, at);
        let kind = if ev.index == TEST_PD { ModelEventKind::PeriodDoubling } else { ModelEventKind::NeimarkSacker };
        ModelTestJump { kind, omega: cp.omega, lambda: ev.point.lambda }
    }
}

/// `prod_{i<j} (mu_i mu_j - 1)`, real for a real matrix (complex arithmetic, real part).
pub fn neimark_sacker_test(mult: &[(f64, f64)]) -> f64 {
    let mut p = (1.0, 0.0);
    for i in 0..mult.len() {
        for j in i + 1..mult.len() {
            let (a, b) = (mult[i], mult[j]);
            let q = (a.0 * b.0 - a.1 * b.1 - 1.0, a.0 * b.1 + a.1 * b.0);
            p = (p.0 * q.0 - p.1 * q.1, p.0 * q.1 + p.1 * q.0);
        }
    }
    p.0
}

impl BranchMonitor for ModelMonitor {
    fn count(&self) -> usize {
        self.tests_len()
    }

    fn payload(&self) -> usize {
        let sys = self.sys.borrow();
        4 * sys.dof() + 2 * sys.model().elements.len()
    }

    fn tests(&mut self, a: &[f64], lambda: f64, tangent: &[f64], out: &mut [f64]) {
        let t = self.tests_len();
        out.iter_mut().for_each(|v| *v = f64::NAN);
        out[TEST_FOLD] = tangent[tangent.len() - 1];
        let mut sys = self.sys.borrow_mut();
        if sys.contacts_at(a, lambda).is_err() {
            return;
        }
        let sys = &*sys;
        let omega = if sys.parameter() == ModelParam::Omega { lambda } else { sys.omega };
        let ex: Vec<(f64, f64)> = (0..sys.model().elements.len()).map(|e| element_extrema(sys, e)).collect();
        let states = sys.element_states();
        let ivs: Vec<&[backlash::ContactInterval]> = states.iter().map(|s| s.intervals.as_slice()).collect();
        // refined multipliers where asked and possible, else the series' (computed only then)
        let refined = self.refine.then(|| {
            let orbit = crate::mdof_refine::Orbit { omega, nu: sys.nu(), harmonics: sys.harmonics(), coeffs: a };
            crate::mdof_refine::refine_orbit_from(sys.model(), &orbit, &ivs, self.mono, self.warm.as_ref()).ok()
        });
        let fl = match refined.flatten() {
            Some((r, correction)) => {
                self.warm = Some(correction);
                r.floquet
            }
            None => match self.floquet.floquet_multipliers(
                sys.model(),
                sys.model_version(),
                omega,
                sys.nu(),
                &ivs,
                self.mono,
            ) {
                Ok(fl) => fl,
                Err(_) => return,
            },
        };
        let d = fl.multipliers.len();
        let mut plus = fl.monodromy.clone();
        for i in 0..d {
            plus[i * d + i] += 1.0;
        }
        out[TEST_PD] = determinant(&plus, d);
        out[TEST_NS] = neimark_sacker_test(&fl.multipliers);
        for (g, &e) in self.gaps.iter().enumerate() {
            let b = sys.model().elements[e].gap;
            let (mx, mn) = ex[e];
            out[3 + 4 * g..3 + 4 * g + 4].copy_from_slice(&[mn - b, mn + b, mx - b, mx + b]);
        }
        for (k, m) in fl.multipliers.iter().enumerate() {
            out[t + 2 * k] = m.0;
            out[t + 2 * k + 1] = m.1;
        }
        for (k, (mx, mn)) in ex.iter().enumerate() {
            out[t + 2 * d + 2 * k] = *mx;
            out[t + 2 * d + 2 * k + 1] = *mn;
        }
    }

    /// The fold test is the tangent's last entry and a grazing test needs one
    /// element's extrema: neither needs the monodromy.
    fn test(&mut self, k: usize, a: &[f64], lambda: f64, tangent: &[f64]) -> f64 {
        if k == TEST_FOLD {
            return tangent[tangent.len() - 1];
        }
        if k <= TEST_NS {
            let mut out = vec![0.0; self.count() + self.payload()];
            self.tests(a, lambda, tangent, &mut out);
            return out[k];
        }
        let mut sys = self.sys.borrow_mut();
        if sys.contacts_at(a, lambda).is_err() {
            return f64::NAN;
        }
        let (g, side) = ((k - 3) / 4, (k - 3) % 4);
        let e = self.gaps[g];
        let b = sys.model().elements[e].gap;
        let (mx, mn) = element_extrema(&sys, e);
        [mn - b, mn + b, mx - b, mx + b][side]
    }

    fn resolution(&self, k: usize) -> f64 {
        fold_resolution(k, TEST_FOLD)
    }

    /// All tests on the finer monodromy where `k` is a multiplier test.
    fn precise_tests(&mut self, k: usize, a: &[f64], lambda: f64, tangent: &[f64], out: &mut [f64]) -> bool {
        let multiplier = k == TEST_PD || k == TEST_NS;
        if multiplier {
            on_precise_monodromy(self, |m| &mut m.mono, |m| m.tests(a, lambda, tangent, out));
        }
        multiplier
    }
}

/// `(u_max, u_min)` of element `e` at the last evaluation of `sys`.
fn element_extrema(sys: &ModelHb, e: usize) -> (f64, f64) {
    fourier::SeriesView::new(&sys.element_states()[e].deflection).map_or((f64::NAN, f64::NAN), |u| {
        let x = u.extrema();
        (x.max, x.min)
    })
}

impl ModelMonitor {
    /// The curve point of `bp`, its regimes classified on `at` (a scratch
    /// copy of the model, set to the point's parameter value).
    fn curve_point(&self, bp: &BranchPoint, at: &mut Model) -> ModelCurvePoint {
        let t = self.tests_len();
        let sys = self.sys.borrow();
        let d = 2 * sys.dof();
        if sys.parameter() != ModelParam::Omega {
            at.set(sys.parameter(), bp.lambda);
        }
        let model = &*at;
        let multipliers: Vec<(f64, f64)> = (0..d).map(|k| (bp.tests[t + 2 * k], bp.tests[t + 2 * k + 1])).collect();
        let elements = model
            .elements
            .iter()
            .enumerate()
            .map(|(k, e)| {
                let (u_max, u_min) = (bp.tests[t + 2 * d + 2 * k], bp.tests[t + 2 * d + 2 * k + 1]);
                ElementPoint {
                    name: e.name.clone(),
                    u_max,
                    u_min,
                    regime: ElementRegime::classify(u_max, u_min, e.gap),
                }
            })
            .collect();
        let rho = multipliers.first().map_or(f64::NAN, |m| m.0.hypot(m.1));
        let omega = if sys.parameter() == ModelParam::Omega { bp.lambda } else { sys.omega };
        ModelCurvePoint { lambda: bp.lambda, omega, stable: rho < 1.0, multipliers, elements, coeffs: bp.a.clone() }
    }
}

/// Largest coefficient size before a branch counts as running off to infinity:
/// tens of times the model's own scale (gaps, static deflection under the load).
pub(crate) fn amplitude_limit(model: &Model) -> f64 {
    let gaps: f64 = model.elements.iter().map(|e| e.gap).fold(0.0, f64::max);
    let load: f64 = model.load.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let k: f64 = model.elements.iter().map(|e| e.stiffness).fold(f64::INFINITY, f64::min).max(1e-12);
    20.0 * (gaps + load / k.min(1.0) + 1.0)
}

/// Trace `model` in `parameter` from `from` to `to` (fixed `omega` unless the
/// parameter is `omega`), starting from `guess` or the linear guess.
pub fn trace_model(
    model: &Model,
    parameter: ModelParam,
    omega: f64,
    from: f64,
    to: f64,
    guess: Option<&[f64]>,
    opts: &CurveOptions,
) -> Result<ModelCurve, ContinuationError> {
    trace_model_observed(model, parameter, omega, from, to, guess, opts, |_| {})
}

/// [`trace_model`], passing the continuation's progress after every accepted
/// point to `on_point` (to report progress, or to stop a long curve: a
/// callback that unwinds ends the trace). With a no-op callback the curve is
/// [`trace_model`]'s, bit for bit.
pub fn trace_model_observed(
    model: &Model,
    parameter: ModelParam,
    omega: f64,
    from: f64,
    to: f64,
    guess: Option<&[f64]>,
    opts: &CurveOptions,
    on_point: impl FnMut(&crate::continuation::BranchProgress),
) -> Result<ModelCurve, ContinuationError> {
    if !(from.is_finite() && to.is_finite()) || from == to {
        return Err(ContinuationError::Options(format!("range {from} .. {to} is empty or not finite")));
    }
    let mut sys = ModelHb::new(model.clone(), opts.harmonics, opts.nu)?;
    sys.set_parameter(parameter, omega);
    let a0 = match guess {
        Some(g) => g.to_vec(),
        None => {
            let mut start = model.clone();
            start.set(parameter, from);
            let omega_start = if parameter == ModelParam::Omega { from } else { omega };
            ModelHb::new(start, opts.harmonics, opts.nu)?.linear_guess(omega_start).map_err(|e| match e {
                crate::SolveError::System(s) => ContinuationError::System(s),
                crate::SolveError::Newton(n) => ContinuationError::Start(n),
                other => ContinuationError::Options(other.to_string()),
            })?
        }
    };
    let mut co = opts.continuation;
    co.lambda_min = from.min(to);
    co.lambda_max = from.max(to);
    co.max_norm = co.max_norm.min(opts.amplitude_limit.unwrap_or_else(|| amplitude_limit(model)));
    let mut cont = Continuation::new(sys.dim(), co);
    let (mono, refine) = (opts.monodromy, opts.refine_switching);
    let fresh = sys.clone();
    let build = move || {
        let sys = SharedSystem(Rc::new(RefCell::new(fresh.clone())));
        let mon = ModelMonitor::new(&sys.0, mono, refine);
        (sys, mon)
    };
    let threads = opts.monitor_threads.unwrap_or(if refine { 2 } else { 1 });
    let start = RunStart::At { a0: &a0, lambda0: from, direction: (to - from).signum() };
    let branch = cont.run_monitored(&mut sys, &build, threads, start, on_point)?;
    // read with a monitor as the run's were built (its layout of tests follows the gaps at the start)
    Ok(build().1.curve(&branch, parameter.name(model)))
}

fn classify_event(mon: &ModelMonitor, branch: &Branch, ev: &LocatedEvent, at: &mut Model) -> Option<ModelCurveEvent> {
    let cp = mon.curve_point(&ev.point, at);
    let (kind, element, detail) = match ev.index {
        TEST_FOLD => {
            if vertical_noise(&branch.points, ev) {
                return None;
            }
            let before = sign_before(&branch.points, &branch.events, ev);
            (ModelEventKind::Fold, None, if before > 0.0 { "jump_up" } else { "jump_down" }.to_string())
        }
        TEST_PD => (ModelEventKind::PeriodDoubling, None, "multiplier -1".to_string()),
        TEST_NS => {
            let pair = cp.multipliers.iter().find(|m| m.1 > 1e-6 && (m.0.hypot(m.1) - 1.0).abs() < 1e-5)?;
            let angle = pair.1.atan2(pair.0);
            (ModelEventKind::NeimarkSacker, None, format!("complex pair |mu| = 1 at angle {angle:.6}"))
        }
        k => {
            let g = (k - 3) / 4;
            let e = mon.gaps[g];
            let name = mon.sys.borrow().model().elements[e].name.clone();
            (ModelEventKind::Grazing, Some(name), GRAZING[(k - 3) % 4].to_string())
        }
    };
    Some(ModelCurveEvent { kind, element, detail, point: cp })
}

#[cfg(test)]
mod observed_tests {
    use super::*;

    /// `trace_model` is `trace_model_observed` with a no-op callback; the
    /// callback sees the accepted points, in order.
    #[test]
    fn observed_trace_equals_trace_and_reports_every_point() {
        let model = gearmodel::GearParams::baseline().to_model();
        let opts = CurveOptions { harmonics: 7, ..Default::default() };
        let plain = trace_model(&model, ModelParam::Omega, f64::NAN, 0.6, 1.4, None, &opts).unwrap();
        let mut seen = Vec::new();
        let observed = trace_model_observed(&model, ModelParam::Omega, f64::NAN, 0.6, 1.4, None, &opts, |p| {
            seen.push(p.points.len())
        })
        .unwrap();
        assert_eq!(plain, observed);
        assert!(plain.points.len() > 10);
        // every accepted point but the start and the closing end point
        assert!(seen.len() + 2 >= plain.points.len(), "{} calls for {} points", seen.len(), plain.points.len());
        assert!(seen.windows(2).all(|w| w[1] == w[0] + 1));
        assert!(seen.last().is_some_and(|&n| n <= plain.points.len()));
    }
}
