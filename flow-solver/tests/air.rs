//! DESIGN.md 5: closed mould with trapped isothermal air; passive against compressible air in a
//! vented mould.

mod common;

use common::{run, solver};

const MU: f64 = 0.1;
const K: f64 = 1e-10;
const PHI: f64 = 0.5;
const L: f64 = 0.2;
const H: f64 = 0.004;

fn section(air: &str, outlet: &str, p_in: f64) -> String {
    format!(
        r#"
fabric = {{ length = {L}, height = {H}, fvf0 = {fvf0} }}
permeability = {{ kind = "constant", k = {K} }}
resin = {{ viscosity = {MU} }}
air = {air}
inlet = {{ side = "left", pressure = {p_in} }}
{outlet}
mesh = {{ nx = 200, ny = 1 }}
"#,
        fvf0 = 1.0 - PHI
    )
}

#[test]
fn trapped_air_stops_the_front_at_boyle_position() {
    let (p0, p_in) = (1.0e5, 2.5e5);
    let mut s = solver(&section(&format!("{{ kind = \"ideal-gas\", initial_pressure = {p0} }}"), "", p_in));
    // Time scale to reach x_max: porosity mu x^2 / (K dp) = 0.5*0.1*0.12^2/(1e-10*1.5e5) = 48 s;
    // the approach to rest is exponential, so run 40 of those.
    let mut max_air_error: f64 = 0.0;
    run(&mut s, 2000.0, 10.0, |s| {
        let (now, start) = s.air_content();
        max_air_error = max_air_error.max((now / start - 1.0).abs());
    });
    let x_front = common::front_1d(&s, PHI, H);
    let x_max = L * (1.0 - p0 / p_in);
    println!(
        "front {x_front} m, Boyle {x_max} m, air content error {max_air_error:e}, substeps {}",
        s.state().substeps
    );
    // 1 % (issue 4) on the front; air mass to 1e-8 (issue 4).
    assert!((x_front / x_max - 1.0).abs() < 0.01, "front {x_front} vs {x_max}");
    assert!(max_air_error < 1e-8, "air content drift {max_air_error}");
    // The air in the closed pocket is at the inlet pressure at rest (Boyle).
    let air_p = common::metric(&s.window_metrics(), "air_pressure_pa");
    assert!((air_p / p_in - 1.0).abs() < 0.01, "air pressure {air_p}");
}

#[test]
fn passive_and_compressible_air_agree_in_a_vented_mould() {
    let outlet = "outlet = { side = \"right\", pressure = 1.0e5 }";
    let mut fronts = Vec::new();
    for air in ["{ kind = \"passive\" }", "{ kind = \"ideal-gas\" }"] {
        let mut s = solver(&section(air, outlet, 3.0e5));
        let mut history = Vec::new();
        run(&mut s, 40.0, 2.0, |s| history.push(common::front_1d(s, PHI, H)));
        fronts.push(history);
    }
    let worst = fronts[0].iter().zip(&fronts[1]).map(|(a, b)| (a / b - 1.0).abs()).fold(0.0, f64::max);
    println!("largest relative front difference {worst:e}");
    // 0.5 % (issue 4).
    assert!(worst < 0.005, "passive and ideal-gas fronts differ by {worst}");
}

/// A closed mould filled at an imposed rate with passive air: once the last cell is full no
/// front is left, and nothing holds the pressure of the full resin (a flux inlet, no outlet).
/// The advance stops with that diagnosis, naming a cell of the full region, at the time the
/// volume balance gives for the whole mould to be full, not before.
#[test]
fn a_full_closed_mould_fed_at_an_imposed_rate_stops_naming_the_region() {
    let u = 1.0e-3; // m/s superficial: the pores (phi L H) are full after phi L / u = 100 s
    let text = format!(
        r#"
fabric = {{ length = {L}, height = {H}, fvf0 = {fvf0} }}
permeability = {{ kind = "constant", k = {K} }}
resin = {{ viscosity = {MU} }}
air = {{ kind = "passive" }}
inlet = {{ side = "left", superficial_velocity = {u} }}
mesh = {{ nx = 20, ny = 2 }}
"#,
        fvf0 = 1.0 - PHI
    );
    let mut s = solver(&text);
    let full_at = PHI * L / u;
    let mut stopped = None;
    for w in 1..=120 {
        let t = w as f64;
        let interface = s.prescribed_interface(t);
        if let Err(e) = s.advance_to(t, &interface) {
            stopped = Some((t, e.to_string()));
            break;
        }
    }
    let (t, message) = stopped.expect("the full closed mould must stop the run");
    println!("stopped in the window to {t} s: {message}");
    assert!(message.contains("is full and has no pressure reference"), "{message}");
    // the window in which the volume balance fills the last cell (1 s windows)
    assert!((t - full_at.ceil()).abs() <= 1.0, "stopped at {t} s, the mould is full at {full_at} s");
}
