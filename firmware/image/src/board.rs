// The board, included by every binary of this crate (`src/bin/*.rs`) after it names
// its controller type `Board`: one image per controller kind, and `firmware-image` with
// every kind (`AnyController`). Module paths are relative to this file.

#[cfg(all(freestanding, panic = "unwind"))]
compile_error!(
    "the freestanding image needs panic = \"abort\": build it with \
     `cargo build --profile image -p firmware-image --bins`"
);

#[path = "report.rs"]
mod report;
#[cfg(freestanding)]
#[path = "rt.rs"]
mod rt;
#[path = "sys.rs"]
mod sys;
#[path = "uart.rs"]
mod uart;

use firmware::control_loop::{ControlLoop, Counters, Exit};
use firmware::link::{StreamError, StreamLink, StreamStats};

use crate::report::Line;
use crate::uart::{Fd01, FdError};

/// Exit status: the host closed the stream.
const EXIT_CLOSED: i32 = 0;
/// Exit status: reading or writing the stream failed.
const EXIT_LINK: i32 = 1;
/// Exit status: the idle limit was reached (none is set: cannot happen on this board).
const EXIT_IDLE: i32 = 3;

/// Why the board stopped (the `<reason>` of the report line).
enum Reason {
    Closed,
    Read(FdError),
    Write(FdError),
    FrameTooLarge(usize),
    Idle(u32),
}

impl Reason {
    fn status(&self) -> i32 {
        match self {
            Reason::Closed => EXIT_CLOSED,
            Reason::Read(_) | Reason::Write(_) | Reason::FrameTooLarge(_) => EXIT_LINK,
            Reason::Idle(_) => EXIT_IDLE,
        }
    }

    fn write(&self, line: &mut Line) {
        match self {
            Reason::Closed => line.str("closed"),
            Reason::Read(e) => line.str("read-error:").int(i64::from(e.errno)),
            Reason::Write(e) => line.str("write-error:").int(i64::from(e.errno)),
            Reason::FrameTooLarge(len) => line.str("frame-too-large:").usize(*len),
            Reason::Idle(n) => line.str("idle:").num(u64::from(*n)),
        };
    }
}

/// The stack's high-water mark and size; `(0, 0)` in the hosted build, which runs on
/// the operating system's stack and does not paint it.
fn stack_used() -> (usize, usize) {
    #[cfg(freestanding)]
    let used = rt::stack_used();
    #[cfg(not(freestanding))]
    let used = (0, 0);
    used
}

/// The board's main, as on any board: a link over the UART, the control loop on this
/// function's stack, serve until the host goes away, report, exit.
fn board_main() -> ! {
    let mut link = StreamLink::new(Fd01);
    let mut cl: ControlLoop<Board> = ControlLoop::new();
    let reason = loop {
        match cl.run(&mut link) {
            // Answered; a board awaits the next `Hello`.
            Exit::Shutdown => {}
            Exit::Link(StreamError::Closed) => break Reason::Closed,
            Exit::Link(StreamError::Read(e)) => break Reason::Read(e),
            Exit::Link(StreamError::Write(e)) => break Reason::Write(e),
            Exit::Link(StreamError::FrameTooLarge { len }) => break Reason::FrameTooLarge(len),
            Exit::Idle { timeouts } => break Reason::Idle(timeouts),
        }
    };
    report_and_exit(&reason, cl.counters(), link.stats())
}

/// The exit report, then exit. Out of line, and the stack is measured first: the line
/// buffer is then neither part of the board main's frame (below which every frame is
/// handled) nor counted in the high-water mark.
#[inline(never)]
fn report_and_exit(reason: &Reason, counters: &Counters, stats: &StreamStats) -> ! {
    let used = stack_used();
    let mut line = Line::new();
    report::head(&mut line, used);
    reason.write(&mut line);
    report::tail(&mut line, counters, stats);
    line.emit();
    sys::exit(reason.status())
}

/// The hosted build's entry (every profile but `image`): the same board on the
/// operating system's start-up code and stack.
#[cfg(not(freestanding))]
fn main() {
    board_main()
}
