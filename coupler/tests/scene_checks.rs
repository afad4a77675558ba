//! What the scene's types and its validation refuse before anything starts: counts that must
//! not be zero (refused by their type when the scene is read), and names that several parts
//! of the scene look up (an exchange's data name). Each error names the file, the key, the
//! value and what is allowed; `coupler` exits 2 with it (tests/tests/system_faults.rs).

use std::path::Path;

use coupler::scene::Scene;

const SCENE: &str = r#"
[run]
name = "checks"
end_time = 1.0
[coupling]
first = "a"
window = 0.1
convergence = [ { data = "x", measure = "absolute", limit = 1e-10 } ]
exchange = [
  { data = "y", from = "a", to = "b", mapping = "nearest-neighbor" },
  { data = "x", from = "b", to = "a", mapping = "nearest-neighbor" },
]
[participants.a]
program = "unused"
[participants.b]
program = "unused"
"#;

fn load(text: &str) -> Result<Scene, String> {
    Scene::from_table(Path::new("checks.toml"), text.parse().expect("toml")).map_err(|e| e.to_string())
}

#[test]
fn the_base_scene_is_valid() {
    let scene = load(SCENE).expect("valid");
    assert_eq!((scene.coupling.max_iterations.get(), scene.coupling.min_iterations.get()), (50, 1));
}

#[test]
fn zero_iteration_counts_are_refused_by_their_type() {
    for key in ["max_iterations", "min_iterations"] {
        let text = SCENE.replace("window = 0.1", &format!("window = 0.1\n{key} = 0"));
        let e = load(&text).expect_err(key);
        assert!(
            e.contains("checks.toml")
                && e.contains(&format!("coupling.{key}"))
                && e.contains("`0`")
                && e.contains("nonzero"),
            "{key}: {e}"
        );
    }
    let e = load(&SCENE.replace("window = 0.1", "window = 0.1\nmax_iterations = 3\nmin_iterations = 4"))
        .expect_err("min above max");
    assert!(e.contains("coupling.min_iterations") && e.contains("1 ..= max_iterations (3)"), "{e}");
}

#[test]
fn an_exchange_data_name_given_twice_is_refused() {
    let text = SCENE.replace(
        r#"  { data = "x", from = "b", to = "a", mapping = "nearest-neighbor" },"#,
        r#"  { data = "x", from = "b", to = "a", mapping = "nearest-neighbor" },
  { data = "y", from = "b", to = "a", mapping = "nearest-neighbor" },"#,
    );
    let e = load(&text).expect_err("y twice");
    assert!(
        e.contains("checks.toml")
            && e.contains("coupling.exchange.2.data")
            && e.contains("\"y\"")
            && e.contains("coupling.exchange.0 has it"),
        "{e}"
    );
}

/// The acceleration's counts are non-zero types; the acceleration is read as a flat table, so
/// a 0 is reported at its full key (serde's internally tagged enum reported only
/// `coupling.acceleration`). Each case: the acceleration table and the key expected.
const ZERO_COUNTS: [(&str, &str); 5] = [
    (r#"{ kind = "iqn-ils", data = ["x"], max_used_iterations = 0 }"#, "coupling.acceleration.max_used_iterations"),
    (r#"{ kind = "iqn-imvj", data = ["x"], max_used_iterations = 0 }"#, "coupling.acceleration.max_used_iterations"),
    (
        r#"{ kind = "iqn-imvj", data = ["x"], restart = { kind = "rs-ls", chunk_size = 0 } }"#,
        "coupling.acceleration.restart.chunk_size",
    ),
    (
        r#"{ kind = "iqn-ils", data = ["x"], preconditioner = { kind = "residual-sum", freeze_after = 0 } }"#,
        "coupling.acceleration.preconditioner.freeze_after",
    ),
    (
        r#"{ kind = "aitken", preconditioner = { kind = "value", freeze_after = 0 } }"#,
        "coupling.acceleration.preconditioner.freeze_after",
    ),
];

fn with_acceleration(table: &str) -> String {
    SCENE.replace("window = 0.1", &format!("window = 0.1\nacceleration = {table}"))
}

#[test]
fn zero_acceleration_counts_are_refused_at_their_full_key() {
    for (table, key) in ZERO_COUNTS {
        let e = load(&with_acceleration(table)).expect_err(table);
        assert!(
            e.contains("checks.toml")
                && e.contains(&format!("key '{key}'"))
                && e.contains("`0`")
                && e.contains("nonzero"),
            "{table}: {e}"
        );
    }
    // The same tables with 1 are valid: the refusal is the zero's, not the table's.
    for (table, _) in ZERO_COUNTS {
        load(&with_acceleration(&table.replace("= 0 ", "= 1 "))).expect(table);
    }
}

#[test]
fn a_key_of_another_acceleration_kind_is_named_with_the_kinds_keys() {
    let e = load(&with_acceleration(r#"{ kind = "iqn-ils", data = ["x"], restart = { kind = "none" } }"#))
        .expect_err("restart is IMVJ's");
    assert!(
        e.contains("key 'coupling.acceleration'")
            && e.contains("unknown field `restart` for kind \"iqn-ils\"")
            && e.contains("`max_used_iterations`"),
        "{e}"
    );
    let e = load(&with_acceleration(r#"{ kind = "constant" }"#)).expect_err("relaxation is required");
    assert!(e.contains("missing field `relaxation`"), "{e}");
    let e = load(&with_acceleration(
        r#"{ kind = "iqn-imvj", data = ["x"], restart = { kind = "rs-0", truncation = 1e-3 } }"#,
    ))
    .expect_err("truncation is RS-SVD's");
    assert!(
        e.contains("key 'coupling.acceleration.restart'") && e.contains("unknown field `truncation` for kind \"rs-0\""),
        "{e}"
    );
    let e = load(&with_acceleration(r#"{ kind = "iqn-mvj", data = ["x"] }"#)).expect_err("no such kind");
    assert!(e.contains("key 'coupling.acceleration.kind'") && e.contains("iqn-imvj"), "{e}");
}

/// Through the binary: `coupler check` exits 2 before any participant starts, and the message
/// names the file, the full key, the value and what is allowed.
#[test]
fn coupler_check_exits_2_on_a_zero_count() {
    let dir = std::env::temp_dir().join(format!("coupler-zero-counts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for (i, (table, key)) in ZERO_COUNTS.iter().enumerate() {
        let path = dir.join(format!("zero-{i}.toml"));
        std::fs::write(&path, with_acceleration(table)).expect("write scene");
        let r =
            std::process::Command::new(env!("CARGO_BIN_EXE_coupler")).arg("check").arg(&path).output().expect("run");
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{table}: {stderr}");
        assert!(
            stderr.contains(&format!("zero-{i}.toml")) && stderr.contains(key) && stderr.contains("expected a nonzero"),
            "{table}: {stderr}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
