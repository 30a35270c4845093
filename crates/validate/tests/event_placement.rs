//! The events of the idler config's refined curve do not depend on where the
//! continuation puts its points: the curve traced with the largest step at
//! 0.1 (the default) and at 0.05 locates the same events to 1e-8 in Omega.
//! Its fold cluster at Omega = 0.3405, where the refinement of the
//! multipliers fails at some points and the series' stand in, makes the
//! multiplier tests jump there: those jumps are reported apart, never as
//! period doublings (which, located on a jump, moved with the placement by
//! 1.4e-7 before jumps were told apart).

use gearmodel::ModelParam;
use ihbm::mdof_frc::{trace_model, ModelCurve, ModelEventKind};
use ihbm::CurveOptions;
use std::path::PathBuf;

fn idler_curve(ds_max: f64) -> ModelCurve {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/idler.toml");
    let v = validate::config::Config::load(&path).expect("shipped config");
    let g = v.generic.expect("a multi-DOF model");
    let mut opts =
        CurveOptions { harmonics: v.solve.harmonics, nu: v.solve.nu, refine_switching: true, ..Default::default() };
    opts.continuation.ds_max = ds_max;
    trace_model(&g.model, ModelParam::Omega, f64::NAN, 0.2, 2.5, None, &opts).expect("idler curve")
}

#[test]
fn idler_events_do_not_depend_on_the_point_placement() {
    let (coarse, fine) = (idler_curve(0.1), idler_curve(0.05));
    assert!(fine.points.len() > coarse.points.len() + 200, "{} vs {} points", fine.points.len(), coarse.points.len());
    assert!(coarse.events.len() > 50, "{} events", coarse.events.len());
    assert_eq!(coarse.events.len(), fine.events.len());
    for e in &coarse.events {
        let nearest = fine
            .events
            .iter()
            .filter(|f| f.kind == e.kind && f.element == e.element)
            .map(|f| (f.point.omega - e.point.omega).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 1e-8,
            "{:?} {:?} at {}: nearest at the finer placement {nearest:e} away",
            e.kind,
            e.element,
            e.point.omega
        );
    }
    for c in [&coarse, &fine] {
        let cluster = |j: &&ihbm::mdof_frc::ModelTestJump| (j.omega - 0.3405).abs() < 1e-3;
        assert!(
            c.test_jumps.iter().filter(cluster).any(|j| j.kind == ModelEventKind::PeriodDoubling),
            "{:?}",
            c.test_jumps
        );
    }
}
