//! PNG plots of a run's time series (`series.csv` -> `plots/*.png`, DESIGN.md 4) and families
//! of labelled curves for parameter sweeps.
//!
//! Text is drawn with DejaVu Sans embedded in the binary (crate `dejavu`) and registered with
//! plotters' ab_glyph backend, so plots need no system fonts (CI machines may have none).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

/// Pixel size (width, height) of every PNG written here.
pub const PLOT_SIZE: (u32, u32) = (1024, 640);

/// At most this many PNGs per run folder: the known quantities first, then other columns.
pub const MAX_PLOTS: usize = 12;

/// The colours of curves 1, 2, ... (cycled): distinct on white and for common colour blindness.
pub const CURVE_COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Why a plot was not written. Every variant names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    #[error("{file}: cannot read: {reason}")]
    Read { file: PathBuf, reason: String },
    /// The CSV is readable but not a series: no `time_s` column, or a cell that is not a number.
    #[error("{file}: {reason}")]
    Format { file: PathBuf, reason: String },
    #[error("{file}: cannot write: {reason}")]
    Write { file: PathBuf, reason: String },
    #[error("{file}: nothing to plot: {reason}")]
    Empty { file: PathBuf, reason: String },
}

/// A time series column turned into a plot: which columns, how they are scaled and named.
struct PlotSpec {
    file_stem: String,
    title: String,
    y_label: String,
    /// (column, legend label) of each curve.
    columns: Vec<(String, String)>,
    /// The factor from the column's SI unit to the unit on the axis.
    scale: f64,
}

/// The quantities users look at (DESIGN.md 3 and 4), in the units they read them in.
fn known_specs() -> Vec<PlotSpec> {
    let spec = |stem: &str, title: &str, y_label: &str, columns: &[(&str, &str)], scale: f64| PlotSpec {
        file_stem: stem.to_string(),
        title: title.to_string(),
        y_label: y_label.to_string(),
        columns: columns.iter().map(|(c, l)| (c.to_string(), l.to_string())).collect(),
        scale,
    };
    vec![
        spec("iterations", "Coupling iterations per window", "iterations", &[("iterations", "iterations")], 1.0),
        spec(
            "pressure",
            "Pressure",
            "pressure (bar)",
            &[("max_pressure_pa", "maximum pressure"), ("inlet_pressure_pa", "inlet pressure")],
            1e-5,
        ),
        spec(
            "fluid_height",
            "Fluid height",
            "fluid height (mm)",
            &[("min_fluid_height_m", "minimum fluid height"), ("max_fluid_height_m", "maximum fluid height")],
            1e3,
        ),
        spec(
            "interface_displacement",
            "Maximum interface displacement",
            "displacement (mm)",
            &[("max_interface_displacement_m", "maximum interface displacement")],
            1e3,
        ),
        spec("fill_fraction", "Fill fraction", "fill fraction (-)", &[("fill_fraction", "fill fraction")], 1.0),
    ]
}

/// The unit of a column from its SI suffix (`_pa`, `_m`, `_s`, ...), for generic plots.
fn unit_of(column: &str) -> &'static str {
    const SUFFIXES: [(&str, &str); 9] = [
        ("_pa", "Pa"),
        ("_m3", "m^3"),
        ("_m2", "m^2"),
        ("_m", "m"),
        ("_s", "s"),
        ("_n", "N"),
        ("_kg", "kg"),
        ("_j", "J"),
        ("_w", "W"),
    ];
    SUFFIXES.iter().find(|(s, _)| column.ends_with(s)).map_or("-", |(_, u)| u)
}

fn file_stem_of(column: &str) -> String {
    column.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

/// A parsed `series.csv`: the time column and every other column by name (NaN = empty cell).
struct Series {
    time: Vec<f64>,
    columns: Vec<(String, Vec<f64>)>,
}

fn read_series(file: &Path) -> Result<Series, PlotError> {
    let read_err = |e: csv::Error| PlotError::Read { file: file.to_path_buf(), reason: e.to_string() };
    let mut reader = csv::Reader::from_path(file).map_err(read_err)?;
    let headers: Vec<String> = reader.headers().map_err(read_err)?.iter().map(|h| h.trim().to_string()).collect();
    let time_index = headers.iter().position(|h| h == "time_s").ok_or_else(|| PlotError::Format {
        file: file.to_path_buf(),
        reason: format!("no 'time_s' column in the header ({})", headers.join(",")),
    })?;
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); headers.len()];
    for record in reader.records() {
        let record = record.map_err(read_err)?;
        let line = record.position().map_or(0, csv::Position::line);
        for (i, cell) in record.iter().enumerate() {
            let cell = cell.trim();
            let v = if cell.is_empty() {
                f64::NAN
            } else {
                cell.parse::<f64>().map_err(|_| PlotError::Format {
                    file: file.to_path_buf(),
                    reason: format!("line {line}, column '{}': '{cell}' is not a number", headers[i]),
                })?
            };
            values[i].push(v);
        }
    }
    let time = std::mem::take(&mut values[time_index]);
    let columns =
        headers.into_iter().zip(values).enumerate().filter(|(i, _)| *i != time_index).map(|(_, c)| c).collect();
    Ok(Series { time, columns })
}

/// Registers the embedded font once per process as plotters' "sans-serif".
fn ensure_font(out: &Path) -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular()).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Write { file: out.to_path_buf(), reason: "the embedded DejaVu Sans font did not load".into() })
    }
}

