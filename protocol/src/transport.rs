//! The iceoryx2 transport: one duplex channel between the coupler and one participant.
//!
//! Per direction a publish-subscribe service with a `[u8]` payload (8-aligned, frames of
//! [`crate::codec`]) and an event service to wake the receiver. Service names carry the run id
//! and the participant name, so runs at the same time never see each other. Every wait is a
//! loop of short timed waits that asks the caller whether to go on ([`KeepWaiting`]: a cheap
//! check on every wake-up, a costly one on waits without a message), so no wait is unbounded.

use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2_bb_posix::signal::{NonFatalFetchableSignal, SignalHandler};
use serde::{de::DeserializeOwned, Serialize};

use crate::codec::{self, DecodeError};

/// How long one wait slice lasts before the caller's checks run again.
const WAIT_SLICE: Duration = Duration::from_millis(20);
/// First size of the shared-memory slice; it grows by powers of two when a frame is larger.
const INITIAL_FRAME_BYTES: usize = 64 * 1024;

#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("iceoryx2 {what}: {detail}")]
    Ipc { what: &'static str, detail: String },
    #[error("bad message: {0}")]
    Decode(#[from] DecodeError),
    /// The caller's liveness check said stop (peer died, deadline, termination request).
    #[error("{0}")]
    Stopped(String),
}

fn ipc<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> TransportError {
    move |e| TransportError::Ipc { what, detail: format!("{e:?}") }
}

/// Which end of the channel this process is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Coupler,
    Participant,
}

/// A node of this process. The coupler keeps one for all its channels.
pub struct Transport {
    node: Node<ipc::Service>,
}

impl Transport {
    /// Creates the process's node with an explicit config. The coupler handles SIGINT/SIGTERM
    /// itself (see [`Transport::termination_requested`]); participants too.
    pub fn new(node_name: &str) -> Result<Self, TransportError> {
        let name = NodeName::new(node_name).map_err(ipc("node name"))?;
        let node = NodeBuilder::new()
            .config(&Config::default())
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(ipc("node"))?;
        let transport = Self { node };
        // iceoryx2 installs its signal handler on first use: from now on SIGINT/SIGTERM are
        // requests to handle, not the default death that would leave the run's files behind
        let _ = transport.termination_requested();
        Ok(transport)
    }

    /// `Some(exit code)` once SIGINT (130) or SIGTERM (143) has been received; reported once.
    /// Read from iceoryx2's handler, because `Node::wait` reports both signals alike.
    pub fn termination_requested(&self) -> Option<i32> {
        match SignalHandler::last_signal() {
            Some(NonFatalFetchableSignal::Interrupt) => Some(130),
            Some(NonFatalFetchableSignal::Terminate) => Some(143),
            _ => None,
        }
    }

    /// Removes what dead nodes (killed processes, of this run or earlier ones) left in shared memory.
    pub fn cleanup_dead_nodes(&self) {
        let _ = self.node.try_cleanup_dead_nodes();
    }

    /// Opens (or creates) the duplex channel of `participant` in `run_id`, from `side`.
    pub fn channel(&self, run_id: &str, participant: &str, side: Side) -> Result<Channel, TransportError> {
        let (outgoing, incoming) = match side {
            Side::Coupler => ("to-participant", "to-coupler"),
            Side::Participant => ("to-coupler", "to-participant"),
        };
        let base = format!("rtm-cosim/{run_id}/{participant}");
        let out_data = self.pubsub(&format!("{base}/{outgoing}"))?;
        let in_data = self.pubsub(&format!("{base}/{incoming}"))?;
        let out_event = self.event(&format!("{base}/{outgoing}/wake"))?;
        let in_event = self.event(&format!("{base}/{incoming}/wake"))?;
        let publisher = out_data
            .publisher_builder()
            .initial_max_slice_len(INITIAL_FRAME_BYTES)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_samples(1)
            .create()
            .map_err(ipc("publisher"))?;
        let subscriber = in_data.subscriber_builder().create().map_err(ipc("subscriber"))?;
        let notifier = out_event.notifier_builder().create().map_err(ipc("notifier"))?;
        let listener = in_event.listener_builder().create().map_err(ipc("listener"))?;
        Ok(Channel {
            run_tag: codec::run_tag(run_id),
            out_data,
            publisher,
            subscriber,
            notifier,
            listener,
            frame: Vec::new(),
        })
    }

    fn pubsub(&self, name: &str) -> Result<PubSubFactory<ipc::Service, [u8], ()>, TransportError> {
        let name = ServiceName::new(name).map_err(ipc("service name"))?;
        let alignment = Alignment::new(8).ok_or(TransportError::Ipc { what: "alignment", detail: "8".into() })?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<[u8]>()
            .payload_alignment(alignment)
            .max_publishers(1)
            .max_subscribers(1)
            .max_nodes(2)
            .history_size(0)
            .subscriber_max_buffer_size(4)
            .subscriber_max_borrowed_samples(1)
            .open_or_create()
            .map_err(ipc("publish-subscribe service"))
    }

