//! `kind = "map"`: the design map of the spur pair over (Omega, p): per row a
//! frequency-response curve, per cell the regime of the stable responses, the
//! located boundary points and the boundary curves through them (the numerics
//! are in [`crate::map`]); sharded runs and their merge.

use super::{Runner, Section, StudyError};
use crate::config::{parse_parameter, Study, Validated};
use std::fmt::Write as _;

/// The p values of a map's rows and the Omega values of its columns.
fn map_grid(p: (f64, f64, usize), omega: (f64, f64, usize)) -> (Vec<f64>, Vec<f64>) {
    let linspace = crate::generic::linspace;
    (linspace(p.0, p.1, p.2), linspace(omega.0, omega.1, omega.2))
}

/// The rows of this run's shard, with a progress bar while they run.
fn compute_rows(
    r: &Runner,
    par: ihbm::Parameter,
    (ps, ws): (&[f64], &[f64]),
) -> Result<Vec<crate::map::RowResult>, StudyError> {
    let bar = r.ctx.progress.add(indicatif::ProgressBar::new(0));
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} map rows  {msg}  [{elapsed}, eta {eta}]")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(r.name.to_string());
    let res = crate::map::compute_with(r.params(), par, ps, ws, &r.curve_options(), r.v.shard, r.ck, &bar)
        .map_err(|message| StudyError::Map { study: r.name.into(), message });
    bar.finish_and_clear();
    r.ctx.progress.remove(&bar);
    res
}

pub(super) fn run(
    r: &Runner,
    parameter: &str,
    (from, to, rows): (f64, f64, usize),
    (omega_from, omega_to, columns): (f64, f64, usize),
) -> Result<Section, StudyError> {
    let par = r.spur_parameter(parameter)?;
    let (ps, ws) = map_grid((from, to, rows), (omega_from, omega_to, columns));
    let t0 = std::time::Instant::now();
    let res = compute_rows(r, par, (&ps, &ws))?;
    let (k, n) = r.v.shard;
    let name = r.name;
    let mut md = format!(
        "## {name}: design map, Omega {omega_from} .. {omega_to} ({columns} columns) x {parameter} {from} .. {to} ({rows} rows)\n\n"
    );
    let resumed = r.ck.map(|c| c.loaded()).unwrap_or(0);
    let _ = writeln!(
        md,
        "Shard {k} of {n}: {} rows in {:.2} s on {} threads{}.\n",
        res.len(),
        t0.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
        if resumed > 0 {
            format!(" ({resumed} rows from the checkpoint of an interrupted run)")
        } else {
            String::new()
        }
    );
    let mut files = Vec::new();
    if (k, n) == (1, 1) {
        let (text, map_files) =
            crate::map::full_outputs(name, r.params(), par, parameter, &ps, &ws, &r.curve_options(), &res)
                .map_err(|message| StudyError::Map { study: name.into(), message })?;
        md.push_str(&text);
        files.extend(map_files);
    } else {
        let suffix = format!(".shard{k}of{n}");
        files.push((format!("{name}_cells{suffix}.csv"), crate::map::cells_csv(&res).into_bytes()));
        files.push((format!("{name}_boundary{suffix}.csv"), crate::map::boundary_csv(&res).into_bytes()));
    }
    Ok(Section { markdown: md, files, passed: None })
}

/// against the rows re-serialised, so a damaged shard is an error.
pub fn merge_map(
    v: &Validated,
    study: &Study,
    cells: &[String],
    boundary: &[String],
) -> Result<(String, crate::output::OutputFiles), StudyError> {
    if let Some(g) = &v.generic {
        return crate::generic::map::merge(v, g, study, cells, boundary);
    }
    let Study::Map { name, parameter, from, to, rows, omega_from, omega_to, columns } = study else {
        return Err(StudyError::Map { study: study.name().into(), message: "not a map study".into() });
    };
    let err = |message: String| StudyError::Map { study: name.clone(), message };
    let par =
        parse_parameter(parameter).ok_or_else(|| err(format!("`{parameter}` is not a parameter of the spur pair")))?;
    let (ps, ws) = map_grid((*from, *to, *rows), (*omega_from, *omega_to, *columns));
    let curve_opts = super::curve_options(v);
    let merged_cells = crate::map::merge_csv(cells).map_err(err)?;
    let merged_boundary = crate::map::merge_csv(boundary).map_err(err)?;
    let res = crate::map::parse_rows(&merged_cells, &merged_boundary).map_err(err)?;
    if res.len() != ps.len() || res.iter().enumerate().any(|(i, r)| r.cells[0].row != i || r.cells.len() != ws.len()) {
        return Err(err(format!(
            "the shards hold {} rows, the study has {} rows of {} columns (missing or extra shards?)",
            res.len(),
            ps.len(),
            ws.len()
        )));
    }
    let (text, files) =
        crate::map::full_outputs(name, &v.params, par, parameter, &ps, &ws, &curve_opts, &res).map_err(err)?;
    if let Some(file) = crate::map::unfaithful_table(&files, &merged_cells, &merged_boundary) {
        return Err(err(format!("{file}: the shards do not read back to the same table")));
    }
    let md = format!(
        "## {name}: design map merged from {} shards, Omega {omega_from} .. {omega_to} ({columns} columns) x {parameter} {from} .. {to} ({rows} rows)\n\n{text}",
        cells.len()
    );
    Ok((md, files))
}
