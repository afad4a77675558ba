//! What the coupling scheme needs of a participant: a process behind the protocol, or a
//! solver driven in-process (tests, and solvers linked into the coupler).

use std::path::Path;

use protocol::connection::{LinkError, LinkErrorKind, ParticipantLink};
use protocol::{Announced, FieldSet, InterfaceSpec, Metrics, Participant, ParticipantError, TimeWindow};

/// Why a peer could not do what was asked. `Display` names the participant.
pub type PeerError = LinkError;

/// One participant as the scheme drives it. Advancing is split in send/wait so that parallel
/// schemes let both participants compute at the same time.
pub trait Peer {
    fn name(&self) -> &str;
    fn interface(&self) -> &InterfaceSpec;
    /// What the participant announced of its interface for its partners.
    fn announced(&self) -> &[Announced] {
        &[]
    }
    /// Hands over the partners' announced properties, mapped onto this participant's meshes.
    fn partner(&mut self, fields: &FieldSet) -> Result<(), PeerError> {
        let _ = fields;
        Ok(())
    }
    fn initial_data(&mut self) -> Result<FieldSet, PeerError>;
    fn send_advance(&mut self, window: TimeWindow, save: bool, restore: bool, read: &FieldSet)
        -> Result<(), PeerError>;
    /// Written fields and the participant's own compute time, s.
    fn wait_advanced(&mut self) -> Result<(FieldSet, f64), PeerError>;
    /// Tells the participant that the window converged; its series row comes with
    /// `wait_accepted` (all participants are told before any is waited for).
    fn send_accept(&mut self, window: TimeWindow) -> Result<(), PeerError>;
    fn wait_accepted(&mut self) -> Result<Metrics, PeerError>;
    fn finish(&mut self, reason: &str) -> Result<Metrics, PeerError>;
    /// Writes a snapshot of the accepted state to the file `path`; its size (bytes) and the
    /// participant's time for it (s).
    fn write_snapshot(&mut self, path: &Path) -> Result<(u64, f64), PeerError>;
    /// Takes the state from the snapshot file `path` (resumed run, before its first window).
    fn read_snapshot(&mut self, path: &Path) -> Result<(), PeerError>;
}

impl Peer for ParticipantLink {
    fn name(&self) -> &str {
        &self.name
    }
    fn interface(&self) -> &InterfaceSpec {
        &self.interface
    }
    fn announced(&self) -> &[Announced] {
        &self.announced
    }
    fn partner(&mut self, fields: &FieldSet) -> Result<(), PeerError> {
        ParticipantLink::partner(self, fields)
    }
    fn initial_data(&mut self) -> Result<FieldSet, PeerError> {
        ParticipantLink::initial_data(self)
    }
    fn send_advance(
        &mut self,
        window: TimeWindow,
        save: bool,
        restore: bool,
        read: &FieldSet,
    ) -> Result<(), PeerError> {
        ParticipantLink::send_advance(self, window, save, restore, read)
    }
    fn wait_advanced(&mut self) -> Result<(FieldSet, f64), PeerError> {
        ParticipantLink::wait_advanced(self)
    }
    fn send_accept(&mut self, window: TimeWindow) -> Result<(), PeerError> {
        ParticipantLink::send_accept(self, window)
    }
    fn wait_accepted(&mut self) -> Result<Metrics, PeerError> {
        ParticipantLink::wait_accepted(self)
    }
    fn finish(&mut self, reason: &str) -> Result<Metrics, PeerError> {
        ParticipantLink::finish(self, reason, std::time::Duration::from_secs(2))
    }
    fn write_snapshot(&mut self, path: &Path) -> Result<(u64, f64), PeerError> {
        ParticipantLink::write_snapshot(self, path)
    }
    fn read_snapshot(&mut self, path: &Path) -> Result<(), PeerError> {
        ParticipantLink::read_snapshot(self, path)
    }
}

