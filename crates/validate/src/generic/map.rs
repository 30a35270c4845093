//! Design maps of a generic model over (Omega, p): per row of the map plane
//! the one-parameter curves over Omega at a fixed value of the parameter p
//! ([`ihbm::map_row::model_row_curves`]); per cell the stable responses that
//! cover the cell's frequency and the worst contact regime of each element
//! among them; per row the located boundary points (each element's grazing
//! events, the folds), and over the map the boundary curves through them by
//! two-parameter continuation ([`ihbm::map_row::boundary_curves`] with
//! [`ihbm::mdof_plane`]).
//!
//! Rows are independent: `--shard K/N` computes rows `i` with `i % N == K - 1`
//! and writes `NAME_cells.shardKofN.csv` and `NAME_boundary.shardKofN.csv`;
//! [`merge`] stitches them (sorted by row) and computes the curves, so the
//! merged files equal an unsharded run's byte for byte.

use super::{curve_opts, linspace, output};
use crate::checkpoint::Checkpoint;
use crate::config::{GenericModel, Study, Validated};
use crate::output::{f, Csv, OutputFiles};
use crate::studies::{StudyError, StudyOutput};
use gearmodel::{Model, ModelParam};
use ihbm::frc::CurveOptions;
use ihbm::map_row::{self, BoundaryCurve, BoundaryPoint, ModelSeeder};
use ihbm::mdof::ElementRegime;
use ihbm::mdof_frc::ModelCurve;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Per column of a row: the number of stable responses and the worst regime of each element among them.
pub type MapRow = Vec<(usize, Vec<Option<ElementRegime>>)>;

/// One computed row: its cells and its located boundary points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenericRow {
    pub row: usize,
    pub cells: MapRow,
    pub boundary: Vec<BoundaryPoint>,
}

fn cells_of(model: &Model, curves: &[ModelCurve], omegas: &[f64]) -> MapRow {
    omegas
        .iter()
        .map(|&w| {
            let mut count = 0;
            let mut worst: Vec<Option<ElementRegime>> = vec![None; model.elements.len()];
            for c in curves {
                for (a, b, _) in map_row::stable_segments(&c.points, w, |q| (q.omega, q.stable)) {
                    count += 1;
                    let near = if (a.omega - w).abs() < (b.omega - w).abs() { a } else { b };
                    for (k, e) in near.elements.iter().enumerate() {
                        worst[k] = Some(worst[k].map_or(e.regime, |r| r.max(e.regime)));
                    }
                }
            }
            (count, worst)
        })
        .collect()
}

/// The cells of one row of `model` over the grid frequencies `omegas`.
pub fn map_row(model: &Model, co: &CurveOptions, omegas: &[f64]) -> MapRow {
    let curves = map_row::model_row_curves(model, (omegas[0], omegas[omegas.len() - 1]), co);
    cells_of(model, &curves, omegas)
}

/// Row `row` at `p`: cells and boundary points.
pub fn compute_row(model: &Model, co: &CurveOptions, omegas: &[f64], row: usize, p: f64) -> GenericRow {
    let curves = map_row::model_row_curves(model, (omegas[0], omegas[omegas.len() - 1]), co);
    GenericRow { row, cells: cells_of(model, &curves, omegas), boundary: map_row::model_row_boundary(&curves, row, p) }
}

const REGIMES: [ElementRegime; 4] =
    [ElementRegime::NoContactLoss, ElementRegime::SingleSided, ElementRegime::DoubleSided, ElementRegime::NoContact];

fn regime_name(r: &Option<ElementRegime>) -> String {
    r.map_or("none", |r| r.as_str()).to_string()
}

fn parse_regime(s: &str) -> Result<Option<ElementRegime>, String> {
    if s == "none" {
        return Ok(None);
    }
    REGIMES.iter().find(|r| r.as_str() == s).map(|r| Some(*r)).ok_or_else(|| format!("unknown regime {s:?}"))
}

fn cells_header(model: &Model, parameter: &str) -> Vec<String> {
    let mut head = vec!["row".to_string(), parameter.into(), "omega".into(), "stable_count".into()];
    head.extend(model.elements.iter().map(|e| format!("{}_worst", e.name)));
    head.push("worst".into());
    head
}

/// Cells CSV: one line per cell, rows in order.
pub fn cells_csv(model: &Model, parameter: &str, (ps, ws): (&[f64], &[f64]), rows: &[GenericRow]) -> String {
    let head = cells_header(model, parameter);
    let refs: Vec<&str> = head.iter().map(String::as_str).collect();
    let mut csv = Csv::new(&refs);
    for r in rows {
        for (w, (count, worst)) in ws.iter().zip(&r.cells) {
            let overall = worst.iter().flatten().max().copied();
            let mut line = vec![r.row.to_string(), f(ps[r.row]), f(*w), count.to_string()];
            line.extend(worst.iter().map(regime_name));
            line.push(regime_name(&overall));
            csv.row(&line);
        }
    }
    csv.into_string()
}

