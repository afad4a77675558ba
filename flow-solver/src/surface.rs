//! The preform's face on the core: a surface mesh (first-order triangles and quads in 3D, a
//! polyline in 2D) with named physical groups, read from a Gmsh MSH 4.1 file or made as the
//! structured base of today's box. [`crate::layered`] extrudes it into layers of cells.
//!
//! Orientation: an element's node order defines its normal (right-hand rule in 3D; in 2D the
//! segment a -> b has the normal of its direction turned by +90 degrees about z). The layers grow
//! along that normal, so the elements of a surface must be oriented consistently (Gmsh orients
//! the elements of a surface with the surface's normal).

use std::collections::{BTreeMap, BTreeSet, HashMap};

use mshio::{ElementType, MshFile};

use crate::mesh::{cross, dot, norm, scale, sub, Vec3};

/// A surface element: its nodes in order (2 for a segment, 3 for a triangle, 4 for a quad).
pub type Element = Vec<usize>;

/// A physical group of the surface mesh: the surface nodes of its elements, and which surface
/// elements it holds when it has the surface's own dimension (a zone, an area gate).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Group {
    /// Dimension of the group's entities (0 point, 1 line, 2 surface).
    pub dim: usize,
    pub nodes: Vec<usize>,
    pub elements: Vec<usize>,
    /// The line segments of a 1D group on a 3D surface (node pairs).
    pub segments: Vec<[usize; 2]>,
}

/// A surface mesh; `dim` is the dimension of the layered mesh made from it (2: a polyline in
/// the x-y plane, 3: triangles and quads).
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    pub dim: usize,
    pub nodes: Vec<Vec3>,
    pub elements: Vec<Element>,
    pub groups: BTreeMap<String, Group>,
}

/// Why a surface mesh cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SurfaceError {
    #[error("cannot read: {0}")]
    Io(String),
    #[error("not a valid MSH 4.1 file: {0}")]
    Parse(String),
    #[error("{0}")]
    Content(String),
    #[error("element {element} (Gmsh tag {tag}) is degenerate or inverted: its area is {area:e} m^2 while its neighbours face the other way or its corners coincide")]
    Degenerate { element: usize, tag: u64, area: f64 },
    #[error(
        "elements {first} and {second} (Gmsh tags on a read mesh) share the edge between nodes {a} and {b} in the same direction: the surface is not \
         consistently oriented (reverse one of its parts, e.g. `ReverseMesh` in Gmsh)"
    )]
    Orientation { first: usize, second: usize, a: usize, b: usize },
    #[error(
        "the edge between nodes {a} and {b} belongs to {count} elements: a preform surface is a manifold (at most 2)"
    )]
    NonManifold { a: usize, b: usize, count: usize },
}

impl Surface {
    /// The structured base of a box preform: `nx` segments along x at height `bottom` (2D), or
    /// `nx` x `nz` quads in the plane y = `bottom` over x in [0, length], z in [0, width] (3D),
    /// all with the normal +y. Nodes in interface order i + (nx + 1) k.
    pub fn structured(dim: usize, nx: usize, nz: usize, length: f64, width: f64, bottom: f64) -> Surface {
        let layers_z = if dim == 2 { 1 } else { nz + 1 };
        let node = |i: usize, k: usize| i + (nx + 1) * k;
        let nodes = (0..layers_z)
            .flat_map(|k| (0..=nx).map(move |i| (i, k)))
            .map(|(i, k)| {
                let z = if dim == 2 { 0.0 } else { width * k as f64 / nz as f64 };
                [length * i as f64 / nx as f64, bottom, z]
            })
            .collect();
        let elements = if dim == 2 {
            (0..nx).map(|i| vec![node(i, 0), node(i + 1, 0)]).collect()
        } else {
            // (i, k), (i, k+1), (i+1, k+1), (i+1, k): normal (x-step) x (z-step) turned to +y
            (0..nz)
                .flat_map(|k| {
                    (0..nx).map(move |i| vec![node(i, k), node(i, k + 1), node(i + 1, k + 1), node(i + 1, k)])
                })
                .collect()
        };
        Surface { dim, nodes, elements, groups: BTreeMap::new() }
    }

    /// Area vector of element `e` (in 2D: per unit width, in the x-y plane).
    pub fn element_area_vector(&self, e: usize) -> Vec3 {
        let p = |k: usize| self.nodes[self.elements[e][k]];
        match self.elements[e].len() {
            2 => {
                let t = sub(p(1), p(0));
                [-t[1], t[0], 0.0]
            }
            3 => scale(cross(sub(p(1), p(0)), sub(p(2), p(0))), 0.5),
            _ => scale(cross(sub(p(2), p(0)), sub(p(3), p(1))), 0.5),
        }
    }

