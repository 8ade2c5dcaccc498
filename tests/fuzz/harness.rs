//! The mutation engine and the properties every target must hold.

use std::path::PathBuf;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// What a target did with one input.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// accepted (or not the target's business, e.g. a reply for another chair)
    Accepted,
    /// refused with this message, exactly as the user, the client or the log sees it
    Refused(String),
}

/// Runs one input through a parser; panics are failures.
pub type RunFn = dyn Fn(&[u8]) -> Outcome + Send + Sync;

/// A parser of outside data under fuzzing.
#[derive(Clone)]
pub struct Target {
    pub name: &'static str,
    /// valid inputs to mutate
    pub seeds: Vec<Vec<u8>>,
    /// tokens of this format to insert, beside [`HOSTILE`] and the words of the seeds
    pub tokens: Vec<Vec<u8>>,
    /// runs one input; panics are failures
    pub run: std::sync::Arc<RunFn>,
}

impl std::fmt::Debug for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Target").field("name", &self.name).finish()
    }
}

/// Tokens that break parsers.
pub const HOSTILE: &[&str] = &[
    "1e308",
    "-1e308",
    "1e309",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1e-320",
    "-0",
    "0",
    "-1",
    "255",
    "256",
    "65535",
    "65536",
    "4294967296",
    "18446744073709551616",
    "9223372036854775807",
    "100000",
    "100000 100000",
    "0.0",
    "\"\"",
    "\"",
    "'",
    "[",
    "]",
    "{",
    "}",
    "[[",
    "]]",
    ",",
    ":",
    "=",
    "\n",
    "\r\n",
    "\t",
    "#",
    "\\",
    "\\u0000",
    "null",
    "true",
    "false",
    "\u{feff}",
    "\u{1F600}",
    "é",
    "\"\"\"",
    "'''",
    "- ",
    "&a",
    "*a",
    "!!binary",
    "<<: *a",
    "~",
];

/// Cases per target (`FUZZ_CASES`, default 1000).
fn cases() -> u32 {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000)
}

pub fn regressions_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions")
}

fn failures_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"));
    target.join("fuzz-failures")
}

#[derive(Debug, Clone)]
enum Mutation {
    /// flip one bit
    Flip { at: u16, bit: u8 },
    /// insert a dictionary token
    Insert { at: u16, token: u16 },
    /// replace `len` bytes by a dictionary token
    Replace { at: u16, len: u8, token: u16 },
    /// delete `len` bytes
    Delete { at: u16, len: u8 },
    /// repeat `len` bytes `times` times (long lines, deep nesting)
    Repeat { at: u16, len: u8, times: u16 },
    /// insert random bytes
    Bytes { at: u16, bytes: Vec<u8> },
    /// cut the input here
    Truncate { at: u16 },
}

#[derive(Debug, Clone)]
enum Case {
    Mutated {
        seed: usize,
        mutations: Vec<Mutation>,
    },
    Random(Vec<u8>),
}

fn position(at: u16, len: usize) -> usize {
    (usize::from(at) * (len + 1)) / (usize::from(u16::MAX) + 1)
}

fn apply(input: &mut Vec<u8>, m: &Mutation, dictionary: &[Vec<u8>]) {
    let token = |t: u16| dictionary[usize::from(t) % dictionary.len()].clone();
    match m {
        Mutation::Flip { at, bit } => {
            if !input.is_empty() {
                let i = position(*at, input.len() - 1);
                input[i] ^= 1 << (bit % 8);
            }
        }
        Mutation::Insert { at, token: t } => {
            let i = position(*at, input.len());
            input.splice(i..i, token(*t));
        }
        Mutation::Replace { at, len, token: t } => {
            let i = position(*at, input.len());
            let end = (i + usize::from(*len)).min(input.len());
            input.splice(i..end, token(*t));
        }
        Mutation::Delete { at, len } => {
            let i = position(*at, input.len());
            let end = (i + usize::from(*len)).min(input.len());
            input.drain(i..end);
        }
        Mutation::Repeat { at, len, times } => {
            let i = position(*at, input.len());
            let end = (i + usize::from(*len).max(1)).min(input.len());
            let part = input[i..end].to_vec();
            // at most 64 kB more, so a case stays fast
            let times = usize::from(*times).min(65_536 / part.len().max(1));
            let more: Vec<u8> = part
                .iter()
                .copied()
                .cycle()
                .take(part.len() * times)
                .collect();
            input.splice(end..end, more);
        }
        Mutation::Bytes { at, bytes } => {
            let i = position(*at, input.len());
            input.splice(i..i, bytes.iter().copied());
        }
        Mutation::Truncate { at } => {
            let i = position(*at, input.len());
            input.truncate(i);
        }
    }
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<u16>(), any::<u8>()).prop_map(|(at, bit)| Mutation::Flip { at, bit }),
        (any::<u16>(), any::<u16>()).prop_map(|(at, token)| Mutation::Insert { at, token }),
        (any::<u16>(), 0u8..16, any::<u16>()).prop_map(|(at, len, token)| Mutation::Replace {
            at,
            len,
            token
        }),
        (any::<u16>(), 1u8..64).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (any::<u16>(), 1u8..32, 1u16..4000).prop_map(|(at, len, times)| Mutation::Repeat {
            at,
            len,
            times
        }),
        (any::<u16>(), proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Mutation::Bytes { at, bytes }),
        any::<u16>().prop_map(|at| Mutation::Truncate { at }),
    ]
}

