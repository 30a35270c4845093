//! The `spurgear` command line (clap). Exit codes: 0 success (every validation
//! bound holds), 1 a validation bound failed, 2 bad input, 3 a computation failed.
//! [`main_with`] is the whole program minus the process exit, so it can be
//! driven in-process (the argv fuzz test does).

use crate::config::{check_params, Config, MAX_HARMONICS, MAX_NU, OMEGA_MAX, OMEGA_MIN};
use clap::{Args, Parser, Subcommand};
use ihbm::{GearParams, SolveOptions};
use std::ffi::OsString;
use std::path::PathBuf;

const OVERVIEW: &str = "Nonlinear dynamics of a spur-gear pair with backlash: exact IHBM (harmonic balance with \
closed-form contact integrals, continuation, Floquet stability) checked against RK45 time integration.

All quantities are dimensionless: Omega = mesh frequency / natural frequency, x = dynamic transmission \
error in the model's length unit (the half-backlash for a [model.physical] config). Model flags default to the paper's baseline (eps 0.05, mu 0.2, f0 0.9, \
ste 0.05,0.02,0.01, backlash 1).

Exit codes: 0 success, 1 a validation bound failed, 2 bad input, 3 a computation failed.";

const EXAMPLES: &str = "Examples:
  spurgear solve --omega 1.0 --mu 0.1
  spurgear frc --from 0.2 --to 2.0 --csv curve.csv
  spurgear run configs/paper.toml --out out/paper";

