//! The TOML configuration: model, solver and studies, with full validation.
//!
//! ```toml
//! [model]                     # dimensionless (docs/theory.md section 1) ...
//! eps = 0.05
//! mu = 0.2
//! f0 = 0.9
//! ste = [0.05, 0.02, 0.01]
//! backlash = 1.0
//!
//! # ... or physical, converted with m0 = Ia Ib / (Ib Ra^2 + Ia Rb^2), omega_n = sqrt(k / m0):
//! # [model.physical]
//! # inertia_a, inertia_b, radius_a, radius_b, mesh_stiffness, stiffness_variation,
//! # damping, torque_a, ste (lengths), backlash (half-backlash, length)
//!
//! [solver]
//! harmonics = 11
//!
//! [[study]]
//! kind = "frc"
//! name = "baseline"
//! from = 0.2
//! to = 2.0
//! ```

use ihbm::{Assembly, GearParams, Parameter};
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// Largest accepted numbers of harmonics, samples and points (resource bounds).
pub const MAX_HARMONICS: usize = 512;
pub const MAX_NU: usize = 16;
pub const MAX_STE: usize = 64;
pub const MAX_AFT_SAMPLES: usize = 1 << 20;
pub const MAX_POINTS: usize = 100_000;
/// Period doublings an `frc` study of a generic model switches by default,
/// and at most for any model.
pub const PERIOD2_BRANCHES: usize = 3;
pub const MAX_PERIOD2_BRANCHES: usize = 50;
/// Accepted frequencies `Omega` (mesh frequency / natural frequency): below,
/// one forcing period spans thousands of natural periods (quasi-static, and the
/// time integration of a single period gets long); above, the mesh is far
/// beyond every resonance. The bound also keeps a continuation range finite.
pub const OMEGA_MIN: f64 = 1e-2;
pub const OMEGA_MAX: f64 = 100.0;

/// A configuration error: always names where.
#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: field `{field}` = {value}: {expected}")]
    Invalid { file: String, field: String, value: String, expected: String },
    #[error("{file}: {source}")]
    Model { file: String, source: gearmodel::ModelError },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub model: ModelConfig,
    #[serde(default)]
    pub solver: SolverConfig,
    #[serde(default, rename = "study")]
    pub studies: Vec<Study>,
}

/// Either dimensionless fields or a `physical` sub-table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    pub eps: Option<f64>,
    pub mu: Option<f64>,
    pub f0: Option<f64>,
    pub ste: Option<Vec<f64>>,
    pub backlash: Option<f64>,
    pub physical: Option<PhysicalModel>,
    /// The generic model written out (docs/theory.md section 7).
    pub general: Option<gearmodel::Model>,
    /// An idler set in physical units.
    pub idler: Option<gearmodel::IdlerSet>,
    /// A geared rotor on bearings with clearances, in physical units.
    pub geared_rotor: Option<gearmodel::GearedRotor>,
}

/// Dimensional gear pair (SI or any consistent units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicalModel {
    pub inertia_a: f64,
    pub inertia_b: f64,
    pub radius_a: f64,
    pub radius_b: f64,
    /// Mean mesh stiffness `k`.
    pub mesh_stiffness: f64,
    /// Amplitude `dk` of the stiffness variation `k + dk cos(omega t)` (so `eps = dk / (2k)`).
    pub stiffness_variation: f64,
    /// Mesh damping coefficient `c`.
    pub damping: f64,
    /// Driving torque `T_a` (the load force is `T_a / R_a` at equilibrium).
    pub torque_a: f64,
    /// STE amplitudes `e_j` (length) of `e(t) = -sum_j e_j cos(j omega t)`.
    #[serde(default)]
    pub ste: Vec<f64>,
    /// Half-backlash (length), the length scale.
    pub backlash: f64,
}

/// Dimensionless numbers of a physical model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mapping {
    pub equivalent_mass: f64,
    pub natural_frequency: f64,
    pub params: GearParams,
}

