//! `kind = "validate"` on a generic model: IHBM against RK45 shooting per
//! element, with a relative-error bound.

use super::*;

/// IHBM against RK45 shooting per element; passes when every relative error is within `rel_error`.
pub(super) fn validate_study(
    v: &Validated,
    g: &GenericModel,
    name: &str,
    omegas: &[f64],
    rel_error: f64,
    harmonics: Option<usize>,
) -> Result<StudyOutput, StudyError> {
    let opts = solve_opts(v, harmonics);
    let n = g.model.dof();
    let so = ShootingOptions {
        sim: SimOptions { rtol: 1e-12, atol: 1e-14, ..Default::default() },
        tol: 1e-11,
        ..Default::default()
    };
    let mut md = format!(
        "## {name}: IHBM (N = {}) against RK45 shooting, {} model, bound {rel_error:e}\n\n| Omega | element | IHBM u_max | RK45 u_max | IHBM u_min | RK45 u_min | max rel. error |\n|---|---|---|---|---|---|---|\n",
        opts.harmonics, g.kind
    );
    let mut csv = Csv::new(&["omega", "element", "ihbm_u_max", "rk45_u_max", "ihbm_u_min", "rk45_u_min", "rel_error"]);
    let mut worst: f64 = 0.0;
    let mut mult_md = String::from(
        "| Omega | max multiplier error, series switching times | refined switching times | switching times moved (slow time) |\n|---|---|---|---|\n",
    );
    let mut mult_csv = Csv::new(&["omega", "series_error", "refined_error", "switching_shift"]);
    for &w in omegas {
        let hb: ModelPoint = orbit_at(&g.model, w, &opts).map_err(|source| StudyError::Solve {
            study: name.into(),
            omega: w,
            source,
        })?;
        let y0 = state_at_zero(&hb.coeffs, n, opts.harmonics, w, opts.nu);
        let orbit = shoot_model(&g.model, w, opts.nu, &y0, &so)
            .map_err(|source| StudyError::ModelSimulation { study: name.into(), source })?;
        let series = multiplier_distance(&hb.floquet.multipliers, &orbit.multipliers);
        let (refined, shift) = match &hb.refinement {
            Some(r) => (multiplier_distance(&r.floquet.multipliers, &orbit.multipliers), r.max_shift),
            None => (f64::NAN, f64::NAN),
        };
        let _ = writeln!(mult_md, "| {w} | {series:.2e} | {refined:.2e} | {shift:.2e} |");
        mult_csv.row(&[f(w), f(series), f(refined), f(shift)]);
        for (k, e) in hb.elements.iter().enumerate() {
            let scale = e.u_max.abs().max(e.u_min.abs()).max(1.0);
            let err = ((e.u_max - orbit.u_max[k]).abs()).max((e.u_min - orbit.u_min[k]).abs()) / scale;
            worst = worst.max(err);
            let _ = writeln!(
                md,
                "| {w} | {} | {:.10} | {:.10} | {:.10} | {:.10} | {err:.2e} |",
                e.name, e.u_max, orbit.u_max[k], e.u_min, orbit.u_min[k]
            );
            csv.row(&[f(w), e.name.clone(), f(e.u_max), f(orbit.u_max[k]), f(e.u_min), f(orbit.u_min[k]), f(err)]);
        }
    }
    let ok = worst <= rel_error;
    let _ = writeln!(
        md,
        "\nLargest relative error {worst:.2e} (relative to max(|u|, 1)): {}.\n",
        if ok { "within the bound" } else { "**the bound fails**" }
    );
    let _ = writeln!(
        md,
        "Floquet multipliers against RK45's (the monodromy of the shooting run), largest \
         `max(|re - re'|, ||im| - |im'||)` over the sorted lists (reported, not part of the bound):\n\n{mult_md}"
    );
    let files =
        vec![(format!("{name}.csv"), csv.into_bytes()), (format!("{name}_multipliers.csv"), mult_csv.into_bytes())];
    Ok(output(name, md, files, Some(ok)))
}

/// Largest difference of two sorted multiplier lists (conjugates compared by `|im|`).
fn multiplier_distance(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x.0 - y.0).abs().max((x.1.abs() - y.1.abs()).abs())).fold(0.0, f64::max)
}
