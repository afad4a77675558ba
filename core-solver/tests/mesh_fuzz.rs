//! Property tests of the mesh readers: `.inp` decks written by `calculix::deck` from box models
//! (quad8 and hex20) and the `.msh` fixtures, mutated line by line (deleted, duplicated,
//! swapped, numbers replaced by huge, negative, non-finite or non-numbers) and byte by byte.
//! Every input ends in an error or a mesh that `Mesh::validate` can check; nothing panics.

mod common;

use std::sync::OnceLock;

use core_solver::calculix::{deck, DeckMaterial};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn config(cases: u32) -> Config {
    Config { cases, failure_persistence: None, rng_seed: RngSeed::Fixed(0x3e5_f022), ..Config::default() }
}

/// Valid decks to start from: a 2D quad8 and a 3D hex20 box, as `calculix::deck` writes them.
fn decks() -> &'static [String] {
    static DECKS: OnceLock<Vec<String>> = OnceLock::new();
    DECKS.get_or_init(|| {
        let material = "material = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n";
        [
            "geometry = { length = 0.2, height = 0.02 }\nmesh = { nx = 3, ny = 2 }",
            "geometry = { length = 0.1, height = 0.02, width = 0.02 }\nmesh = { nx = 2, ny = 1, nz = 1, element = \"hex20\" }",
        ]
        .iter()
        .map(|core| deck(&common::solver(&format!("{material}{core}")).model, &[], DeckMaterial::Linear))
        .collect()
    })
}

fn msh_fixtures() -> &'static [Vec<u8>] {
    static FILES: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    FILES.get_or_init(|| {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
        ["strip_quad8.msh", "block_hex20.msh"].iter().map(|f| std::fs::read(dir.join(f)).expect("fixture")).collect()
    })
}

const REPLACEMENTS: [&str; 13] = [
    "",
    "x",
    "-1",
    "0",
    "-0.0",
    "nan",
    "inf",
    "1e999",
    "1e308",
    "99999999999999999999",
    "4294967296",
    "-9223372036854775809",
    "1,2",
];

#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    /// Replaces the n-th whitespace/comma-separated token of a line with `REPLACEMENTS[k]`.
    ReplaceToken {
        line: usize,
        nth: usize,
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
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        3 => (any::<usize>(), 0usize..24, 0..REPLACEMENTS.len()).prop_map(|(line, nth, k)| Mutation::ReplaceToken { line, nth, k }),
        1 => (any::<usize>(), 1u8..=255).prop_map(|(at, mask)| Mutation::FlipByte { at, mask }),
        1 => any::<usize>().prop_map(Mutation::Truncate),
    ]
}