/// Writes one PNG per known quantity present in `run_dir/series.csv` and one per other numeric
/// column (at most [`MAX_PLOTS`] in all) into `run_dir/plots/`; returns the files written.
/// Columns without a single finite value are skipped.
pub fn plot_series(run_dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let file = run_dir.join("series.csv");
    let series = read_series(&file)?;
    let plots_dir = run_dir.join("plots");
    std::fs::create_dir_all(&plots_dir)
        .map_err(|e| PlotError::Write { file: plots_dir.clone(), reason: e.to_string() })?;

    let column = |name: &str| series.columns.iter().find(|(c, _)| c == name).map(|(_, v)| v);
    let has_data = |v: &[f64]| v.iter().any(|x| x.is_finite());
    let mut specs: Vec<PlotSpec> = known_specs();
    let known: Vec<String> = specs.iter().flat_map(|s| s.columns.iter().map(|(c, _)| c.clone())).collect();
    for (name, _) in series.columns.iter().filter(|(name, _)| !known.contains(name)) {
        let unit = unit_of(name);
        specs.push(PlotSpec {
            file_stem: file_stem_of(name),
            title: name.clone(),
            y_label: format!("{name} ({unit})"),
            columns: vec![(name.clone(), name.clone())],
            scale: 1.0,
        });
    }

    let mut written = Vec::new();
    for spec in specs {
        if written.len() == MAX_PLOTS {
            break;
        }
        let curves: Vec<(String, Vec<(f64, f64)>)> = spec
            .columns
            .iter()
            .filter_map(|(c, label)| column(c).filter(|v| has_data(v)).map(|v| (label, v)))
            .map(|(label, v)| (label.clone(), series.time.iter().zip(v).map(|(t, y)| (*t, y * spec.scale)).collect()))
            .collect();
        if curves.is_empty() {
            continue;
        }
        let out = plots_dir.join(format!("{}.png", spec.file_stem));
        plot_family(&curves, &spec.title, "time (s)", &spec.y_label, &out)?;
        written.push(out);
    }
    Ok(written)
}

/// The range of finite values, widened so that a constant series still gets an axis.
fn axis_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return None;
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else if lo != 0.0 {
        0.1 * lo.abs()
    } else {
        1.0
    };
    Some((lo - pad, hi + pad))
}

/// A tick label with as many decimals as the axis range needs; scientific notation for very
/// large or small magnitudes (plotters' default prints 1e-6 m^3 as "0.0").
fn tick_label(v: f64, (lo, hi): (f64, f64)) -> String {
    let magnitude = lo.abs().max(hi.abs());
    let step = (hi - lo) / 10.0;
    if v.abs() < 1e-9 * step {
        "0".to_string()
    } else if !(1e-3..1e5).contains(&magnitude) {
        let digits = (magnitude.log10().floor() - step.log10().floor()).clamp(0.0, 6.0) as usize;
        format!("{v:.digits$e}")
    } else {
        let decimals = (-step.log10().floor()).clamp(0.0, 8.0) as usize;
        format!("{v:.decimals$}")
    }
}

/// The runs of consecutive finite points of a curve (a NaN leaves a gap in the line).
fn finite_segments(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    points
        .split(|(x, y)| !(x.is_finite() && y.is_finite()))
        .filter(|s| !s.is_empty())
        .map(<[(f64, f64)]>::to_vec)
        .collect()
}

/// Draws several labelled curves in one PNG (with a legend when there is more than one).
/// Non-finite points leave gaps. Fails when no curve has a finite point.
pub fn plot_family(
    curves: &[(String, Vec<(f64, f64)>)],
    title: &str,
    x_label: &str,
    y_label: &str,
    out: &Path,
) -> Result<(), PlotError> {
    let all = || curves.iter().flat_map(|(_, p)| p.iter()).filter(|(x, y)| x.is_finite() && y.is_finite());
    let empty = || PlotError::Empty { file: out.to_path_buf(), reason: format!("no finite points in '{title}'") };
    let x_range = axis_range(all().map(|p| p.0)).ok_or_else(empty)?;
    let y_range = axis_range(all().map(|p| p.1)).ok_or_else(empty)?;
    ensure_font(out)?;
    draw(curves, title, x_label, y_label, out, x_range, y_range)
        .map_err(|reason| PlotError::Write { file: out.to_path_buf(), reason })
}

fn draw(
    curves: &[(String, Vec<(f64, f64)>)],
    title: &str,
    x_label: &str,
    y_label: &str,
    out: &Path,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<(), String> {
    let s = |e: &dyn std::fmt::Display| e.to_string();
    let root = BitMapBackend::new(out, PLOT_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| s(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 28))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| s(&e))?;
    let x_ticks = |v: &f64| tick_label(*v, (x0, x1));
    let y_ticks = |v: &f64| tick_label(*v, (y0, y1));
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&x_ticks)
        .y_label_formatter(&y_ticks)
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(|e| s(&e))?;
    for (i, (label, points)) in curves.iter().enumerate() {
        let color = CURVE_COLORS[i % CURVE_COLORS.len()];
        let style = color.stroke_width(2);
        let mut labelled = false;
        for segment in finite_segments(points) {
            let drawn = if segment.len() == 1 {
                chart.draw_series(segment.iter().map(|p| Circle::new(*p, 3, color.filled()))).map_err(|e| s(&e))?
            } else {
                chart.draw_series(LineSeries::new(segment, style)).map_err(|e| s(&e))?
            };
            if !labelled {
                drawn.label(label.as_str()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
                labelled = true;
            }
        }
    }
    if curves.len() > 1 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| s(&e))?;
    }
    root.present().map_err(|e| s(&e))
}
