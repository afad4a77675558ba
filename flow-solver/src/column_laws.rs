//! The compaction law of each node column (`zones[i].law`, else the preform's `fabric.law`).
//!
//! Zones are areas of the preform's surface, while the fabric's columns stand on the surface's
//! nodes and run through the whole thickness: a column never crosses zones through the
//! thickness, and a node inside a zone has its column in that zone. A node on a zone's border
//! is shared by elements on both sides; its column (one 1D solid for its whole tributary area)
//! takes the law of the side that holds most of that area (each element gives each of its nodes
//! an equal share of its area), a tie going to the preform's own material, then to the lower
//! zone index. The cells beside such a column see the border one column wide.

use crate::law::CompactionLaw;
use crate::mesh::norm;
use crate::setup::Zone;
use crate::surface::Surface;

/// The laws of the columns, borrowed from the setup (cheap to copy).
#[derive(Debug, Clone, Copy)]
pub struct ColumnLaws<'a> {
    preform: &'a CompactionLaw,
    zones: &'a [Zone],
    /// The zone of each node column; empty: every column is the preform's.
    column_zone: &'a [Option<usize>],
}

impl<'a> ColumnLaws<'a> {
    pub fn new(preform: &'a CompactionLaw, zones: &'a [Zone], column_zone: &'a [Option<usize>]) -> Self {
        ColumnLaws { preform, zones, column_zone }
    }

    /// One law for every column.
    pub fn uniform(law: &'a CompactionLaw) -> Self {
        ColumnLaws { preform: law, zones: &[], column_zone: &[] }
    }

    /// The law of node column `v`.
    #[inline]
    pub fn column(&self, v: usize) -> &'a CompactionLaw {
        match self.column_zone.get(v) {
            Some(Some(z)) => self.zones[*z].law.as_ref().unwrap_or(self.preform),
            _ => self.preform,
        }
    }
}

/// The zone of each surface node's column (module docs) from the zone of each element; empty
/// without zones.
pub fn column_zones(surface: &Surface, element_zone: &[Option<usize>], zone_count: usize) -> Vec<Option<usize>> {
    if element_zone.is_empty() {
        return Vec::new();
    }
    // share[n][0]: the preform's own material, share[n][1 + z]: zone z.
    let mut share = vec![vec![0.0; zone_count + 1]; surface.nodes.len()];
    for (e, nodes) in surface.elements.iter().enumerate() {
        let part = norm(surface.element_area_vector(e)) / nodes.len() as f64;
        let slot = element_zone[e].map_or(0, |z| z + 1);
        for &n in nodes {
            share[n][slot] += part;
        }
    }
    share
        .iter()
        .map(|s| {
            let best = (1..s.len()).fold(0, |best, k| if s[k] > s[best] { k } else { best });
            best.checked_sub(1)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three unit quads in a row, the middle and right one in zone 0 and 1.
    fn strip() -> Surface {
        Surface::structured(3, 3, 1, 3.0, 1.0, 0.0)
    }

    #[test]
    fn a_border_column_takes_the_side_with_most_area_and_ties_go_to_the_preform() {
        let s = strip();
        assert_eq!(s.elements.len(), 3);
        // Elements are numbered along x for one row of quads.
        let zones = column_zones(&s, &[None, Some(0), Some(1)], 2);
        // Nodes: x = 0, 1, 2, 3 at z = 0 and z = 1 (in some order): classify by x.
        for (n, zone) in zones.iter().enumerate() {
            let x = s.nodes[n][0];
            let expect = match x.round() as i64 {
                // Inside the preform's own material, and the tie between it and zone 0.
                0 | 1 => None,
                // The tie between zones 0 and 1 goes to the lower index.
                2 => Some(0),
                _ => Some(1),
            };
            assert_eq!(*zone, expect, "node {n} at x = {x}");
        }
        assert!(column_zones(&s, &[], 2).is_empty());
    }
}
