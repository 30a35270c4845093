//! Mutated and random configs never panic: they parse and validate, or give a typed error.

use proptest::prelude::*;
use validate::config::Config;

const SEED: &str = include_str!("../../../configs/paper.toml");

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn mutated_configs_do_not_panic(edits in prop::collection::vec((0usize..4000, 0u8..128, 0u8..3), 1..8)) {
        let mut bytes = SEED.as_bytes().to_vec();
        for (pos, byte, op) in edits {
            if bytes.is_empty() { break; }
            let i = pos % bytes.len();
            match op {
                0 => bytes[i] = byte,
                1 => { bytes.remove(i); }
                _ => bytes.insert(i, byte),
            }
        }
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = Config::parse(&text, "fuzz.toml") {
            prop_assert!(e.to_string().contains("fuzz.toml"));
        }
    }

    #[test]
    fn random_numbers_in_fields_do_not_panic(mu in prop::num::f64::ANY, f0 in prop::num::f64::ANY, n in 0usize..200_000, w in prop::num::f64::ANY) {
        let text = format!("[model]\nmu = {mu:?}\nf0 = {f0:?}\n[solver]\nharmonics = {n}\n[[study]]\nkind = \"point\"\nname = \"p\"\nomegas = [{w:?}]\n");
        match Config::parse(&text, "fuzz.toml") {
            Ok(v) => {
                prop_assert!(v.params.mu >= 0.0 && v.params.f0.is_finite());
                prop_assert!(v.solve.harmonics >= 1 && v.solve.harmonics <= validate::config::MAX_HARMONICS);
            }
            Err(e) => prop_assert!(e.to_string().contains("fuzz.toml")),
        }
    }
}
