//! precice-config.xml read into the coupler's scene: the tube's configuration gives exactly the
//! coupling of the TOML tube case, and what cannot be honoured names its tag and line.

use std::path::{Path, PathBuf};

use coupler::precice_config::{import, parse::parse_text, PreciceConfigError};
use coupler::scene::{Scene, Start};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace").to_path_buf()
}

#[test]
fn the_tube_configuration_is_the_toml_tube_case() {
    let xml = workspace().join("cases/elastic-tube-1d/precice/precice-config.xml");
    let table = import(&xml).expect("the tube configuration imports");
    let imported = Scene::from_table(&xml, table).expect("a valid scene");
    let toml = Scene::load(&workspace().join("cases/elastic-tube-1d/iqn-ils.toml"), &[]).expect("the TOML case");
    // same scheme, window, iterations, measures, IQN-ILS settings, exchanges and mappings
    assert_eq!(imported.coupling, toml.coupling);
    assert_eq!(imported.run.end_time, toml.run.end_time);
    assert!(imported.participants.values().all(|p| p.start == Start::User));
}

fn error_of(text: &str) -> PreciceConfigError {
    let config = parse_text(Path::new("test.xml"), text);
    match config {
        Err(e) => e,
        Ok(c) => coupler::precice_config::to_scene::scene_table(&c).expect_err("an error"),
    }
}

#[test]
fn errors_name_the_line() {
    let xml =
        std::fs::read_to_string(workspace().join("cases/elastic-tube-1d/precice/precice-config.xml")).expect("read");
    let line_of =
        |text: &str, needle: &str| 1 + text[..text.find(needle).expect("needle")].matches('\n').count() as u32;
    let export = xml.replace(
        "<provide-mesh name=\"solid-nodes\" />",
        "<provide-mesh name=\"solid-nodes\" />\n    <export:vtk directory=\"out\" />",
    );
    let e = error_of(&export);
    assert_eq!(e.line(), line_of(&export, "<export:vtk"), "{e}");
    assert!(e.to_string().contains("<export:vtk> is not supported"), "{e}");
    let bad_limit = xml.replace("limit=\"1e-3\"", "limit=\"small\"");
    let e = error_of(&bad_limit);
    assert_eq!(e.line(), line_of(&bad_limit, "<filter"), "{e}");
    assert!(e.to_string().contains("limit=\"small\": a finite number"), "{e}");
    // data read on a mesh the participant does not provide (preCICE's direct access)
    let direct = xml.replace(
        "<read-data name=\"cross-section\" mesh=\"fluid-nodes\" />",
        "<read-data name=\"cross-section\" mesh=\"solid-nodes\" />",
    );
    let e = error_of(&direct);
    assert_eq!(e.line(), line_of(&direct, "<read-data name=\"cross-section\""), "{e}");
    assert!(e.to_string().contains("a mesh that fluid provides"), "{e}");
    // an exchange without a mapping between the two meshes
    let unmapped = xml.replace("<mapping:nearest-neighbor direction=\"write\" from=\"fluid-nodes\" to=\"solid-nodes\" constraint=\"consistent\" />", "");
    let e = error_of(&unmapped);
    assert!(e.to_string().contains("a mapping from fluid-nodes to solid-nodes"), "{e}");
    let syntax = xml.replace("</participant>\n\n  <participant name=\"solid\">", "<participant name=\"solid\">");
    assert!(matches!(error_of(&syntax), PreciceConfigError::Syntax { .. }));
}

/// The tube's configuration with `edits` (pairs of text to replace and replacement; each must
/// occur), imported into a scene.
fn tube_xml_with(edits: &[(&str, &str)]) -> Scene {
    let path = workspace().join("cases/elastic-tube-1d/precice/precice-config.xml");
    let mut xml = std::fs::read_to_string(&path).expect("read the tube configuration");
    for (from, to) in edits {
        assert!(xml.contains(from), "the tube configuration has no {from}");
        xml = xml.replace(from, to);
    }
    let config = parse_text(&path, &xml).unwrap_or_else(|e| panic!("{e}"));
    let table = coupler::precice_config::to_scene::scene_table(&config).unwrap_or_else(|e| panic!("{e}"));
    Scene::from_table(&path, table).unwrap_or_else(|e| panic!("{e}"))
}