    fn event(
        &self,
        name: &str,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, TransportError> {
        let name = ServiceName::new(name).map_err(ipc("service name"))?;
        self.node
            .service_builder(&name)
            .event()
            .max_notifiers(1)
            .max_listeners(1)
            .max_nodes(2)
            .open_or_create()
            .map_err(ipc("event service"))
    }
}

/// One duplex channel. Send frames, receive frames; the message types are the caller's.
pub struct Channel {
    run_tag: u64,
    out_data: PubSubFactory<ipc::Service, [u8], ()>,
    publisher: Publisher<ipc::Service, [u8], ()>,
    subscriber: Subscriber<ipc::Service, [u8], ()>,
    notifier: Notifier<ipc::Service>,
    listener: Listener<ipc::Service>,
    frame: Vec<u8>,
}

/// What a wait asks its caller: two checks of different cost, run at different rates.
///
/// `Err(reason)` from either stops the wait with [`TransportError::Stopped`].
pub trait KeepWaiting {
    /// A cheap check (a flag, a getppid): runs when a wait begins and on every wake-up, also the
    /// one that brings the message, so a termination request is seen before the next message
    /// is taken, however quickly the peer replies.
    fn cheap(&mut self) -> Result<(), String>;
    /// A costly check (a waitpid, a /proc read, a deadline): runs only on waits that bring no
    /// message, at most once per wait slice.
    fn liveness(&mut self) -> Result<(), String>;
}

/// The two checks of [`KeepWaiting`] as closures.
pub struct Checks<C, L> {
    pub cheap: C,
    pub liveness: L,
}

impl<C, L> KeepWaiting for Checks<C, L>
where
    C: FnMut() -> Result<(), String>,
    L: FnMut() -> Result<(), String>,
{
    fn cheap(&mut self) -> Result<(), String> {
        (self.cheap)()
    }

    fn liveness(&mut self) -> Result<(), String> {
        (self.liveness)()
    }
}

/// Checks for a wait that nothing stops (tests, and peers in the same process).
pub struct NeverStop;

impl KeepWaiting for NeverStop {
    fn cheap(&mut self) -> Result<(), String> {
        Ok(())
    }

    fn liveness(&mut self) -> Result<(), String> {
        Ok(())
    }
}

impl Channel {
    /// Waits until the peer's subscriber exists (so the first frame is not lost).
    pub fn wait_for_peer(&self, checks: &mut dyn KeepWaiting) -> Result<(), TransportError> {
        let mut checked = Instant::now();
        while self.out_data.dynamic_config().number_of_subscribers() == 0 {
            checks.cheap().map_err(TransportError::Stopped)?;
            if checked.elapsed() >= WAIT_SLICE {
                checks.liveness().map_err(TransportError::Stopped)?;
                checked = Instant::now();
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(())
    }

    /// Sends one message with its field values and wakes the peer.
    pub fn send<M: Serialize>(&mut self, message: &M, values: &[&[f64]]) -> Result<(), TransportError> {
        codec::encode(self.run_tag, message, values, &mut self.frame);
        let sample = self.publisher.loan_slice_uninit(self.frame.len()).map_err(ipc("loan"))?;
        sample.write_from_slice(&self.frame).send().map_err(ipc("send"))?;
        self.notifier.notify().map_err(ipc("notify"))?;
        Ok(())
    }

    /// Takes a message that has already arrived, if any.
    pub fn try_receive<M: DeserializeOwned>(&mut self, values: &mut Vec<f64>) -> Result<Option<M>, TransportError> {
        match self.subscriber.receive().map_err(ipc("receive"))? {
            Some(sample) => Ok(Some(codec::decode(self.run_tag, sample.payload(), values)?)),
            None => Ok(None),
        }
    }

    /// Waits for the next message. `checks.cheap` runs before the first look and after every
    /// wake-up; `checks.liveness` only after a slice that timed out without a message, or when a
    /// whole slice has passed since the last one (stale notifications that bring nothing).
    pub fn receive<M: DeserializeOwned>(
        &mut self,
        values: &mut Vec<f64>,
        checks: &mut dyn KeepWaiting,
    ) -> Result<M, TransportError> {
        checks.cheap().map_err(TransportError::Stopped)?;
        if let Some(m) = self.try_receive(values)? {
            return Ok(m);
        }
        let mut checked = Instant::now();
        loop {
            // a notification that arrives between try_receive and here ends the wait at once
            let slice_start = Instant::now();
            let timed_out = match self.listener.timed_wait(|_| {}, WAIT_SLICE) {
                Ok(count) => count == 0,
                // a signal: the cheap check below sees a termination request
                Err(_) if slice_start.elapsed() < WAIT_SLICE => false,
                Err(e) => return Err(ipc("wait")(e)),
            };
            checks.cheap().map_err(TransportError::Stopped)?;
            if let Some(m) = self.try_receive(values)? {
                return Ok(m);
            }
            if timed_out || checked.elapsed() >= WAIT_SLICE {
                checks.liveness().map_err(TransportError::Stopped)?;
                checked = Instant::now();
            }
        }
    }
}