/// The `spurgear` command line.
#[derive(Parser)]
#[command(
    name = "spurgear",
    version,
    about = "Nonlinear dynamics of spur gears with backlash: exact IHBM and RK45",
    long_about = OVERVIEW,
    after_help = EXAMPLES
)]
pub struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
pub enum Cmd {
    /// Run every study of a TOML config; writes report.md, CSV, JSON and SVG into --out.
    Run {
        /// The TOML config (model, solver and studies), e.g. configs/paper.toml.
        config: PathBuf,
        /// Output directory, created if missing; must be a writable directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Print neither the study sections nor the progress bars (default: print them).
        #[arg(long)]
        quiet: bool,
        /// Run only shard K of N of every map study (rows i with i % N == K - 1), e.g. 2/3 (default: all rows).
        #[arg(long, conflicts_with = "shard_from_env")]
        shard: Option<String>,
        /// Take the shard K/N from the Slurm job array task (SLURM_ARRAY_TASK_ID with
        /// SLURM_ARRAY_TASK_MIN/MAX or SLURM_ARRAY_TASK_COUNT); implies --resume for the shard's own
        /// checkpoints, so a requeued task continues (default: off).
        #[arg(long)]
        shard_from_env: bool,
        /// Continue an interrupted run from the checkpoints in OUT/.checkpoint (default: start over).
        #[arg(long)]
        resume: bool,
    },
    /// Merge the shard files of the map studies written by `run --shard K/N`
    /// into the files of an unsharded run (cells, boundary, curves, plot).
    Merge {
        /// The config the shards were run with.
        config: PathBuf,
        /// Directory holding the shard files; the merged files are written there too.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Only the map study of this name (default: every map study of the config).
        #[arg(long)]
        name: Option<String>,
        /// Number of shards N the map was run in, 1..=10000 (required).
        #[arg(long)]
        shards: usize,
    },
    /// Write (and with --submit, submit) a Slurm job array running the shards of
    /// the map studies and a merge job depending on it (`--dependency=afterok`).
    Slurm {
        /// The TOML config; it is copied into --out so the jobs do not depend on the submitting shell.
        config: PathBuf,
        /// Number of shards N = array tasks, 1..=10000 (required).
        #[arg(long)]
        shards: usize,
        /// Directory for the config copy, the batch scripts, the shard files and the merged files (created if missing).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Slurm partition of both jobs (default: the cluster's default partition).
        #[arg(long)]
        partition: Option<String>,
        /// Time limit of each job, HH:MM:SS (default: the partition's limit).
        #[arg(long)]
        time: Option<String>,
        /// CPUs per array task, 1..=4096; the task's rayon threads follow it (default: Slurm's, usually 1).
        #[arg(long)]
        cpus_per_task: Option<usize>,
        /// Memory per job, e.g. 4G (default: the partition's).
        #[arg(long)]
        mem: Option<String>,
        /// Submit both jobs with sbatch and print their ids (default: only write the scripts).
        #[arg(long)]
        submit: bool,
    },
    /// One IHBM periodic solution.
    Solve {
        #[command(flatten)]
        model: ModelArgs,
        /// Forcing (mesh) frequency Omega, dimensionless, 0.01..=100 (required).
        #[arg(long)]
        omega: f64,
        /// Print one JSON object instead of text (default: text).
        #[arg(long)]
        json: bool,
    },
    /// A frequency-response curve by continuation.
    Frc {
        #[command(flatten)]
        model: ModelArgs,
        /// First frequency Omega of the curve, dimensionless, 0.01..=100 (required).
        #[arg(long)]
        from: f64,
        /// Last frequency Omega of the curve, dimensionless, 0.01..=100 (required).
        #[arg(long)]
        to: f64,
        /// Largest continuation step, 0.001..=1; shorter steps resolve events closer together (default: `[solver] max_step` of --config, else 0.1).
        #[arg(long)]
        max_step: Option<f64>,
        /// Also write the curve points to this CSV file (default: none).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Print points and events as one JSON object instead of text (default: text).
        #[arg(long)]
        json: bool,
    },
    /// Speed, measured side by side in this run: IHBM curve vs RK45 sweep, closed form vs AFT, cost vs N.
    Bench {
        /// Print the measurements as JSON instead of a table (default: table).
        #[arg(long)]
        json: bool,
        /// Fewer repetitions and a coarser sweep (default: full measurement).
        #[arg(long)]
        quick: bool,
    },
    /// Lyapunov exponents (Benettin, all 2n) of the motion from the static equilibrium, with error bars and a classification.
    Lyapunov {
        #[command(flatten)]
        model: ModelArgs,
        /// Forcing (mesh) frequency Omega, dimensionless, 0.01..=100 (required).
        #[arg(long)]
        omega: f64,
        /// Forcing periods averaged (in 10 blocks for the error bars), 20..=1000000.
        #[arg(long, default_value_t = 1000)]
        periods: usize,
        /// Forcing periods discarded first as the transient, 0..=1000000.
        #[arg(long, default_value_t = 200)]
        transient: usize,
        /// Print one JSON object instead of text (default: text).
        #[arg(long)]
        json: bool,
    },
    /// Bifurcation diagram: stroboscopic samples of RK45 sweeps up and down, each frequency classified.
    Bifurcation {
        #[command(flatten)]
        model: ModelArgs,
        /// First frequency Omega, dimensionless, 0.01..=100 (required).
        #[arg(long)]
        from: f64,
        /// Last frequency Omega, dimensionless, 0.01..=100 (required).
        #[arg(long)]
        to: f64,
        /// Frequencies per direction, 2..=2000 (required).
        #[arg(long)]
        points: usize,
        /// Stroboscopic samples recorded per frequency after the transient, 2..=10000 (default: 64).
        #[arg(long, default_value_t = 64)]
        samples: usize,
        /// Print one JSON object instead of text (default: text).
        #[arg(long)]
        json: bool,
    },
    /// Basins of attraction over initial (x, v) of one coordinate, each cell labelled by its attractor, matched to the IHBM orbits.
    Basins {
        #[command(flatten)]
        model: ModelArgs,
        /// Forcing (mesh) frequency Omega, dimensionless, 0.01..=100 (required).
        #[arg(long)]
        omega: f64,
        /// Range of the initial position A,B (required; write a leading minus as --x=-4,6).
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        x: Vec<f64>,
        /// Range of the initial velocity C,D (required; --v=-6,6).
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        v: Vec<f64>,
        /// Grid nodes NX,NV along x and v, each 2..=2000 (required).
        #[arg(long, value_delimiter = ',')]
        grid: Vec<usize>,
        /// The coordinate whose position and velocity are varied; the rest of the state is the static equilibrium (default: 0).
        #[arg(long, default_value_t = 0)]
        coordinate: usize,
        /// Print one JSON object instead of text (default: text).
        #[arg(long)]
        json: bool,
    },
    /// RK45 time history and steady state from the static equilibrium.
    Simulate {
        #[command(flatten)]
        model: ModelArgs,
        /// Forcing (mesh) frequency Omega, dimensionless, 0.01..=100 (required).
        #[arg(long)]
        omega: f64,
        /// Longest transient integrated while looking for a periodic orbit, in forcing periods, 1..=100000.
        #[arg(long, default_value_t = 2000)]
        periods: usize,
        /// Also write one period of the steady orbit (t, x, v; 401 samples) to this CSV file (default: none).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Print one JSON object instead of text (default: text).
        #[arg(long)]
        json: bool,
    },
}

/// Model and solver flags shared by `solve`, `frc` and `simulate`.
#[derive(Args)]
pub struct ModelArgs {
    /// Take the model and the `[solver]` options from this TOML config, as its studies use them; the flags below override them (default: baseline).
    #[arg(long)]
    config: Option<PathBuf>,
    /// `config` read and validated, once for all the questions a command asks of it.
    #[arg(skip)]
    loaded: std::cell::OnceCell<crate::config::Validated>,
    /// Mesh stiffness variation eps, dimensionless, |eps| < 1/2 (default: 0.05).
    #[arg(long, allow_negative_numbers = true)]
    eps: Option<f64>,
    /// Damping ratio mu, dimensionless, >= 0; the damping term is 2 eps mu x' (default: 0.2).
    #[arg(long, allow_negative_numbers = true)]
    mu: Option<f64>,
    /// Mean load f0, the static mesh deflection, dimensionless (default: 0.9).
    #[arg(long, allow_negative_numbers = true)]
    f0: Option<f64>,
    /// STE harmonic amplitudes f_1,f_2,..., comma separated, dimensionless, at most 64 (default: 0.05,0.02,0.01).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    ste: Option<Vec<f64>>,
    /// Half-backlash b, dimensionless, > 0 (default: 1).
    #[arg(long, allow_negative_numbers = true)]
    backlash: Option<f64>,
    /// Number of harmonics N of the IHBM series, 1..=512 (default: 11).
    #[arg(long)]
    harmonics: Option<usize>,
    /// Subharmonic order nu: look for orbits of nu forcing periods, 1..=16 (default: 1).
    #[arg(long)]
    nu: Option<usize>,
}