    /// Unit normal at each node: the area-weighted mean of its elements' normals (averaged
    /// node normals, so that node columns are shared by all the elements around a node).
    pub fn node_normals(&self) -> Vec<Vec3> {
        let mut sum = vec![[0.0; 3]; self.nodes.len()];
        for e in 0..self.elements.len() {
            let a = self.element_area_vector(e);
            for &n in &self.elements[e] {
                for d in 0..3 {
                    sum[n][d] += a[d];
                }
            }
        }
        sum.into_iter().map(|s| scale(s, 1.0 / norm(s).max(f64::MIN_POSITIVE))).collect()
    }

    /// Edges of the surface's elements (in 2D the nodes, as 1-node "edges"): each with the
    /// elements on it, the first one being the element that runs it in its stored direction.
    pub fn edges(&self) -> Result<Vec<Edge>, SurfaceError> {
        let mut index: HashMap<(usize, usize), usize> = HashMap::new();
        let mut edges: Vec<Edge> = Vec::new();
        for (e, el) in self.elements.iter().enumerate() {
            let sides: Vec<(usize, usize)> = if self.dim == 2 {
                // the end node of a segment faces along it, the start node against it
                vec![(el[1], usize::MAX), (el[0], usize::MAX - 1)]
            } else {
                (0..el.len()).map(|k| (el[k], el[(k + 1) % el.len()])).collect()
            };
            for (a, b) in sides {
                let key = if self.dim == 2 { (a, 0) } else { (a.min(b), a.max(b)) };
                let &mut slot = index.entry(key).or_insert_with(|| {
                    edges.push(Edge { nodes: [a, b], elements: Vec::new() });
                    edges.len() - 1
                });
                let edge = &mut edges[slot];
                if let Some(&first) = edge.elements.first() {
                    // a shared edge is run the other way by the second element
                    if edge.nodes == [a, b] {
                        return Err(SurfaceError::Orientation { first, second: e, a, b });
                    }
                    if edge.elements.len() == 2 {
                        return Err(SurfaceError::NonManifold { a: key.0, b: key.1, count: 3 });
                    }
                }
                edge.elements.push(e);
            }
        }
        Ok(edges)
    }
}

/// An edge of the surface: `nodes` as run by `elements[0]`; one element on the boundary, two
/// inside. In 2D `nodes[0]` is the node and `nodes[1]` tells whether it ends (usize::MAX) or
/// starts (usize::MAX - 1) `elements[0]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Edge {
    pub nodes: [usize; 2],
    pub elements: Vec<usize>,
}

/// `$PhysicalNames`: (dim, tag) -> name. mshio skips this section; it is ASCII even in binary
/// files: a count, then lines `dim tag "name"`.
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
    }
    groups
}

