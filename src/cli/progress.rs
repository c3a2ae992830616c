//! Progress bars on stderr for the library's long work: hidden when stderr
//! is not a terminal or when the user asked for quiet.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rouleau::progress::Progress;
use std::io::IsTerminal;
use std::sync::Mutex;

/// A bar of `len` steps with `what` as its message.
pub fn bar(len: u64, what: &str, quiet: bool) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if quiet || !std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({eta})") {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_message(what.to_string());
    pb
}

/// The library's [`Progress`] drawn as one bar per piece of work.
pub struct Bars {
    quiet: bool,
    current: Mutex<Option<ProgressBar>>,
}

impl Bars {
    /// Bars on stderr, none when `quiet`.
    pub fn new(quiet: bool) -> Self {
        Bars {
            quiet,
            current: Mutex::new(None),
        }
    }

    fn with(&self, f: impl FnOnce(&ProgressBar)) {
        if let Some(b) = self
            .current
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .as_ref()
        {
            f(b);
        }
    }
}

impl Progress for Bars {
    fn start(&self, what: &str, total: u64) {
        // One item is over before a bar would show.
        let quiet = self.quiet || total < 2;
        let b = bar(total, what, quiet);
        b.enable_steady_tick(std::time::Duration::from_millis(500));
        *self.current.lock().unwrap_or_else(|p| p.into_inner()) = Some(b);
    }
    fn step(&self) {
        self.with(|b| b.inc(1));
    }
    fn note(&self, message: String) {
        self.with(|b| b.set_message(message));
    }
    fn finish(&self) {
        if let Some(b) = self
            .current
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
        {
            b.finish_and_clear();
        }
    }
}