pub(crate) enum Fail {
    Input(String),
    Compute(String),
}

impl ModelArgs {
    /// `--config`, read and validated on the first call; `None` without one.
    fn loaded_config(&self) -> Result<Option<&crate::config::Validated>, Fail> {
        let Some(path) = &self.config else { return Ok(None) };
        if let Some(v) = self.loaded.get() {
            return Ok(Some(v));
        }
        let v = Config::load(path).map_err(|e| Fail::Input(e.to_string()))?;
        Ok(Some(self.loaded.get_or_init(|| v)))
    }

    /// The generic model of `--config` when it is not the spur pair (spur-pair flags are then refused).
    fn generic(&self) -> Result<Option<(crate::config::GenericModel, SolveOptions)>, Fail> {
        let (Some(path), Some(v)) = (&self.config, self.loaded_config()?) else { return Ok(None) };
        let Some(g) = v.generic.clone() else { return Ok(None) };
        let spur_flag = [self.eps, self.mu, self.f0, self.backlash].iter().any(Option::is_some) || self.ste.is_some();
        if spur_flag {
            return Err(Fail::Input(format!(
                "--eps/--mu/--f0/--ste/--backlash apply to the spur pair; {} holds the {} model",
                path.display(),
                g.kind
            )));
        }
        let mut o = v.solve.clone();
        self.apply_solver_flags(&mut o)?;
        Ok(Some((g, o)))
    }

    fn apply_solver_flags(&self, o: &mut SolveOptions) -> Result<(), Fail> {
        if let Some(n) = self.harmonics {
            if n == 0 || n > MAX_HARMONICS {
                return Err(Fail::Input(format!("--harmonics {n}: must be in 1..={MAX_HARMONICS}")));
            }
            o.harmonics = n;
        }
        if let Some(nu) = self.nu {
            if nu == 0 || nu > MAX_NU {
                return Err(Fail::Input(format!("--nu {nu}: must be in 1..={MAX_NU}")));
            }
            o.nu = nu;
        }
        Ok(())
    }

    fn resolve(&self) -> Result<(GearParams, SolveOptions), Fail> {
        let (mut p, mut o) = match self.loaded_config()? {
            Some(v) => (v.params.clone(), v.solve.clone()),
            None => (GearParams::baseline(), SolveOptions::default()),
        };
        if let Some(v) = self.eps {
            p.eps = v;
        }
        if let Some(v) = self.mu {
            p.mu = v;
        }
        if let Some(v) = self.f0 {
            p.f0 = v;
        }
        if let Some(v) = &self.ste {
            p.ste = v.clone();
        }
        if let Some(v) = self.backlash {
            p.backlash = v;
        }
        check_params(&p, "command line").map_err(|e| Fail::Input(e.to_string()))?;
        self.apply_solver_flags(&mut o)?;
        Ok((p, o))
    }
}

fn frequency(name: &str, v: f64) -> Result<(), Fail> {
    if (OMEGA_MIN..=OMEGA_MAX).contains(&v) {
        Ok(())
    } else {
        Err(Fail::Input(format!("--{name} {v}: frequency must be in {OMEGA_MIN}..={OMEGA_MAX}")))
    }
}

/// A `--csv FILE` that cannot be written is bad input, found before the computation.
fn csv_target(path: Option<&std::path::Path>) -> Result<(), Fail> {
    match path {
        Some(p) => crate::output::prepare_out_file(p).map_err(|e| Fail::Input(format!("--csv {e}"))),
        None => Ok(()),
    }
}

fn pair(c: (f64, f64)) -> [f64; 2] {
    [c.0, c.1]
}

/// `frc --json` of the spur pair: `{events: [{detail, kind, omega, x_max,
/// x_min}], points: [{a0, floquet_multipliers, omega, regime, stable,
/// x_max, x_min}], stop}`, the keys in the sorted order the format has
/// always had (it was printed from `serde_json` maps).
#[derive(serde::Serialize)]
struct FrcJson<'a> {
    events: Vec<FrcEventJson<'a>>,
    points: Vec<FrcPointJson>,
    stop: String,
}

#[derive(serde::Serialize)]
struct FrcEventJson<'a> {
    detail: &'a str,
    kind: ihbm::EventKind,
    omega: f64,
    x_max: f64,
    x_min: f64,
}

#[derive(serde::Serialize)]
struct FrcPointJson {
    a0: f64,
    floquet_multipliers: [[f64; 2]; 2],
    omega: f64,
    regime: &'static str,
    stable: bool,
    x_max: f64,
    x_min: f64,
}

