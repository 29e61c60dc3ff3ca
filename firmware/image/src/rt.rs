//! The freestanding run-time: entry point, painted stack, memory functions, panic
//! handler. On a real board the HAL / `cortex-m-rt` provides the entry point, the linker
//! script the stack, and `compiler_builtins` the memory functions (README.md).

#![allow(unsafe_code)]

use core::cell::UnsafeCell;
use core::panic::PanicInfo;

use crate::report::{self, Line};
use crate::sys;

/// Size of the stack `_start` switches to.
pub const STACK_SIZE: usize = 32 * 1024;

/// What every byte of the stack is painted with before any code runs on it.
pub const PAINT_BYTE: u8 = 0xA5;
const PAINT: u64 = u64::from_ne_bytes([PAINT_BYTE; 8]);

/// The board's stack (in `.bss`): 16-byte aligned, so its top is a valid `rsp`.
#[repr(C, align(16))]
struct Stack(UnsafeCell<[u8; STACK_SIZE]>);

// SAFETY: the stack is only written by `_start` (before any Rust code runs) and then by
// the code running on it (through `rsp`, never through this static); Rust only reads it
// through raw pointers in `stack_used`. The image has one thread.
unsafe impl Sync for Stack {}

static STACK: Stack = Stack(UnsafeCell::new([0; STACK_SIZE]));

const _: () = assert!(STACK_SIZE.is_multiple_of(16) && STACK_SIZE >= 4096);

// The process entry point. The kernel starts us with `rsp` on its own stack (argc, argv,
// environment, auxiliary vector: none of which the board uses). Before anything else
// runs, paint our stack with `PAINT` (`rep stosq`: rdi = start, rcx = count of 8-byte
// words, rax = pattern; no stack used), switch `rsp` to its top (16-byte aligned, as the
// ABI wants before a `call`), and call `image_main`, which never returns.
core::arch::global_asm!(
    ".pushsection .text._start, \"ax\", @progbits",
    ".globl _start",
    ".type _start, @function",
    "_start:",
    "    xor ebp, ebp",
    "    cld",
    "    lea rdi, [rip + {stack}]",
    "    mov ecx, {words}",
    "    movabs rax, {paint}",
    "    rep stosq",
    "    lea rsp, [rip + {stack} + {size}]",
    "    call {main}",
    "    ud2",
    ".size _start, . - _start",
    ".popsection",
    stack = sym STACK,
    words = const STACK_SIZE / 8,
    paint = const PAINT as i64,
    size = const STACK_SIZE,
    main = sym image_main,
);

/// What `_start` calls on the painted stack.
extern "C" fn image_main() -> ! {
    crate::board_main()
}

/// The stack's high-water mark: bytes from its top down to the lowest byte that is no
/// longer [`PAINT_BYTE`] (a used byte that happens to equal the pattern at the very
/// boundary makes this a few bytes low). Returns `(used, STACK_SIZE)`.
pub fn stack_used() -> (usize, usize) {
    let base = STACK.0.get().cast::<u8>().cast_const();
    let mut untouched = 0;
    while untouched < STACK_SIZE {
        // SAFETY: `base + untouched` is inside `STACK`. Volatile: the bytes are written
        // by code running on the stack, behind the compiler's view of this static.
        let b = unsafe { base.add(untouched).read_volatile() };
        if b != PAINT_BYTE {
            break;
        }
        untouched += 1;
    }
    (STACK_SIZE - untouched, STACK_SIZE)
}

/// The firmware library promises never to panic; `core` requires a handler anyway.
/// Reports where, then the stack line with `exit panic` (no counters: the control
/// loop's state is not reachable from here), and exits with status 101.
#[panic_handler]
fn panic(info: &PanicInfo<'_>) -> ! {
    let mut line = Line::new();
    line.str("firmware-image: panicked");
    if let Some(loc) = info.location() {
        line.str(" at ")
            .str(loc.file())
            .str(":")
            .num(u64::from(loc.line()));
    }
    line.str("\n").emit();
    let mut line = Line::new();
    report::head(&mut line, stack_used());
    line.str("panic\n").emit();
    sys::exit(101)
}

/// The personality routine that `core`'s unwind tables name (`core` is precompiled with
/// `panic = "unwind"`). The image never unwinds (`panic = "abort"`), so it is never
/// called; fat LTO drops the reference, a build without LTO needs the symbol to link.
#[unsafe(no_mangle)]
extern "C" fn rust_eh_personality() {}

// Memory functions the compiler emits calls to (`compiler_builtins` provides them only
// on targets without a libc). Plain byte loops: this crate is `#![no_builtins]`, so LLVM
// does not turn these loops back into calls to the very functions they implement (the
// image's disassembly shows no such call).

/// `memcpy`.
///
/// # Safety
/// `dest` and `src` valid for `n` bytes and not overlapping.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memcpy(dest: *mut u8, src: *const u8, n: usize) -> *mut u8 {
    let mut i = 0;
    while i < n {
        // SAFETY: i < n, and the caller guarantees both ranges hold n bytes.
        unsafe { dest.add(i).write(src.add(i).read()) };
        i += 1;
    }
    dest
}

/// `memmove`.
///
/// # Safety
/// `dest` and `src` valid for `n` bytes (they may overlap).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memmove(dest: *mut u8, src: *const u8, n: usize) -> *mut u8 {
    if (dest as usize) <= (src as usize) {
        // Forwards: every byte is read before a write at or below it can clobber it.
        let mut i = 0;
        while i < n {
            // SAFETY: i < n, and the caller guarantees both ranges hold n bytes.
            unsafe { dest.add(i).write(src.add(i).read()) };
            i += 1;
        }
    } else {
        // Backwards, for a destination above the source.
        let mut i = n;
        while i > 0 {
            i -= 1;
            // SAFETY: i < n, and the caller guarantees both ranges hold n bytes.
            unsafe { dest.add(i).write(src.add(i).read()) };
        }
    }
    dest
}

/// `memset`.
///
/// # Safety
/// `dest` valid for `n` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memset(dest: *mut u8, c: i32, n: usize) -> *mut u8 {
    // C semantics: the value is converted to unsigned char.
    let b = c as u8;
    let mut i = 0;
    while i < n {
        // SAFETY: i < n, and the caller guarantees the range holds n bytes.
        unsafe { dest.add(i).write(b) };
        i += 1;
    }
    dest
}

/// `memcmp`: the difference of the first differing bytes (as unsigned), or 0.
///
/// # Safety
/// `a` and `b` valid for `n` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn memcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    let mut i = 0;
    while i < n {
        // SAFETY: i < n, and the caller guarantees both ranges hold n bytes.
        let (x, y) = unsafe { (a.add(i).read(), b.add(i).read()) };
        if x != y {
            return i32::from(x) - i32::from(y);
        }
        i += 1;
    }
    0
}

/// `bcmp`: 0 if the ranges are equal, non-zero otherwise.
///
/// # Safety
/// `a` and `b` valid for `n` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn bcmp(a: *const u8, b: *const u8, n: usize) -> i32 {
    // SAFETY: the caller's guarantee is memcmp's.
    unsafe { memcmp(a, b, n) }
}
