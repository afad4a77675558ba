//! Plots of a run's series: which PNGs are written, that they are real images of the data
//! (a constant series draws a flat line, a ramp a rising one), and errors that name the file.

use std::path::{Path, PathBuf};

use coupler::plots::{plot_family, plot_series, PlotError, CURVE_COLORS, MAX_PLOTS, PLOT_SIZE};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("coupler-plots-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn write_series(dir: &Path, header: &[&str], rows: usize, value: impl Fn(usize, usize) -> String) {
    let mut text = header.join(",");
    text.push('\n');
    for r in 0..rows {
        let cells: Vec<String> = (0..header.len()).map(|c| value(r, c)).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    std::fs::write(dir.join("series.csv"), text).expect("write series.csv");
}

/// The pixels of exactly the given colour: (column, row), row 0 at the top.
fn pixels_of(file: &Path, color: plotters::style::RGBColor) -> Vec<(u32, u32)> {
    let img = image::open(file).unwrap_or_else(|e| panic!("{}: not a PNG: {e}", file.display())).to_rgb8();
    assert_eq!(img.dimensions(), PLOT_SIZE, "{}", file.display());
    img.enumerate_pixels().filter(|(_, _, p)| p.0 == [color.0, color.1, color.2]).map(|(x, y, _)| (x, y)).collect()
}

fn names(files: &[PathBuf]) -> Vec<String> {
    files.iter().map(|f| f.file_name().expect("file name").to_string_lossy().into_owned()).collect()
}

#[test]
fn known_quantities_and_other_columns_get_one_png_each() {
    let dir = temp_dir("known");
    let header = [
        "time_s",
        "iterations",
        "fill_fraction",
        "inlet_pressure_pa",
        "max_pressure_pa",
        "min_fluid_height_m",
        "max_fluid_height_m",
        "max_interface_displacement_m",
        "resin_volume_m3",
        "always_empty",
    ];
    write_series(&dir, &header, 50, |r, c| {
        let t = 0.01 * (r + 1) as f64;
        match header[c] {
            "time_s" => format!("{t}"),
            "iterations" => format!("{}", 3 + r % 4),
            "fill_fraction" => format!("{}", t / 0.5),
            "inlet_pressure_pa" => format!("{}", 1e5 + 2e6 * t),
            "max_pressure_pa" => format!("{}", 1e5 + 2.1e6 * t),
            "min_fluid_height_m" => format!("{}", 0.002 + 1e-4 * t),
            "max_fluid_height_m" => format!("{}", 0.0025 + 1e-3 * t),
            "max_interface_displacement_m" => format!("{}", -4e-4 * t),
            "resin_volume_m3" => format!("{}", 1e-6 * t),
            _ => String::new(),
        }
    });
    let files = plot_series(&dir).expect("plots");
    assert_eq!(
        names(&files),
        [
            "iterations.png",
            "pressure.png",
            "fluid_height.png",
            "interface_displacement.png",
            "fill_fraction.png",
            "resin_volume_m3.png"
        ],
        "one plot per known quantity present and per other column with data, none for the empty column"
    );
    for f in &files {
        assert_eq!(f.parent(), Some(dir.join("plots").as_path()));
        assert!(!pixels_of(f, CURVE_COLORS[0]).is_empty(), "{}: the first curve is drawn", f.display());
    }
    // Two columns share the pressure and the height plot: both curves are drawn.
    for f in ["pressure.png", "fluid_height.png"] {
        assert!(!pixels_of(&dir.join("plots").join(f), CURVE_COLORS[1]).is_empty(), "{f}: second curve drawn");
    }
}

/// Rows spanned by the curve colour, and whether the line rises from left to right.
fn line_shape(file: &Path) -> (u32, bool) {
    let px = pixels_of(file, CURVE_COLORS[0]);
    assert!(!px.is_empty(), "{}: line drawn", file.display());
    let top = px.iter().map(|p| p.1).min().expect("pixels");
    let bottom = px.iter().map(|p| p.1).max().expect("pixels");
    let leftmost = px.iter().min_by_key(|p| p.0).expect("pixels");
    let rightmost = px.iter().max_by_key(|p| p.0).expect("pixels");
    (bottom - top, rightmost.1 < leftmost.1)
}

#[test]
fn a_constant_series_is_flat_and_a_ramp_rises() {
    let constant = temp_dir("constant");
    let ramp = temp_dir("ramp");
    let header = ["time_s", "iterations", "fill_fraction"];
    write_series(&constant, &header, 40, |r, c| match c {
        0 => format!("{}", 0.1 * r as f64),
        1 => "4".to_string(),
        _ => "0.5".to_string(),
    });
    write_series(&ramp, &header, 40, |r, c| match c {
        0 => format!("{}", 0.1 * r as f64),
        1 => "4".to_string(),
        _ => format!("{}", r as f64 / 39.0),
    });
    let flat = constant.join("plots").join("fill_fraction.png");
    let rising = ramp.join("plots").join("fill_fraction.png");
    assert!(plot_series(&constant).expect("plots").contains(&flat));
    assert!(plot_series(&ramp).expect("plots").contains(&rising));

    // A 2 px line of a constant covers at most a few rows; the ramp spans most of the plot
    // height (the axis range is the data range plus 5 % on each side).
    let (flat_rows, _) = line_shape(&flat);
    let (ramp_rows, ramp_rises) = line_shape(&rising);
    assert!(flat_rows <= 3, "constant series spans {flat_rows} rows");
    assert!(ramp_rows > PLOT_SIZE.1 / 2, "ramp spans only {ramp_rows} rows");
    assert!(ramp_rises, "ramp drawn rising from left to right");
    let a = image::open(&flat).expect("png").to_rgb8();
    let b = image::open(&rising).expect("png").to_rgb8();
    assert_ne!(a.as_raw(), b.as_raw());
}

#[test]
fn plots_are_capped() {
    let dir = temp_dir("cap");
    let header: Vec<String> =
        ["time_s".to_string()].into_iter().chain((0..20).map(|i| format!("column_{i}"))).collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    write_series(&dir, &header, 5, |r, c| format!("{}", (r * c) as f64));
    let files = plot_series(&dir).expect("plots");
    assert_eq!(files.len(), MAX_PLOTS);
    assert_eq!(names(&files)[0], "column_0.png", "columns keep their order");
}

#[test]
fn a_family_of_curves_draws_every_curve_with_a_legend() {
    let dir = temp_dir("family");
    let out = dir.join("family.png");
    let curves: Vec<(String, Vec<(f64, f64)>)> = [5.0, 10.0, 50.0]
        .iter()
        .map(|e| (format!("E = {e} MPa"), (0..30).map(|i| (i as f64, 20.0 * i as f64 / (e + i as f64))).collect()))
        .collect();
    plot_family(&curves, "Maximum pressure", "time (s)", "pressure (bar)", &out).expect("family plot");
    for (i, color) in CURVE_COLORS.iter().take(3).enumerate() {
        assert!(!pixels_of(&out, *color).is_empty(), "curve {i} drawn");
    }
    let err = plot_family(&[("nan".to_string(), vec![(0.0, f64::NAN)])], "t", "x", "y", &out).expect_err("no points");
    assert!(matches!(err, PlotError::Empty { .. }));
    assert!(err.to_string().contains(&out.display().to_string()), "{err}");
}

#[test]
fn errors_name_the_file() {
    let dir = temp_dir("errors");
    let err = plot_series(&dir).expect_err("no series.csv");
    let file = dir.join("series.csv").display().to_string();
    assert!(matches!(err, PlotError::Read { .. }), "{err:?}");
    assert!(err.to_string().contains(&file), "{err}");

    std::fs::write(dir.join("series.csv"), "time_s,iterations\n0.1,3\n0.2,three\n").expect("write");
    let err = plot_series(&dir).expect_err("bad cell");
    let message = err.to_string();
    assert!(message.contains(&file) && message.contains("line 3") && message.contains("'iterations'"), "{message}");

    std::fs::write(dir.join("series.csv"), "t,iterations\n0.1,3\n").expect("write");
    let err = plot_series(&dir).expect_err("no time column");
    assert!(err.to_string().contains(&file) && err.to_string().contains("time_s"), "{err}");
}
