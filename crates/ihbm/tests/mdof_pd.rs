//! Branch switching at a period doubling of the generic model: the spur pair
//! written as a generic model gives the spur path's period-2 branch (orbits,
//! stability and events), and the start of the switch leaves along the
//! critical Floquet vector.

use ihbm::frc::CurveOptions;
use ihbm::mdof_frc::{trace_model, ModelCurve, ModelEventKind};
use ihbm::mdof_pd::{period_doubling_start, switch_model_at_period_doubling};
use ihbm::{switch_at_period_doubling, trace, Curve, EventKind, GearParams, ModelParam, Parameter};

fn spur_and_generic_period2(p: &GearParams, opts: &CurveOptions, lo: f64, hi: f64) -> (Curve, ModelCurve) {
    let model = p.to_model();
    let old = trace(p, Parameter::Omega, f64::NAN, lo, hi, None, opts).unwrap();
    let new = trace_model(&model, ModelParam::Omega, f64::NAN, lo, hi, None, opts).unwrap();
    let pd_old = old.events.iter().find(|e| e.kind == EventKind::PeriodDoubling).expect("a period doubling");
    let pd_new = new.events.iter().find(|e| e.kind == ModelEventKind::PeriodDoubling).expect("a period doubling");
    assert!((pd_old.omega - pd_new.point.omega).abs() < 1e-9);
    let b_old = switch_at_period_doubling(p, pd_old, 1, lo, hi, opts).unwrap();
    let b_new = switch_model_at_period_doubling(&model, ModelParam::Omega, f64::NAN, pd_new, 1, lo, hi, opts).unwrap();
    (b_old, b_new)
}

/// The period-2 orbit shifted by one forcing period: the odd harmonics of the
/// doubled slow time change sign (the same orbit, started half a period later).
fn shifted(a: &[f64]) -> Vec<f64> {
    let n = (a.len() - 1) / 2;
    let mut s = a.to_vec();
    for k in (1..=n).filter(|k| k % 2 == 1) {
        s[k] = -s[k];
        s[n + k] = -s[n + k];
    }
    s
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn spur_pair_period2_branch_through_the_generic_path_equals_the_spur_path() {
    let p = GearParams::baseline();
    let opts = CurveOptions::default();
    let (old, new) = spur_and_generic_period2(&p, &opts, 0.2, 2.0);
    assert_eq!((new.nu, new.harmonics), (2, 22));
    assert_eq!(old.points.len(), new.points.len(), "same steps");
    assert!(old.points.len() > 20, "a traced branch: {} points", old.points.len());
    // both starts are the same orbit; the sign of the eigenvector may pick its copy shifted by T
    let flip = max_diff(&old.points[0].coeffs, &new.points[0].coeffs) > 1e-6;
    let mut worst: f64 = 0.0;
    for (a, b) in old.points.iter().zip(&new.points) {
        let want = if flip { shifted(&a.coeffs) } else { a.coeffs.clone() };
        worst = worst.max(max_diff(&want, &b.coeffs));
        assert!((a.lambda - b.lambda).abs() < 1e-9, "{} vs {}", a.lambda, b.lambda);
        assert_eq!(a.stable, b.stable, "stability at {}", a.lambda);
        assert!((a.x_max - b.elements[0].u_max).abs() < 1e-9 && (a.x_min - b.elements[0].u_min).abs() < 1e-9);
        // the 2 multipliers of the spur pair among the generic ones (over the doubled period)
        for (m, g) in a.multipliers.iter().zip(&b.multipliers) {
            assert!((m.0.hypot(m.1) - g.0.hypot(g.1)).abs() < 1e-8, "{:?} vs {:?}", a.multipliers, b.multipliers);
        }
    }
    assert!(worst < 1e-10, "coefficients differ by {worst:e}");
    assert_eq!(old.events.len(), new.events.len(), "{:?}\n{:?}", old.events, new.events);
    for (a, b) in old.events.iter().zip(&new.events) {
        assert_eq!(a.kind.to_string_kind(), b.kind.as_str());
        assert_eq!(a.detail.replace('x', "u"), b.detail);
        assert!((a.omega - b.point.omega).abs() < 1e-9, "{:?} at {} vs {}", a.kind, a.omega, b.point.omega);
    }
    println!(
        "period-2 branch: {} points, {} events, coefficients within {worst:.1e} (shifted copy: {flip})",
        new.points.len(),
        new.events.len()
    );
}

/// The start direction is the critical Floquet vector over two periods: it
/// changes sign after one period, so in the doubled slow time only odd
/// harmonics remain, up to the distance of the located multiplier from -1
/// (an eigenvector of the multiplier +1 would give even ones).
#[test]
fn start_direction_has_only_odd_harmonics_of_the_doubled_period() {
    for (label, model) in [("spur", GearParams::baseline().to_model()), ("idler", idler())] {
        // a fine Magnus step: the sampled flow (its pieces also end at the sample
        // times) and the monodromy then agree to far below the bound
        let opts = CurveOptions { monodromy: ihbm::MonodromyOptions { max_step: 0.004 }, ..Default::default() };
        let c = trace_model(&model, ModelParam::Omega, f64::NAN, 0.5, 2.0, None, &opts).unwrap();
        let pds: Vec<_> = c.events.iter().filter(|e| e.kind == ModelEventKind::PeriodDoubling).collect();
        assert!(!pds.is_empty(), "{label}: a period doubling");
        for pd in pds {
            let s = period_doubling_start(&model, ModelParam::Omega, f64::NAN, pd, 1, &opts).unwrap();
            assert!((s.multiplier + 1.0).abs() < 1e-6, "{label}: multiplier {}", s.multiplier);
            let n2 = 2 * opts.harmonics;
            let d2 = 2 * n2 + 1;
            let (mut even, mut odd) = (0.0f64, 0.0f64);
            for coord in s.direction[..model.dof() * d2].chunks_exact(d2) {
                even = even.max(coord[0].abs());
                for k in 1..=n2 {
                    let v = coord[k].abs().max(coord[n2 + k].abs());
                    if k % 2 == 0 {
                        even = even.max(v);
                    } else {
                        odd = odd.max(v);
                    }
                }
            }
            // y(t + T) = lambda y(t) with lambda = -1 + delta at the located point: even parts of order delta
            let delta = (s.multiplier + 1.0).abs() + 1e-10;
            println!("{label} at {:.6}: even/odd {:.1e}, |1 + lambda| {delta:.1e}", pd.point.omega, even / odd);
            assert!(even < delta * odd, "{label} at {}: even {even:e} odd {odd:e}", pd.point.omega);
            assert_eq!(s.direction[model.dof() * d2], 0.0, "no parameter component");
        }
    }
}

/// The 2-DOF idler-type model of `benches/mdof.rs` (two meshes, phase 1 between them).
fn idler() -> gearmodel::Model {
    gearmodel::reference::idler_2dof()
}

trait KindName {
    fn to_string_kind(&self) -> &'static str;
}

impl KindName for EventKind {
    fn to_string_kind(&self) -> &'static str {
        match self {
            EventKind::Fold => "fold",
            EventKind::PeriodDoubling => "period_doubling",
            EventKind::Grazing => "grazing",
        }
    }
}

