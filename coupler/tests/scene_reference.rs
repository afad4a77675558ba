//! docs/scene-reference.md documents every scene key: those used by the example scenes in
//! `cases/`, and every field of the coupler's own config types (serialized with every optional
//! field set and every enum variant in turn). A key is documented when it is the first cell of a
//! table row (as a code span), with its `kind` in the second cell where its table is tagged, and
//! each enum value it takes appears as a code span in one of its rows.

use std::collections::{BTreeMap, BTreeSet};
use std::num::{NonZeroU32, NonZeroUsize};
use std::path::{Path, PathBuf};

use coupler::acceleration::{AccelerationConfig, FilterConfig, ImvjSettings, PreconditionerConfig, RestartConfig};
use coupler::convergence::{ConvergenceCriterion, Measure};
use coupler::mapping::{Constraint, MappingMethod};
use coupler::scene::{CouplingConfig, ExchangeConfig, Extrapolation, OnMaxIterations, RunConfig, SchemeKind};

/// Keys of `[run]` and `[coupling]` whose string values are names the user picks, not enum values.
const FREE_TEXT: [&str; 6] = [
    "run.name",
    "coupling.first",
    "coupling.convergence[].data",
    "coupling.exchange[].data",
    "coupling.exchange[].from",
    "coupling.exchange[].to",
];

/// Tables whose keys the user picks (field or face names), with the placeholder the reference uses.
const MAPS: [(&str, &str); 2] = [("coupling.acceleration.preconditioner.scaling", "<field>"), ("supports", "<face>")];

/// The launch keys of a participant table: documented once as `participants.NAME.<key>`.
const LAUNCH_KEYS: [&str; 5] = ["program", "args", "timeout", "started_by", "workdir"];

/// One thing the reference must document.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Key {
    path: String,
    /// The `kind` of the tagged table the key sits in.
    kind: Option<String>,
    /// An enum value the key takes, which its row must name.
    value: Option<String>,
}

impl std::fmt::Display for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "`{}`", self.path)?;
        if let Some(k) = &self.kind {
            write!(f, " (kind `{k}`)")?;
        }
        if let Some(v) = &self.value {
            write!(f, " with value `{v}`")?;
        }
        Ok(())
    }
}

/// Collects the key paths below `table` (at `prefix`); `is_enum(path)` says whether a string
/// value at `path` is an enum value to be documented.
struct Collector<'a> {
    is_enum: &'a dyn Fn(&str) -> bool,
    keys: BTreeSet<Key>,
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

impl Collector<'_> {
    fn table(&mut self, prefix: &str, table: &toml::Table) {
        let kind = table.get("kind").and_then(toml::Value::as_str).map(str::to_string);
        let placeholder = MAPS.iter().find(|(p, _)| *p == prefix).map(|(_, name)| *name);
        for (key, value) in table {
            let path = join(prefix, placeholder.unwrap_or(key));
            let kind = if key == "kind" { None } else { kind.clone() };
            self.value(&path, value, kind);
        }
    }

    fn value(&mut self, path: &str, value: &toml::Value, kind: Option<String>) {
        match value {
            toml::Value::Table(t) => self.table(path, t),
            toml::Value::Array(items) if !items.is_empty() && items.iter().all(toml::Value::is_table) => {
                for item in items {
                    if let toml::Value::Table(t) = item {
                        self.table(&format!("{path}[]"), t);
                    }
                }
            }
            leaf => {
                if let Some(s) = leaf.as_str().filter(|_| (self.is_enum)(path)) {
                    self.keys.insert(Key { path: path.to_string(), kind: kind.clone(), value: Some(s.to_string()) });
                }
                self.keys.insert(Key { path: path.to_string(), kind, value: None });
            }
        }
    }
}

fn coupler_keys(scene: &toml::Table) -> BTreeSet<Key> {
    let is_enum = |path: &str| !FREE_TEXT.contains(&path);
    let mut c = Collector { is_enum: &is_enum, keys: BTreeSet::new() };
    for section in ["run", "coupling"] {
        if let Some(toml::Value::Table(t)) = scene.get(section) {
            c.table(section, t);
        }
    }
    c.keys
}

