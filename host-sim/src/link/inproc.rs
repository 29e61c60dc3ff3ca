//! [`InProc`]: the firmware's control loop in this process.
//!
//! Two ways in, with the same replies bit for bit:
//! - [`InProc::new`] (what `--transport inproc` and the experiments use) hands each
//!   request to [`ControlLoop::handle`] as a [`Message`] and takes its reply back as
//!   one: the board's whole dispatch, minus the codec. Postcard's round trip is the
//!   identity on every message of the protocol (floats travel as their bits, lists
//!   with their lengths), so skipping it changes nothing but the time a tick takes;
//!   `inproc_bytes_path_gives_the_same_runs` checks that, run against run.
//! - [`InProc::through_bytes`] postcard-encodes the request, hands the bytes to
//!   [`ControlLoop::handle_frame`] and decodes the reply — exactly the code path of a
//!   run over shared memory, minus the wire.

use firmware::control_loop::ControlLoop;
use firmware::controllers::AnyController;
use protocol::{MAX_FRAME, Message};

use super::{LinkError, Transport};

/// An in-process board. [`Transport::restart`] replaces the control loop by a fresh
/// one (a power cycle: the new board awaits `Hello`, nothing learned survives).
#[derive(Debug, Clone)]
pub struct InProc {
    board: Box<ControlLoop<AnyController>>,
    /// Requests and replies go through the codec ([`InProc::through_bytes`]).
    bytes: bool,
    tx: Vec<u8>,
    rx: Vec<u8>,
    exchanges: u64,
    restarts: u32,
}

impl Default for InProc {
    fn default() -> Self {
        Self::new()
    }
}

impl InProc {
    /// A fresh board awaiting `Hello`, handed each request as a [`Message`] (see the
    /// module docs).
    pub fn new() -> InProc {
        InProc {
            board: Box::new(ControlLoop::new()),
            bytes: false,
            tx: vec![0; MAX_FRAME],
            rx: vec![0; MAX_FRAME],
            exchanges: 0,
            restarts: 0,
        }
    }

    /// A fresh board awaiting `Hello`, handed each request as its postcard bytes and
    /// answering in bytes (see the module docs).
    pub fn through_bytes() -> InProc {
        InProc {
            bytes: true,
            ..InProc::new()
        }
    }

    /// Whether requests and replies go through the codec.
    pub fn is_through_bytes(&self) -> bool {
        self.bytes
    }

    /// The board's control loop (counters, controller, for inspection and tests).
    pub fn board(&self) -> &ControlLoop<AnyController> {
        &self.board
    }

    /// Requests exchanged so far.
    pub fn exchanges(&self) -> u64 {
        self.exchanges
    }

    /// Restarts so far.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }

    /// Hands raw bytes to the board and returns its raw reply (for tests of garbage
    /// frames); `None` when the board answers nothing.
    pub fn exchange_bytes(&mut self, frame: &[u8]) -> Option<Vec<u8>> {
        match self.board.handle_frame(frame, &mut self.rx) {
            Ok(Some(n)) => self.rx.get(..n).map(<[u8]>::to_vec),
            _ => None,
        }
    }
}

impl Transport for InProc {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        self.exchanges += 1;
        if !self.bytes {
            return self
                .board
                .handle(request)
                .ok_or_else(|| LinkError::NoReply {
                    request: request.name(),
                });
        }
        let n = protocol::encode(request, &mut self.tx)
            .map_err(|e| LinkError::Encode(e.to_string()))?;
        let frame = self.tx.get(..n).unwrap_or(&self.tx);
        match self.board.handle_frame(frame, &mut self.rx) {
            Ok(Some(len)) => {
                let bytes = self.rx.get(..len).unwrap_or(&self.rx);
                protocol::decode(bytes).map_err(|e| LinkError::Decode(e.to_string()))
            }
            Ok(None) => Err(LinkError::NoReply {
                request: request.name(),
            }),
            Err(e) => Err(LinkError::Other(e.to_string())),
        }
    }

    fn name(&self) -> &str {
        "inproc"
    }

    fn restart(&mut self) -> Result<(), LinkError> {
        *self.board = ControlLoop::new();
        self.restarts += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments;
    use crate::link::{self, RunOptions, RunSpec};
    use crate::world::World;
    use firmware::controllers::Controller;
    use protocol::{ControllerConfig, ControllerKind};

    /// Runs `spec` both ways; the results (or errors), the boards' counters and the
    /// controllers' final states must be the same.
    fn same_both_ways(spec: &RunSpec, opts: &RunOptions) -> Result<u32, link::DriverError> {
        let mut direct = InProc::new();
        let mut bytes = InProc::through_bytes();
        assert!(!direct.is_through_bytes() && bytes.is_through_bytes());
        let a = link::run(&mut direct, spec, opts);
        let b = link::run(&mut bytes, spec, opts);
        let what = format!("{} on {}", spec.controller.name(), spec.world.name);
        assert_eq!(a, b, "{what}");
        assert_eq!(
            direct.board().counters(),
            bytes.board().counters(),
            "{what}"
        );
        assert_eq!(direct.exchanges(), bytes.exchanges(), "{what}");
        // Both boards shut down at the end of a run; run once more without the
        // shutdown to compare the controllers' states word for word.
        let mut direct = InProc::new();
        let mut bytes = InProc::through_bytes();
        let hello = Message::Hello(spec.hello());
        let (ha, hb) = (direct.exchange(&hello), bytes.exchange(&hello));
        assert_eq!(ha, hb, "{what}");
        let mut sim = crate::world::Sim::new(&spec.world, spec.sim_seed);
        for tick in 0..200u32 {
            let frame = Message::Sensor(sim.sense().into_frame(tick));
            let (ra, rb) = (direct.exchange(&frame), bytes.exchange(&frame));
            assert_eq!(ra, rb, "{what}, tick {tick}");
            let Ok(Message::Motor(m)) = ra else { break };
            sim.step(m.motor);
        }
        let words = |t: &InProc| {
            t.board().controller().map(|c| {
                let mut w = vec![0u32; c.state_words() as usize];
                let n = c.read_words(0, &mut w);
                w.truncate(n);
                w
            })
        };
        assert_eq!(words(&direct), words(&bytes), "{what}");
        a.map(|r| r.ticks_run)
    }

    #[test]
    fn inproc_bytes_path_gives_the_same_runs() {
        let opts = RunOptions {
            tick_limit: 600,
            stop_on_success: false,
            record_trajectory: true,
            record_motor: true,
            record_ticks: true,
            checkpoint_every: Some(97),
            ..RunOptions::default()
        };
        for name in experiments::NAMES {
            let e = experiments::experiment(name).expect("experiment");
            let (world, _) = experiments::resolve_world(&e, None, None).expect("world");
            for v in &e.variants {
                let spec = experiments::run_spec(&world, v, 5, 1);
                let ticks = same_both_ways(
                    &spec,
                    &RunOptions {
                        goal: e.goal,
                        ..opts
                    },
                );
                // A real run of the whole budget (checkpoints taken), not a refusal.
                assert_eq!(ticks, Ok(600), "{name}/{}", v.name);
            }
        }
        // Every kind on crill-lights, whatever it makes of it (a refused frame is
        // refused alike).
        let world = World::builtin("crill-lights").expect("world");
        for kind in ControllerKind::ALL {
            let spec = RunSpec {
                world: world.clone(),
                controller: kind,
                config: ControllerConfig::default(),
                controller_seed: 3,
                sim_seed: 4,
                run_id: 3,
            };
            let _ = same_both_ways(&spec, &opts);
        }
    }
}
