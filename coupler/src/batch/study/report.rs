//! The outputs of a study: `study.csv` (SI units, exact numbers), the text table, and the PNG
//! of each quantity's relative error against wall time on log-log axes.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use plotters::coord::combinators::IntoLogRange;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use super::results::{LevelResult, StudyResults};
use super::richardson;
use crate::batch::child_runs::{ChildRun, Outcome};
use crate::batch::error::VariantError;
use crate::batch::quantities;
use crate::plots::{CURVE_COLORS, PLOT_SIZE};

/// The wall time of a level: the coupler's own (summary.json), else the process's.
fn wall_time(run: &ChildRun) -> f64 {
    run.value("wall_time_s").unwrap_or(run.process_time_s)
}

fn status(run: &ChildRun) -> String {
    match &run.outcome {
        Outcome::Completed => "completed".into(),
        Outcome::Failed(reason) => reason.clone(),
    }
}

fn cell(v: Option<f64>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// `study.csv`: level, status, wall_time_s, windows, mean_iterations, then per quantity its
/// value, `<q>_error_finest`, (with an exact value) `<q>_error_analytic`, then
/// `<q>_error_extrapolated` and `<q>_gci` of the level, and the quantity's
/// `<q>_observed_order` and `<q>_extrapolated` (the same in every row; empty without one).
pub fn write_csv(results: &StudyResults, file: &Path) -> Result<(), VariantError> {
    let err = |e: &dyn std::fmt::Display| VariantError::Io(format!("{}: {e}", file.display()));
    let mut w = csv::Writer::from_path(file).map_err(|e| err(&e))?;
    let mut header: Vec<String> =
        ["level", "status", "wall_time_s", "windows", "mean_iterations"].map(String::from).to_vec();
    for q in &results.quantities {
        header.extend([q.clone(), format!("{q}_error_finest")]);
        if results.analytic.contains_key(q) {
            header.push(format!("{q}_error_analytic"));
        }
        header.extend([
            format!("{q}_error_extrapolated"),
            format!("{q}_gci"),
            format!("{q}_observed_order"),
            format!("{q}_extrapolated"),
        ]);
    }
    w.write_record(&header).map_err(|e| err(&e))?;
    for l in &results.levels {
        let mut record = vec![
            l.run.label.clone(),
            status(&l.run),
            wall_time(&l.run).to_string(),
            cell(l.run.value("windows")),
            cell(l.run.value("mean_iterations")),
        ];
        for (i, q) in results.quantities.iter().enumerate() {
            record.extend([cell(l.values[i]), cell(l.error_finest[i])]);
            if results.analytic.contains_key(q) {
                record.push(cell(l.error_analytic[i]));
            }
            let e = results.extrapolations[i].as_ref().ok();
            record.extend([
                cell(l.error_extrapolated[i]),
                cell(l.gci[i]),
                cell(e.map(|e| e.order)),
                cell(e.map(|e| e.value)),
            ]);
        }
        w.write_record(&record).map_err(|e| err(&e))?;
    }
    w.flush().map_err(|e| err(&e))
}

/// The table as text: values in display units, errors in exponent form.
pub fn text(results: &StudyResults) -> String {
    let error = |e: Option<f64>| e.map_or("-".to_string(), |e| if e == 0.0 { "0".into() } else { format!("{e:.2e}") });
    let mut headers: Vec<String> = ["level", "wall time (s)", "windows", "mean it"].map(String::from).to_vec();
    for q in &results.quantities {
        headers.extend([quantities::header(q), "err finest".into()]);
        if results.analytic.contains_key(q) {
            headers.push("err exact".into());
        }
        headers.extend(["err extrap".into(), "GCI".into()]);
    }
    let rows: Vec<Vec<String>> = results
        .levels
        .iter()
        .map(|l| {
            let mut row = vec![
                l.run.label.clone(),
                format!("{:.3}", wall_time(&l.run)),
                quantities::shown("windows", l.run.value("windows")),
                l.run.value("mean_iterations").map_or("-".into(), |m| format!("{m:.2}")),
            ];
            for (i, q) in results.quantities.iter().enumerate() {
                row.extend([quantities::shown(q, l.values[i]), error(l.error_finest[i])]);
                if results.analytic.contains_key(q) {
                    row.push(error(l.error_analytic[i]));
                }
                row.extend([error(l.error_extrapolated[i]), error(l.gci[i])]);
            }
            row
        })
        .collect();
    let widths: Vec<usize> = (0..headers.len())
        .map(|c| rows.iter().map(|r| r[c].len()).chain([headers[c].len()]).max().unwrap_or(0))
        .collect();
    let line = |cells: &[String]| {
        let mut s = String::new();
        for (c, cell) in cells.iter().enumerate() {
            let _ =
                if c == 0 { write!(s, "{cell:<w$}", w = widths[c]) } else { write!(s, "  {cell:>w$}", w = widths[c]) };
        }
        s + "\n"
    };
    let mut out = line(&headers);
    for (row, l) in rows.iter().zip(&results.levels) {
        out += &line(row);
        if !l.run.completed() {
            let _ = writeln!(out, "    {}: FAILED: {}", l.run.label, status(&l.run));
        }
    }
    let _ = writeln!(
        out,
        "Richardson extrapolation of the three finest levels (refinement ratio {}; GCI with safety factor {}):",
        results.refinement_ratio,
        richardson::SAFETY_FACTOR
    );
    for (q, e) in results.quantities.iter().zip(&results.extrapolations) {
        let _ = match e {
            Ok(e) => writeln!(
                out,
                "  {}: observed order {:.2}, extrapolated {}",
                quantities::plain_name(q),
                e.order,
                quantities::shown(q, Some(e.value))
            ),
            Err(why) => writeln!(out, "  {}: none, {why}", quantities::plain_name(q)),
        };
    }
    let exact: Vec<String> = results.analytic.iter().map(|(q, v)| format!("{q} = {v}")).collect();
    if !exact.is_empty() {
        let _ = writeln!(out, "exact values: {}", exact.join(", "));
    }
    out
}

/// The curves of the error plot: per quantity against the finest level (levels with a
/// positive error: the finest has none), against its exact value and against its
/// Richardson-extrapolated value.
pub fn error_curves(results: &StudyResults) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut curves = Vec::new();
    for (i, q) in results.quantities.iter().enumerate() {
        let name = quantities::plain_name(q);
        let points = |pick: &dyn Fn(&LevelResult) -> Option<f64>| -> Vec<(f64, f64)> {
            results.levels.iter().filter_map(|l| pick(l).filter(|e| *e > 0.0).map(|e| (wall_time(&l.run), e))).collect()
        };
        let finest = points(&|l| l.error_finest[i]);
        if !finest.is_empty() {
            curves.push((format!("{name} vs finest"), finest));
        }
        let exact = points(&|l| l.error_analytic[i]);
        if !exact.is_empty() {
            curves.push((format!("{name} vs exact"), exact));
        }
        let extrapolated = points(&|l| l.error_extrapolated[i]);
        if !extrapolated.is_empty() {
            curves.push((format!("{name} vs extrapolated"), extrapolated));
        }
    }
    curves
}

