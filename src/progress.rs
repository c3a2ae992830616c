//! Progress of long work, reported to whoever drives it: the command line
//! draws a bar on stderr, a library caller may log or ignore it. Work that
//! runs in parallel reports from several threads, so the reporter is `Sync`.

/// Receives the progress of one piece of long work at a time.
pub trait Progress: Sync {
    /// Work of `total` steps, named `what`, begins.
    fn start(&self, what: &str, total: u64);
    /// One more step is done.
    fn step(&self);
    /// A note on the work under way (e.g. how many equilibria were simulated).
    fn note(&self, message: String);
    /// The work is done.
    fn finish(&self);
}

/// Progress nobody watches (tests).
#[cfg(test)]
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Silent;

#[cfg(test)]
impl Progress for Silent {
    fn start(&self, _: &str, _: u64) {}
    fn step(&self) {}
    fn note(&self, _: String) {}
    fn finish(&self) {}
}
