//! Property tests of the scene loader: the example scenes of `cases/`, mutated line by line
//! (deleted, duplicated, swapped, values replaced by strings, negatives, NaN, huge numbers) and
//! byte by byte, with random `--set` overrides, through `Scene::load` and `Scene::from_table`.
//! Every input ends in a scene or in an error whose message names the file; nothing panics.

use std::path::{Path, PathBuf};

use coupler::scene::Scene;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn config(cases: u32) -> Config {
    Config { cases, failure_persistence: None, rng_seed: RngSeed::Fixed(0x5ce_e5eed), ..Config::default() }
}

/// Every example scene of the repository (cases/**/*.toml), as text.
fn examples() -> Vec<(String, String)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases");
    let mut files = Vec::new();
    walk(&root, &mut files);
    files.sort();
    assert!(!files.is_empty(), "no example scenes under {}", root.display());
    files
        .iter()
        .map(|p| (p.display().to_string(), std::fs::read_to_string(p).expect("example scene")))
        // sweep and study files (a top-level `base`) are not scenes: coupler/tests/sweep_files.rs
        .filter(|(_, text)| text.parse::<toml::Table>().map_or(true, |t| !t.contains_key("base")))
        .collect()
}

/// Values a number may be replaced with: wrong type, out of range, not finite, overflowing.
const REPLACEMENTS: [&str; 12] =
    ["\"fast\"", "-1.0", "-0.0", "0", "nan", "inf", "-inf", "1e308", "1e-320", "99999999999999999999", "true", "[]"];

#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    /// Replaces the n-th number of a line with `REPLACEMENTS[k]`.
    ReplaceNumber {
        line: usize,
        nth: usize,
        k: usize,
    },
    /// Replaces a line's value (after `=`) with `REPLACEMENTS[k]`.
    ReplaceValue {
        line: usize,
        k: usize,
    },
    FlipByte {
        at: usize,
        mask: u8,
    },
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::DeleteLine),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        (any::<usize>(), 0usize..4, 0..REPLACEMENTS.len()).prop_map(|(line, nth, k)| Mutation::ReplaceNumber {
            line,
            nth,
            k
        }),
        (any::<usize>(), 0..REPLACEMENTS.len()).prop_map(|(line, k)| Mutation::ReplaceValue { line, k }),
        (any::<usize>(), 1u8..=255).prop_map(|(at, mask)| Mutation::FlipByte { at, mask }),
        any::<usize>().prop_map(Mutation::Truncate),
    ]
}

/// Byte ranges of the numbers in `line` (digits with sign, point and exponent).
fn numbers(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit() && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if starts {
            let from = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut j = i;
            while j < b.len() && (b[j].is_ascii_digit() || b"._eE+-".contains(&b[j])) {
                j += 1;
            }
            out.push((from, j));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

fn mutate(text: &mut Vec<u8>, m: &Mutation) {
    if let Mutation::FlipByte { at, mask } = m {
        let len = text.len().max(1);
        if let Some(b) = text.get_mut(at % len) {
            *b ^= mask;
        }
        return;
    }
    if let Mutation::Truncate(at) = m {
        text.truncate(at % text.len().max(1));
        return;
    }
    let source = String::from_utf8_lossy(text).into_owned();
    let mut lines: Vec<String> = source.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return;
    }
    let n = lines.len();
    match m {
        Mutation::DeleteLine(i) => {
            lines.remove(i % n);
        }
        Mutation::DuplicateLine(i) => {
            let l = lines[i % n].clone();
            lines.insert(i % n, l);
        }
        Mutation::SwapLines(a, b) => lines.swap(a % n, b % n),
        Mutation::ReplaceNumber { line, nth, k } => {
            let l = &mut lines[line % n];
            let found = numbers(l);
            if let Some(&(from, to)) = found.get(nth % found.len().max(1)) {
                l.replace_range(from..to, REPLACEMENTS[*k]);
            }
        }
        Mutation::ReplaceValue { line, k } => {
            let l = &mut lines[line % n];
            if let Some(eq) = l.find('=') {
                l.replace_range(eq + 1.., &format!(" {}", REPLACEMENTS[*k]));
            }
        }
        Mutation::FlipByte { .. } | Mutation::Truncate(_) => unreachable!("handled on bytes"),
    }
    *text = (lines.join("\n") + "\n").into_bytes();
}

/// A `--set` override: a key path of the scene's sections or random, and a replacement value.
fn overrides() -> impl Strategy<Value = Vec<String>> {
    let key = prop_oneof![
        Just("coupling.window".to_string()),
        Just("coupling.convergence.0.limit".to_string()),
        Just("coupling.acceleration.kind".to_string()),
        Just("run.end_time".to_string()),
        Just("coupling.exchange.9.data".to_string()),
        Just("run.name.deeper".to_string()),
        "[a-z_.0-9]{0,20}",
    ];
    let value = prop_oneof![(0..REPLACEMENTS.len()).prop_map(|k| REPLACEMENTS[k].to_string()), "\\PC{0,10}"];
    let item = prop_oneof![(key, value).prop_map(|(k, v)| format!("{k}={v}")), "\\PC{0,16}",];
    prop::collection::vec(item, 0..3)
}

/// Writes `bytes` to a file of its own (cases run in parallel threads) and loads it.
fn load(bytes: &[u8], overrides: &[String]) -> (PathBuf, Result<Scene, protocol::config::ConfigError>) {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!("scene-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(format!("mutant-{}.toml", NEXT.fetch_add(1, Ordering::Relaxed)));
    std::fs::write(&path, bytes).expect("write mutant");
    let result = Scene::load(&path, overrides);
    let _ = std::fs::remove_file(&path);
    (path, result)
}

proptest! {
    #![proptest_config(config(3000))]

    #[test]
    fn mutated_scenes_load_or_name_the_file(
        which in any::<usize>(),
        mutations in prop::collection::vec(mutation(), 1..5),
        overrides in overrides(),
    ) {
        let scenes = examples();
        let (origin, text) = &scenes[which % scenes.len()];
        let mut bytes = text.clone().into_bytes();
        for m in &mutations {
            mutate(&mut bytes, m);
        }
        let (path, result) = load(&bytes, &overrides);
        if let Err(e) = result {
            let message = e.to_string();
            prop_assert!(message.contains(&path.display().to_string()), "{origin} -> error without the file name: {message}");
        }
        // the same text as a table, without the file: the name given is the one in errors
        if let Ok(table) = String::from_utf8_lossy(&bytes).parse::<toml::Table>() {
            let name = Path::new("from-table.toml");
            if let Err(e) = Scene::from_table(name, table) {
                let message = e.to_string();
                prop_assert!(message.contains("from-table.toml"), "{origin} -> error without the file name: {message}");
            }
        }
    }
}

/// The unmutated examples load: the mutations start from valid scenes, so a failure above is
/// the mutation's, not the example's.
#[test]
fn every_example_scene_loads() {
    for (origin, text) in examples() {
        let (_, result) = load(text.as_bytes(), &[]);
        assert!(result.is_ok(), "{origin}: {}", result.err().map(|e| e.to_string()).unwrap_or_default());
    }
}
