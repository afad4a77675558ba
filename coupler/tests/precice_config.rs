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