/// The words of the seeds (runs of letters, digits, `_`, `-`, `.`) and the format's tokens.
fn dictionary(target: &Target) -> Vec<Vec<u8>> {
    let mut words: Vec<Vec<u8>> = HOSTILE.iter().map(|t| t.as_bytes().to_vec()).collect();
    words.push("9".repeat(300).into_bytes());
    words.push("a".repeat(5000).into_bytes());
    words.extend(target.tokens.iter().cloned());
    for seed in &target.seeds {
        for w in seed.split(|b| !(b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))) {
            if w.len() >= 2 && w.len() <= 40 && !words.iter().any(|x| x == w) {
                words.push(w.to_vec());
            }
        }
    }
    words
}

fn build(case: &Case, seeds: &[Vec<u8>], dictionary: &[Vec<u8>]) -> Vec<u8> {
    match case {
        Case::Random(bytes) => bytes.clone(),
        Case::Mutated { seed, mutations } => {
            let mut input = seeds[seed % seeds.len()].clone();
            for m in mutations {
                apply(&mut input, m, dictionary);
            }
            input
        }
    }
}

/// The properties: no panic; a refusal is short.
fn check(target: &Target, input: &[u8]) -> Result<Outcome, String> {
    let run = std::sync::Arc::clone(&target.run);
    let owned = input.to_vec();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || run(&owned)));
    match outcome {
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(format!("panicked: {msg}"))
        }
        Ok(Outcome::Refused(msg)) if !wheelchair_core::refusal::is_short(&msg) => Err(format!(
            "a refusal is not short ({} characters): {}…",
            msg.chars().count(),
            msg.chars().take(200).collect::<String>()
        )),
        Ok(o) => Ok(o),
    }
}

fn keep_failure(target: &Target, input: &[u8]) -> PathBuf {
    let dir = failures_dir();
    let _ = std::fs::create_dir_all(&dir);
    let file = dir.join(format!("{}.bin", target.name));
    let _ = std::fs::write(&file, input);
    file
}

/// Replays the target's regression inputs, then runs `FUZZ_CASES` cases; prints the counts.
pub fn fuzz(target: &Target) {
    let regressions = regressions_dir().join(target.name);
    let mut replayed = 0;
    if let Ok(entries) = std::fs::read_dir(&regressions) {
        for e in entries {
            let path = e.expect("entry").path();
            let input = std::fs::read(&path).expect("regression input");
            if let Err(problem) = check(target, &input) {
                panic!("{}: regression {}: {problem}", target.name, path.display());
            }
            replayed += 1;
        }
    }
    for seed in &target.seeds {
        assert_eq!(
            check(target, seed),
            Ok(Outcome::Accepted),
            "{}: a seed is refused: {}",
            target.name,
            String::from_utf8_lossy(seed)
        );
    }
    let seed: u64 = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64)
        });
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        max_shrink_iters: 2000,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &seed_bytes),
    );
    let dictionary = dictionary(target);
    let strategy = prop_oneof![
        9 => (0..target.seeds.len(), proptest::collection::vec(mutation(), 1..8))
            .prop_map(|(seed, mutations)| Case::Mutated { seed, mutations }),
        1 => proptest::collection::vec(any::<u8>(), 0..512).prop_map(Case::Random),
    ];
    let counts = std::cell::RefCell::new((0u64, 0u64));
    let started = std::time::Instant::now();
    let result = runner.run(&strategy, |case| {
        let input = build(&case, &target.seeds, &dictionary);
        match check(target, &input) {
            Ok(Outcome::Accepted) => counts.borrow_mut().0 += 1,
            Ok(Outcome::Refused(_)) => counts.borrow_mut().1 += 1,
            Err(problem) => {
                let kept = keep_failure(target, &input);
                return Err(TestCaseError::fail(format!(
                    "{problem} (input in {})",
                    kept.display()
                )));
            }
        }
        Ok(())
    });
    let (accepted, refused) = *counts.borrow();
    println!(
        "fuzz {:<22} {:>6} cases ({accepted} accepted, {refused} refused) + {} seeds + {replayed} regressions in {:.1} s, FUZZ_SEED={seed}",
        target.name,
        accepted + refused,
        target.seeds.len(),
        started.elapsed().as_secs_f64()
    );
    if let Err(e) = result {
        panic!(
            "{}: {e}\n(replay with FUZZ_SEED={seed}; once fixed, keep the input in tests/fuzz/regressions/{}/)",
            target.name, target.name
        );
    }
}