impl PhysicalModel {
    /// `m0 = Ia Ib / (Ib Ra^2 + Ia Rb^2)`, `omega_n = sqrt(k/m0)`, `x = x_bar / b`, `t = omega_n t_bar`:
    /// `eps = dk/(2k)`, `2 eps mu = c / (m0 omega_n)`, `f0 = (T_a/R_a) / (k b)`, `f_j = e_j / b`.
    pub fn to_dimensionless(&self, file: &str) -> Result<Mapping, ConfigError> {
        let pos = |name: &str, v: f64| -> Result<(), ConfigError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(file, &format!("model.physical.{name}"), v, "must be finite and > 0"))
            }
        };
        pos("inertia_a", self.inertia_a)?;
        pos("inertia_b", self.inertia_b)?;
        pos("radius_a", self.radius_a)?;
        pos("radius_b", self.radius_b)?;
        pos("mesh_stiffness", self.mesh_stiffness)?;
        pos("stiffness_variation", self.stiffness_variation)?;
        pos("backlash", self.backlash)?;
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return Err(invalid(file, "model.physical.damping", self.damping, "must be finite and >= 0"));
        }
        if !self.torque_a.is_finite() {
            return Err(invalid(file, "model.physical.torque_a", self.torque_a, "must be finite"));
        }
        let m0 = self.inertia_a * self.inertia_b
            / (self.inertia_b * self.radius_a.powi(2) + self.inertia_a * self.radius_b.powi(2));
        let wn = (self.mesh_stiffness / m0).sqrt();
        let eps = self.stiffness_variation / (2.0 * self.mesh_stiffness);
        let mu = self.damping / (m0 * wn) / (2.0 * eps);
        let f0 = self.torque_a / self.radius_a / (self.mesh_stiffness * self.backlash);
        let ste = self.ste.iter().map(|e| e / self.backlash).collect();
        Ok(Mapping {
            equivalent_mass: m0,
            natural_frequency: wn,
            params: GearParams { eps, mu, f0, ste, backlash: 1.0 },
        })
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    #[serde(default = "default_harmonics")]
    pub harmonics: usize,
    #[serde(default = "one")]
    pub nu: usize,
    /// `"closed_form"` (default) or `"aft"` with `aft_samples`.
    #[serde(default)]
    pub assembly: AssemblyKind,
    #[serde(default = "default_aft")]
    pub aft_samples: usize,
    #[serde(default = "default_step_tol")]
    pub step_tol: f64,
    #[serde(default = "default_residual_tol")]
    pub residual_tol: f64,
    #[serde(default = "default_max_iter")]
    pub max_iter: usize,
    /// Largest coefficient size `max |a|` a continued branch may reach before
    /// it is cut (default: `20 (b + |f0| + 1)`, evaluated along the curve).
    #[serde(default)]
    pub amplitude_limit: Option<f64>,
    /// Generic models: where the Floquet multipliers are computed on switching
    /// times refined on the exact piecewise-linear flow (docs/theory.md 4.3.4.3).
    #[serde(default)]
    pub refine_switching: RefineSwitching,
    /// Threads that evaluate a curve's test functions and locate its events
    /// while the corrector runs ahead (`frc` and `param` studies; map rows
    /// always trace sequentially): `0` traces sequentially (for a task with
    /// one core); default one, two for refined generic curves.
    #[serde(default)]
    pub monitor_threads: Option<usize>,
    /// Largest continuation step of `frc`, `param` and `map` curves (in the
    /// arclength of the coefficients and the parameter; default 0.1). Two
    /// zeros of a test function closer than a step can hide between its
    /// points (docs/theory.md 4.1.4); shorter steps resolve narrower
    /// windows, at the cost of more points.
    #[serde(default)]
    pub max_step: Option<f64>,
}

/// Largest `[solver] monitor_threads`.
const MAX_MONITOR_THREADS: usize = 16;

/// Accepted `[solver] max_step` (and `spurgear frc --max-step`, Python
/// `max_step`). Shorter steps mean proportionally more points: a curve stops
/// at its point limit (20 000; a generic period-2 branch at 1000 times
/// `0.1 / max_step`), which its report states as the branch's stop.
pub const MAX_STEP_RANGE: std::ops::RangeInclusive<f64> = 1e-3..=1.0;

/// A largest step outside [`MAX_STEP_RANGE`] (NaN included): what it must be.
pub fn max_step_outside(max_step: Option<f64>) -> Option<String> {
    let (lo, hi) = (MAX_STEP_RANGE.start(), MAX_STEP_RANGE.end());
    max_step.filter(|m| !MAX_STEP_RANGE.contains(m)).map(|_| format!("must be in {lo}..={hi}"))
}

/// The continuation options of a curve with the largest step `max_step`
/// (`None`: the default 0.1); the first step is no longer than the largest.
pub fn continuation_options(max_step: Option<f64>) -> ihbm::ContinuationOptions {
    let d = ihbm::ContinuationOptions::default();
    match max_step {
        Some(m) => ihbm::ContinuationOptions { ds_max: m, ds_initial: d.ds_initial.min(m), ..d },
        None => d,
    }
}

