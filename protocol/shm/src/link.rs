//! [`ShmLink`]: one end of a duplex frame link over two iceoryx2 publish-subscribe
//! services plus two event services for wake-ups.

use core::time::Duration;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use iceoryx2::identifiers::{UniqueNodeId, UniquePublisherId};
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::port::{BackpressureAction, BackpressureInfo, SendError};
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::Service;
use iceoryx2::service::port_factory::{event as event_factory, publish_subscribe};

use crate::config::{is_default_root, remove_if_empty};
use crate::service::Pooled;
use crate::{FRAME_CAPACITY, LinkConfig, Role, ShmError, WaitStrategy};

/// Event id the sender notifies after every frame ("data waiting").
pub const EVENT_DATA: usize = 1;
/// Event id iceoryx2 emits when a notifier is dropped (the peer closed its end).
pub const EVENT_GOODBYE: usize = 2;
/// Event id iceoryx2 emits when a dead node's notifier is cleaned up.
pub const EVENT_DEAD: usize = 3;
/// Largest event id the event services accept (room for future ids).
pub const EVENT_ID_MAX: usize = 15;

/// Frames a subscriber buffers. Lockstep keeps at most one frame in flight per
/// direction; bursts (a state download in chunks) may queue this many before the
/// sender waits for room (it never drops a frame meant for the peer).
pub const SUBSCRIBER_BUFFER: usize = 64;
/// Subscribers a data service admits: the peer, a replaced peer not yet cleaned up, and
/// watchers (e.g. a Python client). Watchers that do not read lose frames; they never
/// stall the link.
pub const MAX_SUBSCRIBERS: usize = 8;
/// Publishers a data service admits: the live one and a dead one not yet cleaned up.
pub const MAX_PUBLISHERS: usize = 2;

/// How often a busy-polling receiver looks for the peer's goodbye event.
const BUSY_GOODBYE_CHECK: Duration = Duration::from_millis(1);
/// Poll interval of [`ShmLink::wait_for_peer`].
const PEER_POLL: Duration = Duration::from_micros(500);
/// How long `open` retries services that are momentarily in flux (being created or
/// removed by another process).
const OPEN_RETRY: Duration = Duration::from_secs(2);

/// The service type of [`ShmLink`] and of the free functions (node listing and cleanup
/// work on files, which are the same for every `ipc`-compatible service type).
type Svc = Pooled;
type Frame = [u8];

/// The link as every part of this project uses it: over the [`Pooled`] service type,
/// which allocates nothing per frame (see [`ShmLinkOf`] for the API).
pub type ShmLink = ShmLinkOf<Pooled>;

/// The link over plain `iceoryx2::service::ipc::Service` (one heap allocation per
/// `send`). Interoperates with [`ShmLink`]: the ends may use different service types.
/// For interoperability tests and the baseline in benchmarks.
pub type IpcShmLink = ShmLinkOf<ipc::Service>;

/// One end of a run's link: publishes frames on `<run>/<role>-to-<peer>`, receives from
/// `<run>/<peer>-to-<role>`, wakes the peer through the event service of the same name.
///
/// Create it with [`ShmLink::open`], then call [`ShmLink::wait_for_peer`] before the
/// first frame (a publisher keeps no history: a frame sent before the peer's subscriber
/// exists is lost, and `send` reports that as [`ShmError::PeerGone`]).
///
/// One iceoryx2 node per link, created with `SignalHandlingMode::Disabled`: the link
/// never installs signal handlers, the application handles SIGINT/SIGTERM (a blocking
/// wait then returns [`ShmError::Interrupted`]). Dropping the link removes everything it
/// created (see the crate docs for what is left when the other end is still open).
///
/// Not `Send`: iceoryx2's `ipc::Service` ports are single-threaded. Open the link on
/// the thread that uses it.
pub struct ShmLinkOf<S: Service> {
    // Field order is drop order: the publisher goes first, so when the peer is woken by
    // our notifier's goodbye event our publisher is already gone (see `peer_detached`).
    out_pub: Publisher<S, Frame, ()>,
    in_sub: Subscriber<S, Frame, ()>,
    out_notifier: Notifier<S>,
    in_listener: Listener<S>,
    out_service: publish_subscribe::PortFactory<S, Frame, ()>,
    in_service: publish_subscribe::PortFactory<S, Frame, ()>,
    out_event: event_factory::PortFactory<S>,
    in_event: event_factory::PortFactory<S>,
    node: Node<S>,
    role: Role,
    cfg: LinkConfig,
    out_name: String,
    in_name: String,
    /// `in_name` for the receive errors that must not allocate (timeouts, signals).
    in_name_shared: Arc<str>,
    /// The peer found by the last successful `wait_for_peer`.
    peer: Option<UniqueNodeId>,
    /// The peer's subscriber id (shared with the backpressure handler).
    peer_subscriber: Arc<Mutex<Option<u128>>>,
    /// The peer's publisher on the incoming service: frames of any other publisher are
    /// dropped and counted ([`ShmLinkOf::foreign`]).
    peer_publisher: Option<UniquePublisherId>,
    /// Frames dropped because another publisher than the peer's sent them.
    foreign: ForeignFrames,
    /// The last foreign publisher seen (its pid is looked up in `foreign`).
    last_foreign: Option<UniquePublisherId>,
    /// Publishers on the incoming service when connections were last updated.
    known_publishers: usize,
    /// A frame that did not fit the caller's buffer.
    pending: Option<Sample<S, Frame, ()>>,
    /// A goodbye/dead event arrived and has not been explained yet.
    goodbye: bool,
    /// Runs the connection update a receive does when a publisher joined or left
    /// ([`ShmLinkOf::set_connect_runner`]; default: on the caller's stack).
    connect_runner: fn(&mut dyn FnMut()),
    /// Removes the root's empty directories after everything else is dropped.
    _root: RootDirs,
}

