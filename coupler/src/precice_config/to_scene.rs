//! A preCICE configuration as the coupler's own scene table (what `coupler import` prints).
//! Participants are started by the user (`started_by = "user"`), as with preCICE.

use toml::{Table, Value};

use super::model::*;
use super::parse::PreciceConfigError;

/// Builds the scene table; checks what only the whole configuration can tell (participants,
/// meshes and mappings that fit together).
pub fn scene_table(config: &PreciceConfig) -> Result<Table, PreciceConfigError> {
    let s = &config.scheme;
    for name in [&s.first, &s.second] {
        if config.participant(name).is_none() {
            return Err(invalid(config, s.line, "participants", "first/second", name, &names(config)));
        }
    }
    if config.participants.len() != 2 {
        let extra =
            config.participants.iter().find(|p| *p.name != s.first && *p.name != s.second).map_or(s.line, |p| p.line);
        return Err(PreciceConfigError::Unsupported {
            file: config.file.clone(),
            line: extra.0,
            tag: "participant".into(),
            supported: format!("the two participants of the coupling scheme ({} and {})", s.first, s.second),
        });
    }
    for p in &config.participants {
        check_participant(config, p)?;
    }
    let mut run = Table::new();
    let stem = config.file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "precice".into());
    run.insert("name".into(), Value::String(stem.replace(['/', '\\'], "_")));
    run.insert("end_time".into(), Value::Float(s.max_time));
    let mut coupling = Table::new();
    coupling.insert("scheme".into(), Value::String(s.kind.scene_name().into()));
    coupling.insert("first".into(), Value::String(s.first.clone()));
    coupling.insert("window".into(), Value::Float(s.window));
    if let Some(n) = s.max_iterations {
        coupling.insert("max_iterations".into(), Value::Integer(n.into()));
    }
    if let Some(n) = s.min_iterations {
        coupling.insert("min_iterations".into(), Value::Integer(n.into()));
    }
    // preCICE accepts a window at max-iterations unless a measure is strict
    if s.kind.is_implicit() && !s.measures.iter().any(|m| m.strict) {
        coupling.insert("on_max_iterations".into(), Value::String("accept".into()));
    }
    coupling.insert("convergence".into(), Value::Array(s.measures.iter().map(measure).collect()));
    if let Some(a) = &s.acceleration {
        coupling.insert("acceleration".into(), Value::Table(acceleration(a)));
    }
    let exchanges = s.exchanges.iter().map(|e| exchange(config, e)).collect::<Result<Vec<_>, _>>()?;
    coupling.insert("exchange".into(), Value::Array(exchanges));
    let mut participants = Table::new();
    for p in &config.participants {
        let mut t = Table::new();
        t.insert("started_by".into(), Value::String("user".into()));
        participants.insert(p.name.clone(), Value::Table(t));
    }
    let mut scene = Table::new();
    scene.insert("run".into(), Value::Table(run));
    scene.insert("coupling".into(), Value::Table(coupling));
    scene.insert("participants".into(), Value::Table(participants));
    Ok(scene)
}

fn names(config: &PreciceConfig) -> String {
    let n: Vec<&str> = config.participants.iter().map(|p| p.name.as_str()).collect();
    format!("a configured participant: {}", n.join(", "))
}

fn invalid(
    config: &PreciceConfig,
    line: Line,
    tag: &str,
    attribute: &str,
    value: &str,
    allowed: &str,
) -> PreciceConfigError {
    PreciceConfigError::Invalid {
        file: config.file.clone(),
        line: line.0,
        tag: tag.into(),
        attribute: attribute.into(),
        value: value.into(),
        allowed: allowed.into(),
    }
}

/// A participant's data live on meshes it provides, and they are declared.
fn check_participant(config: &PreciceConfig, p: &ParticipantDecl) -> Result<(), PreciceConfigError> {
    for m in &p.provides {
        if config.mesh(m).is_none() {
            return Err(invalid(config, p.line, "provide-mesh", "name", m, "a mesh declared with <mesh>"));
        }
    }
    for (tag, list) in [("read-data", &p.reads), ("write-data", &p.writes)] {
        for a in list {
            if config.data(&a.data).is_none() {
                return Err(invalid(
                    config,
                    a.line,
                    tag,
                    "name",
                    &a.data,
                    "data declared with <data:scalar> or <data:vector>",
                ));
            }
            if !p.provides.contains(&a.mesh) {
                return Err(invalid(
                    config,
                    a.line,
                    tag,
                    "mesh",
                    &a.mesh,
                    &format!("a mesh that {} provides (reading or writing on a received mesh is not supported: map to your own mesh)", p.name),
                ));
            }
        }
    }
    Ok(())
}

/// The mesh on which `participant` reads or writes `data`.
fn mesh_of<'a>(list: &'a [DataAccess], data: &str) -> Option<&'a DataAccess> {
    list.iter().find(|a| a.data == data)
}

