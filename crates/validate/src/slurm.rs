//! Slurm job arrays (issue 18): the shard `K/N` of an array task from its
//! environment, the thread count from `SLURM_CPUS_PER_TASK`, and the batch
//! scripts `spurgear slurm` writes. Every function takes the variables as a
//! lookup, so the tests never touch the process environment.

use std::path::Path;
use thiserror::Error;

/// Largest shard count `run --shard` accepts.
pub const MAX_SHARDS: usize = 10_000;

#[derive(Debug, Error, PartialEq, Eq)]
pub enum SlurmError {
    #[error(
        "--shard-from-env: {0} is not set (run it as a task of a Slurm job array, e.g. `sbatch --array=1-N`, or pass --shard K/N)"
    )]
    Missing(&'static str),
    #[error("--shard-from-env: {name}={value:?} is not a whole number")]
    NotANumber { name: &'static str, value: String },
    #[error("--shard-from-env: inconsistent job array variables: {0}")]
    Inconsistent(String),
    #[error("SLURM_CPUS_PER_TASK={0:?}: expected a whole number of at least 1")]
    Cpus(String),
    #[error("{0}")]
    Flag(String),
}

fn number(get: &dyn Fn(&str) -> Option<String>, name: &'static str) -> Result<Option<usize>, SlurmError> {
    match get(name) {
        None => Ok(None),
        Some(v) => v.trim().parse::<usize>().map(Some).map_err(|_| SlurmError::NotANumber { name, value: v }),
    }
}

/// The shard `(K, N)` (1-based K) of the current array task. With
/// `SLURM_ARRAY_TASK_MIN`/`MAX`: `K = ID - MIN + 1`, `N = MAX - MIN + 1`
/// (and `SLURM_ARRAY_TASK_COUNT`, when set, must equal N: a stepped or sparse
/// array does not map onto shards); without them the array starts at 0:
/// `K = ID + 1`, `N = SLURM_ARRAY_TASK_COUNT`.
pub fn shard_from_env(get: &dyn Fn(&str) -> Option<String>) -> Result<(usize, usize), SlurmError> {
    let id = number(get, "SLURM_ARRAY_TASK_ID")?.ok_or(SlurmError::Missing("SLURM_ARRAY_TASK_ID"))?;
    let count = number(get, "SLURM_ARRAY_TASK_COUNT")?;
    let min = number(get, "SLURM_ARRAY_TASK_MIN")?;
    let max = number(get, "SLURM_ARRAY_TASK_MAX")?;
    if let Some(step) = number(get, "SLURM_ARRAY_TASK_STEP")? {
        if step != 1 {
            return Err(SlurmError::Inconsistent(format!(
                "SLURM_ARRAY_TASK_STEP={step}: the array must be a contiguous range (--array=1-N)"
            )));
        }
    }
    let (k, n) = match (min, max) {
        (Some(min), Some(max)) => {
            if min > max || !(min..=max).contains(&id) {
                return Err(SlurmError::Inconsistent(format!(
                    "SLURM_ARRAY_TASK_ID={id} is not in SLURM_ARRAY_TASK_MIN..=MAX = {min}..={max}"
                )));
            }
            let n = max - min + 1;
            if let Some(c) = count {
                if c != n {
                    return Err(SlurmError::Inconsistent(format!(
                        "SLURM_ARRAY_TASK_COUNT={c} but MIN..=MAX = {min}..={max} holds {n} tasks \
                         (the array must be a contiguous range, e.g. --array=1-N)"
                    )));
                }
            }
            (id - min + 1, n)
        }
        (None, None) => {
            let c = count.ok_or(SlurmError::Missing("SLURM_ARRAY_TASK_COUNT"))?;
            if id >= c {
                return Err(SlurmError::Inconsistent(format!(
                    "SLURM_ARRAY_TASK_ID={id} with SLURM_ARRAY_TASK_COUNT={c} (and no MIN/MAX: the array starts at 0)"
                )));
            }
            (id + 1, c)
        }
        (Some(_), None) => return Err(SlurmError::Missing("SLURM_ARRAY_TASK_MAX")),
        (None, Some(_)) => return Err(SlurmError::Missing("SLURM_ARRAY_TASK_MIN")),
    };
    if n > MAX_SHARDS {
        return Err(SlurmError::Inconsistent(format!("{n} tasks: at most {MAX_SHARDS} shards")));
    }
    Ok((k, n))
}

/// The threads per task Slurm granted (`SLURM_CPUS_PER_TASK`), if set.
pub fn cpus_per_task(get: &dyn Fn(&str) -> Option<String>) -> Result<Option<usize>, SlurmError> {
    match get("SLURM_CPUS_PER_TASK") {
        None => Ok(None),
        Some(v) => match v.trim().parse::<usize>() {
            Ok(c) if c >= 1 => Ok(Some(c)),
            _ => Err(SlurmError::Cpus(v)),
        },
    }
}

/// What `spurgear slurm` puts into the batch scripts.
#[derive(Debug, Clone)]
pub struct JobSpec {
    /// Absolute path of the spurgear binary.
    pub binary: String,
    /// Absolute path of the config copy in the output directory.
    pub config: String,
    /// Absolute output directory.
    pub out: String,
    pub shards: usize,
    pub partition: Option<String>,
    pub time: Option<String>,
    pub cpus_per_task: Option<usize>,
    pub mem: Option<String>,
}

/// `s` quoted for a POSIX shell.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// A path used in `#SBATCH` lines (which are not shell-parsed) and filename
/// patterns: no whitespace, quotes, `%` or control characters.
pub fn check_sbatch_path(what: &str, p: &Path) -> Result<String, SlurmError> {
    let s = p.to_str().ok_or_else(|| SlurmError::Flag(format!("{what} {}: not valid UTF-8", p.display())))?;
    if s.chars().any(|c| c.is_whitespace() || c.is_control() || matches!(c, '%' | '\'' | '"' | '\\')) {
        return Err(SlurmError::Flag(format!(
            "{what} {s}: a path for Slurm must not hold whitespace, quotes, backslashes or `%`"
        )));
    }
    Ok(s.to_string())
}

/// Check `--time` in one of Slurm's forms: `M`, `M:S`, `H:M:S`, `D-H`, `D-H:M`, `D-H:M:S`.
pub fn check_time(t: &str) -> Result<(), SlurmError> {
    let bad = || SlurmError::Flag(format!("--time {t:?}: expected HH:MM:SS (or MM, MM:SS, D-HH, D-HH:MM, D-HH:MM:SS)"));
    let digits = |s: &str| !s.is_empty() && s.len() <= 6 && s.bytes().all(|b| b.is_ascii_digit());
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    if days.is_some_and(|d| !digits(d)) {
        return Err(bad());
    }
    let parts: Vec<&str> = rest.split(':').collect();
    if parts.is_empty() || parts.len() > 3 || !parts.iter().all(|p| digits(p)) {
        return Err(bad());
    }
    if parts.iter().skip(1).any(|p| p.parse::<u32>().map_or(true, |v| v >= 60)) {
        return Err(bad());
    }
    if t.chars().all(|c| c == '0' || c == ':' || c == '-') {
        return Err(SlurmError::Flag(format!("--time {t:?}: must be longer than zero")));
    }
    Ok(())
}

/// Check `--mem` (Slurm's form: a whole number with an optional K, M, G or T suffix).
pub fn check_mem(m: &str) -> Result<(), SlurmError> {
    let num = m.strip_suffix(['K', 'M', 'G', 'T']).unwrap_or(m);
    if num.is_empty() || num.len() > 12 || !num.bytes().all(|b| b.is_ascii_digit()) || num.bytes().all(|b| b == b'0') {
        return Err(SlurmError::Flag(format!(
            "--mem {m:?}: expected a positive whole number with an optional K, M, G or T suffix, e.g. 4G"
        )));
    }
    Ok(())
}

/// Check `--partition` (a Slurm partition name).
pub fn check_partition(p: &str) -> Result<(), SlurmError> {
    if p.is_empty() || p.len() > 64 || !p.bytes().all(|b| b.is_ascii_alphanumeric() || b"_.-".contains(&b)) {
        return Err(SlurmError::Flag(format!("--partition {p:?}: expected a partition name (letters, digits, _ . -)")));
    }
    Ok(())
}

fn common_lines(s: &mut String, j: &JobSpec) {
    if let Some(p) = &j.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &j.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    if let Some(m) = &j.mem {
        s.push_str(&format!("#SBATCH --mem={m}\n"));
    }
}

/// The job-array script: task K of 1..=N runs shard K of N.
pub fn array_script(j: &JobSpec) -> String {
    let mut s =
        String::from("#!/bin/bash\n# Written by `spurgear slurm`: one array task per shard of the map studies.\n");
    s.push_str("#SBATCH --job-name=spurgear-map\n");
    s.push_str(&format!("#SBATCH --array=1-{}\n", j.shards));
    s.push_str(&format!("#SBATCH --output={}/slurm-map-%A_%a.out\n", j.out));
    s.push_str("#SBATCH --requeue\n");
    if let Some(c) = j.cpus_per_task {
        s.push_str(&format!("#SBATCH --cpus-per-task={c}\n"));
    }
    common_lines(&mut s, j);
    s.push_str("# A requeued task resumes from its own checkpoints (OUT/.checkpoint/<study>.shardKofN).\n");
    s.push_str(&format!(
        "exec {} run {} --out {} --shard-from-env --quiet\n",
        shell_quote(&j.binary),
        shell_quote(&j.config),
        shell_quote(&j.out)
    ));
    s
}

/// The merge job (submitted with `--dependency=afterok:<array job>`).
pub fn merge_script(j: &JobSpec) -> String {
    let mut s = String::from(
        "#!/bin/bash\n# Written by `spurgear slurm`: stitches the shards into the files of an unsharded run.\n",
    );
    s.push_str("#SBATCH --job-name=spurgear-merge\n");
    s.push_str(&format!("#SBATCH --output={}/slurm-merge-%j.out\n", j.out));
    common_lines(&mut s, j);
    s.push_str(&format!(
        "exec {} merge {} --shards {} --out {}\n",
        shell_quote(&j.binary),
        shell_quote(&j.config),
        j.shards,
        shell_quote(&j.out)
    ));
    s
}

/// The job id in `sbatch --parsable` output (`id` or `id;cluster`).
pub fn parse_job_id(stdout: &str) -> Option<String> {
    let id = stdout.trim().split(';').next()?.trim();
    (!id.is_empty() && id.bytes().all(|b| b.is_ascii_digit())).then(|| id.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        move |k| m.get(k).cloned()
    }

    #[test]
    fn shard_from_one_based_array() {
        for id in 1..=3 {
            let e = env(&[
                ("SLURM_ARRAY_TASK_ID", &id.to_string()),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "3"),
                ("SLURM_ARRAY_TASK_STEP", "1"),
            ]);
            assert_eq!(shard_from_env(&e), Ok((id, 3)));
        }
    }

    #[test]
    fn shard_from_arrays_not_starting_at_one() {
        let e = env(&[("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_COUNT", "4")]);
        assert_eq!(shard_from_env(&e), Ok((1, 4)));
        let e = env(&[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "4")]);
        assert_eq!(shard_from_env(&e), Ok((4, 4)));
        let e = env(&[("SLURM_ARRAY_TASK_ID", "12"), ("SLURM_ARRAY_TASK_MIN", "10"), ("SLURM_ARRAY_TASK_MAX", "14")]);
        assert_eq!(shard_from_env(&e), Ok((3, 5)));
        let e = env(&[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "1"),
        ]);
        assert_eq!(shard_from_env(&e), Ok((1, 2)));
    }

    #[test]
    fn missing_variables_are_named() {
        assert_eq!(shard_from_env(&env(&[])), Err(SlurmError::Missing("SLURM_ARRAY_TASK_ID")));
        let e = env(&[("SLURM_ARRAY_TASK_ID", "1")]);
        assert_eq!(shard_from_env(&e), Err(SlurmError::Missing("SLURM_ARRAY_TASK_COUNT")));
        let e = env(&[("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_MIN", "1")]);
        assert_eq!(shard_from_env(&e), Err(SlurmError::Missing("SLURM_ARRAY_TASK_MAX")));
        let msg = SlurmError::Missing("SLURM_ARRAY_TASK_ID").to_string();
        assert!(msg.contains("SLURM_ARRAY_TASK_ID") && msg.contains("--shard K/N"), "{msg}");
    }

    #[test]
    fn inconsistent_variables_are_refused() {
        let cases: &[&[(&str, &str)]] = &[
            &[("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_COUNT", "3")],
            &[("SLURM_ARRAY_TASK_ID", "-1"), ("SLURM_ARRAY_TASK_COUNT", "3")],
            &[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "3")],
            &[("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_COUNT", "0")],
            &[("SLURM_ARRAY_TASK_ID", "4"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_MAX", "3")],
            &[("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_MIN", "3"), ("SLURM_ARRAY_TASK_MAX", "1")],
            // --array=1-5:2 : 3 tasks over MIN..MAX = 1..5
            &[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "5"),
            ],
            &[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "5"),
                ("SLURM_ARRAY_TASK_STEP", "2"),
            ],
            &[("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_MAX", "20000")],
        ];
        for c in cases {
            let r = shard_from_env(&env(c));
            assert!(matches!(r, Err(SlurmError::Inconsistent(_)) | Err(SlurmError::NotANumber { .. })), "{c:?}: {r:?}");
        }
    }

    #[test]
    fn cpus_per_task_is_parsed() {
        assert_eq!(cpus_per_task(&env(&[])), Ok(None));
        assert_eq!(cpus_per_task(&env(&[("SLURM_CPUS_PER_TASK", "4")])), Ok(Some(4)));
        assert!(cpus_per_task(&env(&[("SLURM_CPUS_PER_TASK", "0")])).is_err());
        assert!(cpus_per_task(&env(&[("SLURM_CPUS_PER_TASK", "two")])).is_err());
    }

    #[test]
    fn flags_are_checked() {
        for t in ["01:00:00", "30", "30:00", "1-00", "1-12:00", "2-00:30:00"] {
            assert!(check_time(t).is_ok(), "{t}");
        }
        for t in ["", "1:60:00", "a:00:00", "1:2:3:4", "00:00:00", "1-", "-1", "1h"] {
            assert!(check_time(t).is_err(), "{t}");
        }
        for m in ["4G", "500M", "1024"] {
            assert!(check_mem(m).is_ok(), "{m}");
        }
        for m in ["", "G", "0G", "4GB", "-1", "1.5G"] {
            assert!(check_mem(m).is_err(), "{m}");
        }
        assert!(check_partition("debug").is_ok());
        assert!(check_partition("a b").is_err() && check_partition("").is_err());
        assert!(check_sbatch_path("--out", Path::new("/tmp/a b")).is_err());
        assert!(check_sbatch_path("--out", Path::new("/tmp/a%j")).is_err());
        assert_eq!(check_sbatch_path("--out", Path::new("/tmp/ab")), Ok("/tmp/ab".into()));
    }

    #[test]
    fn scripts_and_job_ids() {
        let j = JobSpec {
            binary: "/opt/bin/spurgear".into(),
            config: "/data/map/m.toml".into(),
            out: "/data/map".into(),
            shards: 3,
            partition: Some("debug".into()),
            time: Some("01:00:00".into()),
            cpus_per_task: Some(2),
            mem: None,
        };
        let a = array_script(&j);
        assert!(a.starts_with("#!/bin/bash\n"));
        assert!(a.contains("#SBATCH --array=1-3\n") && a.contains("#SBATCH --partition=debug\n"));
        assert!(a.contains("#SBATCH --cpus-per-task=2\n") && !a.contains("--mem"));
        assert!(
            a.contains("exec '/opt/bin/spurgear' run '/data/map/m.toml' --out '/data/map' --shard-from-env --quiet\n")
        );
        let m = merge_script(&j);
        assert!(m.contains("exec '/opt/bin/spurgear' merge '/data/map/m.toml' --shards 3 --out '/data/map'\n"));
        assert!(!m.contains("--array"));
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(parse_job_id("42\n").as_deref(), Some("42"));
        assert_eq!(parse_job_id("42;cluster\n").as_deref(), Some("42"));
        assert_eq!(parse_job_id("sbatch: error").as_deref(), None);
    }
}
