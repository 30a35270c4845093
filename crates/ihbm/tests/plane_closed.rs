//! The plane driver on a boundary known in closed form: a circle in the
//! (Omega, p) plane, `(Omega - Omega_c)^2 + (p - p_c)^2 = R^2`, with one slaved
//! unknown `a = sin(Omega)` in front (the driver's form: unknowns `(a, Omega)`,
//! `p` the continuation parameter). The circle lies inside the rectangle, so the
//! only way for the trace to end well is to recognise that it came back.

use ihbm::continuation::{ContinuationOptions, StopReason};
use ihbm::plane::{trace_through, trace_through_closing};
use ihbm::system::{HbSystem, SystemError};

const OMEGA_C: f64 = 1.2;
const P_C: f64 = 0.4;
const RADIUS: f64 = 0.15;

#[derive(Clone)]
struct Circle;

impl HbSystem for Circle {
    fn dim(&self) -> usize {
        2
    }

    fn evaluate(
        &mut self,
        y: &[f64],
        p: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dr_dl: Option<&mut [f64]>,
    ) -> Result<(), SystemError> {
        let (a, omega) = (y[0], y[1]);
        r[0] = a - omega.sin();
        r[1] = (omega - OMEGA_C).powi(2) + (p - P_C).powi(2) - RADIUS * RADIUS;
        if let Some(j) = jac {
            // column-major: column 0 is d/da, column 1 is d/dOmega
            j.copy_from_slice(&[1.0, 0.0, -omega.cos(), 2.0 * (omega - OMEGA_C)]);
        }
        if let Some(d) = dr_dl {
            d.copy_from_slice(&[0.0, 2.0 * (p - P_C)]);
        }
        Ok(())
    }
}

fn opts() -> ContinuationOptions {
    ContinuationOptions { ds_initial: 0.01, ds_max: 0.02, max_points: 5_000, ..Default::default() }
}

/// Seed on the circle at angle `theta` (from the Omega axis).
fn seed(theta: f64) -> (Vec<f64>, f64) {
    let omega = OMEGA_C + RADIUS * theta.cos();
    (vec![omega.sin(), omega], P_C + RADIUS * theta.sin())
}

#[test]
fn a_circle_stops_as_closed_after_one_loop_on_the_circle() {
    let (y0, p0) = seed(0.7);
    let curve = trace_through(&mut Circle, &y0, p0, (0.0, 1.0), &[], opts()).expect("trace");
    assert_eq!(curve.stops, [StopReason::Closed; 2]);
    let pts = &curve.points;
    // on the circle: the corrector's tolerance, not the chord
    for q in pts {
        let r = ((q.omega - OMEGA_C).powi(2) + (q.p - P_C).powi(2)).sqrt();
        assert!((r - RADIUS).abs() < 1e-9, "radius {r} at {q:?}");
    }
    // one loop: the polar angle, unwrapped along the points, turns by 2 pi once
    let angle = |q: &ihbm::plane::PlanePoint| (q.p - P_C).atan2(q.omega - OMEGA_C);
    let mut turned = 0.0;
    for w in pts.windows(2) {
        let mut d = angle(&w[1]) - angle(&w[0]);
        d -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
        assert!(d.abs() < 0.2, "a jump of {d} rad between neighbours");
        turned += d;
    }
    assert!((turned.abs() - std::f64::consts::TAU).abs() < 1e-9, "turned {turned}");
    // the last traced point (before the start, appended to close the loop) is within a step of the start
    let (first, before) = (pts[0], pts[pts.len() - 2]);
    let gap = (first.p - before.p).hypot(first.omega - before.omega);
    assert!(gap <= opts().ds_max, "the loop stops {gap} short of its start");
    // the circumference over the largest step: no more points than one loop needs
    let needed = (std::f64::consts::TAU * RADIUS / opts().ds_max).ceil() as usize;
    assert!(pts.len() < 3 * needed, "{} points for a loop of {needed} steps", pts.len());
}

#[test]
fn a_station_on_the_circle_is_met_twice() {
    let (y0, p0) = seed(-2.0);
    let curve = trace_through(&mut Circle, &y0, p0, (0.0, 1.0), &[P_C], opts()).expect("trace");
    assert_eq!(curve.stops, [StopReason::Closed; 2]);
    let mut on: Vec<f64> = curve.points.iter().filter(|q| q.station == Some(0)).map(|q| q.omega).collect();
    on.sort_by(f64::total_cmp);
    assert_eq!(on.len(), 2);
    assert!((on[0] - (OMEGA_C - RADIUS)).abs() < 1e-9 && (on[1] - (OMEGA_C + RADIUS)).abs() < 1e-9, "{on:?}");
}

#[test]
fn without_the_closure_test_the_circle_runs_to_the_point_limit() {
    let (y0, p0) = seed(0.7);
    let curve = trace_through_closing(&mut Circle, &y0, p0, (0.0, 1.0), &[], opts(), None).expect("trace");
    assert_eq!(curve.stops, [StopReason::PointLimit; 2]);
}

