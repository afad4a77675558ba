//! The participant-side message loop.

use std::process::ExitCode;
use std::time::Instant;

use crate::cli::ParticipantArgs;
use crate::config::ConfigError;
use crate::messages::{pack, unpack_field, Command, FailureKind, FieldHeader, Reply};
use crate::participant::{FieldSet, FieldSpec, InterfaceSpec, Participant, ParticipantError};
use crate::transport::{Channel, Checks, KeepWaiting, Side, Transport, TransportError};
use crate::PROTOCOL_VERSION;

/// Why the serve loop ended other than by the coupler's "finish".
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("the coupler refused the handshake: {0}")]
    Rejected(String),
    #[error("unexpected message from the coupler: {0}")]
    Unexpected(String),
    #[error(transparent)]
    Participant(#[from] ParticipantError),
    /// SIGINT/SIGTERM reached the participant itself; the exit code 128 + signal.
    #[error("stopped by a termination request")]
    Terminated(u8),
}

impl ServeError {
    /// Process exit code for this failure: 2 for bad input, 1 otherwise (and the signal
    /// convention 128+n when the coupler's stop was a termination request).
    pub fn exit_code(&self) -> u8 {
        match self {
            ServeError::Participant(ParticipantError::BadInput(_)) => 2,
            ServeError::Terminated(code) => *code,
            _ => 1,
        }
    }
}

/// Checks that `len` values are what `field` announced (its mesh's vertices x its components);
/// `what` says which values, for the message (e.g. "wrote 2 values of 'x'").
fn check_announced_size(
    spec: &InterfaceSpec,
    field: &FieldSpec,
    len: usize,
    what: impl FnOnce() -> String,
) -> Result<(), ParticipantError> {
    let Some(mesh) = spec.meshes.iter().find(|m| m.name == field.mesh) else {
        return Err(ParticipantError::Protocol(format!(
            "{}: field '{}' is on mesh '{}', which was not announced",
            what(),
            field.name,
            field.mesh
        )));
    };
    if len != mesh.vertex_count() * field.components as usize {
        return Err(ParticipantError::Protocol(format!(
            "{}, but mesh '{}' announced {} vertices x {} components",
            what(),
            mesh.name,
            mesh.vertex_count(),
            field.components
        )));
    }
    Ok(())
}

/// Splits the received values into the fields their headers name, checking names and sizes.
fn unpack(spec: &InterfaceSpec, headers: &[FieldHeader], values: &[f64]) -> Result<FieldSet, ParticipantError> {
    let mut set = FieldSet::new();
    let mut at = 0usize;
    for h in headers {
        let field = spec.reads.iter().find(|f| f.name == h.name).ok_or_else(|| {
            ParticipantError::Protocol(format!("received field '{}', which this participant does not read", h.name))
        })?;
        let len = h.len as usize;
        check_announced_size(spec, field, len, || format!("field '{}' arrived with {len} values", h.name))?;
        set.fields.push(unpack_field(h, values, &mut at).map_err(ParticipantError::Protocol)?);
    }
    Ok(set)
}

/// Checks a participant's written fields against its announced `writes`.
fn check_written(spec: &InterfaceSpec, written: &FieldSet) -> Result<(), ParticipantError> {
    for f in &written.fields {
        let field =
            spec.writes.iter().find(|w| w.name == f.name).ok_or_else(|| {
                ParticipantError::Protocol(format!("wrote field '{}', which was not announced", f.name))
            })?;
        check_announced_size(spec, field, f.values.len(), || {
            format!("wrote {} values of '{}'", f.values.len(), f.name)
        })?;
        if let Some(s) = f.earlier.iter().find(|s| s.values.len() != f.values.len()) {
            return Err(ParticipantError::Protocol(format!(
                "wrote a substep of '{}' at relative time {} with {} values, its window-end values have {}",
                f.name,
                s.time,
                s.values.len(),
                f.values.len()
            )));
        }
        let times: Vec<f64> = f.earlier.iter().map(|s| s.time).chain(std::iter::once(1.0)).collect();
        crate::waveform::check_times(&times).map_err(|e| {
            ParticipantError::Protocol(format!("substeps of '{}': {e} (the window end, 1, comes last)", f.name))
        })?;
    }
    Ok(())
}

