//! `coupler bench`: one scene under several acceleration variants, side by side, with the
//! error of each against a reference run at tighter convergence limits.

use std::fmt::Write;
use std::path::PathBuf;

use crate::observer::NoObserver;
use crate::runner::{self, RunError, RunReport, RunStatus};
use crate::scene::Scene;

pub struct BenchOptions {
    /// Comma-separated variants (presets or inline TOML tables).
    pub variants: String,
    /// Runs per variant; the median wall time is reported.
    pub repeat: usize,
    pub dir: PathBuf,
}

/// What `--acceleration` accepts, for its error message.
const PRESETS: &str =
    "a preset (scene, none, constant[:w], aitken[:w0], iqn-ils[:w0], iqn-imvj[:w0]) or an inline TOML table";

/// The reference run tightens every convergence limit by this factor.
pub const REFERENCE_TIGHTENING: f64 = 100.0;

/// Splits at commas that are not inside braces or brackets.
fn split_top_level(s: &str) -> Vec<String> {
    let (mut parts, mut depth, mut current) = (Vec::new(), 0i32, String::new());
    for c in s.chars() {
        match c {
            '{' | '[' => depth += 1,
            '}' | ']' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(std::mem::take(&mut current).trim().to_string());
                continue;
            }
            _ => {}
        }
        current.push(c);
    }
    if !current.trim().is_empty() {
        parts.push(current.trim().to_string());
    }
    parts
}

/// The fields a preset that needs `data` accelerates: those of the scene's acceleration, else
/// every field the second participant writes.
fn accelerated_data(scene: &Scene) -> toml::Value {
    if let Some(data) = scene.table.get("coupling").and_then(|c| c.get("acceleration")).and_then(|a| a.get("data")) {
        return data.clone();
    }
    let second = scene.order().get(1).cloned().unwrap_or_default();
    toml::Value::Array(
        scene
            .coupling
            .exchange
            .iter()
            .filter(|e| e.from == second)
            .map(|e| toml::Value::String(e.data.clone()))
            .collect(),
    )
}

/// The acceleration table of a variant, or `None` for `scene`.
fn variant_table(scene: &Scene, variant: &str) -> Result<Option<toml::Value>, RunError> {
    let bad = |allowed: &str| {
        RunError::Scene(protocol::config::ConfigError::invalid(&scene.file, "--acceleration", variant, allowed))
    };
    let (name, arg) = match variant.split_once(':') {
        Some((n, a)) if !variant.starts_with('{') => (n, Some(a)),
        _ => (variant, None),
    };
    let number = |default: f64| -> Result<f64, RunError> {
        arg.map(|a| a.parse::<f64>().map_err(|_| bad("a number after ':', e.g. constant:0.5"))).unwrap_or(Ok(default))
    };
    let table = |text: String| -> Result<toml::Value, RunError> {
        format!("a = {text}").parse::<toml::Table>().ok().and_then(|mut t| t.remove("a")).ok_or_else(|| bad(PRESETS))
    };
    let data = accelerated_data(scene).to_string();
    Ok(match name {
        "scene" => None,
        "none" => Some(table("{ kind = \"none\" }".into())?),
        "constant" => Some(table(format!("{{ kind = \"constant\", relaxation = {} }}", number(0.5)?))?),
        "aitken" => {
            Some(table(format!("{{ kind = \"aitken\", initial_relaxation = {}, data = {data} }}", number(0.5)?))?)
        }
        "iqn-ils" => {
            Some(table(format!("{{ kind = \"iqn-ils\", initial_relaxation = {}, data = {data} }}", number(0.1)?))?)
        }
        // preCICE's IQN-IMVJ defaults (RS-SVD restart every 8 windows), the scene's data
        "iqn-imvj" => {
            Some(table(format!("{{ kind = \"iqn-imvj\", initial_relaxation = {}, data = {data} }}", number(0.1)?))?)
        }
        _ if variant.starts_with('{') => Some(table(variant.to_string())?),
        _ => return Err(bad(PRESETS)),
    })
}

