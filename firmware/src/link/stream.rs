//! [`StreamLink`]: frames over a byte stream (COBS + CRC-32, docs/PROTOCOL.md §7).

use core::fmt;

use embedded_io::{Read, Write};
use protocol::{DecodeError, DefaultFrameReader, MAX_COBS_FRAME, encode_payload};

use super::Link;

/// Bytes read from the stream per `read` call (the link's only other buffer besides the
/// frame reader's [`MAX_COBS_FRAME`] and one outgoing frame on the stack).
pub const RX_CHUNK: usize = 64;

/// What a [`StreamLink`] has counted (saturating).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StreamStats {
    /// Frames received whose CRC matched (handed to the control loop).
    pub frames_in: u32,
    /// Frames sent.
    pub frames_out: u32,
    /// Frames dropped because their CRC did not match (bits flipped, bytes lost or
    /// inserted on the way).
    pub crc_drops: u32,
    /// Frames dropped because they were not valid COBS.
    pub cobs_drops: u32,
    /// Frames dropped because they were longer than any frame of the protocol (the
    /// reader skipped to the next `0x00`: a resynchronisation).
    pub overlong_drops: u32,
    /// Bytes read from the stream.
    pub bytes_in: u32,
}

impl StreamStats {
    /// Every frame dropped, whatever the reason.
    pub fn dropped(&self) -> u32 {
        self.crc_drops
            .saturating_add(self.cobs_drops)
            .saturating_add(self.overlong_drops)
    }
}

fn bump(c: &mut u32) {
    *c = c.saturating_add(1);
}

/// Why a [`StreamLink`] operation failed. Dropped frames are not errors (they are
/// counted in [`StreamStats`]); these are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamError<E> {
    /// The stream's `read` failed.
    Read(E),
    /// The stream's `write` or `flush` failed.
    Write(E),
    /// The stream reached its end (`read` returned 0 bytes): the peer closed it.
    Closed,
    /// A frame to send is empty or longer than any message of the protocol; nothing
    /// was sent.
    FrameTooLarge {
        /// Its length in bytes.
        len: usize,
    },
}

impl<E: fmt::Debug> fmt::Display for StreamError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StreamError::Read(e) => write!(f, "reading the byte stream failed: {e:?}"),
            StreamError::Write(e) => write!(f, "writing the byte stream failed: {e:?}"),
            StreamError::Closed => f.write_str("the byte stream was closed by the peer"),
            StreamError::FrameTooLarge { len } => write!(
                f,
                "a {len}-byte frame is longer than any message of the protocol; not sent"
            ),
        }
    }
}

impl<E: fmt::Debug> core::error::Error for StreamError<E> {}

/// The [`Link`] over a byte stream: every frame goes out as
/// `COBS(postcard ‖ crc32) ‖ 0x00` and comes in through a [`protocol::FrameReader`],
/// so a frame corrupted on the way is dropped (and counted), never mis-decoded, and the
/// reader resynchronises at the next `0x00` after any noise, truncation or flood.
///
/// Generic over [`embedded_io`]: the same code runs on a board's HAL UART, in the
/// freestanding image (file descriptors 0 and 1) and in host tests. It holds
/// [`MAX_COBS_FRAME`] + [`RX_CHUNK`] bytes of buffers and never allocates; `send` uses
/// one more [`MAX_COBS_FRAME`] on the stack. Nothing here panics on any input.
///
/// ```
/// use firmware::link::{Link, StreamLink};
/// // A "UART" that echoes what is written: a frame sent comes back intact.
/// struct Loopback(heapless::Deque<u8, 512>);
/// impl embedded_io::ErrorType for Loopback { type Error = core::convert::Infallible; }
/// impl embedded_io::Read for Loopback {
///     fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
///         let mut n = 0;
///         while let (Some(b), Some(d)) = (self.0.front().copied(), buf.get_mut(n)) {
///             *d = b; self.0.pop_front(); n += 1;
///         }
///         Ok(n)
///     }
/// }
/// impl embedded_io::Write for Loopback {
///     fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
///         for b in buf { self.0.push_back(*b).unwrap(); }
///         Ok(buf.len())
///     }
///     fn flush(&mut self) -> Result<(), Self::Error> { Ok(()) }
/// }
/// let mut link = StreamLink::new(Loopback(heapless::Deque::new()));
/// link.send(&[8]).unwrap(); // postcard of Message::Shutdown
/// let mut buf = [0u8; protocol::MAX_FRAME];
/// assert_eq!(link.recv(&mut buf), Ok(Some(1)));
/// assert_eq!(buf[0], 8);
/// ```
#[derive(Debug, Clone)]
pub struct StreamLink<U> {
    uart: U,
    reader: DefaultFrameReader,
    rx: [u8; RX_CHUNK],
    rx_pos: usize,
    rx_len: usize,
    stats: StreamStats,
}