fn failure_kind(e: &ParticipantError) -> FailureKind {
    match e {
        ParticipantError::BadInput(_) => FailureKind::BadInput,
        ParticipantError::Failed(_) => FailureKind::Failed,
        ParticipantError::Protocol(_) => FailureKind::Protocol,
    }
}

/// Runs `participant` under the coupler's control until the coupler says the run is over.
/// Returns when the coupler finishes the run; errors when it disappears, the participant fails,
/// or a message is wrong. A failure is reported to the coupler before returning.
pub fn serve<P: Participant>(participant: &mut P, args: &ParticipantArgs) -> Result<(), ServeError> {
    let transport = Transport::new(&format!("{}-{}", args.name, std::process::id()))?;
    let mut channel = transport.channel(&args.run_id, &args.name, Side::Participant)?;
    let parent = std::os::unix::process::parent_id();
    let _watchdog = ParentWatchdog::start(parent);
    let terminated = std::cell::Cell::new(None);
    // both checks are cheap here (a flag and a getppid): they run on every wake-up
    let mut checks = Checks {
        cheap: || {
            if std::os::unix::process::parent_id() != parent {
                return Err("the coupler process is gone".to_string());
            }
            match transport.termination_requested() {
                Some(code) => {
                    terminated.set(Some(code as u8));
                    Err(format!("termination requested (exit code {code})"))
                }
                None => Ok(()),
            }
        },
        liveness: || Ok(()),
    };
    let result = serve_on(participant, args, &mut channel, &mut checks);
    match (result, terminated.get()) {
        (Err(ServeError::Transport(TransportError::Stopped(_))), Some(code)) => Err(ServeError::Terminated(code)),
        (result, _) => result,
    }
}