/// A participant's own keys (relative to its table), and the launch keys as `participants.NAME.*`.
fn participant_keys(section: &toml::Table) -> (BTreeSet<Key>, BTreeSet<Key>) {
    let is_enum = |path: &str| path == "kind" || path.ends_with(".kind");
    let own: toml::Table = section
        .iter()
        .filter(|(k, _)| !LAUNCH_KEYS.contains(&k.as_str()))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let mut c = Collector { is_enum: &is_enum, keys: BTreeSet::new() };
    c.table("", &own);
    let launch = section
        .keys()
        .filter(|k| LAUNCH_KEYS.contains(&k.as_str()))
        .map(|k| Key { path: format!("participants.NAME.{k}"), kind: None, value: None })
        .collect();
    (c.keys, launch)
}

/// The program a participant table runs (the coupler's defaults for `flow` and `core`).
fn program_of(name: &str, section: &toml::Table) -> Option<String> {
    match (section.get("program").and_then(toml::Value::as_str), name) {
        (Some(p), _) => Some(Path::new(p).file_name()?.to_string_lossy().into_owned()),
        (None, "flow") => Some("flow-solver".into()),
        (None, "core") => Some("core-solver".into()),
        (None, _) => None,
    }
}

/// The reference's table rows, grouped by the `## ` section they are in.
struct Reference {
    /// (section heading, cells of the row)
    rows: Vec<(String, Vec<String>)>,
}

impl Reference {
    fn load(file: &Path) -> Reference {
        let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let mut section = String::new();
        let mut rows = Vec::new();
        for line in text.lines() {
            if let Some(heading) = line.strip_prefix("## ") {
                section = heading.to_string();
            } else if line.starts_with('|') {
                // `\|` inside a cell is a literal bar (norms), not a cell border.
                let cells =
                    line.replace("\\|", "\u{0}").split('|').map(|c| c.trim().replace('\u{0}', "|")).collect::<Vec<_>>();
                rows.push((section.clone(), cells.into_iter().skip(1).collect()));
            }
        }
        Reference { rows }
    }

    /// Whether a row of a section accepted by `in_section` documents `key`.
    fn documents(&self, key: &Key, in_section: impl Fn(&str) -> bool) -> bool {
        let code = |s: &str| format!("`{s}`");
        self.rows.iter().filter(|(s, _)| in_section(s)).any(|(_, cells)| {
            let first = cells.first().is_some_and(|c| *c == code(&key.path));
            let kind_ok = key
                .kind
                .as_ref()
                .is_none_or(|k| cells.get(1).is_some_and(|c| c.split(',').any(|item| item.trim() == code(k))));
            let value_ok = key.value.as_ref().is_none_or(|v| cells.iter().skip(1).any(|c| c.contains(&code(v))));
            first && kind_ok && value_ok
        })
    }
}

fn workspace_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace above coupler/").to_path_buf()
}

fn reference() -> Reference {
    Reference::load(&workspace_dir().join("docs/scene-reference.md"))
}

fn scene_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    for entry in entries {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            scene_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "toml") {
            out.push(path);
        }
    }
}

fn fail_listing(what: &str, missing: &BTreeMap<String, BTreeSet<String>>) {
    if missing.is_empty() {
        return;
    }
    let list: Vec<String> = missing
        .iter()
        .map(|(key, from)| format!("  {key}  (from {})", from.iter().cloned().collect::<Vec<_>>().join(", ")))
        .collect();
    panic!("docs/scene-reference.md does not document {} {what}:\n{}", missing.len(), list.join("\n"));
}

#[test]
fn every_key_of_the_example_scenes_is_documented() {
    let root = workspace_dir();
    let mut files = Vec::new();
    scene_files(&root.join("cases"), &mut files);
    assert!(!files.is_empty(), "no scenes in cases/");
    let reference = reference();
    let mut missing: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut note = |what: String, file: &Path| {
        let shown = file.strip_prefix(&root).unwrap_or(file).display().to_string();
        missing.entry(what).or_default().insert(shown);
    };
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let scene: toml::Table = text.parse().unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        if scene.contains_key("base") {
            // a sweep or study file, not a scene: coupler/tests/sweep_files.rs checks those
            continue;
        }
        let keys = coupler_keys(&scene);
        assert!(keys.iter().any(|k| k.path == "coupling.window"), "{}: a scene has coupling.window", file.display());
        for key in keys.iter().filter(|k| !reference.documents(k, |_| true)) {
            note(key.to_string(), file);
        }
        let participants = scene.get("participants").and_then(toml::Value::as_table).cloned().unwrap_or_default();
        for (name, section) in &participants {
            let section =
                section.as_table().unwrap_or_else(|| panic!("{}: participants.{name} is a table", file.display()));
            let (own, launch) = participant_keys(section);
            for key in launch.iter().filter(|k| !reference.documents(k, |_| true)) {
                note(key.to_string(), file);
            }
            let Some(program) = program_of(name, section) else { continue };
            let heading = format!("Program `{program}`");
            for key in own.iter().filter(|k| !reference.documents(k, |s| s == heading)) {
                note(format!("{key} in the section '## {heading}'"), file);
            }
        }
    }
    fail_listing("keys used in cases/**/*.toml", &missing);
}

