//! The runner's byte-stream modes: `--stdio` (stdin/stdout, what `--transport pipe`
//! spawns when the freestanding image is not built) and `--serial PATH[@BAUD]` (a
//! serial port, or the slave end of a pseudo-terminal pair in `--transport pty`).
//!
//! Both run the no_std [`StreamLink`] over a std stream adapted to `embedded-io`, then
//! the same [`ControlLoop`] as every board. Only this adapter is the runner's own: it
//! retries reads that a timeout or a signal interrupted, stops on SIGINT/SIGTERM, and
//! reads the end of a pseudo-terminal (`EIO` once the master is closed) as the end of
//! the stream.

use std::io::{ErrorKind, Read, Write};
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::Duration;

use firmware::control_loop::{ControlLoop, Exit};
use firmware::controllers::AnyController;
use firmware::link::{StreamError, StreamLink};

use super::STOP;

/// A std reader + writer as an `embedded-io` UART.
struct Uart<R, W> {
    rx: R,
    tx: W,
}

impl<R, W> embedded_io::ErrorType for Uart<R, W> {
    type Error = std::io::Error;
}

impl<R: Read, W> embedded_io::Read for Uart<R, W> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, std::io::Error> {
        loop {
            if STOP.load(Ordering::Relaxed) {
                return Err(std::io::Error::new(
                    ErrorKind::Interrupted,
                    "stopped by a signal",
                ));
            }
            match self.rx.read(buf) {
                Ok(n) => return Ok(n),
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::Interrupted | ErrorKind::TimedOut | ErrorKind::WouldBlock
                    ) => {}
                // A pseudo-terminal whose master was closed reads EIO: the host is gone.
                Err(e) if e.raw_os_error() == Some(libc::EIO) => return Ok(0),
                Err(e) => return Err(e),
            }
        }
    }
}

impl<R, W: Write> embedded_io::Write for Uart<R, W> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, std::io::Error> {
        loop {
            match self.tx.write(buf) {
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                other => return other,
            }
        }
    }

    fn flush(&mut self) -> Result<(), std::io::Error> {
        self.tx.flush()
    }
}

/// Serves until the host closes the stream; one summary line on stderr.
fn serve<R: Read, W: Write>(what: &str, uart: Uart<R, W>) -> ExitCode {
    let mut link = StreamLink::new(uart);
    let mut board: Box<ControlLoop<AnyController>> = Box::new(ControlLoop::new());
    let (code, why) = loop {
        match board.run(&mut link) {
            Exit::Shutdown => continue,
            Exit::Link(StreamError::Closed) => {
                break (ExitCode::SUCCESS, "host closed the stream".to_string());
            }
            Exit::Link(StreamError::Read(e)) if e.kind() == ErrorKind::Interrupted => {
                break (ExitCode::SUCCESS, "stopped by a signal".to_string());
            }
            Exit::Link(e) => break (ExitCode::FAILURE, format!("link failed: {e}")),
            Exit::Idle { timeouts } => {
                break (ExitCode::from(3), format!("idle for {timeouts} timeouts"));
            }
        }
    };
    let c = board.counters();
    let s = link.stats();
    eprintln!(
        "firmware ({what}): {why}; frames {} ticks {} repeats {} crc_drops {} cobs_drops {} \
         overlong_drops {}",
        c.frames, c.ticks, c.repeats, s.crc_drops, s.cobs_drops, s.overlong_drops
    );
    code
}

/// `--stdio`.
pub fn serve_stdio() -> ExitCode {
    let uart = Uart {
        rx: std::io::stdin().lock(),
        tx: std::io::stdout().lock(),
    };
    serve("stdio", uart)
}

/// `--serial PATH[@BAUD]` (default 115,200 baud).
pub fn serve_serial(spec: &str) -> ExitCode {
    let (path, baud) = match spec.rsplit_once('@') {
        Some((p, b)) => match b.parse::<u32>() {
            Ok(b) if b > 0 => (p, b),
            _ => {
                eprintln!(
                    "firmware: --serial {spec}: the baud rate after `@` must be a positive whole number"
                );
                return ExitCode::from(2);
            }
        },
        None => (spec, 115_200),
    };
    // Opened shared (no TIOCEXCL, a shared flock): the host of a pseudo-terminal pair
    // holds the slave end open until this runner has answered.
    let port = match serialport::new(path, baud)
        .timeout(Duration::from_millis(50))
        .exclusive(false)
        .open_native()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("firmware: cannot open the serial port {path}: {e}");
            return ExitCode::from(3);
        }
    };
    let tx = match port.try_clone_native() {
        Ok(t) => t,
        Err(e) => {
            eprintln!("firmware: cannot clone the serial port {path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    serve(path, Uart { rx: port, tx })
}
