//! The core driven through the Participant trait, as the coupler drives it.

mod common;

use common::{scene, scratch};
use core_solver::participant::{DISPLACEMENT, FORCE, INTERFACE_MESH};
use core_solver::CoreParticipant;
use protocol::{Elements, FieldSet, Participant, TimeWindow};

const CORE: &str = "geometry = { length = 0.2, height = 0.02 }\n\
                    material = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
                    mesh = { nx = 10, ny = 4, element = \"quad8\", grading = 2.0 }\n\
                    supports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\" }";

fn window(index: u64, iteration: u32) -> TimeWindow {
    TimeWindow { index, start: 0.25 * index as f64, size: 0.25, iteration }
}

/// Nodal forces of a uniform pressure s on the top (N per metre width), in interface order:
/// consistent quad8 edge loads s dx (1/6, 2/3, 1/6).
fn uniform_forces(coords: &[f64], s: f64, length: f64, nx: usize) -> Vec<f64> {
    let dx = length / nx as f64;
    coords
        .chunks(2)
        .flat_map(|c| {
            let k = (c[0] / (0.5 * dx)).round() as usize;
            let w = if k % 2 == 1 {
                2.0 / 3.0
            } else if k == 0 || k == 2 * nx {
                1.0 / 6.0
            } else {
                1.0 / 3.0
            };
            [0.0, -s * dx * w]
        })
        .collect()
}

#[test]
fn interface_checkpoint_metrics_and_output() {
    let dir = scratch("participant");
    let path = scene(&dir, CORE);
    let out = dir.join("run");
    let mut core = CoreParticipant::from_scene(&path, "core", &out).expect("builds");
    let spec = core.interface();
    let mesh = &spec.meshes[0];
    assert_eq!(mesh.name, INTERFACE_MESH);
    assert_eq!((spec.reads[0].name.as_str(), spec.writes[0].name.as_str()), (FORCE, DISPLACEMENT));
    // Top surface of a quad8 box: 2 nx + 1 nodes, each edge split in two segments.
    assert_eq!(mesh.vertex_count(), 21);
    match &mesh.elements {
        Elements::Edges(e) => assert_eq!(e.len(), 20),
        other => panic!("expected edges, got {other:?}"),
    }
    mesh.validate().expect("valid interface mesh");
    let initial = core.initial_data().expect("ok").expect("some");
    assert!(initial.require(DISPLACEMENT).expect("present").iter().all(|v| *v == 0.0));

    // Oedometric answer (DESIGN.md 5): u = s h / M_oed, exact in these elements.
    let m_oed = 1.0e7 * 0.7 / (1.3 * 0.4);
    let s = 2.0e5;
    let force = uniform_forces(&mesh.coords, s, 0.2, 10);
    // Equilibrium of the nodal forces with the pressure resultant s L.
    let total: f64 = force.chunks(2).map(|c| c[1]).sum();
    assert!((total + s * 0.2).abs() < 1e-9 * s * 0.2);

    core.save_checkpoint();
    let first =
        core.advance(&window(0, 1), &FieldSet::new().with(FORCE, force.iter().map(|f| 0.5 * f).collect())).expect("ok");
    core.restore_checkpoint();
    let second = core.advance(&window(0, 2), &FieldSet::new().with(FORCE, force.clone())).expect("ok");
    let (u1, u2) = (first.require(DISPLACEMENT).expect("u"), second.require(DISPLACEMENT).expect("u"));
    for (a, b) in u1.chunks(2).zip(u2.chunks(2)) {
        // Linear: half the load, half the displacement (to round-off, 1e-12).
        assert!((2.0 * a[1] - b[1]).abs() < 1e-12 * b[1].abs());
        assert!(((b[1] + s * 0.02 / m_oed) / (s * 0.02 / m_oed)).abs() < 1e-8, "uy {}", b[1]);
    }
    let metrics = core.accept_window(&window(0, 2)).expect("accepted");
    let get = |m: &[(String, f64)], k: &str| m.iter().find(|(n, _)| n == k).map(|(_, v)| *v).expect(k);
    assert!((get(&metrics, "core_max_interface_displacement_m") - s * 0.02 / m_oed).abs() < 1e-8 * s * 0.02 / m_oed);
    assert!((get(&metrics, "core_interface_force_y_n") + s * 0.2).abs() < 1e-6);

    // A restore after acceptance goes back to the accepted state, not to zero.
    core.save_checkpoint();
    core.advance(&window(1, 1), &FieldSet::new().with(FORCE, vec![0.0; force.len()])).expect("ok");
    core.restore_checkpoint();
    core.advance(&window(1, 2), &FieldSet::new().with(FORCE, force)).expect("ok");
    core.accept_window(&window(1, 2)).expect("accepted");
    let summary = core.finish().expect("finished");
    assert!(get(&summary, "core_max_interface_displacement_m") > 0.0);
    // Confined strip: compliance h / M_oed exactly (1e-8 relative).
    let c = get(&summary, "core_pressure_compliance_m_per_pa");
    assert!((c - 0.02 / m_oed).abs() < 1e-8 * c, "compliance {c:e}");
    // Output interval 0.5 s: windows end at 0.25 (the first output) and 0.5; finish adds nothing new.
    let pvd = std::fs::read_to_string(out.join("vtk/core.pvd")).expect("pvd written");
    assert_eq!(pvd.matches("<DataSet").count(), 2, "{pvd}");
    let vtu = std::fs::read_to_string(out.join("vtk/core_0001.vtu")).expect("vtu written");
    for name in ["displacement", "stress", "strain"] {
        assert!(vtu.contains(&format!("Name=\"{name}\"")), "missing {name}");
    }
}

#[test]
fn wrong_force_length_is_a_protocol_error() {
    let dir = scratch("participant-bad");
    let mut core = CoreParticipant::from_scene(&scene(&dir, CORE), "core", &dir.join("run")).expect("builds");
    let err = core.advance(&window(0, 1), &FieldSet::new().with(FORCE, vec![0.0; 3])).expect_err("bad length");
    assert!(err.to_string().contains("expected 42"), "{err}");
}

/// 3D: the interface is the top face with each 8-node face split into 6 triangles.
#[test]
fn three_d_interface_mesh() {
    let dir = scratch("participant-3d");
    let core = "geometry = { length = 0.1, height = 0.02, width = 0.04 }\n\
                material = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
                mesh = { nx = 3, ny = 2, nz = 2, element = \"hex20\" }";
    let p = CoreParticipant::from_scene(&scene(&dir, core), "core", &dir.join("run")).expect("builds");
    let mesh = &p.interface().meshes[0];
    // (2nx+1)(2nz+1) - nx nz nodes on a serendipity face grid.
    assert_eq!(mesh.vertex_count(), 7 * 5 - 6);
    assert_eq!(mesh.elements.len(), 6 * 6);
    mesh.validate().expect("valid");
    // The triangles tile the top face: their areas add up to length x width (round-off).
    let Elements::Triangles(tris) = &mesh.elements else { panic!("expected triangles") };
    let area: f64 = tris
        .iter()
        .map(|t| {
            let p = |k: usize| mesh.vertex(t[k] as usize).to_vec();
            let (a, b, c) = (p(0), p(1), p(2));
            let (u, v) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
            let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
        })
        .sum();
    assert!((area - 0.1 * 0.04).abs() < 1e-12, "area {area}");
}

/// The condensed interface compliance gives the same interface displacements as the sparse
/// substitution (round-off: 1e-10 of the maximum), including prescribed-displacement offsets.
#[test]
fn interface_compliance_equals_direct_solve() {
    let mut s = common::solver(
        "geometry = { length = 0.2, height = 0.02 }\nmaterial = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
         mesh = { nx = 12, ny = 3 }\nsupports = { bottom = { displacement = [0.0, 1.0e-4] }, left = \"roller\", right = \"roller\" }",
    );
    let c = s.interface_compliance(core_solver::participant::COMPLIANCE_MAX_DOFS).expect("linear, small interface");
    let n = s.model.interface.nodes.len();
    let f: Vec<f64> = (0..n).flat_map(|i| [30.0 * (i as f64).sin(), -100.0 - i as f64]).collect();
    let direct = s.solve(&s.interface_forces_to_full(&f)).expect("linear");
    let direct = s.interface_values(&direct);
    let condensed = c.apply(&f);
    let max = direct.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for (a, b) in direct.iter().zip(&condensed) {
        assert!((a - b).abs() < 1e-10 * max, "{a:e} vs {b:e}");
    }
}

/// With `interface_load = "pressure"` the condensed compliance takes the pressure per vertex (a
/// column per vertex): the same interface displacements as the sparse substitution of the
/// solver's consistent forces of that pressure (round-off: 1e-10 of the maximum), with
/// prescribed-displacement offsets, on a graded quad8 mesh.
#[test]
fn pressure_compliance_equals_direct_solve() {
    let mut s = common::solver(
        "geometry = { length = 0.2, height = 0.02 }\nmaterial = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
         mesh = { nx = 12, ny = 3, element = \"quad8\", grading = 2.0 }\ninterface_load = \"pressure\"\n\
         supports = { bottom = { displacement = [0.0, 1.0e-4] }, left = \"roller\", right = \"roller\" }",
    );
    let c = s.interface_compliance(core_solver::participant::COMPLIANCE_MAX_DOFS).expect("linear, small interface");
    let nodes = s.model.interface.nodes.clone();
    let p: Vec<f64> = nodes.iter().map(|&n| 1.0e5 * (1.0 + 3.0 * s.model.mesh.coords[n][0]).powi(2)).collect();
    let direct = s.solve(&s.vertex_pressure_forces(&p)).expect("linear");
    let direct = s.interface_values(&direct);
    let condensed = c.apply(&p);
    assert_eq!(condensed.len(), 2 * nodes.len());
    let max = direct.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for (a, b) in direct.iter().zip(&condensed) {
        assert!((a - b).abs() < 1e-10 * max, "{a:e} vs {b:e}");
    }
}

/// The neo-Hookean core through the trait: Newton per advance, metrics report its iterations.
#[test]
fn neo_hookean_participant_advances() {
    let dir = scratch("participant-neo");
    let core = CORE.replace("kind = \"linear\"", "kind = \"neo-hookean\"");
    let mut p = CoreParticipant::from_scene(&scene(&dir, &core), "core", &dir.join("run")).expect("builds");
    let coords = p.interface().meshes[0].coords.clone();
    let force = uniform_forces(&coords, 1.0e6, 0.2, 10);
    p.save_checkpoint();
    let u = p.advance(&window(0, 1), &FieldSet::new().with(FORCE, force)).expect("converges");
    let uy = u.require(DISPLACEMENT).expect("u")[1];
    let metrics = p.accept_window(&window(0, 1)).expect("ok");
    assert!(metrics.iter().any(|(k, v)| k == "core_newton_iterations" && *v >= 2.0), "{metrics:?}");
    // Stiffer than linear in compression (the volumetric term grows as J -> 0): |u| < s h / M_oed.
    let linear = 1.0e6 * 0.02 / (1.0e7 * 0.7 / (1.3 * 0.4));
    assert!(uy < 0.0 && uy.abs() < linear, "uy {uy:e} vs linear {linear:e}");
}

/// Relative mesh files are found relative to the coupler's `--base-dir` (the scene the coupler
/// passes is a resolved copy in the run folder).
#[test]
fn mesh_file_relative_to_base_dir() {
    let original = scratch("base-dir-original");
    let boxed = common::solver(CORE);
    std::fs::write(
        original.join("part.inp"),
        core_solver::calculix::deck(&boxed.model, &[], core_solver::calculix::DeckMaterial::Linear),
    )
    .expect("write deck");
    let copy = scratch("base-dir-copy");
    let scene_path =
        scene(&copy, "material = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\nmesh = { file = \"part.inp\" }");
    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        args: protocol::cli::ParticipantArgs,
    }
    let cli = <Cli as clap::Parser>::parse_from([
        "core-solver".to_string(),
        "--scene".into(),
        scene_path.display().to_string(),
        "--name".into(),
        "core".into(),
        "--run-id".into(),
        "test".into(),
        "--out".into(),
        copy.join("run").display().to_string(),
        "--base-dir".into(),
        original.display().to_string(),
    ]);
    let p = CoreParticipant::from_args(&cli.args).expect("finds part.inp in the base dir");
    assert_eq!(p.solver().model.mesh.node_count(), boxed.model.mesh.node_count());
    let err = CoreParticipant::from_scene(&scene_path, "core", &copy.join("run")).expect_err("not next to the copy");
    assert!(err.to_string().contains("mesh.file"), "{err}");
}

/// The demonstrator core (tet10, cases/sandwich-3d/core.msh) as a participant reading a
/// pressure per interface vertex: the interface is its physical group "interface" (top and
/// chamfers), each 6-node face split into 4 triangles whose areas add up to the surface's
/// (0.14 x 0.09 top, chamfers 0.01 sqrt 2 wide along 0.1 and 0.15, mitred at the corner:
/// round-off 1e-12), and a received radial pressure gives the displacements of the solver's
/// own consistent loads of that pressure (1e-10 of the maximum: the dense compliance against
/// a sparse substitution).
#[test]
fn tet10_participant_reads_pressure_per_vertex() {
    let dir = scratch("participant-tet10");
    let mesh = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich-3d/core.msh");
    let core = format!(
        "material = {{ kind = \"linear\", e = 1.0e7, nu = 0.3 }}\nmesh = {{ file = \"{}\" }}\n\
         supports = {{ bottom = {{ normal = [0, 0, 1] }}, symmetry-x = \"symmetry\", symmetry-y = \"symmetry\" }}\n\
         interface = \"interface\"\ninterface_load = \"pressure\"",
        mesh.display()
    );
    let mut p = CoreParticipant::from_scene(&scene(&dir, &core), "core", &dir.join("run")).expect("builds");
    let spec = p.interface();
    assert_eq!((spec.reads[0].name.as_str(), spec.reads[0].components), (core_solver::participant::PRESSURE, 1));
    let imesh = &spec.meshes[0];
    imesh.validate().expect("valid");
    let faces = p.solver().model.interface.faces.len();
    let Elements::Triangles(tris) = &imesh.elements else { panic!("expected triangles") };
    assert_eq!(tris.len(), 4 * faces);
    let area: f64 = tris
        .iter()
        .map(|t| {
            let q = |k: usize| imesh.vertex(t[k] as usize).to_vec();
            let (a, b, c) = (q(0), q(1), q(2));
            let (u, v) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
            let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
        })
        .sum();
    // Chamfer strips: trapezoids of slant width c sqrt 2 between lengths L and L - c.
    let c = 0.01_f64;
    let expected = 0.14 * 0.09 + c * 2f64.sqrt() * ((0.1 + 0.09) / 2.0 + (0.15 + 0.14) / 2.0);
    assert!((area - expected).abs() < 1e-12, "area {area} vs {expected}");
    let radial = |x: [f64; 3]| 1.0e5 * (1.0 - 3.0 * (x[0] * x[0] + x[1] * x[1]));
    let pressure: Vec<f64> =
        p.solver().model.interface.nodes.iter().map(|&n| radial(p.solver().model.mesh.coords[n])).collect();
    let got = p
        .advance(&window(0, 1), &FieldSet::new().with(core_solver::participant::PRESSURE, pressure.clone()))
        .expect("advances");
    let got = got.get(DISPLACEMENT).expect("displacement").to_vec();
    let mut s = p.solver().clone();
    let forces = s.vertex_pressure_forces(&pressure);
    let u = s.solve(&forces).expect("solves");
    let want = s.interface_values(&u);
    let max = want.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-10 * max, "worst {worst:e} of max {max:e}");
    let err = p
        .advance(&window(0, 2), &FieldSet::new().with(core_solver::participant::PRESSURE, vec![0.0; 3]))
        .expect_err("bad length");
    assert!(err.to_string().contains("pressure") && err.to_string().contains("x 1"), "{err}");
}

/// The compliance the core announces for the Robin condition (protocol::Announced): with
/// rollers at its ends the block is in confined compression under a uniform pressure, so every
/// top vertex moves h / M_oed per pascal (DESIGN.md 5), which quad8 reproduces to round-off.
#[test]
fn the_announced_compliance_is_the_confined_one_at_every_vertex() {
    let dir = scratch("participant-compliance");
    let path = scene(&dir, CORE);
    let core = CoreParticipant::from_scene(&path, "core", &dir.join("run")).expect("builds");
    let announced = core.announced();
    assert_eq!(announced.len(), 1);
    let a = &announced[0];
    assert_eq!((a.name.as_str(), a.mesh.as_str()), (core_solver::compliance::INTERFACE_COMPLIANCE, INTERFACE_MESH));
    assert_eq!(a.values.len(), core.interface().meshes[0].vertex_count());
    let confined = 0.02 * 1.3 * 0.4 / (1.0e7 * 0.7);
    // round-off of a factorized solve at 1e-9 m/Pa: 1e-10 relative is far above it
    for (v, c) in a.values.iter().enumerate() {
        assert!((c - confined).abs() <= 1e-10 * confined, "vertex {v}: {c} m/Pa, confined {confined}");
    }
}

/// The interface metrics lie along the opening direction, against `press_direction`: a hex20
/// block pressed along -z on its `back` face (z = W), confined by rollers on every other side,
/// under a uniform pressure s compacts by s W / M_oed (exact in these elements), and its mean
/// interface displacement and total force are that and -s A along +z; with the default
/// direction (+y) the same run reports the y components, zero.
#[test]
fn interface_metrics_follow_the_press_direction() {
    use core_solver::participant::PRESSURE;
    let (length, height, width, s) = (0.1, 0.04, 0.02, 1.0e5);
    let m_oed = 1.0e7 * 0.7 / (1.3 * 0.4);
    let metrics_with = |press: &str| {
        let dir = scratch(&format!("press-{}", press.len()));
        let section = format!(
            "geometry = {{ length = {length}, height = {height}, width = {width} }}\n\
             material = {{ kind = \"linear\", e = 1.0e7, nu = 0.3 }}\n\
             mesh = {{ nx = 3, ny = 2, nz = 2, element = \"hex20\" }}\n\
             supports = {{ front = \"symmetry\", left = \"roller\", right = \"roller\", bottom = \"roller\", top = \"roller\" }}\n\
             interface = \"back\"\n\
             interface_load = \"pressure\"\n{press}"
        );
        let path = scene(&dir, &section);
        let mut core = CoreParticipant::from_scene(&path, "core", &dir.join("run")).expect("builds");
        let vertices = core.interface().meshes[0].vertex_count();
        core.advance(&window(0, 1), &FieldSet::new().with(PRESSURE, vec![s; vertices])).expect("ok");
        let m = core.accept_window(&window(0, 1)).expect("accepted");
        let get = |k: &str| m.iter().find(|(n, _)| n == k).map(|(_, v)| *v).expect(k);
        (get("core_mean_interface_displacement_y_m"), get("core_interface_force_y_n"))
    };
    let (u, f) = metrics_with("press_direction = [0, 0, -1]");
    let (u_exact, f_exact) = (-s * width / m_oed, -s * length * height);
    assert!((u - u_exact).abs() < 1e-8 * u_exact.abs(), "mean displacement {u:e}, expected {u_exact:e}");
    assert!((f - f_exact).abs() < 1e-9 * f_exact.abs(), "force {f:e}, expected {f_exact:e}");
    let (u_y, f_y) = metrics_with("");
    assert!(u_y.abs() < 1e-10 * u_exact.abs() && f_y.abs() < 1e-9 * f_exact.abs(), "y components {u_y:e}, {f_y:e}");
}
