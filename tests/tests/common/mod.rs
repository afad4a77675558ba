//! Helpers for system tests that start real coupler processes.

#![allow(dead_code)]

pub mod member;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Tests that compare shared-memory listings before and after a run take this lock, so that
/// another test's run does not show up in their listing.
pub static IPC_LOCK: Mutex<()> = Mutex::new(());

pub fn lock() -> std::sync::MutexGuard<'static, ()> {
    IPC_LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// The project binaries sit next to this package's own binaries (`cargo test --workspace`).
pub fn bin(name: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_BIN_EXE_stub")).with_file_name(name);
    assert!(path.is_file(), "{} is not built: run the tests with `cargo test --release --workspace`", path.display());
    path
}

pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}

/// A fresh scratch folder for one test.
pub fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rtm-system-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Every file and folder iceoryx2 keeps (shared memory and its /tmp tree).
pub fn ipc_files() -> BTreeSet<PathBuf> {
    fn walk(dir: &Path, out: &mut BTreeSet<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            }
            out.insert(p);
        }
    }
    let mut out = BTreeSet::new();
    walk(Path::new("/tmp/iceoryx2"), &mut out);
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        out.extend(entries.flatten().map(|e| e.path()).filter(|p| {
            // iceoryx2's machine-wide management file outlives every run by design
            !p.to_string_lossy().ends_with("global_mgmt")
        }));
    }
    out
}

pub struct Outcome {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
    pub elapsed: Duration,
}

/// Runs the coupler with `args`, killing it after `limit` (no unbounded waits in tests).
pub fn coupler(args: &[&str], limit: Duration) -> Outcome {
    let started = Instant::now();
    let mut child = Command::new(bin("coupler"))
        .args(args)
        .current_dir(workspace())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start coupler");
    loop {
        if child.try_wait().expect("poll coupler").is_some() {
            break;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let out = child.wait_with_output().expect("coupler output");
    Outcome {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        elapsed: started.elapsed(),
    }
}

/// Rows of a CSV file as (header, rows of numbers); empty cells are NaN.
pub fn csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap_or("").split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect()).collect();
    (header, rows)
}

pub fn column(path: &Path, name: &str) -> Vec<f64> {
    let (header, rows) = csv(path);
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("{}: no column {name} in {header:?}", path.display()));
    rows.iter().map(|r| r[i]).collect()
}

pub fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary is JSON")
}

/// Two `stub`s on 3 vertices coupled serial-implicit with Aitken: `a` writes y = cos(x), `b`
/// writes x = y, so every window converges to x = cos(x). `b_extra` is appended to b's table
/// (e.g. `faults = { ... }`). Windows are 1 s long.
pub fn cosine_pair_scene(dir: &Path, name: &str, end_time: f64, b_extra: &str) -> PathBuf {
    let text = format!(
        r#"
[run]
name = "{name}"
end_time = {end_time:?}

[coupling]
scheme = "serial-implicit"
first = "a"
window = 1.0
convergence = [ {{ data = "x", measure = "absolute", limit = 1e-8 }} ]
acceleration = {{ kind = "aitken", initial_relaxation = 0.5 }}
exchange = [
  {{ data = "y", from = "a", to = "b", mapping = "nearest-neighbor" }},
  {{ data = "x", from = "b", to = "a", mapping = "nearest-neighbor" }},
]

[participants.a]
program = "stub"
mesh = {{ kind = "line", start = [0.0, 0.0], end = [1.0, 0.0], vertices = 3 }}
read = [{{ name = "x" }}]
write = [{{ name = "y" }}]
model = {{ kind = "function", expression = "cos(u)" }}

[participants.b]
program = "stub"
mesh = {{ kind = "line", start = [0.0, 0.0], end = [1.0, 0.0], vertices = 3 }}
read = [{{ name = "y" }}]
write = [{{ name = "x" }}]
model = {{ kind = "function", expression = "u" }}
{b_extra}
"#
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).expect("write scene");
    path
}

/// The coupling iterations per window of a run folder's iterations.csv.
pub fn iterations(run: &Path) -> Vec<u32> {
    column(&run.join("iterations.csv"), "iterations").iter().map(|&v| v as u32).collect()
}

/// The iterations per window of preCICE 3.4.1's elastic-tube run (its iterations log, column 3).
pub fn precice_iterations() -> Vec<u32> {
    let path = workspace().join("cases/elastic-tube-1d/reference/precice-3.4.1-python-iterations.log");
    std::fs::read_to_string(path)
        .expect("reference log")
        .lines()
        .filter_map(|l| {
            let cols: Vec<&str> = l.split_whitespace().collect();
            cols.first()?.parse::<u32>().ok()?;
            cols.get(2)?.parse().ok()
        })
        .collect()
}

/// Meshes flow-solver/tests/meshes/NAME.geo (gmsh -DIM, `numbers` as -setnumber) into `dir`.
pub fn gmsh_flow_mesh(dir: &Path, name: &str, dim: usize, numbers: &[(&str, f64)]) -> PathBuf {
    let geo = workspace().join("flow-solver/tests/meshes").join(format!("{name}.geo"));
    let tag: Vec<String> = numbers.iter().map(|(k, v)| format!("{k}{v}")).collect();
    let out = dir.join(format!("{name}-{}.msh", tag.join("-")));
    let mut cmd = Command::new("gmsh");
    cmd.arg(format!("-{dim}")).arg(&geo);
    for (k, v) in numbers {
        cmd.args(["-setnumber", k, &v.to_string()]);
    }
    let status = cmd
        .args(["-v", "1", "-o"])
        .arg(&out)
        .status()
        .unwrap_or_else(|e| panic!("gmsh is needed (apt-get install gmsh; .ci/run installs it): {e}"));
    assert!(status.success(), "gmsh failed on {}", geo.display());
    out
}

/// `v` turned by `degrees` about the unit axis `k` (Rodrigues), as gmsh's Rotate does.
pub fn rotate(v: [f64; 3], k: [f64; 3], degrees: f64) -> [f64; 3] {
    let (s, c) = degrees.to_radians().sin_cos();
    let kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
    let kxv = [k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]];
    [0, 1, 2].map(|d| v[d] * c + kxv[d] * s + k[d] * kv * (1.0 - c))
}
