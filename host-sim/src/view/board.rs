//! The viewer's link to the controller: the firmware's control loop behind a real
//! [`Transport`] (in-process, or the firmware process over
//! shared memory), stepped one tick at a time with [`link::exchange_tick`].
//!
//! Weights for the Hinton diagrams come, in-process, straight from the board's
//! controller ([`InProc::board`]); over any other transport (or with
//! [`WeightSource::State`]) they are downloaded with [`link::read_state`] and written
//! into a local shadow controller of the same kind and configuration, whose
//! [`Controller::weights`] then lists them — no controller logic is repeated here.

use firmware::controllers::{AnyController, Controller};
use protocol::{CHUNK_WORDS, Hello, HelloAck, Message, MotorCommand, SensorFrame};

use crate::link::{self, DriverError, InProc, LinkError, Transport, TransportKind};

use super::hinton::Weights;

/// Where the Hinton diagrams' weights come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WeightSource {
    /// In-process: the board's controller itself; otherwise as [`WeightSource::State`].
    #[default]
    Direct,
    /// Download the checkpoint words over the link into a shadow controller.
    State,
}

enum Wire {
    InProc(Box<InProc>),
    Other(Box<dyn Transport>),
}

impl Wire {
    fn transport(&mut self) -> &mut dyn Transport {
        match self {
            Wire::InProc(t) => t.as_mut(),
            Wire::Other(t) => t.as_mut(),
        }
    }
}

/// A board the viewer steps tick by tick.
pub struct Board {
    wire: Wire,
    hello: Hello,
    ack: HelloAck,
    tick: u32,
    source: WeightSource,
    shadow: AnyController,
}

impl std::fmt::Debug for Board {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Board")
            .field("transport", &self.name())
            .field("controller", &self.hello.controller)
            .field("tick", &self.tick)
            .finish_non_exhaustive()
    }
}

/// Why a board could not be opened.
#[derive(Debug)]
pub enum OpenError {
    /// The transport could not be opened.
    Transport(LinkError),
    /// The handshake failed.
    Handshake(DriverError),
    /// The firmware of this build cannot build the controller (a shadow for weights).
    Config(String),
}

impl std::fmt::Display for OpenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OpenError::Transport(e) => write!(f, "cannot open the transport: {e}"),
            OpenError::Handshake(e) => write!(f, "handshake: {e}"),
            OpenError::Config(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for OpenError {}

impl Board {
    /// Opens a transport of `kind` and performs the handshake for `hello`.
    ///
    /// # Errors
    /// [`OpenError`].
    pub fn open(
        kind: TransportKind,
        hello: Hello,
        source: WeightSource,
    ) -> Result<Board, OpenError> {
        let wire = match kind {
            TransportKind::InProc => Wire::InProc(Box::default()),
            other => Wire::Other(other.open().map_err(OpenError::Transport)?),
        };
        Board::with_wire(wire, hello, source)
    }

    /// A board over an already opened transport (tests, other transports).
    ///
    /// # Errors
    /// [`OpenError`].
    pub fn over(t: Box<dyn Transport>, hello: Hello) -> Result<Board, OpenError> {
        Board::with_wire(Wire::Other(t), hello, WeightSource::State)
    }

    fn with_wire(mut wire: Wire, hello: Hello, source: WeightSource) -> Result<Board, OpenError> {
        let shadow = AnyController::new(hello.controller, &hello.config, hello.seed)
            .map_err(|e| OpenError::Config(format!("controller {}: {e}", hello.controller)))?;
        let ack = link::handshake(wire.transport(), &hello).map_err(OpenError::Handshake)?;
        Ok(Board {
            wire,
            hello,
            ack,
            tick: 0,
            source,
            shadow,
        })
    }

    /// Starts the run over: a new `Hello` (e.g. with another seed), the controller's
    /// tick back to 0.
    ///
    /// # Errors
    /// The handshake's [`DriverError`].
    pub fn restart(&mut self, hello: Hello) -> Result<(), DriverError> {
        self.ack = link::handshake(self.wire.transport(), &hello)?;
        self.hello = hello;
        self.tick = 0;
        Ok(())
    }

    /// One tick: `frame`'s readings (its tick is replaced by the controller's own
    /// count) → the motor command.
    ///
    /// # Errors
    /// [`DriverError`] from [`link::exchange_tick`].
    pub fn step(&mut self, mut frame: SensorFrame) -> Result<MotorCommand, DriverError> {
        frame.tick = self.tick;
        let m = link::exchange_tick(self.wire.transport(), frame)?;
        self.tick = self.tick.wrapping_add(1);
        Ok(m)
    }

    /// The world after a tick, for the run's watchers ([`Transport::publish_tick`]).
    pub fn publish_tick(&mut self, sample: &protocol_shm::WatchSample) {
        self.wire.transport().publish_tick(sample);
    }

    /// Ticks the controller has stepped since the last (re)start.
    pub fn ticks(&self) -> u32 {
        self.tick
    }

    /// The transport's name.
    pub fn name(&self) -> &str {
        match &self.wire {
            Wire::InProc(t) => t.name(),
            Wire::Other(t) => t.name(),
        }
    }

    /// The `Hello` of the current run.
    pub fn hello(&self) -> &Hello {
        &self.hello
    }

    /// Copies the controller's current weights into `into`.
    ///
    /// # Errors
    /// [`DriverError`] when the state download fails.
    pub fn read_weights(&mut self, into: &mut Weights) -> Result<(), DriverError> {
        if let (WeightSource::Direct, Wire::InProc(t)) = (self.source, &self.wire)
            && let Some(c) = t.board().controller()
        {
            into.read_from(c);
            return Ok(());
        }
        let chunks = link::read_state(self.wire.transport(), &self.ack)?;
        for c in &chunks {
            let start = u32::from(c.index) * CHUNK_WORDS as u32;
            self.shadow.write_words(start, &c.data).map_err(|e| {
                DriverError::Checkpoint(format!("chunk {} refused by the shadow: {e}", c.index))
            })?;
        }
        into.read_from(&self.shadow);
        Ok(())
    }
}

impl Drop for Board {
    fn drop(&mut self) {
        let _ = self.wire.transport().exchange(&Message::Shutdown);
    }
}
