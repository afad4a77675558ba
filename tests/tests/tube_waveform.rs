//! Issue 12: waveform iteration on the elastic tube, in-process (coupler's scheme, the tube's
//! fluid and solid as libraries). Both participants take n steps per window W; the fluid's
//! pressure substeps pass to the solid as they come, the solid's cross-section substeps go
//! through IQN-ILS with the window-end values (preCICE 3's acceleration of the whole waveform,
//! `substeps = true`). Converged, such a window solves the coupled equations at every substep,
//! so the subcycled run is the run at window W / n, and as n grows it converges at the tube's
//! order in time to the fine solution. Without the substeps the fluid reads the cross-section
//! constant or linear over W, and the run keeps an error set by W (the 1344 and 787 Pa peaks
//! against 895 Pa of tests/tests/system_tube.rs).

use std::num::NonZeroUsize;
use std::path::Path;

use coupler::exchange::build_routes;
use coupler::observer::{OnAccepted, WindowRecord};
use coupler::peer::{InProcess, Peer};
use coupler::scene::Scene;
use coupler::scheme::Scheme;
use protocol::InterfaceSpec;
use system_tests::tube::{FluidConfig, SolidConfig, TubeFluid, TubeSolid};

/// The stiff tube of system_tube.rs (E = 1e5; with E = 1e4 a subcycled first window needs
/// more than 100 iterations), coarse (20 cells) so that the whole file runs in seconds.
const YOUNG_MODULUS: f64 = 1e5;
const CELLS: NonZeroUsize = NonZeroUsize::new(20).expect("non-zero");
const WINDOW: f64 = 0.01;
/// 20 windows of W: the inlet pressure's first peak and fall (u_in = 10 + 3 sin(10 pi t)).
const END_TIME: f64 = 0.2;
/// Convergence limit (relative, both fields): tighter than the tube cases' 1e-5 so that the
/// agreement of subcycled and fine runs shows beyond the iteration error.
const LIMIT: f64 = 1e-9;

/// How the solid's cross-section reaches the subcycled fluid.
#[derive(Clone, Copy, Debug)]
struct Exchange {
    degree: u8,
    substeps: bool,
}

const WAVEFORM: Exchange = Exchange { degree: 1, substeps: true };

/// The inlet pressure at every window end of a run with windows of `window` s and `steps`
/// steps per window in both participants.
fn inlet_pressure(window: f64, steps: u32, exchange: Exchange) -> Vec<f64> {
    let Exchange { degree, substeps } = exchange;
    let text = format!(
        r#"
[run]
name = "tube-waveform"
end_time = {END_TIME}
[coupling]
scheme = "serial-implicit"
first = "fluid"
window = {window}
max_iterations = 100
convergence = [
  {{ data = "pressure", measure = "relative", limit = {LIMIT} }},
  {{ data = "cross-section", measure = "relative", limit = {LIMIT} }},
]
acceleration = {{ kind = "iqn-ils", data = ["cross-section"], initial_relaxation = 0.01,
                 max_used_iterations = 50, time_windows_reused = 8,
                 filter = {{ kind = "qr2", limit = 1e-3 }}, preconditioner = {{ kind = "constant" }} }}
exchange = [
  {{ data = "pressure", from = "fluid", to = "solid", mapping = "nearest-neighbor", waveform_degree = {degree}, substeps = {substeps} }},
  {{ data = "cross-section", from = "solid", to = "fluid", mapping = "nearest-neighbor", waveform_degree = {degree}, substeps = {substeps} }},
]
[participants.fluid]
program = "unused"
[participants.solid]
program = "unused"
"#
    );
    let scene = Scene::from_table(Path::new("tube-waveform.toml"), text.parse().expect("toml")).expect("valid scene");
    let step = Some(window / f64::from(steps));
    let fluid = TubeFluid::new(FluidConfig {
        cells: CELLS,
        young_modulus: YOUNG_MODULUS,
        time_step: step,
        ..Default::default()
    })
    .expect("fluid");
    let solid = TubeSolid::new(SolidConfig {
        cells: CELLS,
        young_modulus: YOUNG_MODULUS,
        time_step: step,
        ..Default::default()
    })
    .expect("solid");
    let mut peers: Vec<Box<dyn Peer>> =
        vec![Box::new(InProcess::new("fluid", fluid)), Box::new(InProcess::new("solid", solid))];
    let specs: Vec<(&str, &InterfaceSpec)> = peers.iter().map(|p| (p.name(), p.interface())).collect();
    let routes = build_routes(&scene.coupling.exchange, &specs).expect("routes");
    let mut scheme = Scheme::new(&scene.coupling, &routes, 2).expect("scheme");
    let mut inlet = Vec::new();
    let mut record = OnAccepted(|r: &WindowRecord| {
        inlet.push(r.metrics.iter().find(|(k, _)| k == "inlet_pressure_pa").expect("inlet pressure").1);
    });
    scheme
        .run(&mut peers, scene.run.end_time, &mut [&mut record])
        .unwrap_or_else(|e| panic!("window {window} s, {steps} steps, {exchange:?}: {e}"));
    inlet
}