impl<S: Service> core::fmt::Debug for ShmLinkOf<S> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ShmLink")
            .field("role", &self.role)
            .field("run", &self.cfg.run)
            .field("wait", &self.cfg.wait)
            .field("publishes", &self.out_name)
            .field("subscribes", &self.in_name)
            .field("peer", &self.peer.map(|p| p.value()))
            .finish()
    }
}

/// Frames that reached this end from a publisher other than the peer (a second
/// process publishing on the run's service: garbage, stray or replayed frames). They
/// are dropped before the caller sees them; see [`ShmLinkOf::foreign`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ForeignFrames {
    /// Frames dropped.
    pub frames: u64,
    /// Distinct foreign publishers seen (counted when a frame of a publisher other
    /// than the previous foreign one arrives).
    pub publishers: u64,
    /// The process id of the last foreign publisher's node, when iceoryx2 knows it.
    pub last_pid: Option<u32>,
}

/// Nodes of a run other than this end's, by state ([`ShmLinkOf::other_nodes`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OtherNodes {
    /// Alive nodes (their process holds the node's monitor lock).
    pub alive: usize,
    /// Dead nodes (the process is gone; its resources are stale).
    pub dead: usize,
    /// Nodes that could not be read (being created or removed, or partial).
    pub unknown: usize,
}

/// Outcome of one look for the peer.
enum PeerSearch {
    Found {
        node: UniqueNodeId,
        subscriber: u128,
        publisher: UniquePublisherId,
    },
    Missing(String),
}

impl<S: Service> ShmLinkOf<S> {
    /// Opens this process's end of run `cfg.run`: creates the run's root directory if
    /// needed, one node (named after `role`), the four services (created or opened,
    /// whichever end comes first) and the ports. Does not wait for the peer.
    pub fn open(role: Role, cfg: &LinkConfig) -> Result<Self, ShmError> {
        let iox = cfg.iceoryx2_config()?;
        let root = cfg.iceoryx2_root();
        std::fs::create_dir_all(&root).map_err(|source| ShmError::Io {
            op: "creating iceoryx2 root",
            path: root.clone(),
            source,
        })?;
        let root_dirs = RootDirs {
            config: iox.clone(),
            root: root.clone(),
            remove_root: is_default_root(cfg),
        };
        let node_name = NodeName::new(role.name()).map_err(|e| create("node name", role, e))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .config(&iox)
            .create::<S>()
            .map_err(|e| create("node", format!("{}:{}", cfg.run, role), e))?;

        let out_name = cfg.service_name(role);
        let in_name = cfg.service_name(role.peer());
        let out_service = open_pubsub(&node, &out_name)?;
        let in_service = open_pubsub(&node, &in_name)?;
        let out_event = open_event(&node, &out_name)?;
        let in_event = open_event(&node, &in_name)?;

        let port_name = PortName::new(role.name()).map_err(|e| create("port name", role, e))?;
        // Receiving side first: once the peer sees our publisher and notifier (created
        // last) everything it needs to talk to us exists.
        let in_sub = in_service
            .subscriber_builder()
            .name(&port_name)
            .buffer_size(SUBSCRIBER_BUFFER)
            .create()
            .map_err(|e| create("subscriber", &in_name, e))?;
        let in_listener = in_event
            .listener_builder()
            .name(&port_name)
            .create()
            .map_err(|e| create("listener", &in_name, e))?;

        let peer_subscriber: Arc<Mutex<Option<u128>>> = Arc::new(Mutex::new(None));
        let handler_peer = Arc::clone(&peer_subscriber);
        let stall_after = cfg.timeout;
        let out_pub = out_service
            .publisher_builder()
            .name(&port_name)
            .initial_max_slice_len(FRAME_CAPACITY)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(2)
            .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
            .set_backpressure_handler(move |info: &BackpressureInfo| {
                backpressure(&handler_peer, stall_after, info)
            })
            .create()
            .map_err(|e| create("publisher", &out_name, e))?;
        let out_notifier = out_event
            .notifier_builder()
            .name(&port_name)
            .default_event_id(EventId::new(EVENT_DATA))
            .create()
            .map_err(|e| create("notifier", &out_name, e))?;

        Ok(ShmLinkOf {
            out_pub,
            in_sub,
            out_notifier,
            in_listener,
            out_service,
            in_service,
            out_event,
            in_event,
            node,
            role,
            cfg: cfg.clone(),
            out_name,
            in_name_shared: Arc::from(in_name.as_str()),
            in_name,
            peer: None,
            peer_subscriber,
            peer_publisher: None,
            foreign: ForeignFrames::default(),
            last_foreign: None,
            known_publishers: 0,
            pending: None,
            goodbye: false,
            connect_runner: run_here,
            _root: root_dirs,
        })
    }