impl<'a> FrcJson<'a> {
    fn of(c: &'a ihbm::Curve) -> Self {
        let events = c
            .events
            .iter()
            .map(|e| FrcEventJson { detail: &e.detail, kind: e.kind, omega: e.omega, x_max: e.x_max, x_min: e.x_min })
            .collect();
        let points = c
            .points
            .iter()
            .map(|q| FrcPointJson {
                a0: q.a0,
                floquet_multipliers: [pair(q.multipliers[0]), pair(q.multipliers[1])],
                omega: q.omega,
                regime: q.regime.as_str(),
                stable: q.stable,
                x_max: q.x_max,
                x_min: q.x_min,
            })
            .collect();
        FrcJson { events, points, stop: format!("{:?}", c.stop) }
    }
}

/// `v` as one line of JSON on stdout, in one write (a `println!` of a long
/// line goes out in 1 KiB pieces through stdout's line buffer).
pub(crate) fn print_json(v: &impl serde::Serialize) -> Result<(), Fail> {
    use std::io::Write;
    let mut line = serde_json::to_vec(v).map_err(|e| Fail::Compute(e.to_string()))?;
    line.push(b'\n');
    std::io::stdout().lock().write_all(&line).map_err(|e| Fail::Compute(format!("stdout: {e}")))
}

/// `spurgear slurm`: validate, copy the config, write the two batch scripts, optionally submit them.
#[allow(clippy::too_many_arguments)]
fn slurm_cmd(
    config: &std::path::Path,
    shards: usize,
    out: &std::path::Path,
    partition: Option<String>,
    time: Option<String>,
    cpus_per_task: Option<usize>,
    mem: Option<String>,
    submit: bool,
) -> Result<u8, Fail> {
    use crate::slurm;
    let input = |e: slurm::SlurmError| Fail::Input(e.to_string());
    if shards == 0 || shards > slurm::MAX_SHARDS {
        return Err(Fail::Input(format!("--shards {shards}: must be in 1..={}", slurm::MAX_SHARDS)));
    }
    if let Some(c) = cpus_per_task {
        if !(1..=4096).contains(&c) {
            return Err(Fail::Input(format!("--cpus-per-task {c}: must be in 1..=4096")));
        }
    }
    partition.as_deref().map(slurm::check_partition).transpose().map_err(input)?;
    time.as_deref().map(slurm::check_time).transpose().map_err(input)?;
    mem.as_deref().map(slurm::check_mem).transpose().map_err(input)?;
    let v = Config::load(config).map_err(|e| Fail::Input(e.to_string()))?;
    let maps = v.config.studies.iter().filter(|s| matches!(s, crate::config::Study::Map { .. })).count();
    if maps == 0 {
        return Err(Fail::Input(format!(
            "{}: no map study (only map studies are split into shards)",
            config.display()
        )));
    }
    if maps < v.config.studies.len() {
        eprintln!("note: {}: every array task also runs the config's other studies", config.display());
    }
    let file_name = config
        .file_name()
        .ok_or_else(|| Fail::Input(format!("{}: not a file", config.display())))?
        .to_string_lossy()
        .into_owned();
    crate::output::prepare_out_dir(out).map_err(|e| Fail::Input(format!("--out {e}")))?;
    let out_abs = std::fs::canonicalize(out).map_err(|e| Fail::Input(format!("--out {}: {e}", out.display())))?;
    let out_str = slurm::check_sbatch_path("--out", &out_abs).map_err(input)?;
    let copy = out_abs.join(&file_name);
    let copy_str = slurm::check_sbatch_path("config", &copy).map_err(input)?;
    let text = std::fs::read(config).map_err(|e| Fail::Input(format!("{}: {e}", config.display())))?;
    crate::output::write_atomic(&copy, &text).map_err(|e| Fail::Compute(format!("{}: {e}", copy.display())))?;
    let exe = std::env::current_exe().map_err(|e| Fail::Compute(format!("the path of this spurgear binary: {e}")))?;
    let exe = std::fs::canonicalize(&exe).unwrap_or(exe);
    let spec = slurm::JobSpec {
        binary: exe.to_string_lossy().into_owned(),
        config: copy_str,
        out: out_str,
        shards,
        partition,
        time,
        cpus_per_task,
        mem,
    };
    let (array, merge) = (out_abs.join("map_array.sbatch"), out_abs.join("merge.sbatch"));
    for (path, script) in [(&array, slurm::array_script(&spec)), (&merge, slurm::merge_script(&spec))] {
        crate::output::write_atomic(path, script.as_bytes())
            .map_err(|e| Fail::Compute(format!("{}: {e}", path.display())))?;
        eprintln!("wrote {}", path.display());
    }
    eprintln!("wrote {}", copy.display());
    if !submit {
        println!(
            "submit with: sbatch {} then sbatch --dependency=afterok:<array job id> {}",
            array.display(),
            merge.display()
        );
        return Ok(0);
    }
    let sbatch = |args: &[&std::ffi::OsStr]| -> Result<String, Fail> {
        let o = std::process::Command::new("sbatch")
            .arg("--parsable")
            .args(args)
            .output()
            .map_err(|e| Fail::Compute(format!("cannot run sbatch: {e} (is Slurm installed and on PATH?)")))?;
        let stdout = String::from_utf8_lossy(&o.stdout);
        if !o.status.success() {
            return Err(Fail::Input(format!(
                "sbatch refused the job ({}): {}",
                o.status,
                String::from_utf8_lossy(&o.stderr).trim()
            )));
        }
        slurm::parse_job_id(&stdout).ok_or_else(|| Fail::Compute(format!("sbatch printed no job id: {stdout:?}")))
    };
    let array_id = sbatch(&[array.as_os_str()])?;
    println!("array job {array_id} ({shards} tasks)");
    let dep = format!("--dependency=afterok:{array_id}");
    let merge_id = sbatch(&[std::ffi::OsStr::new(&dep), merge.as_os_str()])?;
    println!("merge job {merge_id} (after array job {array_id})");
    Ok(0)
}