/// `[solver] refine_switching`: which orbits of a generic model get their
/// multipliers on refined switching times (the series' are off by `O(N^-3)`
/// where impacts are strong).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RefineSwitching {
    /// None: the series' switching times everywhere.
    None,
    /// Point solves (`point`, `validate` studies); curves keep the series'.
    Points,
    /// Points, and every point and event trial of `frc` and `param` curves
    /// (about 2.4x the time of a curve whose points impact).
    #[default]
    Curves,
    /// Also the rows of `map` studies.
    All,
}

impl RefineSwitching {
    /// Refine the points of a curve (`map_row`: a map's row) under this setting?
    pub fn curves(self, map_row: bool) -> bool {
        match self {
            RefineSwitching::None | RefineSwitching::Points => false,
            RefineSwitching::Curves => !map_row,
            RefineSwitching::All => true,
        }
    }
}

/// Where a `param` study's continuation starts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// From the linear guess at the first parameter value.
    #[default]
    Linear,
    /// From the stable response of largest x_max among all coexisting ones.
    WorstStable,
}

/// How the nonlinear Galerkin terms are assembled (`[solver] assembly`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssemblyKind {
    /// Closed-form integrals over the contact intervals.
    #[default]
    ClosedForm,
    /// Alternating frequency-time on `aft_samples` points (the cross-check).
    Aft,
}
fn default_harmonics() -> usize {
    11
}
fn one() -> usize {
    1
}
fn default_aft() -> usize {
    256
}
fn default_step_tol() -> f64 {
    1e-7
}
fn default_residual_tol() -> f64 {
    1e-10
}
fn default_max_iter() -> usize {
    50
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            harmonics: 11,
            nu: 1,
            assembly: AssemblyKind::ClosedForm,
            aft_samples: 256,
            step_tol: 1e-7,
            residual_tol: 1e-10,
            max_iter: 50,
            amplitude_limit: None,
            refine_switching: RefineSwitching::Curves,
            monitor_threads: None,
            max_step: None,
        }
    }
}

/// One study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Study {
    /// IHBM solutions at listed frequencies.
    Point { name: String, omegas: Vec<f64> },
    /// Frequency-response curve by continuation; optionally with an RK45 sweep overlay.
    Frc {
        name: String,
        from: f64,
        to: f64,
        #[serde(default)]
        sweep_points: usize,
        /// Harmonics for this study (default: `solver.harmonics`).
        harmonics: Option<usize>,
        /// Period doublings of the curve switched to their period-2 branches
        /// at most (0: none; default [`PERIOD2_BRANCHES`] for a generic model,
        /// 1 for the spur pair: its first period doubling). A period doubling
        /// on a branch already traced is not switched again and not counted.
        #[serde(default)]
        period2_branches: Option<usize>,
    },
    /// Brute-force RK45 sweep up and down.
    Sweep { name: String, from: f64, to: f64, points: usize },
    /// Continuation in a model parameter at fixed Omega. `start = "linear"` (default)
    /// starts from the linear guess; `"worst_stable"` from the stable response of
    /// largest x_max among all coexisting ones at `omega` (found on the frequency-response curve).
    Param {
        name: String,
        parameter: String,
        omega: f64,
        from: f64,
        to: f64,
        #[serde(default)]
        start: Start,
    },
    /// Design map over `columns` frequencies in `[omega_from, omega_to]` and `rows`
    /// values of `parameter` in `[from, to]` (see [`crate::map`]).
    Map {
        name: String,
        parameter: String,
        from: f64,
        to: f64,
        rows: usize,
        omega_from: f64,
        omega_to: f64,
        columns: usize,
    },
    /// IHBM against RK45 (shooting and transient) at listed frequencies.
    Validate {
        name: String,
        omegas: Vec<f64>,
        /// Relative-error bound on x_max and x_min.
        rel_error: f64,
        /// The paper's published maxima at the same frequencies, shown side by side.
        #[serde(default)]
        paper_max: Vec<f64>,
        /// Harmonics for this study (default: `solver.harmonics`).
        harmonics: Option<usize>,
    },
    /// Bifurcation diagram: stroboscopic RK45 sweeps up and down over `points`
    /// frequencies in `[from, to]`, each classified, with the IHBM branch drawn over it.
    Bifurcation {
        name: String,
        from: f64,
        to: f64,
        points: usize,
        /// Stroboscopic samples recorded per frequency.
        #[serde(default = "default_samples")]
        samples: usize,
        /// Most transient periods per frequency (fewer once the map settles).
        #[serde(default = "default_bifurcation_transient")]
        transient: usize,
        /// Trace the IHBM frequency response over the same range and draw it over the diagram.
        #[serde(default = "yes")]
        ihbm: bool,
    },
    /// Lyapunov spectrum (all `2n` exponents, Benettin) at listed frequencies.
    Lyapunov {
        name: String,
        omegas: Vec<f64>,
        #[serde(default = "default_lyapunov_periods")]
        periods: usize,
        #[serde(default = "default_lyapunov_transient")]
        transient: usize,
    },
    /// Basins of attraction at `omega` over `x` (coordinate `coordinate`) and
    /// `v` (its velocity), the rest of the state at the static equilibrium.
    Basins {
        name: String,
        omega: f64,
        x: [f64; 2],
        v: [f64; 2],
        /// Nodes `[along x, along v]`.
        grid: [usize; 2],
        #[serde(default)]
        coordinate: usize,
    },
    /// Poincare section, phase portrait and amplitude spectrum of the steady response at `omega`.
    Poincare {
        name: String,
        omega: f64,
        /// Stroboscopic points of the section.
        #[serde(default = "default_section_points")]
        periods: usize,
        #[serde(default = "default_lyapunov_transient")]
        transient: usize,
    },
}