    /// This end's role.
    pub fn role(&self) -> Role {
        self.role
    }

    /// The config the link was opened with.
    pub fn config(&self) -> &LinkConfig {
        &self.cfg
    }

    /// Changes how this end waits (takes effect at the next receive).
    pub fn set_wait(&mut self, wait: WaitStrategy) {
        self.cfg.wait = wait;
    }

    /// Name of the service this end publishes on.
    pub fn out_service_name(&self) -> &str {
        &self.out_name
    }

    /// Name of the service this end subscribes to.
    pub fn in_service_name(&self) -> &str {
        &self.in_name
    }

    /// Waits (polling every 0.5 ms) until an alive peer node has all four of its ports
    /// connected to this run: a subscriber on our outgoing service, a listener on our
    /// outgoing event, a publisher on our incoming service and a notifier on our
    /// incoming event. Forgets any previous peer first, so call it again after a
    /// restarted peer. Watchers (nodes that only subscribe) are never taken for the peer.
    pub fn wait_for_peer(&mut self, timeout: Duration) -> Result<(), ShmError> {
        let start = Instant::now();
        self.peer = None;
        self.peer_publisher = None;
        if let Ok(mut p) = self.peer_subscriber.lock() {
            *p = None;
        }
        // Old wake-ups (a previous peer's goodbye) must not end the new session.
        self.drain_events()?;
        self.goodbye = false;
        loop {
            match self.find_peer()? {
                PeerSearch::Found {
                    node,
                    subscriber,
                    publisher,
                } => {
                    self.peer = Some(node);
                    self.peer_publisher = Some(publisher);
                    if let Ok(mut p) = self.peer_subscriber.lock() {
                        *p = Some(subscriber);
                    }
                    self.connect_now();
                    return Ok(());
                }
                PeerSearch::Missing(missing) => {
                    let after = start.elapsed();
                    if after >= timeout {
                        return Err(ShmError::Connect {
                            run: self.cfg.run.clone(),
                            after,
                            missing,
                        });
                    }
                }
            }
            std::thread::sleep(PEER_POLL);
        }
    }

    /// Connects our publisher to every subscriber, our subscriber to every publisher
    /// and our notifier to every listener of the run now (iceoryx2 maps the peer's data segment and opens the zero-copy
    /// connections), instead of lazily inside the next `send` / `recv`. That lazy
    /// path is iceoryx2's deepest per-frame call; doing it here keeps the per-frame
    /// path shallow (the firmware runner's 64 KiB control stack relies on it).
    /// [`ShmLinkOf::wait_for_peer`] calls it once the peer is found. A failure here is
    /// not an error: the next `send` / `recv` tries again and reports it.
    pub fn connect_now(&mut self) {
        self.known_publishers = self.in_service.dynamic_config().number_of_publishers();
        let _ = self.out_pub.update_connections();
        let _ = self.in_sub.update_connections();
        let _ = self.out_notifier.update_connections();
    }

