//! What a link is configured with: the run's name, where its iceoryx2 resources live,
//! how a receiver waits, and how long.

use core::fmt;
use core::str::FromStr;
use core::time::Duration;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};

use crate::ShmError;

/// Longest accepted run name (bytes). Run names become part of service names.
pub const MAX_RUN_LEN: usize = 64;

/// Default spin budget of [`WaitStrategy::Adaptive`] before it blocks on the event.
pub const DEFAULT_SPIN: Duration = Duration::from_micros(200);

/// Default per-receive deadline of a [`LinkConfig`].
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(2);

/// Directory under [`std::env::temp_dir`] that holds the per-run roots when
/// [`LinkConfig::root`] is `None`.
pub const DEFAULT_ROOT_DIR: &str = "crill-iox2";

/// The longest path a unix datagram socket may have (`sun_path` minus the NUL).
/// iceoryx2's event sockets live directly in the root: `<root><prefix><u128 id>.event`.
const SUN_PATH_MAX: usize = 107;
/// `<u128 in decimal>` (39) + `.event` (6).
const EVENT_SOCKET_NAME_MAX: usize = 45;

/// How a receiver waits for the next frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitStrategy {
    /// Spin on the subscriber (`core::hint::spin_loop`), never sleep. Lowest latency when
    /// the two processes sit on different cores; collapses (milliseconds per round
    /// trip) when both share one core, because the spinner eats the peer's time slice.
    BusyPoll,
    /// Sleep on the iceoryx2 event (the listener's socket) until the peer notifies.
    /// An idle side uses no CPU; each wake-up costs a scheduler hop
    /// (tens of microseconds across cores).
    Blocking,
    /// Spin with `std::thread::yield_now` for at most `spin`, then block like
    /// [`WaitStrategy::Blocking`]. Yielding lets a peer on the same core run, so this
    /// does not collapse in any placement. The default (with [`DEFAULT_SPIN`]).
    Adaptive {
        /// How long to spin before blocking.
        spin: Duration,
    },
}

impl Default for WaitStrategy {
    fn default() -> Self {
        WaitStrategy::Adaptive { spin: DEFAULT_SPIN }
    }
}

impl WaitStrategy {
    /// All three strategies with default parameters, for benches and tests.
    pub const ALL: [WaitStrategy; 3] = [
        WaitStrategy::BusyPoll,
        WaitStrategy::Blocking,
        WaitStrategy::Adaptive { spin: DEFAULT_SPIN },
    ];

    /// Short name: `busy-poll`, `blocking` or `adaptive`.
    pub fn name(&self) -> &'static str {
        match self {
            WaitStrategy::BusyPoll => "busy-poll",
            WaitStrategy::Blocking => "blocking",
            WaitStrategy::Adaptive { .. } => "adaptive",
        }
    }
}

impl fmt::Display for WaitStrategy {
    /// `busy-poll`, `blocking` or `adaptive:<spin in µs>us`; parsed back by [`FromStr`].
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WaitStrategy::Adaptive { spin } => write!(f, "adaptive:{}us", spin.as_micros()),
            other => f.write_str(other.name()),
        }
    }
}

impl FromStr for WaitStrategy {
    type Err = ShmError;

    /// Accepts `busy-poll` (or `busy`), `blocking`, `adaptive` (default spin) and
    /// `adaptive:<n>us` / `adaptive:<n>ms` / `adaptive:<n>` (µs).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || ShmError::InvalidConfig {
            what: format!(
                "wait strategy {s:?}: expected busy-poll, blocking, adaptive or adaptive:<n>us"
            ),
        };
        match s {
            "busy-poll" | "busy" | "busypoll" => Ok(WaitStrategy::BusyPoll),
            "blocking" | "block" => Ok(WaitStrategy::Blocking),
            "adaptive" => Ok(WaitStrategy::default()),
            _ => {
                let spin = s.strip_prefix("adaptive:").ok_or_else(bad)?;
                let spin = if let Some(ms) = spin.strip_suffix("ms") {
                    Duration::from_millis(ms.parse().map_err(|_| bad())?)
                } else {
                    let us = spin.strip_suffix("us").unwrap_or(spin);
                    Duration::from_micros(us.parse().map_err(|_| bad())?)
                };
                Ok(WaitStrategy::Adaptive { spin })
            }
        }
    }
}

