//! Progress of a `sesync solve` on stderr (indicatif), never on stdout.
//!
//! The bar stays hidden for the first [`DEFAULT_DELAY`] so that short runs print nothing, and it is
//! hidden for good with `-q` or when stderr is not a terminal. Today the host sees only its own
//! phases (read, plan, solve, write) and the elapsed time; [`Progress::event`] takes the finer
//! [`ProgressEvent`]s (staircase level, trust-region iteration, verification) a core hook can feed.
//!
//! `SESYNC_PROGRESS=always` draws even when stderr is not a terminal (plain lines, for logs and
//! tests), `never` turns it off; `SESYNC_PROGRESS_DELAY_MS` overrides the delay.

use std::io::{IsTerminal as _, Write as _};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle, TermLike};

/// How long a run must last before its progress shows.
pub const DEFAULT_DELAY: Duration = Duration::from_millis(500);

/// What the solver is doing, finer than the host's phases (fed by a core hook when there is one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ProgressEvent {
    /// A host phase started ("reading", "planning", "solving", "writing").
    Phase(&'static str),
    /// The staircase moved to rank `rank`.
    Level {
        /// The new rank.
        rank: usize,
    },
    /// One trust-region iteration finished.
    Iteration {
        /// Iteration number within the level.
        k: u64,
        /// Riemannian gradient norm after it.
        grad_norm: f64,
    },
    /// Verification (the certificate's factorization or the eigen-solver) started.
    Verification,
}

/// When to draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// On a terminal only.
    Auto,
    /// Even when stderr is not a terminal.
    Always,
    /// Never.
    Never,
}

impl Mode {
    /// `Never` when `quiet`, else from `SESYNC_PROGRESS` (auto by default).
    pub fn from_env(quiet: bool) -> Mode {
        if quiet {
            return Mode::Never;
        }
        match std::env::var("SESYNC_PROGRESS").as_deref() {
            Ok("always") => Mode::Always,
            Ok("never") => Mode::Never,
            _ => Mode::Auto,
        }
    }
}

/// A progress display for one run; [`Progress::finish`] (or drop) clears it.
pub struct Progress {
    bar: ProgressBar,
    /// Tells the delayed-start thread to stop (dropping the sender does too).
    stop: Option<mpsc::Sender<()>>,
    starter: Option<JoinHandle<()>>,
    level: Option<usize>,
}

impl Progress {
    /// A display in `mode`, shown after the delay of `SESYNC_PROGRESS_DELAY_MS` (default 500 ms).
    pub fn new(mode: Mode) -> Progress {
        let delay = std::env::var("SESYNC_PROGRESS_DELAY_MS")
            .ok()
            .and_then(|s| s.parse().ok())
            .map_or(DEFAULT_DELAY, Duration::from_millis);
        Progress::with_delay(mode, delay)
    }

    /// A display in `mode`, shown once `delay` has passed.
    pub fn with_delay(mode: Mode, delay: Duration) -> Progress {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
        let style = ProgressStyle::with_template("{spinner} [{elapsed}] {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_spinner());
        bar.set_style(style);
        let target = match mode {
            Mode::Never => None,
            Mode::Auto if !std::io::stderr().is_terminal() => None,
            Mode::Auto => Some(ProgressDrawTarget::stderr as fn() -> ProgressDrawTarget),
            Mode::Always => Some(plain_stderr as fn() -> ProgressDrawTarget),
        };
        let mut p = Progress {
            bar,
            stop: None,
            starter: None,
            level: None,
        };
        if let Some(target) = target {
            if delay.is_zero() {
                show(&p.bar, target());
            } else {
                let (tx, rx) = mpsc::channel::<()>();
                let bar = p.bar.clone();
                p.stop = Some(tx);
                p.starter = Some(std::thread::spawn(move || {
                    // Timeout: the run is still going, show it. A message or a hang-up: it ended.
                    if let Err(mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(delay) {
                        show(&bar, target());
                    }
                }));
            }
        }
        p
    }

    /// Report what is happening.
    pub fn event(&mut self, e: ProgressEvent) {
        let msg = match e {
            ProgressEvent::Phase(phase) => {
                self.level = None;
                phase.to_string()
            }
            ProgressEvent::Level { rank } => {
                self.level = Some(rank);
                format!("staircase rank {rank}")
            }
            ProgressEvent::Iteration { k, grad_norm } => format!(
                "staircase rank {}: trust-region iteration {k}, |grad| {grad_norm:.2e}",
                self.level.unwrap_or(0)
            ),
            ProgressEvent::Verification => match self.level {
                Some(rank) => format!("staircase rank {rank}: verifying"),
                None => "verifying".into(),
            },
        };
        self.bar.set_message(msg);
    }

    /// Clear the display and stop its thread.
    pub fn finish(mut self) {
        self.stop_starter();
    }

    fn stop_starter(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        if let Some(h) = self.starter.take() {
            let _ = h.join();
        }
        self.bar.finish_and_clear();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.stop_starter();
    }
}

fn show(bar: &ProgressBar, target: ProgressDrawTarget) {
    bar.set_draw_target(target);
    bar.enable_steady_tick(Duration::from_millis(100));
    bar.tick();
}

/// stderr as a dumb terminal: one line per redraw, no cursor movement.
fn plain_stderr() -> ProgressDrawTarget {
    ProgressDrawTarget::term_like_with_hz(Box::new(PlainStderr), 10)
}

#[derive(Debug)]
struct PlainStderr;

impl TermLike for PlainStderr {
    fn width(&self) -> u16 {
        100
    }
    fn move_cursor_up(&self, _n: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_down(&self, _n: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_right(&self, _n: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_left(&self, _n: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.write_str(s)
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        // Blank strings are indicatif clearing a line: nothing to clear here.
        if s.trim().is_empty() {
            return Ok(());
        }
        writeln!(std::io::stderr(), "{s}")
    }
    fn clear_line(&self) -> std::io::Result<()> {
        Ok(())
    }
    fn flush(&self) -> std::io::Result<()> {
        std::io::stderr().flush()
    }
}
