//! `spurgear solve | frc | simulate --config FILE` for a model that is not the
//! spur pair: the generic solvers, with the JSON contract
//!
//! * `solve --json`: `omega, nu, harmonics, stable, iterations, residual,
//!   floquet_multipliers` (all `2n` as `[re, im]`, largest modulus first;
//!   on the refined switching times, `multipliers_from` says, with the
//!   series' ones in `series_floquet_multipliers` and the refinement's
//!   shifts and per-element extrema of the refined orbit in
//!   `switching_refinement`), `elements: [{name, u_max, u_min, regime}]`,
//!   `coordinates: [{index, max, min, mean, a, b}]`;
//! * `frc --json`: `points: [{omega, stable, elements: [...]}]`,
//!   `events: [{kind, omega, element, detail}]` (`element` null but for grazing);
//! * `lyapunov --json` (any model): `omega, lambda_max, lambda_max_error,
//!   spectrum, spectrum_sum, expected_sum, classification, period_multiple`
//!   (exponents per unit of time `t`; `period_multiple` null unless periodic);
//! * `bifurcation --json`: `points: [{omega, direction, classification,
//!   period_multiple, samples: [[x, v], ...]}]` (`x, v` of coordinate 0; all
//!   coordinates in `states`).

use crate::cli::Fail;
use crate::config::GenericModel;
use crate::output::Csv;
use gearmodel::ModelParam;
use ihbm::mdof::{ElementRegime, ModelPoint, ModelSolveOptions};
use ihbm::mdof_frc::trace_model;
use ihbm::SolveOptions;
use serde_json::{json, Value};
use std::path::Path;

fn model_opts(o: &SolveOptions) -> ModelSolveOptions {
    ModelSolveOptions {
        harmonics: o.harmonics,
        nu: o.nu,
        assembly: o.assembly,
        newton: o.newton,
        monodromy: o.monodromy,
        refine_switching: true,
    }
}

/// The switching-time refinement of `p` as JSON (`null` when not refined).
fn refinement_json(p: &ModelPoint) -> Value {
    match (&p.refinement, &p.refinement_failure) {
        (Some(r), _) => json!({
            "max_shift": r.max_shift, "state_shift": r.state_shift, "multiplier_change": r.multiplier_change,
            "iterations": r.iterations, "residual": r.residual, "switching_times": r.switching_times,
            "u_max": r.extrema.iter().map(|e| e.0).collect::<Vec<_>>(),
            "u_min": r.extrema.iter().map(|e| e.1).collect::<Vec<_>>(),
        }),
        (None, Some(e)) => json!({"failure": e.to_string()}),
        (None, None) => Value::Null,
    }
}

fn multipliers_json(m: &[(f64, f64)]) -> Value {
    Value::Array(m.iter().map(|&(re, im)| json!([re, im])).collect())
}

/// `(name, u_max, u_min, regime)` per element as JSON objects.
fn elements_json<'a>(els: impl Iterator<Item = (&'a str, f64, f64, ElementRegime)>) -> Value {
    Value::Array(
        els.map(|(name, u_max, u_min, r)| json!({"name": name, "u_max": u_max, "u_min": u_min, "regime": r.as_str()}))
            .collect(),
    )
}

pub(crate) fn solve(g: &GenericModel, o: &SolveOptions, omega: f64, json: bool) -> Result<u8, Fail> {
    let opts = model_opts(o);
    let p = crate::generic::orbit_at(&g.model, omega, &opts).map_err(|e| Fail::Compute(e.to_string()))?;
    let nh = p.harmonics;
    let coords: Vec<Value> = (0..g.model.dof())
        .map(|i| {
            let c = p.coordinate(i);
            let ex = fourier::SeriesView::new(c).map(|s| s.extrema());
            let (max, min) = ex.map_or((f64::NAN, f64::NAN), |e| (e.max, e.min));
            json!({"index": i, "max": max, "min": min, "mean": c[0], "a": &c[1..=nh], "b": &c[nh + 1..]})
        })
        .collect();
    let els = elements_json(p.elements.iter().map(|e| (e.name.as_str(), e.u_max, e.u_min, e.regime)));
    let fl = p.stability();
    if json {
        let v = json!({
            "model": g.kind, "omega": omega, "nu": p.nu, "harmonics": nh, "stable": fl.stable,
            "iterations": p.report.iterations, "residual": p.report.final_residual,
            "floquet_multipliers": multipliers_json(&fl.multipliers),
            "liouville_error": fl.liouville_error,
            "multipliers_from": p.multipliers_from(),
            "series_floquet_multipliers": multipliers_json(&p.floquet.multipliers),
            "switching_refinement": refinement_json(&p),
            "elements": els, "coordinates": coords,
        });
        crate::cli::print_json(&v)?;
    } else {
        println!(
            "Omega = {omega} ({} model): stable {}, spectral radius {:.6} (multipliers on the {})",
            g.kind,
            fl.stable,
            fl.spectral_radius,
            p.multipliers_from()
        );
        for e in &p.elements {
            println!("  {}: u_max = {:.10}, u_min = {:.10}, {}", e.name, e.u_max, e.u_min, e.regime.as_str());
        }
        println!("{} iterations, residual {:.2e}", p.report.iterations, p.report.final_residual);
        if let Some(r) = &p.refinement {
            println!(
                "switching times refined by up to {:.2e} (slow time) in {} Newton iterations: multipliers moved by {:.2e}",
                r.max_shift, r.iterations, r.multiplier_change
            );
        }
        if let Some(e) = &p.refinement_failure {
            println!(
                "switching times not refined ({e}): multipliers of the series, off by O(N^-3) where impacts are strong"
            );
        }
    }
    Ok(0)
}