/// Which end of the link a process is. The host publishes on `<run>/host-to-board`
/// and subscribes to `<run>/board-to-host`; the board the other way round.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// The world simulator's end (host-sim).
    Host,
    /// The controller's end (the firmware process).
    Board,
}

impl Role {
    /// The other end.
    pub fn peer(self) -> Role {
        match self {
            Role::Host => Role::Board,
            Role::Board => Role::Host,
        }
    }

    /// `host` or `board`; also the iceoryx2 node name of that end.
    pub fn name(self) -> &'static str {
        match self {
            Role::Host => "host",
            Role::Board => "board",
        }
    }

    /// Suffix of the service this role publishes on.
    pub(crate) fn out_suffix(self) -> &'static str {
        match self {
            Role::Host => "host-to-board",
            Role::Board => "board-to-host",
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Everything both ends of one run must agree on (plus each end's own wait strategy
/// and deadline, which may differ between the ends).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkConfig {
    /// Unique run name: `[A-Za-z0-9._-]`, 1 to [`MAX_RUN_LEN`] bytes. Used in the
    /// service names (`<run>/host-to-board`, `<run>/board-to-host`) and hashed into the
    /// iceoryx2 prefix and default root, so two runs never share a resource.
    pub run: String,
    /// iceoryx2 root directory (node and service files, event sockets). `None`: a
    /// per-run directory `<temp>/crill-iox2/<hash of run>/` (see
    /// [`LinkConfig::iceoryx2_root`]). Shared-memory segments live in `/dev/shm` either
    /// way and are isolated by the prefix (see [`LinkConfig::iceoryx2_prefix`]).
    pub root: Option<PathBuf>,
    /// How this end waits for frames.
    pub wait: WaitStrategy,
    /// Default deadline: per receive (used by tools such as `shm-echo` and
    /// [`crate::ping_pong`]), for `wait_for_peer` in helpers, and how long a sender waits
    /// for a full peer buffer to drain before it reports [`ShmError::PeerStalled`].
    pub timeout: Duration,
}

static UNIQUE_COUNTER: AtomicU64 = AtomicU64::new(0);

impl LinkConfig {
    /// A config for run `run` with the default wait strategy, timeout and root.
    pub fn new(run: impl Into<String>) -> Self {
        LinkConfig {
            run: run.into(),
            root: None,
            wait: WaitStrategy::default(),
            timeout: DEFAULT_TIMEOUT,
        }
    }

    /// A config whose run name is unique on this machine: `<prefix>-<pid>-<n>-<t>` with
    /// a per-process counter `n` and the low bits of the wall clock `t` (base 36).
    /// Characters of `prefix` outside `[A-Za-z0-9._-]` become `_`; it is cut so the
    /// whole name fits [`MAX_RUN_LEN`].
    pub fn unique(prefix: &str) -> Self {
        let n = UNIQUE_COUNTER.fetch_add(1, Ordering::Relaxed);
        let t = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_micros() as u64)
            .unwrap_or(0)
            % 36u64.pow(6);
        let tail = format!("-{}-{}-{}", std::process::id(), n, base36(t));
        let mut head: String = prefix
            .chars()
            .map(|c| if is_run_char(c) { c } else { '_' })
            .collect();
        if head.is_empty() {
            head.push_str("run");
        }
        head.truncate(MAX_RUN_LEN.saturating_sub(tail.len()).max(1));
        LinkConfig::new(format!("{head}{tail}"))
    }

    /// This config with another wait strategy.
    pub fn with_wait(mut self, wait: WaitStrategy) -> Self {
        self.wait = wait;
        self
    }

    /// This config with another default timeout.
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// This config with an explicit iceoryx2 root directory.
    pub fn with_root(mut self, root: impl Into<PathBuf>) -> Self {
        self.root = Some(root.into());
        self
    }

    /// Checks the run name and the resulting paths once; after this nothing in the
    /// link derives a name that iceoryx2 could reject for length or characters.
    pub fn validate(&self) -> Result<(), ShmError> {
        if self.run.is_empty() || self.run.len() > MAX_RUN_LEN {
            return Err(ShmError::InvalidConfig {
                what: format!(
                    "run name {:?} is {} bytes; it must have 1 to {MAX_RUN_LEN}",
                    self.run,
                    self.run.len()
                ),
            });
        }
        if let Some(bad) = self.run.chars().find(|c| !is_run_char(*c)) {
            return Err(ShmError::InvalidConfig {
                what: format!(
                    "run name {:?} contains {bad:?}; only [A-Za-z0-9._-] are allowed",
                    self.run
                ),
            });
        }
        let root = self.iceoryx2_root();
        let root_str = root.to_str().ok_or_else(|| ShmError::InvalidConfig {
            what: format!("iceoryx2 root {} is not valid UTF-8", root.display()),
        })?;
        if !root.is_absolute() {
            return Err(ShmError::InvalidConfig {
                what: format!("iceoryx2 root {root_str:?} must be an absolute path"),
            });
        }
        let socket_len = root_str.len() + self.iceoryx2_prefix().len() + EVENT_SOCKET_NAME_MAX;
        if socket_len > SUN_PATH_MAX {
            return Err(ShmError::InvalidConfig {
                what: format!(
                    "iceoryx2 root {root_str:?} is too long: event sockets in it would need \
                     {socket_len} bytes, unix sockets allow {SUN_PATH_MAX}"
                ),
            });
        }
        Ok(())
    }

    /// 48-bit FNV-1a hash as 12 lowercase hex digits, of the run name, or of the run
    /// name, a NUL byte and the root path when [`LinkConfig::root`] is set (the
    /// `/dev/shm` names iceoryx2 derives do not include the root, so the prefix must
    /// tell two runs of the same name in different roots apart).
    pub fn run_hash(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let root = self.root.as_ref().map(|r| r.as_os_str().as_encoded_bytes());
        let bytes = self
            .run
            .as_bytes()
            .iter()
            .chain(root.map(|_| &0u8))
            .chain(root.unwrap_or_default());
        for b in bytes {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        format!("{:012x}", (h ^ (h >> 48)) & 0xffff_ffff_ffff)
    }

    /// The iceoryx2 root directory this run uses, with a trailing `/`:
    /// [`LinkConfig::root`] if set, else `<temp>/crill-iox2/<run_hash>/`.
    pub fn iceoryx2_root(&self) -> PathBuf {
        let base = match &self.root {
            Some(r) => r.clone(),
            None => std::env::temp_dir()
                .join(DEFAULT_ROOT_DIR)
                .join(self.run_hash()),
        };
        // iceoryx2 concatenates root and file names; keep exactly one trailing slash.
        let mut s = base.into_os_string();
        let bytes = s.as_encoded_bytes();
        if !bytes.ends_with(b"/") {
            s.push("/");
        }
        PathBuf::from(s)
    }

    /// The iceoryx2 file prefix of this run: `cr<run_hash>_`. Every file iceoryx2
    /// creates for the run, including the `/dev/shm` segments, starts with it.
    pub fn iceoryx2_prefix(&self) -> String {
        format!("cr{}_", self.run_hash())
    }

    /// Name of the service `role` publishes on: `<run>/host-to-board` or
    /// `<run>/board-to-host`. The event service carrying its wake-ups has the same name.
    pub fn service_name(&self, publisher: Role) -> String {
        format!("{}/{}", self.run, publisher.out_suffix())
    }

    /// The iceoryx2 config of this run: defaults, with this run's root and prefix.
    pub(crate) fn iceoryx2_config(&self) -> Result<iceoryx2::config::Config, ShmError> {
        self.validate()?;
        let root = self.iceoryx2_root();
        iceoryx2_config_for(root.to_str().unwrap_or_default(), &self.iceoryx2_prefix())
    }

    /// An iceoryx2 config file (TOML) with this run's root and prefix, all else default:
    /// what a client using iceoryx2's own tools or bindings loads to attach to the run
    /// (`Config::from_file`, `iox2 --config`, the Python/C++ `Config` loaders).
    pub fn iceoryx2_toml(&self) -> String {
        format!(
            "# iceoryx2 domain of run {:?} (protocol-shm)\n[global]\nroot-path = {:?}\nprefix = {:?}\n",
            self.run,
            self.iceoryx2_root().display().to_string(),
            self.iceoryx2_prefix()
        )
    }

    /// Command-line flags that carry this config to another process:
    /// `--run <run> [--root <dir>] --wait <strategy> --timeout-ms <n>`.
    /// [`LinkConfig::from_args`] reads them back.
    pub fn to_args(&self) -> Vec<String> {
        let mut args = vec!["--run".to_string(), self.run.clone()];
        if let Some(root) = &self.root {
            args.push("--root".into());
            args.push(root.display().to_string());
        }
        args.push("--wait".into());
        args.push(self.wait.to_string());
        args.push("--timeout-ms".into());
        args.push(self.timeout.as_millis().to_string());
        args
    }

    /// Reads the flags written by [`LinkConfig::to_args`] (in any order, mixed with
    /// others); returns the config and the arguments it did not consume, in order.
    /// `--run` is required.
    pub fn from_args<I, S>(args: I) -> Result<(LinkConfig, Vec<String>), ShmError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut run = None;
        let mut root = None;
        let mut wait = WaitStrategy::default();
        let mut timeout = DEFAULT_TIMEOUT;
        let mut rest = Vec::new();
        let mut it = args.into_iter().map(Into::into);
        while let Some(arg) = it.next() {
            let (flag, inline) = match arg.split_once('=') {
                Some((f, v)) if f.starts_with("--") => (f.to_string(), Some(v.to_string())),
                _ => (arg.clone(), None),
            };
            if !matches!(
                flag.as_str(),
                "--run" | "--root" | "--wait" | "--timeout-ms"
            ) {
                rest.push(arg);
                continue;
            }
            let value = match inline.or_else(|| it.next()) {
                Some(v) => v,
                None => {
                    return Err(ShmError::InvalidConfig {
                        what: format!("flag {flag} needs a value"),
                    });
                }
            };
            match flag.as_str() {
                "--run" => run = Some(value),
                "--root" => root = Some(PathBuf::from(value)),
                "--wait" => wait = value.parse()?,
                _ => {
                    let ms: u64 = value.parse().map_err(|_| ShmError::InvalidConfig {
                        what: format!("--timeout-ms {value:?} is not a whole number"),
                    })?;
                    timeout = Duration::from_millis(ms);
                }
            }
        }
        let run = run.ok_or_else(|| ShmError::InvalidConfig {
            what: "missing --run <name>".into(),
        })?;
        let cfg = LinkConfig {
            run,
            root,
            wait,
            timeout,
        };
        cfg.validate()?;
        Ok((cfg, rest))
    }
}

