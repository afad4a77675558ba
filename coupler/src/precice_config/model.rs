//! What the coupler takes from a preCICE v3 configuration: plain data, every item with the
//! line it came from so that later checks can name it.

/// Where an item was in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Line(pub u32);

/// `<data:scalar>` or `<data:vector>`.
#[derive(Debug, Clone, PartialEq)]
pub struct DataDecl {
    pub name: String,
    pub vector: bool,
    /// preCICE's `waveform-degree` (default 1): 0 is constant over a window.
    pub waveform_degree: u32,
    pub line: Line,
}

/// `<mesh>`.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshDecl {
    pub name: String,
    pub dimensions: u8,
    pub uses: Vec<String>,
    pub line: Line,
}

/// `<read-data>` or `<write-data>` of a participant.
#[derive(Debug, Clone, PartialEq)]
pub struct DataAccess {
    pub data: String,
    pub mesh: String,
    pub line: Line,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MappingKind {
    NearestNeighbor,
    NearestProjection,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    Read,
    Write,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MappingConstraint {
    Consistent,
    Conservative,
}

/// `<mapping:...>` of a participant.
#[derive(Debug, Clone, PartialEq)]
pub struct MappingDecl {
    pub kind: MappingKind,
    pub direction: Direction,
    pub from: String,
    pub to: String,
    pub constraint: MappingConstraint,
    pub line: Line,
}

/// `<participant>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticipantDecl {
    pub name: String,
    pub provides: Vec<String>,
    /// (mesh, from participant)
    pub receives: Vec<(String, String)>,
    pub reads: Vec<DataAccess>,
    pub writes: Vec<DataAccess>,
    pub mappings: Vec<MappingDecl>,
    pub line: Line,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SchemeKind {
    SerialExplicit,
    ParallelExplicit,
    SerialImplicit,
    ParallelImplicit,
}

impl SchemeKind {
    pub fn is_implicit(self) -> bool {
        matches!(self, SchemeKind::SerialImplicit | SchemeKind::ParallelImplicit)
    }
    /// The scene's name of the scheme.
    pub fn scene_name(self) -> &'static str {
        match self {
            SchemeKind::SerialExplicit => "serial-explicit",
            SchemeKind::ParallelExplicit => "parallel-explicit",
            SchemeKind::SerialImplicit => "serial-implicit",
            SchemeKind::ParallelImplicit => "parallel-implicit",
        }
    }
}

/// `<exchange>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ExchangeDecl {
    pub data: String,
    pub mesh: String,
    pub from: String,
    pub to: String,
    pub initialize: bool,
    /// preCICE's `substeps` (default true): the writer's substep values travel to the reader.
    pub substeps: bool,
    pub line: Line,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeasureKind {
    Absolute,
    Relative,
    ResidualRelative,
}

/// `<...-convergence-measure>`.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasureDecl {
    pub kind: MeasureKind,
    pub data: String,
    pub limit: f64,
    pub suffices: bool,
    pub strict: bool,
    pub line: Line,
}

/// `<filter>` of IQN-ILS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FilterDecl {
    Qr1(f64),
    Qr2(f64),
    /// preCICE's default since 3.2: QR2's test, the factorization followed between columns.
    Qr3(f64),
}

/// `<preconditioner>` of IQN-ILS or Aitken.
#[derive(Debug, Clone, PartialEq)]
pub struct PreconditionerDecl {
    /// constant | value | residual | residual-sum
    pub kind: String,
    pub freeze_after: Option<u32>,
    pub update_on_threshold: Option<bool>,
}

/// `<acceleration:...>`.
#[derive(Debug, Clone, PartialEq)]
pub enum AccelerationDecl {
    Constant {
        relaxation: f64,
    },
    Aitken {
        initial_relaxation: Option<f64>,
        data: Vec<String>,
        preconditioner: Option<PreconditionerDecl>,
    },
    IqnIls {
        /// (data name, constant preconditioner scaling if given)
        data: Vec<(String, Option<f64>)>,
        initial_relaxation: Option<f64>,
        enforce_initial_relaxation: Option<bool>,
        max_used_iterations: Option<u32>,
        time_windows_reused: Option<u32>,
        filter: Option<FilterDecl>,
        preconditioner: Option<PreconditionerDecl>,
    },
}

/// `<coupling-scheme:...>`.
#[derive(Debug, Clone, PartialEq)]
pub struct SchemeDecl {
    pub kind: SchemeKind,
    pub first: String,
    pub second: String,
    pub max_time: f64,
    pub window: f64,
    pub max_iterations: Option<u32>,
    pub min_iterations: Option<u32>,
    pub exchanges: Vec<ExchangeDecl>,
    pub measures: Vec<MeasureDecl>,
    pub acceleration: Option<AccelerationDecl>,
    pub line: Line,
}

/// A whole configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct PreciceConfig {
    pub file: std::path::PathBuf,
    pub data: Vec<DataDecl>,
    pub meshes: Vec<MeshDecl>,
    pub participants: Vec<ParticipantDecl>,
    pub scheme: SchemeDecl,
    /// Tags read and ignored (m2n, log, profiling), with their line: the coupler logs a note.
    pub ignored: Vec<(String, Line)>,
}

impl PreciceConfig {
    pub fn participant(&self, name: &str) -> Option<&ParticipantDecl> {
        self.participants.iter().find(|p| p.name == name)
    }
    pub fn mesh(&self, name: &str) -> Option<&MeshDecl> {
        self.meshes.iter().find(|m| m.name == name)
    }
    pub fn data(&self, name: &str) -> Option<&DataDecl> {
        self.data.iter().find(|d| d.name == name)
    }
    /// Values per vertex of `data` on `mesh`: 1 for scalars, the mesh's dimensions for vectors.
    pub fn components(&self, data: &str, mesh: &str) -> Option<u8> {
        let d = self.data(data)?;
        let m = self.mesh(mesh)?;
        Some(if d.vector { m.dimensions } else { 1 })
    }
    /// Whether `participant` writes data that an exchange initializes (requires_initial_data).
    pub fn requires_initial_data(&self, participant: &str) -> bool {
        self.scheme.exchanges.iter().any(|e| e.initialize && e.from == participant)
    }
    /// The data that `participant` writes and an exchange initializes.
    pub fn initialized_data(&self, participant: &str) -> Vec<&str> {
        self.scheme
            .exchanges
            .iter()
            .filter(|e| e.initialize && e.from == participant)
            .map(|e| e.data.as_str())
            .collect()
    }
}