    /// Sets how the connection update that a receive needs when a publisher joined or
    /// left the incoming service is run: `runner` gets a closure that calls
    /// [`ShmLinkOf::connect_now`] and must call it (once). iceoryx2 would otherwise do
    /// that update lazily inside the subscriber's `receive`, its deepest per-frame call
    /// (mapping the new publisher's segments); a caller on a small stack (the firmware
    /// runner) passes a runner that switches to a larger stack segment. Checked before
    /// every receive with one shared-memory read; the runner is called only when the
    /// number of publishers changed. Default: on the caller's stack.
    pub fn set_connect_runner(&mut self, runner: fn(&mut dyn FnMut())) {
        self.connect_runner = runner;
    }

    /// Sends one frame: copies it into a loaned shared-memory sample, publishes it and
    /// notifies the peer's listener. Notifying is cheap when the peer is awake (iceoryx2
    /// coalesces notifications until the listener drains them: one atomic, no syscall)
    /// and is what wakes a peer that blocks, whatever strategy either end uses.
    ///
    /// Errors: [`ShmError::FrameTooLarge`] (nothing sent), [`ShmError::PeerGone`] (no
    /// subscriber received it: the peer is not connected yet or closed its end),
    /// [`ShmError::PeerStalled`] (the peer's buffer stayed full for the config's
    /// timeout). A SIGKILLed peer is not noticed here: its stale subscriber still
    /// accepts frames until its resources are cleaned up.
    pub fn send(&mut self, frame: &[u8]) -> Result<(), ShmError> {
        if frame.len() > FRAME_CAPACITY {
            return Err(ShmError::FrameTooLarge {
                len: frame.len(),
                max: FRAME_CAPACITY,
            });
        }
        let sample = self
            .out_pub
            .loan_slice_uninit(frame.len())
            .map_err(|e| transport("loan", &self.out_name, e))?;
        let sample = sample.write_from_slice(frame);
        let delivered = sample.send().map_err(|e| match e {
            SendError::UnableToDeliver => ShmError::PeerStalled {
                service: self.out_name.clone(),
                after: self.cfg.timeout,
            },
            other => transport("send", &self.out_name, other),
        })?;
        if delivered == 0 {
            return Err(ShmError::PeerGone {
                service: self.out_name.clone(),
                detail: "no subscriber received the frame (peer not connected yet, or closed)",
            });
        }
        self.out_notifier
            .notify()
            .map_err(|e| transport("notify", &self.out_name, e))?;
        Ok(())
    }

    /// Receives the next frame into `buf`, waiting per the link's [`WaitStrategy`] for
    /// at most `timeout`. Returns the frame's length.
    ///
    /// Errors: [`ShmError::Timeout`] at the deadline (then ask
    /// [`ShmLink::peer_alive`]); [`ShmError::PeerGone`] when the peer closed its end and
    /// every frame it sent has been received; [`ShmError::BufferTooSmall`] (the frame is
    /// kept for the next call); [`ShmError::Interrupted`] when a signal interrupted a
    /// blocking wait.
    pub fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, ShmError> {
        let sample = self.next_sample(timeout)?;
        self.copy_out(sample, buf)
    }

    /// Like [`ShmLink::recv`], but hands the frame to `f` in place (no copy) and
    /// returns what `f` returns.
    pub fn recv_with<R>(
        &mut self,
        timeout: Duration,
        f: impl FnOnce(&[u8]) -> R,
    ) -> Result<R, ShmError> {
        let sample = self.next_sample(timeout)?;
        Ok(f(sample.payload()))
    }

    /// Returns a waiting frame without waiting: `Ok(None)` if there is none.
    pub fn try_recv(&mut self, buf: &mut [u8]) -> Result<Option<usize>, ShmError> {
        let sample = match self.pending.take() {
            Some(s) => s,
            None => match self.try_sample()? {
                Some(s) => s,
                None => return Ok(None),
            },
        };
        self.copy_out(sample, buf).map(Some)
    }

    /// Whether the peer is alive: the node found by the last `wait_for_peer` is listed
    /// as alive in this run's root (iceoryx2 node monitoring: a file lock the kernel
    /// releases when the process dies). Before any `wait_for_peer`: whether an alive
    /// node with all four peer ports is attached. A few file-system calls; cheap enough
    /// after every timeout, too slow for every tick.
    pub fn peer_alive(&self) -> bool {
        match self.peer {
            // One node's monitor and details instead of listing every node.
            Some(id) => matches!(
                iceoryx2::testing::get_node_state::<S>(&id, self.node.config()),
                Ok(Some(NodeState::Alive(_)))
            ),
            None => matches!(self.find_peer(), Ok(PeerSearch::Found { .. })),
        }
    }

