//! The sandwich's core side alone: the flow solver swapped for a stub that prescribes a
//! uniform resin pressure p(t) on the foam's top, through the coupler and real processes.
//! core-solver then has a closed form: a block on a symmetry plane, held by rollers at both
//! ends and pressed uniformly on top, is in confined (oedometric) compression, so every top
//! node moves down by p h / M with M = E (1 - nu) / ((1 + nu)(1 - 2 nu)); quadratic elements
//! reproduce that uniform stress state exactly (patch test), so the only error is round-off.

mod common;

use std::time::Duration;

use common::*;

const LENGTH: f64 = 0.2;
const HEIGHT: f64 = 0.02;
const E: f64 = 1.0e7;
const NU: f64 = 0.3;
/// Core mesh: nx quad8 elements along x, so 2 nx + 1 top nodes, 1 mm apart.
const NX: usize = 100;
/// p(t) = RATE t (Pa).
const RATE: f64 = 2.0e5;

/// The nodal forces of a uniform pressure p on quadratic edges of length dx: dx/6, 4 dx/6,
/// dx/6 per edge, so interior corner nodes get dx/3, ends dx/6, mid-side nodes 2 dx/3;
/// pointing down (the resin pushes the foam towards its symmetry plane).
fn consistent_load_expression() -> String {
    let dx = LENGTH / NX as f64;
    let half = dx / 2.0;
    format!(
        "-{RATE} * t * if(math::abs(round(x / {half}) % 2.0 - 1.0) < 0.5, {mid}, if(x < {half} / 2 || x > {LENGTH} - {half} / 2, {end}, {corner}))",
        mid = 2.0 * dx / 3.0,
        end = dx / 6.0,
        corner = dx / 3.0
    )
}

fn scene(dir: &std::path::Path) -> std::path::PathBuf {
    let nodes = 2 * NX + 1;
    let text = format!(
        r#"
[run]
name = "core-closed-form"
end_time = 0.5

[coupling]
scheme = "serial-explicit"
first = "flow"
window = 0.05
exchange = [
  {{ data = "force", from = "flow", to = "core", mapping = "nearest-neighbor", constraint = "conservative" }},
  {{ data = "displacement", from = "core", to = "flow", mapping = "nearest-neighbor", constraint = "consistent" }},
]

[participants.flow]
program = "stub"
mesh = {{ kind = "line", start = [0.0, {HEIGHT}], end = [{LENGTH}, {HEIGHT}], vertices = {nodes} }}
read = [{{ name = "displacement", components = 2 }}]
write = [{{ name = "force", components = 2 }}]
model = {{ kind = "prescribed", expression = ["0.0", "{load}"] }}

[participants.core]
program = "core-solver"
geometry = {{ length = {LENGTH}, height = {HEIGHT} }}
material = {{ kind = "linear", e = {E}, nu = {NU} }}
mesh = {{ nx = {NX}, ny = 10, element = "quad8" }}
supports = {{ bottom = "symmetry", left = "roller", right = "roller" }}
"#,
        load = consistent_load_expression()
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).expect("write scene");
    path
}

#[test]
fn prescribed_pressure_gives_the_confined_compression_of_the_core() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("core-closed-form");
    let out = dir.join("run");
    let scene = scene(&dir);
    let o = coupler(&["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap()], Duration::from_secs(120));
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let series = out.join("series.csv");
    let time = column(&series, "time_s");
    let mean_y = column(&series, "core_mean_interface_displacement_y_m");
    let max = column(&series, "core_max_interface_displacement_m");
    let force = column(&series, "core_interface_force_y_n");
    assert_eq!(time.len(), 10);
    let m = E * (1.0 - NU) / ((1.0 + NU) * (1.0 - 2.0 * NU));
    for i in 0..time.len() {
        let p = RATE * time[i];
        let exact = p * HEIGHT / m;
        // round-off of a sparse Cholesky solve with ~6,000 unknowns and of the expression: 1e-9
        assert!((mean_y[i] + exact).abs() <= 1e-9 * exact, "t = {}: mean u_y {} vs -{exact}", time[i], mean_y[i]);
        assert!((max[i] - exact).abs() <= 1e-9 * exact, "t = {}: max |u| {} vs {exact}", time[i], max[i]);
        // the conservative mapping keeps the total: p L (per metre of width)
        assert!(
            (force[i] + p * LENGTH).abs() <= 1e-9 * p * LENGTH,
            "t = {}: force {} vs -{}",
            time[i],
            force[i],
            p * LENGTH
        );
    }
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}
