//! Reading meshes from Gmsh MSH 4.1 files (ASCII or binary) with the `mshio` parser.
//!
//! Solid elements: second-order incomplete quadrangles (type 16, quad8; 2D in the plane z = 0),
//! hexahedra (type 17, hex20; Gmsh writes them with `Mesh.SecondOrderIncomplete = 1`) or
//! second-order tetrahedra (type 11, tet10: `gmsh -3 -order 2`).
//! Node sets: one per physical group, holding the nodes of its elements, named by
//! `$PhysicalNames` (or `physical-<tag>` without a name). A physical surface's 6-node triangles
//! or 8-node quadrangles hold all the nodes of the volume elements' faces on it, so the faces
//! found from its node set (Mesh::surface) are those triangles and quadrangles.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use mshio::{ElementType, MshFile};

use crate::mesh::Mesh;
use crate::shape::ElementKind;

/// Why a Gmsh file could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MshError {
    #[error("cannot read: {0}")]
    Io(String),
    #[error("not a valid MSH 4.1 file: {0}")]
    Parse(String),
    #[error("{0}")]
    Content(String),
}

/// Gmsh's hex20 node order differs from C3D20's: ours[k] = gmsh[HEX20_FROM_GMSH[k]].
const HEX20_FROM_GMSH: [usize; 20] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 13, 9, 16, 18, 19, 17, 10, 12, 14, 15];

/// Gmsh's tet10 puts the mid-edge node of edge 2-3 before that of 1-3; C3D10 the other way.
const TET10_FROM_GMSH: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 9, 8];

/// The solid element kind of a Gmsh element type, if the solver has shape functions for it.
fn solid_kind(ty: ElementType) -> Option<ElementKind> {
    match ty {
        ElementType::Qua8 => Some(ElementKind::Quad8),
        ElementType::Hex20 => Some(ElementKind::Hex20),
        ElementType::Tet10 => Some(ElementKind::Tet10),
        _ => None,
    }
}

/// Our node order from Gmsh's for one element.
fn from_gmsh_order(kind: ElementKind, coords: &[[f64; 3]], ids: Vec<usize>) -> Vec<usize> {
    match kind {
        ElementKind::Quad8 => counter_clockwise(coords, ids),
        ElementKind::Hex20 => HEX20_FROM_GMSH.iter().map(|&k| ids[k]).collect(),
        ElementKind::Tet10 => TET10_FROM_GMSH.iter().map(|&k| ids[k]).collect(),
    }
}

/// `$PhysicalNames`: (dim, tag) -> name. mshio skips this section, and it is ASCII even in
/// binary files: a count, then lines `dim tag "name"`.
fn physical_names(bytes: &[u8]) -> HashMap<(i32, i32), String> {
    let text = String::from_utf8_lossy(bytes);
    let mut names = HashMap::new();
    let Some(start) = text.find("$PhysicalNames") else { return names };
    let Some(end) = text[start..].find("$EndPhysicalNames") else { return names };
    for line in text[start..start + end].lines().skip(2) {
        let mut parts = line.splitn(3, char::is_whitespace);
        let (Some(d), Some(t), Some(n)) = (parts.next(), parts.next(), parts.next()) else { continue };
        if let (Ok(d), Ok(t)) = (d.parse(), t.parse()) {
            names.insert((d, t), n.trim().trim_matches('"').to_string());
        }
    }
    names
}

/// Physical tags of each entity (dim, tag).
fn entity_groups(msh: &MshFile<u64, i32, f64>) -> HashMap<(i32, i32), Vec<i32>> {
    let mut groups = HashMap::new();
    if let Some(e) = &msh.data.entities {
        for p in &e.points {
            groups.insert((0, p.tag), p.physical_tags.clone());
        }
        for c in &e.curves {
            groups.insert((1, c.tag), c.physical_tags.clone());
        }
        for s in &e.surfaces {
            groups.insert((2, s.tag), s.physical_tags.clone());
        }
        for v in &e.volumes {
            groups.insert((3, v.tag), v.physical_tags.clone());
        }
    }
    groups
}