pub(crate) fn frc(
    g: &GenericModel,
    co: &ihbm::CurveOptions,
    (from, to): (f64, f64),
    csv: Option<&Path>,
    json: bool,
) -> Result<u8, Fail> {
    let c = trace_model(&g.model, ModelParam::Omega, f64::NAN, from, to, None, co)
        .map_err(|e| Fail::Compute(e.to_string()))?;
    if let Some(path) = csv {
        let mut head = vec!["omega".to_string(), "stable".into()];
        head.extend(
            g.model.elements.iter().flat_map(|e| ["u_max", "u_min", "regime"].map(|k| format!("{}_{k}", e.name))),
        );
        let refs: Vec<&str> = head.iter().map(String::as_str).collect();
        let mut t = Csv::new(&refs);
        for q in &c.points {
            let mut row = vec![q.omega.to_string(), q.stable.to_string()];
            for e in &q.elements {
                row.extend([e.u_max.to_string(), e.u_min.to_string(), e.regime.as_str().to_string()]);
            }
            t.row(&row);
        }
        crate::output::write_atomic(path, &t.into_bytes())
            .map_err(|e| Fail::Compute(format!("{}: {e}", path.display())))?;
    }
    if json {
        let pts: Vec<Value> = c
            .points
            .iter()
            .map(|q| {
                let els = elements_json(q.elements.iter().map(|e| (e.name.as_str(), e.u_max, e.u_min, e.regime)));
                json!({"omega": q.omega, "stable": q.stable, "floquet_multipliers": multipliers_json(&q.multipliers), "elements": els})
            })
            .collect();
        let evs: Vec<Value> = c
            .events
            .iter()
            .map(|e| json!({"kind": e.kind.as_str(), "omega": e.point.omega, "element": e.element, "detail": e.detail}))
            .collect();
        let jumps: Vec<Value> =
            c.test_jumps.iter().map(|j| json!({"test": j.kind.as_str(), "omega": j.omega})).collect();
        crate::cli::print_json(&json!({
            "model": g.kind, "points": pts, "events": evs, "stop": format!("{:?}", c.stop), "test_jumps": jumps
        }))?;
    } else {
        println!("{} points, stop {:?}", c.points.len(), c.stop);
        for e in &c.events {
            let el = e.element.as_deref().map(|n| format!(" {n}")).unwrap_or_default();
            println!("{}{el} {} at Omega = {:.10}", e.kind.as_str(), e.detail, e.point.omega);
        }
        for j in &c.test_jumps {
            println!("{} test jumps across zero at Omega = {:.10} (not an event)", j.kind.as_str(), j.omega);
        }
    }
    Ok(0)
}

pub(crate) fn simulate(
    g: &GenericModel,
    omega: f64,
    periods: usize,
    csv: Option<&Path>,
    json: bool,
) -> Result<u8, Fail> {
    let so = gearsim::SteadyOptions { max_periods: periods, ..Default::default() };
    let y0 = crate::generic::static_guess(&g.model);
    let st = gearsim::steady_state_model(&g.model, omega, &y0, &so).map_err(|e| match e {
        gearsim::ModelPeriodicError::NotPeriodic { .. } => {
            Fail::Compute(format!("{e}; a lightly damped transient may need more --periods (now {periods})"))
        }
        e => Fail::Compute(e.to_string()),
    })?;
    let regimes: Vec<ElementRegime> = g
        .model
        .elements
        .iter()
        .zip(st.u_max.iter().zip(&st.u_min))
        .map(|(e, (mx, mn))| ElementRegime::classify(*mx, *mn, e.gap))
        .collect();
    if let Some(path) = csv {
        let mut t = Csv::new(&["k", "state"]);
        for (k, y) in st.strobe.iter().enumerate() {
            t.row(&[k.to_string(), y.iter().map(f64::to_string).collect::<Vec<_>>().join(" ")]);
        }
        crate::output::write_atomic(path, &t.into_bytes())
            .map_err(|e| Fail::Compute(format!("{}: {e}", path.display())))?;
    }
    let names = g.model.elements.iter().map(|e| e.name.as_str());
    if json {
        let els = elements_json(
            names.zip(st.u_max.iter().zip(&st.u_min)).zip(&regimes).map(|((n, (mx, mn)), r)| (n, *mx, *mn, *r)),
        );
        let coords: Vec<Value> =
            (0..g.model.dof()).map(|i| json!({"index": i, "max": st.q_max[i], "min": st.q_min[i]})).collect();
        crate::cli::print_json(
            &json!({"model": g.kind, "omega": omega, "order": st.order, "periods_integrated": st.periods_integrated, "elements": els, "coordinates": coords, "strobe": st.strobe}),
        )?;
    } else {
        println!("period-{} orbit after {} periods ({} model)", st.order, st.periods_integrated, g.kind);
        for ((n, (mx, mn)), r) in names.zip(st.u_max.iter().zip(&st.u_min)).zip(&regimes) {
            println!("  {n}: u_max = {mx:.10}, u_min = {mn:.10}, {}", r.as_str());
        }
    }
    Ok(0)
}

