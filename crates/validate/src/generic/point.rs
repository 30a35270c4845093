//! `kind = "point"` on a generic model: IHBM orbits at listed frequencies with
//! every coordinate's time history and phase portrait against RK45.

use super::*;

pub(super) fn point_study(
    v: &Validated,
    g: &GenericModel,
    name: &str,
    omegas: &[f64],
) -> Result<StudyOutput, StudyError> {
    let opts = solve_opts(v, None);
    let mut md = format!("## {name}: IHBM periodic solutions of the {} model (N = {})\n\n", g.kind, opts.harmonics);
    let mut head = vec!["omega".to_string(), "stable".into(), "spectral_radius".into(), "iterations".into()];
    head.extend(super::curve::element_headers(&g.model));
    head.extend(["multipliers_from".into(), "series_spectral_radius".into(), "switching_shift".into()]);
    let refs: Vec<&str> = head.iter().map(String::as_str).collect();
    let mut csv = Csv::new(&refs);
    md.push_str("| Omega | stable | max abs multiplier | elements (u_min .. u_max, regime) |\n|---|---|---|---|\n");
    let (mut files, mut plots, mut notes) = (Vec::new(), String::new(), String::new());
    for &w in omegas {
        let p = orbit_at(&g.model, w, &opts).map_err(|source| StudyError::Solve {
            study: name.into(),
            omega: w,
            source,
        })?;
        let els: Vec<String> = p
            .elements
            .iter()
            .map(|e| format!("{}: {:.6} .. {:.6} {}", e.name, e.u_min, e.u_max, e.regime.as_str()))
            .collect();
        let fl = p.stability();
        let _ = writeln!(md, "| {w} | {} | {:.6} | {} |", fl.stable, fl.spectral_radius, els.join("; "));
        let mut row = vec![f(w), fl.stable.to_string(), f(fl.spectral_radius), p.report.iterations.to_string()];
        for e in &p.elements {
            row.extend([f(e.u_max), f(e.u_min), e.regime.as_str().to_string()]);
        }
        let shift = p.refinement.as_ref().map_or(0.0, |r| r.max_shift);
        row.extend([p.multipliers_from().to_string(), f(p.floquet.spectral_radius), f(shift)]);
        csv.row(&row);
        refinement_note(&mut notes, w, &p);
        let fname = format!("{name}_point{}.svg", files.len());
        let title = format!("{name}: Omega = {w} (IHBM N = {} vs RK45), every coordinate", opts.harmonics);
        let (svg, dev) =
            orbit_plot(&g.model, &p, &title).map_err(|message| StudyError::Plot { study: name.into(), message })?;
        let _ = writeln!(plots, "- Omega = {w}: largest |q_IHBM - q_RK45| over one period (RK45 from the IHBM state at t = 0): {dev:.1e}\n\n![{fname}]({fname})\n");
        files.push((fname, svg.into_bytes()));
    }
    md.push('\n');
    md.push_str(&notes);
    md.push('\n');
    md.push_str(&plots);
    md.push('\n');
    files.insert(0, (format!("{name}.csv"), csv.into_bytes()));
    Ok(output(name, md, files, None))
}

/// One report line on where the multipliers of the point at `w` come from.
fn refinement_note(notes: &mut String, w: f64, p: &ModelPoint) {
    let _ = match (&p.refinement, &p.refinement_failure) {
        (Some(r), _) if r.max_shift > 0.0 => writeln!(
            notes,
            "- Omega = {w}: multipliers on switching times refined on the exact flow (moved by up to {:.1e} in slow time, \
             {} Newton iterations); the series' switching times gave max |lambda| {:.6}, a change of {:.1e}.",
            r.max_shift, r.iterations, p.floquet.spectral_radius, r.multiplier_change
        ),
        (Some(_), _) => Ok(()),
        (None, Some(e)) => writeln!(
            notes,
            "- Omega = {w}: switching times not refined ({e}); the multipliers are the series' (off by O(N^-3) where impacts are strong)."
        ),
        (None, None) => Ok(()),
    };
}

/// The IHBM series of every coordinate of `p` over one orbit period against
/// RK45 started from the series' state at `t = 0` (sampled at the same 121
/// times), and the largest coordinate difference between the two.
fn orbit_plot(model: &Model, p: &ModelPoint, title: &str) -> Result<(String, f64), String> {
    let n = model.dof();
    let w = p.omega / p.nu as f64;
    let period = std::f64::consts::TAU / w;
    // the last sample exactly at the period (the run's end, not an ulp beyond it)
    let times: Vec<f64> = (0..=120).map(|k| (period * k as f64 / 120.0).min(period)).collect();
    let series: Vec<Vec<f64>> =
        times.iter().map(|&t| ihbm::mdof_refine::series_state(&p.coeffs, n, p.harmonics, w, t)).collect();
    let ihbm: Vec<crate::plot::Trace> =
        (0..n).map(|i| times.iter().zip(&series).map(|(t, y)| (*t, y[i], y[n + i])).collect()).collect();
    let y0 = state_at_zero(&p.coeffs, n, p.harmonics, p.omega, p.nu);
    let ode = gearsim::ModelOde::new(model.clone(), p.omega).map_err(|e| e.to_string())?;
    let mut sim = gearsim::ModelSim::new(ode, SimOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() });
    let (_, states) = sim.run_sampled(0.0, &y0, period, f64::INFINITY, &times).map_err(|e| e.to_string())?;
    let rk45: Vec<crate::plot::Trace> =
        (0..n).map(|i| times.iter().zip(&states).map(|(t, y)| (*t, y[i], y[n + i])).collect()).collect();
    let dev =
        ihbm.iter().zip(&rk45).flat_map(|(a, b)| a.iter().zip(b)).map(|(x, y)| (x.1 - y.1).abs()).fold(0.0, f64::max);
    Ok((crate::plot::orbit_svg(title, &ihbm, &rk45)?, dev))
}
