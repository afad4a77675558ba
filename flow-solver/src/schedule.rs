//! A scene value that is either a constant or a piecewise-linear table over time.

use std::path::Path;

use protocol::config::ConfigError;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;

/// `key = 0.01` or `key = [[t0, v0], [t1, v1], ...]` (times in s, strictly increasing; the value
/// is held at the first/last entry outside the table and interpolated linearly in between).
#[derive(Debug, Clone, PartialEq)]
pub enum Schedule {
    Constant(f64),
    Table(Vec<(f64, f64)>),
}

impl Schedule {
    /// The value at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Schedule::Constant(v) => *v,
            Schedule::Table(rows) => {
                let (first, last) = (rows[0], rows[rows.len() - 1]);
                if t <= first.0 {
                    return first.1;
                }
                if t >= last.0 {
                    return last.1;
                }
                let k = rows.partition_point(|r| r.0 <= t);
                let (a, b) = (rows[k - 1], rows[k]);
                a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
            }
        }
    }

    /// Times where the value has a kink: the time stepping lands on them.
    pub fn breakpoints(&self) -> Vec<f64> {
        match self {
            Schedule::Constant(_) => Vec::new(),
            Schedule::Table(rows) => rows.iter().map(|r| r.0).collect(),
        }
    }

    fn values(&self) -> Vec<f64> {
        match self {
            Schedule::Constant(v) => vec![*v],
            Schedule::Table(rows) => rows.iter().map(|r| r.1).collect(),
        }
    }

    /// Checks the table (non-empty, finite, increasing times) and that every value satisfies
    /// `ok`; `allowed` describes `ok` for the error message.
    pub fn validate(&self, file: &Path, key: &str, ok: impl Fn(f64) -> bool, allowed: &str) -> Result<(), ConfigError> {
        if let Schedule::Table(rows) = self {
            if rows.is_empty() {
                return Err(ConfigError::invalid(file, key, "[]", "a table needs at least one [time, value] row"));
            }
            for w in rows.windows(2) {
                if w[1].0 <= w[0].0 || w[1].0.is_nan() {
                    return Err(ConfigError::invalid(
                        file,
                        key,
                        format!("times {} then {}", w[0].0, w[1].0),
                        "table times must be strictly increasing",
                    ));
                }
            }
            if let Some(r) = rows.iter().find(|r| !r.0.is_finite()) {
                return Err(ConfigError::invalid(file, key, r.0, "table times must be finite"));
            }
        }
        if let Some(v) = self.values().into_iter().find(|v| !(v.is_finite() && ok(*v))) {
            return Err(ConfigError::invalid(file, key, v, allowed));
        }
        Ok(())
    }
}

impl<'de> Deserialize<'de> for Schedule {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ScheduleVisitor;
        impl<'de> Visitor<'de> for ScheduleVisitor {
            type Value = Schedule;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or a table [[time, value], ...]")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Schedule, E> {
                Ok(Schedule::Constant(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Schedule, E> {
                Ok(Schedule::Constant(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Schedule, E> {
                Ok(Schedule::Constant(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Schedule, A::Error> {
                let mut rows = Vec::new();
                while let Some(row) = seq.next_element::<[f64; 2]>()? {
                    rows.push((row[0], row[1]));
                }
                Ok(Schedule::Table(rows))
            }
        }
        deserializer.deserialize_any(ScheduleVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_interpolates_and_holds_ends() {
        let s = Schedule::Table(vec![(1.0, 10.0), (3.0, 30.0)]);
        assert_eq!(s.at(0.0), 10.0);
        assert_eq!(s.at(2.0), 20.0);
        assert_eq!(s.at(5.0), 30.0);
    }
}