fn schemes() -> Vec<SchemeKind> {
    vec![
        SchemeKind::SerialExplicit,
        SchemeKind::ParallelExplicit,
        SchemeKind::SerialImplicit,
        SchemeKind::ParallelImplicit,
    ]
}

fn filters() -> Vec<FilterConfig> {
    vec![
        FilterConfig::None,
        FilterConfig::Qr1 { limit: 1e-6 },
        FilterConfig::Qr2 { limit: 1e-3 },
        FilterConfig::Qr3 { limit: 1e-2 },
    ]
}

fn restarts() -> Vec<RestartConfig> {
    vec![
        RestartConfig::None,
        RestartConfig::Zero { chunk_size: NonZeroUsize::new(4).expect("4 windows") },
        RestartConfig::LeastSquares { chunk_size: NonZeroUsize::new(4).expect("4 windows"), reused_time_windows: 2 },
        RestartConfig::Svd { chunk_size: NonZeroUsize::new(4).expect("4 windows"), truncation: 1e-3 },
    ]
}

fn preconditioners() -> Vec<PreconditionerConfig> {
    vec![
        PreconditionerConfig::Constant {
            scaling: BTreeMap::from([("pressure".to_string(), 1e5), ("cross-section".to_string(), 1.0)]),
        },
        PreconditionerConfig::Value { freeze_after: NonZeroU32::new(3) },
        PreconditionerConfig::Residual { freeze_after: NonZeroU32::new(3) },
        PreconditionerConfig::ResidualSum { update_on_threshold: false, freeze_after: NonZeroU32::new(3) },
    ]
}

fn accelerations() -> Vec<AccelerationConfig> {
    let data = vec!["cross-section".to_string()];
    let mut all = vec![AccelerationConfig::None, AccelerationConfig::Constant { relaxation: 0.5 }];
    for preconditioner in preconditioners() {
        all.push(AccelerationConfig::Aitken {
            initial_relaxation: 0.1,
            data: data.clone(),
            preconditioner: preconditioner.clone(),
        });
        for filter in filters() {
            all.push(AccelerationConfig::IqnIls {
                data: data.clone(),
                initial_relaxation: 0.01,
                enforce_initial_relaxation: true,
                max_used_iterations: NonZeroUsize::new(50).expect("50 columns"),
                time_windows_reused: 8,
                filter: filter.clone(),
                preconditioner: preconditioner.clone(),
            });
            for restart in restarts() {
                all.push(AccelerationConfig::IqnImvj(ImvjSettings {
                    data: data.clone(),
                    initial_relaxation: 0.01,
                    enforce_initial_relaxation: true,
                    max_used_iterations: NonZeroUsize::new(50).expect("50 columns"),
                    time_windows_reused: 2,
                    filter: filter.clone(),
                    preconditioner: preconditioner.clone(),
                    restart,
                }));
            }
        }
    }
    all
}

/// Fails to compile when a variant is added to one of the coupler's scene enums: add it to the
/// lists above (schemes, filters, preconditioners, accelerations, the criteria and exchanges in
/// `coupling_configs`) so that its keys are checked too.
#[allow(dead_code)]
fn every_scene_variant_is_listed(
    s: SchemeKind,
    o: OnMaxIterations,
    e: Extrapolation,
    m: Measure,
    mm: MappingMethod,
    c: Constraint,
) {
    match s {
        SchemeKind::SerialExplicit
        | SchemeKind::ParallelExplicit
        | SchemeKind::SerialImplicit
        | SchemeKind::ParallelImplicit => {}
    }
    match o {
        OnMaxIterations::Error | OnMaxIterations::Accept => {}
    }
    match e {
        Extrapolation::Constant | Extrapolation::Linear => {}
    }
    match m {
        Measure::Absolute | Measure::Relative | Measure::ResidualRelative => {}
    }
    match mm {
        MappingMethod::NearestNeighbor | MappingMethod::NearestProjection => {}
    }
    match c {
        Constraint::Consistent | Constraint::Conservative => {}
    }
}

