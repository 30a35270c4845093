//! Random argument vectors: the program always ends with a defined exit code
//! (0, 1, 2 or 3), never panics and never hangs.

use proptest::prelude::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn token() -> impl Strategy<Value = String> {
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
        (0usize..70).prop_map(|v| v.to_string()),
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
