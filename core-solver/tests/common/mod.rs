//! Helpers shared by the integration tests: scratch folders, scenes, a deterministic RNG.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use core_solver::model::Model;
use core_solver::CoreSolver;

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh folder under the system temp dir, unique per test process and call.
pub fn scratch(tag: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!("core-solver-test-{}-{tag}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// Writes a scene whose `[participants.core]` table is `core` (TOML lines) and returns its path.
pub fn scene(dir: &Path, core: &str) -> PathBuf {
    let path = dir.join("scene.toml");
    let text = format!(
        "[run]\nname = \"test\"\noutput_interval = 0.5\n\n[participants.core]\nprogram = \"core-solver\"\n{core}\n"
    );
    std::fs::write(&path, text).expect("write scene");
    path
}

/// Loads, validates and builds the core model of a scene.
pub fn model(scene: &Path) -> Model {
    let cfg = core_solver::config::load(scene, "core").expect("valid config");
    core_solver::model::build(&cfg, scene, "participants.core").expect("model builds")
}

pub fn solver(core: &str) -> CoreSolver {
    let dir = scratch("solver");
    CoreSolver::new(model(&scene(&dir, core))).expect("factorizes")
}

/// Small linear congruential generator: reproducible perturbations without a dependency.
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in [-1, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}
