//! Design maps of a generic model over (Omega, p): per row of the map plane a
//! one-parameter curve over Omega ([`ihbm::mdof_frc::trace_model`]) at a fixed
//! value of the parameter p; per cell the stable responses that cover the
//! cell's frequency and the worst contact regime of each element among them.

use crate::config::{GenericModel, Validated};
use crate::generic::{curve_opts, linspace, output};
use crate::output::{f, Csv};
use crate::studies::{StudyError, StudyOutput};
use gearmodel::{Model, ModelParam};
use ihbm::frc::CurveOptions;
use ihbm::mdof::ElementRegime;
use ihbm::mdof_frc::{trace_model, ModelCurve};
use std::fmt::Write as _;

/// One row of a generic map: per column, the stable points of the curve that
/// cover that frequency, and the worst regime of each element among them.
/// Per column: the number of stable responses and the worst regime of each element among them.
pub type MapRow = Vec<(usize, Vec<Option<ElementRegime>>)>;

pub fn map_row(model: &Model, co: &CurveOptions, omegas: &[f64]) -> MapRow {
    let (lo, hi) = (omegas[0], omegas[omegas.len() - 1]);
    let mut curves: Vec<ModelCurve> =
        trace_model(model, ModelParam::Omega, f64::NAN, lo, hi, None, co).into_iter().collect();
    let reached = curves.iter().flat_map(|c| c.points.iter()).map(|p| p.omega).fold(lo, f64::max);
    if reached < hi - 1e-3 * (hi - lo) {
        curves.extend(trace_model(model, ModelParam::Omega, f64::NAN, hi, lo, None, co));
    }
    omegas
        .iter()
        .map(|&w| {
            let mut count = 0;
            let mut worst: Vec<Option<ElementRegime>> = vec![None; model.elements.len()];
            for c in &curves {
                for pair in c.points.windows(2) {
                    let (a, b) = (&pair[0], &pair[1]);
                    if a.stable && b.stable && (a.omega - w) * (b.omega - w) <= 0.0 && a.omega != b.omega {
                        count += 1;
                        let near = if (a.omega - w).abs() < (b.omega - w).abs() { a } else { b };
                        for (k, e) in near.elements.iter().enumerate() {
                            worst[k] = Some(worst[k].map_or(e.regime, |r| r.max(e.regime)));
                        }
                    }
                }
            }
            (count, worst)
        })
        .collect()
}

pub(crate) fn map_study(
    v: &Validated,
    g: &GenericModel,
    name: &str,
    parameter: &str,
    p_range: (f64, f64, usize),
    w_range: (f64, f64, usize),
) -> Result<StudyOutput, StudyError> {
    use rayon::prelude::*;
    let par = ModelParam::parse(parameter, &g.model)
        .map_err(|e| StudyError::Map { study: name.into(), message: e.to_string() })?;
    let ps = linspace(p_range.0, p_range.1, p_range.2);
    let ws = linspace(w_range.0, w_range.1, w_range.2);
    let (k, nshards) = v.shard;
    let co = curve_opts(v, None);
    let rows: Vec<(usize, MapRow)> = (0..ps.len())
        .into_par_iter()
        .filter(|i| i % nshards == k - 1)
        .map(|i| {
            let mut m = g.model.clone();
            m.set(par, ps[i]);
            (i, map_row(&m, &co, &ws))
        })
        .collect();
    let mut head = vec!["row".to_string(), parameter.into(), "omega".into(), "stable_count".into()];
    head.extend(g.model.elements.iter().map(|e| format!("{}_worst", e.name)));
    head.push("worst".into());
    let refs: Vec<&str> = head.iter().map(String::as_str).collect();
    let mut csv = Csv::new(&refs);
    let mut lost = vec![0usize; g.model.elements.len()];
    let mut cells = 0usize;
    for (i, row) in &rows {
        for (w, (count, worst)) in ws.iter().zip(row) {
            let name_of = |r: &Option<ElementRegime>| r.map_or("none", |r| r.as_str()).to_string();
            let overall = worst.iter().flatten().max().copied();
            let mut cells_row = vec![i.to_string(), f(ps[*i]), f(*w), count.to_string()];
            cells_row.extend(worst.iter().map(name_of));
            cells_row.push(name_of(&overall));
            csv.row(&cells_row);
            cells += 1;
            for (kk, r) in worst.iter().enumerate() {
                if matches!(r, Some(ElementRegime::SingleSided | ElementRegime::DoubleSided)) {
                    lost[kk] += 1;
                }
            }
        }
    }
    let mut md = format!(
        "## {name}: design map of the {} model over (Omega, {parameter}), {} x {} cells{}\n\n",
        g.kind,
        ws.len(),
        ps.len(),
        if nshards > 1 { format!(", shard {k} of {nshards}") } else { String::new() }
    );
    for (e, l) in g.model.elements.iter().zip(&lost) {
        let _ = writeln!(md, "- `{}`: a stable response loses contact in {l} of {cells} cells.", e.name);
    }
    md.push_str(
        "\nBoundary curves (two-parameter fold and grazing continuation) are drawn for the spur pair only.\n\n",
    );
    let file = if nshards > 1 { format!("{name}_cells.shard{k}of{nshards}.csv") } else { format!("{name}_cells.csv") };
    let mut files = vec![(file, csv.into_bytes())];
    if nshards == 1 {
        let names: Vec<String> = g.model.elements.iter().map(|e| e.name.clone()).collect();
        let cells: Vec<&MapRow> = rows.iter().map(|(_, r)| r).collect();
        let title = format!("{name}: regime per element over (Omega, {parameter})");
        let svg = crate::plot::element_map_svg(&title, parameter, (&ws, &ps), &cells, &names)
            .map_err(|message| StudyError::Plot { study: name.into(), message })?;
        files.push((format!("{name}.svg"), svg.into_bytes()));
    }
    Ok(output(name, md, files, None))
}
