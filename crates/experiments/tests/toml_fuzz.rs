//! The experiment-file loader on mutated files (issue 14 item 7): every embedded
//! experiment TOML, mutated at random (byte flips, deletions, duplicated lines, numbers
//! replaced by NaN/∞/1e308/−0), is parsed, overridden with mutated `key=value` assignments
//! and written back: errors are fine, panics are not. (`examples/fuzz` of heavylift-control
//! does the same for the robot files.)

use std::panic::catch_unwind;

use heavylift_experiments::registry::registry;
use heavylift_experiments::ExperimentConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const NUMBERS: &[&str] = &[
    "nan", "inf", "-inf", "1e308", "-1e308", "-0.0", "0", "1e-320", "-1", "\"x\"", "[]",
];

fn mutate(rng: &mut ChaCha8Rng, text: &str) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for _ in 0..rng.gen_range(1..6) {
        if bytes.is_empty() {
            break;
        }
        let i = rng.gen_range(0..bytes.len());
        match rng.gen_range(0..4) {
            0 => bytes[i] = rng.gen(),
            1 => {
                let j = (i + rng.gen_range(1..40)).min(bytes.len());
                bytes.drain(i..j);
            }
            2 => {
                let a = bytes[..i]
                    .iter()
                    .rposition(|b| *b == b'\n')
                    .map_or(0, |p| p + 1);
                let b = bytes[i..]
                    .iter()
                    .position(|b| *b == b'\n')
                    .map_or(bytes.len(), |p| i + p + 1);
                let line = bytes[a..b].to_vec();
                bytes.splice(b..b, line);
            }
            _ => {
                let is_num = |b: u8| b.is_ascii_digit() || b == b'.' || b == b'-' || b == b'e';
                if is_num(bytes[i]) {
                    let (mut a, mut b) = (i, i);
                    while a > 0 && is_num(bytes[a - 1]) {
                        a -= 1;
                    }
                    while b < bytes.len() && is_num(bytes[b]) {
                        b += 1;
                    }
                    let v = NUMBERS[rng.gen_range(0..NUMBERS.len())];
                    bytes.splice(a..b, v.bytes());
                }
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

#[test]
fn mutated_experiment_files_never_panic_the_loader() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let mut loaded = 0;
    for e in registry() {
        // Keys of the real file, for plausible overrides.
        let keys: Vec<String> = e
            .toml
            .lines()
            .filter_map(|l| l.split_once('=').map(|(k, _)| k.trim().to_string()))
            .filter(|k| !k.starts_with('#') && !k.is_empty())
            .collect();
        for _ in 0..200 {
            let text = mutate(&mut rng, e.toml);
            let key = keys
                .get(rng.gen_range(0..keys.len().max(1)))
                .cloned()
                .unwrap_or_default();
            let value = NUMBERS[rng.gen_range(0..NUMBERS.len())];
            let r = catch_unwind(|| {
                if let Ok(mut c) = ExperimentConfig::parse(e.name, &text) {
                    let _ = c.set(&format!("{key}={value}"));
                    let _ = c.set(&mutate(
                        &mut ChaCha8Rng::seed_from_u64(1),
                        &format!("{key}={value}"),
                    ));
                    let back = c.to_toml();
                    let _ = ExperimentConfig::parse(e.name, &back);
                    true
                } else {
                    false
                }
            });
            match r {
                Ok(ok) => loaded += usize::from(ok),
                Err(_) => panic!("{}: the loader panicked on:\n{text}", e.name),
            }
        }
    }
    assert!(loaded > 100, "some mutations still load ({loaded})");
}
