//! CalculiX (`ccx`) as a reference peer: the same model written as an input deck, run in a
//! folder, nodal displacements read back from the `.dat` file.

use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

use crate::model::Model;
use crate::shape::ElementKind;

/// Why a CalculiX run did not give displacements.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalculixError {
    #[error("cannot run '{program}': {reason} (install it with: apt-get install calculix-ccx)")]
    NotRunnable { program: String, reason: String },
    #[error("ccx failed (exit {code:?}): {tail}")]
    Failed { code: Option<i32>, tail: String },
    #[error("{file}: {reason}")]
    Output { file: String, reason: String },
}

/// Hyperelastic option of the deck: a compressible neo-Hookean solid under NLGEOM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DeckMaterial {
    Linear,
    /// CalculiX *HYPERELASTIC, NEO HOOKE with C10 = mu/2, D1 = 2/K, and geometric nonlinearity.
    NeoHookeNlgeom,
}

/// Numbers are written with 14 significant digits: ccx reads fields of at most 20 characters.
///
/// The input deck: nodes, elements (CPE8 or C3D20, thickness 1 in 2D), the elastic material,
/// every prescribed dof as *BOUNDARY, the nodal `forces` (full vector, N) as *CLOAD, and a
/// *NODE PRINT of U for all nodes.
pub fn deck(model: &Model, forces: &[f64], material: DeckMaterial) -> String {
    let mesh = &model.mesh;
    let dim = mesh.dim();
    let mut s = String::from("** written by core-solver\n*NODE, NSET=NALL\n");
    for (i, c) in mesh.coords.iter().enumerate() {
        let _ = writeln!(s, "{}, {:.13e}, {:.13e}, {:.13e}", i + 1, c[0], c[1], c[2]);
    }
    let ty = match mesh.kind {
        ElementKind::Quad8 => "CPE8",
        ElementKind::Hex20 => "C3D20",
        ElementKind::Tet10 => "C3D10",
    };
    let _ = writeln!(s, "*ELEMENT, TYPE={ty}, ELSET=EALL");
    for e in 0..mesh.element_count() {
        let ids: Vec<String> = mesh.element(e).iter().map(|n| (n + 1).to_string()).collect();
        // At most 16 entries per line; a trailing comma continues the element.
        let mut fields = vec![(e + 1).to_string()];
        fields.extend(ids);
        for (k, chunk) in fields.chunks(15).enumerate() {
            let more = (k + 1) * 15 < fields.len();
            let _ = writeln!(s, "{}{}", chunk.join(", "), if more { "," } else { "" });
        }
    }
    for (name, nodes) in &mesh.node_sets {
        let _ = writeln!(s, "*NSET, NSET={name}");
        for chunk in nodes.chunks(16) {
            let ids: Vec<String> = chunk.iter().map(|n| (n + 1).to_string()).collect();
            let _ = writeln!(s, "{}", ids.join(", "));
        }
    }
    let m = &model.material;
    s.push_str("*MATERIAL, NAME=FOAM\n");
    match material {
        DeckMaterial::Linear => {
            let _ = writeln!(s, "*ELASTIC\n{:.13e}, {:.13e}", m.e, m.nu);
        }
        DeckMaterial::NeoHookeNlgeom => {
            let bulk = m.e / (3.0 * (1.0 - 2.0 * m.nu));
            let _ = writeln!(s, "*HYPERELASTIC, NEO HOOKE\n{:.13e}, {:.13e}", 0.5 * m.mu(), 2.0 / bulk);
        }
    }
    s.push_str("*SOLID SECTION, ELSET=EALL, MATERIAL=FOAM\n");
    if dim == 2 {
        s.push_str("1.0\n");
    }
    s.push_str("*BOUNDARY\n");
    for dof in 0..model.dofs.total() {
        if let Some(v) = model.dofs.prescribed(dof) {
            let (node, c) = (dof / dim + 1, dof % dim + 1);
            let _ = writeln!(s, "{node}, {c}, {c}, {v:.13e}");
        }
    }
    match material {
        DeckMaterial::Linear => s.push_str("*STEP\n*STATIC\n"),
        DeckMaterial::NeoHookeNlgeom => s.push_str("*STEP, NLGEOM, INC=1000\n*STATIC\n0.05, 1.0, 1e-6, 0.1\n"),
    }
    s.push_str("*CLOAD\n");
    for (dof, f) in forces.iter().enumerate() {
        if *f != 0.0 && model.dofs.free(dof).is_some() {
            let _ = writeln!(s, "{}, {}, {f:.13e}", dof / dim + 1, dof % dim + 1);
        }
    }
    s.push_str("*NODE PRINT, NSET=NALL\nU\n*END STEP\n");
    s
}

/// Writes `job.inp` into `dir`, runs `ccx -i job` there (one thread), returns the displacement
/// (full vector, `dim` per node, node-major) of the last printed increment.
pub fn run(dir: &Path, deck: &str, dim: usize, nodes: usize) -> Result<Vec<f64>, CalculixError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| CalculixError::Output { file: dir.display().to_string(), reason: e.to_string() })?;
    let inp = dir.join("job.inp");
    std::fs::write(&inp, deck)
        .map_err(|e| CalculixError::Output { file: inp.display().to_string(), reason: e.to_string() })?;
    let out = Command::new("ccx")
        .args(["-i", "job"])
        .current_dir(dir)
        .env("OMP_NUM_THREADS", "1")
        .env("CCX_NPROC_EQUATION_SOLVER", "1")
        .output()
        .map_err(|e| CalculixError::NotRunnable { program: "ccx".into(), reason: e.to_string() })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() || stdout.contains("*ERROR") {
        let tail: String = stdout.lines().filter(|l| l.contains("ERROR")).take(5).collect::<Vec<_>>().join(" | ");
        return Err(CalculixError::Failed { code: out.status.code(), tail });
    }
    let dat = dir.join("job.dat");
    let text = std::fs::read_to_string(&dat)
        .map_err(|e| CalculixError::Output { file: dat.display().to_string(), reason: e.to_string() })?;
    parse_displacements(&text, dim, nodes)
        .map_err(|reason| CalculixError::Output { file: dat.display().to_string(), reason })
}

/// The last "displacements (vx,vy,vz)" block of a `.dat` file: rows "node vx vy vz".
pub fn parse_displacements(text: &str, dim: usize, nodes: usize) -> Result<Vec<f64>, String> {
    let start = text.rfind("displacements (vx,vy,vz)").ok_or("no displacement block")?;
    let mut u = vec![f64::NAN; dim * nodes];
    for line in text[start..].lines().skip(1) {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.is_empty() {
            continue;
        }
        let Ok(node) = f[0].parse::<usize>() else { break };
        if f.len() < 4 || node == 0 || node > nodes {
            // Nodes ccx adds when it expands 2D elements are not ours.
            continue;
        }
        for c in 0..dim {
            u[dim * (node - 1) + c] =
                f[1 + c].parse().map_err(|_| format!("bad value '{}' for node {node}", f[1 + c]))?;
        }
    }
    if let Some(missing) = u.iter().position(|v| v.is_nan()) {
        return Err(format!("no displacement for node {}", missing / dim + 1));
    }
    Ok(u)
}