fn default_samples() -> usize {
    64
}
fn default_bifurcation_transient() -> usize {
    600
}
fn yes() -> bool {
    true
}
fn default_lyapunov_periods() -> usize {
    1000
}
fn default_lyapunov_transient() -> usize {
    200
}
fn default_section_points() -> usize {
    1000
}

impl Study {
    pub fn name(&self) -> &str {
        match self {
            Study::Point { name, .. }
            | Study::Frc { name, .. }
            | Study::Sweep { name, .. }
            | Study::Param { name, .. }
            | Study::Map { name, .. }
            | Study::Validate { name, .. }
            | Study::Bifurcation { name, .. }
            | Study::Lyapunov { name, .. }
            | Study::Basins { name, .. }
            | Study::Poincare { name, .. } => name,
        }
    }
}

fn invalid(file: &str, field: &str, value: impl std::fmt::Display, expected: &str) -> ConfigError {
    ConfigError::Invalid { file: file.into(), field: field.into(), value: value.to_string(), expected: expected.into() }
}

/// Parse a model parameter name (`mu`, `f0`, `eps`, `backlash`, `ste1`, ...).
pub fn parse_parameter(s: &str) -> Option<Parameter> {
    Parameter::from_name(s).filter(|p| !matches!(p, Parameter::Ste(j) if *j > MAX_STE))
}

/// A model that is not the spur pair, run on the generic solvers.
#[derive(Debug, Clone, PartialEq)]
pub struct GenericModel {
    /// `general`, `idler` or `geared_rotor`.
    pub kind: &'static str,
    pub model: gearmodel::Model,
    /// How a physical model was scaled (empty for `general`).
    pub mapping: Vec<String>,
}

/// A validated configuration, ready to run.
#[derive(Debug, Clone)]
pub struct Validated {
    pub config: Config,
    /// `Some`: the model is not the spur pair and every study runs on the
    /// generic solvers; `None`: the spur pair of `params`.
    pub generic: Option<GenericModel>,
    /// `(k, n)`: run shard k of n of every map study (1-based; `(1, 1)` = all).
    pub shard: (usize, usize),
    pub params: GearParams,
    pub mapping: Option<Mapping>,
    pub solve: ihbm::SolveOptions,
}