fn run(cli: Cli) -> Result<u8, Fail> {
    match cli.cmd {
        Cmd::Run { config, out, quiet, shard, shard_from_env, resume } => {
            run_cmd(config, out, quiet, shard, shard_from_env, resume)
        }
        Cmd::Solve { model, omega, json } => solve_cmd(model, omega, json),
        Cmd::Frc { model, from, to, max_step, csv, json } => frc_cmd(model, from, to, max_step, csv, json),
        Cmd::Merge { config, out, name, shards } => merge_cmd(config, out, name, shards),
        Cmd::Slurm { config, shards, out, partition, time, cpus_per_task, mem, submit } => {
            slurm_cmd(&config, shards, &out, partition, time, cpus_per_task, mem, submit)
        }
        Cmd::Bench { json, quick } => bench_cmd(json, quick),
        Cmd::Lyapunov { model, omega, periods, transient, json } => {
            lyapunov_cmd(model, omega, periods, transient, json)
        }
        Cmd::Bifurcation { model, from, to, points, samples, json } => {
            bifurcation_cmd(model, from, to, points, samples, json)
        }
        Cmd::Basins { model, omega, x, v, grid, coordinate, json } => {
            basins_cmd(model, omega, x, v, grid, coordinate, json)
        }
        Cmd::Simulate { model, omega, periods, csv, json } => simulate_cmd(model, omega, periods, csv, json),
    }
}

