//! A run's **telemetry service**, for watchers: the host publishes one [`WatchSample`]
//! (tick, pose, motor bits, critic signal, lights, bump) per tick on
//! `<run>/telemetry` in the run's own iceoryx2 domain ([`LinkConfig::iceoryx2_root`] /
//! [`LinkConfig::iceoryx2_prefix`] of `LinkConfig::new(run)`), and a watcher in any
//! language subscribes to it with iceoryx2's own bindings.
//!
//! The service is separate from the lockstep link (which may move to a new run name
//! when a firmware process is restarted): a watcher stays attached to the run for its
//! whole life. Watchers never slow the run down: safe overflow is on (a watcher that
//! reads too slowly loses its oldest samples) and publishing never waits.
//!
//! Payload: `[u8]` (type `u8`, `Dynamic`, size 1, alignment 1; user header `()`), one
//! sample = the postcard encoding of [`WatchSample`] (see its docs for the bytes).

use core::time::Duration;
use std::time::Instant;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::Service;
use iceoryx2::service::port_factory::publish_subscribe;

use crate::config::is_default_root;
use crate::link::{create, remove_empty_root, transport};
use crate::service::Pooled;
use crate::{LinkConfig, ShmError};

/// Last segment of the telemetry service's name: `<run>/telemetry`.
pub const TELEMETRY_SUFFIX: &str = "telemetry";
/// The first byte of every [`WatchSample`]: the layout's version.
pub const WATCH_FORMAT: u8 = 1;
/// Longest encoded [`WatchSample`] (bytes).
pub const WATCH_SAMPLE_MAX: usize = 1 + 5 + 3 * 8 + 1 + 1 + 5 + 1;
/// Samples a watcher's subscriber may buffer (older ones are overwritten).
pub const WATCH_BUFFER: usize = 128;
/// Watchers (subscribers) the telemetry service admits at once.
pub const MAX_WATCHERS: usize = 8;
/// iceoryx2 node name of the telemetry's publisher.
pub const TELEMETRY_NODE: &str = "host";
/// iceoryx2 node name [`TelemetrySubscriber`] uses.
pub const WATCHER_NODE: &str = "watcher";

/// One tick of a run as a watcher sees it, after the world stepped.
///
/// Encoding (postcard 1.x, as the protocol's frames: docs/PROTOCOL.md §1), in this
/// order, nothing else:
///
/// | bytes | field | type |
/// |---|---|---|
/// | 1 | format, [`WATCH_FORMAT`] = 1 | u8 |
/// | 1–5 | `tick` | u32, unsigned LEB128 varint |
/// | 8 | `x` | f64, IEEE-754 little-endian |
/// | 8 | `y` | f64 LE |
/// | 8 | `heading_deg` | f64 LE |
/// | 1 | `motor` | u8 |
/// | 1 | `signal` | i8, two's complement |
/// | 1–5 | `lights` | u32 varint |
/// | 1 | `bumped` | bool: 0 or 1 |
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct WatchSample {
    /// Ticks stepped so far in this run (1 after the first step).
    pub tick: u32,
    /// East coordinate of the robot's centre.
    pub x: f64,
    /// North coordinate of the robot's centre.
    pub y: f64,
    /// Heading in degrees, counter-clockwise from east.
    pub heading_deg: f64,
    /// The motor bits of this tick.
    pub motor: u8,
    /// The critic's signal of this tick (-1, 0, 1).
    pub signal: i8,
    /// Lights extinguished so far.
    pub lights: u32,
    /// Whether the robot bumped into something this tick.
    pub bumped: bool,
}