impl Config {
    /// Read and validate a config file.
    pub fn load(path: &Path) -> Result<Validated, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io { file: file.clone(), source })?;
        Self::parse(&text, &file)
    }

    /// Parse and validate TOML text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Validated, ConfigError> {
        let config: Config =
            toml::from_str(text).map_err(|e| ConfigError::Parse { file: file.into(), message: e.to_string() })?;
        config.validate(file)
    }

    pub fn validate(self, file: &str) -> Result<Validated, ConfigError> {
        let (params, mapping, generic) = resolve_model(&self.model, file)?;
        check_params(&params, file)?;
        let s = &self.solver;
        if s.harmonics == 0 || s.harmonics > MAX_HARMONICS {
            return Err(invalid(file, "solver.harmonics", s.harmonics, &format!("must be in 1..={MAX_HARMONICS}")));
        }
        if s.nu == 0 || s.nu > MAX_NU {
            return Err(invalid(file, "solver.nu", s.nu, &format!("must be in 1..={MAX_NU}")));
        }
        let assembly = match s.assembly {
            AssemblyKind::ClosedForm => Assembly::ClosedForm,
            AssemblyKind::Aft => {
                if s.aft_samples < 4 || s.aft_samples > MAX_AFT_SAMPLES {
                    return Err(invalid(
                        file,
                        "solver.aft_samples",
                        s.aft_samples,
                        &format!("must be in 4..={MAX_AFT_SAMPLES}"),
                    ));
                }
                Assembly::Aft { samples: s.aft_samples }
            }
        };
        for (name, v) in [("solver.step_tol", s.step_tol), ("solver.residual_tol", s.residual_tol)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(file, name, v, "must be finite and > 0"));
            }
        }
        if let Some(a) = s.amplitude_limit {
            if !(a.is_finite() && a > 0.0) {
                return Err(invalid(file, "solver.amplitude_limit", a, "must be finite and > 0"));
            }
        }
        if let Some(t) = s.monitor_threads.filter(|&t| t > MAX_MONITOR_THREADS) {
            return Err(invalid(file, "solver.monitor_threads", t, "must be in 0..=16"));
        }
        if let Some((m, expected)) = s.max_step.zip(max_step_outside(s.max_step)) {
            return Err(invalid(file, "solver.max_step", m, &expected));
        }
        if s.max_iter == 0 || s.max_iter > 10_000 {
            return Err(invalid(file, "solver.max_iter", s.max_iter, "must be in 1..=10000"));
        }
        if self.studies.is_empty() {
            return Err(invalid(file, "study", "[]", "at least one [[study]] is needed"));
        }
        let checker = StudyChecker { file, params: &params, generic: generic.as_ref() };
        let mut names = std::collections::HashSet::new();
        for (i, st) in self.studies.iter().enumerate() {
            checker.check_name(i, st.name(), &mut names)?;
            checker.check(i, st)?;
        }
        let solve = ihbm::SolveOptions {
            harmonics: s.harmonics,
            nu: s.nu,
            assembly,
            newton: ihbm::NewtonOptions {
                step_tol: s.step_tol,
                residual_tol: s.residual_tol,
                max_iter: s.max_iter,
                ..Default::default()
            },
            ..Default::default()
        };
        Ok(Validated { config: self, generic, params, mapping, solve, shard: (1, 1) })
    }
}

/// The checks of one `[[study]]` table, each error naming `study[i].field`.
struct StudyChecker<'a> {
    file: &'a str,
    params: &'a GearParams,
    generic: Option<&'a GenericModel>,
}