/// The largest difference of a run with windows of W against a finer one, at W's window ends.
fn difference_at_window_ends(coarse: &[f64], fine: &[f64]) -> f64 {
    let every = fine.len() / coarse.len();
    assert_eq!(every * coarse.len(), fine.len(), "{} and {} windows", coarse.len(), fine.len());
    coarse.iter().zip(fine.iter().skip(every - 1).step_by(every)).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

fn peak(p: &[f64]) -> f64 {
    p.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// The subcycled tube (window W, n steps per window in both participants) against the run at
/// window W / n, for the waveform and for data that reach the fluid over the whole window.
#[test]
fn accelerated_substeps_make_the_subcycled_tube_the_run_at_the_substep_size() {
    // linear between the window's ends, the coupler's behaviour before (constant data, degree
    // 0, takes the quasi-Newton steps out of the rings' range in window 6 at 2 substeps)
    let window_end = [Exchange { degree: 1, substeps: false }];
    let mut gaps = vec![Vec::new(); window_end.len()];
    for n in [2u32, 4] {
        let fine = inlet_pressure(WINDOW / f64::from(n), 1, WAVEFORM);
        let scale = peak(&fine);
        let d = difference_at_window_ends(&inlet_pressure(WINDOW, n, WAVEFORM), &fine);
        println!("{n} substeps, waveform: largest inlet-pressure difference to window W/{n}: {d:.3e} Pa (peak {scale:.1} Pa)");
        // both runs solve the same equations at the same steps, each window converged to
        // relative 1e-9 (LIMIT) in pressure and cross-section; 1e-6 of the peak leaves room
        // for the iteration error's growth over 20 windows (measured 3.3e-7 and 3.6e-6 Pa;
        // before the substeps went through the acceleration: ~400 Pa)
        assert!(d < 1e-6 * scale, "{n} substeps: {d} Pa (peak {scale} Pa)");
        for (exchange, gap) in window_end.iter().zip(&mut gaps) {
            let g = difference_at_window_ends(&inlet_pressure(WINDOW, n, *exchange), &fine);
            println!("{n} substeps, {exchange:?}: {g:.1} Pa");
            gap.push(g / scale);
        }
    }
    // the fluid reads the cross-section linear over the whole window W: the run keeps a gap set by W that more steps do not close (4
    // substeps keep more than half of 2 substeps' gap; tests/tests/system_tube.rs measured
    // 375-417 Pa for 2-16 substeps at 100 cells), a tenth of the peak at least
    for (exchange, gap) in window_end.iter().zip(&gaps) {
        assert!(gap[1] > 0.5 * gap[0] && gap[1] > 0.1, "{exchange:?}: gaps {gap:?} of the peak");
    }
}

/// A wider window, so that 8 substeps stay in reach of the first window's quasi-Newton steps
/// (see the next test's comment): 5 windows of 0.04 s over END_TIME.
const WIDE_WINDOW: f64 = 0.04;

/// As the substeps shrink (W = 0.04 s, n = 2, 4, 8), the subcycled tube approaches the fine
/// run (plain, window W / 32): each level is the plain run at W / n, and its error falls with
/// every halving of the substep.
#[test]
fn subcycled_runs_approach_the_fine_tube_as_the_substeps_shrink() {
    let fine = inlet_pressure(WIDE_WINDOW / 32.0, 1, WAVEFORM);
    let scale = peak(&fine);
    let mut errors = Vec::new();
    for n in [2u32, 4, 8] {
        let subcycled = inlet_pressure(WIDE_WINDOW, n, WAVEFORM);
        let plain = inlet_pressure(WIDE_WINDOW / f64::from(n), 1, WAVEFORM);
        let gap = difference_at_window_ends(&subcycled, &plain);
        let error = difference_at_window_ends(&subcycled, &fine);
        println!("W = {WIDE_WINDOW} s, {n} substeps: {error:.4e} Pa from the fine run, {gap:.2e} Pa from the plain run at W/{n} (peak {scale:.1} Pa)");
        // the same equations at the same steps, converged to LIMIT (measured 1.7e-7, 8.0e-8
        // and 8.8e-7 Pa)
        assert!(gap < 1e-6 * scale, "{n} substeps: {gap} Pa from the plain run at W/{n}");
        errors.push(error);
    }
    // the tube's implicit Euler is first order in time: against a reference 4 times finer than
    // the finest level, halving the step leaves (W/2n - W/32) / (W/n - W/32) = 0.47 (n = 2 to 4)
    // and 0.43 (4 to 8) of the error asymptotically; measured 0.60 and 0.50 (3.28, 1.97,
    // 0.98 Pa: not yet asymptotic at n = 2). At most 0.7 of the error may stay.
    for pair in errors.windows(2) {
        assert!(
            pair[1] < 0.7 * pair[0],
            "errors {errors:?} Pa: halving the substep does not bring the run closer to the fine one"
        );
    }
    // the limit of this: in the first window IQN-ILS takes unexplored directions with a full
    // fixed-point step, and the tube's fixed point gets stiffer as the step shrinks (plain runs
    // at E = 1e5, 20 cells: W = 1.25e-3 s needs 29 iterations in window 1, 6.25e-4 s more than
    // 100, 3.1e-4 s leaves the rings' range, 2 c^2). A window of n substeps carries every such
    // direction n times over: at W = 0.01 s, 4 substeps need 85 iterations in window 1 and 8
    // leave the range, as the plain run does at 3.1e-4 s.
}
