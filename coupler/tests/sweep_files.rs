//! The sweep and study files in cases/ (TOML files with a top-level `base`): each loads, each of
//! its members or levels derives a scene the coupler accepts, every key they use is documented
//! in docs/sweep-and-study.md, and the permeability sweep's c0 values give the K(0.5) its labels
//! name.

use std::path::{Path, PathBuf};

use coupler::batch::study::Study;
use coupler::batch::sweep::Sweep;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace above coupler/").to_path_buf()
}

fn toml_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            toml_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "toml") {
            out.push(path);
        }
    }
}

/// (file, table) of every sweep or study file in cases/.
fn parameter_files() -> Vec<(PathBuf, toml::Table)> {
    let mut files = Vec::new();
    toml_files(&workspace().join("cases"), &mut files);
    files
        .into_iter()
        .filter_map(|f| {
            let table: toml::Table =
                std::fs::read_to_string(&f).expect("read").parse().unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            table.contains_key("base").then_some((f, table))
        })
        .collect()
}

fn is_study(table: &toml::Table) -> bool {
    table.contains_key("levels")
}

#[test]
fn every_sweep_and_study_file_derives_valid_scenes() {
    let files = parameter_files();
    let sweeps = files.iter().filter(|(_, t)| !is_study(t)).count();
    let studies = files.len() - sweeps;
    assert!(
        sweeps >= 4 && studies >= 2,
        "the four sweeps of DESIGN.md 3 and two studies: {sweeps} sweeps, {studies} studies"
    );
    for (file, table) in &files {
        let (base, variants) = if is_study(table) {
            let s = Study::load(file, &[]).unwrap_or_else(|e| panic!("{e}"));
            // three levels give an observed order and a Richardson value; a fourth checks that
            // order (issue 6, issue 14)
            assert!(s.levels.len() >= 4, "{}: a study has at least 4 levels", file.display());
            // the Richardson extrapolation assumes one refinement ratio: the levels' windows
            // step by it (to the 5 significant digits the files give them, 1e-4)
            let windows: Vec<f64> = s
                .levels
                .iter()
                .map(|v| v.scene(&s.base).unwrap_or_else(|e| panic!("{}: '{}': {e}", file.display(), v.label)))
                .map(|scene| scene.coupling.window)
                .collect();
            for pair in windows.windows(2) {
                let ratio = pair[0] / pair[1];
                assert!(
                    (ratio / s.config.refinement_ratio - 1.0).abs() < 1e-4,
                    "{}: windows {pair:?} step by {ratio}, refinement_ratio is {}",
                    file.display(),
                    s.config.refinement_ratio
                );
            }
            (s.base, s.levels)
        } else {
            let s = Sweep::load(file, &[]).unwrap_or_else(|e| panic!("{e}"));
            (s.base, s.members)
        };
        for v in &variants {
            let scene = v.scene(&base).unwrap_or_else(|e| panic!("{}: '{}': {e}", file.display(), v.label));
            assert!(!scene.participants.is_empty());
        }
    }
}

/// The key paths of a sweep or study file (`members[].label`, `analytic.<quantity>`).
fn keys(table: &toml::Table) -> Vec<String> {
    let mut out = Vec::new();
    for (key, value) in table {
        match value {
            toml::Value::Array(items) if items.iter().all(toml::Value::is_table) && !items.is_empty() => {
                for item in items.iter().filter_map(toml::Value::as_table) {
                    out.extend(item.keys().map(|k| format!("{key}[].{k}")));
                }
            }
            toml::Value::Table(_) if key == "analytic" => out.push("analytic.<quantity>".into()),
            _ => {}
        }
        out.push(key.clone());
    }
    out
}

#[test]
fn every_key_they_use_is_documented() {
    let doc_file = workspace().join("docs/sweep-and-study.md");
    let doc = std::fs::read_to_string(&doc_file).unwrap_or_else(|e| panic!("{}: {e}", doc_file.display()));
    let rows: Vec<&str> = doc.lines().filter(|l| l.starts_with("| `")).collect();
    for (file, table) in parameter_files() {
        for key in keys(&table) {
            let documented = rows.iter().any(|r| r.starts_with(&format!("| `{key}` |")));
            assert!(documented, "docs/sweep-and-study.md has no table row for `{key}` (used in {})", file.display());
        }
    }
    // every field of the file types, from a file that sets them all (deny_unknown_fields: a
    // renamed field fails to parse here)
    let full = "base = \"r.toml\"\ntitle = \"t\"\nparameter = \"p\"\nset = []\nplots = [\"a\"]\ntable = [\"b\"]\nmembers = [{ label = \"l\", value = 1, remove = [], set = [] }]\n";
    let parsed: coupler::batch::sweep::SweepFile = toml::from_str(full).expect("a full sweep file");
    assert_eq!(parsed.members.len(), 1);
    let full_study = "base = \"r.toml\"\ntitle = \"t\"\nset = []\nquantities = [\"q\"]\nanalytic = { q = 1.0 }\nlevels = [{ label = \"l\", remove = [], set = [] }, { label = \"m\" }]\n";
    let parsed_study: coupler::batch::study::StudyFile = toml::from_str(full_study).expect("a full study file");
    assert_eq!(parsed_study.levels.as_slice().len(), 2);
    for text in [full, full_study] {
        for key in keys(&text.parse().expect("toml")) {
            assert!(
                rows.iter().any(|r| r.starts_with(&format!("| `{key}` |"))),
                "docs/sweep-and-study.md has no row for `{key}`"
            );
        }
    }
}

#[test]
fn the_permeability_members_have_the_k_their_labels_name() {
    let file = workspace().join("cases/sandwich/sweeps/permeability.toml");
    let sweep = Sweep::load(&file, &[]).expect("permeability sweep");
    let base: toml::Table = std::fs::read_to_string(&sweep.base).expect("base").parse().expect("base TOML");
    let c1 = base["participants"]["flow"]["permeability"]["c1"].as_float().expect("c1");
    for (i, member) in sweep.config.members.iter().enumerate() {
        let nominal: f64 =
            member.label.trim_start_matches('K').parse().unwrap_or_else(|_| panic!("label {}", member.label));
        let c0 = member.value.as_ref().and_then(toml::Value::as_float).unwrap_or_else(|| panic!("member {i} value"));
        let k = c0 * (0.5 * c1).exp();
        // c1 = -9.2103 rounds ln(1e-4) = -9.21034: K(0.5) = 1.00002 x nominal (DESIGN.md 3's c0 = 1e-8)
        assert!((k / nominal - 1.0).abs() < 3e-5, "{}: K(0.5) = {k:e}", member.label);
    }
}
