//! The table of a sweep: one row per member with its key results from `summary.json`, as
//! aligned text in display units (stdout) and as CSV in SI units (`table.csv`).

use std::fmt::Write;
use std::path::Path;

use crate::batch::child_runs::{ChildRun, Outcome};
use crate::batch::error::VariantError;
use crate::batch::quantities;

/// What every table shows after the sweep's own quantities: how the run went.
pub const RUN_COLUMNS: [&str; 4] = ["windows", "mean_iterations", "max_iterations", "wall_time_s"];

pub struct SweepTable {
    /// The value column's header (the swept key), if the sweep has one.
    parameter: Option<String>,
    /// summary.json keys, the sweep's quantities then [`RUN_COLUMNS`].
    keys: Vec<String>,
    rows: Vec<Row>,
}

struct Row {
    label: String,
    value: Option<String>,
    status: String,
    numbers: Vec<Option<f64>>,
}

fn status_of(run: &ChildRun) -> String {
    match &run.outcome {
        Outcome::Completed => "completed".into(),
        Outcome::Failed(reason) => reason.clone(),
    }
}

impl SweepTable {
    /// The table of these runs: `parameter` the swept key (if any), `values` each run's value
    /// of it, `quantities` the summary.json keys shown before [`RUN_COLUMNS`].
    pub fn new(
        parameter: Option<&str>,
        values: &[Option<String>],
        quantities: &[String],
        runs: &[ChildRun],
    ) -> SweepTable {
        let keys: Vec<String> = quantities.iter().cloned().chain(RUN_COLUMNS.map(String::from)).collect();
        let rows = runs
            .iter()
            .enumerate()
            .map(|(i, run)| Row {
                label: run.label.clone(),
                value: values.get(i).cloned().flatten(),
                status: status_of(run),
                numbers: keys.iter().map(|k| run.value(k)).collect(),
            })
            .collect();
        SweepTable { parameter: parameter.map(String::from), keys, rows }
    }

    /// `table.csv`: member, value (with a parameter), status, then the keys; SI units as in
    /// summary.json, numbers written exactly (shortest round-trip form), empty when absent.
    pub fn write_csv(&self, file: &Path) -> Result<(), VariantError> {
        let err = |e: &dyn std::fmt::Display| VariantError::Io(format!("{}: {e}", file.display()));
        let mut w = csv::Writer::from_path(file).map_err(|e| err(&e))?;
        let mut header = vec!["member".to_string()];
        if self.parameter.is_some() {
            header.push("value".into());
        }
        header.push("status".into());
        header.extend(self.keys.iter().cloned());
        w.write_record(&header).map_err(|e| err(&e))?;
        for row in &self.rows {
            let mut record = vec![row.label.clone()];
            if self.parameter.is_some() {
                record.push(row.value.clone().unwrap_or_default());
            }
            record.push(row.status.clone());
            record.extend(row.numbers.iter().map(|n| n.map(|v| v.to_string()).unwrap_or_default()));
            w.write_record(&record).map_err(|e| err(&e))?;
        }
        w.flush().map_err(|e| err(&e))
    }

    /// Aligned text in display units (mm, bar), a failed member's reason on the line below it.
    pub fn text(&self) -> String {
        let mut headers = vec!["member".to_string()];
        if let Some(p) = &self.parameter {
            headers.push(p.rsplit('.').next().unwrap_or(p).to_string());
        }
        headers.extend(self.keys.iter().map(|k| quantities::header(k)));
        headers.push("status".into());
        let cells: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|row| {
                let mut line = vec![row.label.clone()];
                if self.parameter.is_some() {
                    line.push(row.value.clone().unwrap_or_else(|| "-".into()));
                }
                line.extend(self.keys.iter().zip(&row.numbers).map(|(k, n)| quantities::shown(k, *n)));
                line.push(if row.status == "completed" { "completed".into() } else { "FAILED".into() });
                line
            })
            .collect();
        let widths: Vec<usize> = (0..headers.len())
            .map(|c| cells.iter().map(|l| l[c].len()).chain([headers[c].len()]).max().unwrap_or(0))
            .collect();
        let format_line = |line: &[String]| {
            let mut s = String::new();
            for (c, cell) in line.iter().enumerate() {
                let _ = if c == 0 {
                    write!(s, "{cell:<w$}", w = widths[c])
                } else {
                    write!(s, "  {cell:>w$}", w = widths[c])
                };
            }
            s.trim_end().to_string()
        };
        let mut out = format_line(&headers) + "\n";
        for (line, row) in cells.iter().zip(&self.rows) {
            out += &format_line(line);
            out.push('\n');
            if row.status != "completed" {
                let _ = writeln!(out, "    {}: {}", row.label, row.status);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(label: &str, outcome: Outcome, summary: serde_json::Value) -> ChildRun {
        ChildRun {
            label: label.into(),
            dir: label.into(),
            outcome,
            summary: summary.as_object().cloned(),
            process_time_s: 1.0,
        }
    }

    /// The table of a sweep over `participants.core.material.e` whose second member has no value.
    fn table(runs: &[ChildRun]) -> SweepTable {
        let quantities = ["max_pressure_pa".to_string(), "fill_time_s".to_string()];
        SweepTable::new(Some("participants.core.material.e"), &[Some("5e6".into()), None], &quantities, runs)
    }

    fn runs() -> Vec<ChildRun> {
        vec![
            run(
                "soft",
                Outcome::Completed,
                serde_json::json!({ "status": "completed", "max_pressure_pa": 394000.123456789, "fill_time_s": null,
                    "windows": 1550, "mean_iterations": 3.28, "max_iterations": 7, "wall_time_s": 11.25 }),
            ),
            run("bad", Outcome::Failed("window 12: did not converge, x".into()), serde_json::Value::Null),
        ]
    }

    #[test]
    fn the_csv_holds_the_summary_values_exactly() {
        let file = std::env::temp_dir().join(format!("coupler-sweep-table-{}.csv", std::process::id()));
        table(&runs()).write_csv(&file).expect("write");
        let mut reader = csv::Reader::from_path(&file).expect("read back");
        let header: Vec<String> = reader.headers().expect("header").iter().map(String::from).collect();
        assert_eq!(
            header,
            [
                "member",
                "value",
                "status",
                "max_pressure_pa",
                "fill_time_s",
                "windows",
                "mean_iterations",
                "max_iterations",
                "wall_time_s"
            ]
        );
        let rows: Vec<Vec<String>> =
            reader.records().map(|r| r.expect("row").iter().map(String::from).collect()).collect();
        let _ = std::fs::remove_file(&file);
        assert_eq!(rows[0], ["soft", "5e6", "completed", "394000.123456789", "", "1550", "3.28", "7", "11.25"]);
        assert_eq!(rows[0][3].parse::<f64>().expect("number"), 394000.123456789);
        assert_eq!(rows[1], ["bad", "", "window 12: did not converge, x", "", "", "", "", "", ""]);
    }

    #[test]
    fn the_text_is_in_display_units_with_the_failure_reason() {
        let text = table(&runs()).text();
        let lines: Vec<&str> = text.lines().collect();
        assert!(
            lines[0].starts_with("member") && lines[0].contains("max pressure (bar)") && lines[0].contains(" e "),
            "{text}"
        );
        assert!(lines[1].contains("3.9400") && lines[1].contains("1550") && lines[1].ends_with("completed"), "{text}");
        assert!(lines[2].starts_with("bad") && lines[2].ends_with("FAILED"), "{text}");
        assert_eq!(lines[3].trim(), "bad: window 12: did not converge, x");
    }
}