/// A solver run inside the coupler's process (no transport). Advance runs at `wait_advanced`.
pub struct InProcess<P: Participant> {
    name: String,
    participant: P,
    interface: InterfaceSpec,
    announced: Vec<Announced>,
    pending: Option<(TimeWindow, bool, bool, FieldSet)>,
    /// The window it was told to accept.
    accepting: Option<TimeWindow>,
}

impl<P: Participant> InProcess<P> {
    pub fn new(name: &str, participant: P) -> Self {
        let (interface, announced) = (participant.interface(), participant.announced());
        Self { name: name.to_string(), participant, interface, announced, pending: None, accepting: None }
    }
    fn err(&self, e: ParticipantError) -> PeerError {
        let kind = match &e {
            ParticipantError::BadInput(m) => {
                LinkErrorKind::Failed(protocol::messages::FailureKind::BadInput, m.clone())
            }
            ParticipantError::Failed(m) => LinkErrorKind::Failed(protocol::messages::FailureKind::Failed, m.clone()),
            ParticipantError::Protocol(m) => LinkErrorKind::Protocol(m.clone()),
        };
        LinkError { participant: self.name.clone(), kind }
    }
}

impl<P: Participant> Peer for InProcess<P> {
    fn name(&self) -> &str {
        &self.name
    }
    fn interface(&self) -> &InterfaceSpec {
        &self.interface
    }
    fn announced(&self) -> &[Announced] {
        &self.announced
    }
    fn partner(&mut self, fields: &FieldSet) -> Result<(), PeerError> {
        self.participant.partner_announced(fields).map_err(|e| self.err(e))
    }
    fn initial_data(&mut self) -> Result<FieldSet, PeerError> {
        self.participant.initial_data().map(Option::unwrap_or_default).map_err(|e| self.err(e))
    }
    fn send_advance(
        &mut self,
        window: TimeWindow,
        save: bool,
        restore: bool,
        read: &FieldSet,
    ) -> Result<(), PeerError> {
        self.pending = Some((window, save, restore, read.clone()));
        Ok(())
    }
    fn wait_advanced(&mut self) -> Result<(FieldSet, f64), PeerError> {
        let Some((window, save, restore, read)) = self.pending.take() else {
            return Err(LinkError {
                participant: self.name.clone(),
                kind: LinkErrorKind::Protocol("wait without advance".into()),
            });
        };
        if restore {
            self.participant.restore_checkpoint();
        }
        if save {
            self.participant.save_checkpoint();
        }
        let started = std::time::Instant::now();
        let out = self.participant.advance(&window, &read).map_err(|e| self.err(e))?;
        Ok((out, started.elapsed().as_secs_f64()))
    }
    fn send_accept(&mut self, window: TimeWindow) -> Result<(), PeerError> {
        self.accepting = Some(window);
        Ok(())
    }
    fn wait_accepted(&mut self) -> Result<Metrics, PeerError> {
        let Some(window) = self.accepting.take() else {
            return Err(LinkError {
                participant: self.name.clone(),
                kind: LinkErrorKind::Protocol("wait for an acceptance that was not sent".into()),
            });
        };
        self.participant.accept_window(&window).map_err(|e| self.err(e))
    }
    fn finish(&mut self, _reason: &str) -> Result<Metrics, PeerError> {
        self.participant.finish().map_err(|e| self.err(e))
    }
    fn write_snapshot(&mut self, path: &Path) -> Result<(u64, f64), PeerError> {
        let started = std::time::Instant::now();
        let bytes = self.participant.write_snapshot().map_err(|e| self.err(e))?;
        atomic_file::write(path, &bytes).map_err(|e| {
            self.err(ParticipantError::Failed(format!("cannot write the snapshot {}: {e}", path.display())))
        })?;
        Ok((bytes.len() as u64, started.elapsed().as_secs_f64()))
    }
    fn read_snapshot(&mut self, path: &Path) -> Result<(), PeerError> {
        let bytes = std::fs::read(path).map_err(|e| {
            self.err(ParticipantError::BadInput(format!("cannot read the snapshot {}: {e}", path.display())))
        })?;
        self.participant.read_snapshot(&bytes).map_err(|e| self.err(e))
    }
}