/// Byte ranges of the tokens of `line` (separated by spaces, tabs and commas).
fn tokens(line: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in line.char_indices().chain(std::iter::once((line.len(), ' '))) {
        let separator = c == ' ' || c == '\t' || c == ',';
        match (start, separator) {
            (None, false) => start = Some(i),
            (Some(s), true) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    out
}

fn mutate(bytes: &mut Vec<u8>, m: &Mutation) {
    match m {
        Mutation::FlipByte { at, mask } => {
            let len = bytes.len().max(1);
            if let Some(b) = bytes.get_mut(at % len) {
                *b ^= mask;
            }
            return;
        }
        Mutation::Truncate(at) => {
            bytes.truncate(at % bytes.len().max(1));
            return;
        }
        _ => {}
    }
    let text = String::from_utf8_lossy(bytes).into_owned();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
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
        Mutation::ReplaceToken { line, nth, k } => {
            let l = &mut lines[line % n];
            let found = tokens(l);
            if let Some(&(from, to)) = found.get(nth % found.len().max(1)) {
                l.replace_range(from..to, REPLACEMENTS[*k]);
            }
        }
        Mutation::FlipByte { .. } | Mutation::Truncate(_) => unreachable!("handled on bytes"),
    }
    *bytes = (lines.join("\n") + "\n").into_bytes();
}

/// What a caller does with a parsed mesh: validate it, and if valid, walk every element.
fn use_mesh(mesh: &core_solver::mesh::Mesh) {
    if mesh.validate().is_ok() {
        for e in 0..mesh.element_count() {
            let _ = mesh.element_coords(e);
        }
    }
}

proptest! {
    #![proptest_config(config(5000))]

    #[test]
    fn mutated_inp_decks_parse_or_fail_cleanly(which in 0usize..2, mutations in prop::collection::vec(mutation(), 1..5)) {
        let mut bytes = decks()[which].clone().into_bytes();
        for m in &mutations {
            mutate(&mut bytes, m);
        }
        // the reader takes text: invalid UTF-8 is the file reader's error, tested below
        let text = String::from_utf8_lossy(&bytes);
        if let Ok(mesh) = core_solver::inp::parse_mesh(&text) {
            use_mesh(&mesh);
        }
    }

    /// The `$MeshFormat` header is kept: mshio 0.4.2 panics on some damaged headers (see
    /// `a_damaged_msh_header_is_an_error`), which core-solver does not catch yet.
    #[test]
    fn mutated_msh_bodies_parse_or_fail_cleanly(which in 0usize..2, mutations in prop::collection::vec(mutation(), 1..5)) {
        let file = &msh_fixtures()[which];
        let header_end = file.windows(14).position(|w| w == b"$EndMeshFormat").expect("MSH header") + 15;
        let mut body = file[header_end..].to_vec();
        for m in &mutations {
            mutate(&mut body, m);
        }
        let bytes = [&file[..header_end], &body].concat();
        if let Ok(mesh) = core_solver::msh::parse_mesh(&bytes) {
            use_mesh(&mesh);
        }
    }

    #[test]
    fn mutated_msh_files_parse_or_fail_cleanly(which in 0usize..2, mutations in prop::collection::vec(mutation(), 1..5)) {
        let mut bytes = msh_fixtures()[which].clone();
        for m in &mutations {
            mutate(&mut bytes, m);
        }
        if let Ok(mesh) = core_solver::msh::parse_mesh(&bytes) {
            use_mesh(&mesh);
        }
    }

    #[test]
    fn random_bytes_are_no_mesh(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        prop_assert!(core_solver::msh::parse_mesh(&bytes).is_err());
        prop_assert!(core_solver::inp::parse_mesh(&String::from_utf8_lossy(&bytes)).is_err());
    }
}

/// The unmutated inputs parse into valid meshes: the mutations start from valid files.
#[test]
fn the_starting_files_are_valid_meshes() {
    for d in decks() {
        core_solver::inp::parse_mesh(d).expect("deck parses").validate().expect("deck is a valid mesh");
    }
    for f in msh_fixtures() {
        core_solver::msh::parse_mesh(f).expect("msh parses").validate().expect("msh is a valid mesh");
    }
}

/// A file that is not UTF-8 is an error of the `.inp` file reader, not a panic.
#[test]
fn a_binary_inp_file_is_an_error() {
    let dir = common::scratch("binary-inp");
    let path = dir.join("part.inp");
    std::fs::write(&path, [0xff, 0xfe, b'*', b'N', 0x80]).expect("write");
    assert!(core_solver::inp::read_mesh(&path).is_err());
}

/// Found by the property test: a header data size that overflows u8 makes mshio 0.4.2 panic
/// (`unwrap` of a ParseIntError in its header parser); `msh::parse_mesh` turns that into an error.
#[test]
fn a_damaged_msh_header_is_an_error() {
    let file = String::from_utf8(msh_fixtures()[0].clone()).expect("ASCII fixture");
    let damaged = file.replacen("4.1 0 8", "4.1 0 4294967296", 1);
    assert_ne!(damaged, file);
    assert!(core_solver::msh::parse_mesh(damaged.as_bytes()).is_err());
}