impl WatchSample {
    /// Encodes the sample into `buf` (see the type's docs); returns the length.
    pub fn encode(&self, buf: &mut [u8; WATCH_SAMPLE_MAX]) -> usize {
        let mut w = Writer { buf, at: 0 };
        w.byte(WATCH_FORMAT);
        w.varint(self.tick);
        for v in [self.x, self.y, self.heading_deg] {
            for b in v.to_le_bytes() {
                w.byte(b);
            }
        }
        w.byte(self.motor);
        w.byte(self.signal.to_le_bytes()[0]);
        w.varint(self.lights);
        w.byte(u8::from(self.bumped));
        w.at
    }

    /// Decodes one sample; the whole payload must be consumed.
    ///
    /// # Errors
    /// [`ShmError::InvalidConfig`] naming the first byte that is wrong.
    pub fn decode(bytes: &[u8]) -> Result<WatchSample, ShmError> {
        let mut r = Reader { bytes, at: 0 };
        let format = r.byte()?;
        if format != WATCH_FORMAT {
            return Err(bad(format!(
                "telemetry sample of format {format}; this build reads format {WATCH_FORMAT}"
            )));
        }
        let tick = r.varint()?;
        let x = r.f64()?;
        let y = r.f64()?;
        let heading_deg = r.f64()?;
        let motor = r.byte()?;
        let signal = i8::from_le_bytes([r.byte()?]);
        let lights = r.varint()?;
        let bumped = match r.byte()? {
            0 => false,
            1 => true,
            b => {
                return Err(bad(format!(
                    "telemetry sample: bumped byte {b} is not 0 or 1"
                )));
            }
        };
        if r.at != bytes.len() {
            return Err(bad(format!(
                "telemetry sample: {} bytes left after a complete sample",
                bytes.len() - r.at
            )));
        }
        Ok(WatchSample {
            tick,
            x,
            y,
            heading_deg,
            motor,
            signal,
            lights,
            bumped,
        })
    }
}

fn bad(what: String) -> ShmError {
    ShmError::InvalidConfig { what }
}

struct Writer<'a> {
    buf: &'a mut [u8; WATCH_SAMPLE_MAX],
    at: usize,
}

