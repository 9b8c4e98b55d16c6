//! A request to stop tuning early (Ctrl-C at the CLI): the evaluators that share a [`Stop`]
//! refuse every run once it is requested, so a search ends within one run, and the tuner keeps
//! the profiles it finished before ([`crate::tune::tune_profiles_over`] leaves the stopped one out).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A stop request, shared by clones.
#[derive(Debug, Clone, Default)]
pub struct Stop(Arc<AtomicBool>);

impl Stop {
    /// Not requested yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Requests the stop (from any thread, a signal handler's thread included).
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether the stop was requested.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}
