//! Random argument vectors: the program always ends with a defined exit code
//! (0, 1, 2 or 3), never panics and never hangs. Many thousand vectors run
//! in-process through `validate::cli` (panics caught); a smaller sample runs
//! the real binary with a hang guard.

use proptest::prelude::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn token() -> impl Strategy<Value = String> {
    token_with_harmonics(0..70)
}

fn token_with_harmonics(n: std::ops::Range<usize>) -> impl Strategy<Value = String> {
    prop_oneof![
        Just("solve".to_string()),
        Just("frc".to_string()),
        Just("simulate".to_string()),
        Just("run".to_string()),
        Just("--omega".to_string()),
        Just("--from".to_string()),
        Just("--to".to_string()),
        Just("--mu".to_string()),
        Just("--f0".to_string()),
        Just("--eps".to_string()),
        Just("--ste".to_string()),
        Just("--backlash".to_string()),
        Just("--harmonics".to_string()),
        Just("--nu".to_string()),
        Just("--periods".to_string()),
        Just("--json".to_string()),
        Just("--config".to_string()),
        Just("nan".to_string()),
        Just("-inf".to_string()),
        Just("0.05,0.02".to_string()),
        Just("/nonexistent.toml".to_string()),
        (0.0f64..3.0).prop_map(|v| format!("{v:.3}")),
        (-2.0f64..0.0).prop_map(|v| format!("{v:.3}")),
        n.prop_map(|v| v.to_string()),
        "[a-z=-]{1,8}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 150, ..ProptestConfig::default() })]

    #[test]
    fn random_argv_terminates_cleanly(args in prop::collection::vec(token(), 0..8)) {
        let mut child = Command::new(env!("CARGO_BIN_EXE_spurgear"))
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if start.elapsed() > Duration::from_secs(60) {
                let _ = child.kill();
                prop_assert!(false, "hung on {:?}", args);
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let mut err = String::new();
        use std::io::Read;
        child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
        prop_assert!(!err.contains("panicked"), "panic on {:?}: {}", args, err);
        prop_assert!(matches!(status.code(), Some(0..=3)), "exit {:?} on {:?}", status.code(), args);
    }
}

proptest! {
    // in-process: small numbers only, so that the vectors that do compute stay cheap
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

    #[test]
    fn many_random_argv_in_process(args in prop::collection::vec(token_with_harmonics(0..12), 0..8)) {
        let argv: Vec<String> = std::iter::once("spurgear".to_string()).chain(args.iter().cloned()).collect();
        let code = std::panic::catch_unwind(|| match validate::cli::parse(&argv) {
            Ok(cli) => validate::cli::execute(cli),
            Err(e) => validate::cli::parse_error_code(&e),
        });
        prop_assert!(code.is_ok(), "panic on {:?}", args);
        prop_assert!(matches!(code.unwrap(), 0..=3), "exit code on {:?}", args);
    }
}

/// A value for `flag`: mostly in its physical range, sometimes bad.
fn value_for(flag: &'static str) -> BoxedStrategy<String> {
    let good: BoxedStrategy<String> = match flag {
        "--omega" | "--from" | "--to" => (0.05f64..3.0).prop_map(|v| format!("{v:.4}")).boxed(),
        "--mu" => (0.0f64..1.0).prop_map(|v| format!("{v:.3}")).boxed(),
        "--eps" => (0.0f64..0.3).prop_map(|v| format!("{v:.3}")).boxed(),
        "--f0" => (0.0f64..3.0).prop_map(|v| format!("{v:.3}")).boxed(),
        "--backlash" => (0.1f64..5.0).prop_map(|v| format!("{v:.3}")).boxed(),
        "--ste" => prop::collection::vec(0.0f64..0.2, 1..4)
            .prop_map(|v| v.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(","))
            .boxed(),
        "--harmonics" => (1usize..12).prop_map(|v| v.to_string()).boxed(),
        "--nu" => (1usize..3).prop_map(|v| v.to_string()).boxed(),
        _ => (1usize..200).prop_map(|v| v.to_string()).boxed(),
    };
    let bad = prop_oneof![
        (-3.0f64..0.0).prop_map(|v| format!("{v:.3}")),
        Just("0".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("1e308".to_string()),
        Just("1e-300".to_string()),
        Just("0.1,nan".to_string()),
        Just("".to_string()),
        Just("100000".to_string()),
    ];
    prop_oneof![6 => good, 1 => bad].boxed()
}

/// Well-formed commands (required flags first) with random values, mostly in
/// range: these get past the parser, so the numerics and every value check run.
fn structured() -> impl Strategy<Value = Vec<String>> {
    let flag = prop_oneof![
        Just("--mu"),
        Just("--f0"),
        Just("--eps"),
        Just("--ste"),
        Just("--backlash"),
        Just("--harmonics"),
        Just("--nu"),
        Just("--periods"),
    ];
    let opt = flag.prop_flat_map(|f| value_for(f).prop_map(move |v| (f, v)));
    let cmd = prop_oneof![Just("solve"), Just("frc"), Just("simulate")];
    (cmd, value_for("--omega"), value_for("--to"), prop::collection::vec(opt, 0..4), any::<bool>()).prop_map(
        |(c, v1, v2, pairs, json)| {
            let mut v = vec![c.to_string()];
            match c {
                "frc" => v.extend(["--from".to_string(), v1, "--to".to_string(), v2]),
                _ => v.extend(["--omega".to_string(), v1]),
            }
            for (f, x) in pairs {
                v.push(f.to_string());
                v.push(x);
            }
            if json {
                v.push("--json".into());
            }
            v
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]

    #[test]
    fn well_formed_commands_with_random_values_in_process(args in structured()) {
        if std::env::var("FUZZ_TRACE").is_ok() { eprintln!("{:?}", args); }
        let argv: Vec<String> = std::iter::once("spurgear".to_string()).chain(args.iter().cloned()).collect();
        let code = std::panic::catch_unwind(|| match validate::cli::parse(&argv) {
            Ok(cli) => validate::cli::execute(cli),
            Err(e) => validate::cli::parse_error_code(&e),
        });
        prop_assert!(code.is_ok(), "panic on {:?}", args);
        let code = code.unwrap();
        prop_assert!(matches!(code, 0..=3), "exit code {} on {:?}", code, args);
    }
}

/// Vectors random seeds once found hanging (each must end with an error, not loop).
#[test]
fn vectors_that_once_hung_end_with_an_error() {
    for args in [
        &["solve", "--omega", "0.5672", "--harmonics", "10", "--ste", "1e308"][..],
        &["frc", "--from", "0.5", "--to", "1.0", "--ste", "1e200"][..],
    ] {
        let argv: Vec<&str> = std::iter::once("spurgear").chain(args.iter().copied()).collect();
        let code = validate::cli::execute(validate::cli::parse(&argv).expect("well-formed"));
        assert!(matches!(code, 2 | 3), "exit {code} on {args:?}");
    }
}
