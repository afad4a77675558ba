//! Issue 13's benchmark: the plate of cases/plate (0.5 m x 0.5 m, 4 layers, a central point
//! gate, corner vents; flow solver alone, rigid fabric), its surface made by gmsh from
//! cases/plate/plate.geo at n elements per side (4 n^2 cells), with the scene's pressure
//! solver (multigrid) or the one named last.
//!   cargo bench -p flow-solver --bench plate              the whole table below
//!   cargo bench -p flow-solver --bench plate -- table direct   the same with another pressure_solver
//!   cargo bench -p flow-solver --bench plate -- fill 158  one whole fill (99 856 cells)
//!   cargo bench -p flow-solver --bench plate -- cost 500  the first advances at 1e6 cells
//!   cargo bench -p flow-solver --bench plate -- fill 158 direct   with numerics.pressure_solver
//!   cargo bench -p flow-solver --bench plate -- half 500  advances on a half-full plate
//! `fill`: the whole fill, in the scene's 1 s windows, to the time every cell is full. `cost`:
//! the windows from the start until at least COST_ADVANCES advances (substeps) are done, a
//! mostly empty plate (the pressure system has every cell in it whatever the fill; with
//! `multigrid` an empty plate is cheaper than a full one, as only the full cells are coupled
//! and coarsened). `half`: the same from a half-full plate, every cell whose centre is within
//! HALF_RADIUS of the gate full (the disc of half the plate's area) and the rest empty, the
//! state the fill reaches at about half its time; the table's slope is over these. Each case
//! runs in a child process of its own, so its peak RSS is its own. CPU is the process's CPU
//! time (clock_gettime(CLOCK_PROCESS_CPUTIME_ID)), peak RSS its VmHWM (what getrusage calls
//! ru_maxrss). The slope is the least-squares slope of log(cost per advance) against
//! log(cells) over the `cost` rows.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use flow_solver::{FlowSolver, Setup};
use rustix::time::{clock_gettime, ClockId};

/// Elements per side of the cost cases: 1 024, 10 000, 99 856 and 1 000 000 cells.
const COST_SIDES: [usize; 4] = [16, 50, 158, 500];
/// Elements per side of the whole fill (99 856 cells).
const FILL_SIDE: usize = 158;
const COST_ADVANCES: u64 = 40;
/// The disc of half the plate's area: pi r^2 = 0.5 (0.5 m)^2.
const HALF_RADIUS: f64 = 0.199_471_140_200_716_35;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    match args.as_slice() {
        [] => table(None),
        [table_mode, solver] if table_mode == "table" => table(Some(solver)),
        [mode, n, solver @ ..] => {
            let n: usize = n.parse().unwrap_or_else(|_| panic!("elements per side: an integer, not {n}"));
            let mode = match mode.as_str() {
                "fill" => Mode::Fill,
                "cost" => Mode::Cost,
                "half" => Mode::Half,
                other => panic!("mode: fill, cost or half, not {other}"),
            };
            let row = run_case(mode, n, solver.first().map(String::as_str));
            println!("{}", row.line());
        }
        _ => panic!("usage: plate [fill|cost|half N [direct|kept-factor|multigrid]] or plate [table SOLVER]"),
    }
}

/// What a case runs: the whole fill, or COST_ADVANCES advances from an empty or a half-full plate.
#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Fill,
    Cost,
    Half,
}

/// What one case measured.
struct Row {
    mode: String,
    cells: usize,
    advances: u64,
    windows: usize,
    setup_cpu: f64,
    wall: f64,
    cpu: f64,
    simulated: f64,
    fill_time: f64,
    max_rss_mib: f64,
    mass_balance: f64,
    factorizations: usize,
    iterated: usize,
    cg_iterations: usize,
    hierarchies: usize,
}

impl Row {
    fn cost_ms(&self) -> f64 {
        1e3 * self.cpu / self.advances.max(1) as f64
    }

