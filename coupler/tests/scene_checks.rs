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