    /// Removes the resources of dead nodes in this run's root (e.g. of a SIGKILLed
    /// peer), so a restarted peer can attach. Returns how many dead nodes were removed.
    pub fn cleanup_stale(&self) -> Result<usize, ShmError> {
        cleanup_dead(self.node.config(), &self.cfg.iceoryx2_root())
    }

    /// Copies a sample into `buf` or keeps it when `buf` is too small.
    fn copy_out(
        &mut self,
        sample: Sample<S, Frame, ()>,
        buf: &mut [u8],
    ) -> Result<usize, ShmError> {
        let frame = sample.payload();
        let len = frame.len();
        match buf.get_mut(..len) {
            Some(dst) => {
                dst.copy_from_slice(frame);
                Ok(len)
            }
            None => {
                self.pending = Some(sample);
                Err(ShmError::BufferTooSmall {
                    len,
                    cap: buf.len(),
                })
            }
        }
    }

    /// The next sample of the peer's publisher; samples of any other publisher are
    /// dropped and counted (before `wait_for_peer` found a peer, every sample counts).
    fn try_sample(&mut self) -> Result<Option<Sample<S, Frame, ()>>, ShmError> {
        loop {
            // A publisher joined or left: connect through the runner now, so that the
            // subscriber's `receive` below does not (see `set_connect_runner`).
            if self.publishers_changed() {
                let runner = self.connect_runner;
                runner(&mut || self.connect_now());
            }
            let sample = self
                .in_sub
                .receive()
                .map_err(|e| transport("receive", &self.in_name, e))?;
            let Some(sample) = sample else {
                return Ok(None);
            };
            let from = sample.header().publisher_id();
            match self.peer_publisher {
                Some(p) if p != from => self.count_foreign(from),
                _ => return Ok(Some(sample)),
            }
        }
    }

    /// Counts a frame of foreign publisher `from`: two counters and an id, nothing
    /// deeper (this is the per-frame path; the pid is looked up in `foreign`).
    fn count_foreign(&mut self, from: UniquePublisherId) {
        self.foreign.frames = self.foreign.frames.saturating_add(1);
        if self.last_foreign != Some(from) {
            self.last_foreign = Some(from);
            self.foreign.publishers = self.foreign.publishers.saturating_add(1);
        }
    }

    /// Whether the number of publishers on the incoming service changed since the last
    /// [`ShmLinkOf::connect_now`] (one shared-memory read, no system call). A new
    /// publisher (a second process injecting frames) makes the next receive connect
    /// to it, iceoryx2's deepest per-frame call; every look for a sample checks this
    /// first and connects through the runner of [`ShmLinkOf::set_connect_runner`].
    pub fn publishers_changed(&self) -> bool {
        self.in_service.dynamic_config().number_of_publishers() != self.known_publishers
    }

    /// Publishers on the incoming service now (the peer's, plus any intruder's; one
    /// shared-memory read).
    pub fn incoming_publishers(&self) -> usize {
        self.in_service.dynamic_config().number_of_publishers()
    }

    /// Frames dropped so far because a publisher other than the peer's sent them (a
    /// second process publishing on this run's incoming service). The receive calls
    /// never return such a frame once [`ShmLinkOf::wait_for_peer`] has found the peer.
    /// `last_pid` is looked up now (listing the service's publishers: iceoryx2's deep
    /// stack, a few µs), so it is known while that publisher is still attached.
    pub fn foreign(&self) -> ForeignFrames {
        let mut f = self.foreign;
        if let Some(from) = self.last_foreign {
            let mut node = None;
            self.in_service.dynamic_config().list_publishers(|d| {
                if d.publisher_id == from {
                    node = Some(d.node_id);
                    CallbackProgression::Stop
                } else {
                    CallbackProgression::Continue
                }
            });
            f.last_pid = node
                .and_then(|n| n.pid::<S>().ok())
                .and_then(|p| u32::try_from(p.value()).ok());
        }
        f
    }

    /// The run's nodes other than this end's, by state (lists the run's root: a few
    /// file-system calls per node; for start-up and timeouts, not for every frame).
    /// A board whose host never attached uses it to tell "not started yet" (no node)
    /// from "died" (a dead node and no alive one).
    pub fn other_nodes(&self) -> OtherNodes {
        count_nodes::<S>(self.node.config(), Some(*self.node.id()))
    }