fn exchange(config: &PreciceConfig, e: &ExchangeDecl) -> Result<Value, PreciceConfigError> {
    let (Some(from), Some(to)) = (config.participant(&e.from), config.participant(&e.to)) else {
        let who = if config.participant(&e.from).is_none() { &e.from } else { &e.to };
        return Err(invalid(config, e.line, "exchange", "from/to", who, &names(config)));
    };
    let written = mesh_of(&from.writes, &e.data).ok_or_else(|| {
        invalid(config, e.line, "exchange", "data", &e.data, &format!("data that {} writes (<write-data>)", from.name))
    })?;
    let read = mesh_of(&to.reads, &e.data).ok_or_else(|| {
        invalid(config, e.line, "exchange", "data", &e.data, &format!("data that {} reads (<read-data>)", to.name))
    })?;
    let mapping = from
        .mappings
        .iter()
        .filter(|m| m.direction == Direction::Write)
        .chain(to.mappings.iter().filter(|m| m.direction == Direction::Read))
        .find(|m| m.from == written.mesh && m.to == read.mesh)
        .ok_or_else(|| {
            invalid(
                config,
                e.line,
                "exchange",
                "data",
                &e.data,
                &format!(
                    "a mapping from {} to {} (a write mapping of {} or a read mapping of {})",
                    written.mesh, read.mesh, from.name, to.name
                ),
            )
        })?;
    let mut t = Table::new();
    t.insert("data".into(), Value::String(e.data.clone()));
    t.insert("from".into(), Value::String(e.from.clone()));
    t.insert("to".into(), Value::String(e.to.clone()));
    let method = match mapping.kind {
        MappingKind::NearestNeighbor => "nearest-neighbor",
        MappingKind::NearestProjection => "nearest-projection",
    };
    t.insert("mapping".into(), Value::String(method.into()));
    let constraint = match mapping.constraint {
        MappingConstraint::Consistent => "consistent",
        MappingConstraint::Conservative => "conservative",
    };
    t.insert("constraint".into(), Value::String(constraint.into()));
    // preCICE sets the time interpolation per data; here it sits on the exchange of that data
    let degree = config.data(&e.data).map_or(1, |d| d.waveform_degree);
    t.insert("waveform_degree".into(), Value::Integer(i64::from(degree)));
    t.insert("substeps".into(), Value::Boolean(e.substeps));
    Ok(Value::Table(t))
}

fn measure(m: &MeasureDecl) -> Value {
    let mut t = Table::new();
    t.insert("data".into(), Value::String(m.data.clone()));
    let kind = match m.kind {
        MeasureKind::Absolute => "absolute",
        MeasureKind::Relative => "relative",
        MeasureKind::ResidualRelative => "residual-relative",
    };
    t.insert("measure".into(), Value::String(kind.into()));
    t.insert("limit".into(), Value::Float(m.limit));
    if m.suffices {
        t.insert("suffices".into(), Value::Boolean(true));
    }
    Value::Table(t)
}

fn preconditioner(p: &PreconditionerDecl, scaling: &[(String, f64)]) -> Table {
    let mut t = Table::new();
    t.insert("kind".into(), Value::String(p.kind.clone()));
    if let Some(n) = p.freeze_after {
        t.insert("freeze_after".into(), Value::Integer(n.into()));
    }
    if let (Some(u), "residual-sum") = (p.update_on_threshold, p.kind.as_str()) {
        t.insert("update_on_threshold".into(), Value::Boolean(u));
    }
    if p.kind == "constant" && !scaling.is_empty() {
        let s: Table = scaling.iter().map(|(k, v)| (k.clone(), Value::Float(*v))).collect();
        t.insert("scaling".into(), Value::Table(s));
    }
    t
}

fn acceleration(a: &AccelerationDecl) -> Table {
    let mut t = Table::new();
    let put_f = |t: &mut Table, k: &str, v: Option<f64>| {
        if let Some(v) = v {
            t.insert(k.into(), Value::Float(v));
        }
    };
    let put_i = |t: &mut Table, k: &str, v: Option<u32>| {
        if let Some(v) = v {
            t.insert(k.into(), Value::Integer(v.into()));
        }
    };
    match a {
        AccelerationDecl::Constant { relaxation } => {
            t.insert("kind".into(), Value::String("constant".into()));
            t.insert("relaxation".into(), Value::Float(*relaxation));
        }
        AccelerationDecl::Aitken { initial_relaxation, data, preconditioner: p } => {
            t.insert("kind".into(), Value::String("aitken".into()));
            put_f(&mut t, "initial_relaxation", *initial_relaxation);
            if !data.is_empty() {
                t.insert("data".into(), Value::Array(data.iter().map(|d| Value::String(d.clone())).collect()));
            }
            if let Some(p) = p {
                t.insert("preconditioner".into(), Value::Table(preconditioner(p, &[])));
            }
        }
        AccelerationDecl::IqnIls {
            data,
            initial_relaxation,
            enforce_initial_relaxation,
            max_used_iterations,
            time_windows_reused,
            filter,
            preconditioner: p,
        } => {
            t.insert("kind".into(), Value::String("iqn-ils".into()));
            t.insert("data".into(), Value::Array(data.iter().map(|(d, _)| Value::String(d.clone())).collect()));
            put_f(&mut t, "initial_relaxation", *initial_relaxation);
            if let Some(e) = enforce_initial_relaxation {
                t.insert("enforce_initial_relaxation".into(), Value::Boolean(*e));
            }
            put_i(&mut t, "max_used_iterations", *max_used_iterations);
            put_i(&mut t, "time_windows_reused", *time_windows_reused);
            if let Some(f) = filter {
                let (kind, limit) = match f {
                    FilterDecl::Qr1(l) => ("qr1", *l),
                    FilterDecl::Qr2(l) => ("qr2", *l),
                    FilterDecl::Qr3(l) => ("qr3", *l),
                };
                let mut ft = Table::new();
                ft.insert("kind".into(), Value::String(kind.into()));
                ft.insert("limit".into(), Value::Float(limit));
                t.insert("filter".into(), Value::Table(ft));
            }
            let scaling: Vec<(String, f64)> = data.iter().filter_map(|(d, s)| s.map(|s| (d.clone(), s))).collect();
            if let Some(p) = p {
                t.insert("preconditioner".into(), Value::Table(preconditioner(p, &scaling)));
            }
        }
    }
    t
}