impl StudyChecker<'_> {
    fn invalid(&self, i: usize, field: &str, value: impl std::fmt::Display, expected: &str) -> ConfigError {
        invalid(self.file, &format!("study[{i}].{field}"), value, expected)
    }

    fn check_name(
        &self,
        i: usize,
        name: &str,
        names: &mut std::collections::HashSet<String>,
    ) -> Result<(), ConfigError> {
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return Err(self.invalid(i, "name", format!("{name:?}"), "must be non-empty, letters, digits, '_' or '-'"));
        }
        if !names.insert(name.to_string()) {
            return Err(self.invalid(i, "name", name, "study names must be unique"));
        }
        Ok(())
    }

    fn omega_ok(&self, i: usize, f: &str, v: f64) -> Result<(), ConfigError> {
        if (OMEGA_MIN..=OMEGA_MAX).contains(&v) {
            Ok(())
        } else {
            Err(self.invalid(i, f, v, &format!("frequency must be in {OMEGA_MIN}..={OMEGA_MAX}")))
        }
    }

    fn omegas_ok(&self, i: usize, omegas: &[f64], most: usize) -> Result<(), ConfigError> {
        if omegas.is_empty() || omegas.len() > most {
            return Err(self.invalid(i, "omegas", omegas.len(), &format!("need 1 to {most} frequencies")));
        }
        omegas.iter().try_for_each(|w| self.omega_ok(i, "omegas", *w))
    }

    /// A non-empty frequency range inside the supported one.
    fn omega_range(&self, i: usize, from: f64, to: f64) -> Result<(), ConfigError> {
        self.range(i, from, to)?;
        self.omega_ok(i, "from", from)?;
        self.omega_ok(i, "to", to)
    }

    fn range(&self, i: usize, from: f64, to: f64) -> Result<(), ConfigError> {
        if !(from.is_finite() && to.is_finite()) {
            return Err(self.invalid(i, "from/to", format!("{from} .. {to}"), "must be finite"));
        }
        if from == to {
            return Err(self.invalid(i, "from/to", format!("{from} .. {to}"), "the range is empty"));
        }
        Ok(())
    }

    fn count_in(&self, i: usize, field: &str, v: usize, lo: usize, hi: usize) -> Result<(), ConfigError> {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.invalid(i, field, v, &format!("must be in {lo}..={hi}")))
        }
    }

    fn harmonics_ok(&self, i: usize, harmonics: &Option<usize>) -> Result<(), ConfigError> {
        match harmonics {
            Some(n) => self.count_in(i, "harmonics", *n, 1, MAX_HARMONICS),
            None => Ok(()),
        }
    }

    /// A model parameter to vary, with both range ends valid values of it.
    fn param_range(&self, i: usize, parameter: &str, from: f64, to: f64) -> Result<(), ConfigError> {
        let at = |f: &str| format!("study[{i}].{f}");
        if let Some(g) = self.generic {
            return generic_param_range(g, parameter, from, to, self.file, &at).map(|_| ());
        }
        let par = match parse_parameter(parameter) {
            Some(Parameter::Omega) | None => {
                return Err(self.invalid(i, "parameter", parameter, "expected mu, f0, eps, backlash or steJ"));
            }
            Some(p) => p,
        };
        self.range(i, from, to)?;
        for (name, v) in [("from", from), ("to", to)] {
            let mut q = self.params.clone();
            q.set(par, v);
            check_params(&q, self.file)
                .map_err(|_| self.invalid(i, name, v, &format!("not a valid value of {parameter}")))?;
        }
        Ok(())
    }

    fn check(&self, i: usize, st: &Study) -> Result<(), ConfigError> {
        match st {
            Study::Point { omegas, .. } => self.omegas_ok(i, omegas, MAX_POINTS),
            Study::Frc { from, to, sweep_points, harmonics, period2_branches, .. } => {
                self.harmonics_ok(i, harmonics)?;
                self.omega_range(i, *from, *to)?;
                if *sweep_points == 1 || *sweep_points > 2000 {
                    return Err(self.invalid(i, "sweep_points", sweep_points, "0 (no sweep) or 2..=2000"));
                }
                if let Some(k) = period2_branches.filter(|&k| k > MAX_PERIOD2_BRANCHES) {
                    return Err(self.invalid(i, "period2_branches", k, &format!("0..={MAX_PERIOD2_BRANCHES}")));
                }
                Ok(())
            }
            Study::Sweep { from, to, points, .. } => {
                self.omega_range(i, *from, *to)?;
                self.count_in(i, "points", *points, 2, 2000)
            }
            Study::Param { parameter, omega, from, to, .. } => {
                self.param_range(i, parameter, *from, *to)?;
                self.omega_ok(i, "omega", *omega)
            }
            Study::Map { parameter, from, to, rows, omega_from, omega_to, columns, .. } => {
                self.param_range(i, parameter, *from, *to)?;
                self.omega_ok(i, "omega_from", *omega_from)?;
                self.omega_ok(i, "omega_to", *omega_to)?;
                if !(omega_from < omega_to) {
                    let range = format!("{omega_from} .. {omega_to}");
                    return Err(self.invalid(i, "omega_from/omega_to", range, "need omega_from < omega_to"));
                }
                self.count_in(i, "rows", *rows, 1, 1000)?;
                self.count_in(i, "columns", *columns, 2, 4000)
            }
            Study::Validate { omegas, rel_error, paper_max, harmonics, .. } => {
                self.harmonics_ok(i, harmonics)?;
                self.omegas_ok(i, omegas, 1000)?;
                if !(rel_error.is_finite() && *rel_error > 0.0) {
                    return Err(self.invalid(i, "rel_error", rel_error, "must be finite and > 0"));
                }
                if !paper_max.is_empty() && paper_max.len() != omegas.len() {
                    return Err(self.invalid(i, "paper_max", paper_max.len(), "must list one value per omega"));
                }
                Ok(())
            }
            Study::Bifurcation { from, to, points, samples, transient, .. } => {
                self.omega_range(i, *from, *to)?;
                self.count_in(i, "points", *points, 2, 2000)?;
                self.count_in(i, "samples", *samples, 2, 10_000)?;
                self.count_in(i, "transient", *transient, 0, 1_000_000)
            }
            Study::Lyapunov { omegas, periods, transient, .. } => {
                self.omegas_ok(i, omegas, 1000)?;
                self.count_in(i, "periods", *periods, 20, 1_000_000)?;
                self.count_in(i, "transient", *transient, 0, 1_000_000)
            }
            Study::Basins { omega, x, v, grid, coordinate, .. } => {
                self.check_basins(i, *omega, [x, v], grid, *coordinate)
            }
            Study::Poincare { omega, periods, transient, .. } => {
                self.omega_ok(i, "omega", *omega)?;
                self.count_in(i, "periods", *periods, 16, 1_000_000)?;
                self.count_in(i, "transient", *transient, 0, 1_000_000)
            }
        }
    }

    fn check_basins(
        &self,
        i: usize,
        omega: f64,
        [x, v]: [&[f64; 2]; 2],
        grid: &[usize; 2],
        coordinate: usize,
    ) -> Result<(), ConfigError> {
        self.omega_ok(i, "omega", omega)?;
        for (field, r) in [("x", x), ("v", v)] {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                return Err(self.invalid(i, field, format!("{r:?}"), "need two finite values, first < second"));
            }
        }
        if grid.iter().any(|k| !(2..=2000).contains(k)) {
            return Err(self.invalid(i, "grid", format!("{grid:?}"), "both node counts in 2..=2000"));
        }
        let dof = self.generic.map_or(1, |g| g.model.dof());
        if coordinate >= dof {
            let why = format!("must be below {dof}, the model's coordinates");
            return Err(self.invalid(i, "coordinate", coordinate, &why));
        }
        Ok(())
    }
}

