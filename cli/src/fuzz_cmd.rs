//! `bound bench fuzz`: every parser of outside input fed seeded random and mutated
//! input for a bounded number of cases, outside the test suite's time. A panic is a
//! failure (reported with the case's seed, and a non-zero exit); errors are expected.
//!
//! Targets: every LCM message type's decoder (random bytes behind a real
//! fingerprint, mutated valid messages), the LC02/LC03 datagram parser and the
//! fragment reassembler, the A1's LowState and LowCmd, launch files and config files
//! (mutated bundled ones).

use anyhow::{bail, Context, Result};
use bound_bus::faults::Coin;
use bound_bus::wire::{self, Datagram, Reassembler};
use serde_json::json;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::Instant;

/// What one target did.
#[derive(Default)]
struct Tally {
    cases: u64,
    accepted: u64,
    panics: Vec<u64>,
    seconds: f64,
}

/// Bytes of a random length up to `max`.
fn random_bytes(coin: &mut Coin, max: usize) -> Vec<u8> {
    let n = (coin.next_u64() as usize) % (max + 1);
    (0..n).map(|_| coin.next_u64() as u8).collect()
}

/// `valid` with a few bytes flipped, then cut or extended.
fn mutate(coin: &mut Coin, valid: &[u8], keep_prefix: usize) -> Vec<u8> {
    let mut b = valid.to_vec();
    let flips = 1 + coin.next_u64() % 8;
    for _ in 0..flips {
        if b.len() > keep_prefix {
            let i = keep_prefix + (coin.next_u64() as usize) % (b.len() - keep_prefix);
            b[i] ^= coin.next_u64() as u8 | 1;
        }
    }
    match coin.next_u64() % 3 {
        0 => b.truncate(keep_prefix + (coin.next_u64() as usize) % (b.len() - keep_prefix + 1)),
        1 => b.extend(random_bytes(coin, 64)),
        _ => {}
    }
    b
}

/// `text` with a few characters or lines changed.
fn mutate_text(coin: &mut Coin, text: &str) -> String {
    const PIECES: &[&str] =
        &["=", "[", "]", "\"", "\n", "[[process]]", "x = 1", "{", "}", ",", "-1e309", "nan", "#", "\\u0000"];
    let mut s: Vec<char> = text.chars().collect();
    for _ in 0..1 + coin.next_u64() % 6 {
        if s.is_empty() {
            break;
        }
        let at = (coin.next_u64() as usize) % s.len();
        match coin.next_u64() % 3 {
            0 => {
                s.remove(at);
            }
            1 => {
                let piece = PIECES[(coin.next_u64() as usize) % PIECES.len()];
                for (k, c) in piece.chars().enumerate() {
                    s.insert(at + k, c);
                }
            }
            _ => s[at] = char::from(32 + (coin.next_u64() % 95) as u8),
        }
    }
    s.into_iter().collect()
}

/// Runs `case(coin)` `cases` times, each from its own seed; counts what it accepted and
/// which seeds panicked.
fn run_target(cases: u64, seed: u64, mut case: impl FnMut(&mut Coin) -> bool) -> Tally {
    let mut t = Tally::default();
    let started = Instant::now();
    for k in 0..cases {
        let case_seed = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k;
        let mut coin = Coin::new(case_seed);
        match catch_unwind(AssertUnwindSafe(|| case(&mut coin))) {
            Ok(accepted) => t.accepted += u64::from(accepted),
            Err(_) => t.panics.push(case_seed),
        }
        t.cases += 1;
    }
    t.seconds = started.elapsed().as_secs_f64();
    t
}