fn with_acceleration(scene: &Scene, acceleration: Option<toml::Value>, tighten: f64) -> Result<Scene, RunError> {
    let mut table = scene.table.clone();
    if let Some(toml::Value::Table(coupling)) = table.get_mut("coupling") {
        if let Some(a) = acceleration {
            coupling.insert("acceleration".into(), a);
        }
        if let Some(toml::Value::Array(criteria)) = coupling.get_mut("convergence") {
            for c in criteria.iter_mut() {
                if let Some(toml::Value::Float(limit)) = c.get_mut("limit") {
                    *limit /= tighten;
                }
            }
        }
    }
    Ok(Scene::from_table(&scene.file, table)?)
}

fn relative_error(run: &RunReport, reference: &RunReport) -> Option<f64> {
    let (mut diff, mut norm) = (0.0, 0.0);
    for ((_, v), (_, r)) in run.progress.final_values.iter().zip(&reference.progress.final_values) {
        if v.len() != r.len() {
            return None;
        }
        diff += v.iter().zip(r).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
        norm += r.iter().map(|b| b * b).sum::<f64>();
    }
    (norm > 0.0).then(|| (diff / norm).sqrt())
}

fn safe_label(label: &str) -> String {
    label.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' { c } else { '_' }).take(60).collect()
}

/// Runs the variants and returns the comparison table as text.
pub fn run_bench(scene: &Scene, options: &BenchOptions) -> Result<String, RunError> {
    let variants = split_top_level(&options.variants);
    let mut rows: Vec<(String, RunReport, f64)> = Vec::new();
    let reference_scene = with_acceleration(scene, None, REFERENCE_TIGHTENING)?;
    let reference = runner::run(&reference_scene, &options.dir.join("reference"), &mut NoObserver)?;
    for (i, v) in variants.iter().enumerate() {
        let variant_scene = with_acceleration(scene, variant_table(scene, v)?, 1.0)?;
        let mut walls = Vec::new();
        let mut last = None;
        for _ in 0..options.repeat.max(1) {
            let report =
                runner::run(&variant_scene, &options.dir.join(format!("{i}-{}", safe_label(v))), &mut NoObserver)?;
            walls.push(report.summary.wall_time_s);
            last = Some(report);
        }
        walls.sort_by(f64::total_cmp);
        if let Some(report) = last {
            rows.push((v.clone(), report, walls[walls.len() / 2]));
        }
    }
    let names: Vec<String> = scene.order();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "reference: scene acceleration, convergence limits / {REFERENCE_TIGHTENING}: {} windows, {} iterations, status {}",
        reference.summary.windows, reference.summary.total_iterations, reference.summary.status
    );
    let mut header = format!(
        "{:<44} {:>7} {:>8} {:>6} {:>4} {:>9} {:>9} {:>9} {:>9} {:>10}",
        "variant", "windows", "total it", "mean", "max", "wall s", "map s", "accel s", "conv s", "exchange s"
    );
    for n in &names {
        let _ = write!(header, " {:>12}", format!("{n} s"));
    }
    let _ = writeln!(out, "{header} {:>10}  status", "error");
    for (label, r, wall) in &rows {
        let s = &r.summary;
        let mut line = format!(
            "{:<44} {:>7} {:>8} {:>6.2} {:>4} {:>9.3} {:>9.4} {:>9.4} {:>9.4} {:>10.4}",
            label.chars().take(44).collect::<String>(),
            s.windows,
            s.total_iterations,
            s.mean_iterations,
            s.max_iterations,
            wall,
            s.timings.mapping_s,
            s.timings.acceleration_s,
            s.timings.convergence_s,
            s.timings.exchange_s
        );
        for t in &s.timings.participant_compute_s {
            let _ = write!(line, " {t:>12.4}");
        }
        let error = relative_error(r, &reference).map(|e| format!("{e:.2e}")).unwrap_or_else(|| "-".into());
        let status = match &r.status {
            RunStatus::Completed => "completed".to_string(),
            RunStatus::Failed { reason, .. } => reason.chars().take(80).collect(),
        };
        let _ = writeln!(out, "{line} {error:>10}  {status}");
    }
    Ok(out)
}
