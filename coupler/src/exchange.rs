//! Routes: which field goes from which participant to which, through which mapping.

use protocol::{FieldSet, FieldSpec, InterfaceMesh, InterfaceSpec, Sample};

use crate::mapping::{build_mapping, Mapping, MappingError};
use crate::scene::ExchangeConfig;

/// A route could not be set up from what the participants announced.
#[derive(Debug, thiserror::Error)]
pub enum RouteError {
    #[error("exchange of '{data}': participant '{participant}' does not {verb} it (it {verb}s: {announced})")]
    NotAnnounced { data: String, participant: String, verb: &'static str, announced: String },
    #[error(
        "exchange of '{data}': '{from}' writes {from_components} components per vertex, '{to}' reads {to_components}"
    )]
    Components { data: String, from: String, from_components: u8, to: String, to_components: u8 },
    #[error("exchange of '{data}' from '{from}' to '{to}': {source}")]
    // boxed: a mapping error carries coordinates and distances, and routes are built once
    Mapping { data: String, from: String, to: String, source: Box<MappingError> },
}

/// One exchanged field with its mapping, computed once.
pub struct Route {
    pub data: String,
    pub from: usize,
    pub to: usize,
    pub components: usize,
    pub mapping: Mapping,
    /// Values on the sender's mesh (vertices x components).
    pub sender_len: usize,
    pub receiver_len: usize,
    /// Whether the sender's substeps are passed on (else only its window-end values).
    pub substeps: bool,
    /// Interpolation degree in time for the receiver.
    pub degree: u8,
}

fn field<'a>(fields: &'a [FieldSpec], data: &str) -> Option<&'a FieldSpec> {
    fields.iter().find(|f| f.name == data)
}

fn mesh<'a>(spec: &'a InterfaceSpec, name: &str) -> Option<&'a InterfaceMesh> {
    spec.meshes.iter().find(|m| m.name == name)
}

fn names(fields: &[FieldSpec]) -> String {
    let v: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
    if v.is_empty() {
        "nothing".into()
    } else {
        v.join(", ")
    }
}

/// Builds every route of the scene. `peers[i]` is (name, interface) of participant i.
pub fn build_routes(exchange: &[ExchangeConfig], peers: &[(&str, &InterfaceSpec)]) -> Result<Vec<Route>, RouteError> {
    let index = |name: &str| peers.iter().position(|(n, _)| *n == name);
    let mut routes = Vec::new();
    for e in exchange {
        // the scene was validated: both names are participants
        let (Some(from), Some(to)) = (index(&e.from), index(&e.to)) else { continue };
        let (from_spec, to_spec) = (peers[from].1, peers[to].1);
        let not = |participant: &str, verb, fields: &[FieldSpec]| RouteError::NotAnnounced {
            data: e.data.clone(),
            participant: participant.to_string(),
            verb,
            announced: names(fields),
        };
        let w = field(&from_spec.writes, &e.data).ok_or_else(|| not(&e.from, "write", &from_spec.writes))?;
        let r = field(&to_spec.reads, &e.data).ok_or_else(|| not(&e.to, "read", &to_spec.reads))?;
        if w.components != r.components {
            return Err(RouteError::Components {
                data: e.data.clone(),
                from: e.from.clone(),
                from_components: w.components,
                to: e.to.clone(),
                to_components: r.components,
            });
        }
        let (Some(from_mesh), Some(to_mesh)) = (mesh(from_spec, &w.mesh), mesh(to_spec, &r.mesh)) else {
            return Err(not(&e.from, "announce a mesh for", &from_spec.writes));
        };
        let mapping =
            build_mapping(e.mapping, e.constraint, from_mesh, to_mesh).map_err(|source| RouteError::Mapping {
                data: e.data.clone(),
                from: e.from.clone(),
                to: e.to.clone(),
                source: Box::new(source),
            })?;
        let components = w.components as usize;
        routes.push(Route {
            data: e.data.clone(),
            from,
            to,
            components,
            mapping,
            sender_len: from_mesh.vertex_count() * components,
            receiver_len: to_mesh.vertex_count() * components,
            substeps: e.substeps,
            degree: e.waveform_degree,
        });
    }
    Ok(routes)
}

impl Route {
    /// Maps sender values onto the receiver's mesh and appends them to `read`: the window-end
    /// `values`, and for a degree above 0 the window's samples in time before them, `start`
    /// (the accepted values of the last window) and the sender's `substeps` (if passed on; then
    /// `start` also travels, for reads at relative time 0 with degree 0).
    pub fn deliver(
        &self,
        values: &[f64],
        start: &[f64],
        substeps: &[Sample],
        read: &mut FieldSet,
    ) -> Result<(), MappingError> {
        let map = |v: &[f64]| -> Result<Vec<f64>, MappingError> {
            let mut out = vec![0.0; self.receiver_len];
            self.mapping.apply(v, self.components, &mut out)?;
            Ok(out)
        };
        let passed: &[Sample] = if self.substeps { substeps } else { &[] };
        let mut earlier = Vec::new();
        if self.degree > 0 || !passed.is_empty() {
            earlier.push(Sample { time: 0.0, values: map(start)? });
        }
        for s in passed.iter().filter(|s| s.time > protocol::waveform::SAME_TIME) {
            earlier.push(Sample { time: s.time, values: map(&s.values)? });
        }
        read.fields.push(protocol::Field {
            name: self.data.clone(),
            values: map(values)?,
            earlier,
            degree: self.degree,
        });
        Ok(())
    }
}