    fn line(&self) -> String {
        format!(
            "row {} cells {} advances {} windows {} setup_cpu_s {:.3} wall_s {:.3} cpu_s {:.3} cost_ms {:.3} simulated_s {:.3} fill_time_s {:.4} maxrss_mib {:.1} mass_balance {:.2e} factorizations {} iterated {} cg_iterations {} hierarchies {}",
            self.mode,
            self.cells,
            self.advances,
            self.windows,
            self.setup_cpu,
            self.wall,
            self.cpu,
            self.cost_ms(),
            self.simulated,
            self.fill_time,
            self.max_rss_mib,
            self.mass_balance,
            self.factorizations,
            self.iterated,
            self.cg_iterations,
            self.hierarchies
        )
    }

    fn parse(line: &str) -> Option<Row> {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.first() != Some(&"row") {
            return None;
        }
        let value = |key: &str| -> Option<f64> {
            let k = words.iter().position(|w| *w == key)?;
            words.get(k + 1)?.parse().ok()
        };
        Some(Row {
            mode: words.get(1)?.to_string(),
            cells: value("cells")? as usize,
            advances: value("advances")? as u64,
            windows: value("windows")? as usize,
            setup_cpu: value("setup_cpu_s")?,
            wall: value("wall_s")?,
            cpu: value("cpu_s")?,
            simulated: value("simulated_s")?,
            fill_time: value("fill_time_s")?,
            max_rss_mib: value("maxrss_mib")?,
            mass_balance: value("mass_balance")?,
            factorizations: value("factorizations")? as usize,
            iterated: value("iterated")? as usize,
            cg_iterations: value("cg_iterations")? as usize,
            hierarchies: value("hierarchies")? as usize,
        })
    }
}

/// Every case, each in a child process, and the table; with `solver`, its pressure_solver.
fn table(solver: Option<&str>) {
    let exe = std::env::current_exe().expect("the bench knows its own path");
    let cases = std::iter::once(("fill", FILL_SIDE)).chain(COST_SIDES.iter().map(|&n| ("half", n))).collect::<Vec<_>>();
    let mut rows = Vec::new();
    for (mode, n) in cases {
        let out = Command::new(&exe).args([mode, &n.to_string()]).args(solver).output().expect("the bench runs itself");
        let text = String::from_utf8_lossy(&out.stdout);
        print!("{text}");
        assert!(out.status.success(), "{mode} {n}: {}", String::from_utf8_lossy(&out.stderr));
        rows.extend(text.lines().filter_map(Row::parse));
    }
    println!(
        "command: cargo bench -p flow-solver --bench plate{}",
        solver.map_or(String::new(), |s| format!(" -- table {s}"))
    );
    println!("| case | cells | advances | windows | factorizations | CG solves (iterations) | wall (s) | CPU (s) | CPU per advance (ms) | peak RSS (MiB) |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {} | {} | {} | {} | {} ({}) | {:.2} | {:.2} | {:.3} | {:.0} |",
            r.mode,
            r.cells,
            r.advances,
            r.windows,
            r.factorizations,
            r.iterated,
            r.cg_iterations,
            r.wall,
            r.cpu,
            r.cost_ms(),
            r.max_rss_mib
        );
    }
    for r in rows.iter().filter(|r| r.mode == "fill") {
        println!(
            "fill at {} cells: filled at t = {:.3} s (volume balance: 100 s), {} advances, {:.1} s wall, {:.1} s CPU (+{:.1} s setup), mass balance {:.1e}",
            r.cells, r.fill_time, r.advances, r.wall, r.cpu, r.setup_cpu, r.mass_balance
        );
    }
    let points: Vec<(f64, f64)> =
        rows.iter().filter(|r| r.mode == "half").map(|r| ((r.cells as f64).ln(), r.cost_ms().ln())).collect();
    println!(
        "log-log slope of the CPU per advance on the half-full plate against cells (1e3 - 1e6): {:.3}",
        slope(&points)
    );
}

/// Least-squares slope of y against x.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

fn cpu_seconds() -> f64 {
    let t = clock_gettime(ClockId::ProcessCPUTime);
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

/// The process's peak resident set (MiB), VmHWM of /proc/self/status.
fn max_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status is readable");
    let kib: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmHWM in /proc/self/status");
    kib / 1024.0
}

