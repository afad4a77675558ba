//! How sweep and study reports show a run-folder quantity: the unit it is read in (bar, mm)
//! from its SI suffix, and a plain name for titles.

/// (factor from SI, unit shown) for a column or summary key, from its suffix.
pub fn display_unit(key: &str) -> (f64, &'static str) {
    if key.ends_with("_pa") {
        (1e-5, "bar")
    } else if key.ends_with("_m") {
        (1e3, "mm")
    } else if key.ends_with("_s") {
        (1.0, "s")
    } else if key.ends_with("_m3") {
        (1.0, "m^3")
    } else {
        (1.0, "-")
    }
}

/// `max_pressure_pa` -> `max pressure`.
pub fn plain_name(key: &str) -> String {
    let stem = ["_pa", "_m3", "_m", "_s"].iter().find_map(|s| key.strip_suffix(s)).unwrap_or(key);
    stem.replace('_', " ")
}

/// A number for a text table in its display unit, `-` when absent.
pub fn shown(key: &str, value: Option<f64>) -> String {
    let (factor, unit) = display_unit(key);
    match value {
        Some(v) if v.is_finite() => {
            let v = v * factor;
            if v != 0.0 && !(1e-3..1e6).contains(&v.abs()) {
                format!("{v:.4e}")
            } else if unit == "-" && v.fract() == 0.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.4}")
            }
        }
        Some(_) => "NaN".into(),
        None => "-".into(),
    }
}

/// A column header for a text table: the key and its display unit.
pub fn header(key: &str) -> String {
    match display_unit(key) {
        (_, "-") => key.to_string(),
        (_, unit) => format!("{} ({unit})", plain_name(key)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_follow_the_si_suffix() {
        assert_eq!(display_unit("max_pressure_pa"), (1e-5, "bar"));
        assert_eq!(display_unit("max_fluid_height_m"), (1e3, "mm"));
        assert_eq!(display_unit("injected_volume_m3"), (1.0, "m^3"));
        assert_eq!(display_unit("max_fvf"), (1.0, "-"));
        assert_eq!(plain_name("max_interface_displacement_m"), "max interface displacement");
        assert_eq!(header("max_pressure_pa"), "max pressure (bar)");
        assert_eq!(header("windows"), "windows");
    }

    #[test]
    fn numbers_are_shown_in_display_units() {
        assert_eq!(shown("max_pressure_pa", Some(2.1e6)), "21.0000");
        assert_eq!(shown("max_fluid_height_m", Some(0.00243)), "2.4300");
        assert_eq!(shown("windows", Some(1550.0)), "1550");
        assert_eq!(shown("fill_time_s", None), "-");
        assert_eq!(shown("mass_balance_relative_error", Some(2e-14)), "2.0000e-14");
    }
}