/// As above, for the acceleration's enums.
#[allow(dead_code)]
fn every_acceleration_variant_is_listed(
    a: &AccelerationConfig,
    f: &FilterConfig,
    p: &PreconditionerConfig,
    r: &RestartConfig,
) {
    match a {
        AccelerationConfig::None
        | AccelerationConfig::Constant { .. }
        | AccelerationConfig::Aitken { .. }
        | AccelerationConfig::IqnIls { .. }
        | AccelerationConfig::IqnImvj(_) => {}
    }
    match f {
        FilterConfig::None | FilterConfig::Qr1 { .. } | FilterConfig::Qr2 { .. } | FilterConfig::Qr3 { .. } => {}
    }
    match r {
        RestartConfig::None
        | RestartConfig::Zero { .. }
        | RestartConfig::LeastSquares { .. }
        | RestartConfig::Svd { .. } => {}
    }
    match p {
        PreconditionerConfig::Constant { .. }
        | PreconditionerConfig::Value { .. }
        | PreconditionerConfig::Residual { .. }
        | PreconditionerConfig::ResidualSum { .. } => {}
    }
}

/// Fully populated coupling tables: every optional field set, every enum variant somewhere.
fn coupling_configs() -> Vec<CouplingConfig> {
    let criterion =
        |data: &str, measure| ConvergenceCriterion { data: data.to_string(), measure, limit: 1e-5, suffices: true };
    let exchange = |data: &str, from: &str, to: &str, mapping, constraint| ExchangeConfig {
        data: data.to_string(),
        from: from.to_string(),
        to: to.to_string(),
        mapping,
        constraint,
        substeps: false,
        waveform_degree: 2,
    };
    let mut all = Vec::new();
    for (i, acceleration) in accelerations().into_iter().enumerate() {
        let schemes = schemes();
        all.push(CouplingConfig {
            scheme: schemes[i % schemes.len()],
            first: Some("fluid".to_string()),
            window: 0.01,
            max_iterations: std::num::NonZeroU32::new(40).expect("40 > 0"),
            min_iterations: std::num::NonZeroU32::new(2).expect("2 > 0"),
            on_max_iterations: if i % 2 == 0 { OnMaxIterations::Error } else { OnMaxIterations::Accept },
            extrapolation: if i % 2 == 0 { Extrapolation::Constant } else { Extrapolation::Linear },
            convergence: vec![
                criterion("pressure", Measure::Relative),
                criterion("cross-section", Measure::Absolute),
                criterion("cross-section", Measure::ResidualRelative),
            ],
            acceleration,
            exchange: vec![
                exchange("pressure", "fluid", "solid", MappingMethod::NearestNeighbor, Constraint::Consistent),
                exchange("cross-section", "solid", "fluid", MappingMethod::NearestProjection, Constraint::Conservative),
            ],
            timeout: 60.0,
        });
    }
    all
}

#[test]
fn every_field_of_the_coupler_config_types_is_documented() {
    let run =
        RunConfig { name: "reference".to_string(), end_time: 1.0, output_interval: Some(0.1), checkpoint_interval: 10 };
    let reference = reference();
    let mut keys = BTreeSet::new();
    for coupling in coupling_configs() {
        let mut scene = toml::Table::new();
        scene.insert("run".into(), toml::Value::try_from(&run).expect("serialize RunConfig"));
        scene.insert("coupling".into(), toml::Value::try_from(&coupling).expect("serialize CouplingConfig"));
        keys.extend(coupler_keys(&scene));
    }
    // The serialized configs are the ones the coupler reads back (the keys are real scene keys).
    let reread: CouplingConfig =
        toml::Value::try_from(&coupling_configs()[0]).expect("serialize").try_into().expect("deserialize");
    assert_eq!(reread, coupling_configs()[0]);
    for expected in ["coupling.acceleration.max_used_iterations", "coupling.convergence[].limit", "run.output_interval"]
    {
        assert!(keys.iter().any(|k| k.path == expected), "the collector finds {expected}");
    }
    let missing: BTreeMap<String, BTreeSet<String>> = keys
        .iter()
        .filter(|k| !reference.documents(k, |_| true))
        .map(|k| (k.to_string(), BTreeSet::from(["the coupler's RunConfig / CouplingConfig".to_string()])))
        .collect();
    fail_listing("fields of the coupler's config types", &missing);
}

