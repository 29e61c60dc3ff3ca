//! The board's only window on the world: a link that moves whole frames.
//!
//! Porting the firmware to a board means implementing [`Link`] for its UART, SPI or
//! shared buffer. On a byte stream (UART, USB-CDC, a pipe, a pseudo-terminal) there is
//! nothing to implement: [`StreamLink`] is the [`Link`] over any
//! [`embedded_io::Read`] + [`embedded_io::Write`] (the embedded ecosystem's standard
//! serial traits, which every HAL's UART implements), with the protocol's COBS + CRC
//! framing (docs/PROTOCOL.md §7). The control loop never sees anything else of the
//! outside.

mod stream;

pub use stream::{RX_CHUNK, StreamError, StreamLink, StreamStats};

/// A link that carries complete frames (one encoded [`protocol::Message`] each).
pub trait Link {
    /// What can go wrong on this link.
    type Error: core::fmt::Debug;

    /// Send one complete frame.
    fn send(&mut self, frame: &[u8]) -> Result<(), Self::Error>;

    /// Receive one complete frame into `buf`, waiting no longer than the link's own
    /// deadline (a link without one, such as a blocking UART, waits for the next frame).
    /// `Ok(None)`: nothing arrived in time. `Ok(Some(n))` with `n > buf.len()`: a frame
    /// of `n` bytes arrived that does not fit `buf` and was discarded; the control loop
    /// answers it `Fault{BadFrame, detail: 2}` (too long) instead of stopping.
    fn recv(&mut self, buf: &mut [u8]) -> Result<Option<usize>, Self::Error>;
}
