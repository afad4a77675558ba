//! From the element tree to [`PreciceConfig`]: every tag the coupler honours is read, the
//! tags it ignores (m2n, log, profiling) are listed, any other tag is an error naming it, its
//! line and what is supported.

use std::path::{Path, PathBuf};

use super::model::*;
use super::tree::{self, Element};

/// A configuration the coupler cannot use. `Display` names the file and line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PreciceConfigError {
    #[error("{file}: cannot read: {reason}")]
    Io { file: PathBuf, reason: String },
    #[error("{file}:{line}: XML syntax error: {reason}")]
    Syntax { file: PathBuf, line: u32, reason: String },
    #[error("{file}:{line}: <{tag}> is not supported by the coupler; supported here: {supported}")]
    Unsupported { file: PathBuf, line: u32, tag: String, supported: String },
    #[error("{file}:{line}: <{tag}> {attribute}=\"{value}\": {allowed}")]
    Invalid { file: PathBuf, line: u32, tag: String, attribute: String, value: String, allowed: String },
}

impl PreciceConfigError {
    /// The same error as a scene error (exit code 2), its key the tag and its line.
    pub fn into_config_error(self) -> protocol::config::ConfigError {
        use protocol::config::{ConfigError, InvalidSetting};
        match self {
            PreciceConfigError::Io { file, reason } => ConfigError::Io { file, reason },
            PreciceConfigError::Syntax { file, line, reason } => {
                ConfigError::Syntax { file, reason: format!("line {line}: {reason}") }
            }
            PreciceConfigError::Unsupported { file, line, tag, supported } => ConfigError::Schema {
                file,
                key: format!("<{tag}> on line {line}"),
                reason: format!("not supported by the coupler; supported here: {supported}"),
            },
            PreciceConfigError::Invalid { file, line, tag, attribute, value, allowed } => {
                InvalidSetting { key: format!("<{tag}> {attribute} on line {line}"), value, allowed }.in_file(&file)
            }
        }
    }

    /// The line the error is on (0 when the file could not be read).
    pub fn line(&self) -> u32 {
        match self {
            PreciceConfigError::Io { .. } => 0,
            PreciceConfigError::Syntax { line, .. }
            | PreciceConfigError::Unsupported { line, .. }
            | PreciceConfigError::Invalid { line, .. } => *line,
        }
    }
}

/// Tags read and ignored, with why (the note the coupler logs).
pub const IGNORED_TAGS: [(&str, &str); 3] = [
    ("m2n:", "the coupler talks to every participant over shared memory"),
    ("log", "the coupler logs with its own settings (RUST_LOG)"),
    ("profiling", "the coupler writes its own timings into summary.json"),
];

const TOP_LEVEL: &str = "data:scalar, data:vector, mesh, participant, coupling-scheme:serial-explicit, coupling-scheme:parallel-explicit, coupling-scheme:serial-implicit, coupling-scheme:parallel-implicit (one), and m2n:*, log, profiling (ignored)";
const PARTICIPANT_CHILDREN: &str =
    "provide-mesh, receive-mesh, read-data, write-data, mapping:nearest-neighbor, mapping:nearest-projection";
const SCHEME_CHILDREN: &str = "participants, max-time, max-time-windows, time-window-size, max-iterations, min-iterations, exchange, absolute-convergence-measure, relative-convergence-measure, residual-relative-convergence-measure, acceleration:constant, acceleration:aitken, acceleration:IQN-ILS";

/// Reads and parses a preCICE configuration file.
pub fn read(file: &Path) -> Result<PreciceConfig, PreciceConfigError> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| PreciceConfigError::Io { file: file.to_path_buf(), reason: e.to_string() })?;
    parse_text(file, &text)
}

/// Parses the text of a configuration; `file` is named in errors.
pub fn parse_text(file: &Path, text: &str) -> Result<PreciceConfig, PreciceConfigError> {
    let root = tree::parse(text).map_err(|e| PreciceConfigError::Syntax {
        file: file.to_path_buf(),
        line: e.line.0,
        reason: e.reason,
    })?;
    Reader { file }.config(&root)
}

struct Reader<'a> {
    file: &'a Path,
}

