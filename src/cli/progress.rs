//! Long work on a terminal: the sweep's progress bar on stderr ([`progress_bar`], with
//! [`LineTerm`] for a stderr that is not a terminal) and Ctrl-C ([`INTERRUPTED`]).

use std::io::Write;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Raised by SIGINT during a sweep: the local engine stops between points, the remote stream is
/// dropped (the server then stops the sweep), and the points that arrived are kept.
pub(crate) static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn interrupted(_: libc::c_int) {
    INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed);
}

pub(crate) fn on_interrupt_cancel() {
    #[cfg(unix)]
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, interrupted as *const () as libc::sighandler_t);
    }
}

/// A progress bar on stderr: drawn only on a terminal, or everywhere with `--progress` (in a
/// pipe or a log as plain lines, at most one a second: indicatif's own stderr target hides
/// itself when stderr is not a terminal).
pub(crate) fn progress_bar(total: u64, force: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    let target = if std::io::stderr().is_terminal() {
        indicatif::ProgressDrawTarget::stderr()
    } else if force {
        indicatif::ProgressDrawTarget::term_like(Box::new(LineTerm::default()))
    } else {
        indicatif::ProgressDrawTarget::hidden()
    };
    let bar = indicatif::ProgressBar::with_draw_target(Some(total), target);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:30} {pos}/{len} points  {msg}  elapsed {elapsed}, ETA {eta}",
    ) {
        bar.set_style(style);
    }
    bar
}

/// A "terminal" for the progress bar on a stderr that is not one: a redraw is one plain line,
/// at most one a second (the bar is redrawn around every point written to stdout); cursor
/// moves and clears do nothing.
#[derive(Debug, Default)]
struct LineTerm {
    last: std::sync::Mutex<Option<Instant>>,
}

impl indicatif::TermLike for LineTerm {
    fn width(&self) -> u16 {
        120
    }
    fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.write_str(s)
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if s.trim().is_empty() || last.is_some_and(|t| t.elapsed().as_secs_f64() < 1.0) {
            return Ok(());
        }
        *last = Some(Instant::now());
        writeln!(std::io::stderr(), "{}", s.trim_end())
    }
    fn clear_line(&self) -> std::io::Result<()> {
        Ok(())
    }
    fn flush(&self) -> std::io::Result<()> {
        std::io::stderr().flush()
    }
}
