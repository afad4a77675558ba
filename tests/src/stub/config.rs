//! Scene keys of the `stub` program (`[participants.NAME] program = "stub"`).

use std::path::PathBuf;

use serde::Deserialize;

/// The stub's whole table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StubConfig {
    /// The one interface mesh.
    pub mesh: MeshSpec,
    /// Fields the stub reads (announced so the coupler sends them). Default: none.
    #[serde(default)]
    pub read: Vec<FieldDecl>,
    /// The field the stub writes (exactly one).
    pub write: Vec<FieldDecl>,
    /// How the written values are computed.
    pub model: ModelSpec,
    /// Failures to inject, for fault tests. Default: none.
    #[serde(default)]
    pub faults: FaultSpec,
    /// Value of the written field before the first window, one per component (the same at
    /// every vertex), e.g. `[1.0]` for the tube's cross-section. Default: no initial data.
    #[serde(default)]
    pub initial: Option<Vec<f64>>,
}

/// A read or written field: `{ name = "force", components = 2 }`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldDecl {
    pub name: String,
    /// 1 (scalar) or the mesh dimension (vector). Default 1.
    #[serde(default = "one")]
    pub components: u8,
}

fn one() -> u8 {
    1
}

fn default_mesh_name() -> String {
    "stub-nodes".to_string()
}

/// Which face of an axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum Face {
    #[serde(rename = "-x")]
    MinusX,
    #[serde(rename = "+x")]
    PlusX,
    #[serde(rename = "-y")]
    MinusY,
    #[serde(rename = "+y")]
    PlusY,
    #[serde(rename = "-z")]
    MinusZ,
    #[serde(rename = "+z")]
    PlusZ,
}

impl Face {
    /// (normal axis, whether the face is at the box's max along it).
    pub fn axis(self) -> (usize, bool) {
        match self {
            Face::MinusX => (0, false),
            Face::PlusX => (0, true),
            Face::MinusY => (1, false),
            Face::PlusY => (1, true),
            Face::MinusZ => (2, false),
            Face::PlusZ => (2, true),
        }
    }
}

/// The interface mesh. Every kind takes `name` (default "stub-nodes").
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MeshSpec {
    /// `vertices` equally spaced points from `start` to `end` (2 or 3 coordinates, m), with Edges.
    Line {
        #[serde(default = "default_mesh_name")]
        name: String,
        start: Vec<f64>,
        end: Vec<f64>,
        vertices: usize,
    },
    /// A point cloud (no elements): `coords = [[x, y], ...]` or `[[x, y, z], ...]` (m).
    Points {
        #[serde(default = "default_mesh_name")]
        name: String,
        coords: Vec<Vec<f64>>,
    },
    /// One face of the box `min`..`max` (m, 3D) as a structured grid of Quads with `cells`
    /// divisions along the face's two in-plane axes (in x, y, z order; e.g. x and z for "+y").
    BoxFace {
        #[serde(default = "default_mesh_name")]
        name: String,
        min: [f64; 3],
        max: [f64; 3],
        /// "-x", "+x", "-y", "+y", "-z" or "+z".
        face: Face,
        cells: [usize; 2],
    },
}

/// One expression for every component, or one per component.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ExpressionSpec {
    One(String),
    PerComponent(Vec<String>),
}

/// How the stub computes its written field.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ModelSpec {
    /// Lumped elastic bed (the foam core's stand-in, compliance = h / M_oed). Reading a
    /// pressure (one component, Pa, positive into the bed; map it consistently) and writing a
    /// vector displacement: -compliance * p * n, n the mesh's outward normal (a box face's, or a
    /// 2D line's direction turned counter-clockwise). Exact for a uniform pressure on any
    /// sender's mesh. Reading a field of the written field's shape (a force): written value =
    /// compliance * read value / tributary measure of the vertex, for every component; a force
    /// in -y under pressure gives a displacement of -compliance * p in y, but only where the
    /// sender lumped its forces over the bed's own tributary measures: half the adjacent edge
    /// lengths (Edges; per metre of width in 2D), a quarter of the adjacent quad areas (Quads)
    /// or a third of the adjacent triangle areas.
    SpringBed {
        /// m/Pa (displacement per pressure), >= 0.
        compliance: f64,
    },
    /// Writes `values` (one per component) or `expression` (in t = window end (s) and the
    /// vertex coordinates x, y, z (m)) whatever it reads.
    Prescribed {
        #[serde(default)]
        values: Option<Vec<f64>>,
        #[serde(default)]
        expression: Option<ExpressionSpec>,
    },
    /// Writes expression(u, t, x, y, z) with u the read value at the same vertex and component.
    Function { expression: ExpressionSpec },
    /// Replays a CSV file (relative paths: to the scene's folder): a `time_s` column, then one
    /// column per vertex value, linearly interpolated at the window end.
    Replay { file: PathBuf },
}

/// Failures to inject at a 0-based window index (at every iteration of that window).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// `advance` returns ParticipantError::Failed naming the window.
    pub error_at_window: Option<u64>,
    /// The process exits at once with `exit_code`.
    pub exit_at_window: Option<u64>,
    /// Exit code for `exit_at_window`. Default 3.
    pub exit_code: Option<i32>,
    /// The first written value is NaN.
    pub nan_at_window: Option<u64>,
    /// The written field is one value short of the announced vertex count.
    pub short_write_at_window: Option<u64>,
    /// `advance` never returns.
    pub hang_at_window: Option<u64>,
    /// The process aborts (SIGABRT).
    pub abort_at_window: Option<u64>,
}
