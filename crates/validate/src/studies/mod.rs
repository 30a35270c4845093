//! Running the studies of a config: each produces a report section, files and
//! (for validation studies) a pass/fail verdict.
//!
//! One module per study kind of the spur pair (`point`, `frc`, `sweep`,
//! `param`, `design_map`, `validation`), each a `run` function behind the same
//! interface: it gets a [`Runner`] (the validated config, the study's name, its
//! checkpoint, the progress bars) and returns a [`Section`]. Generic models
//! run through [`crate::generic`], the beyond-periodic kinds through
//! [`crate::beyond`].

mod curve_out;
mod design_map;
mod frc;
mod param;
pub(crate) mod period2;
mod point;
mod sweep;
mod validation;

pub use curve_out::stop_sentence;
pub use design_map::merge_map;

use crate::checkpoint::Checkpoint;
use crate::config::{Study, Validated};
use ihbm::{CurveOptions, GearParams};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fmt::Write as _;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum StudyError {
    #[error("study `{study}`: IHBM solve at Omega = {omega} failed: {source}")]
    Solve { study: String, omega: f64, source: ihbm::SolveError },
    #[error("study `{study}`: continuation failed: {source}")]
    Continuation { study: String, source: ihbm::continuation::ContinuationError },
    #[error("study `{study}`: time integration failed: {source}")]
    Simulation { study: String, source: gearsim::PeriodicError },
    #[error("study `{study}`: time integration failed: {source}")]
    ModelSimulation { study: String, source: gearsim::ModelPeriodicError },
    #[error("study `{study}`: map failed: {message}")]
    Map { study: String, message: String },
    #[error("study `{study}`: {message}")]
    Compute { study: String, message: String },
    #[error("study `{study}`: plot failed: {message}")]
    Plot { study: String, message: String },
    #[error("study `{study}`: {source}")]
    Checkpoint { study: String, source: crate::checkpoint::CheckpointError },
}

impl StudyError {
    /// The study was refused because of what the user gave (a checkpoint of
    /// another config in the output directory), not because a computation failed.
    pub fn is_input(&self) -> bool {
        matches!(self, StudyError::Checkpoint { source: crate::checkpoint::CheckpointError::Mismatch { .. }, .. })
    }
}

/// What one study produced.
pub struct StudyOutput {
    pub name: String,
    pub markdown: String,
    /// `(file name, contents)` relative to the output directory.
    pub files: Vec<(String, Vec<u8>)>,
    /// `Some(false)` when a validation bound failed.
    pub passed: Option<bool>,
    /// The study's checkpoint, to be removed once `files` are written.
    pub checkpoint: Option<Checkpoint>,
}

/// Where studies keep checkpoints and draw progress.
pub struct RunContext {
    /// Output directory (checkpoints go to `<out>/.checkpoint/<study>`); `None`: no checkpoints.
    pub out: Option<std::path::PathBuf>,
    /// Reuse the checkpoints of an interrupted run.
    pub resume: bool,
    pub progress: indicatif::MultiProgress,
}

impl Default for RunContext {
    fn default() -> Self {
        RunContext {
            out: None,
            resume: false,
            progress: indicatif::MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::hidden()),
        }
    }
}

/// What every study kind's `run` gets.
pub(crate) struct Runner<'a> {
    pub v: &'a Validated,
    /// The study's name (file names, report heading, errors).
    pub name: &'a str,
    /// Where finished parts are stored for `--resume`; `None` for short studies.
    pub ck: Option<&'a Checkpoint>,
    pub ctx: &'a RunContext,
}

/// What a study kind's `run` returns.
#[derive(Default)]
pub(crate) struct Section {
    pub markdown: String,
    /// `(file name, contents)` relative to the output directory.
    pub files: Vec<(String, Vec<u8>)>,
    /// `Some(false)` when a validation bound failed.
    pub passed: Option<bool>,
}

impl Runner<'_> {
    /// The spur pair of the config.
    pub fn params(&self) -> &GearParams {
        &self.v.params
    }

    pub fn curve_options(&self) -> CurveOptions {
        curve_options(self.v)
    }

    /// `f()`, or its result stored as `unit` in the checkpoint by an interrupted run.
    pub fn cached<T: Serialize + DeserializeOwned>(
        &self,
        unit: &str,
        f: impl FnOnce() -> Result<T, StudyError>,
    ) -> Result<T, StudyError> {
        cached_unit(self.ck, self.name, unit, f)
    }

    pub fn checkpoint_error(&self, source: crate::checkpoint::CheckpointError) -> StudyError {
        StudyError::Checkpoint { study: self.name.into(), source }
    }

    pub fn plot_error(&self, message: String) -> StudyError {
        StudyError::Plot { study: self.name.into(), message }
    }

    /// The spur-pair parameter a study varies (checked when the config was validated).
    pub fn spur_parameter(&self, name: &str) -> Result<ihbm::Parameter, StudyError> {
        crate::config::parse_parameter(name).ok_or_else(|| StudyError::Compute {
            study: self.name.into(),
            message: format!("`{name}` is not a parameter of the spur pair"),
        })
    }
}

