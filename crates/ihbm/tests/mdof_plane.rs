//! Boundary curves of the generic model in the (Omega, p) plane: the spur pair
//! written as a generic model gives the spur tracer's fold and grazing curves;
//! on a 2-DOF model every row point of a traced curve is a fold or grazing
//! event of the one-parameter curve at that row, and the extended systems'
//! Jacobians match central differences.

mod common;

use gearmodel::{Element, Model, StiffnessHarmonic};
use ihbm::frc::CurveOptions;
use ihbm::mdof_frc::{trace_model, ModelCurve, ModelCurveEvent, ModelEventKind};
use ihbm::mdof_plane::{trace_model_event_through, ModelBoundarySystem};
use ihbm::plane::{trace_event_through, PlaneCurve};
use ihbm::{frequency_response, ContinuationOptions, EventKind, GearParams, HbSystem, ModelParam, Parameter};

fn stations(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64).collect()
}

fn station_points(c: &PlaneCurve) -> Vec<(usize, f64)> {
    c.points.iter().filter_map(|q| q.station.map(|s| (s, q.omega))).collect()
}

#[test]
fn spur_pair_as_a_generic_model_has_the_spur_boundary_curves() {
    let p = GearParams::baseline();
    let opts = CurveOptions::default();
    let within = (0.15, 0.26);
    let rows = stations(within.0, within.1, 12);
    let spur = frequency_response(&p, 0.6, 1.2, &opts).unwrap();
    let model = p.to_model();
    let generic = trace_model(&model, ModelParam::Omega, f64::NAN, 0.6, 1.2, None, &opts).unwrap();
    let mu = ModelParam::parse("mu", &model).unwrap();
    let mut compared = [0usize; 2];
    for ev in spur.events.iter().filter(|e| e.kind != EventKind::PeriodDoubling) {
        let gev = generic
            .events
            .iter()
            .find(|g| (g.point.omega - ev.omega).abs() < 1e-9 && g.detail == ev.detail.replace('x', "u"))
            .or_else(|| generic.events.iter().find(|g| (g.point.omega - ev.omega).abs() < 1e-9))
            .unwrap_or_else(|| panic!("no generic event at {} {}", ev.omega, ev.detail));
        let a =
            trace_event_through(&p, Parameter::Mu, p.mu, ev, 1, within, &rows, ContinuationOptions::default()).unwrap();
        let b =
            trace_model_event_through(&model, mu, p.mu, gev, 1, within, &rows, ContinuationOptions::default()).unwrap();
        let (sa, sb) = (station_points(&a), station_points(&b));
        assert!(sa.len() >= 3, "{}: the spur curve crosses rows", ev.detail);
        for (s, w) in &sa {
            let Some((_, wb)) = sb.iter().find(|(t, _)| t == s) else { continue };
            assert!((w - wb).abs() < 1e-9, "{} row {s}: spur {w}, generic {wb}", ev.detail);
            compared[usize::from(ev.kind == EventKind::Grazing)] += 1;
        }
        assert!(sb.len() + 1 >= sa.len(), "{}: generic curve crosses {} rows of {}", ev.detail, sb.len(), sa.len());
    }
    assert!(compared[0] >= 6 && compared[1] >= 6, "fold and grazing row points compared: {compared:?}");
}

/// Two meshes on an idler-type pair (modes 1 and sqrt 3) with a constant load.
fn two_dof(gap: f64) -> Model {
    let mesh = |name: &str, w: Vec<f64>, ph: f64| Element {
        name: name.into(),
        direction: w,
        stiffness: 1.0,
        gap,
        damping: 0.04,
        stiffness_harmonics: vec![StiffnessHarmonic { harmonic: 1, eps: 0.1, phase: ph }],
        ste: vec![],
    };
    Model {
        mass: vec![vec![2.0 / 3.0, 1.0 / 3.0], vec![1.0 / 3.0, 2.0 / 3.0]],
        damping: vec![],
        stiffness: vec![],
        load: vec![0.5, 0.4],
        forcing: vec![],
        elements: vec![mesh("mesh1", vec![1.0, 0.0], 0.0), mesh("mesh2", vec![0.0, 1.0], 1.0)],
        spur_mu: None,
    }
}

