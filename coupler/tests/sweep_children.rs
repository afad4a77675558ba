//! `child_runs::run_all` with a stand-in for `coupler run`: a shell script that writes the
//! summary a run would (or fails like one), so that the scheduling and the outcomes are
//! checked without solvers: every member runs once with its own arguments, never more than
//! `jobs` at a time, a failure does not stop the others and its reason is kept.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

use coupler::batch::child_runs::{log_path, run_all, Outcome};
use coupler::batch::variants::Variant;

/// The stand-in: `run BASE --out DIR [--set KEY=VALUE]...`. It marks itself running in
/// `<DIR>/../running/`, records how many members it saw running, and then
/// - with `--set fail=stop`: writes a summary whose status is a failure reason, exits 1;
/// - with `--set fail=early`: prints an error and exits 2 without a summary (a scene error);
/// - else: writes a completed summary with its `--set x=` value as `max_pressure_pa`.
const SCRIPT: &str = r#"#!/bin/sh
dir="$4"; x=""; fail=""
shift 4
while [ $# -gt 0 ]; do
  case "$2" in x=*) x="${2#x=}";; fail=*) fail="${2#fail=}";; esac
  shift 2
done
running="$dir/../running"; mkdir -p "$running" "$dir"
touch "$running/$(basename "$dir")"
ls "$running" | wc -l >> "$dir/../concurrency"
sleep 0.2
rm "$running/$(basename "$dir")"
case "$fail" in
  stop) echo '{"status": "window 3: did not converge", "windows": 2}' > "$dir/summary.json"; echo "error: run stopped: window 3" >&2; exit 1;;
  early) echo "error: scene.toml: key 'x' = -1: a positive number" >&2; exit 2;;
esac
echo "{\"status\": \"completed\", \"max_pressure_pa\": $x, \"windows\": 10}" > "$dir/summary.json"
"#;

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("coupler-sweep-children-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch");
    dir
}

fn stand_in(dir: &Path) -> PathBuf {
    let file = dir.join("fake-coupler");
    std::fs::write(&file, SCRIPT).expect("write script");
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o755)).expect("chmod");
    file
}

fn variant(label: &str, set: &str) -> Variant {
    Variant { label: label.into(), removes: vec![], sets: vec![set.to_string()] }
}

#[test]
fn members_run_at_most_jobs_at_a_time_and_failures_keep_their_reason() {
    let dir = scratch("jobs");
    let program = stand_in(&dir);
    let out = dir.join("out");
    std::fs::create_dir_all(&out).expect("out");
    let variants = vec![
        variant("a", "x=1.5"),
        variant("b", "fail=stop"),
        variant("c", "x=2.5"),
        variant("d", "fail=early"),
        variant("e", "x=4.5"),
    ];
    let mut seen = Vec::new();
    let runs = run_all(&program, Path::new("base.toml"), &variants, &out, 2, &mut |r| seen.push(r.label.clone()))
        .expect("run all");
    assert_eq!(
        runs.iter().map(|r| r.label.as_str()).collect::<Vec<_>>(),
        ["a", "b", "c", "d", "e"],
        "in the variants' order"
    );
    seen.sort();
    assert_eq!(seen, ["a", "b", "c", "d", "e"], "each member reported once as it ended");

    for (run, x) in [(&runs[0], 1.5), (&runs[2], 2.5), (&runs[4], 4.5)] {
        assert_eq!(run.outcome, Outcome::Completed, "{}", run.label);
        assert_eq!(run.value("max_pressure_pa"), Some(x), "{}: its own --set reached it", run.label);
        assert_eq!(run.dir, out.join(&run.label));
    }
    assert_eq!(runs[1].outcome, Outcome::Failed("window 3: did not converge".into()), "the summary's reason");
    assert_eq!(runs[1].value("windows"), Some(2.0), "a failed run keeps its summary");
    match &runs[3].outcome {
        Outcome::Failed(reason) => {
            assert!(reason.starts_with("scene.toml: key 'x' = -1") && reason.contains("exit code 2"), "{reason}");
        }
        other => panic!("d failed before writing a summary: {other:?}"),
    }
    assert!(runs[3].summary.is_none());

    let log = std::fs::read_to_string(log_path(&out, "b")).expect("log of b");
    assert!(
        log.starts_with(&format!(
            "$ {} run base.toml --out {} --set fail=stop\n",
            program.display(),
            out.join("b").display()
        )),
        "{log}"
    );
    assert!(log.contains("error: run stopped: window 3"), "{log}");

    let counts: Vec<usize> = std::fs::read_to_string(out.join("concurrency"))
        .expect("counts")
        .lines()
        .map(|l| l.trim().parse().expect("count"))
        .collect();
    assert_eq!(counts.len(), 5);
    assert!(counts.iter().all(|&n| (1..=2).contains(&n)), "never more than 2 members at once: {counts:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_stale_summary_of_an_earlier_sweep_does_not_stand_for_a_member() {
    let dir = scratch("stale");
    let program = stand_in(&dir);
    let out = dir.join("out");
    std::fs::create_dir_all(out.join("d")).expect("member folder");
    std::fs::write(out.join("d").join("summary.json"), r#"{"status": "completed"}"#).expect("stale summary");
    let runs =
        run_all(&program, Path::new("base.toml"), &[variant("d", "fail=early")], &out, 1, &mut |_| {}).expect("run");
    assert!(matches!(runs[0].outcome, Outcome::Failed(_)), "{:?}", runs[0].outcome);
    assert!(runs[0].summary.is_none());
    let _ = std::fs::remove_dir_all(&dir);
}
