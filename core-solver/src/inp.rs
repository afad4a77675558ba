//! Reading meshes from Abaqus/CalculiX input files (`.inp`).
//!
//! The file is first split into keyword blocks (`*KEYWORD, PARAM=VALUE, ...` followed by
//! comma-separated data lines; `**` starts a comment), then the blocks that define the mesh are
//! interpreted: `*NODE`, `*ELEMENT` (CPE8/CPE8R -> quad8, C3D20/C3D20R -> hex20, C3D10 -> tet10)
//! and `*NSET`
//! (plain lists or `GENERATE`). Other keywords (materials, steps) are skipped. Every error names
//! the line.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use crate::mesh::Mesh;
use crate::shape::ElementKind;

/// Why a mesh file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InpError {
    #[error("cannot read: {0}")]
    Io(String),
    #[error("line {line}: {reason}")]
    Syntax { line: usize, reason: String },
    #[error("no *ELEMENT block with a supported type (CPE8, CPE8R, C3D20, C3D20R, C3D10)")]
    NoElements,
}

/// One `*KEYWORD` with its parameters and data lines.
#[derive(Debug, Clone)]
struct Block {
    keyword: String,
    params: BTreeMap<String, String>,
    line: usize,
    rows: Vec<(usize, Vec<String>)>,
}

fn split_blocks(text: &str) -> Result<Vec<Block>, InpError> {
    let mut blocks: Vec<Block> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let s = raw.trim();
        if s.is_empty() || s.starts_with("**") {
            continue;
        }
        if let Some(head) = s.strip_prefix('*') {
            let mut parts = head.split(',').map(str::trim);
            let keyword = parts.next().unwrap_or_default().to_ascii_uppercase();
            let mut params = BTreeMap::new();
            for p in parts.filter(|p| !p.is_empty()) {
                let (k, v) = p.split_once('=').unwrap_or((p, ""));
                params.insert(k.trim().to_ascii_uppercase(), v.trim().to_string());
            }
            blocks.push(Block { keyword, params, line, rows: Vec::new() });
        } else {
            let block = blocks
                .last_mut()
                .ok_or_else(|| InpError::Syntax { line, reason: "data line before the first *KEYWORD".into() })?;
            let fields = s.split(',').map(|f| f.trim().to_string()).filter(|f| !f.is_empty()).collect();
            block.rows.push((line, fields));
        }
    }
    Ok(blocks)
}

fn int(line: usize, s: &str) -> Result<i64, InpError> {
    s.parse().map_err(|_| InpError::Syntax { line, reason: format!("'{s}' is not an integer") })
}

fn float(line: usize, s: &str) -> Result<f64, InpError> {
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| InpError::Syntax { line, reason: format!("'{s}' is not a finite number") })
}

fn element_kind(line: usize, name: &str) -> Result<ElementKind, InpError> {
    match name.to_ascii_uppercase().as_str() {
        "CPE8" | "CPE8R" => Ok(ElementKind::Quad8),
        "C3D20" | "C3D20R" => Ok(ElementKind::Hex20),
        "C3D10" => Ok(ElementKind::Tet10),
        other => Err(InpError::Syntax {
            line,
            reason: format!("element type '{other}' is not supported; allowed: CPE8, CPE8R, C3D20, C3D20R, C3D10"),
        }),
    }
}

