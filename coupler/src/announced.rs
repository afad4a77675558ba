//! The participants' announced properties (protocol::Announced, e.g. the core's interface
//! compliance) handed to their partners before the first window, mapped onto the partners'
//! meshes along the scene's consistent exchanges.

use protocol::FieldSet;

use crate::exchange::Route;
use crate::mapping::Constraint;
use crate::peer::Peer;
use crate::scheme::SchemeError;

/// Per participant, what its partners announced on its meshes: a property on mesh M of
/// participant P reaches Q through the first consistent route from M to Q (a per-vertex value,
/// mapped as a value is). A property without such a route reaches no one; a participant that
/// needs it says so itself.
pub fn hand_over(routes: &[Route], peers: &mut [Box<dyn Peer + '_>]) -> Result<(), SchemeError> {
    let mut sets = vec![FieldSet::new(); peers.len()];
    for (p, peer) in peers.iter().enumerate() {
        for a in peer.announced() {
            let route = routes.iter().find(|r| {
                r.from == p
                    && r.to != p
                    && r.mapping.from_mesh() == a.mesh
                    && r.mapping.constraint() == Constraint::Consistent
            });
            let Some(route) = route else { continue };
            let mut values = vec![0.0; route.receiver_len / route.components.max(1)];
            route
                .mapping
                .apply(&a.values, 1, &mut values)
                .map_err(|source| SchemeError::Mapping { data: a.name.clone(), source })?;
            if sets[route.to].get(&a.name).is_none() {
                sets[route.to] = std::mem::take(&mut sets[route.to]).with(&a.name, values);
            }
        }
    }
    for (peer, set) in peers.iter_mut().zip(&sets) {
        if !set.fields.is_empty() {
            peer.partner(set).map_err(|source| SchemeError::Peer { window: 0, time: 0.0, iteration: 0, source })?;
        }
    }
    Ok(())
}