/// Ends the process when the coupler is gone while the participant computes: the serve loop
/// notices only between messages, and a long step must not outlive its run. Stops with serve.
struct ParentWatchdog {
    done: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl ParentWatchdog {
    const POLL: std::time::Duration = std::time::Duration::from_millis(100);

    fn start(parent: u32) -> Self {
        use std::sync::atomic::Ordering;
        let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let flag = done.clone();
        std::thread::spawn(move || {
            while !flag.load(Ordering::Relaxed) {
                std::thread::sleep(Self::POLL);
                if std::os::unix::process::parent_id() != parent && !flag.load(Ordering::Relaxed) {
                    // what this process leaves in shared memory, the next node's dead-node cleanup removes
                    eprintln!("error: the coupler process is gone; exiting in the middle of a step");
                    std::process::exit(1);
                }
            }
        });
        Self { done }
    }
}

impl Drop for ParentWatchdog {
    fn drop(&mut self) {
        self.done.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

/// The handshake and the command loop on an open channel.
fn serve_on<P: Participant>(
    participant: &mut P,
    args: &ParticipantArgs,
    channel: &mut Channel,
    checks: &mut dyn KeepWaiting,
) -> Result<(), ServeError> {
    channel.wait_for_peer(checks)?;
    let spec = participant.interface();
    let hello = Reply::Hello {
        version: PROTOCOL_VERSION,
        run_id: args.run_id.clone(),
        name: args.name.clone(),
        interface: spec.clone(),
        announced: participant.announced(),
    };
    channel.send(&hello, &[])?;
    let mut values = Vec::new();
    match channel.receive::<Command>(&mut values, checks)? {
        Command::Welcome => {}
        Command::Reject { reason } => return Err(ServeError::Rejected(reason)),
        other => return Err(ServeError::Unexpected(format!("{other:?} before Welcome"))),
    }
    loop {
        let command = channel.receive::<Command>(&mut values, checks)?;
        let done = matches!(command, Command::Finish { .. });
        match step(participant, &spec, command, &values, channel) {
            Ok(()) if done => return Ok(()),
            Ok(()) => {}
            Err(ServeError::Participant(e)) => {
                channel.send(&Reply::Failed { kind: failure_kind(&e), message: e.to_string() }, &[])?;
                return Err(e.into());
            }
            Err(e) => return Err(e),
        }
    }
}

/// Carries out one command and sends its reply.
fn step<P: Participant>(
    participant: &mut P,
    spec: &InterfaceSpec,
    command: Command,
    values: &[f64],
    channel: &mut Channel,
) -> Result<(), ServeError> {
    match command {
        Command::Partner { fields } => {
            let mut at = 0usize;
            let mut set = FieldSet::new();
            for h in &fields {
                set.fields.push(unpack_field(h, values, &mut at).map_err(ParticipantError::Protocol)?);
            }
            participant.partner_announced(&set)?;
            channel.send(&Reply::PartnerTaken, &[])?;
        }
        Command::InitialData => {
            let data = participant.initial_data()?.unwrap_or_default();
            check_written(spec, &data)?;
            let (fields, slices) = pack(&data);
            channel.send(&Reply::InitialData { fields }, &slices)?;
        }
        Command::Advance { window, save_checkpoint, restore_checkpoint, fields } => {
            let read = unpack(spec, &fields, values)?;
            if restore_checkpoint {
                participant.restore_checkpoint();
            }
            if save_checkpoint {
                participant.save_checkpoint();
            }
            let started = Instant::now();
            let written = participant.advance(&window, &read)?;
            let compute_seconds = started.elapsed().as_secs_f64();
            check_written(spec, &written)?;
            let (fields, slices) = pack(&written);
            channel.send(&Reply::Advanced { fields, compute_seconds }, &slices)?;
        }
        Command::Accept { window } => {
            let metrics = participant.accept_window(&window)?;
            channel.send(&Reply::Accepted { metrics }, &[])?;
        }
        Command::Finish { .. } => {
            let metrics = participant.finish()?;
            channel.send(&Reply::Finished { metrics }, &[])?;
        }
        Command::WriteSnapshot { path } => {
            let started = Instant::now();
            let bytes = participant.write_snapshot()?;
            write_whole(std::path::Path::new(&path), &bytes)?;
            let seconds = started.elapsed().as_secs_f64();
            channel.send(&Reply::SnapshotWritten { bytes: bytes.len() as u64, seconds }, &[])?;
        }
        Command::ReadSnapshot { path } => {
            let bytes = std::fs::read(&path)
                .map_err(|e| ParticipantError::BadInput(format!("cannot read the snapshot {path}: {e}")))?;
            participant.read_snapshot(&bytes)?;
            channel.send(&Reply::SnapshotRead, &[])?;
        }
        Command::Welcome | Command::Reject { .. } => {
            return Err(ServeError::Unexpected(format!("{command:?} after the handshake")));
        }
    }
    Ok(())
}

/// Writes a snapshot file whole (the atomic-file crate).
fn write_whole(path: &std::path::Path, bytes: &[u8]) -> Result<(), ParticipantError> {
    atomic_file::write(path, bytes)
        .map_err(|e| ParticipantError::Failed(format!("cannot write the snapshot {}: {e}", path.display())))
}

/// The whole `main` of a participant program: parse [`ParticipantArgs`], build the participant
/// from its scene section (a [`ConfigError`] exits with code 2), serve it, map errors to exit codes.
pub fn participant_main<P, F>(build: F) -> ExitCode
where
    P: Participant,
    F: FnOnce(&ParticipantArgs) -> Result<P, ConfigError>,
{
    use clap::Parser;
    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        args: ParticipantArgs,
    }
    let cli = Cli::parse();
    run_participant(&cli.args, build)
}

/// Builds and serves a participant from already parsed arguments (for programs with their own
/// command line, e.g. a solver that also has a standalone mode).
pub fn run_participant<P, F>(args: &ParticipantArgs, build: F) -> ExitCode
where
    P: Participant,
    F: FnOnce(&ParticipantArgs) -> Result<P, ConfigError>,
{
    let mut participant = match build(args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if args.check {
        return ExitCode::SUCCESS;
    }
    match serve(&mut participant, args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: participant '{}': {e}", args.name);
            ExitCode::from(e.exit_code())
        }
    }
}