/// A period-2 branch born at one period doubling and dying at another ends
/// there (`StopReason::Rejoined`), next to that second period doubling of the
/// period-1 curve, instead of going round period-2 branch, period-1 branch and
/// the period-2 copy until the point limit.
#[test]
fn a_period2_bubble_ends_where_it_rejoins_the_period1_curve() {
    let model = idler();
    let opts = CurveOptions::default();
    let (lo, hi) = (0.2, 2.0);
    let c = trace_model(&model, ModelParam::Omega, f64::NAN, lo, hi, None, &opts).unwrap();
    let pds: Vec<_> = c.events.iter().filter(|e| e.kind == ModelEventKind::PeriodDoubling).collect();
    assert!(pds.len() >= 2, "{} period doublings", pds.len());
    // how far the element extrema of a branch point are from the period-1 orbit `o`
    let off = |p: &ihbm::mdof_frc::ModelCurvePoint, o: &ihbm::mdof_frc::ModelCurvePoint| {
        p.elements
            .iter()
            .zip(&o.elements)
            .map(|(e, f)| (e.u_max - f.u_max).abs().max((e.u_min - f.u_min).abs()))
            .fold(0.0, f64::max)
    };
    let mut rejoined = 0;
    for pd in &pds {
        let Ok(b) = switch_model_at_period_doubling(&model, ModelParam::Omega, f64::NAN, pd, 1, lo, hi, &opts) else {
            continue;
        };
        assert_ne!(b.stop, ihbm::StopReason::PointLimit, "branch from {} ran to the point limit", pd.point.omega);
        if b.stop != ihbm::StopReason::Rejoined {
            continue;
        }
        rejoined += 1;
        let end = b.points.last().unwrap();
        // the end is the period-1 orbit of the period doubling of the curve next to it: Omega
        // to 5e-4, the element extrema to 1e-2 (the branch reached 0.05 or more away). Not
        // closer: the branch leaves the curve where the Jacobian of the harmonic balance in the
        // doubled period is singular (Hill's multiplier -1), the event is located on the
        // monodromy's multiplier; at N = 11 the two differ by up to ~1e-4 in Omega here.
        let o = pds
            .iter()
            .min_by(|x, y| (x.point.omega - end.omega).abs().total_cmp(&(y.point.omega - end.omega).abs()))
            .unwrap();
        let widest = b.points.iter().map(|p| off(p, &o.point)).fold(0.0, f64::max);
        assert!(
            (end.omega - o.point.omega).abs() < 5e-4,
            "branch from {} ended at Omega {}, nearest period doubling {}",
            pd.point.omega,
            end.omega,
            o.point.omega
        );
        assert!(
            widest > 0.05 && off(end, &o.point) < 1e-2,
            "branch from {}: end {} from the orbit, widest {widest}",
            pd.point.omega,
            off(end, &o.point)
        );
    }
    assert!(rejoined >= 2, "{rejoined} branches came back to the period-1 curve");
}