/// The geared rotor of `configs/geared_rotor.toml` (pinion and gear bearings
/// with clearances, the mesh with backlash), in the generic model's units.
fn geared_rotor() -> gearmodel::Model {
    use gearmodel::{Element, SteHarmonic, StiffnessHarmonic};
    let element = |name: &str, direction: Vec<f64>, stiffness: f64, gap: f64, damping: f64| Element {
        name: name.into(),
        direction,
        stiffness,
        gap,
        damping,
        stiffness_harmonics: vec![],
        ste: vec![],
    };
    let mut mesh = element("mesh", vec![1.0, -1.0, 1.0], 1.0, 1.0, 0.04270831300812524);
    mesh.stiffness_harmonics = vec![StiffnessHarmonic { harmonic: 1, eps: 0.1, phase: 0.0 }];
    mesh.ste = vec![SteHarmonic { harmonic: 1, cos: 0.4, sin: 0.0 }];
    gearmodel::Model {
        mass: vec![vec![1.52, 0.0, 0.0], vec![0.0, 3.04, 0.0], vec![0.0, 0.0, 1.0]],
        damping: vec![],
        stiffness: vec![],
        load: vec![0.0, 0.0, 0.052631578947368425],
        forcing: vec![],
        elements: vec![
            element("bearing_p", vec![1.0, 0.0, 0.0], 0.4, 0.4, 0.04270831300812524),
            element("bearing_g", vec![0.0, 1.0, 0.0], 0.5, 0.4, 0.056944417344167),
            mesh,
        ],
        spur_mu: None,
    }
}

/// The gear bearing's grazing events `u_min = -b` of the rotor's row at `bearing_p.gap = p`.
fn back_grazings(model: &gearmodel::Model, gap: gearmodel::ModelParam, p: f64) -> Vec<ihbm::mdof_frc::ModelCurveEvent> {
    let mut m = model.clone();
    m.set(gap, p);
    let curves = ihbm::map_row::model_row_curves(&m, (0.2, 2.5), &ihbm::frc::CurveOptions::default());
    let back =
        |e: &ihbm::mdof_frc::ModelCurveEvent| e.element.as_deref() == Some("bearing_g") && e.detail == "u_min = -b";
    curves.into_iter().flat_map(|c| c.events).filter(back).collect()
}

/// The rotor map's isola: the gear bearing's back-side grazing curve through
/// row 2 of the map over `bearing_p.gap` 0.05 .. 0.8 closes inside the map.
/// It leaves row 2 at one of that row's two grazing events and comes back
/// through the other (on rows 3 and 4 it crosses a part of the solution set
/// that the rows' curves, traced from the ends of the range, do not reach).
#[test]
fn the_rotor_maps_back_side_grazing_curve_closes_through_the_rows_events() {
    let model = geared_rotor();
    let gap = gearmodel::ModelParam::parse("bearing_p.gap", &model).expect("parameter");
    let rows: Vec<f64> = (0..8).map(|i| 0.05 + 0.75 * i as f64 / 7.0).collect();
    let events = back_grazings(&model, gap, rows[2]);
    let co = ContinuationOptions::default();
    let mut closed = 0;
    for ev in &events {
        let c = ihbm::mdof_plane::trace_model_event_through(&model, gap, rows[2], ev, 1, (0.05, 0.8), &rows, co)
            .expect("trace");
        if c.stops != [StopReason::Closed; 2] {
            continue;
        }
        closed += 1;
        assert!(c.points.len() < 1000, "{} points for one loop", c.points.len());
        // the last traced point (before the appended start) is close to the start in the map plane
        let (first, before) = (c.points[0], c.points[c.points.len() - 2]);
        let short = (first.p - before.p).hypot(first.omega - before.omega);
        eprintln!("rotor loop: {} points, last traced point {short:.2e} from the start", c.points.len());
        assert!(short < 2e-2, "the loop stops {short} short of its start");
        let on_row: Vec<f64> = c.points.iter().filter(|q| q.station == Some(2)).map(|q| q.omega).collect();
        let matched = events.iter().filter(|e| on_row.iter().any(|w| (w - e.point.omega).abs() < 1e-8)).count();
        assert!(matched >= 2, "row 2 events {:?}, loop on row 2 at {on_row:?}", events.iter().map(|e| e.point.omega));
        let without = ContinuationOptions { max_points: 3000, ..co };
        let (mut sys, y) = ihbm::mdof_plane::ModelBoundarySystem::start(&model, gap, rows[2], ev, 1).expect("start");
        let open = trace_through_closing(&mut sys, &y, rows[2], (0.05, 0.8), &rows, without, None).expect("trace");
        assert_eq!(open.stops, [StopReason::PointLimit; 2], "without the closure test");
    }
    assert!(closed >= 1, "none of the {} back-side grazing curves of bearing_g through row 2 closes", events.len());
}