/// Parses a mesh from the bytes of an MSH 4.1 file.
pub fn parse_mesh(bytes: &[u8]) -> Result<Mesh, MshError> {
    // mshio 0.4 panics on some damaged headers (an unwrap in its header parser); a bad file
    // must be an error, never a crash
    let parsed = std::panic::catch_unwind(|| mshio::parse_msh_bytes(bytes))
        .map_err(|_| MshError::Parse("the MSH parser gave up on this file (damaged header or section)".into()))?;
    let msh = parsed.map_err(|e| MshError::Parse(e.to_string().lines().take(6).collect::<Vec<_>>().join("; ")))?;
    let nodes = msh.data.nodes.as_ref().ok_or_else(|| MshError::Content("no $Nodes section".into()))?;
    let elements = msh.data.elements.as_ref().ok_or_else(|| MshError::Content("no $Elements section".into()))?;
    let mut coords = Vec::new();
    let mut index: HashMap<u64, usize> = HashMap::new();
    for block in &nodes.node_blocks {
        let tags: Vec<u64> = match &block.node_tags {
            Some(map) => {
                let mut t = vec![0; block.nodes.len()];
                for (&tag, &i) in map {
                    if let Some(slot) = t.get_mut(i) {
                        *slot = tag;
                    }
                }
                t
            }
            // Continuous numbering: tags run from min_node_tag in file order.
            None => (0..block.nodes.len() as u64).map(|i| nodes.min_node_tag + coords.len() as u64 + i).collect(),
        };
        for (tag, n) in tags.into_iter().zip(&block.nodes) {
            index.insert(tag, coords.len());
            coords.push([n.x, n.y, n.z]);
        }
    }
    let solid_dim = elements.element_blocks.iter().map(|b| b.entity_dim).max().unwrap_or(0);
    if !(2..=3).contains(&solid_dim) {
        return Err(MshError::Content(format!("no 2D or 3D elements (highest dimension {solid_dim})")));
    }
    let kind = solid_block_kind(elements, solid_dim)?;
    let node = |tag: u64| {
        index.get(&tag).copied().ok_or_else(|| MshError::Content(format!("an element uses undefined node {tag}")))
    };
    let names = physical_names(bytes);
    let groups = entity_groups(&msh);
    let mut connectivity = Vec::new();
    let mut element_ids = Vec::new();
    let mut node_sets: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for block in &elements.element_blocks {
        if block.entity_dim == solid_dim {
            for el in &block.elements {
                let ids = el.nodes.iter().map(|&t| node(t)).collect::<Result<Vec<_>, _>>()?;
                connectivity.extend(from_gmsh_order(kind, &coords, ids));
                element_ids.push(el.element_tag);
            }
        }
        for &group in groups.get(&(block.entity_dim, block.entity_tag)).into_iter().flatten() {
            let name = names.get(&(block.entity_dim, group)).cloned().unwrap_or_else(|| format!("physical-{group}"));
            let set = node_sets.entry(name).or_default();
            for el in &block.elements {
                for &t in &el.nodes {
                    set.push(node(t)?);
                }
            }
        }
    }
    if kind == ElementKind::Quad8 {
        if let Some(n) = coords.iter().position(|c| c[2] != 0.0) {
            return Err(MshError::Content(format!(
                "2D quadrangles need nodes in the plane z = 0; node {} has z = {}",
                n + 1,
                coords[n][2]
            )));
        }
    }
    for set in node_sets.values_mut() {
        set.sort_unstable();
        set.dedup();
    }
    Ok(Mesh { kind, coords, connectivity, node_sets, element_ids })
}

/// The one element kind of the blocks of the highest dimension: an error names the first
/// element of a type without shape functions, or of a second family.
fn solid_block_kind(elements: &mshio::Elements<u64, i32>, solid_dim: i32) -> Result<ElementKind, MshError> {
    let mut kind: Option<ElementKind> = None;
    for block in elements.element_blocks.iter().filter(|b| b.entity_dim == solid_dim) {
        let first = block.elements.first().map(|e| e.element_tag).unwrap_or(0);
        let k = solid_kind(block.element_type).ok_or_else(|| {
            MshError::Content(format!(
                "element {first} (entity {}) is of type {:?}, which has no shape functions here; allowed: Qua8 (2D), Hex20 or Tet10 (3D): \
                 mesh with `-order 2` (and Mesh.SecondOrderIncomplete = 1 for quadrangles/hexahedra)",
                block.entity_tag, block.element_type
            ))
        })?;
        if kind.is_some_and(|prev| prev != k) {
            return Err(MshError::Content(format!(
                "element {first} is a {k:?}, but the mesh also has {:?} elements; one element family per mesh",
                kind.unwrap_or(k)
            )));
        }
        kind = Some(k);
    }
    kind.ok_or_else(|| MshError::Content("no solid elements".into()))
}

/// Gmsh orients 2D elements with the surface normal; a surface facing -z gives clockwise quads,
/// which are renumbered counter-clockwise (corners 0,3,2,1 and mid-sides 7,6,5,4).
fn counter_clockwise(coords: &[[f64; 3]], ids: Vec<usize>) -> Vec<usize> {
    let c = |k: usize| coords[ids[k]];
    let (a, b, d) = (c(0), c(1), c(3));
    let area = (b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]);
    if area < 0.0 {
        [0, 3, 2, 1, 7, 6, 5, 4].iter().map(|&k| ids[k]).collect()
    } else {
        ids
    }
}

/// Reads a mesh from an `.msh` file.
pub fn read_mesh(path: &Path) -> Result<Mesh, MshError> {
    let bytes = std::fs::read(path).map_err(|e| MshError::Io(e.to_string()))?;
    parse_mesh(&bytes)
}
