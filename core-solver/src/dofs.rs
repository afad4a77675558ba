//! Degrees of freedom: which are free (unknowns of the linear system) and which are prescribed.

/// Why a constraint cannot be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DofError {
    #[error("node {node} component {component} is prescribed twice, to {first} and to {second}")]
    Conflict { node: usize, component: usize, first: f64, second: f64 },
}

/// Prescribed values collected before the dofs are numbered.
#[derive(Debug, Clone)]
pub struct Constraints {
    dim: usize,
    prescribed: Vec<Option<f64>>,
}

impl Constraints {
    pub fn new(dim: usize, nodes: usize) -> Self {
        Constraints { dim, prescribed: vec![None; dim * nodes] }
    }

    /// Prescribes `value` (m) to one component of one node (0-based).
    pub fn prescribe(&mut self, node: usize, component: usize, value: f64) -> Result<(), DofError> {
        let slot = &mut self.prescribed[self.dim * node + component];
        match *slot {
            Some(first) if (first - value).abs() > 1e-15 * first.abs().max(value.abs()) => {
                Err(DofError::Conflict { node: node + 1, component, first, second: value })
            }
            _ => {
                *slot = Some(value);
                Ok(())
            }
        }
    }

    /// Numbers the free dofs in node-major order.
    pub fn into_dof_map(self) -> DofMap {
        let mut next = 0;
        let free_index = self
            .prescribed
            .iter()
            .map(|p| {
                p.is_none().then(|| {
                    next += 1;
                    next - 1
                })
            })
            .collect();
        DofMap { dim: self.dim, prescribed: self.prescribed, free_index, free_count: next }
    }
}

/// Node-major dof numbering (dof = dim * node + component), split into free and prescribed.
#[derive(Debug, Clone)]
pub struct DofMap {
    pub dim: usize,
    prescribed: Vec<Option<f64>>,
    free_index: Vec<Option<usize>>,
    free_count: usize,
}

impl DofMap {
    pub fn total(&self) -> usize {
        self.prescribed.len()
    }

    pub fn free_count(&self) -> usize {
        self.free_count
    }

    /// Index in the reduced system, if the dof is free.
    pub fn free(&self, dof: usize) -> Option<usize> {
        self.free_index[dof]
    }

    /// The prescribed value, if the dof is prescribed.
    pub fn prescribed(&self, dof: usize) -> Option<f64> {
        self.prescribed[dof]
    }

    /// Full vector with the prescribed values and zeros elsewhere.
    pub fn prescribed_vector(&self) -> Vec<f64> {
        self.prescribed.iter().map(|p| p.unwrap_or(0.0)).collect()
    }

    /// Full vector from the free unknowns plus `scale` times the prescribed values.
    pub fn expand(&self, free: &[f64], scale: f64) -> Vec<f64> {
        (0..self.total())
            .map(|d| match (self.free_index[d], self.prescribed[d]) {
                (Some(i), _) => free[i],
                (None, Some(p)) => scale * p,
                (None, None) => 0.0,
            })
            .collect()
    }

    /// The free entries of a full vector.
    pub fn restrict(&self, full: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.free_count];
        for (d, v) in full.iter().enumerate() {
            if let Some(i) = self.free_index[d] {
                out[i] = *v;
            }
        }
        out
    }
}