/// The model of a config: the spur pair (dimensionless or physical, or a
/// `[model.general]` that is exactly a spur pair) or a generic model.
fn resolve_model(
    m: &ModelConfig,
    file: &str,
) -> Result<(GearParams, Option<Mapping>, Option<GenericModel>), ConfigError> {
    let spur_fields = m.eps.is_some() || m.mu.is_some() || m.f0.is_some() || m.ste.is_some() || m.backlash.is_some();
    let kinds = [spur_fields, m.physical.is_some(), m.general.is_some(), m.idler.is_some(), m.geared_rotor.is_some()];
    if kinds.iter().filter(|&&k| k).count() > 1 {
        return Err(invalid(
            file,
            "model",
            "several kinds",
            "give one of: dimensionless fields, [model.physical], [model.general], [model.idler], [model.geared_rotor]",
        ));
    }
    let model_err = |prefix: &str| {
        let prefix = prefix.to_string();
        move |e: gearmodel::ModelError| ConfigError::Model { file: file.into(), source: e.prefixed(&prefix) }
    };
    let generic = |kind: &'static str, model: gearmodel::Model, mapping: Vec<String>| {
        Ok((GearParams::baseline(), None, Some(GenericModel { kind, model, mapping })))
    };
    if let Some(g) = &m.general {
        let model = g.clone().validated().map_err(model_err("model.general"))?;
        return match spur_form(&model) {
            Some(p) => Ok((p, None, None)),
            None => generic("general", model, Vec::new()),
        };
    }
    if let Some(i) = &m.idler {
        let (model, map) = i.to_model().map_err(model_err("model.idler"))?;
        return generic("idler", model, map.lines);
    }
    if let Some(r) = &m.geared_rotor {
        let (model, map) = r.to_model().map_err(model_err("model.geared_rotor"))?;
        return generic("geared_rotor", model, map.lines);
    }
    match &m.physical {
        Some(ph) => {
            let map = ph.to_dimensionless(file)?;
            Ok((map.params.clone(), Some(map), None))
        }
        None => {
            let b = GearParams::baseline();
            let p = GearParams {
                eps: m.eps.unwrap_or(b.eps),
                mu: m.mu.unwrap_or(b.mu),
                f0: m.f0.unwrap_or(b.f0),
                ste: m.ste.clone().unwrap_or(b.ste),
                backlash: m.backlash.unwrap_or(b.backlash),
            };
            Ok((p, None, None))
        }
    }
}