/// Parses the mesh part of an input deck held in memory.
pub fn parse_mesh(text: &str) -> Result<Mesh, InpError> {
    let blocks = split_blocks(text)?;
    let mut coords = Vec::new();
    let mut node_index: HashMap<i64, usize> = HashMap::new();
    let mut dim = 2;
    for b in blocks.iter().filter(|b| b.keyword == "NODE") {
        for (line, f) in &b.rows {
            if f.len() < 3 || f.len() > 4 {
                return Err(InpError::Syntax { line: *line, reason: "a node line is: id, x, y[, z]".into() });
            }
            let id = int(*line, &f[0])?;
            let mut c = [0.0; 3];
            for (k, v) in f[1..].iter().enumerate() {
                c[k] = float(*line, v)?;
            }
            if f.len() == 4 && c[2] != 0.0 {
                dim = 3;
            }
            if node_index.insert(id, coords.len()).is_some() {
                return Err(InpError::Syntax { line: *line, reason: format!("node {id} defined twice") });
            }
            coords.push(c);
        }
    }
    let mut kind: Option<ElementKind> = None;
    let mut connectivity = Vec::new();
    let mut element_ids = Vec::new();
    for b in blocks.iter().filter(|b| b.keyword == "ELEMENT") {
        let ty = b
            .params
            .get("TYPE")
            .ok_or_else(|| InpError::Syntax { line: b.line, reason: "*ELEMENT without TYPE=".into() })?;
        let k = element_kind(b.line, ty)?;
        if kind.is_some_and(|prev| prev != k) {
            return Err(InpError::Syntax { line: b.line, reason: "mixed element families in one mesh".into() });
        }
        kind = Some(k);
        // An element's id and nodes may continue over several lines.
        let mut pending: Vec<(usize, String)> = Vec::new();
        for (line, f) in &b.rows {
            pending.extend(f.iter().map(|v| (*line, v.clone())));
            while pending.len() > k.node_count() {
                let rest = pending.split_off(k.node_count() + 1);
                let (id_line, id) = &pending[0];
                element_ids.push(u64::try_from(int(*id_line, id)?).unwrap_or(0));
                for (l, v) in pending.iter().skip(1) {
                    let id = int(*l, v)?;
                    let n = node_index.get(&id).ok_or_else(|| InpError::Syntax {
                        line: *l,
                        reason: format!("element uses undefined node {id}"),
                    })?;
                    connectivity.push(*n);
                }
                pending = rest;
            }
        }
        if let Some((line, _)) = pending.first() {
            return Err(InpError::Syntax {
                line: *line,
                reason: format!("incomplete element: a {ty} needs {} nodes", k.node_count()),
            });
        }
    }
    let kind = kind.ok_or(InpError::NoElements)?;
    if kind.dim() == 2 && dim == 3 {
        return Err(InpError::Syntax { line: 1, reason: "2D elements with nodes off the plane z = 0".into() });
    }
    let mut node_sets: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for b in blocks.iter().filter(|b| b.keyword == "NSET") {
        let name = b
            .params
            .get("NSET")
            .ok_or_else(|| InpError::Syntax { line: b.line, reason: "*NSET without NSET=".into() })?;
        let set = node_sets.entry(name.clone()).or_default();
        let generate = b.params.contains_key("GENERATE");
        for (line, f) in &b.rows {
            let ids: Vec<i64> = if generate {
                let v = f.iter().map(|s| int(*line, s)).collect::<Result<Vec<_>, _>>()?;
                match v.as_slice() {
                    [a, z] => (*a..=*z).collect(),
                    [a, z, step] if *step > 0 => (*a..=*z).step_by(*step as usize).collect(),
                    _ => {
                        return Err(InpError::Syntax {
                            line: *line,
                            reason: "GENERATE needs: first, last[, step > 0]".into(),
                        })
                    }
                }
            } else {
                f.iter().map(|s| int(*line, s)).collect::<Result<_, _>>()?
            };
            for id in ids {
                let n = node_index.get(&id).ok_or_else(|| InpError::Syntax {
                    line: *line,
                    reason: format!("node set uses undefined node {id}"),
                })?;
                set.push(*n);
            }
        }
    }
    Ok(Mesh { kind, coords, connectivity, node_sets, element_ids })
}

/// Reads a mesh from an `.inp` file.
pub fn read_mesh(path: &Path) -> Result<Mesh, InpError> {
    let text = std::fs::read_to_string(path).map_err(|e| InpError::Io(e.to_string()))?;
    parse_mesh(&text)
}
