//! What users run: TOML-configured studies of the spur-gear pair, IHBM against
//! RK45 validation, Markdown/CSV/JSON reports and SVG plots, and the
//! `spurgear` command-line program.
//!
//! # Example
//!
//! ```
//! let text = r#"
//! [model]
//! mu = 0.2
//! [[study]]
//! kind = "point"
//! name = "one"
//! omegas = [0.5]
//! "#;
//! let v = validate::config::Config::parse(text, "inline.toml").unwrap();
//! let out = validate::studies::run_study(&v, &v.config.studies[0]).unwrap();
//! assert!(out.markdown.contains("no_impact"));
//! ```

pub mod bench;
pub mod beyond;
pub mod checkpoint;
pub mod cli;
mod cli_generic;
pub mod config;
pub mod generic;
pub mod map;
pub mod output;
pub mod paper;
pub mod plot;
pub mod plot_beyond;
pub mod png;
pub mod seed;
pub mod slurm;
pub mod studies;

use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a run of a config stopped.
#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Study(#[from] studies::StudyError),
    #[error("{}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{file}: PNG copy failed: {message}")]
    Png { file: String, message: String },
    #[error("removing the finished checkpoint: {0}")]
    Checkpoint(#[from] checkpoint::CheckpointError),
}

impl RunError {
    /// The run was refused because of what the user gave (exit 2), not because a computation failed.
    pub fn is_input(&self) -> bool {
        matches!(self, RunError::Study(e) if e.is_input())
    }
}

fn write_file(path: PathBuf, bytes: &[u8]) -> Result<(), RunError> {
    output::write_atomic(&path, bytes).map_err(|source| RunError::Write { path, source })
}

/// Run every study of a validated config into `out_dir`; returns whether every
/// validation bound held. Files are written atomically; `report.md` last.
pub fn run_config(v: &config::Validated, source: &str, out_dir: &Path, quiet: bool) -> Result<bool, RunError> {
    run_config_with(v, source, out_dir, quiet, false)
}

/// [`run_config`], keeping checkpoints of the long studies (frc, sweep, map) in
/// `out_dir/.checkpoint` while they run; with `resume`, the checkpoints of an
/// interrupted run with the same config are reused, so the run finishes with
/// the same data files as an uninterrupted one.
pub fn run_config_with(
    v: &config::Validated,
    source: &str,
    out_dir: &Path,
    quiet: bool,
    resume: bool,
) -> Result<bool, RunError> {
    if v.shard.1 == 1 {
        // shards of a job array share the directory: another task's temporaries are live
        output::remove_stale_temporaries(out_dir);
    }
    let mut report = String::new();
    report.push_str(&format!("# spurgear report: {source}\n\n"));
    let p = &v.params;
    if let Some(g) = &v.generic {
        report.push_str(&generic_model_md(g, v));
    } else {
        report.push_str(&format!(
        "Model (dimensionless): eps = {}, mu = {} (damping 2 eps mu = {}), f0 = {}, ste = {:?}, b = {}. Solver: N = {}, nu = {}, {:?}.\n\n",
        p.eps,
        p.mu,
        p.damping(),
        p.f0,
        p.ste,
        p.backlash,
        v.solve.harmonics,
        v.solve.nu,
        v.solve.assembly
    ));
    }
    if let Some(m) = &v.mapping {
        report.push_str(&format!(
            "Converted from the physical model: m0 = {:.6e}, omega_n = {:.6e} (Omega = mesh frequency / omega_n, x = DTE / half-backlash).\n\n",
            m.equivalent_mass, m.natural_frequency
        ));
    }
    let mut all_pass = true;
    // drawn on stderr only when it is a terminal (indicatif hides it otherwise)
    let progress = if quiet {
        indicatif::MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::hidden())
    } else {
        indicatif::MultiProgress::new()
    };
    let bar = progress.add(indicatif::ProgressBar::new(v.config.studies.len() as u64));
    let ctx = studies::RunContext { out: Some(out_dir.to_path_buf()), resume, progress };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} studies  {msg}  [{elapsed}]")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    for st in &v.config.studies {
        bar.set_message(format!("running `{}`", st.name()));
        let out = studies::run_study_in(v, st, &ctx)?;
        bar.inc(1);
        if !quiet {
            ctx.progress.suspend(|| println!("{}", out.markdown));
        }
        for (name, bytes) in &out.files {
            write_file(out_dir.join(name), bytes)?;
            if let Some(png) = png::companion(name, bytes) {
                let (png_name, png_bytes) = png.map_err(|message| RunError::Png { file: name.clone(), message })?;
                write_file(out_dir.join(png_name), &png_bytes)?;
            }
        }
        if let Some(ck) = out.checkpoint {
            ck.remove()?;
        }
        if out.passed == Some(false) {
            all_pass = false;
        }
        report.push_str(&out.markdown);
    }
    bar.finish_and_clear();
    report.push_str(if all_pass {
        "\nAll validation bounds hold.\n"
    } else {
        "\n**At least one validation bound failed** (see the tables).\n"
    });
    write_file(out_dir.join(report_name(v.shard)), report.as_bytes())?;
    Ok(all_pass)
}

/// The report of a run: `report.md`, or `report.shardKofN.md` for shard K of
/// N (the shards of a job array share one directory and write only their own files).
pub fn report_name(shard: (usize, usize)) -> String {
    match shard {
        (_, 1) => "report.md".into(),
        (k, n) => format!("report.shard{k}of{n}.md"),
    }
}

/// The report's model paragraph of a generic model: its size, elements and mapping.
fn generic_model_md(g: &config::GenericModel, v: &config::Validated) -> String {
    let m = &g.model;
    let mut s = format!(
        "Model ({}): {} coordinates, M = {:?}, load = {:?}; {} elements. Solver: N = {}, nu = {}, {:?}.\n\n",
        g.kind,
        m.dof(),
        m.mass,
        m.load,
        m.elements.len(),
        v.solve.harmonics,
        v.solve.nu,
        v.solve.assembly
    );
    for e in &m.elements {
        s.push_str(&format!(
            "- `{}`: w = {:?}, k = {}, gap = {}, damping = {}, stiffness harmonics {:?}, STE {:?}\n",
            e.name,
            e.direction,
            e.stiffness,
            e.gap,
            e.damping,
            e.stiffness_harmonics.iter().map(|h| (h.harmonic, h.eps, h.phase)).collect::<Vec<_>>(),
            e.ste.iter().map(|h| (h.harmonic, h.cos, h.sin)).collect::<Vec<_>>()
        ));
    }
    if !g.mapping.is_empty() {
        s.push_str("\nMapping from the physical model:\n\n");
        for l in &g.mapping {
            s.push_str(&format!("- {l}\n"));
        }
    }
    s.push('\n');
    s
}
