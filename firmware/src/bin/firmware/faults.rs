//! The runner's fault schedule (a test hook): makes this firmware process crash, stop or
//! be signalled at an exact phase of a run, so the suite can put a fault at every phase
//! deterministically (docs/SHM.md "Faults at every phase").
//!
//! ```text
//! CRILL_FIRMWARE_FAULT=PHASE:ACTION[,PHASE:ACTION…]   the schedule
//! CRILL_FIRMWARE_FAULT_DIR=DIR                        optional: each entry fires once
//! ```
//! Phases: `attach` (the link is open, the host not yet found), `hello` (a `Hello`
//! arrived, not answered yet), `tick:N` (the `Sensor` of tick N arrived), `restore` (a
//! `StateChunk` arrived: a checkpoint is being written back), `shutdown` (the `Shutdown`
//! arrived, not answered yet), `exit` (the `Shutdown` was answered; the link is not
//! closed yet: the moment between two runs). Actions: the signal the process sends
//! itself: `kill` (SIGKILL: a crash, nothing cleaned up), `stop` (SIGSTOP: hangs until
//! SIGCONT), `term`, `int` (SIGTERM / SIGINT: the runner's clean stop), `hup` (SIGHUP:
//! not handled, the default action ends the process without cleanup).
//!
//! Without `CRILL_FIRMWARE_FAULT_DIR` every process runs the whole schedule, so a
//! restarted firmware faults again (a way to reach the host's restart limit). With it,
//! entry `i` fires only in the first process that creates `DIR/fault-<i>` (exclusive
//! create): a schedule then fires exactly once across all the processes of an
//! experiment, in order, and the same schedule always gives the same faults.
//! host-sim passes its environment on to the firmware processes it starts, so setting
//! the two variables for `host-sim experiment … --transport shm` reaches them all.

use std::path::PathBuf;

use protocol::Message;

/// Environment variable with the schedule.
pub const FAULT_ENV: &str = "CRILL_FIRMWARE_FAULT";
/// Environment variable naming the directory of once-only claims.
pub const FAULT_DIR_ENV: &str = "CRILL_FIRMWARE_FAULT_DIR";

/// A point of a run at which a fault can fire.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The link is open; the host has not been found yet.
    Attach,
    /// A `Hello` arrived (not answered yet).
    Hello,
    /// The `Sensor` of this tick arrived.
    Tick(u32),
    /// A `StateChunk` arrived (a restore).
    Restore,
    /// The `Shutdown` arrived (not answered yet).
    Shutdown,
    /// The `Shutdown` was answered; the link is still open.
    Exit,
}

/// One entry: at `phase`, send `signal` to this process.
#[derive(Clone, Copy, Debug)]
struct Entry {
    phase: Phase,
    signal: libc::c_int,
}

/// The parsed schedule.
#[derive(Debug, Default)]
pub struct Schedule {
    entries: Vec<Entry>,
    claims: Option<PathBuf>,
}

impl Schedule {
    /// The schedule from the environment (`None`: no schedule set).
    ///
    /// # Errors
    /// A message naming the entry that does not parse.
    pub fn from_env() -> Result<Option<Schedule>, String> {
        let Ok(text) = std::env::var(FAULT_ENV) else {
            return Ok(None);
        };
        let mut entries = Vec::new();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            entries.push(parse_entry(item)?);
        }
        Ok(Some(Schedule {
            entries,
            claims: std::env::var_os(FAULT_DIR_ENV).map(PathBuf::from),
        }))
    }

    /// Fires the first entry for `phase` this process may fire (see the module docs).
    pub fn at(&mut self, phase: Phase) {
        for (i, e) in self.entries.iter().enumerate() {
            if e.phase != phase {
                continue;
            }
            if let Some(dir) = &self.claims {
                let claim = std::fs::OpenOptions::new()
                    .write(true)
                    .create_new(true)
                    .open(dir.join(format!("fault-{i}")));
                if claim.is_err() {
                    continue;
                }
            }
            eprintln!(
                "firmware: fault schedule: {} at {phase:?} (entry {i})",
                signal_name(e.signal)
            );
            raise(e.signal);
            return;
        }
    }

    /// Fires what a received request frame is the phase of.
    pub fn at_request(&mut self, frame: &[u8]) {
        let phase = match protocol::decode(frame) {
            Ok(Message::Hello(_)) => Phase::Hello,
            Ok(Message::Sensor(s)) => Phase::Tick(s.tick),
            Ok(Message::StateChunk(_)) => Phase::Restore,
            Ok(Message::Shutdown) => Phase::Shutdown,
            _ => return,
        };
        self.at(phase);
    }
}

fn parse_entry(item: &str) -> Result<Entry, String> {
    let bad = || {
        format!(
            "{FAULT_ENV}: {item:?} is not PHASE:ACTION (phases attach, hello, tick:N, \
             restore, shutdown, exit; actions kill, stop, term, int, hup)"
        )
    };
    let (phase, action) = item.rsplit_once(':').ok_or_else(bad)?;
    let phase = match phase {
        "attach" => Phase::Attach,
        "hello" => Phase::Hello,
        "restore" => Phase::Restore,
        "shutdown" => Phase::Shutdown,
        "exit" => Phase::Exit,
        other => match other.strip_prefix("tick:").map(str::parse::<u32>) {
            Some(Ok(t)) => Phase::Tick(t),
            _ => return Err(bad()),
        },
    };
    let signal = match action {
        "kill" => libc::SIGKILL,
        "stop" => libc::SIGSTOP,
        "term" => libc::SIGTERM,
        "int" => libc::SIGINT,
        "hup" => libc::SIGHUP,
        _ => return Err(bad()),
    };
    Ok(Entry { phase, signal })
}

fn signal_name(sig: libc::c_int) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGSTOP => "SIGSTOP",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        _ => "SIGHUP",
    }
}

/// Sends `sig` to this whole process (not only this thread: SIGTERM must reach the
/// thread that does not block it).
#[allow(unsafe_code)] // libc's kill (see `Counting` in the runner)
fn raise(sig: libc::c_int) {
    // SAFETY: kill(2) with our own pid and a valid signal number has no memory effects.
    unsafe {
        libc::kill(libc::getpid(), sig);
    }
}
