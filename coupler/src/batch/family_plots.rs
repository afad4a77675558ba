//! One PNG per quantity with a curve over time per sweep member, from the members'
//! `series.csv` (`plots::plot_family` draws them). A member without the column, or without a
//! series (it failed before its first window), has no curve; a member that stopped early has
//! its curve up to where it stopped.

use std::path::{Path, PathBuf};

use crate::batch::child_runs::ChildRun;
use crate::batch::quantities;
use crate::plots::plot_family;

/// (time, value) points of one column of a series.csv; `None` when the file or column is
/// missing. Empty or non-numeric cells are NaN (gaps in the curve).
pub fn read_column(file: &Path, column: &str) -> Option<Vec<(f64, f64)>> {
    let mut reader = csv::Reader::from_path(file).ok()?;
    let headers = reader.headers().ok()?.clone();
    let time = headers.iter().position(|h| h.trim() == "time_s")?;
    let value = headers.iter().position(|h| h.trim() == column)?;
    let number =
        |r: &csv::StringRecord, i: usize| r.get(i).and_then(|c| c.trim().parse::<f64>().ok()).unwrap_or(f64::NAN);
    Some(reader.records().filter_map(Result::ok).map(|r| (number(&r, time), number(&r, value))).collect())
}

/// Writes `out/<column>.png` for every column of `columns` that some member has, and returns
/// the files written. Plots are a convenience: a quantity no member has is skipped with a
/// warning, not an error.
pub fn plot_members(runs: &[ChildRun], columns: &[String], title: &str, out: &Path) -> Vec<PathBuf> {
    let mut written = Vec::new();
    for column in columns {
        let (factor, unit) = quantities::display_unit(column);
        let curves: Vec<(String, Vec<(f64, f64)>)> = runs
            .iter()
            .filter_map(|run| {
                let points = read_column(&run.dir.join("series.csv"), column)?;
                Some((run.label.clone(), points.into_iter().map(|(t, v)| (t, v * factor)).collect()))
            })
            .collect();
        if curves.is_empty() {
            tracing::warn!("sweep plot of '{column}': no member's series.csv has that column");
            continue;
        }
        let file = out.join(format!("{column}.png"));
        let name = quantities::plain_name(column);
        match plot_family(&curves, &format!("{name}: {title}"), "time (s)", &format!("{name} ({unit})"), &file) {
            Ok(()) => written.push(file),
            Err(e) => tracing::warn!("sweep plot: {e}"),
        }
    }
    written
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_column_is_read_by_its_header_with_gaps_for_empty_cells() {
        let file = std::env::temp_dir().join(format!("coupler-family-{}.csv", std::process::id()));
        std::fs::write(&file, "time_s,iterations,max_pressure_pa\n0.01,3,1e5\n0.02,2,\n0.03,4,2.5e5\n").expect("write");
        let points = read_column(&file, "max_pressure_pa").expect("column");
        assert_eq!(points.len(), 3);
        assert_eq!(points[0], (0.01, 1e5));
        assert!(points[1].1.is_nan());
        assert_eq!(points[2], (0.03, 2.5e5));
        assert!(read_column(&file, "fill_fraction").is_none());
        let _ = std::fs::remove_file(&file);
        assert!(read_column(&file, "max_pressure_pa").is_none());
    }
}