const RANGE: (f64, f64) = (0.5, 1.4);

fn row_curve(model: &Model, p: ModelParam, value: f64) -> ModelCurve {
    let mut m = model.clone();
    m.set(p, value);
    let opts = CurveOptions { harmonics: 9, ..Default::default() };
    trace_model(&m, ModelParam::Omega, f64::NAN, RANGE.0, RANGE.1, None, &opts).unwrap()
}

fn same_boundary(a: &ModelCurveEvent, b: &ModelCurveEvent) -> bool {
    a.kind == b.kind && (a.kind == ModelEventKind::Fold || (a.element == b.element && a.detail == b.detail))
}

/// Every row point of the boundary curve through each fold and grazing event
/// of the row at `p0` is an event of the same boundary on that row's curve.
fn curves_meet_row_events(parameter: &str, p0: f64, within: (f64, f64)) -> usize {
    let model = two_dof(1.0);
    let par = ModelParam::parse(parameter, &model).unwrap();
    let rows = stations(within.0, within.1, 5);
    let c0 = row_curve(&model, par, p0);
    let mut checked = 0;
    let seeds: Vec<&ModelCurveEvent> =
        c0.events.iter().filter(|e| matches!(e.kind, ModelEventKind::Fold | ModelEventKind::Grazing)).collect();
    assert!(seeds.len() >= 2, "row at {parameter} = {p0} has boundary events: {:?}", c0.events.len());
    for ev in seeds {
        let Ok(c) = trace_model_event_through(&model, par, p0, ev, 1, within, &rows, ContinuationOptions::default())
        else {
            continue;
        };
        for (s, w) in station_points(&c) {
            let row = row_curve(&model, par, rows[s]);
            let nearest = row
                .events
                .iter()
                .filter(|e| same_boundary(e, ev))
                .map(|e| (e.point.omega - w).abs())
                .fold(f64::INFINITY, f64::min);
            if !(RANGE.0 + 1e-3..RANGE.1 - 1e-3).contains(&w) {
                continue;
            }
            assert!(
                nearest < 1e-6,
                "{:?} {:?} {}: {parameter} = {} curve Omega {w}, off by {nearest}",
                ev.kind,
                ev.element,
                ev.detail,
                rows[s]
            );
            checked += 1;
        }
    }
    checked
}

#[test]
fn two_dof_grazing_and_fold_curves_in_the_gap_meet_the_row_events() {
    let checked = curves_meet_row_events("mesh1.gap", 1.0, (0.9, 1.1));
    assert!(checked >= 6, "row points checked: {checked}");
}

#[test]
fn two_dof_curves_in_the_load_meet_the_row_events() {
    let checked = curves_meet_row_events("load[1]", 0.4, (0.35, 0.45));
    assert!(checked >= 6, "row points checked: {checked}");
}

#[test]
fn extended_systems_have_the_jacobians_of_central_differences() {
    let model = two_dof(1.0);
    for (name, p0) in [("mesh1.gap", 1.0), ("load[1]", 0.4), ("mesh2.damping", 0.04)] {
        let par = ModelParam::parse(name, &model).unwrap();
        let c = row_curve(&model, par, p0);
        let mut kinds = [false; 2];
        for ev in c.events.iter().filter(|e| matches!(e.kind, ModelEventKind::Fold | ModelEventKind::Grazing)) {
            let k = usize::from(ev.kind == ModelEventKind::Grazing);
            if kinds[k] {
                continue;
            }
            kinds[k] = true;
            let (mut sys, mut y) = ModelBoundarySystem::start(&model, par, p0, ev, 1).unwrap();
            // off the event: at grazing the residual is not differentiable, at a fold g is
            y[0] += 0.01;
            let m = y.len();
            y[m - 1] += 0.003;
            if let ModelBoundarySystem::Grazing(_) = sys {
                y[m - 2] += 0.2;
            }
            let mut r = vec![0.0; m];
            sys.evaluate(&y, p0, &mut r, None, None).unwrap();
            common::assert_derivatives_match_differences(&mut sys, &y, p0, 1e-6, 1e-5);
        }
        assert_eq!(kinds, [true, true], "{name}: the row has a fold and a grazing event");
    }
}
