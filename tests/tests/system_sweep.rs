//! `coupler sweep` and `coupler study` through real processes, on the rigid-core flow scene
//! (cases/sandwich/rigid-core.toml) made small: 20 x 1 cells, 11 s (the part fills at 10.5 s).
//! Needs `cargo build --release -p coupler -p flow-solver -p system-tests`.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use common::{bin, coupler, scratch, summary, workspace};

/// Outlet pressure (Pa) and Darcy's law of the rigid core (DESIGN.md 3 and 5): once full, the
/// inlet pressure is p_out + mu u L / K(0.5), with mu = 0.1 Pa s, u = 0.01 m/s, L = 0.2 m.
const P_OUT: f64 = 1.0e5;
const MU_U_L: f64 = 0.1 * 0.01 * 0.2;
/// K(FVF) = c0 exp(c1 FVF) with the scene's c1, at the compacted FVF 0.5.
fn permeability_at_half(c0: f64) -> f64 {
    c0 * (-9.2103f64 * 0.5).exp()
}

fn rigid_core() -> PathBuf {
    workspace().join("cases/sandwich/rigid-core.toml")
}

const SMALL: &str = r#""run.end_time=11.0", "run.output_interval=11.0", "participants.flow.mesh.nx=20",
       "participants.flow.mesh.ny=1", "coupling.window=0.05""#;