impl Reader<'_> {
    fn unsupported(&self, e: &Element, supported: &str) -> PreciceConfigError {
        PreciceConfigError::Unsupported {
            file: self.file.to_path_buf(),
            line: e.line.0,
            tag: e.tag.clone(),
            supported: supported.to_string(),
        }
    }

    fn invalid(&self, e: &Element, attribute: &str, value: &str, allowed: &str) -> PreciceConfigError {
        PreciceConfigError::Invalid {
            file: self.file.to_path_buf(),
            line: e.line.0,
            tag: e.tag.clone(),
            attribute: attribute.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }

    fn required<'e>(&self, e: &'e Element, attribute: &str) -> Result<&'e str, PreciceConfigError> {
        e.attribute(attribute).ok_or_else(|| self.invalid(e, attribute, "(missing)", "this attribute is required"))
    }

    /// Only `allowed` attributes: one the coupler does not know would be a silent difference.
    fn known_attributes(&self, e: &Element, allowed: &[&str]) -> Result<(), PreciceConfigError> {
        match e.attributes.iter().find(|(k, _)| !allowed.contains(&k.as_str())) {
            None => Ok(()),
            Some((k, v)) => Err(self.invalid(
                e,
                k,
                v,
                &format!("unknown or unsupported attribute; <{}> takes: {}", e.tag, allowed.join(", ")),
            )),
        }
    }

    fn number(&self, e: &Element, attribute: &str) -> Result<f64, PreciceConfigError> {
        let raw = self.required(e, attribute)?;
        match raw.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.invalid(e, attribute, raw, "a finite number")),
        }
    }

    fn count(&self, e: &Element, attribute: &str) -> Result<u32, PreciceConfigError> {
        let raw = self.required(e, attribute)?;
        raw.trim().parse::<u32>().map_err(|_| self.invalid(e, attribute, raw, "a non-negative integer"))
    }

    fn flag(&self, e: &Element, attribute: &str) -> Result<Option<bool>, PreciceConfigError> {
        match e.attribute(attribute) {
            None => Ok(None),
            Some("yes" | "true" | "on" | "1") => Ok(Some(true)),
            Some("no" | "false" | "off" | "0") => Ok(Some(false)),
            Some(other) => Err(self.invalid(e, attribute, other, "yes/no, true/false, on/off or 1/0")),
        }
    }

    /// The `value` attribute of a child like `<max-time value="1"/>`.
    fn value_of(&self, e: &Element) -> Result<f64, PreciceConfigError> {
        self.known_attributes(e, &["value"])?;
        self.number(e, "value")
    }

    fn config(&self, root: &Element) -> Result<PreciceConfig, PreciceConfigError> {
        if root.tag != "precice-configuration" {
            return Err(self.unsupported(root, "a root element <precice-configuration>"));
        }
        self.known_attributes(root, &["experimental", "allow-remeshing", "wait-in-finalize"])?;
        let (mut data, mut meshes, mut participants, mut schemes, mut ignored) =
            (vec![], vec![], vec![], vec![], vec![]);
        for child in &root.children {
            match child.tag.as_str() {
                "data:scalar" | "data:vector" => data.push(self.data(child)?),
                "mesh" => meshes.push(self.mesh(child)?),
                "participant" => participants.push(self.participant(child)?),
                t if t.starts_with("coupling-scheme:") => schemes.push(child),
                t if IGNORED_TAGS
                    .iter()
                    .any(|(prefix, _)| t == *prefix || (prefix.ends_with(':') && t.starts_with(prefix))) =>
                {
                    ignored.push((child.tag.clone(), child.line))
                }
                _ => return Err(self.unsupported(child, TOP_LEVEL)),
            }
        }
        let scheme = match schemes.as_slice() {
            [one] => self.scheme(one)?,
            [] => return Err(self.unsupported(root, "exactly one <coupling-scheme:...> (none found)")),
            [_, second, ..] => {
                return Err(self.unsupported(second, "exactly one coupling scheme between two participants"))
            }
        };
        Ok(PreciceConfig { file: self.file.to_path_buf(), data, meshes, participants, scheme, ignored })
    }

    fn data(&self, e: &Element) -> Result<DataDecl, PreciceConfigError> {
        self.known_attributes(e, &["name", "waveform-degree"])?;
        let waveform_degree = match e.attribute("waveform-degree") {
            None => 1,
            Some(_) => self.count(e, "waveform-degree")?,
        };
        Ok(DataDecl {
            name: self.required(e, "name")?.to_string(),
            vector: e.tag == "data:vector",
            waveform_degree,
            line: e.line,
        })
    }

    fn mesh(&self, e: &Element) -> Result<MeshDecl, PreciceConfigError> {
        self.known_attributes(e, &["name", "dimensions"])?;
        let raw = self.required(e, "dimensions")?;
        let dimensions = match raw.trim() {
            "2" => 2,
            "3" => 3,
            _ => return Err(self.invalid(e, "dimensions", raw, "2 or 3")),
        };
        let mut uses = Vec::new();
        for child in &e.children {
            if child.tag != "use-data" {
                return Err(self.unsupported(child, "use-data inside <mesh>"));
            }
            self.known_attributes(child, &["name"])?;
            uses.push(self.required(child, "name")?.to_string());
        }
        Ok(MeshDecl { name: self.required(e, "name")?.to_string(), dimensions, uses, line: e.line })
    }

    fn participant(&self, e: &Element) -> Result<ParticipantDecl, PreciceConfigError> {
        self.known_attributes(e, &["name"])?;
        let mut p = ParticipantDecl {
            name: self.required(e, "name")?.to_string(),
            provides: vec![],
            receives: vec![],
            reads: vec![],
            writes: vec![],
            mappings: vec![],
            line: e.line,
        };
        for c in &e.children {
            match c.tag.as_str() {
                "provide-mesh" => {
                    self.known_attributes(c, &["name"])?;
                    p.provides.push(self.required(c, "name")?.to_string());
                }
                "receive-mesh" => {
                    self.known_attributes(c, &["name", "from", "safety-factor", "geometric-filter"])?;
                    if c.attribute("api-access").is_some() {
                        return Err(self.invalid(
                            c,
                            "api-access",
                            "true",
                            "not supported: read and write on your own mesh with a mapping",
                        ));
                    }
                    p.receives.push((self.required(c, "name")?.to_string(), self.required(c, "from")?.to_string()));
                }
                "read-data" | "write-data" => {
                    self.known_attributes(c, &["name", "mesh"])?;
                    let access = DataAccess {
                        data: self.required(c, "name")?.to_string(),
                        mesh: self.required(c, "mesh")?.to_string(),
                        line: c.line,
                    };
                    if c.tag == "read-data" {
                        p.reads.push(access)
                    } else {
                        p.writes.push(access)
                    }
                }
                "mapping:nearest-neighbor" | "mapping:nearest-projection" => p.mappings.push(self.mapping(c)?),
                _ => return Err(self.unsupported(c, PARTICIPANT_CHILDREN)),
            }
        }
        Ok(p)
    }

    fn mapping(&self, e: &Element) -> Result<MappingDecl, PreciceConfigError> {
        self.known_attributes(e, &["direction", "from", "to", "constraint"])?;
        let kind = if e.tag == "mapping:nearest-neighbor" {
            MappingKind::NearestNeighbor
        } else {
            MappingKind::NearestProjection
        };
        let direction = match self.required(e, "direction")? {
            "read" => Direction::Read,
            "write" => Direction::Write,
            other => return Err(self.invalid(e, "direction", other, "read or write")),
        };
        let constraint = match self.required(e, "constraint")? {
            "consistent" => MappingConstraint::Consistent,
            "conservative" => MappingConstraint::Conservative,
            other => {
                return Err(self.invalid(
                    e,
                    "constraint",
                    other,
                    "consistent or conservative (scaled-consistent-* is not supported)",
                ))
            }
        };
        Ok(MappingDecl {
            kind,
            direction,
            from: self.required(e, "from")?.to_string(),
            to: self.required(e, "to")?.to_string(),
            constraint,
            line: e.line,
        })
    }

    fn scheme(&self, e: &Element) -> Result<SchemeDecl, PreciceConfigError> {
        let kind = match e.tag.as_str() {
            "coupling-scheme:serial-explicit" => SchemeKind::SerialExplicit,
            "coupling-scheme:parallel-explicit" => SchemeKind::ParallelExplicit,
            "coupling-scheme:serial-implicit" => SchemeKind::SerialImplicit,
            "coupling-scheme:parallel-implicit" => SchemeKind::ParallelImplicit,
            _ => return Err(self.unsupported(e, "coupling-scheme:serial-explicit, parallel-explicit, serial-implicit, parallel-implicit (multi is not: the coupler couples two participants)")),
        };
        self.known_attributes(e, &[])?;
        let mut s = SchemeDecl {
            kind,
            first: String::new(),
            second: String::new(),
            max_time: f64::NAN,
            window: f64::NAN,
            max_iterations: None,
            min_iterations: None,
            exchanges: vec![],
            measures: vec![],
            acceleration: None,
            line: e.line,
        };
        let mut max_windows = None;
        for c in &e.children {
            match c.tag.as_str() {
                "participants" => {
                    self.known_attributes(c, &["first", "second"])?;
                    s.first = self.required(c, "first")?.to_string();
                    s.second = self.required(c, "second")?.to_string();
                }
                "max-time" => s.max_time = self.value_of(c)?,
                "max-time-windows" => {
                    self.known_attributes(c, &["value"])?;
                    max_windows = Some(self.count(c, "value")?);
                }
                "time-window-size" => {
                    self.known_attributes(c, &["value", "method"])?;
                    if let Some(m) = c.attribute("method").filter(|m| *m != "fixed") {
                        return Err(self.invalid(c, "method", m, "fixed (first-participant is not supported)"));
                    }
                    s.window = self.number(c, "value")?;
                }
                "max-iterations" | "min-iterations" => {
                    self.known_attributes(c, &["value"])?;
                    let v = Some(self.count(c, "value")?);
                    if c.tag == "max-iterations" {
                        s.max_iterations = v
                    } else {
                        s.min_iterations = v
                    }
                }
                "exchange" => s.exchanges.push(self.exchange(c)?),
                "absolute-convergence-measure"
                | "relative-convergence-measure"
                | "residual-relative-convergence-measure" => s.measures.push(self.measure(c)?),
                t if t.starts_with("acceleration:") => s.acceleration = Some(self.acceleration(c)?),
                _ => return Err(self.unsupported(c, SCHEME_CHILDREN)),
            }
        }
        if s.first.is_empty() {
            return Err(self.unsupported(
                e,
                "a <participants first=\"...\" second=\"...\"/> inside the coupling scheme (none found)",
            ));
        }
        if !s.window.is_finite() {
            return Err(
                self.unsupported(e, "a <time-window-size value=\"...\"/> inside the coupling scheme (none found)")
            );
        }
        if !s.max_time.is_finite() {
            match max_windows {
                Some(n) => s.max_time = n as f64 * s.window,
                None => {
                    return Err(self
                        .unsupported(e, "a <max-time> or <max-time-windows> inside the coupling scheme (none found)"))
                }
            }
        }
        Ok(s)
    }

    fn exchange(&self, e: &Element) -> Result<ExchangeDecl, PreciceConfigError> {
        self.known_attributes(e, &["data", "mesh", "from", "to", "initialize", "substeps"])?;
        Ok(ExchangeDecl {
            data: self.required(e, "data")?.to_string(),
            mesh: self.required(e, "mesh")?.to_string(),
            from: self.required(e, "from")?.to_string(),
            to: self.required(e, "to")?.to_string(),
            initialize: self.flag(e, "initialize")?.unwrap_or(false),
            substeps: self.flag(e, "substeps")?.unwrap_or(true),
            line: e.line,
        })
    }

    fn measure(&self, e: &Element) -> Result<MeasureDecl, PreciceConfigError> {
        self.known_attributes(e, &["data", "mesh", "limit", "suffices", "strict"])?;
        let kind = match e.tag.as_str() {
            "absolute-convergence-measure" => MeasureKind::Absolute,
            "relative-convergence-measure" => MeasureKind::Relative,
            _ => MeasureKind::ResidualRelative,
        };
        let limit = self.number(e, "limit")?;
        Ok(MeasureDecl {
            kind,
            data: self.required(e, "data")?.to_string(),
            limit,
            suffices: self.flag(e, "suffices")?.unwrap_or(false),
            strict: self.flag(e, "strict")?.unwrap_or(false),
            line: e.line,
        })
    }

    fn acceleration(&self, e: &Element) -> Result<AccelerationDecl, PreciceConfigError> {
        self.known_attributes(e, &[])?;
        match e.tag.as_str() {
            "acceleration:constant" => {
                let mut relaxation = None;
                for c in &e.children {
                    match c.tag.as_str() {
                        "relaxation" => relaxation = Some(self.value_of(c)?),
                        _ => return Err(self.unsupported(c, "relaxation inside <acceleration:constant>")),
                    }
                }
                let relaxation = relaxation
                    .ok_or_else(|| self.unsupported(e, "a <relaxation value=\"...\"/> inside it (none found)"))?;
                Ok(AccelerationDecl::Constant { relaxation })
            }
            "acceleration:aitken" => {
                let (mut initial_relaxation, mut data, mut preconditioner) = (None, vec![], None);
                for c in &e.children {
                    match c.tag.as_str() {
                        "initial-relaxation" => initial_relaxation = Some(self.value_of(c)?),
                        "data" => {
                            self.known_attributes(c, &["name", "mesh"])?;
                            data.push(self.required(c, "name")?.to_string());
                        }
                        "preconditioner" => preconditioner = Some(self.preconditioner(c)?),
                        _ => {
                            return Err(self.unsupported(
                                c,
                                "initial-relaxation, data, preconditioner inside <acceleration:aitken>",
                            ))
                        }
                    }
                }
                Ok(AccelerationDecl::Aitken { initial_relaxation, data, preconditioner })
            }
            "acceleration:IQN-ILS" => self.iqn_ils(e),
            _ => Err(self.unsupported(e, "acceleration:constant, acceleration:aitken, acceleration:IQN-ILS")),
        }
    }

    fn iqn_ils(&self, e: &Element) -> Result<AccelerationDecl, PreciceConfigError> {
        let mut data = vec![];
        let (mut initial_relaxation, mut enforce, mut max_used, mut reused, mut filter, mut preconditioner) =
            (None, None, None, None, None, None);
        for c in &e.children {
            match c.tag.as_str() {
                "data" => {
                    self.known_attributes(c, &["name", "mesh", "scaling"])?;
                    let scaling = match c.attribute("scaling") {
                        Some(_) => Some(self.number(c, "scaling")?),
                        None => None,
                    };
                    data.push((self.required(c, "name")?.to_string(), scaling));
                }
                "initial-relaxation" => {
                    self.known_attributes(c, &["value", "enforce"])?;
                    initial_relaxation = Some(self.number(c, "value")?);
                    enforce = self.flag(c, "enforce")?;
                }
                "max-used-iterations" => max_used = Some(self.value_of(c).and_then(|_| self.count(c, "value"))?),
                "time-windows-reused" => reused = Some(self.value_of(c).and_then(|_| self.count(c, "value"))?),
                "filter" => {
                    self.known_attributes(c, &["type", "limit"])?;
                    let limit = self.number(c, "limit")?;
                    filter = Some(match self.required(c, "type")? {
                        "QR1" => FilterDecl::Qr1(limit),
                        "QR2" => FilterDecl::Qr2(limit),
                        "QR3" => FilterDecl::Qr3(limit),
                        other => return Err(self.invalid(c, "type", other, "QR1, QR2 or QR3")),
                    });
                }
                "preconditioner" => preconditioner = Some(self.preconditioner(c)?),
                _ => return Err(self.unsupported(c, "data, initial-relaxation, max-used-iterations, time-windows-reused, filter, preconditioner inside <acceleration:IQN-ILS>")),
            }
        }
        Ok(AccelerationDecl::IqnIls {
            data,
            initial_relaxation,
            enforce_initial_relaxation: enforce,
            max_used_iterations: max_used,
            time_windows_reused: reused,
            filter,
            preconditioner,
        })
    }

    fn preconditioner(&self, e: &Element) -> Result<PreconditionerDecl, PreciceConfigError> {
        self.known_attributes(e, &["type", "freeze-after", "update-on-threshold"])?;
        let kind = self.required(e, "type")?;
        if !["constant", "value", "residual", "residual-sum"].contains(&kind) {
            return Err(self.invalid(e, "type", kind, "constant, value, residual or residual-sum"));
        }
        let freeze_after = match e.attribute("freeze-after") {
            None | Some("-1") => None,
            Some(_) => Some(self.count(e, "freeze-after")?),
        };
        Ok(PreconditionerDecl {
            kind: kind.to_string(),
            freeze_after,
            update_on_threshold: self.flag(e, "update-on-threshold")?,
        })
    }
}
