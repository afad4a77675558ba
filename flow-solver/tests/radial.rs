//! DESIGN.md 5: radial injection from a hole at constant pressure (2D plane, quarter model with
//! the hole centre in a corner): t(r) = porosity mu R0^2 / (4 K dp) (2 rho^2 ln rho - rho^2 + 1).

mod common;

use common::{run, solver};

#[test]
fn radial_front_follows_the_analytic_arrival_time() {
    let (mu, k, phi, dp, r0) = (0.1, 1e-10, 0.5, 1.0e5, 0.005);
    let (size, n) = (0.06, 60);
    let mut s = solver(&format!(
        r#"
fabric = {{ length = {size}, height = {size}, fvf0 = {fvf0} }}
permeability = {{ kind = "constant", k = {k} }}
resin = {{ viscosity = {mu} }}
inlet = {{ hole = {{ centre = [0.0, 0.0], radius = {r0} }}, pressure = {p_in} }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {{ nx = {n}, ny = {n} }}
"#,
        fvf0 = 1.0 - phi,
        p_in = 1.0e5 + dp
    ));
    // The hole as the mesh sees it: the cells whose centres lie inside R0; its area sets the
    // equivalent radius that the resin volume is measured from.
    let g = &s.state().geometry;
    let hole_area: f64 = (0..n * n).filter(|&c| s.is_hole(c)).map(|c| g.volume[c]).sum();
    let r_hole = (4.0 * hole_area / std::f64::consts::PI).sqrt();
    // Equivalent front radius of a quarter disc holding the injected resin.
    let radius = |v: f64| (r_hole * r_hole + 4.0 * v / (std::f64::consts::PI * phi)).sqrt();
    let mut history = vec![(0.0, r_hole)];
    run(&mut s, 12.0, 0.05, |s| history.push((s.state().time, radius(s.state().injected))));
    let arrival = |r: f64| {
        let rho = r / r_hole;
        phi * mu * r_hole * r_hole / (4.0 * k * dp) * (2.0 * rho * rho * rho.ln() - rho * rho + 1.0)
    };
    let mut worst: f64 = 0.0;
    for r in [0.02, 0.03, 0.04, 0.05] {
        let i = history.iter().position(|h| h.1 >= r).expect("front reaches r");
        let (a, b) = (history[i - 1], history[i]);
        let t = a.0 + (r - a.1) / (b.1 - a.1) * (b.0 - a.0);
        let exact = arrival(r);
        println!("r = {r}: t = {t:.4} s, analytic {exact:.4} s");
        worst = worst.max((t / exact - 1.0).abs());
    }
    println!("hole radius on the mesh {r_hole} (nominal {r0}), substeps {}", s.state().substeps);
    // 2 % (issue 4).
    assert!(worst < 0.02, "arrival time error {worst}");
    // The front stays round: the saturation along x and along y agree at the end.
    let sat = s.saturation();
    let along_x: f64 = (0..n).map(|i| sat[i]).sum();
    let along_y: f64 = (0..n).map(|j| sat[j * n]).sum();
    assert!((along_x / along_y - 1.0).abs() < 0.02, "front not round: {along_x} vs {along_y}");
}