/// table.csv as rows of (column -> cell).
fn table(file: &Path) -> Vec<BTreeMap<String, String>> {
    let mut reader = csv::Reader::from_path(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let header: Vec<String> = reader.headers().expect("header").iter().map(String::from).collect();
    reader.records().map(|r| header.iter().cloned().zip(r.expect("row").iter().map(String::from)).collect()).collect()
}

/// A PNG of the plots' size that is not blank, and the number of pixels of each colour asked for.
fn png(file: &Path, colours: &[[u8; 3]]) -> Vec<usize> {
    let image = image::open(file).unwrap_or_else(|e| panic!("{}: {e}", file.display())).to_rgb8();
    assert_eq!(image.dimensions(), (1024, 640), "{}", file.display());
    let non_white = image.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(non_white > 1024 * 640 / 100, "{}: only {non_white} non-white pixels", file.display());
    colours.iter().map(|c| image.pixels().filter(|p| p.0 == *c).count()).collect()
}

/// The first two curve colours of coupler::plots::CURVE_COLORS (members 1 and 2).
const FIRST: [u8; 3] = [31, 119, 180];
const SECOND: [u8; 3] = [214, 39, 40];

#[test]
fn a_sweep_runs_every_member_and_tabulates_their_summaries() {
    let _ = bin("flow-solver");
    let dir = scratch("sweep");
    let sweep = dir.join("permeability.toml");
    std::fs::write(
        &sweep,
        format!(
            r#"
base = "{base}"
title = "permeability"
parameter = "participants.flow.permeability.c0"
set = [{SMALL}]
members = [
  {{ label = "K1e-9", value = 1.0e-7 }},
  {{ label = "K1e-10", value = 1.0e-8 }},
  {{ label = "collapsing", value = 1.0e-8, set = ["participants.flow.mould.stroke=0.005"] }},
]
"#,
            base = rigid_core().display()
        ),
    )
    .expect("write sweep");
    let out = dir.join("out");
    let outcome = coupler(
        &["sweep", &sweep.to_string_lossy(), "--jobs", "2", "--out", &out.to_string_lossy()],
        Duration::from_secs(120),
    );
    assert_eq!(outcome.code, Some(1), "a failed member makes the sweep fail\n{}\n{}", outcome.stdout, outcome.stderr);
    assert!(outcome.stderr.contains("1 of 3 members failed"), "{}", outcome.stderr);

    let rows = table(&out.join("table.csv"));
    assert_eq!(rows.iter().map(|r| r["member"].as_str()).collect::<Vec<_>>(), ["K1e-9", "K1e-10", "collapsing"]);
    let keys = [
        "fluid_height_after_compaction_m",
        "max_fluid_height_m",
        "max_pressure_pa",
        "fill_time_s",
        "max_fvf",
        "windows",
        "mean_iterations",
        "max_iterations",
        "wall_time_s",
    ];
    for row in &rows {
        let label = &row["member"];
        let s = summary(&out.join(label));
        assert_eq!(row["status"], s["status"].as_str().expect("status"), "{label}");
        for key in keys {
            // the table holds the summary's numbers exactly (shortest round-trip form)
            let cell: Option<f64> = (!row[key].is_empty()).then(|| row[key].parse().expect("a number"));
            assert_eq!(cell, s[key].as_f64(), "{label}: {key}");
        }
        let scene = std::fs::read_to_string(out.join(label).join("scene.toml")).expect("member scene");
        assert!(scene.contains("nx = 20"), "{label}: the sweep's common overrides reach the member");
        let log = std::fs::read_to_string(out.join("logs").join(format!("{label}.log"))).expect("member log");
        assert!(log.starts_with("$ ") && log.contains("--set participants.flow.permeability.c0="), "{label}: {log}");
    }
    assert_eq!(rows[0]["value"], "1e-7");
    assert_eq!(rows[1]["status"], "completed");
    assert!(rows[2]["status"].contains("collapses"), "the failure's reason is in the table: {}", rows[2]["status"]);
    assert!(outcome.stdout.contains("collapsing: window"), "and below its row on stdout:\n{}", outcome.stdout);

    // Darcy (DESIGN.md 5): max pressure - p_out = mu u L / K(0.5); the flow solver's README
    // reports agreement to 5e-12 on this mesh family; 1e-6 leaves room for round-off.
    for (row, c0) in rows.iter().zip([1.0e-7, 1.0e-8]) {
        let dp: f64 = row["max_pressure_pa"].parse::<f64>().expect("pressure") - P_OUT;
        let exact = MU_U_L / permeability_at_half(c0);
        assert!(((dp - exact) / exact).abs() < 1e-6, "{}: dp {dp} Pa, Darcy {exact} Pa", row["member"]);
        // filling takes porosity L / u = 10 s, detected at the end of a 0.05 s window
        let fill: f64 = row["fill_time_s"].parse().expect("fill time");
        assert!((fill - 10.0).abs() <= 0.05 + 1e-9, "{}: fill time {fill} s", row["member"]);
    }

    for quantity in ["max_interface_displacement_m", "max_fluid_height_m", "max_pressure_pa"] {
        let counts = png(&out.join(format!("{quantity}.png")), &[FIRST, SECOND]);
        assert!(counts.iter().all(|&n| n > 50), "{quantity}: a curve per member, colour pixels {counts:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_sweep_file_exits_2_naming_file_key_and_value() {
    let dir = scratch("sweep-bad");
    let cases = [
        // a key the sweep file does not have
        (format!("base = \"{}\"\nmember = []\n", rigid_core().display()), "member"),
        // a value the flow solver rejects, found before anything runs
        (
            format!(
                "base = \"{}\"\nparameter = \"participants.flow.resin.viscosity\"\nmembers = [{{ label = \"a\", value = -1.0 }}]\n",
                rigid_core().display()
            ),
            "resin.viscosity",
        ),
        // a removal of a key the base does not have
        (format!("base = \"{}\"\nmembers = [{{ label = \"a\", remove = [\"participants.core\"] }}]\n", rigid_core().display()), "participants.core"),
    ];
    for (i, (text, key)) in cases.iter().enumerate() {
        let file = dir.join(format!("bad{i}.toml"));
        std::fs::write(&file, text).expect("write sweep");
        let out = dir.join(format!("out{i}"));
        let outcome =
            coupler(&["sweep", &file.to_string_lossy(), "--out", &out.to_string_lossy()], Duration::from_secs(30));
        assert_eq!(outcome.code, Some(2), "{text}\n{}", outcome.stderr);
        assert!(
            outcome.stderr.contains(&format!("bad{i}.toml")) && outcome.stderr.contains(key),
            "{text}\n{}",
            outcome.stderr
        );
        assert!(!out.join("a").exists(), "nothing ran");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_study_of_the_rigid_core_converges_to_the_exact_answers() {
    let _ = bin("flow-solver");
    let dir = scratch("study");
    let exact_pressure = P_OUT + MU_U_L / permeability_at_half(1.0e-8);
    let study = dir.join("study.toml");
    // Windows that do not divide the fill end (10.5 s): the fill is seen at the end of the
    // window it happens in, so the fill-time error is below one window and shrinks with it.
    let windows = [0.04, 0.016, 0.008];
    let mut text = format!(
        "base = \"{}\"\nset = [\"run.end_time=11.0\", \"run.output_interval=11.0\"]\n[analytic]\nfill_time_s = 10.0\nmax_pressure_pa = {exact_pressure:?}\nmax_fluid_height_m = 0.002\n",
        rigid_core().display()
    );
    for (i, w) in windows.iter().enumerate() {
        let nx = 10 << i;
        text += &format!("[[levels]]\nlabel = \"l{i}\"\nset = [\"participants.flow.mesh.nx={nx}\", \"participants.flow.mesh.ny=1\", \"coupling.window={w}\"]\n");
    }
    std::fs::write(&study, text).expect("write study");
    let out = dir.join("out");
    let outcome =
        coupler(&["study", &study.to_string_lossy(), "--out", &out.to_string_lossy()], Duration::from_secs(120));
    assert_eq!(outcome.code, Some(0), "{}\n{}", outcome.stdout, outcome.stderr);

    let rows = table(&out.join("study.csv"));
    assert_eq!(rows.len(), 3);
    let number = |row: &BTreeMap<String, String>, key: &str| {
        row[key].parse::<f64>().unwrap_or_else(|_| panic!("{key}: '{}'", row[key]))
    };
    let mut previous = f64::INFINITY;
    for (row, w) in rows.iter().zip(windows) {
        let s = summary(&out.join(&row["level"]));
        assert_eq!(number(row, "wall_time_s"), s["wall_time_s"].as_f64().expect("wall time"));
        let fill_error = number(row, "fill_time_s_error_analytic");
        assert!(
            fill_error * 10.0 <= w + 1e-9,
            "{}: fill time error {fill_error} above one window ({w} s / 10 s)",
            row["level"]
        );
        assert!(
            fill_error < previous,
            "{}: the fill-time error shrinks with the window ({fill_error} after {previous})",
            row["level"]
        );
        previous = fill_error;
        // Darcy and the stroke are exact on any mesh of the rigid core (README: 5e-12)
        assert!(number(row, "max_pressure_pa_error_analytic") < 1e-9, "{row:?}");
        assert!(number(row, "max_fluid_height_m_error_analytic") < 1e-9, "{row:?}");
    }
    let last = &rows[2];
    assert_eq!(number(last, "fill_time_s_error_finest"), 0.0, "the finest level is the reference of the others");
    let expected = (number(&rows[0], "fill_time_s") - number(last, "fill_time_s")).abs() / number(last, "fill_time_s");
    assert_eq!(number(&rows[0], "fill_time_s_error_finest"), expected);
    png(&out.join("error_vs_wall_time.png"), &[]);
    let _ = std::fs::remove_dir_all(&dir);
}
