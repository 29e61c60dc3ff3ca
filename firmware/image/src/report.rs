//! The exit report: one line on the debug console, formatted without an allocator or
//! `core::fmt` into a fixed buffer.

use firmware::control_loop::Counters;
use firmware::link::StreamStats;

use crate::sys;

/// A line of at most [`Line::CAP`] bytes (anything beyond is cut off, never an error).
pub struct Line {
    buf: [u8; Line::CAP],
    len: usize,
}

impl Line {
    /// Capacity in bytes: room for the longest report (every number at `u32::MAX`).
    pub const CAP: usize = 256;

    /// An empty line.
    pub const fn new() -> Self {
        Line {
            buf: [0; Line::CAP],
            len: 0,
        }
    }

    /// Appends `s`.
    pub fn str(&mut self, s: &str) -> &mut Self {
        self.bytes(s.as_bytes())
    }

    /// Appends `b`.
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        for &c in b {
            if let Some(d) = self.buf.get_mut(self.len) {
                *d = c;
                self.len += 1;
            }
        }
        self
    }

    /// Appends `n` in decimal.
    pub fn num(&mut self, n: u64) -> &mut Self {
        let mut digits = [0u8; 20]; // u64::MAX has 20 digits
        let mut i = digits.len();
        let mut n = n;
        loop {
            i -= 1;
            // `n % 10` < 10: the cast is exact.
            if let Some(d) = digits.get_mut(i) {
                *d = b'0' + (n % 10) as u8;
            }
            n /= 10;
            if n == 0 || i == 0 {
                break;
            }
        }
        self.bytes(digits.get(i..).unwrap_or(&[]))
    }

    /// Appends `n` in decimal.
    pub fn usize(&mut self, n: usize) -> &mut Self {
        self.num(n as u64)
    }

    /// Appends `n` in decimal, with a minus sign if negative.
    pub fn int(&mut self, n: i64) -> &mut Self {
        if n < 0 {
            self.str("-");
        }
        self.num(n.unsigned_abs())
    }

    /// What has been written.
    pub fn as_bytes(&self) -> &[u8] {
        self.buf.get(..self.len).unwrap_or(&self.buf)
    }

    /// Writes the line to the debug console (fd 2).
    pub fn emit(&self) {
        sys::write_all(sys::STDERR, self.as_bytes());
    }
}

/// Starts the report line: `firmware-image: stack <USED> of <SIZE> bytes, exit ` (the
/// reason follows).
pub fn head(line: &mut Line, (used, size): (usize, usize)) {
    line.str("firmware-image: stack ")
        .usize(used)
        .str(" of ")
        .usize(size)
        .str(" bytes, exit ");
}

/// Appends the counters and the newline:
/// ` frames <n> ticks <n> repeats <n> crc_drops <n> cobs_drops <n> overlong_drops <n>\n`.
pub fn tail(line: &mut Line, c: &Counters, s: &StreamStats) {
    for (name, n) in [
        (" frames ", c.frames),
        (" ticks ", c.ticks),
        (" repeats ", c.repeats),
        (" crc_drops ", s.crc_drops),
        (" cobs_drops ", s.cobs_drops),
        (" overlong_drops ", s.overlong_drops),
    ] {
        line.str(name).num(u64::from(n));
    }
    line.str("\n");
}