    fn next_sample(&mut self, timeout: Duration) -> Result<Sample<S, Frame, ()>, ShmError> {
        if let Some(s) = self.pending.take() {
            return Ok(s);
        }
        if let Some(s) = self.try_sample()? {
            return Ok(s);
        }
        let start = Instant::now();
        let deadline = start + timeout;
        match self.cfg.wait {
            WaitStrategy::BusyPoll => self.busy_poll(start, deadline),
            WaitStrategy::Blocking => self.block(start, deadline),
            WaitStrategy::Adaptive { spin } => {
                let spin_until = start + spin.min(timeout);
                loop {
                    std::thread::yield_now();
                    if let Some(s) = self.try_sample()? {
                        return Ok(s);
                    }
                    if Instant::now() >= spin_until {
                        break;
                    }
                }
                self.block(start, deadline)
            }
        }
    }

    fn busy_poll(
        &mut self,
        start: Instant,
        deadline: Instant,
    ) -> Result<Sample<S, Frame, ()>, ShmError> {
        let mut next_goodbye_check = start + BUSY_GOODBYE_CHECK;
        loop {
            for _ in 0..16 {
                core::hint::spin_loop();
                if let Some(s) = self.try_sample()? {
                    return Ok(s);
                }
            }
            let now = Instant::now();
            if now >= next_goodbye_check {
                next_goodbye_check = now + BUSY_GOODBYE_CHECK;
                self.drain_events()?;
                self.check_goodbye()?;
            }
            if now >= deadline {
                return Err(self.timeout_error(start));
            }
        }
    }

    fn block(
        &mut self,
        start: Instant,
        deadline: Instant,
    ) -> Result<Sample<S, Frame, ()>, ShmError> {
        loop {
            if let Some(s) = self.try_sample()? {
                return Ok(s);
            }
            self.check_goodbye()?;
            let now = Instant::now();
            if now >= deadline {
                return Err(self.timeout_error(start));
            }
            let mut bye = false;
            self.in_listener
                .timed_wait(|e| bye |= is_goodbye(e.id), deadline - now)
                .map_err(|e| self.wait_error(e))?;
            self.goodbye |= bye;
        }
    }

    /// Collects pending events without waiting; remembers a goodbye.
    fn drain_events(&mut self) -> Result<(), ShmError> {
        let mut bye = false;
        self.in_listener
            .try_wait(|e| bye |= is_goodbye(e.id))
            .map_err(|e| self.wait_error(e))?;
        self.goodbye |= bye;
        Ok(())
    }

    /// After a goodbye event: `PeerGone` if the peer's publisher is really gone (all
    /// its frames were received before, since the caller checked the subscriber first).
    fn check_goodbye(&mut self) -> Result<(), ShmError> {
        if !self.goodbye {
            return Ok(());
        }
        if self.peer_detached() {
            return Err(ShmError::PeerGone {
                service: self.in_name.clone(),
                detail: "the peer closed its end (its publisher is gone)",
            });
        }
        // Someone else's notifier went away (a watcher, or an old peer): not ours.
        self.goodbye = false;
        Ok(())
    }

