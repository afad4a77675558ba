//! Dry spots (issue 13): a slow fabric core ringed by a fast race-tracking band. Resin from
//! the left edge races round the band and closes it at the vent in the middle of the right
//! edge, which closes on the resin's arrival, cutting the core's air off; the pocket is
//! reported and, isothermal ideal gas, its pressure follows p V = const as the resin squeezes
//! it towards the gate pressure. (With the vent left open, the squeezed pocket pushes the
//! resin between it and the vent out and escapes, as it would.) Mesh by gmsh from
//! tests/meshes/race-ring.geo.

mod common;

use std::path::Path;

use common::{assert_mentions, error_of, gmsh, metric, run, solver};

fn scene(msh: &Path, zones: &str) -> String {
    format!(
        r#"
fabric = {{ length = 0.1, height = 0.004, fvf0 = 0.5 }}
permeability = {{ kind = "constant", k = 1.0e-11 }}
resin = {{ viscosity = 0.1 }}
air = {{ kind = "ideal-gas", initial_pressure = 1.0e5 }}
gates = [{{ group = "left", pressure = 2.0e5 }}]
vents = [{{ group = "vent", pressure = 1.0e5, close_on_arrival = true }}]
mesh = {{ surface = "{msh}", ny = 1 }}
{zones}
"#,
        msh = msh.display()
    )
}

#[test]
fn a_pocket_closed_by_race_tracking_is_reported_and_keeps_p_v() {
    let msh = gmsh("race-ring", 2, &[], "ring");
    let mut s =
        solver(&scene(&msh, r#"zones = [{ group = "ring", permeability = { kind = "constant", k = 1.0e-9 } }]"#));
    std::fs::remove_file(&msh).ok();
    let mut worst: f64 = 0.0;
    let mut samples = 0;
    run(&mut s, 30.0, 1.0, |s| {
        // p V of the pocket against its value when it was cut off
        if let Some(d) = s.state().dry_spots.first() {
            if d.volume > 0.0 && s.state().time > d.trapped_at {
                let ratio = d.pressure * d.volume / (d.trapped_pressure * d.trapped_volume);
                worst = worst.max((ratio - 1.0).abs());
                samples += 1;
            }
        }
    });
    let m = s.summary();
    let spots = metric(&m, "dry_spots");
    let (x, y) = (metric(&m, "dry_spot_0_x_m"), metric(&m, "dry_spot_0_y_m"));
    let (trapped_at, p, v) = (
        metric(&m, "dry_spot_0_trapped_at_s"),
        metric(&m, "dry_spot_0_pressure_pa"),
        metric(&m, "dry_spot_0_volume_m3"),
    );
    let d = &s.state().dry_spots[0];
    println!(
        "{spots} dry spot(s); the first cut off at {trapped_at:.3} s with {:.4e} m^3 at {:.0} Pa, now at ({x:.4}, {y:.4}) \
         m, {v:.4e} m^3 at {p:.0} Pa; p V off by at most {worst:.2e} over {samples} windows",
        d.trapped_volume, d.trapped_pressure
    );
    assert!(spots >= 1.0, "no dry spot reported");
    // The pocket is the core's air: cut off once the band has filled, centred in the core.
    assert!(trapped_at > 0.0 && (0.01..0.09).contains(&x) && (0.01..0.09).contains(&y), "{m:?}");
    // ... squeezed well above its trapping pressure towards the gate's 2 bar ...
    assert!(p > 1.3 * d.trapped_pressure && samples > 10, "pocket at {p} Pa after {samples} windows");
    // ... with p V conserved (isothermal ideal gas): 1 % (issue 13); measured 1.6e-13.
    assert!(worst < 0.01, "p V off by {worst}");
    // The VTU flags its cells as trapped.
    let trapped: f64 = s.trapped().iter().sum();
    assert!(trapped >= 1.0, "no cell flagged trapped");
    // Without the fast ring the core fills from the left and its air leaves through the vent.
    let msh = gmsh("race-ring", 2, &[], "plain");
    let mut plain = solver(&scene(&msh, ""));
    std::fs::remove_file(&msh).ok();
    run(&mut plain, 5.0, 1.0, |_| {});
    assert!(plain.state().dry_spots.is_empty(), "a dry spot without race tracking");
}

#[test]
fn overlapping_missing_and_non_area_zones_are_refused() {
    let msh = gmsh("race-ring", 2, &[], "bad");
    let overlap = scene(
        &msh,
        r#"zones = [{ group = "ring", permeability = { kind = "constant", k = 1.0e-9 } },
         { group = "ring", permeability = { kind = "constant", k = 1.0e-10 } }]"#,
    );
    let missing = scene(&msh, r#"zones = [{ group = "patch", permeability = { kind = "constant", k = 1.0e-9 } }]"#);
    let line = scene(&msh, r#"zones = [{ group = "left", permeability = { kind = "constant", k = 1.0e-9 } }]"#);
    let messages: Vec<String> = [overlap, missing, line].iter().map(|text| error_of(text)).collect();
    std::fs::remove_file(&msh).ok();
    for (msg, parts) in messages.iter().zip([
        &["<inline>", "participants.flow.zones[1].group", "must not overlap", "zones[0]"][..],
        &["participants.flow.zones[0].group", "patch", "\"core\"", "\"ring\""][..],
        &["participants.flow.zones[0].group", "left", "a group of the surface's elements"][..],
    ]) {
        assert_mentions(msg, parts);
    }
}
