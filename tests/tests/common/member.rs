//! One member of a `coupler sweep` run (its run folder under the sweep's output) and what
//! issue 6 asks of every member that completes.

use std::path::{Path, PathBuf};

use super::{column, summary};

pub struct Member {
    pub label: String,
    pub dir: PathBuf,
    pub summary: serde_json::Value,
}

impl Member {
    pub fn load(sweep: &Path, label: &str) -> Member {
        let dir = sweep.join(label);
        Member { label: label.into(), summary: summary(&dir), dir }
    }
    pub fn result(&self, key: &str) -> f64 {
        self.summary[key].as_f64().unwrap_or_else(|| panic!("{}: no {key} in {}", self.label, self.summary))
    }
    pub fn column(&self, name: &str) -> Vec<f64> {
        column(&self.dir.join("series.csv"), name)
    }
    /// The series value of `name` in the window that ends at `t`.
    pub fn at(&self, name: &str, t: f64) -> f64 {
        let time = self.column("time_s");
        let i = time
            .iter()
            .position(|x| (x - t).abs() < 1e-9)
            .unwrap_or_else(|| panic!("{}: no window ends at {t}", self.label));
        self.column(name)[i]
    }
    pub fn max(&self, name: &str) -> f64 {
        self.column(name).into_iter().fold(f64::NEG_INFINITY, f64::max)
    }
    pub fn last(&self, name: &str) -> f64 {
        *self.column(name).last().expect("rows")
    }

    /// Completed: converged in every one of its `windows`, finite results, resin mass balance
    /// within 1e-6 (issue 6), full to 1e-6 (the flow solver fills a cell to 1e-9).
    pub fn assert_sound(&self, windows: usize) {
        assert_eq!(self.summary["status"], "completed", "{}: {}", self.label, self.summary);
        let converged = column(&self.dir.join("iterations.csv"), "converged");
        assert_eq!(converged.len(), windows, "{}: windows", self.label);
        assert!(converged.iter().all(|&c| c == 1.0), "{}: a window did not converge", self.label);
        for name in
            ["max_pressure_pa", "max_fluid_height_m", "min_fluid_height_m", "fill_fraction", "max_fvf", "mould_force_n"]
        {
            assert!(self.column(name).iter().all(|v| v.is_finite()), "{}: {name} not finite", self.label);
        }
        let books = self.column("mass_balance_relative_error").into_iter().fold(0.0, |m: f64, e| m.max(e.abs()));
        assert!(books <= 1e-6, "{}: mass balance {books:e}", self.label);
        assert!(self.last("fill_fraction") >= 1.0 - 1e-6, "{}: not filled", self.label);
    }
}

/// `value` within `relative` of `expected`, with both in the message.
pub fn within(what: &str, value: f64, expected: f64, relative: f64) {
    assert!(
        (value - expected).abs() <= relative * expected.abs(),
        "{what}: {value:e}, expected {expected:e} within {}%",
        relative * 100.0
    );
}
