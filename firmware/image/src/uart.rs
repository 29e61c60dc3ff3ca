//! The board's UART: file descriptor 0 receives, 1 transmits, through
//! [`embedded_io`] — exactly the traits a HAL's UART implements, so
//! [`firmware::link::StreamLink`] runs on it unchanged.

use core::fmt;

use crate::sys;

/// The UART of this board: `read(0)` and `write(1)`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Fd01;

/// A failed `read` or `write`: the Linux errno.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FdError {
    /// The errno (`EIO` also stands for a `write` that accepted no byte).
    pub errno: i32,
}

impl fmt::Display for FdError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "errno {}", self.errno)
    }
}

impl core::error::Error for FdError {}

impl embedded_io::Error for FdError {
    fn kind(&self) -> embedded_io::ErrorKind {
        embedded_io::ErrorKind::Other
    }
}

impl embedded_io::ErrorType for Fd01 {
    type Error = FdError;
}

impl embedded_io::Read for Fd01 {
    /// Blocks until at least one byte is available; `Ok(0)` at end of file (the host
    /// closed the stream) or for an empty `buf`.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, FdError> {
        sys::read(sys::STDIN, buf).map_err(|errno| FdError { errno })
    }
}

impl embedded_io::Write for Fd01 {
    /// Writes some of `buf`. Never `Ok(0)` for a non-empty `buf` (a `write` that accepted
    /// nothing is `EIO`), so the trait's provided `write_all` loop cannot hit its
    /// `Ok(0)` panic.
    fn write(&mut self, buf: &[u8]) -> Result<usize, FdError> {
        match sys::write(sys::STDOUT, buf) {
            Ok(0) if !buf.is_empty() => Err(FdError { errno: sys::EIO }),
            Ok(n) => Ok(n),
            Err(errno) => Err(FdError { errno }),
        }
    }

    /// Nothing is buffered here: a no-op.
    fn flush(&mut self) -> Result<(), FdError> {
        Ok(())
    }
}
