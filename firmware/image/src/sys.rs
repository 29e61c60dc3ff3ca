//! Raw Linux system calls (x86_64): `read`, `write`, `exit_group`. No libc.
//!
//! The only `unsafe` here is the `syscall` instruction itself; the wrappers are safe
//! because each passes the kernel a buffer that the borrow it came from keeps valid for
//! the length passed. `read` and `write` are retried when a signal interrupts them
//! (`EINTR`).

#![allow(unsafe_code)]

use core::arch::asm;

const SYS_READ: usize = 0;
const SYS_WRITE: usize = 1;
const SYS_EXIT: usize = 60;
const SYS_EXIT_GROUP: usize = 231;

/// Interrupted system call.
pub const EINTR: i32 = 4;
/// Input/output error (also what a `write` that accepted no byte is reported as).
pub const EIO: i32 = 5;

/// The board's UART receive line.
pub const STDIN: usize = 0;
/// The board's UART transmit line.
pub const STDOUT: usize = 1;
/// The debug console.
pub const STDERR: usize = 2;

/// A system call with three arguments; returns the kernel's result (negative: `-errno`).
///
/// # Safety
/// The arguments must be valid for system call `nr` (pointers valid for the lengths
/// passed, as the call reads or writes them).
unsafe fn syscall3(nr: usize, a0: usize, a1: usize, a2: usize) -> isize {
    let ret: isize;
    // SAFETY: the caller guarantees the arguments are valid for `nr`; `syscall` clobbers
    // only rax (the result), rcx and r11, and does not touch our stack.
    unsafe {
        asm!(
            "syscall",
            inlateout("rax") nr as isize => ret,
            in("rdi") a0,
            in("rsi") a1,
            in("rdx") a2,
            lateout("rcx") _,
            lateout("r11") _,
            options(nostack),
        );
    }
    ret
}

/// Turns a raw result into `Ok(n)` or `Err(errno)`; `None` for `EINTR` (retry).
fn result(ret: isize) -> Option<Result<usize, i32>> {
    match usize::try_from(ret) {
        Ok(n) => Some(Ok(n)),
        Err(_) => {
            // The kernel returns -4095..=-1 for errors: the cast is exact.
            let errno = i32::try_from(ret.unsigned_abs()).unwrap_or(i32::MAX);
            (errno != EINTR).then_some(Err(errno))
        }
    }
}

/// `read(fd, buf)`: the number of bytes read (0: end of file), or the errno.
pub fn read(fd: usize, buf: &mut [u8]) -> Result<usize, i32> {
    loop {
        // SAFETY: `buf` is exclusively borrowed and valid for `buf.len()` bytes; the
        // kernel writes at most that many.
        let ret = unsafe { syscall3(SYS_READ, fd, buf.as_mut_ptr() as usize, buf.len()) };
        if let Some(r) = result(ret) {
            return r.map(|n| n.min(buf.len()));
        }
    }
}

/// `write(fd, buf)`: the number of bytes written, or the errno.
pub fn write(fd: usize, buf: &[u8]) -> Result<usize, i32> {
    loop {
        // SAFETY: `buf` is borrowed and valid for `buf.len()` bytes; the kernel only
        // reads them.
        let ret = unsafe { syscall3(SYS_WRITE, fd, buf.as_ptr() as usize, buf.len()) };
        if let Some(r) = result(ret) {
            return r.map(|n| n.min(buf.len()));
        }
    }
}

/// Writes all of `buf` to `fd`, best effort (the debug console: errors are ignored).
pub fn write_all(fd: usize, mut buf: &[u8]) {
    while let Ok(n @ 1..) = write(fd, buf) {
        buf = buf.get(n..).unwrap_or(&[]);
    }
}

/// Ends the process (all threads) with `status`.
pub fn exit(status: i32) -> ! {
    // SAFETY: `exit_group` ends the process and never returns; it reads no memory of
    // ours. (`exit`, 60, follows only in case it somehow did.)
    unsafe {
        asm!(
            "syscall",
            "mov eax, {exit}",
            "syscall",
            "ud2",
            exit = const SYS_EXIT,
            in("rax") SYS_EXIT_GROUP,
            in("rdi") status as isize,
            options(noreturn, nostack),
        );
    }
}