pub fn run(cases: u64, seed: u64, json_file: Option<PathBuf>) -> Result<()> {
    let messages = bound_types::example_messages();
    let types = bound_types::TYPES;
    let schema = bound_types::schema_with(&[])?;
    let low_state = bound_drivers::protocol::LowState::default().encode();
    let low_cmd = bound_drivers::protocol::LowCmd::default().encode();
    let frames: Vec<Vec<u8>> =
        [10usize, 70_000, 200_000].iter().flat_map(|&n| wire::frame("A1_STATE", 7, &vec![3u8; n])).collect();
    let configs = [bound_config::DEFAULTS];
    let launches: Vec<&str> = crate::launch_cmd::BUNDLED.iter().map(|(_, t)| *t).collect();
    // Quiet while cases panic on purpose (the panic hook would print each one).
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let pb = crate::run_cmd::progress(8);
    let mut results: Vec<(&str, Tally)> = Vec::new();
    results.push((
        "messages: random bytes behind a fingerprint",
        run_target(cases, seed, |c| {
            let t = &types[(c.next_u64() as usize) % types.len()];
            let mut b = t.fingerprint.to_be_bytes().to_vec();
            b.extend(random_bytes(c, 600));
            let typed = (t.reencode)(&b).is_ok();
            let _ = lcm_gen_rs::dynamic::decode(&schema, t.name, &b);
            typed
        }),
    ));
    pb.inc(1);
    results.push((
        "messages: mutated valid ones, every decoder",
        run_target(cases, seed ^ 1, |c| {
            let which = (c.next_u64() as usize) % messages.len();
            let b = mutate(c, &messages[which], 8);
            let accepted = types.iter().filter(|t| (t.reencode)(&b).is_ok()).count() > 0;
            for t in types {
                let _ = lcm_gen_rs::dynamic::decode(&schema, t.name, &b);
            }
            accepted
        }),
    ));
    pb.inc(1);
    results.push((
        "LCM datagrams: random bytes",
        run_target(cases, seed ^ 2, |c| wire::parse(&random_bytes(c, 2000)).is_ok()),
    ));
    pb.inc(1);
    let mut reassembler = Reassembler::with_limit(wire::DEFAULT_MESSAGE_LIMIT);
    let from: std::net::SocketAddr = "127.0.0.1:9".parse().expect("an address");
    results.push((
        "LCM datagrams: mutated fragments, reassembled",
        run_target(cases, seed ^ 3, |c| {
            let which = (c.next_u64() as usize) % frames.len();
            let d = mutate(c, &frames[which], 0);
            match wire::parse(&d) {
                Ok(Datagram::Fragment(f)) => {
                    matches!(reassembler.push(from, &f, Instant::now(), &|_| true), Ok(Some(_)))
                }
                Ok(Datagram::Short { .. }) => true,
                Err(_) => false,
            }
        }),
    ));
    pb.inc(1);
    results.push((
        "A1 LowState: mutated",
        run_target(cases, seed ^ 4, |c| bound_drivers::protocol::LowState::decode(&mutate(c, &low_state, 0)).is_ok()),
    ));
    pb.inc(1);
    results.push((
        "A1 LowCmd: mutated",
        run_target(cases, seed ^ 5, |c| bound_drivers::protocol::LowCmd::decode(&mutate(c, &low_cmd, 0)).is_ok()),
    ));
    pb.inc(1);
    let text_cases = cases.min(20_000);
    results.push((
        "config files: mutated defaults",
        run_target(text_cases, seed ^ 6, |c| {
            bound_config::Config::with_overrides(&mutate_text(c, configs[0]), "fuzz").is_ok()
        }),
    ));
    pb.inc(1);
    results.push((
        "launch files: mutated bundled ones",
        run_target(text_cases, seed ^ 7, |c| {
            let which = (c.next_u64() as usize) % launches.len();
            let text = mutate_text(c, launches[which]);
            crate::launch_cmd::LaunchFile::parse(&text, "fuzz").is_ok()
        }),
    ));
    pb.finish_and_clear();
    std::panic::set_hook(hook);
    println!("bench fuzz: seed {seed}, {cases} cases per target ({text_cases} for text files)");
    println!("{:<48} {:>9} {:>9} {:>7} {:>9}", "target", "cases", "accepted", "panics", "cases/s");
    let mut rows = Vec::new();
    for (name, t) in &results {
        println!(
            "{name:<48} {:>9} {:>9} {:>7} {:>9.0}",
            t.cases,
            t.accepted,
            t.panics.len(),
            t.cases as f64 / t.seconds.max(1e-9)
        );
        rows.push(json!({"target": name, "cases": t.cases, "accepted": t.accepted, "panic_seeds": t.panics, "seconds": t.seconds}));
    }
    if let Some(f) = json_file {
        std::fs::write(&f, serde_json::to_string_pretty(&json!({"seed": seed, "targets": rows}))? + "\n")
            .with_context(|| format!("cannot write {}", f.display()))?;
    }
    let panics: u64 = results.iter().map(|(_, t)| t.panics.len() as u64).sum();
    if panics > 0 {
        bail!("{panics} cases panicked; their seeds are in the table's JSON (--json FILE)");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicking_case_is_caught_and_its_seed_kept() {
        let hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let t = run_target(200, 3, |c| {
            assert!(c.next_u64() % 4 != 0, "a bug");
            true
        });
        std::panic::set_hook(hook);
        assert_eq!(t.cases, 200);
        assert!((20..90).contains(&t.panics.len()), "about a quarter panicked: {}", t.panics.len());
        assert_eq!(t.accepted as usize + t.panics.len(), 200);
        // A kept seed replays its case.
        let mut c = Coin::new(t.panics[0]);
        assert_eq!(c.next_u64() % 4, 0);
    }
}
