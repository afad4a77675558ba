//! preCICE v3 configuration files (precice-config.xml) read into the coupler's scene: the
//! element tree (`tree`), the typed model (`model`, `parse`), and the scene table (`to_scene`).
//! What the coupler cannot honour is an error naming the tag and its line, never a silent
//! difference; m2n, log and profiling settings are read and ignored with a note in the log.

pub mod model;
pub mod parse;
pub mod to_scene;
mod tree;

use std::path::Path;

pub use model::PreciceConfig;
pub use parse::{read, PreciceConfigError};

/// Whether `file` is a preCICE configuration (by its extension, `.xml`).
pub fn is_precice_config(file: &Path) -> bool {
    file.extension().is_some_and(|e| e.eq_ignore_ascii_case("xml"))
}

/// Reads `file` and returns the equivalent scene table; logs a note per ignored tag.
pub fn import(file: &Path) -> Result<toml::Table, PreciceConfigError> {
    let config = read(file)?;
    for (tag, line) in &config.ignored {
        let why = parse::IGNORED_TAGS.iter().find(|(p, _)| tag.starts_with(p)).map_or("", |(_, why)| why);
        tracing::warn!("{}:{}: <{tag}> is read and ignored: {why}", file.display(), line.0);
    }
    to_scene::scene_table(&config)
}