/// Parses a surface from the bytes of an MSH 4.1 file: triangles (type 2) and quads (type 3)
/// make a 3D preform's base, or, without them, segments (type 1) in the plane z = 0 a 2D one.
pub fn parse_surface(bytes: &[u8]) -> Result<Surface, SurfaceError> {
    // mshio 0.4 panics on some damaged headers; a bad file must be an error, never a crash
    let parsed = std::panic::catch_unwind(|| mshio::parse_msh_bytes(bytes))
        .map_err(|_| SurfaceError::Parse("the MSH parser gave up on this file (damaged header or section)".into()))?;
    let msh = parsed.map_err(|e| SurfaceError::Parse(e.to_string().lines().take(6).collect::<Vec<_>>().join("; ")))?;
    let nodes = msh.data.nodes.as_ref().ok_or_else(|| SurfaceError::Content("no $Nodes section".into()))?;
    let blocks =
        &msh.data.elements.as_ref().ok_or_else(|| SurfaceError::Content("no $Elements section".into()))?.element_blocks;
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
            None => (0..block.nodes.len() as u64).map(|i| nodes.min_node_tag + coords.len() as u64 + i).collect(),
        };
        for (tag, n) in tags.into_iter().zip(&block.nodes) {
            index.insert(tag, coords.len());
            coords.push([n.x, n.y, n.z]);
        }
    }
    let dim = if blocks.iter().any(|b| matches!(b.element_type, ElementType::Tri3 | ElementType::Qua4)) {
        3
    } else if blocks.iter().any(|b| b.element_type == ElementType::Lin2) {
        2
    } else {
        return Err(SurfaceError::Content(
            "no first-order triangles (type 2), quadrangles (type 3) or, for a 2D strip, segments (type 1)".into(),
        ));
    };
    let base_dim = dim as i32 - 1;
    let node = |tag: u64| {
        index.get(&tag).copied().ok_or_else(|| SurfaceError::Content(format!("an element uses undefined node {tag}")))
    };
    let names = physical_names(bytes);
    let entity = entity_groups(&msh);
    let mut elements: Vec<Element> = Vec::new();
    let mut element_tags = Vec::new();
    let mut groups: BTreeMap<String, Group> = BTreeMap::new();
    for block in &blocks[..] {
        let first = elements.len();
        if block.entity_dim == base_dim {
            if !matches!(block.element_type, ElementType::Tri3 | ElementType::Qua4 | ElementType::Lin2) {
                return Err(SurfaceError::Content(format!(
                    "element type {:?} is not supported on the preform's base; allowed: Tri3, Qua4 (3D) or Lin2 (2D), first order",
                    block.element_type
                )));
            }
            for el in &block.elements {
                elements.push(el.nodes.iter().map(|&t| node(t)).collect::<Result<Vec<_>, _>>()?);
                element_tags.push(el.element_tag);
            }
        }
        for &g in entity.get(&(block.entity_dim, block.entity_tag)).into_iter().flatten() {
            let name = names.get(&(block.entity_dim, g)).cloned().unwrap_or_else(|| format!("physical-{g}"));
            let group = groups
                .entry(name)
                .or_insert_with(|| Group { dim: block.entity_dim.max(0) as usize, ..Group::default() });
            for el in &block.elements {
                for &t in &el.nodes {
                    group.nodes.push(node(t)?);
                }
            }
            if block.entity_dim == base_dim {
                group.elements.extend(first..elements.len());
            } else if block.entity_dim == 1 && block.element_type == ElementType::Lin2 {
                for el in &block.elements {
                    if let [a, b] = el.nodes[..] {
                        group.segments.push([node(a)?, node(b)?]);
                    }
                }
            }
        }
    }
    if dim == 2 {
        if let Some(n) = coords.iter().position(|c| c[2] != 0.0) {
            return Err(SurfaceError::Content(format!(
                "a 2D strip's polyline lies in the plane z = 0; node {} has z = {}",
                n + 1,
                coords[n][2]
            )));
        }
    }
    for g in groups.values_mut() {
        g.nodes.sort_unstable();
        g.nodes.dedup();
    }
    // drop nodes no base element uses (geometry points, other dimensions), keeping file order
    let used: BTreeSet<usize> = elements.iter().flatten().copied().collect();
    let renumber: HashMap<usize, usize> = used.iter().enumerate().map(|(new, &old)| (old, new)).collect();
    let surface = Surface {
        dim,
        nodes: used.iter().map(|&n| coords[n]).collect(),
        elements: elements.into_iter().map(|el| el.into_iter().map(|n| renumber[&n]).collect()).collect(),
        groups: groups
            .into_iter()
            .map(|(name, g)| {
                let nodes = g.nodes.iter().filter_map(|n| renumber.get(n).copied()).collect();
                let segments =
                    g.segments.iter().filter_map(|s| Some([*renumber.get(&s[0])?, *renumber.get(&s[1])?])).collect();
                (name, Group { nodes, segments, ..g })
            })
            .collect(),
    };
    check_elements(&surface, &element_tags)?;
    Ok(surface)
}

/// Every element has a positive area and faces the same way as the surface around it: its
/// normal agrees (positive dot product) with the averaged normals at its nodes.
fn check_elements(s: &Surface, tags: &[u64]) -> Result<(), SurfaceError> {
    // name elements by their Gmsh tags, which the user can find in the mesh file
    s.edges().map_err(|e| match e {
        SurfaceError::Orientation { first, second, a, b } => {
            SurfaceError::Orientation { first: tags[first] as usize, second: tags[second] as usize, a, b }
        }
        other => other,
    })?;
    let normals = s.node_normals();
    let size = s.nodes.iter().fold(0.0f64, |m, p| m.max(norm(*p)));
    for e in 0..s.elements.len() {
        let a = s.element_area_vector(e);
        let area = norm(a);
        let scale_area = if s.dim == 2 { size } else { size * size };
        let inverted = s.elements[e].iter().any(|&n| dot(a, normals[n]) <= 0.0);
        if area <= 1e-12 * scale_area || inverted {
            return Err(SurfaceError::Degenerate { element: e, tag: tags[e], area });
        }
    }
    Ok(())
}

/// Reads a surface from an `.msh` file.
pub fn read_surface(path: &std::path::Path) -> Result<Surface, SurfaceError> {
    let bytes = std::fs::read(path).map_err(|e| SurfaceError::Io(e.to_string()))?;
    parse_surface(&bytes)
}