/// Writes the log-log PNG of relative error against wall time; `None` (with a warning) when
/// there is no positive error to draw. Plots never fail a study.
pub fn plot_errors(results: &StudyResults, title: &str, file: &Path) -> Option<PathBuf> {
    let curves = error_curves(results);
    if curves.is_empty() {
        tracing::warn!("study plot: no level has a positive error to draw");
        return None;
    }
    match draw_log_log(&curves, &format!("Relative error against wall time: {title}"), file) {
        Ok(()) => Some(file.to_path_buf()),
        Err(e) => {
            tracing::warn!("study plot {}: {e}", file.display());
            None
        }
    }
}

/// A decade-aligned range around positive values.
fn decades(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let lo = 10f64.powf(lo.log10().floor());
    let hi = 10f64.powf(hi.log10().ceil());
    if hi > lo {
        (lo, hi)
    } else {
        (lo, lo * 10.0)
    }
}

fn draw_log_log(curves: &[(String, Vec<(f64, f64)>)], title: &str, file: &Path) -> Result<(), String> {
    let s = |e: &dyn std::fmt::Display| e.to_string();
    register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| "the embedded font did not load".to_string())?;
    let (x0, x1) = decades(curves.iter().flat_map(|(_, p)| p.iter().map(|p| p.0)));
    let (y0, y1) = decades(curves.iter().flat_map(|(_, p)| p.iter().map(|p| p.1)));
    let root = BitMapBackend::new(file, PLOT_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| s(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(|e| s(&e))?;
    chart
        .configure_mesh()
        .x_desc("wall time (s)")
        .y_desc("relative error (-)")
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(|e| s(&e))?;
    for (i, (label, points)) in curves.iter().enumerate() {
        let color = CURVE_COLORS[i % CURVE_COLORS.len()];
        let style = color.stroke_width(2);
        chart.draw_series(LineSeries::new(points.iter().copied(), style)).map_err(|e| s(&e))?;
        chart
            .draw_series(points.iter().map(|p| Circle::new(*p, 4, color.filled())))
            .map_err(|e| s(&e))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| s(&e))?;
    root.present().map_err(|e| s(&e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn run(label: &str, wall: f64, pressure: f64) -> ChildRun {
        let summary = serde_json::json!({ "status": "completed", "max_pressure_pa": pressure, "wall_time_s": wall, "windows": 10 });
        ChildRun {
            label: label.into(),
            dir: label.into(),
            outcome: Outcome::Completed,
            summary: summary.as_object().cloned(),
            process_time_s: 9.0,
        }
    }

    /// The results of a study of the max pressure, exact 2 MPa, refinement ratio 2.
    fn results(runs: &[ChildRun]) -> StudyResults {
        let analytic = BTreeMap::from([("max_pressure_pa".to_string(), 2.0e6)]);
        StudyResults::new(&["max_pressure_pa".to_string()], &analytic, 2.0, runs)
    }

    #[test]
    fn curves_leave_out_zero_errors_and_use_the_coupler_wall_time() {
        let results = results(&[run("a", 0.1, 2.2e6), run("b", 1.0, 2.02e6), run("c", 10.0, 2.0e6)]);
        let curves = error_curves(&results);
        assert_eq!(curves.len(), 3, "vs finest, vs exact and vs extrapolated");
        assert_eq!(curves[0].0, "max pressure vs finest");
        assert_eq!(curves[0].1.len(), 2, "the finest level has no error against itself");
        assert_eq!(curves[0].1[0].0, 0.1);
        assert!((curves[0].1[0].1 - 0.1).abs() < 1e-12);
        assert_eq!(curves[1].1.len(), 2, "the finest equals the exact value here");
        // 2.2, 2.02, 2.0 MPa: p = log2(0.18 / 0.02), f_ext = 2.0 - 0.02 / 8 MPa: all three differ from it
        assert_eq!(curves[2].0, "max pressure vs extrapolated");
        assert_eq!(curves[2].1.len(), 3);
        let f_ext = 2.0e6 - 0.02e6 / 8.0;
        assert!((curves[2].1[2].1 - (2.0e6 - f_ext) / f_ext).abs() < 1e-12);
    }

    #[test]
    fn decades_enclose_the_values() {
        assert_eq!(decades([0.02, 3.0].into_iter()), (0.01, 10.0));
        assert_eq!(decades([1.0].into_iter()), (1.0, 10.0));
    }

    #[test]
    fn the_csv_has_errors_beside_each_value() {
        let results = results(&[run("a", 0.1, 2.2e6), run("b", 1.0, 2.0e6)]);
        let file = std::env::temp_dir().join(format!("coupler-study-csv-{}.csv", std::process::id()));
        write_csv(&results, &file).expect("write");
        let text = std::fs::read_to_string(&file).expect("read");
        let _ = std::fs::remove_file(&file);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "level,status,wall_time_s,windows,mean_iterations,max_pressure_pa,max_pressure_pa_error_finest,max_pressure_pa_error_analytic,max_pressure_pa_error_extrapolated,max_pressure_pa_gci,max_pressure_pa_observed_order,max_pressure_pa_extrapolated");
        // two levels: no extrapolation, its cells empty
        assert_eq!(
            lines[1],
            format!("a,completed,0.1,10,,2200000,{},{},,,,", (2.2e6f64 - 2.0e6) / 2.0e6, (2.2e6f64 - 2.0e6) / 2.0e6)
        );
        assert_eq!(lines[2], "b,completed,1,10,,2000000,0,0,,,,");
    }

    #[test]
    fn the_csv_has_the_order_extrapolation_and_gci_with_three_levels() {
        let results = results(&[run("a", 0.1, 2.2e6), run("b", 1.0, 2.02e6), run("c", 10.0, 2.0e6)]);
        let file = std::env::temp_dir().join(format!("coupler-study-csv3-{}.csv", std::process::id()));
        write_csv(&results, &file).expect("write");
        let text = std::fs::read_to_string(&file).expect("read");
        let _ = std::fs::remove_file(&file);
        let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
        let at = |row: usize, col: usize| rows[row][col].parse::<f64>().unwrap_or(f64::NAN);
        // differences 0.18 and 0.02 MPa, ratio 2: p = log2 9, f_ext = 2.0 - 0.02 / 8 MPa,
        // GCI of the finest = 1.25 * (0.02 / 2.0) / 8; relative round-off 1e-12
        let f_ext = 2.0e6 - 0.02e6 / 8.0;
        let close = |got: f64, want: f64| (got - want).abs() <= 1e-12 * want.abs();
        for row in 1..=3 {
            assert!(close(at(row, 10), 9f64.log2()), "order in row {row}: {}", at(row, 10));
            assert!(close(at(row, 11), f_ext), "extrapolated in row {row}: {}", at(row, 11));
        }
        assert!(close(at(3, 8), (2.0e6 - f_ext) / f_ext));
        assert!(close(at(3, 9), 1.25 * (0.02 / 2.0) / 8.0), "GCI {}", at(3, 9));
        assert_eq!(rows[1][9], "", "the coarsest level has no coarser neighbour");
        assert!(close(at(2, 9), 1.25 * (0.18 / 2.02) / 8.0), "GCI of the second finest {}", at(2, 9));
    }
}
