//! The coupler's mappings between the demonstrator's 3D interfaces (issue 14): the core's top
//! and chamfers as tet10 faces (cases/sandwich-3d/core.msh, each 6-node triangle split in four
//! linear ones) and the preform's base surface in coarser first-order quads meshed on its own
//! (cases/sandwich-3d/preform.msh): triangles against quads, non-matching, with a 45-degree
//! kink along the chamfers, by nearest-projection. Measured (2026-12-17): 2342 core and 368
//! preform vertices, all projected, largest distance 7.2e-17 m; linear fields off by 6.7e-16 at
//! most; the total force off by 1.2e-15 of its scale.

use std::path::{Path, PathBuf};

use coupler::mapping::{build_mapping, Constraint, Mapping, MappingMethod};
use protocol::{Elements, InterfaceMesh, Participant};

fn case(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich-3d").join(file)
}

/// The core's interface mesh as core-solver announces it.
fn core_interface() -> InterfaceMesh {
    let dir = std::env::temp_dir().join(format!("rtm-mapping-3d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let scene = dir.join("core.toml");
    let text = format!(
        "[participants.core]\nprogram = \"core-solver\"\nmaterial = {{ kind = \"linear\", e = 1.0e7, nu = 0.3 }}\n\
         mesh = {{ file = \"{}\" }}\nsupports = {{ bottom = {{ normal = [0, 0, 1] }}, symmetry-x = \"symmetry\", \
         symmetry-y = \"symmetry\" }}\ninterface = \"interface\"\ninterface_load = \"pressure\"\n",
        case("core.msh").display()
    );
    std::fs::write(&scene, text).expect("scene");
    let core = core_solver::CoreParticipant::from_scene(&scene, "core", &dir.join("run")).expect("core builds");
    let _ = std::fs::remove_dir_all(&dir);
    core.interface().meshes.remove(0)
}

/// The preform's base surface as the flow side's interface mesh (its quads).
fn preform_interface() -> InterfaceMesh {
    let surface = flow_solver::surface::read_surface(&case("preform.msh")).expect("preform surface");
    assert!(surface.elements.iter().all(|e| e.len() == 4), "preform.msh is meshed in quads");
    InterfaceMesh {
        name: "flow-interface".into(),
        dim: 3,
        coords: surface.nodes.iter().flat_map(|n| n.iter().copied()).collect(),
        elements: Elements::Quads(surface.elements.iter().map(|e| [0, 1, 2, 3].map(|k| e[k] as u32)).collect()),
    }
}

fn linear(x: &[f64]) -> f64 {
    1.0 + 2.0 * x[0] - 3.0 * x[1] + 5.0 * x[2]
}

fn map(m: &Mapping, input: &[f64], components: usize, to: &InterfaceMesh) -> Vec<f64> {
    let mut out = vec![0.0; to.vertex_count() * components];
    m.apply(input, components, &mut out).expect("mapping applies");
    out
}

#[test]
fn consistent_keeps_linear_fields_and_conservative_keeps_the_total_force() {
    let (core, flow) = (core_interface(), preform_interface());
    assert!(matches!(core.elements, Elements::Triangles(_)), "the core's tet10 faces as triangles");
    for (from, to) in [(&core, &flow), (&flow, &core)] {
        let m = build_mapping(MappingMethod::NearestProjection, Constraint::Consistent, from, to).expect("builds");
        let stats = *m.stats();
        eprintln!("{} -> {}: {stats}", from.name, to.name);
        // Both meshes lie on the same three planes: every vertex projects onto the other's
        // surface at a round-off distance (coordinates ~0.1 m: 1e-15 m bounds it), none falls back.
        assert_eq!(stats.fallback_vertices(), 0, "{stats}");
        assert!(stats.max_distance < 1e-15, "{stats}");
        let field: Vec<f64> = (0..from.vertex_count()).map(|v| linear(from.vertex(v))).collect();
        let mapped = map(&m, &field, 1, to);
        // A linear field on planar triangles is interpolated exactly: round-off of values ~1
        // (1e-12, as the issue asks).
        let worst = (0..to.vertex_count()).map(|v| (mapped[v] - linear(to.vertex(v))).abs()).fold(0.0, f64::max);
        eprintln!("{} -> {}: linear field off by {worst:e} at most", from.name, to.name);
        assert!(worst <= 1e-12, "{} -> {}: linear field off by {worst}", from.name, to.name);
    }
    // Forces from the flow side, spread over the 3 components, onto the core: the totals stay.
    let m = build_mapping(MappingMethod::NearestProjection, Constraint::Conservative, &flow, &core).expect("builds");
    let forces: Vec<f64> = (0..flow.vertex_count() * 3).map(|k| ((k * 7919) % 97) as f64 - 40.0).collect();
    let mapped = map(&m, &forces, 3, &core);
    for c in 0..3 {
        let total_in: f64 = forces.iter().skip(c).step_by(3).sum();
        let total_out: f64 = mapped.iter().skip(c).step_by(3).sum();
        let scale: f64 = forces.iter().skip(c).step_by(3).map(|f| f.abs()).sum();
        eprintln!("component {c}: total {total_in} -> {total_out}");
        // columns sum to 1: the totals agree to the round-off of the sums (1e-12 of their scale)
        assert!((total_in - total_out).abs() <= 1e-12 * scale, "component {c}: {total_in} -> {total_out}");
    }
}