/// Continuation options carrying the solver's N, nu, monodromy settings, amplitude limit and largest step.
pub(crate) fn curve_options(v: &Validated) -> CurveOptions {
    let opts = &v.solve;
    CurveOptions {
        harmonics: opts.harmonics,
        nu: opts.nu,
        monodromy: opts.monodromy,
        amplitude_limit: v.config.solver.amplitude_limit,
        monitor_threads: v.config.solver.monitor_threads,
        continuation: crate::config::continuation_options(v.config.solver.max_step),
        ..Default::default()
    }
}

pub(crate) fn json<T: Serialize>(v: &T) -> Vec<u8> {
    let mut s = serde_json::to_vec_pretty(v).expect("serialisable results");
    s.push(b'\n');
    s
}

/// The name serde gives a unit enum variant (`EventKind::PeriodDoubling` ->
/// `period_doubling`), the one the JSON outputs use.
pub(crate) fn serde_name<T: Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        other => format!("{other:?}"),
    }
}

/// Run one study.
pub fn run_study(v: &Validated, study: &Study) -> Result<StudyOutput, StudyError> {
    run_study_in(v, study, &RunContext::default())
}

/// `f()`, or its result stored as `unit` in `ck` by an interrupted run of
/// `study`; a result computed here is stored there.
pub(crate) fn cached_unit<T: Serialize + DeserializeOwned>(
    ck: Option<&Checkpoint>,
    study: &str,
    unit: &str,
    f: impl FnOnce() -> Result<T, StudyError>,
) -> Result<T, StudyError> {
    if let Some(v) = ck.and_then(|c| c.load(unit)) {
        return Ok(v);
    }
    let v = f()?;
    if let Some(c) = ck {
        c.store(unit, &v).map_err(|source| StudyError::Checkpoint { study: study.into(), source })?;
    }
    Ok(v)
}

/// The report's note of how many finished parts of an interrupted run `ck` gave the study.
fn resumed_note(md: &mut String, ck: Option<&Checkpoint>, study: &str) {
    if let Some(n) = ck.map(|c| c.loaded()).filter(|&n| n > 0) {
        let _ = writeln!(
            md,
            "_Resumed: {n} finished parts of `{study}` loaded from the checkpoint of an interrupted run._\n"
        );
    }
}

/// The checkpoint directory name of a study: per shard, so the tasks of a job
/// array sharing one output directory never touch one another's checkpoints.
fn checkpoint_name(study: &str, shard: (usize, usize)) -> String {
    match shard {
        (_, 1) => study.to_string(),
        (k, n) => format!("{study}.shard{k}of{n}"),
    }
}

/// The checkpoint of a long study (frc, sweep, map) when the run has an output directory.
fn open_checkpoint(v: &Validated, study: &Study, ctx: &RunContext) -> Result<Option<Checkpoint>, StudyError> {
    let resumable = matches!(study, Study::Frc { .. } | Study::Sweep { .. } | Study::Map { .. });
    let Some(out) = ctx.out.as_ref().filter(|_| resumable) else {
        return Ok(None);
    };
    // what the results depend on, including the program version
    let key = crate::checkpoint::key(&(env!("CARGO_PKG_VERSION"), study, &v.config.model, &v.config.solver, v.shard));
    Checkpoint::open(out, &checkpoint_name(study.name(), v.shard), &key, ctx.resume)
        .map(Some)
        .map_err(|source| StudyError::Checkpoint { study: study.name().into(), source })
}

/// Run one study with checkpoints and progress bars from `ctx`.
pub fn run_study_in(v: &Validated, study: &Study, ctx: &RunContext) -> Result<StudyOutput, StudyError> {
    let checkpoint = open_checkpoint(v, study, ctx)?;
    if let Some(g) = &v.generic {
        if matches!(study, Study::Map { .. }) {
            return crate::generic::map::resumable_map_study(v, g, study, checkpoint);
        }
        let mut out = crate::generic::run_study(v, g, study, checkpoint.as_ref())?;
        resumed_note(&mut out.markdown, checkpoint.as_ref(), study.name());
        out.checkpoint = checkpoint;
        return Ok(out);
    }
    let r = Runner { v, name: study.name(), ck: checkpoint.as_ref(), ctx };
    let mut section = match study {
        Study::Point { omegas, .. } => point::run(&r, omegas)?,
        Study::Frc { from, to, sweep_points, harmonics, period2_branches, .. } => {
            // the spur pair switches its first period doubling unless asked for more
            frc::run(&r, (*from, *to), *sweep_points, *harmonics, period2_branches.unwrap_or(1))?
        }
        Study::Sweep { from, to, points, .. } => sweep::run(&r, *from, *to, *points)?,
        Study::Param { parameter, omega, from, to, start, .. } => {
            param::run(&r, parameter, *omega, (*from, *to), *start)?
        }
        Study::Map { parameter, from, to, rows, omega_from, omega_to, columns, .. } => {
            design_map::run(&r, parameter, (*from, *to, *rows), (*omega_from, *omega_to, *columns))?
        }
        Study::Validate { omegas, rel_error, paper_max, harmonics, .. } => {
            validation::run(&r, omegas, *rel_error, paper_max, *harmonics)?
        }
        Study::Bifurcation { .. } | Study::Lyapunov { .. } | Study::Basins { .. } | Study::Poincare { .. } => {
            return crate::beyond::run_study(&v.params.to_model(), v.solve.harmonics, study);
        }
    };
    resumed_note(&mut section.markdown, r.ck, r.name);
    let Section { markdown, files, passed } = section;
    Ok(StudyOutput { name: study.name().into(), markdown, files, passed, checkpoint })
}
