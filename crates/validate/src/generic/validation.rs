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
    for &w in omegas {
        let hb: ModelPoint = orbit_at(&g.model, w, &opts).map_err(|source| StudyError::Solve {
            study: name.into(),
            omega: w,
            source,
        })?;
        let y0 = state_at_zero(&hb.coeffs, n, opts.harmonics, w, opts.nu);
        let orbit = shoot_model(&g.model, w, opts.nu, &y0, &so)
            .map_err(|source| StudyError::ModelSimulation { study: name.into(), source })?;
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
    Ok(output(name, md, vec![(format!("{name}.csv"), csv.into_bytes())], Some(ok)))
}
