//! A table of field values over time read from CSV, interpolated linearly in time.
//!
//! Format: a header line, then one row per time. The first column is `time_s` (strictly
//! increasing), then one column per vertex value in vertex-major order, named `<field>_<vertex>`
//! for a scalar field and `<field>_<vertex>_<x|y|z>` for a vector field (vertex 0-based), e.g.
//! `time_s,displacement_0_x,displacement_0_y,displacement_1_x,...`.

use std::path::{Path, PathBuf};

/// The expected header of a replay file for `field` on `vertices` vertices.
pub fn replay_header(field: &str, vertices: usize, components: usize) -> Vec<String> {
    let mut header = vec!["time_s".to_string()];
    for v in 0..vertices {
        if components == 1 {
            header.push(format!("{field}_{v}"));
        } else {
            header.extend(["x", "y", "z"].iter().take(components).map(|c| format!("{field}_{v}_{c}")));
        }
    }
    header
}

/// The rows of a replay file.
#[derive(Debug, Clone)]
pub struct ReplayTable {
    file: PathBuf,
    times: Vec<f64>,
    rows: Vec<Vec<f64>>,
}

impl ReplayTable {
    /// Reads `file`; errors name the file, the line and the column.
    pub fn load(file: &Path, field: &str, vertices: usize, components: usize) -> Result<Self, String> {
        let at = |line: u64, column: usize, what: String| {
            format!("{}: line {line}, column {column}: {what}", file.display())
        };
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .trim(csv::Trim::All)
            .from_path(file)
            .map_err(|e| format!("{}: cannot read: {e}", file.display()))?;
        let expected = replay_header(field, vertices, components);
        let mut records = reader.records();
        let header = records
            .next()
            .ok_or_else(|| format!("{}: empty file, expected the header {}", file.display(), expected.join(",")))?
            .map_err(|e| format!("{}: {e}", file.display()))?;
        for (c, want) in expected.iter().enumerate() {
            match header.get(c) {
                Some(got) if got == want => {}
                got => {
                    return Err(at(1, c + 1, format!("header is {:?}, expected '{want}'", got.unwrap_or("(nothing)"))))
                }
            }
        }
        if header.len() > expected.len() {
            return Err(at(1, expected.len() + 1, format!("unexpected column '{}'", &header[expected.len()])));
        }
        let mut times = Vec::new();
        let mut rows = Vec::new();
        for record in records {
            let record = record.map_err(|e| format!("{}: {e}", file.display()))?;
            let line = record.position().map_or(0, |p| p.line());
            let values = record
                .iter()
                .enumerate()
                .map(|(c, s)| {
                    s.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| at(line, c + 1, format!("'{s}' is not a finite number")))
                })
                .collect::<Result<Vec<f64>, String>>()?;
            if let Some(&last) = times.last() {
                if values[0] <= last {
                    return Err(at(line, 1, format!("time {} is not after the previous row's {last}", values[0])));
                }
            }
            times.push(values[0]);
            rows.push(values[1..].to_vec());
        }
        if times.is_empty() {
            return Err(format!("{}: no data rows after the header", file.display()));
        }
        Ok(Self { file: file.to_path_buf(), times, rows })
    }

    /// Values at time `t`, linear between rows; `t` must lie within the table's time range
    /// (up to a rounding slack of 1e-9 relative).
    pub fn at(&self, t: f64) -> Result<Vec<f64>, String> {
        let (first, last) = (self.times[0], self.times[self.times.len() - 1]);
        let slack = 1e-9 * t.abs().max(1.0);
        if t < first - slack || t > last + slack {
            return Err(format!(
                "{}: time {t} s is outside the table's range [{first}, {last}] s",
                self.file.display()
            ));
        }
        let k = self.times.partition_point(|&tk| tk <= t);
        if k == 0 {
            return Ok(self.rows[0].clone());
        }
        if k == self.times.len() {
            return Ok(self.rows[k - 1].clone());
        }
        let s = (t - self.times[k - 1]) / (self.times[k] - self.times[k - 1]);
        Ok(self.rows[k - 1].iter().zip(&self.rows[k]).map(|(a, b)| a + s * (b - a)).collect())
    }
}