/// A TOML scene given as text (the tube's participants, started by the user).
fn toml_scene(coupling: &str) -> Scene {
    let text = format!(
        "[run]\nname = \"inline\"\nend_time = 1.0\n[coupling]\n{coupling}\n[participants.fluid]\nstarted_by = \"user\"\n[participants.solid]\nstarted_by = \"user\"\n"
    );
    let table: toml::Table = toml::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    Scene::from_table(Path::new("inline.toml"), table).unwrap_or_else(|e| panic!("{e}"))
}

const TUBE_EXCHANGES: &str = r#"exchange = [
  { data = "pressure", from = "fluid", to = "solid", mapping = "nearest-neighbor", constraint = "consistent" },
  { data = "cross-section", from = "solid", to = "fluid", mapping = "nearest-neighbor", constraint = "consistent" },
]"#;

const SCHEME_OPEN: &str = "<coupling-scheme:serial-implicit>";
const SCHEME_CLOSE: &str = "</coupling-scheme:serial-implicit>";
const IMPLICIT_ONLY: &str = r#"    <max-iterations value="40" />
"#;

/// The `[coupling]` of the tube's implicit configuration as TOML, with its `scheme`, the
/// accelerated `data` (a TOML array) and the IQN-ILS `filter` kind.
fn tube_implicit_coupling(scheme: &str, data: &str, filter: &str) -> String {
    format!(
        r#"scheme = "{scheme}"
first = "fluid"
window = 0.01
max_iterations = 40
convergence = [
  {{ data = "pressure", measure = "relative", limit = 1e-5 }},
  {{ data = "cross-section", measure = "relative", limit = 1e-5 }},
]
acceleration = {{ kind = "iqn-ils", data = {data}, initial_relaxation = 0.01,
                 max_used_iterations = 50, time_windows_reused = 8,
                 filter = {{ kind = "{filter}", limit = 1e-3 }}, preconditioner = {{ kind = "constant" }} }}
{TUBE_EXCHANGES}"#
    )
}

/// The implicit part of the tube's scheme: measures and acceleration (explicit schemes have neither).
fn implicit_part() -> String {
    let xml = std::fs::read_to_string(workspace().join("cases/elastic-tube-1d/precice/precice-config.xml"))
        .expect("read the tube configuration");
    let from = xml.find("    <relative-convergence-measure").expect("measures");
    let to = xml.find("  </coupling-scheme").expect("scheme end");
    xml[from..to].to_string()
}

