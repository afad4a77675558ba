//! The stub participant driven in-process through the `Participant` trait.

use std::path::{Path, PathBuf};

use protocol::config::ConfigError;
use protocol::{Elements, FieldSet, Participant, TimeWindow};
use system_tests::stub::mesh::tributary_measures;
use system_tests::stub::{replay_header, StubParticipant};

fn window(index: u64, start: f64, size: f64) -> TimeWindow {
    TimeWindow { index, start, size, iteration: 1 }
}

/// A fresh folder for one test's scene and data files.
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stub-test-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn stub_from(dir: &Path, table: &str) -> Result<StubParticipant, ConfigError> {
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, format!("[participants.s]\nprogram = \"stub\"\n{table}")).expect("write scene");
    StubParticipant::from_scene(&scene, "s", dir)
}

fn write(stub: &mut StubParticipant, w: &TimeWindow, read: FieldSet) -> Vec<f64> {
    stub.advance(w, &read).expect("advance").fields.remove(0).values
}

/// Uniform pressure p on every edge of a uniform line: the consistent nodal force is
/// -p * (tributary length) in y (half an edge at the ends, a whole edge inside), so the bed's
/// displacement is -compliance * p at every vertex, ends included (exact up to rounding: 1e-12
/// relative).
#[test]
fn spring_bed_under_uniform_pressure_settles_uniformly() {
    let dir = scratch("spring");
    let (compliance, p, n) = (0.02 / 5e6, 2.5e5, 101);
    let mut stub = stub_from(
        &dir,
        &format!(
            "mesh = {{ kind = \"line\", start = [0.0, 0.02], end = [0.2, 0.02], vertices = {n} }}\n\
             read = [{{ name = \"force\", components = 2 }}]\n\
             write = [{{ name = \"displacement\", components = 2 }}]\n\
             model = {{ kind = \"spring-bed\", compliance = {compliance:e} }}\n"
        ),
    )
    .expect("valid stub");
    let h = 0.2 / (n - 1) as f64;
    let force: Vec<f64> = (0..n)
        .flat_map(|i| {
            let tributary = if i == 0 || i == n - 1 { h / 2.0 } else { h };
            [0.0, -p * tributary]
        })
        .collect();
    let d = write(&mut stub, &window(0, 0.0, 0.01), FieldSet::new().with("force", force));
    let expected = -compliance * p;
    for i in 0..n {
        assert!(d[2 * i].abs() < 1e-12 * expected.abs(), "x at vertex {i}: {}", d[2 * i]);
        assert!(
            (d[2 * i + 1] - expected).abs() < 1e-12 * expected.abs(),
            "y at vertex {i}: {} vs {expected}",
            d[2 * i + 1]
        );
    }
}

/// A box face of 0.2 x 0.1 m in 4 x 3 quads: the tributary areas add up to the face area, and
/// an interior vertex carries one cell, an edge vertex half, a corner a quarter (exact: 1e-15).
#[test]
fn box_face_tributary_areas_partition_the_face() {
    let dir = scratch("box");
    let stub = stub_from(
        &dir,
        "mesh = { kind = \"box-face\", min = [0.0, 0.0, 0.0], max = [0.2, 0.02, 0.1], face = \"+y\", cells = [4, 3] }\n\
         write = [{ name = \"displacement\", components = 3 }]\n\
         model = { kind = \"prescribed\", values = [0.0, -1e-3, 0.0] }\n",
    )
    .expect("valid stub");
    let mesh = stub.mesh();
    assert_eq!(mesh.vertex_count(), 5 * 4);
    assert!(matches!(&mesh.elements, Elements::Quads(q) if q.len() == 12));
    assert!((0..mesh.vertex_count()).all(|v| mesh.vertex(v)[1] == 0.02), "the face lies at y = max y");
    let a = tributary_measures(mesh).expect("quads have areas");
    let cell = 0.05 * (0.1 / 3.0);
    assert!((a.iter().sum::<f64>() - 0.02).abs() < 1e-15);
    assert!((a[0] - cell / 4.0).abs() < 1e-15, "corner {}", a[0]);
    assert!((a[1] - cell / 2.0).abs() < 1e-15, "edge {}", a[1]);
    assert!((a[6] - cell).abs() < 1e-15, "interior {}", a[6]);
}

