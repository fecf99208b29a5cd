//! Progress reporting for long steps, without tying the library to a terminal.

/// Receives progress of a long step; the command line draws it as a bar.
pub trait Progress: Sync {
    /// A phase named `phase` starts with `total` units of work.
    fn start(&self, phase: &str, total: u64);
    /// `units` more units of the current phase are done.
    fn advance(&self, units: u64);
    /// The current phase is over.
    fn finish(&self);
    /// Whether the caller no longer wants the result: a long step then skips
    /// its remaining work and returns early with an incomplete result, which
    /// the caller must discard (the viewer cancels a superseded refit so).
    fn cancelled(&self) -> bool {
        false
    }
}

/// Progress that goes nowhere.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn start(&self, _phase: &str, _total: u64) {}
    fn advance(&self, _units: u64) {}
    fn finish(&self) {}
}
