//! Mappings between non-matching interface meshes.