/// `x` or one of its nearest neighbours (within 4 ulps) for which `forward`
/// gives exactly `target`.
fn exact_preimage(x: f64, target: f64, forward: impl Fn(f64) -> f64) -> Option<f64> {
    let mut up = x;
    let mut down = x;
    for _ in 0..=4 {
        if forward(up) == target {
            return Some(up);
        }
        if forward(down) == target {
            return Some(down);
        }
        up = f64::from_bits(if up >= 0.0 { up.to_bits() + 1 } else { up.to_bits() - 1 });
        down = f64::from_bits(if down > 0.0 { down.to_bits() - 1 } else { down.to_bits() + 1 });
    }
    None
}

/// The spur pair a generic model is, bit for bit, if it is one: then the
/// config runs on the spur pair's solvers and gives the files a `[model]`
/// config gives.
pub fn spur_form(m: &gearmodel::Model) -> Option<GearParams> {
    let e = m.elements.first()?;
    let simple = m.dof() == 1 && m.elements.len() == 1 && e.gap > 0.0 && e.damping == 0.0 && e.ste.is_empty();
    if !simple || e.stiffness_harmonics.len() != 1 || e.stiffness_harmonics[0].harmonic != 1 {
        return None;
    }
    let eps = e.stiffness_harmonics[0].eps;
    let c = m.damping[0][0];
    let mu = if eps != 0.0 { exact_preimage(c / (2.0 * eps), c, |mu| 2.0 * eps * mu)? } else { return None };
    let mut ste = Vec::new();
    for (j, f) in m.forcing.iter().enumerate() {
        if f.harmonic != j + 1 || f.omega2_cos.len() != 1 {
            return None;
        }
        let (jf, u) = ((j + 1) as f64, f.omega2_cos[0]);
        ste.push(exact_preimage(-u / (jf * jf), u, |fj| -jf * jf * fj)?);
    }
    let p = GearParams { eps, mu, f0: m.load[0], ste, backlash: e.gap };
    let mut back = gearmodel::Model::spur_pair(&p);
    back.elements[0].name = e.name.clone();
    back.spur_mu = m.spur_mu;
    (back == *m).then_some(p)
}

/// A generic model's parameter to vary, with both range ends valid values of it.
fn generic_param_range(
    g: &GenericModel,
    parameter: &str,
    from: f64,
    to: f64,
    file: &str,
    at: &dyn Fn(&str) -> String,
) -> Result<gearmodel::ModelParam, ConfigError> {
    let par = gearmodel::ModelParam::parse(parameter, &g.model)
        .map_err(|e| invalid(file, &at("parameter"), parameter, &e.to_string()))?;
    if par == gearmodel::ModelParam::Omega {
        return Err(invalid(file, &at("parameter"), parameter, "a model parameter, not omega"));
    }
    if !(from.is_finite() && to.is_finite()) || from == to {
        return Err(invalid(file, &at("from/to"), format!("{from} .. {to}"), "a finite, non-empty range"));
    }
    for (name, v) in [("from", from), ("to", to)] {
        let mut m = g.model.clone();
        m.set(par, v);
        m.validated().map_err(|e| invalid(file, &at(name), v, &format!("not a valid value of {parameter}: {e}")))?;
    }
    Ok(par)
}

/// Field-by-field validation of model parameters.
pub fn check_params(p: &GearParams, file: &str) -> Result<(), ConfigError> {
    for (name, v) in [("model.eps", p.eps), ("model.mu", p.mu), ("model.f0", p.f0), ("model.backlash", p.backlash)] {
        if !v.is_finite() {
            return Err(invalid(file, name, v, "must be finite"));
        }
    }
    if p.ste.len() > MAX_STE {
        return Err(invalid(
            file,
            "model.ste",
            format!("{} entries", p.ste.len()),
            &format!("at most {MAX_STE} STE harmonics"),
        ));
    }
    for (j, v) in p.ste.iter().enumerate() {
        if !v.is_finite() {
            return Err(invalid(file, &format!("model.ste[{j}]"), v, "must be finite"));
        }
    }
    if p.mu < 0.0 {
        return Err(invalid(file, "model.mu", p.mu, "damping must be >= 0"));
    }
    if p.backlash <= 0.0 {
        return Err(invalid(file, "model.backlash", p.backlash, "half-backlash must be > 0"));
    }
    if p.eps.abs() >= 0.5 {
        return Err(invalid(file, "model.eps", p.eps, "|eps| must be < 0.5 (positive mesh stiffness)"));
    }
    Ok(())
}