/// The Lyapunov spectrum from the static equilibrium, and what the motion is
/// ([`crate::beyond::lyapunov_at`]).
pub(crate) fn lyapunov(
    model: &gearmodel::Model,
    omega: f64,
    periods: usize,
    transient: usize,
    json: bool,
) -> Result<u8, Fail> {
    let r = crate::beyond::lyapunov_at(model, omega, periods, transient).map_err(Fail::Compute)?;
    if json {
        crate::cli::print_json(&r.json())?;
    } else {
        let v = r.json();
        let (lmax, err) = r.spectrum.largest();
        println!(
            "Omega = {omega}: lambda_max = {lmax:.6} +- {err:.1e}, {}{}",
            v["classification"].as_str().unwrap_or("?"),
            r.period_multiple.map(|k| format!(" (period {k})")).unwrap_or_default()
        );
        let s = &r.spectrum;
        println!("spectrum {:?}, sum {:.8} (expected {:?})", s.exponents, s.spectrum_sum, s.expected_sum);
    }
    Ok(0)
}

/// Basins of attraction over `(x, v, grid, coordinate)` at `omega`, matched to the IHBM orbits there.
pub(crate) fn basins(
    model: &gearmodel::Model,
    omega: f64,
    (x, v, grid, coordinate): ((f64, f64), (f64, f64), [usize; 2], usize),
    harmonics: usize,
    json: bool,
) -> Result<u8, Fail> {
    let r = crate::beyond::basins_at(model, omega, x, v, grid, coordinate, harmonics).map_err(Fail::Compute)?;
    if json {
        crate::cli::print_json(&r.json())?;
        return Ok(0);
    }
    let b = &r.basins;
    for ((a, frac), m) in b.attractors.iter().zip(&b.fractions).zip(&r.matches) {
        let ihbm = m.map_or("no IHBM period-1 orbit".into(), |i| format!("IHBM orbit #{i}"));
        println!(
            "attractor {}: period {}, x_max {:.6}, x_min {:.6}: {:.4} of the grid ({ihbm})",
            a.id, a.period_multiple, a.x_max, a.x_min, frac
        );
    }
    println!("not settled: {:.4}", b.not_settled_fraction);
    Ok(0)
}

/// Stroboscopic sweeps up and down over `range = (from, to, points)`.
pub(crate) fn bifurcation(
    model: &gearmodel::Model,
    range: (f64, f64, usize),
    samples: usize,
    json: bool,
) -> Result<u8, Fail> {
    use gearsim::bifurcation::{bifurcation_diagram, BifurcationOptions};
    let (a, b, k) = range;
    let omegas: Vec<f64> = (0..k).map(|i| a + (b - a) * i as f64 / (k - 1) as f64).collect();
    // a period k is seen in 2k samples: look for periods up to 16 as the samples allow
    let opts = BifurcationOptions { samples, max_order: (samples / 2).clamp(1, 16), ..Default::default() };
    let y0 = crate::generic::static_guess(model);
    let d = bifurcation_diagram(model, &omegas, &y0, &opts).map_err(|e| Fail::Compute(e.to_string()))?;
    let n = model.dof();
    let points: Vec<&gearsim::bifurcation::BifurcationPoint> = d.up.iter().chain(&d.down).collect();
    if json {
        let pts: Result<Vec<Value>, Fail> = points
            .iter()
            .map(|p| {
                let xv: Vec<Value> = p.samples.iter().map(|y| json!([y[0], y[n]])).collect();
                let dir = serde_json::to_value(p.direction).map_err(|e| Fail::Compute(e.to_string()))?;
                let class = serde_json::to_value(p.classification).map_err(|e| Fail::Compute(e.to_string()))?;
                Ok(json!({"omega": p.omega, "direction": dir, "classification": class, "period_multiple": p.period_multiple,
                          "lambda_max": p.lambda_max, "lambda_max_error": p.lambda_max_error, "samples": xv, "states": p.samples}))
            })
            .collect();
        crate::cli::print_json(&json!({"points": pts?}))?;
    } else {
        for p in points {
            let class = serde_json::to_value(p.classification).map_err(|e| Fail::Compute(e.to_string()))?;
            let k = p.period_multiple.map(|k| format!(" period {k}")).unwrap_or_default();
            println!("{:?} Omega = {:.6}: {}{k}", p.direction, p.omega, class.as_str().unwrap_or("?"));
        }
    }
    Ok(0)
}
