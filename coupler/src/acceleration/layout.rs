//! Which fields make up the accelerated vector, and where each one sits in it.

use super::AccelerationError;

/// One field (data set) inside the accelerated vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// Field name as in the scene (e.g. "displacement"); used in error messages.
    pub name: String,
    /// Index of the block's first entry in the accelerated vector.
    pub offset: usize,
    /// Number of entries (vertices times components).
    pub len: usize,
    /// Primary data enter the residual and V (they determine the coefficients);
    /// secondary data only receive the W update (preCICE's "secondary data").
    pub primary: bool,
}

/// The accelerated vector: the concatenation of its blocks, in order, without gaps.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DataLayout {
    pub blocks: Vec<Block>,
}

impl DataLayout {
    /// An empty layout; add fields with [`DataLayout::with_block`].
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a field after the existing ones (its offset is computed).
    pub fn with_block(mut self, name: &str, len: usize, primary: bool) -> Self {
        let offset = self.len();
        self.blocks.push(Block { name: name.to_string(), offset, len, primary });
        self
    }

    /// Total number of entries.
    pub fn len(&self) -> usize {
        self.blocks.last().map_or(0, |b| b.offset + b.len)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of entries of the primary blocks.
    pub fn primary_len(&self) -> usize {
        self.blocks.iter().filter(|b| b.primary).map(|b| b.len).sum()
    }

    pub fn block(&self, name: &str) -> Option<&Block> {
        self.blocks.iter().find(|b| b.name == name)
    }

    /// The primary blocks, in order.
    pub fn primary_blocks(&self) -> impl Iterator<Item = &Block> {
        self.blocks.iter().filter(|b| b.primary)
    }

    /// Checks that the blocks are contiguous, start at 0 and have unique names.
    pub fn check(&self) -> Result<(), String> {
        let mut expected = 0;
        for (i, b) in self.blocks.iter().enumerate() {
            if b.offset != expected {
                return Err(format!(
                    "block '{}' starts at {} but the previous block ends at {expected}",
                    b.name, b.offset
                ));
            }
            if self.blocks[..i].iter().any(|o| o.name == b.name) {
                return Err(format!("block name '{}' appears twice", b.name));
            }
            expected += b.len;
        }
        Ok(())
    }

    /// Copies the primary entries of `full` into `out` (cleared first).
    pub fn gather_primary(&self, full: &[f64], out: &mut Vec<f64>) {
        out.clear();
        for b in self.primary_blocks() {
            out.extend_from_slice(&full[b.offset..b.offset + b.len]);
        }
    }

    /// Lengths of the primary blocks, in order (the preconditioner's sub-vectors).
    pub fn primary_lengths(&self) -> Vec<usize> {
        self.primary_blocks().map(|b| b.len).collect()
    }

    /// Errors on a slice whose length differs from the layout.
    pub fn check_len(&self, role: &'static str, values: &[f64]) -> Result<(), AccelerationError> {
        if values.len() == self.len() {
            Ok(())
        } else {
            Err(AccelerationError::Length { role, expected: self.len(), got: values.len() })
        }
    }

    /// Errors on the first NaN or infinity, naming the block and the index inside it.
    pub fn check_finite(&self, role: &'static str, values: &[f64]) -> Result<(), AccelerationError> {
        for b in &self.blocks {
            if let Some(i) = values[b.offset..b.offset + b.len].iter().position(|v| !v.is_finite()) {
                return Err(AccelerationError::NonFinite {
                    role,
                    field: b.name.clone(),
                    index: i,
                    value: values[b.offset + i],
                });
            }
        }
        Ok(())
    }
}