#[test]
fn the_check_finds_an_undocumented_key() {
    // The test above can fail: a made-up key, kind or value is not found.
    let reference = reference();
    let documented =
        Key { path: "coupling.acceleration.max_used_iterations".into(), kind: Some("iqn-ils".into()), value: None };
    assert!(reference.documents(&documented, |_| true));
    for wrong in [
        Key { path: "coupling.acceleration.no_such_key".into(), kind: None, value: None },
        Key { path: "coupling.acceleration.max_used_iterations".into(), kind: Some("aitken".into()), value: None },
        Key { path: "coupling.scheme".into(), kind: None, value: Some("serial-sideways".into()) },
    ] {
        assert!(!reference.documents(&wrong, |_| true), "{wrong} is not documented");
    }
}

/// The key paths of a JSON object, nested objects joined with dots.
fn json_paths(prefix: &str, value: &serde_json::Value, out: &mut Vec<String>) {
    match value {
        serde_json::Value::Object(map) => map.iter().for_each(|(k, v)| json_paths(&join(prefix, k), v, out)),
        _ => out.push(prefix.to_string()),
    }
}

fn csv_header(file: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    text.lines().next().unwrap_or_default().split(',').map(str::to_string).collect()
}

#[test]
fn the_run_folder_doc_names_every_file_column_and_summary_key() {
    use coupler::acceleration::AccelerationStats;
    use coupler::observer::{notify, RunEvent, WindowOutcome, WindowRecord};
    use coupler::run_folder::RunFolder;
    use coupler::runner::Summary;
    use coupler::scheme::Timings;

    let doc_file = workspace_dir().join("docs/run-folder.md");
    let doc = std::fs::read_to_string(&doc_file).unwrap_or_else(|e| panic!("{}: {e}", doc_file.display()));
    let dir = std::env::temp_dir().join(format!("coupler-run-folder-doc-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // Scene- and participant-given names: documented as patterns, not one by one.
    let (measure, metric) = ("relative_pressure".to_string(), "fill_fraction".to_string());
    {
        let mut folder = RunFolder::create(&dir, "[run]\n").expect("run folder");
        let mut tell = |event: RunEvent<'_>| notify(&mut [&mut folder], &event, &mut [], None).expect("logs written");
        let window = protocol::TimeWindow { index: 0, start: 0.0, size: 0.01, iteration: 1 };
        tell(RunEvent::Started { measures: std::slice::from_ref(&measure), resumed: false });
        tell(RunEvent::Iterated { window, measures: &[1e-6], converged: true });
        let record = WindowRecord {
            window,
            iterations: 1,
            total_iterations: 1,
            outcome: WindowOutcome::Converged,
            stats: AccelerationStats::default(),
            metrics: vec![(metric.clone(), 0.5)],
        };
        tell(RunEvent::Accepted(&record));
    }
    let summary = Summary {
        status: "completed".into(),
        wall_time_s: 1.0,
        windows: 1,
        total_iterations: 1,
        mean_iterations: 1.0,
        max_iterations: 1,
        timings: Timings {
            mapping_s: 0.1,
            acceleration_s: 0.1,
            convergence_s: 0.1,
            exchange_s: 0.1,
            window_end_s: 0.1,
            output_s: 0.1,
            participant_compute_s: vec![0.4, 0.4],
        },
        results: serde_json::Map::new(),
    };
    std::fs::write(dir.join("summary.json"), serde_json::to_string(&summary).expect("json")).expect("write summary");

    let mut names: Vec<String> = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("run folder") {
        let path = entry.expect("entry").path();
        let name = path.file_name().expect("name").to_string_lossy().into_owned();
        names.push(if path.is_dir() { format!("{name}/") } else { name });
    }
    for csv in ["series.csv", "iterations.csv", "convergence.csv"] {
        names.extend(csv_header(&dir.join(csv)).into_iter().filter(|c| *c != measure && *c != metric));
    }
    json_paths("", &serde_json::to_value(&summary).expect("json"), &mut names);
    assert!(names.iter().any(|n| n == "timings.exchange_s"), "nested summary keys are collected: {names:?}");
    assert!(names.iter().any(|n| n == "qn_columns"), "iterations.csv columns are collected: {names:?}");

    let missing: Vec<&String> = names.iter().filter(|n| !doc.contains(&format!("`{n}`"))).collect();
    assert!(
        missing.is_empty(),
        "docs/run-folder.md does not name (as `code`) these files, columns or keys: {missing:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