/// Boundary-point CSV: `row, p, kind, element, detail, omega`.
pub fn boundary_csv(rows: &[GenericRow]) -> String {
    let mut csv = Csv::new(&["row", "p", "kind", "element", "detail", "omega"]);
    for b in rows.iter().flat_map(|r| r.boundary.iter()) {
        let element = b.element.clone().unwrap_or_default();
        csv.row(&[b.row.to_string(), f(b.p), b.kind.clone(), element, b.detail.clone(), f(b.omega)]);
    }
    csv.into_string()
}

/// Boundary-curve CSV: one line per point; `row` is the map row a point lies exactly on (empty between rows).
pub fn curves_csv(curves: &[BoundaryCurve]) -> String {
    let head = ["curve", "kind", "element", "detail", "seed_row", "start_stop", "end_stop", "row", "p", "omega"];
    let mut csv = Csv::new(&head);
    for c in curves {
        for q in &c.points {
            csv.row(&[
                c.id.to_string(),
                c.kind.into(),
                c.element.clone().unwrap_or_default(),
                c.detail.clone(),
                c.seed_row.to_string(),
                crate::map::stop_name(c.stops[0]).into(),
                crate::map::stop_name(c.stops[1]).into(),
                q.station.map(|r| r.to_string()).unwrap_or_default(),
                f(q.p),
                f(q.omega),
            ]);
        }
    }
    csv.into_string()
}

/// Read the cells and boundary CSVs (as written by [`cells_csv`], [`boundary_csv`]) back into rows.
pub fn parse_rows(model: &Model, cells: &str, boundary: &str) -> Result<Vec<GenericRow>, String> {
    let ne = model.elements.len();
    let bad = |what: &str, l: &str| format!("bad {what} line {l:?}");
    let mut rows: Vec<GenericRow> = Vec::new();
    for l in cells.lines().skip(1) {
        let v: Vec<&str> = l.split(',').collect();
        if v.len() != 5 + ne {
            return Err(bad("cells", l));
        }
        let row: usize = v[0].parse().map_err(|_| bad("cells", l))?;
        let count: usize = v[3].parse().map_err(|_| bad("cells", l))?;
        let worst = v[4..4 + ne].iter().map(|s| parse_regime(s)).collect::<Result<Vec<_>, _>>()?;
        match rows.last_mut() {
            Some(r) if r.row == row => r.cells.push((count, worst)),
            _ => rows.push(GenericRow { row, cells: vec![(count, worst)], boundary: Vec::new() }),
        }
    }
    for l in boundary.lines().skip(1) {
        let v: Vec<&str> = l.split(',').collect();
        if v.len() != 6 {
            return Err(bad("boundary", l));
        }
        let num = |k: usize| v[k].parse::<f64>().map_err(|_| bad("boundary", l));
        let row: usize = v[0].parse().map_err(|_| bad("boundary", l))?;
        let element = Some(v[3].to_string()).filter(|e| !e.is_empty());
        let b = BoundaryPoint { row, p: num(1)?, kind: v[2].into(), detail: v[4].into(), omega: num(5)?, element };
        let r = rows.iter_mut().find(|r| r.row == row).ok_or_else(|| bad("boundary (row without cells)", l))?;
        r.boundary.push(b);
    }
    Ok(rows)
}

/// A map study's grid and parameter.
struct Grid<'a> {
    name: &'a str,
    parameter: &'a str,
    par: ModelParam,
    ps: Vec<f64>,
    ws: Vec<f64>,
}

fn grid<'a>(
    g: &GenericModel,
    name: &'a str,
    parameter: &'a str,
    p_range: (f64, f64, usize),
    w_range: (f64, f64, usize),
) -> Result<Grid<'a>, StudyError> {
    let par = ModelParam::parse(parameter, &g.model)
        .map_err(|e| StudyError::Map { study: name.into(), message: e.to_string() })?;
    let ps = linspace(p_range.0, p_range.1, p_range.2);
    let ws = linspace(w_range.0, w_range.1, w_range.2);
    Ok(Grid { name, parameter, par, ps, ws })
}

/// Per element the cells in which a stable response loses contact, as report lines.
fn contact_loss_md(model: &Model, rows: &[GenericRow]) -> String {
    let mut md = String::new();
    let cells: usize = rows.iter().map(|r| r.cells.len()).sum();
    for (k, e) in model.elements.iter().enumerate() {
        let lost = rows
            .iter()
            .flat_map(|r| r.cells.iter())
            .filter(|(_, worst)| matches!(worst[k], Some(ElementRegime::SingleSided | ElementRegime::DoubleSided)))
            .count();
        let _ = writeln!(md, "- `{}`: a stable response loses contact in {lost} of {cells} cells.", e.name);
    }
    md
}