/// `spurgear run`: every study of a config into `--out`.
fn run_cmd(
    config: PathBuf,
    out: PathBuf,
    quiet: bool,
    shard: Option<String>,
    shard_from_env: bool,
    mut resume: bool,
) -> Result<u8, Fail> {
    let env = |k: &str| std::env::var(k).ok();
    let cpus = crate::slurm::cpus_per_task(&env).map_err(|e| Fail::Input(e.to_string()))?;
    let from_env = if shard_from_env {
        Some(crate::slurm::shard_from_env(&env).map_err(|e| Fail::Input(e.to_string()))?)
    } else {
        None
    };
    if let (Some(c), None) = (cpus, std::env::var_os("RAYON_NUM_THREADS")) {
        // before any parallel work; fails only if the pool already exists (in-process callers)
        let _ = rayon::ThreadPoolBuilder::new().num_threads(c).build_global();
    }
    let mut v = Config::load(&config).map_err(|e| Fail::Input(e.to_string()))?;
    if let Some(kn) = from_env {
        v.shard = kn;
        // a requeued array task continues from its own (per-shard) checkpoints
        resume = true;
    }
    if let Some(sh) = shard {
        let parsed = sh.split_once('/').and_then(|(k, n)| Some((k.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
        match parsed {
            Some((k, n)) if (1..=10_000).contains(&n) && (1..=n).contains(&k) => v.shard = (k, n),
            _ => return Err(Fail::Input(format!("--shard {sh}: expected K/N with 1 <= K <= N"))),
        }
    }
    crate::output::prepare_out_dir(&out).map_err(|e| Fail::Input(format!("--out {e}")))?;
    let left = out.join(".checkpoint");
    if !resume && left.exists() {
        eprintln!(
            "note: {} holds the checkpoints of an interrupted run; starting over (pass --resume to continue it)",
            left.display()
        );
    }
    let ok = crate::run_config_with(&v, &config.display().to_string(), &out, quiet, resume).map_err(|e| {
        // a checkpoint of another config is the user's input, not a failed computation
        if e.is_input() {
            Fail::Input(e.to_string())
        } else {
            Fail::Compute(e.to_string())
        }
    })?;
    eprintln!("wrote {}", out.join(crate::report_name(v.shard)).display());
    Ok(if ok { 0 } else { 1 })
}

/// `spurgear solve`: one periodic solution.
fn solve_cmd(model: ModelArgs, omega: f64, json: bool) -> Result<u8, Fail> {
    if let Some((g, o)) = model.generic()? {
        frequency("omega", omega)?;
        return crate::cli_generic::solve(&g, &o, omega, json);
    }
    let (p, o) = model.resolve()?;
    frequency("omega", omega)?;
    let r = ihbm::solve_point(&p, omega, &o).map_err(|e| Fail::Compute(e.to_string()))?;
    let s = &r.solution;
    let n = s.harmonics;
    if json {
        let v = serde_json::json!({
            "omega": omega, "nu": s.nu, "harmonics": n, "a0": s.coeffs[0],
            "a": &s.coeffs[1..=n], "b": &s.coeffs[n + 1..],
            "x_max": s.x_max(), "x_min": s.x_min(), "mean": s.summary.mean,
            "half_peak_to_peak": s.summary.half_peak_to_peak,
            "harmonic_amplitudes": &s.summary.harmonic_amplitudes,
            "response_type": s.summary.response_type(s.nu),
            "stable": r.floquet.stable,
            "floquet_multipliers": [pair(r.floquet.multipliers[0]), pair(r.floquet.multipliers[1])],
            "regime": s.regime().as_str(), "iterations": s.report.iterations, "residual": s.report.final_residual,
        });
        print_json(&v)?;
    } else {
        println!(
                "Omega = {omega}: x_max = {:.10}, x_min = {:.10}, mean = {:.10}, half p-p = {:.10}\nregime {}, {}, stable {}, multipliers {:?}\n{} iterations, residual {:.2e}",
                s.x_max(),
                s.x_min(),
                s.summary.mean,
                s.summary.half_peak_to_peak,
                s.regime().as_str(),
                s.summary.response_type(s.nu),
                r.floquet.stable,
                r.floquet.multipliers,
                s.report.iterations,
                s.report.final_residual
            );
    }
    Ok(0)
}

/// `spurgear frc`: a frequency-response curve.
fn frc_cmd(
    model: ModelArgs,
    from: f64,
    to: f64,
    max_step: Option<f64>,
    csv: Option<PathBuf>,
    json: bool,
) -> Result<u8, Fail> {
    frequency("from", from)?;
    frequency("to", to)?;
    if from == to {
        return Err(Fail::Input(format!("--from {from} --to {to}: the range is empty")));
    }
    if let Some((m, expected)) = max_step.zip(crate::config::max_step_outside(max_step)) {
        return Err(Fail::Input(format!("--max-step {m}: {expected}")));
    }
    csv_target(csv.as_deref())?;
    // the curve options of the config's `frc` studies (the defaults without a
    // config); the flags override N, nu and the largest step
    let generic = model.generic()?;
    let mut study = match (model.loaded_config()?, &generic) {
        (Some(v), Some(_)) => crate::generic::curve_opts(v, None, false),
        (Some(v), None) => crate::studies::curve_options(v),
        (None, _) => ihbm::CurveOptions::default(),
    };
    if max_step.is_some() {
        study.continuation = crate::config::continuation_options(max_step);
    }
    if let Some((g, o)) = generic {
        let co = ihbm::CurveOptions { harmonics: o.harmonics, nu: o.nu, ..study };
        return crate::cli_generic::frc(&g, &co, (from, to), csv.as_deref(), json);
    }
    let (p, o) = model.resolve()?;
    let co = ihbm::CurveOptions { harmonics: o.harmonics, nu: o.nu, ..study };
    let c = ihbm::frequency_response(&p, from, to, &co).map_err(|e| Fail::Compute(e.to_string()))?;
    if let Some(path) = csv {
        let mut t = crate::output::Csv::new(&["omega", "x_max", "x_min", "a0", "stable", "regime"]);
        for q in &c.points {
            t.row(&[
                q.omega.to_string(),
                q.x_max.to_string(),
                q.x_min.to_string(),
                q.a0.to_string(),
                q.stable.to_string(),
                q.regime.as_str().into(),
            ]);
        }
        crate::output::write_atomic(&path, &t.into_bytes())
            .map_err(|e| Fail::Compute(format!("{}: {e}", path.display())))?;
    }
    if json {
        print_json(&FrcJson::of(&c))?;
    } else {
        println!("{} points, stop {:?}", c.points.len(), c.stop);
        for e in &c.events {
            println!(
                "{:?} {} at Omega = {:.10}: x_max {:.6}, x_min {:.6}",
                e.kind, e.detail, e.omega, e.x_max, e.x_min
            );
        }
    }
    Ok(0)
}

/// `spurgear merge`: the shards of the map studies into the files of an unsharded run; every shard is read and checked before anything is written.
fn merge_cmd(config: PathBuf, out: PathBuf, name: Option<String>, shards: usize) -> Result<u8, Fail> {
    if shards == 0 || shards > 10_000 {
        return Err(Fail::Input(format!("--shards {shards}: must be in 1..=10000")));
    }
    let v = Config::load(&config).map_err(|e| Fail::Input(e.to_string()))?;
    crate::output::check_writable_dir(&out).map_err(|e| Fail::Input(format!("--out {e}")))?;
    let maps: Vec<_> = v
        .config
        .studies
        .iter()
        .filter(|s| matches!(s, crate::config::Study::Map { .. }))
        .filter(|s| name.as_deref().is_none_or(|n| n == s.name()))
        .collect();
    if maps.is_empty() {
        return Err(Fail::Input(match name {
            Some(n) => format!("{}: no map study named `{n}`", config.display()),
            None => format!("{}: no map study", config.display()),
        }));
    }
    // read and check every shard of every map first: nothing is written unless all merge
    let mut missing = Vec::new();
    let mut read_all = Vec::new();
    for st in &maps {
        let mut texts: [Vec<String>; 2] = [Vec::new(), Vec::new()];
        for k in 1..=shards {
            for (i, kind) in ["cells", "boundary"].iter().enumerate() {
                let path = out.join(format!("{}_{kind}.shard{k}of{shards}.csv", st.name()));
                match std::fs::read_to_string(&path) {
                    Ok(t) => texts[i].push(t),
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                        missing.push((st.name().to_string(), k, path))
                    }
                    Err(e) => return Err(Fail::Input(format!("{}: {e}", path.display()))),
                }
            }
        }
        read_all.push((*st, texts));
    }
    if !missing.is_empty() {
        let mut ks: Vec<usize> = missing.iter().map(|m| m.1).collect();
        ks.dedup();
        let files: Vec<String> = missing.iter().map(|m| m.2.display().to_string()).collect();
        return Err(Fail::Input(format!(
            "{} of {shards} shards missing (shard {}): {} not found; nothing was written \
                 (run them with `spurgear run {} --out {} --shard K/{shards}`)",
            ks.len(),
            ks.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(", "),
            files.join(", "),
            config.display(),
            out.display()
        )));
    }
    let mut writes = Vec::new();
    for (st, [cells, boundary]) in &read_all {
        // shards of another config or version do not stitch: bad input
        let (md, files) = crate::studies::merge_map(&v, st, cells, boundary).map_err(|e| {
            Fail::Input(format!("{e} (were the shards in {} run with {}?)", out.display(), config.display()))
        })?;
        writes.extend(files);
        writes.push((format!("{}_merged.md", st.name()), md.into_bytes()));
    }
    let pngs: Vec<(String, Vec<u8>)> = writes
        .iter()
        .filter_map(|(file, bytes)| crate::png::companion(file, bytes))
        .collect::<Result<_, _>>()
        .map_err(Fail::Compute)?;
    for (file, bytes) in writes.iter().chain(&pngs) {
        let path = out.join(file);
        crate::output::write_atomic(&path, bytes).map_err(|e| Fail::Compute(format!("{}: {e}", path.display())))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(0)
}

/// `spurgear bench`.
fn bench_cmd(json: bool, quick: bool) -> Result<u8, Fail> {
    let r = crate::bench::run(quick);
    if json {
        print_json(&r)?;
    } else {
        print!("{}", crate::bench::table(&r));
    }
    Ok(0)
}

/// `spurgear lyapunov`: the Lyapunov spectrum at one frequency.
fn lyapunov_cmd(model: ModelArgs, omega: f64, periods: usize, transient: usize, json: bool) -> Result<u8, Fail> {
    frequency("omega", omega)?;
    if !(20..=1_000_000).contains(&periods) || transient > 1_000_000 {
        return Err(Fail::Input(format!(
            "--periods {periods} --transient {transient}: periods must be in 20..=1000000, transient in 0..=1000000"
        )));
    }
    let m = match model.generic()? {
        Some((g, _)) => g.model,
        None => model.resolve()?.0.to_model(),
    };
    crate::cli_generic::lyapunov(&m, omega, periods, transient, json)
}

/// `spurgear bifurcation`: stroboscopic sweeps up and down.
fn bifurcation_cmd(
    model: ModelArgs,
    from: f64,
    to: f64,
    points: usize,
    samples: usize,
    json: bool,
) -> Result<u8, Fail> {
    frequency("from", from)?;
    frequency("to", to)?;
    if from == to || !(2..=2000).contains(&points) || !(2..=10_000).contains(&samples) {
        return Err(Fail::Input(format!(
                "--from {from} --to {to} --points {points} --samples {samples}: need a non-empty range, points in 2..=2000, samples in 2..=10000"
            )));
    }
    let m = match model.generic()? {
        Some((g, _)) => g.model,
        None => model.resolve()?.0.to_model(),
    };
    crate::cli_generic::bifurcation(&m, (from, to, points), samples, json)
}

/// `spurgear basins`: basins of attraction on a grid.
fn basins_cmd(
    model: ModelArgs,
    omega: f64,
    x: Vec<f64>,
    v: Vec<f64>,
    grid: Vec<usize>,
    coordinate: usize,
    json: bool,
) -> Result<u8, Fail> {
    frequency("omega", omega)?;
    let range = |flag: &str, r: &[f64]| match r {
        [a, b] if a.is_finite() && b.is_finite() && a < b => Ok((*a, *b)),
        _ => Err(Fail::Input(format!("--{flag} {r:?}: need two finite values A,B with A < B"))),
    };
    let (x, v) = (range("x", &x)?, range("v", &v)?);
    let grid: [usize; 2] = match grid[..] {
        [a, b] if (2..=2000).contains(&a) && (2..=2000).contains(&b) => [a, b],
        _ => return Err(Fail::Input(format!("--grid {grid:?}: need NX,NV, each in 2..=2000"))),
    };
    let (m, harmonics) = match model.generic()? {
        Some((g, o)) => (g.model, o.harmonics),
        None => {
            let (p, o) = model.resolve()?;
            (p.to_model(), o.harmonics)
        }
    };
    if coordinate >= m.dof() {
        return Err(Fail::Input(format!("--coordinate {coordinate}: the model has {} coordinates", m.dof())));
    }
    crate::cli_generic::basins(&m, omega, (x, v, grid, coordinate), harmonics, json)
}

/// `spurgear simulate`: RK45 to a steady state.
fn simulate_cmd(model: ModelArgs, omega: f64, periods: usize, csv: Option<PathBuf>, json: bool) -> Result<u8, Fail> {
    frequency("omega", omega)?;
    if periods == 0 || periods > 100_000 {
        return Err(Fail::Input(format!("--periods {periods}: must be in 1..=100000")));
    }
    csv_target(csv.as_deref())?;
    if let Some((g, _)) = model.generic()? {
        return crate::cli_generic::simulate(&g, omega, periods, csv.as_deref(), json);
    }
    let (p, _) = model.resolve()?;
    let so = gearsim::SteadyOptions { max_periods: periods, ..Default::default() };
    let st = gearsim::steady_state(&p, omega, [p.backlash + p.f0, 0.0], &so).map_err(|e| match e {
        gearsim::PeriodicError::NotPeriodic { .. } => {
            Fail::Compute(format!("{e}; a lightly damped transient may need more --periods (now {periods})"))
        }
        e => Fail::Compute(e.to_string()),
    })?;
    let regime = ihbm::Regime::classify(st.x_min, p.backlash);
    if let Some(path) = csv {
        let mut sim = gearsim::GearSim::new(gearsim::GearOde::new(p.clone(), omega), gearsim::SimOptions::default())
            .map_err(|e| Fail::Compute(e.to_string()))?;
        let t = std::f64::consts::TAU / omega * st.order as f64;
        let times: Vec<f64> = (0..=400).map(|i| t * i as f64 / 400.0).collect();
        let r = sim.run(0.0, &st.y, t, 0.0, &times).map_err(|e| Fail::Compute(e.to_string()))?;
        let mut c = crate::output::Csv::new(&["t", "x", "v"]);
        for s in &r.samples {
            c.row(&[s[0].to_string(), s[1].to_string(), s[2].to_string()]);
        }
        crate::output::write_atomic(&path, &c.into_bytes())
            .map_err(|e| Fail::Compute(format!("{}: {e}", path.display())))?;
    }
    if json {
        print_json(
            &serde_json::json!({"omega": omega, "order": st.order, "periods_integrated": st.periods_integrated, "x_max": st.x_max, "x_min": st.x_min, "regime": regime.as_str(), "strobe": st.strobe}),
        )?;
    } else {
        println!(
            "period-{} orbit after {} periods: x_max = {:.10}, x_min = {:.10}, regime {}",
            st.order,
            st.periods_integrated,
            st.x_max,
            st.x_min,
            regime.as_str()
        );
    }
    Ok(0)
}

/// Parse `args` (the first is the program name) and run the command; returns the exit code.
pub fn main_with<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    match parse(args) {
        Ok(cli) => execute(cli),
        Err(e) => {
            let _ = e.print();
            parse_error_code(&e)
        }
    }
}

/// The command line, parsed.
pub fn parse<I, T>(args: I) -> Result<Cli, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    Cli::try_parse_from(args)
}

/// Exit code of a parse failure: 0 for `--help` / `--version`, else 2.
pub fn parse_error_code(e: &clap::Error) -> u8 {
    if e.use_stderr() {
        2
    } else {
        0
    }
}

/// Run a parsed command line; returns the exit code (messages go to stdout / stderr).
pub fn execute(cli: Cli) -> u8 {
    match run(cli) {
        Ok(c) => c,
        Err(Fail::Input(m)) => {
            eprintln!("error: {m}");
            2
        }
        Err(Fail::Compute(m)) => {
            eprintln!("error: {m}");
            3
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `frc --json` of the typed rows is, byte for byte, the `serde_json` map
    /// form it replaced (sorted keys, the same numbers), on a curve with events.
    #[test]
    fn frc_json_rows_print_the_map_form_byte_for_byte() {
        let co = ihbm::CurveOptions { harmonics: 7, ..Default::default() };
        let c = ihbm::frequency_response(&GearParams::baseline(), 0.6, 1.2, &co).expect("curve");
        assert!(!c.events.is_empty() && c.points.len() > 20, "{} points, {} events", c.points.len(), c.events.len());
        let pts: Vec<_> = c.points.iter().map(|q| serde_json::json!({"omega": q.omega, "x_max": q.x_max, "x_min": q.x_min, "a0": q.a0, "stable": q.stable, "regime": q.regime.as_str(), "floquet_multipliers": [pair(q.multipliers[0]), pair(q.multipliers[1])]})).collect();
        let evs: Vec<_> = c.events.iter().map(|e| serde_json::json!({"kind": e.kind, "detail": e.detail, "omega": e.omega, "x_max": e.x_max, "x_min": e.x_min})).collect();
        let maps = serde_json::json!({"points": pts, "events": evs, "stop": format!("{:?}", c.stop)}).to_string();
        assert_eq!(serde_json::to_string(&FrcJson::of(&c)).expect("serialise"), maps);
    }
}