impl<U> StreamLink<U> {
    /// A link over `uart`, with nothing received yet.
    pub const fn new(uart: U) -> Self {
        StreamLink {
            uart,
            reader: DefaultFrameReader::new(),
            rx: [0; RX_CHUNK],
            rx_pos: 0,
            rx_len: 0,
            stats: StreamStats {
                frames_in: 0,
                frames_out: 0,
                crc_drops: 0,
                cobs_drops: 0,
                overlong_drops: 0,
                bytes_in: 0,
            },
        }
    }

    /// What the link has counted.
    pub fn stats(&self) -> &StreamStats {
        &self.stats
    }

    /// The stream.
    pub fn uart(&self) -> &U {
        &self.uart
    }

    /// The stream, mutably (e.g. to change a baud rate).
    pub fn uart_mut(&mut self) -> &mut U {
        &mut self.uart
    }

    /// Gives the stream back.
    pub fn into_inner(self) -> U {
        self.uart
    }

    /// Forgets any partial frame and unread bytes (after the stream was re-opened).
    pub fn clear(&mut self) {
        self.reader.clear();
        self.rx_pos = 0;
        self.rx_len = 0;
    }
}

impl<U: Read + Write> Link for StreamLink<U> {
    type Error = StreamError<U::Error>;

    // Out of line: the COBS buffer is then on the stack only while a frame is sent
    // (below the caller, where handling the request ran before).
    #[inline(never)]
    fn send(&mut self, frame: &[u8]) -> Result<(), Self::Error> {
        let mut out = [0u8; MAX_COBS_FRAME];
        let n = encode_payload(frame, &mut out)
            .map_err(|_| StreamError::FrameTooLarge { len: frame.len() })?;
        let bytes = out.get(..n).unwrap_or(&out);
        self.uart.write_all(bytes).map_err(StreamError::Write)?;
        self.uart.flush().map_err(StreamError::Write)?;
        bump(&mut self.stats.frames_out);
        Ok(())
    }

    /// Reads until one frame with a matching CRC is complete and copies its postcard
    /// bytes into `buf`. Dropped frames are counted and skipped. Returns `Ok(Some(n))`;
    /// never `Ok(None)` (a byte stream has no deadline of its own: `read` blocks).
    /// A frame longer than `buf` is dropped as over-long.
    fn recv(&mut self, buf: &mut [u8]) -> Result<Option<usize>, Self::Error> {
        let StreamLink {
            uart,
            reader,
            rx,
            rx_pos,
            rx_len,
            stats,
        } = self;
        loop {
            if *rx_pos >= *rx_len {
                let n = uart.read(rx).map_err(StreamError::Read)?;
                if n == 0 {
                    return Err(StreamError::Closed);
                }
                *rx_pos = 0;
                *rx_len = n.min(rx.len());
                stats.bytes_in = stats
                    .bytes_in
                    .saturating_add(u32::try_from(n).unwrap_or(u32::MAX));
            }
            let mut input = rx.get(*rx_pos..*rx_len).unwrap_or(&[]);
            let before = input.len();
            let got = reader.next_payload(&mut input);
            *rx_pos += before - input.len();
            match got {
                None => {}
                Some(Ok(payload)) => match buf.get_mut(..payload.len()) {
                    Some(dst) => {
                        dst.copy_from_slice(payload);
                        bump(&mut stats.frames_in);
                        return Ok(Some(payload.len()));
                    }
                    None => bump(&mut stats.overlong_drops),
                },
                Some(Err(DecodeError::BadCrc { .. })) => bump(&mut stats.crc_drops),
                Some(Err(DecodeError::FrameTooLong { .. })) => bump(&mut stats.overlong_drops),
                Some(Err(_)) => bump(&mut stats.cobs_drops),
            }
        }
    }
}