/// Everything an unsharded (or merged) map writes: the report text and the
/// cells, boundary and curve CSVs and the per-element map SVG.
fn full_outputs(
    model: &Model,
    gr: &Grid<'_>,
    co: &CurveOptions,
    rows: &[GenericRow],
) -> Result<(String, OutputFiles), String> {
    let boundary: Vec<BoundaryPoint> = rows.iter().flat_map(|r| r.boundary.iter().cloned()).collect();
    let seeder = ModelSeeder { model, parameter: gr.par, omega_range: (gr.ws[0], gr.ws[gr.ws.len() - 1]), opts: co };
    let curves = map_row::boundary_curves(&seeder, &gr.ps, &boundary)?;
    let (on, all, worst) = map_row::curve_agreement(&curves, &boundary);
    let exact = boundary.iter().filter(|b| map_row::nearest_on_curves(&curves, b).is_some_and(|d| d < 1e-8)).count();
    let name = gr.name;
    let mut md = contact_loss_md(model, rows);
    let count = |k: &str| curves.iter().filter(|c| c.kind == k).count();
    let _ = writeln!(
        md,
        "\n{} fold and {} grazing boundaries traced as curves by two-parameter continuation (`{name}_curves.csv`); \
         {on} of the {all} boundary points located on the rows (`{name}_boundary.csv`) lie on a traced \
         curve of their family within 1e-3 in Omega, {exact} of them within 1e-8; max |Omega_curve - Omega_row| = {worst:.1e}.\n",
        count("fold"),
        count("grazing"),
    );
    for c in &curves {
        let (lo, hi) = c.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q.p), b.max(q.p)));
        let what = c.element.as_ref().map_or(String::new(), |e| format!(" of `{e}`"));
        let _ = writeln!(
            md,
            "- curve {}: {}{what} `{}` from row {}, {} {lo:.4} .. {hi:.4}, ends: {} / {}",
            c.id,
            c.kind,
            c.detail,
            c.seed_row,
            gr.parameter,
            crate::map::stop_name(c.stops[0]),
            crate::map::stop_name(c.stops[1])
        );
    }
    let names: Vec<String> = model.elements.iter().map(|e| e.name.clone()).collect();
    let cells: Vec<&MapRow> = rows.iter().map(|r| &r.cells).collect();
    let title = format!("{name}: regime per element over (Omega, {})", gr.parameter);
    let svg =
        crate::plot::element_map_svg(&title, gr.parameter, (&gr.ws, &gr.ps), &cells, &names, (&boundary, &curves))?;
    let _ = writeln!(md, "\n![{name}]({name}.svg)\n");
    let files = vec![
        (format!("{name}_cells.csv"), cells_csv(model, gr.parameter, (&gr.ps, &gr.ws), rows).into_bytes()),
        (format!("{name}_boundary.csv"), boundary_csv(rows).into_bytes()),
        (format!("{name}_curves.csv"), curves_csv(&curves).into_bytes()),
        (format!("{name}.svg"), svg.into_bytes()),
    ];
    Ok((md, files))
}

pub(crate) fn map_study(
    v: &Validated,
    g: &GenericModel,
    name: &str,
    parameter: &str,
    p_range: (f64, f64, usize),
    w_range: (f64, f64, usize),
) -> Result<StudyOutput, StudyError> {
    map_study_with(v, g, name, parameter, (p_range, w_range), None)
}

/// A map study with a checkpoint: each finished row is stored as `row<i>`,
/// rows already stored are loaded (`run --resume`); the checkpoint is handed
/// back in the output, to be removed once the files are written.
pub(crate) fn resumable_map_study(
    v: &Validated,
    g: &GenericModel,
    study: &Study,
    ck: Option<Checkpoint>,
) -> Result<StudyOutput, StudyError> {
    let Study::Map { name, parameter, from, to, rows, omega_from, omega_to, columns } = study else {
        return Err(StudyError::Map { study: study.name().into(), message: "not a map study".into() });
    };
    let ranges = ((*from, *to, *rows), (*omega_from, *omega_to, *columns));
    let mut out = map_study_with(v, g, name, parameter, ranges, ck.as_ref())?;
    if let Some(n) = ck.as_ref().map(|c| c.loaded()).filter(|&n| n > 0) {
        let _ = writeln!(
            out.markdown,
            "_Resumed: {n} finished rows of `{name}` loaded from the checkpoint of an interrupted run._\n"
        );
    }
    out.checkpoint = ck;
    Ok(out)
}