/// The 3D bed: uniform pressure p on a box face (4 x 3 quads), nodal force -p * (tributary
/// area) in y, gives the displacement -compliance * p in y at every vertex (1e-12 relative).
#[test]
fn spring_bed_on_a_box_face_under_uniform_pressure() {
    let dir = scratch("box-bed");
    let (compliance, p) = (4e-9, 3e5);
    let mut stub = stub_from(
        &dir,
        &format!(
            "mesh = {{ kind = \"box-face\", min = [0.0, 0.0, 0.0], max = [0.2, 0.02, 0.1], face = \"+y\", cells = [4, 3] }}\n\
             read = [{{ name = \"force\", components = 3 }}]\n\
             write = [{{ name = \"displacement\", components = 3 }}]\n\
             model = {{ kind = \"spring-bed\", compliance = {compliance:e} }}\n"
        ),
    )
    .expect("valid stub");
    let cell = 0.05 * (0.1 / 3.0);
    let (n1, n2) = (4, 3);
    let force: Vec<f64> = (0..=n2)
        .flat_map(|j| (0..=n1).map(move |i| (i, j)))
        .flat_map(|(i, j)| {
            let share = |k: usize, n: usize| if k == 0 || k == n { 0.5 } else { 1.0 };
            [0.0, -p * cell * share(i, n1) * share(j, n2), 0.0]
        })
        .collect();
    let d = write(&mut stub, &window(0, 0.0, 0.01), FieldSet::new().with("force", force));
    let expected = -compliance * p;
    for v in 0..20 {
        assert!(d[3 * v].abs() < 1e-12 * expected.abs() && d[3 * v + 2].abs() < 1e-12 * expected.abs());
        assert!((d[3 * v + 1] - expected).abs() < 1e-12 * expected.abs(), "vertex {v}: {}", d[3 * v + 1]);
    }
}