#[test]
fn parallel_implicit_with_both_data_accelerated_is_the_toml_scene() {
    let imported = tube_xml_with(&[
        (SCHEME_OPEN, "<coupling-scheme:parallel-implicit>"),
        (SCHEME_CLOSE, "</coupling-scheme:parallel-implicit>"),
        (
            "<data name=\"cross-section\" mesh=\"solid-nodes\" />\n      <initial",
            "<data name=\"cross-section\" mesh=\"solid-nodes\" />\n      <data name=\"pressure\" mesh=\"solid-nodes\" />\n      <initial",
        ),
    ]);
    let toml = toml_scene(&tube_implicit_coupling("parallel-implicit", r#"["cross-section", "pressure"]"#, "qr2"));
    assert_eq!(imported.coupling, toml.coupling);
}

#[test]
fn serial_and_parallel_explicit_are_the_toml_scenes() {
    let implicit = implicit_part();
    for kind in ["serial-explicit", "parallel-explicit"] {
        let imported = tube_xml_with(&[
            (SCHEME_OPEN, &format!("<coupling-scheme:{kind}>")),
            (SCHEME_CLOSE, &format!("</coupling-scheme:{kind}>")),
            (IMPLICIT_ONLY, ""),
            (&implicit, ""),
        ]);
        let toml = toml_scene(&format!("scheme = \"{kind}\"\nfirst = \"fluid\"\nwindow = 0.01\n{TUBE_EXCHANGES}"));
        assert_eq!(imported.coupling, toml.coupling, "{kind}");
    }
}

/// The tube's constant and Aitken cases (cases/elastic-tube-1d/*.toml) written as preCICE
/// configurations: measures without `strict` accept a window at max-iterations, as preCICE does.
#[test]
fn constant_and_aitken_acceleration_are_the_tube_cases() {
    let implicit = implicit_part();
    let iqn_from = implicit.find("    <acceleration:IQN-ILS>").expect("acceleration");
    let iqn = &implicit[iqn_from..];
    let measures = &implicit[..iqn_from];
    let constant = tube_xml_with(&[
        ("<max-iterations value=\"40\" />", "<max-iterations value=\"1000\" />"),
        (measures, &measures.replace(" strict=\"1\"", "")),
        (iqn, "    <acceleration:constant>\n      <relaxation value=\"0.01\" />\n    </acceleration:constant>\n"),
    ]);
    let case = |name: &str| {
        Scene::load(&workspace().join(format!("cases/elastic-tube-1d/{name}.toml")), &[]).expect("the TOML case")
    };
    assert_eq!(constant.coupling, case("constant").coupling);
    let aitken = tube_xml_with(&[
        ("<max-iterations value=\"40\" />", "<max-iterations value=\"200\" />"),
        (
            iqn,
            "    <acceleration:aitken>\n      <initial-relaxation value=\"0.01\" />\n      <data name=\"cross-section\" mesh=\"solid-nodes\" />\n    </acceleration:aitken>\n",
        ),
    ]);
    assert_eq!(aitken.coupling, case("aitken").coupling);
}

#[test]
fn nearest_projection_and_the_convergence_measures_are_the_toml_scene() {
    let implicit = implicit_part();
    let iqn_from = implicit.find("    <acceleration:IQN-ILS>").expect("acceleration");
    let measures = &implicit[..iqn_from];
    let imported = tube_xml_with(&[
        ("<mapping:nearest-neighbor direction=\"write\"", "<mapping:nearest-projection direction=\"write\""),
        ("<mapping:nearest-neighbor direction=\"read\"", "<mapping:nearest-projection direction=\"read\""),
        (
            measures,
            "    <absolute-convergence-measure data=\"pressure\" mesh=\"solid-nodes\" limit=\"1e-3\" suffices=\"1\" />\n    <residual-relative-convergence-measure data=\"cross-section\" mesh=\"solid-nodes\" limit=\"1e-2\" />\n    <relative-convergence-measure data=\"cross-section\" mesh=\"solid-nodes\" limit=\"1e-5\" />\n",
        ),
    ]);
    let exchanges = TUBE_EXCHANGES.replace("nearest-neighbor", "nearest-projection");
    let toml = toml_scene(&format!(
        r#"scheme = "serial-implicit"
first = "fluid"
window = 0.01
max_iterations = 40
on_max_iterations = "accept"
convergence = [
  {{ data = "pressure", measure = "absolute", limit = 1e-3, suffices = true }},
  {{ data = "cross-section", measure = "residual-relative", limit = 1e-2 }},
  {{ data = "cross-section", measure = "relative", limit = 1e-5 }},
]
acceleration = {{ kind = "iqn-ils", data = ["cross-section"], initial_relaxation = 0.01,
                 max_used_iterations = 50, time_windows_reused = 8,
                 filter = {{ kind = "qr2", limit = 1e-3 }}, preconditioner = {{ kind = "constant" }} }}
{exchanges}"#
    ));
    assert_eq!(imported.coupling, toml.coupling);
}

/// Each of preCICE's filters is imported as the coupler's own: QR3 (preCICE's default since
/// 3.2) follows the factorization between columns and rebuilds only when a column fails, so it
/// is not QR2, whose numbers differ in the last digits (tests/tests/system_tube.rs).
#[test]
fn each_filter_type_is_the_coupler_filter_of_that_name() {
    for (precice, coupler) in [("QR1", "qr1"), ("QR2", "qr2"), ("QR3", "qr3")] {
        let imported = tube_xml_with(&[("<filter type=\"QR2\"", &format!("<filter type=\"{precice}\""))]);
        let toml = toml_scene(&tube_implicit_coupling("serial-implicit", r#"["cross-section"]"#, coupler));
        assert_eq!(imported.coupling, toml.coupling, "{precice}");
    }
}
