//! Errors at the mapping boundary: bad meshes and mis-sized fields.

/// Why a mapping could not be built or applied. Every variant names the mesh or field at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MappingError {
    #[error("mesh '{mesh}' cannot be mapped: {reason}")]
    InvalidMesh { mesh: String, reason: String },

    #[error(
        "cannot map between mesh '{from}' (dim {from_dim}) and mesh '{to}' (dim {to_dim}): \
         both meshes must have the same dimension"
    )]
    DimensionMismatch { from: String, from_dim: u8, to: String, to_dim: u8 },

    #[error(
        "mesh '{empty}' has no vertices, so the {other_vertices} vertices of mesh '{other}' \
         have nothing to map to or from"
    )]
    EmptyMesh { empty: String, other: String, other_vertices: usize },

    #[error("mesh '{mesh}' (dim {dim}) has {kind} elements; nearest-projection allows {allowed}")]
    UnsupportedElements { mesh: String, dim: u8, kind: &'static str, allowed: &'static str },

    #[error("a field must have at least 1 component per vertex, got 0")]
    ZeroComponents,

    #[error(
        "{which} field has {len} values, expected {expected} \
         ({vertices} vertices x {components} components)"
    )]
    FieldLength { which: &'static str, len: usize, expected: usize, vertices: usize, components: usize },
}