fn is_run_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-')
}

fn base36(mut v: u64) -> String {
    const DIGITS: &[u8; 36] = b"0123456789abcdefghijklmnopqrstuvwxyz";
    let mut out = Vec::new();
    loop {
        out.push(DIGITS[(v % 36) as usize]);
        v /= 36;
        if v == 0 {
            break;
        }
    }
    out.reverse();
    String::from_utf8(out).unwrap_or_default()
}

/// Whether `path` is the default root area (used to decide whether removing the root
/// directory on drop is ours to do).
/// iceoryx2's default config with `root` (ending in `/`) and `prefix`.
pub(crate) fn iceoryx2_config_for(
    root: &str,
    prefix: &str,
) -> Result<iceoryx2::config::Config, ShmError> {
    use iceoryx2::prelude::{FileName, Path as IoxPath, SemanticString};
    let mut config = iceoryx2::config::Config::default();
    let root_path = IoxPath::new(root.as_bytes()).map_err(|e| ShmError::InvalidConfig {
        what: format!("iceoryx2 rejects root {root:?}: {e:?}"),
    })?;
    config.global.set_root_path(&root_path);
    config.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|e| ShmError::InvalidConfig {
            what: format!("iceoryx2 rejects prefix {prefix:?}: {e:?}"),
        })?;
    Ok(config)
}

