//! A study file with fewer than two levels: `coupler study` exits 2 before any level runs,
//! naming the file, the key, the value and what is allowed.

use std::process::Command;

#[test]
fn coupler_study_exits_2_on_a_single_level() {
    let dir = std::env::temp_dir().join(format!("coupler-study-levels-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("one-level.toml");
    std::fs::write(&file, "base = \"unused.toml\"\n[[levels]]\nlabel = \"only\"\n").expect("write study");
    let r = Command::new(env!("CARGO_BIN_EXE_coupler"))
        .arg("study")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .expect("run coupler");
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{stderr}");
    for part in ["one-level.toml", "key 'levels'", "invalid length 1", "at least two levels"] {
        assert!(stderr.contains(part), "'{stderr}' does not mention '{part}'");
    }
    assert!(!dir.join("out").exists(), "nothing ran");
    let _ = std::fs::remove_dir_all(&dir);
}