/// The plate scene and its surface at n elements per side, in a scratch folder.
/// With `solver`, the scene's numerics.pressure_solver.
fn plate_scene(n: usize, dir: &Path, solver: Option<&str>) -> PathBuf {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/plate");
    std::fs::create_dir_all(dir).expect("scratch folder");
    let scene = dir.join("plate.toml");
    let mut text = std::fs::read_to_string(case.join("plate.toml")).expect("cases/plate/plate.toml");
    if let Some(solver) = solver {
        let scenes = "pressure_solver = \"multigrid\"";
        assert!(text.contains(scenes), "cases/plate/plate.toml sets {scenes}");
        text = text.replace(scenes, &format!("pressure_solver = \"{solver}\""));
    }
    std::fs::write(&scene, text).expect("scratch scene");
    let status = Command::new("gmsh")
        .arg("-2")
        .arg(case.join("plate.geo"))
        .args(["-setnumber", "n", &n.to_string(), "-v", "1", "-o"])
        .arg(dir.join("plate.msh"))
        .status()
        .expect("gmsh is needed (apt-get install gmsh)");
    assert!(status.success(), "gmsh failed on plate.geo at n = {n}");
    scene
}

/// Fills every cell whose centre is within HALF_RADIUS of the plate's centre (the gate).
fn fill_half(solver: &mut FlowSolver) {
    let mut state = solver.state().clone();
    let g = &state.geometry;
    let n = g.volume.len();
    let centre = [0, 1].map(|d| g.centre.iter().map(|c| c[d]).sum::<f64>() / n as f64);
    let porosity = 1.0 - solver.setup().fvf0;
    for c in 0..n {
        let r = ((g.centre[c][0] - centre[0]).powi(2) + (g.centre[c][1] - centre[1]).powi(2)).sqrt();
        if r <= HALF_RADIUS {
            state.resin[c] = porosity * g.volume[c];
            state.fill_time[c] = 0.0;
        }
    }
    solver.restore(state);
}

fn run_case(mode: Mode, n: usize, solver: Option<&str>) -> Row {
    let fill = mode == Mode::Fill;
    let dir = std::env::temp_dir().join(format!("flow-plate-bench-{}-{n}", std::process::id()));
    let scene = plate_scene(n, &dir, solver);
    let (end_time, window) = flow_solver::standalone::run_times(&scene).expect("run.end_time, coupling.window");
    let cpu0 = cpu_seconds();
    let setup = Setup::from_scene(&scene, "flow").expect("the plate scene loads");
    let mut solver = FlowSolver::new(setup).expect("the plate solver builds");
    std::fs::remove_dir_all(&dir).ok();
    if mode == Mode::Half {
        fill_half(&mut solver);
    }
    let setup_cpu = cpu_seconds() - cpu0;
    let (start, cpu1) = (Instant::now(), cpu_seconds());
    let mut windows = 0;
    loop {
        let t = (windows + 1) as f64 * window;
        let u = solver.prescribed_interface(t);
        solver.advance_to(t, &u).unwrap_or_else(|e| panic!("advance to {t} s: {e}"));
        windows += 1;
        let s = solver.state();
        let done = if fill { s.history.fill_end_time.is_some() } else { s.substeps >= COST_ADVANCES };
        if done || t >= end_time {
            break;
        }
    }
    let (wall, cpu) = (start.elapsed().as_secs_f64(), cpu_seconds() - cpu1);
    let s = solver.state();
    let solves = solver.pressure_solves();
    Row {
        mode: match mode {
            Mode::Fill => "fill",
            Mode::Cost => "cost",
            Mode::Half => "half",
        }
        .into(),
        cells: solver.topology().cell_count(),
        advances: s.substeps,
        windows,
        setup_cpu,
        wall,
        cpu,
        simulated: s.time,
        fill_time: s.history.fill_end_time.unwrap_or(f64::NAN),
        max_rss_mib: max_rss_mib(),
        mass_balance: solver.mass_balance_error() / s.injected.max(f64::MIN_POSITIVE),
        factorizations: solves.factorizations,
        iterated: solves.iterated,
        cg_iterations: solves.iterations,
        hierarchies: solves.hierarchies,
    }
}