impl Writer<'_> {
    fn byte(&mut self, b: u8) {
        if let Some(slot) = self.buf.get_mut(self.at) {
            *slot = b;
            self.at += 1;
        }
    }
    fn varint(&mut self, mut v: u32) {
        loop {
            let low = (v & 0x7f) as u8;
            v >>= 7;
            if v == 0 {
                self.byte(low);
                return;
            }
            self.byte(low | 0x80);
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn byte(&mut self) -> Result<u8, ShmError> {
        let b = self.bytes.get(self.at).copied().ok_or_else(|| {
            bad(format!(
                "telemetry sample ends after {} bytes, in the middle of a field",
                self.at
            ))
        })?;
        self.at += 1;
        Ok(b)
    }
    fn varint(&mut self) -> Result<u32, ShmError> {
        let mut v: u64 = 0;
        for i in 0..5 {
            let b = self.byte()?;
            v |= u64::from(b & 0x7f) << (7 * i);
            if b & 0x80 == 0 {
                return u32::try_from(v)
                    .map_err(|_| bad(format!("telemetry sample: varint {v} overflows a u32")));
            }
        }
        Err(bad("telemetry sample: varint longer than 5 bytes".into()))
    }
    fn f64(&mut self) -> Result<f64, ShmError> {
        let mut b = [0u8; 8];
        for slot in &mut b {
            *slot = self.byte()?;
        }
        Ok(f64::from_le_bytes(b))
    }
}

/// The telemetry service's name for run `cfg.run`: `<run>/telemetry`.
pub fn telemetry_service_name(cfg: &LinkConfig) -> String {
    format!("{}/{TELEMETRY_SUFFIX}", cfg.run)
}

fn open_service<S: Service>(
    node: &Node<S>,
    name: &str,
) -> Result<publish_subscribe::PortFactory<S, [u8], ()>, ShmError> {
    let service_name = ServiceName::new(name).map_err(|e| create("service name", name, e))?;
    node.service_builder(&service_name)
        .publish_subscribe::<[u8]>()
        .enable_safe_overflow(true)
        .history_size(1)
        .subscriber_max_buffer_size(WATCH_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .max_subscribers(MAX_WATCHERS)
        .max_publishers(2)
        .open_or_create()
        .map_err(|e| create("telemetry service", name, e))
}

fn node_of<S: Service>(cfg: &LinkConfig, name: &str) -> Result<Node<S>, ShmError> {
    let iox = cfg.iceoryx2_config()?;
    let root = cfg.iceoryx2_root();
    std::fs::create_dir_all(&root).map_err(|source| ShmError::Io {
        op: "creating iceoryx2 root",
        path: root.clone(),
        source,
    })?;
    let node_name = NodeName::new(name).map_err(|e| create("node name", name, e))?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .config(&iox)
        .create::<S>()
        .map_err(|e| create("node", format!("{}:{name}", cfg.run), e))
}

/// The host's end of a run's telemetry: publishes [`WatchSample`]s, counts watchers.
/// Dropping it removes its node and, when it was the last node of its domain, the
/// domain's counter segment and directories (as [`crate::ShmLink`] does).
pub struct TelemetryPublisher {
    // Field order = drop order: ports, service, node, then the root's leftovers.
    publisher: Publisher<Pooled, [u8], ()>,
    service: publish_subscribe::PortFactory<Pooled, [u8], ()>,
    _node: Node<Pooled>,
    cfg: LinkConfig,
    name: String,
    _dirs: DomainDirs,
}

impl core::fmt::Debug for TelemetryPublisher {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("TelemetryPublisher")
            .field("service", &self.name)
            .finish_non_exhaustive()
    }
}

impl TelemetryPublisher {
    /// Opens the telemetry service of run `cfg.run` (creates the domain's root if
    /// needed, a node named [`TELEMETRY_NODE`], the service and its publisher).
    ///
    /// # Errors
    /// A bad config or an iceoryx2 failure, naming what could not be created.
    pub fn open(cfg: &LinkConfig) -> Result<TelemetryPublisher, ShmError> {
        let node = node_of::<Pooled>(cfg, TELEMETRY_NODE)?;
        let name = telemetry_service_name(cfg);
        let service = open_service(&node, &name)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(WATCH_SAMPLE_MAX)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| create("telemetry publisher", &name, e))?;
        Ok(TelemetryPublisher {
            publisher,
            service,
            _node: node,
            cfg: cfg.clone(),
            name,
            _dirs: DomainDirs::of(cfg),
        })
    }

    /// The service's name, `<run>/telemetry`.
    pub fn service_name(&self) -> &str {
        &self.name
    }

    /// The run's domain (root and prefix a watcher needs).
    pub fn config(&self) -> &LinkConfig {
        &self.cfg
    }

    /// Publishes one sample to every watcher; never waits. Returns how many watchers
    /// received it.
    ///
    /// # Errors
    /// The loan or the send failed (the run should go on; watchers just miss it).
    pub fn publish(&mut self, sample: &WatchSample) -> Result<usize, ShmError> {
        let mut buf = [0u8; WATCH_SAMPLE_MAX];
        let n = sample.encode(&mut buf);
        let bytes = buf.get(..n).unwrap_or(&buf);
        let s = self
            .publisher
            .loan_slice_uninit(n)
            .map_err(|e| transport("loan", &self.name, e))?;
        s.write_from_slice(bytes)
            .send()
            .map_err(|e| transport("send", &self.name, e))
    }

    /// Watchers (subscribers of the telemetry service) connected now.
    pub fn watchers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Waits until at least one watcher is connected, polling every 10 ms, for at most
    /// `timeout` (`None`: no limit) or until `stop()` says so. Returns whether a watcher
    /// came.
    pub fn wait_for_watcher(&self, timeout: Option<Duration>, stop: impl Fn() -> bool) -> bool {
        let start = Instant::now();
        loop {
            // Connected: listed in the service, and reachable from this publisher (so the
            // first tick after the wait reaches it).
            if self.watchers() > 0 && self.publisher.update_connections().is_ok() {
                return true;
            }
            if stop() || timeout.is_some_and(|t| start.elapsed() >= t) {
                return false;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// Removes a telemetry domain's leftovers (counter segment, empty directories) once its
/// last node is gone; the last field of the ends below, so it runs after their nodes.
struct DomainDirs {
    config: Option<iceoryx2::config::Config>,
    root: std::path::PathBuf,
    remove_root: bool,
}

impl DomainDirs {
    fn of(cfg: &LinkConfig) -> DomainDirs {
        DomainDirs {
            config: cfg.iceoryx2_config().ok(),
            root: cfg.iceoryx2_root(),
            remove_root: is_default_root(cfg),
        }
    }
}

impl Drop for DomainDirs {
    fn drop(&mut self) {
        if let Some(c) = &self.config {
            remove_empty_root(c, &self.root, self.remove_root);
        }
    }
}

/// A watcher of one run's telemetry (the Rust counterpart of `examples/watch.py`): a
/// node named [`WATCHER_NODE`] in the run's domain and a subscriber to
/// `<run>/telemetry`, over plain `ipc::Service`. Dropping it removes its node and, if
/// it was the last, the domain's leftovers.
pub struct TelemetrySubscriber {
    subscriber: Subscriber<ipc::Service, [u8], ()>,
    _service: publish_subscribe::PortFactory<ipc::Service, [u8], ()>,
    _node: Node<ipc::Service>,
    _dirs: DomainDirs,
    name: String,
}

impl core::fmt::Debug for TelemetrySubscriber {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("TelemetrySubscriber")
            .field("service", &self.name)
            .finish_non_exhaustive()
    }
}

impl TelemetrySubscriber {
    /// Subscribes to run `cfg.run`'s telemetry. The service must exist (the run is
    /// live); it is opened, never created.
    ///
    /// # Errors
    /// [`ShmError::Create`] saying the run's telemetry service could not be opened.
    pub fn open(cfg: &LinkConfig) -> Result<TelemetrySubscriber, ShmError> {
        let root = cfg.iceoryx2_root();
        if !root.join("services").is_dir() {
            return Err(ShmError::Create {
                what: "telemetry subscriber",
                name: telemetry_service_name(cfg),
                reason: format!(
                    "no live run {:?}: its iceoryx2 root {} holds no services",
                    cfg.run,
                    root.display()
                ),
            });
        }
        let node = node_of::<ipc::Service>(cfg, WATCHER_NODE)?;
        let name = telemetry_service_name(cfg);
        let service_name = ServiceName::new(&name).map_err(|e| create("service name", &name, e))?;
        let service = node
            .service_builder(&service_name)
            .publish_subscribe::<[u8]>()
            .open()
            .map_err(|e| create("telemetry service (open)", &name, e))?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(WATCH_BUFFER)
            .create()
            .map_err(|e| create("telemetry subscriber", &name, e))?;
        Ok(TelemetrySubscriber {
            subscriber,
            _service: service,
            _node: node,
            _dirs: DomainDirs::of(cfg),
            name,
        })
    }

    /// The next sample, polling every millisecond for at most `timeout`; `Ok(None)`
    /// when none came.
    ///
    /// # Errors
    /// A receive failure, or a payload that does not decode.
    pub fn recv(&self, timeout: Duration) -> Result<Option<WatchSample>, ShmError> {
        let start = Instant::now();
        loop {
            if let Some(s) = self
                .subscriber
                .receive()
                .map_err(|e| transport("receive", &self.name, e))?
            {
                return WatchSample::decode(s.payload()).map(Some);
            }
            if start.elapsed() >= timeout {
                return Ok(None);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Whether the run's telemetry still has a publisher (the run is live).
    pub fn publisher_alive(&self) -> bool {
        self._service.dynamic_config().number_of_publishers() > 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bytes docs/SHM.md and examples/watch.py document for this sample.
    const GOLDEN: [u8; 31] = [
        0x01, // format
        0xac, 0x02, // tick 300
        0, 0, 0, 0, 0, 0, 0xf8, 0x3f, // x 1.5
        0, 0, 0, 0, 0, 0, 0x04, 0xc0, // y -2.5
        0, 0, 0, 0, 0, 0x80, 0x56, 0x40, // heading 90.0
        0x05, // motor
        0xff, // signal -1
        0x02, // lights
        0x01, // bumped
    ];

    fn golden_sample() -> WatchSample {
        WatchSample {
            tick: 300,
            x: 1.5,
            y: -2.5,
            heading_deg: 90.0,
            motor: 5,
            signal: -1,
            lights: 2,
            bumped: true,
        }
    }

    #[test]
    fn watch_sample_encodes_to_the_documented_golden_bytes() {
        let mut buf = [0u8; WATCH_SAMPLE_MAX];
        let n = golden_sample().encode(&mut buf);
        assert_eq!(&buf[..n], &GOLDEN[..]);
        assert_eq!(WatchSample::decode(&GOLDEN).unwrap(), golden_sample());
    }

    #[test]
    fn watch_sample_of_largest_values_fits_and_round_trips() {
        let s = WatchSample {
            tick: u32::MAX,
            lights: u32::MAX,
            x: f64::MIN,
            ..WatchSample::default()
        };
        let mut buf = [0u8; WATCH_SAMPLE_MAX];
        let n = s.encode(&mut buf);
        assert_eq!(n, WATCH_SAMPLE_MAX);
        assert_eq!(WatchSample::decode(&buf[..n]).unwrap(), s);
    }

    #[test]
    fn bad_watch_samples_are_refused_with_the_reason() {
        let e = WatchSample::decode(&GOLDEN[..10]).unwrap_err().to_string();
        assert!(e.contains("ends after 10 bytes"), "{e}");
        let mut other = GOLDEN;
        other[0] = 2;
        let e = WatchSample::decode(&other).unwrap_err().to_string();
        assert!(e.contains("format 2"), "{e}");
        let mut long = GOLDEN.to_vec();
        long.push(0);
        let e = WatchSample::decode(&long).unwrap_err().to_string();
        assert!(e.contains("1 bytes left"), "{e}");
    }

    #[test]
    fn a_watcher_receives_published_samples_and_nothing_is_left_after_both_close() {
        let cfg = LinkConfig::unique("watch-unit");
        let mut p = TelemetryPublisher::open(&cfg).unwrap();
        assert_eq!(p.watchers(), 0);
        assert!(!p.wait_for_watcher(Some(Duration::from_millis(30)), || false));
        let w = TelemetrySubscriber::open(&cfg).unwrap();
        assert_eq!(p.watchers(), 1);
        assert!(p.wait_for_watcher(None, || false));
        let mut got = None;
        for tick in 1..=20 {
            let s = WatchSample {
                tick,
                ..golden_sample()
            };
            p.publish(&s).unwrap();
            if let Some(r) = w.recv(Duration::from_millis(1)).unwrap() {
                got = Some(r);
            }
        }
        let got = got.expect("the watcher got no sample in 20 ticks");
        assert_eq!(got.x, 1.5);
        assert!(w.publisher_alive());
        drop(p);
        assert!(!w.publisher_alive());
        drop(w);
        let left = crate::run_resources(&cfg);
        assert!(left.is_empty(), "left behind: {left:?}");
    }

    #[test]
    fn subscribing_to_a_run_that_is_not_live_says_so() {
        let cfg = LinkConfig::unique("watch-none");
        let e = TelemetrySubscriber::open(&cfg).unwrap_err().to_string();
        assert!(e.contains("no live run"), "{e}");
    }
}
