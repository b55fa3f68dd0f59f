//! How a long job reports its progress and learns that its caller wants it stopped: the binary
//! draws a terminal bar, the Python package a tqdm bar; the library only counts.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Told of a long job's progress (a study's samples). Called from the job's thread, between
/// chunks of work; every method does nothing by default.
pub trait Progress: Send + Sync {
    /// The job has `total` items, of which `done` are already finished (a resumed run).
    fn start(&self, _total: usize, _done: usize) {}
    /// `items` more items are finished.
    fn advance(&self, _items: usize) {}
    /// The job has ended (finished, failed or stopped).
    fn finish(&self) {}
}

/// Progress that nobody watches.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {}

impl std::fmt::Debug for dyn Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("dyn Progress")
    }
}

/// A flag that another thread (a Ctrl-C handler, a Python caller) raises to stop a job after the
/// work in flight; the job keeps what it finished, so that a resumed run computes the rest.
#[derive(Clone, Debug, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A flag not raised.
    pub fn new() -> Cancel {
        Cancel::default()
    }

    /// Asks the job to stop.
    pub fn raise(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether the job was asked to stop.
    pub(crate) fn raised(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}