/// The rows of this run's shard, in parallel, in row order; loaded from and stored into `ck`.
fn shard_rows(
    v: &Validated,
    g: &GenericModel,
    gr: &Grid<'_>,
    co: &CurveOptions,
    ck: Option<&Checkpoint>,
) -> Result<Vec<GenericRow>, StudyError> {
    use rayon::prelude::*;
    let (k, nshards) = v.shard;
    (0..gr.ps.len())
        .into_par_iter()
        .filter(|i| i % nshards == k - 1)
        .map(|i| {
            let unit = format!("row{i}");
            if let Some(r) = ck.and_then(|c| c.load::<GenericRow>(&unit)) {
                return Ok(r);
            }
            let mut m = g.model.clone();
            m.set(gr.par, gr.ps[i]);
            let r = compute_row(&m, co, &gr.ws, i, gr.ps[i]);
            if let Some(c) = ck {
                c.store(&unit, &r).map_err(|source| StudyError::Checkpoint { study: gr.name.into(), source })?;
            }
            Ok(r)
        })
        .collect()
}

fn map_study_with(
    v: &Validated,
    g: &GenericModel,
    name: &str,
    parameter: &str,
    (p_range, w_range): ((f64, f64, usize), (f64, f64, usize)),
    ck: Option<&Checkpoint>,
) -> Result<StudyOutput, StudyError> {
    let gr = grid(g, name, parameter, p_range, w_range)?;
    let (k, nshards) = v.shard;
    let co = curve_opts(v, None, true);
    let rows = shard_rows(v, g, &gr, &co, ck)?;
    let mut md = format!(
        "## {name}: design map of the {} model over (Omega, {parameter}), {} x {} cells{}\n\n",
        g.kind,
        gr.ws.len(),
        gr.ps.len(),
        if nshards > 1 { format!(", shard {k} of {nshards}") } else { String::new() }
    );
    let err = |message: String| StudyError::Map { study: name.into(), message };
    if nshards == 1 {
        let (text, files) = full_outputs(&g.model, &gr, &co, &rows).map_err(err)?;
        md.push_str(&text);
        return Ok(output(name, md, files, None));
    }
    md.push_str(&contact_loss_md(&g.model, &rows));
    let points: usize = rows.iter().map(|r| r.boundary.len()).sum();
    let _ = writeln!(
        md,
        "\n{points} boundary points located on this shard's rows; curves are traced by `spurgear merge`.\n"
    );
    let suffix = format!(".shard{k}of{nshards}");
    let files = vec![
        (format!("{name}_cells{suffix}.csv"), cells_csv(&g.model, parameter, (&gr.ps, &gr.ws), &rows).into_bytes()),
        (format!("{name}_boundary{suffix}.csv"), boundary_csv(&rows).into_bytes()),
    ];
    Ok(output(name, md, files, None))
}

/// Merge the shard CSVs of a generic map study into the files of an unsharded
/// run; the stitched tables must read back to themselves and hold every row.
pub fn merge(
    v: &Validated,
    g: &GenericModel,
    study: &Study,
    cells: &[String],
    boundary: &[String],
) -> Result<(String, OutputFiles), StudyError> {
    let Study::Map { name, parameter, from, to, rows, omega_from, omega_to, columns } = study else {
        return Err(StudyError::Map { study: study.name().into(), message: "not a map study".into() });
    };
    let err = |message: String| StudyError::Map { study: name.clone(), message };
    let gr = grid(g, name, parameter, (*from, *to, *rows), (*omega_from, *omega_to, *columns))?;
    let merged_cells = crate::map::merge_csv(cells).map_err(err)?;
    let merged_boundary = crate::map::merge_csv(boundary).map_err(err)?;
    let head = cells_header(&g.model, parameter).join(",");
    if merged_cells.lines().next() != Some(head.as_str()) {
        return Err(err(format!("the shards' cells header is not `{head}`")));
    }
    let res = parse_rows(&g.model, &merged_cells, &merged_boundary).map_err(err)?;
    let complete =
        res.len() == gr.ps.len() && res.iter().enumerate().all(|(i, r)| r.row == i && r.cells.len() == gr.ws.len());
    if !complete {
        return Err(err(format!(
            "the shards hold {} rows, the study has {} rows of {} columns (missing or extra shards?)",
            res.len(),
            gr.ps.len(),
            gr.ws.len()
        )));
    }
    let (text, files) = full_outputs(&g.model, &gr, &curve_opts(v, None, true), &res).map_err(err)?;
    if let Some(file) = crate::map::unfaithful_table(&files, &merged_cells, &merged_boundary) {
        return Err(err(format!("{file}: the shards do not read back to the same table")));
    }
    let md = format!(
        "## {name}: design map of the {} model merged from {} shards, Omega {omega_from} .. {omega_to} ({columns} columns) x {parameter} {from} .. {to} ({rows} rows)\n\n{text}",
        g.kind,
        cells.len()
    );
    Ok((md, files))
}