    /// Whether no publisher of the peer (or, with no known peer, of any other node) is
    /// attached to the incoming service.
    fn peer_detached(&self) -> bool {
        let me = *self.node.id();
        let peer = self.peer;
        let mut attached = false;
        self.in_service.dynamic_config().list_publishers(|d| {
            let ours = match peer {
                Some(p) => d.node_id == p,
                None => d.node_id != me,
            };
            if ours {
                attached = true;
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
        !attached
    }

    fn find_peer(&self) -> Result<PeerSearch, ShmError> {
        let me = *self.node.id();
        let mut candidates: Vec<(UniqueNodeId, u128)> = Vec::new();
        self.out_service.dynamic_config().list_subscribers(|d| {
            if d.node_id != me {
                candidates.push((d.node_id, d.subscriber_id.value()));
            }
            CallbackProgression::Continue
        });
        if candidates.is_empty() {
            return Ok(PeerSearch::Missing(format!(
                "no subscriber of another node on {:?}",
                self.out_name
            )));
        }
        let mut why = Vec::new();
        for (node, subscriber) in candidates {
            let mut missing = Vec::new();
            let publisher = find_publisher(&self.in_service, node);
            if publisher.is_none() {
                missing.push(format!("publisher on {:?}", self.in_name));
            }
            if !has_listener(&self.out_event, node) {
                missing.push(format!("listener on event {:?}", self.out_name));
            }
            if !has_notifier(&self.in_event, node) {
                missing.push(format!("notifier on event {:?}", self.in_name));
            }
            let Some(publisher) = publisher.filter(|_| missing.is_empty()) else {
                why.push(format!(
                    "node {} lacks {}",
                    node.value(),
                    missing.join(", ")
                ));
                continue;
            };
            match iceoryx2::testing::get_node_state::<S>(&node, self.node.config()) {
                Ok(Some(NodeState::Alive(_))) => {
                    return Ok(PeerSearch::Found {
                        node,
                        subscriber,
                        publisher,
                    });
                }
                Ok(Some(NodeState::Dead(_))) => why.push(format!(
                    "node {} is dead (stale resources; cleanup_stale removes them)",
                    node.value()
                )),
                Ok(_) => why.push(format!("node {} is not accessible", node.value())),
                Err(e) => {
                    return Err(transport("list nodes", &self.cfg.run, e));
                }
            }
        }
        Ok(PeerSearch::Missing(why.join("; ")))
    }

    fn timeout_error(&self, start: Instant) -> ShmError {
        ShmError::Timeout {
            service: Arc::clone(&self.in_name_shared),
            after: start.elapsed(),
        }
    }

    fn wait_error(&self, e: iceoryx2::port::listener::ListenerWaitError) -> ShmError {
        match e {
            iceoryx2::port::listener::ListenerWaitError::InterruptSignal => ShmError::Interrupted {
                service: Arc::clone(&self.in_name_shared),
            },
            other => transport("wait", &self.in_name, other),
        }
    }
}

/// The default connect runner: calls `f` on the caller's stack.
fn run_here(f: &mut dyn FnMut()) {
    f();
}

fn is_goodbye(id: EventId) -> bool {
    matches!(id.as_value(), EVENT_GOODBYE | EVENT_DEAD)
}

/// The publisher's backpressure policy: a watcher with a full buffer loses the frame; the
/// peer (or any subscriber while no peer is known) gets up to `stall_after` to make room,
/// then the send fails with `UnableToDeliver` ([`ShmError::PeerStalled`]).
fn backpressure(
    peer: &Mutex<Option<u128>>,
    stall_after: Duration,
    info: &BackpressureInfo,
) -> BackpressureAction {
    let peer = peer.lock().map(|p| *p).unwrap_or(None);
    match peer {
        Some(p) if p != info.receiver_port_id => BackpressureAction::DiscardData,
        _ if info.elapsed_time >= stall_after => BackpressureAction::DiscardDataAndFail,
        _ => BackpressureAction::Retry,
    }
}

/// The publisher `node` has on service `s`, if any.
fn find_publisher<S: Service>(
    s: &publish_subscribe::PortFactory<S, Frame, ()>,
    node: UniqueNodeId,
) -> Option<UniquePublisherId> {
    let mut found = None;
    s.dynamic_config().list_publishers(|d| {
        if d.node_id == node {
            found = Some(d.publisher_id);
        }
        stop_if(found.is_some())
    });
    found
}

fn has_listener<S: Service>(s: &event_factory::PortFactory<S>, node: UniqueNodeId) -> bool {
    let mut found = false;
    s.dynamic_config().list_listeners(|d| {
        found |= d.node_id == node;
        stop_if(found)
    });
    found
}

fn has_notifier<S: Service>(s: &event_factory::PortFactory<S>, node: UniqueNodeId) -> bool {
    let mut found = false;
    s.dynamic_config().list_notifiers(|d| {
        found |= d.node_id == node;
        stop_if(found)
    });
    found
}

fn stop_if(done: bool) -> CallbackProgression {
    if done {
        CallbackProgression::Stop
    } else {
        CallbackProgression::Continue
    }
}

fn open_pubsub<S: Service>(
    node: &Node<S>,
    name: &str,
) -> Result<publish_subscribe::PortFactory<S, Frame, ()>, ShmError> {
    let service_name = ServiceName::new(name).map_err(|e| create("service name", name, e))?;
    retry_in_flux(name, "publish-subscribe service", || {
        node.service_builder(&service_name)
            .publish_subscribe::<Frame>()
            .enable_safe_overflow(false)
            .history_size(0)
            .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
            .subscriber_max_borrowed_samples(2)
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_publishers(MAX_PUBLISHERS)
            .open_or_create()
    })
}

fn open_event<S: Service>(
    node: &Node<S>,
    name: &str,
) -> Result<event_factory::PortFactory<S>, ShmError> {
    let service_name = ServiceName::new(name).map_err(|e| create("service name", name, e))?;
    retry_in_flux(name, "event service", || {
        node.service_builder(&service_name)
            .event()
            .event_id_max_value(EVENT_ID_MAX)
            .notifier_dropped_event(EventId::new(EVENT_GOODBYE))
            .notifier_dead_event(EventId::new(EVENT_DEAD))
            .open_or_create()
    })
}

/// Retries `open_or_create` while another process is creating or removing the same
/// service (both ends open concurrently; a previous run with the same name may be
/// going away). Other failures are returned at once.
fn retry_in_flux<T, E: core::fmt::Debug>(
    name: &str,
    what: &'static str,
    mut f: impl FnMut() -> Result<T, E>,
) -> Result<T, ShmError> {
    let start = Instant::now();
    loop {
        match f() {
            Ok(v) => return Ok(v),
            Err(e) => {
                let text = format!("{e:?}");
                let transient = [
                    "SystemInFlux",
                    "IsMarkedForDestruction",
                    "HangsInCreation",
                    "ServiceInCorruptedState",
                    "IsBeingCreatedByAnotherInstance",
                    "AlreadyExists",
                    "DoesNotExist",
                ]
                .iter()
                .any(|t| text.contains(t));
                if !transient || start.elapsed() >= OPEN_RETRY {
                    return Err(ShmError::Create {
                        what,
                        name: name.to_string(),
                        reason: text,
                    });
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    }
}

/// The nodes under `config`'s root and prefix other than `me`, by state.
pub(crate) fn count_nodes<S: Service>(
    config: &iceoryx2::config::Config,
    me: Option<UniqueNodeId>,
) -> OtherNodes {
    let mut n = OtherNodes::default();
    let _ = Node::<S>::list(config, |state| {
        match state {
            NodeState::Alive(v) if Some(*v.id()) != me => n.alive += 1,
            NodeState::Dead(_) => n.dead += 1,
            NodeState::Alive(_) => {}
            _ => n.unknown += 1,
        }
        CallbackProgression::Continue
    });
    n
}

/// Removes the stale resources of every dead node under `config`'s root and prefix.
pub(crate) fn cleanup_dead(
    config: &iceoryx2::config::Config,
    root: &std::path::Path,
) -> Result<usize, ShmError> {
    if !root.exists() {
        return Ok(0);
    }
    let mut dead = Vec::new();
    Node::<Svc>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| transport("list nodes", &root.display().to_string(), e))?;
    let mut removed = 0;
    for view in dead {
        match view.blocking_remove_stale_resources(Duration::from_millis(500)) {
            Ok(()) => removed += 1,
            Err(e) => {
                return Err(transport(
                    "remove stale resources",
                    &root.display().to_string(),
                    e,
                ));
            }
        }
    }
    Ok(removed)
}

/// Cleans the run's root when the link is dropped (after the node): see
/// [`remove_empty_root`].
struct RootDirs {
    config: iceoryx2::config::Config,
    root: PathBuf,
    remove_root: bool,
}

impl Drop for RootDirs {
    fn drop(&mut self) {
        remove_empty_root(&self.config, &self.root, self.remove_root);
    }
}

/// When no node (alive or dead) is left in the run's root: removes iceoryx2's
/// per-prefix global management segment (`/dev/shm/<prefix>…_node.<version>.global_mgmt`,
/// a node counter iceoryx2 0.10 never removes by itself), then the empty `nodes/` and
/// `services/` directories, and `root` itself when `remove_root`. Never fails: anything
/// still in use by the other end stays.
pub(crate) fn remove_empty_root(
    config: &iceoryx2::config::Config,
    root: &std::path::Path,
    remove_root: bool,
) {
    let mut nodes = 0usize;
    let listed = Node::<Svc>::list(config, |_| {
        nodes += 1;
        CallbackProgression::Continue
    });
    if listed.is_ok() && nodes == 0 {
        // SAFETY: iceoryx2 asks that no other process uses the domain (root + prefix).
        // No node is left in it; a node being created concurrently only loses the
        // counter's continuity, and node ids also carry pid and creation time.
        let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<Svc>(config) };
    }
    remove_if_empty(&root.join("nodes"));
    remove_if_empty(&root.join("services"));
    if remove_root {
        remove_if_empty(root);
    }
}

pub(crate) fn create(
    what: &'static str,
    name: impl core::fmt::Display,
    e: impl core::fmt::Debug,
) -> ShmError {
    ShmError::Create {
        what,
        name: name.to_string(),
        reason: format!("{e:?}"),
    }
}

pub(crate) fn transport(op: &'static str, service: &str, e: impl core::fmt::Debug) -> ShmError {
    ShmError::Transport {
        op,
        service: service.to_string(),
        reason: format!("{e:?}"),
    }
}