pub(crate) fn is_default_root(cfg: &LinkConfig) -> bool {
    cfg.root.is_none()
}

/// Removes `dir` if it is empty; ignores every failure (another process may still use it).
pub(crate) fn remove_if_empty(dir: &Path) {
    let _ = std::fs::remove_dir(dir);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wait_strategy_round_trips_through_text() {
        for w in [
            WaitStrategy::BusyPoll,
            WaitStrategy::Blocking,
            WaitStrategy::Adaptive {
                spin: Duration::from_micros(37),
            },
        ] {
            assert_eq!(w.to_string().parse::<WaitStrategy>().unwrap(), w);
        }
        assert_eq!(
            "adaptive:2ms".parse::<WaitStrategy>().unwrap(),
            WaitStrategy::Adaptive {
                spin: Duration::from_millis(2)
            }
        );
        assert!("sleepy".parse::<WaitStrategy>().is_err());
        assert!("adaptive:xus".parse::<WaitStrategy>().is_err());
    }

    #[test]
    fn unique_names_differ_and_validate() {
        let a = LinkConfig::unique("t e/st");
        let b = LinkConfig::unique("t e/st");
        assert_ne!(a.run, b.run);
        assert_ne!(a.iceoryx2_prefix(), b.iceoryx2_prefix());
        assert_ne!(a.iceoryx2_root(), b.iceoryx2_root());
        a.validate().unwrap();
        let long = LinkConfig::unique(&"x".repeat(200));
        assert!(long.run.len() <= MAX_RUN_LEN, "{}", long.run);
        long.validate().unwrap();
    }

    #[test]
    fn invalid_run_names_are_refused_with_the_name() {
        for bad in ["", "a/b", "ä", &"y".repeat(MAX_RUN_LEN + 1)] {
            let err = LinkConfig::new(bad).validate().unwrap_err();
            assert!(matches!(err, ShmError::InvalidConfig { .. }), "{bad:?}");
        }
        let err = LinkConfig::new("ok")
            .with_root(format!("/tmp/{}", "d".repeat(80)))
            .validate()
            .unwrap_err();
        assert!(err.to_string().contains("too long"), "{err}");
        let err = LinkConfig::new("ok")
            .with_root("relative/dir")
            .validate()
            .unwrap_err();
        assert!(err.to_string().contains("absolute"), "{err}");
    }

    #[test]
    fn args_round_trip_and_leave_other_flags() {
        let cfg = LinkConfig::new("r-1")
            .with_root("/tmp/xx")
            .with_wait(WaitStrategy::Blocking)
            .with_timeout(Duration::from_millis(1234));
        let mut args = vec!["--mute".to_string()];
        args.extend(cfg.to_args());
        args.push("tail".into());
        let (back, rest) = LinkConfig::from_args(args).unwrap();
        assert_eq!(back, cfg);
        assert_eq!(rest, vec!["--mute".to_string(), "tail".to_string()]);
        assert!(LinkConfig::from_args(["--wait", "blocking"]).is_err());
        assert!(LinkConfig::from_args(["--run"]).is_err());
        let (eq, _) = LinkConfig::from_args(["--run=abc", "--timeout-ms=5"]).unwrap();
        assert_eq!(eq.run, "abc");
        assert_eq!(eq.timeout, Duration::from_millis(5));
    }

    #[test]
    fn iceoryx2_toml_loads_as_the_same_domain() {
        use iceoryx2::prelude::{FilePath, SemanticString};
        let cfg = LinkConfig::unique("toml");
        let file = std::env::temp_dir().join(format!("{}.toml", cfg.run));
        std::fs::write(&file, cfg.iceoryx2_toml()).unwrap();
        let path = FilePath::new(file.to_str().unwrap().as_bytes()).unwrap();
        let loaded = iceoryx2::config::Config::from_file(&path);
        std::fs::remove_file(&file).unwrap();
        let loaded = loaded.expect("iceoryx2 parses the file");
        let ours = cfg.iceoryx2_config().unwrap();
        assert_eq!(loaded.global.root_path(), ours.global.root_path());
        assert_eq!(loaded.global.prefix, ours.global.prefix);
        assert_eq!(loaded, ours, "nothing else differs from the defaults");
    }

    #[test]
    fn root_and_prefix_are_derived_from_the_run() {
        let cfg = LinkConfig::new("abc");
        let root = cfg.iceoryx2_root();
        assert!(
            root.to_str()
                .unwrap()
                .ends_with(&format!("{}/", cfg.run_hash()))
        );
        assert_eq!(cfg.iceoryx2_prefix(), format!("cr{}_", cfg.run_hash()));
        assert_eq!(cfg.run_hash().len(), 12);
        let explicit = LinkConfig::new("abc").with_root("/tmp/x");
        assert_eq!(explicit.iceoryx2_root(), PathBuf::from("/tmp/x/"));
        let other = LinkConfig::new("abc").with_root("/tmp/y");
        assert_ne!(explicit.iceoryx2_prefix(), other.iceoryx2_prefix());
        assert_ne!(explicit.iceoryx2_prefix(), cfg.iceoryx2_prefix());
        assert_eq!(cfg.service_name(Role::Host), "abc/host-to-board");
        assert_eq!(cfg.service_name(Role::Board), "abc/board-to-host");
    }
}
