//! The terminal shell around [`ViewApp`]: raw mode and the alternate screen (left again
//! by [`TerminalGuard`]'s `Drop`, by a panic hook before the panic message is printed,
//! and on Ctrl-C, which in raw mode arrives as a key), crossterm events mapped to
//! [`Key`]s, and a steady frame loop.
//!
//! One frame: handle every pending key; ask the app how many ticks the time since the
//! last frame is worth ([`ViewApp::ticks_due`]); let it run them, stopping at
//! [`FRAME_BUDGET`] of the frame period (the clock is read here, never in the app);
//! draw; wait for keys until the next frame is due.

use std::io::{self, Stdout};
use std::time::{Duration, Instant};

use crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use crossterm::execute;
use crossterm::terminal::{
    EnterAlternateScreen, LeaveAlternateScreen, disable_raw_mode, enable_raw_mode,
};
use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;

use super::app::{Budget, Key, ViewApp};

/// Share of each frame period the controller may run for (the rest draws and waits
/// for keys).
pub const FRAME_BUDGET: f64 = 0.6;

/// Maps a crossterm key event to the app's [`Key`] (`None` for releases and keys the
/// viewer does not use). Ctrl-C is [`Key::CtrlC`].
pub fn map_key(e: KeyEvent) -> Option<Key> {
    if e.kind == KeyEventKind::Release {
        return None;
    }
    if e.modifiers.contains(KeyModifiers::CONTROL)
        && matches!(e.code, KeyCode::Char('c') | KeyCode::Char('C'))
    {
        return Some(Key::CtrlC);
    }
    Some(match e.code {
        KeyCode::Char(c) => Key::Char(c),
        KeyCode::Up => Key::Up,
        KeyCode::Down => Key::Down,
        KeyCode::Left => Key::Left,
        KeyCode::Right => Key::Right,
        KeyCode::Home => Key::Home,
        KeyCode::End => Key::End,
        KeyCode::PageUp => Key::PageUp,
        KeyCode::PageDown => Key::PageDown,
        KeyCode::Esc => Key::Esc,
        _ => return None,
    })
}

/// Leaves raw mode and the alternate screen (idempotent; errors ignored: this runs on
/// the way out, possibly while panicking).
pub fn restore_terminal() {
    let _ = disable_raw_mode();
    let _ = execute!(io::stdout(), LeaveAlternateScreen, crossterm::cursor::Show);
}

/// Owns raw mode and the alternate screen while alive.
#[derive(Debug)]
pub struct TerminalGuard {
    _private: (),
}

impl TerminalGuard {
    /// Enters raw mode and the alternate screen, and installs a panic hook that
    /// restores the terminal before the panic message is printed.
    ///
    /// # Errors
    /// The terminal's I/O error (the terminal is restored before returning it).
    pub fn enter() -> io::Result<TerminalGuard> {
        let prev = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            restore_terminal();
            prev(info);
        }));
        enable_raw_mode()?;
        let guard = TerminalGuard { _private: () };
        execute!(io::stdout(), EnterAlternateScreen)?;
        Ok(guard)
    }
}

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        restore_terminal();
    }
}

/// Runs the viewer in the terminal until the user quits, at `fps` frames per second.
///
/// # Errors
/// Terminal I/O errors.
pub fn run(app: &mut ViewApp, fps: u32) -> io::Result<()> {
    let _guard = TerminalGuard::enter()?;
    let mut terminal = Terminal::new(CrosstermBackend::new(io::stdout()))?;
    // (not `terminal.clear()`: it asks the terminal for the cursor position, which a
    // pseudo-terminal without an emulator never answers)
    execute!(
        io::stdout(),
        crossterm::terminal::Clear(crossterm::terminal::ClearType::All),
        crossterm::cursor::Hide
    )?;
    frame_loop(app, &mut terminal, fps)
}

fn frame_loop(
    app: &mut ViewApp,
    terminal: &mut Terminal<CrosstermBackend<Stdout>>,
    fps: u32,
) -> io::Result<()> {
    let period = Duration::from_secs_f64(1.0 / f64::from(fps.clamp(1, 240)));
    let mut last = Instant::now();
    let mut next = last + period;
    loop {
        while event::poll(Duration::ZERO)? {
            if let Event::Key(k) = event::read()?
                && let Some(key) = map_key(k)
            {
                app.handle_key(key);
            }
        }
        if app.quit_requested() || crate::link::shm::stop_requested() {
            return Ok(());
        }
        let now = Instant::now();
        let due = app.ticks_due(now - last);
        last = now;
        let deadline = now + period.mul_f64(FRAME_BUDGET);
        let mut out_of_time = || Instant::now() >= deadline;
        app.advance(Budget {
            ticks: due,
            out_of_time: Some(&mut out_of_time),
        });
        terminal.draw(|f| app.draw(f))?;
        // wait for keys until the next frame
        loop {
            let now = Instant::now();
            if now >= next {
                break;
            }
            if event::poll(next - now)?
                && let Event::Key(k) = event::read()?
                && let Some(key) = map_key(k)
            {
                app.handle_key(key);
                if app.quit_requested() {
                    return Ok(());
                }
            }
        }
        next += period;
        let now = Instant::now();
        if next < now {
            // fell behind (a slow terminal): do not try to catch up
            next = now + period;
        }
    }
}