/// A bed that reads the pressure gives way against its mesh's outward normal by compliance *
/// p at each vertex, whatever the pressure's variation (it is a traction, not a force to
/// divide by areas): a 2D line from left to right faces +y, the same line from right to left
/// -y, box faces their axis. Exact: the one product per value (1e-15 relative).
#[test]
fn spring_bed_reading_a_pressure_gives_way_against_the_outward_normal() {
    let dir = scratch("pressure-bed");
    let compliance = 4e-9;
    let bed = |mesh: &str, components: usize| {
        stub_from(
            &dir,
            &format!(
                "mesh = {mesh}
read = [{{ name = \"pressure\" }}]
\
                 write = [{{ name = \"displacement\", components = {components} }}]
\
                 model = {{ kind = \"spring-bed\", compliance = {compliance:e} }}
"
            ),
        )
        .unwrap_or_else(|e| panic!("{mesh}: {e}"))
    };
    let cases = [
        ("{ kind = \"line\", start = [0.0, 0.02], end = [0.2, 0.02], vertices = 11 }", 2, [0.0, 1.0, 0.0]),
        ("{ kind = \"line\", start = [0.2, 0.02], end = [0.0, 0.02], vertices = 11 }", 2, [0.0, -1.0, 0.0]),
        (
            "{ kind = \"box-face\", min = [0.0, 0.0, 0.0], max = [0.2, 0.02, 0.1], face = \"+y\", cells = [4, 3] }",
            3,
            [0.0, 1.0, 0.0],
        ),
        (
            "{ kind = \"box-face\", min = [0.0, 0.0, 0.0], max = [0.2, 0.02, 0.1], face = \"-x\", cells = [4, 3] }",
            3,
            [-1.0, 0.0, 0.0],
        ),
        (
            "{ kind = \"box-face\", min = [0.0, 0.0, 0.0], max = [0.2, 0.02, 0.1], face = \"+z\", cells = [4, 3] }",
            3,
            [0.0, 0.0, 1.0],
        ),
    ];
    for (mesh, c, normal) in cases {
        let mut stub = bed(mesh, c);
        let n = stub.mesh().vertex_count();
        let pressure: Vec<f64> = (0..n).map(|v| 1.0e5 * (1.0 + v as f64)).collect();
        let d = write(&mut stub, &window(0, 0.0, 0.01), FieldSet::new().with("pressure", pressure.clone()));
        assert_eq!(d.len(), n * c, "{mesh}");
        for v in 0..n {
            for k in 0..c {
                let expected = -compliance * pressure[v] * normal[k];
                assert!(
                    (d[v * c + k] - expected).abs() <= 1e-15 * compliance * pressure[v],
                    "{mesh}: vertex {v}, {k}: {}",
                    d[v * c + k]
                );
            }
        }
    }
    // A mesh without one normal cannot read a pressure: the key and what is allowed.
    for mesh in [
        "{ kind = \"points\", coords = [[0.0, 0.0], [1.0, 0.0]] }",
        "{ kind = \"line\", start = [0.0, 0.0, 0.0], end = [1.0, 0.0, 0.0], vertices = 3 }",
    ] {
        let c = if mesh.contains("0.0, 0.0, 0.0") { 3 } else { 2 };
        let table = format!(
            "mesh = {mesh}
read = [{{ name = \"pressure\" }}]
write = [{{ name = \"d\", components = {c} }}]
\
             model = {{ kind = \"spring-bed\", compliance = 1e-9 }}
"
        );
        let e = stub_from(&dir, &table).err().unwrap_or_else(|| panic!("{mesh} accepted")).to_string();
        assert!(e.contains("participants.s.mesh.kind") && e.contains("box-face"), "{mesh}: {e}");
    }
}

#[test]
fn prescribed_expression_and_values() {
    let dir = scratch("prescribed");
    let mut stub = stub_from(
        &dir,
        "mesh = { kind = \"points\", coords = [[0.0, 1.0], [2.0, 3.0]] }\n\
         read = [{ name = \"force\", components = 2 }]\n\
         write = [{ name = \"displacement\", components = 2 }]\n\
         model = { kind = \"prescribed\", expression = [\"sin(t) * x\", \"y - 2 * t\"] }\n",
    )
    .expect("valid stub");
    let w = window(3, 0.3, 0.1);
    let t = w.end();
    let d = write(&mut stub, &w, FieldSet::new());
    let expected = [t.sin() * 0.0, 1.0 - 2.0 * t, t.sin() * 2.0, 3.0 - 2.0 * t];
    for (got, want) in d.iter().zip(expected) {
        assert!((got - want).abs() < 1e-15, "{got} vs {want}");
    }
}

/// Two `function` stubs, y = cos(u) + 0.1 x and x = y, iterated as a fixed point: at x = 0 the
/// root is the Dottie number 0.739085133215160641655 (the solution of u = cos u); elsewhere
/// the root u* of u = cos(u) + 0.1 x satisfies its own equation to 1e-12.
#[test]
fn two_function_stubs_find_the_fixed_point() {
    let dir = scratch("function");
    let mesh = "mesh = { kind = \"points\", coords = [[0.0, 0.0], [1.0, 0.0], [2.5, 0.0]] }\n";
    let mut f = stub_from(
        &dir,
        &format!("{mesh}read = [{{ name = \"x\" }}]\nwrite = [{{ name = \"y\" }}]\nmodel = {{ kind = \"function\", expression = \"cos(u) + 0.1 * x\" }}\n"),
    )
    .expect("valid f");
    let mut g = stub_from(&dir, &format!("{mesh}read = [{{ name = \"y\" }}]\nwrite = [{{ name = \"x\" }}]\nmodel = {{ kind = \"function\", expression = \"u\" }}\n"))
        .expect("valid g");
    let w = window(0, 0.0, 1.0);
    let mut x = vec![0.0; 3];
    for _ in 0..200 {
        let y = write(&mut f, &w, FieldSet::new().with("x", x.clone()));
        x = write(&mut g, &w, FieldSet::new().with("y", y));
    }
    assert!((x[0] - 0.739_085_133_215_160_6).abs() < 1e-12, "{}", x[0]);
    for (u, xc) in x.iter().zip([0.0, 1.0, 2.5]) {
        assert!((u - (u.cos() + 0.1 * xc)).abs() < 1e-12, "root at x = {xc}: {u}");
    }
}

#[test]
fn replay_interpolates_linearly_at_the_window_end() {
    let dir = scratch("replay");
    let header = replay_header("pressure", 2, 1).join(",");
    assert_eq!(header, "time_s,pressure_0,pressure_1");
    std::fs::write(dir.join("p.csv"), format!("{header}\n0.0, 0.0, 10.0\n1.0, 2.0, 30.0\n3.0, 6.0, 30.0\n"))
        .expect("csv");
    let table = "mesh = { kind = \"line\", start = [0.0, 0.0], end = [1.0, 0.0], vertices = 2 }\n\
                 read = [{ name = \"displacement\", components = 2 }]\n\
                 write = [{ name = \"pressure\" }]\n\
                 model = { kind = \"replay\", file = \"p.csv\" }\n";
    let mut stub = stub_from(&dir, table).expect("valid stub");
    // Exact linear interpolation between rows (1e-14 for rounding of the window end).
    for (start, size, want) in [(0.0, 0.25, [0.5, 15.0]), (1.0, 1.0, [4.0, 30.0]), (2.5, 0.5, [6.0, 30.0])] {
        let got = write(&mut stub, &window(0, start, size), FieldSet::new());
        assert!(got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-14), "t = {}: {got:?}", start + size);
    }
    let err = stub.advance(&window(9, 3.0, 0.5), &FieldSet::new()).expect_err("beyond the table");
    assert!(err.to_string().contains("window 9") && err.to_string().contains("p.csv"), "{err}");

    std::fs::write(dir.join("p.csv"), format!("{header}\n0.0, 0.0, 10.0\n1.0, 2.0, ten\n")).expect("csv");
    let msg = stub_from(&dir, table).err().expect("bad number").to_string();
    assert!(
        msg.contains("p.csv") && msg.contains("line 3") && msg.contains("column 3") && msg.contains("'ten'"),
        "{msg}"
    );
    std::fs::write(dir.join("p.csv"), "time_s,pressure_0,p1\n0.0, 0.0, 10.0\n").expect("csv");
    let msg = stub_from(&dir, table).err().expect("bad header").to_string();
    assert!(msg.contains("line 1") && msg.contains("column 3") && msg.contains("pressure_1"), "{msg}");
    std::fs::write(dir.join("p.csv"), format!("{header}\n1.0, 0.0, 10.0\n0.5, 2.0, 3.0\n")).expect("csv");
    let msg = stub_from(&dir, table).err().expect("time goes back").to_string();
    assert!(msg.contains("line 3") && msg.contains("column 1"), "{msg}");
}

#[test]
fn bad_config_errors_name_the_key() {
    let dir = scratch("bad");
    let line = "mesh = { kind = \"line\", start = [0.0, 0.0], end = [1.0, 0.0], vertices = 3 }\n";
    let cases = [
        (format!("{line}write = [{{ name = \"d\" }}]\nmodel = {{ kind = \"springy\" }}\n"), "participants.s.model"),
        (format!("{line}write = [{{ name = \"d\" }}]\nmodel = {{ kind = \"prescribed\", values = [1.0, 2.0] }}\n"), "participants.s.model.values"),
        (format!("{line}write = [{{ name = \"d\" }}]\nmodel = {{ kind = \"prescribed\", expression = \"q * 2\" }}\n"), "participants.s.model.expression"),
        (format!("{line}write = [{{ name = \"d\" }}]\nmodel = {{ kind = \"function\", expression = \"u\" }}\n"), "participants.s.read"),
        (format!("{line}read = [{{ name = \"f\" }}]\nwrite = [{{ name = \"d\" }}]\nmodel = {{ kind = \"spring-bed\", compliance = -1.0 }}\n"), "participants.s.model.compliance"),
        (
            "mesh = { kind = \"points\", coords = [[0.0, 0.0]] }\nread = [{ name = \"f\" }]\nwrite = [{ name = \"d\" }]\nmodel = { kind = \"spring-bed\", compliance = 1e-9 }\n".to_string(),
            "participants.s.mesh.kind",
        ),
        (format!("{line}write = [{{ name = \"d\", components = 3 }}]\nmodel = {{ kind = \"prescribed\", values = [1.0, 2.0, 3.0] }}\n"), "participants.s.write[0].components"),
        ("mesh = { kind = \"line\", start = [0.0, 0.0], end = [1.0, 0.0], vertices = 1 }\nwrite = [{ name = \"d\" }]\nmodel = { kind = \"prescribed\", values = [1.0] }\n".to_string(), "participants.s.mesh.vertices"),
        ("mesh = { kind = \"line\", start = [0.0, 0.0], end = [1.0, 0.0], count = 3 }\nwrite = [{ name = \"d\" }]\nmodel = { kind = \"prescribed\", values = [1.0] }\n".to_string(), "participants.s.mesh"),
        (format!("{line}write = [{{ name = \"d\" }}]\nmodel = {{ kind = \"prescribed\", values = [1.0] }}\nfaults = {{ exit_code = 4 }}\n"), "participants.s.faults.exit_code"),
        (format!("{line}write = [{{ name = \"d\" }}]\nmodel = {{ kind = \"replay\", file = \"missing.csv\" }}\n"), "participants.s.model.file"),
    ];
    for (table, key) in cases {
        let msg = stub_from(&dir, &table).err().unwrap_or_else(|| panic!("accepted:\n{table}")).to_string();
        assert!(msg.contains(&format!("'{key}")), "expected key {key} in: {msg}");
        assert!(msg.contains("scene.toml"), "expected the file in: {msg}");
    }
}

#[test]
fn injected_error_and_nan_faults() {
    let dir = scratch("faults");
    let mut stub = stub_from(
        &dir,
        "mesh = { kind = \"points\", coords = [[0.0, 0.0], [1.0, 0.0]] }\n\
         write = [{ name = \"d\" }]\n\
         model = { kind = \"prescribed\", values = [1.0] }\n\
         faults = { nan_at_window = 1, error_at_window = 2 }\n",
    )
    .expect("valid stub");
    assert_eq!(write(&mut stub, &window(0, 0.0, 0.1), FieldSet::new()), vec![1.0, 1.0]);
    let d = write(&mut stub, &window(1, 0.1, 0.1), FieldSet::new());
    assert!(d[0].is_nan() && d[1] == 1.0, "{d:?}");
    let err = stub.advance(&window(2, 0.2, 0.1), &FieldSet::new()).expect_err("error fault");
    assert!(err.to_string().contains("window 2"), "{err}");
}
