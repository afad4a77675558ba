//! What the flow solver can tell about its coupling partner from the partner's section of the
//! same scene: its interface compliance S (m/Pa), for the Robin condition's S~ and for the
//! coupling-strength estimate (DESIGN.md 3.3).

use std::path::Path;

use protocol::config::ConfigError;

/// The compliance of the partner of participant `own` (m/Pa). The partner is `partner` if
/// given, else the participant that sends "displacement" to `own` in `coupling.exchange`;
/// Ok(None) when the scene has none. A foam core of core-solver (program default for `core`)
/// counts by its laterally confined compliance h / M, M = E (1 - nu) / ((1 + nu)(1 - 2 nu))
/// (the rollers on its ends confine it; the long-wave limit, the largest compliance of the
/// block, so an estimate on the safe side of DESIGN.md 3.3); a spring-bed stub by its
/// `model.compliance`. Other programs: an error that says what to set instead.
pub fn compliance(
    scene: &toml::Table,
    file: &Path,
    own: &str,
    partner: Option<&str>,
) -> Result<Option<f64>, ConfigError> {
    let Some(name) = partner.map(str::to_string).or_else(|| displacement_sender(scene, own)) else {
        return Ok(None);
    };
    let key = format!("participants.{name}");
    let section = scene.get("participants").and_then(|p| p.get(&name)).and_then(|s| s.as_table()).ok_or_else(|| {
        ConfigError::invalid(file, &key, "missing", "the partner named by interface_compliance.partner")
    })?;
    let program =
        section.get("program").and_then(|p| p.as_str()).unwrap_or(if name == "core" { "core-solver" } else { "" });
    let number = |path: &[&str]| -> Result<f64, ConfigError> {
        let mut v = toml::Value::Table(section.clone());
        for p in path {
            v = v.get(p).cloned().unwrap_or(toml::Value::Boolean(false));
        }
        v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).filter(|x| x.is_finite()).ok_or_else(|| {
            ConfigError::invalid(
                file,
                &format!("{key}.{}", path.join(".")),
                v,
                "a number (needed to estimate the interface compliance)",
            )
        })
    };
    let program_name = Path::new(program).file_name().and_then(|f| f.to_str()).unwrap_or(program);
    match program_name {
        "core-solver" => {
            let (e, nu, h) = (number(&["material", "e"])?, number(&["material", "nu"])?, number(&["geometry", "height"])?);
            let m = e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
            Ok((m > 0.0 && h > 0.0).then_some(h / m))
        }
        "stub" if section.get("model").and_then(|m| m.get("kind")).and_then(|k| k.as_str()) == Some("spring-bed") => {
            Ok(Some(number(&["model", "compliance"])?))
        }
        _ => Err(ConfigError::invalid(
            file,
            &key,
            format!("program '{program}'"),
            "a core-solver core or a spring-bed stub to estimate from; otherwise set interface_compliance = { kind = \"uniform\", value = ... } (m/Pa)",
        )),
    }
}

/// The participant that sends "displacement" to `own`, if the scene's exchange names one.
fn displacement_sender(scene: &toml::Table, own: &str) -> Option<String> {
    let exchange = scene.get("coupling")?.get("exchange")?.as_array()?;
    exchange.iter().find_map(|e| {
        let to = e.get("to")?.as_str()?;
        let data = e.get("data")?.as_str()?;
        (to == own && data == "displacement").then(|| e.get("from")?.as_str().map(str::to_string))?
    })
}
