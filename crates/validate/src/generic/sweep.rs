//! `kind = "sweep"` on a generic model: RK45 up and down in Omega.

use super::*;

pub(super) fn sweep_csv(
    model: &Model,
    up: &[(f64, Vec<f64>, Vec<f64>)],
    down: &[(f64, Vec<f64>, Vec<f64>)],
) -> Vec<u8> {
    let mut head = vec!["direction".to_string(), "omega".into()];
    head.extend(model.elements.iter().flat_map(|e| [format!("{}_u_max", e.name), format!("{}_u_min", e.name)]));
    let refs: Vec<&str> = head.iter().map(String::as_str).collect();
    let mut csv = Csv::new(&refs);
    for (dir, pts) in [("up", up), ("down", down)] {
        for (w, mx, mn) in pts {
            let mut row = vec![dir.to_string(), f(*w)];
            for (a, b) in mx.iter().zip(mn) {
                row.extend([f(*a), f(*b)]);
            }
            csv.row(&row);
        }
    }
    csv.into_bytes()
}

/// One RK45 sweep: `(omega, u_max, u_min)` per frequency ([`sweep_model`]).
type Sweep = Vec<(f64, Vec<f64>, Vec<f64>)>;

/// One RK45 sweep over `up` and one over `down`, side by side, each a
/// finished part of the study's checkpoint `ck`.
pub(super) fn sweeps_up_and_down(
    model: &Model,
    (name, ck): (&str, Option<&Checkpoint>),
    up: &[f64],
    down: &[f64],
) -> Result<(Sweep, Sweep), StudyError> {
    let (su, sd) = rayon::join(
        || cached_unit(ck, name, "sweep_up", || Ok(sweep_model(model, up))),
        || cached_unit(ck, name, "sweep_down", || Ok(sweep_model(model, down))),
    );
    Ok((su?, sd?))
}

pub(super) fn sweep_study(
    g: &GenericModel,
    (name, ck): (&str, Option<&Checkpoint>),
    from: f64,
    to: f64,
    points: usize,
) -> Result<StudyOutput, StudyError> {
    let up = linspace(from.min(to), from.max(to), points);
    let down: Vec<f64> = up.iter().rev().copied().collect();
    let (su, sd) = sweeps_up_and_down(&g.model, (name, ck), &up, &down)?;
    let differ = su
        .iter()
        .zip(sd.iter().rev())
        .filter(|(a, b)| a.1.iter().zip(&b.1).any(|(x, y)| (x - y).abs() > 1e-3 * x.abs().max(1.0)))
        .count();
    let md = format!(
        "## {name}: RK45 sweep up and down, {} model, {points} frequencies\n\nThe two directions end on different responses at {differ} of {points} frequencies (coexisting attractors, hysteresis).\n\n",
        g.kind
    );
    Ok(output(name, md, vec![(format!("{name}.csv"), sweep_csv(&g.model, &su, &sd))], None))
}
