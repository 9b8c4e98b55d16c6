//! Out-of-process plants: a plant FMU the tuner did not write runs in worker processes, so
//! that a crash or a hang in it fails one run instead of taking the tuner down.
//!
//! Each thread that evaluates gets one worker (the same per-thread pool as in-process
//! instances, [`super::with_thread_backend`]), so a Python plant runs on as many interpreters
//! as there are threads. The worker is the tuner's own binary (`autotuner plant-worker`, see
//! [`serve`]); it talks to its [`Remote`] over a Unix socket in the format of `wire`. The
//! other three FMUs, ours, stay in-process.
//!
//! - `wire`: the frames, and why a period is one round trip;
//! - `channel`: whole frames over the socket, with deadlines, and why a waiting end spins;
//! - `serve`: the worker process's loop;
//! - `remote`: the tuner's proxy of the plant instance: timeouts, crashes, reports.

mod channel;
mod remote;
mod serve;
mod wire;

pub use remote::Remote;
pub use serve::serve;

use crate::error::{Error, Result};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// The default bound on one call to an isolated plant \[s\] (`--fmu-timeout`): far above a
/// period's round trip (12 us for QuadrotorPlant, about 50 us with the pythonfmu test plant:
/// docs/performance.md, "Isolated plants"), short enough that a hanging plant costs seconds.
pub const DEFAULT_TIMEOUT_S: f64 = 10.0;
/// The largest timeout accepted \[s\]: one day.
pub const MAX_TIMEOUT_S: f64 = 86_400.0;

/// How an isolated plant runs: which program serves it, how long one call may take, and
/// where the report of a failed run goes.
#[derive(Debug, Clone)]
pub struct Isolation {
    /// The worker program: the autotuner binary, started as `WORKER plant-worker --fmu FILE
    /// --socket PATH`.
    pub worker: PathBuf,
    /// The longest one call (or one batch of calls: a controller period) may take before the
    /// worker is killed and the run scored as failed.
    pub timeout: Duration,
    /// Where each failed run's report goes, as it happens (default: stderr).
    pub report: Report,
}

/// A sink for the one-line reports of runs whose worker died or hung.
#[derive(Clone)]
pub struct Report(Arc<dyn Fn(&str) + Send + Sync>);

impl Report {
    /// Reports go to `sink`.
    pub fn to(sink: impl Fn(&str) + Send + Sync + 'static) -> Self {
        Report(Arc::new(sink))
    }

    /// Gives `line` to the sink.
    pub fn line(&self, line: &str) {
        (self.0)(line)
    }
}

impl Default for Report {
    /// Each report on its own line on stderr.
    fn default() -> Self {
        Report::to(|line| eprintln!("{line}"))
    }
}

impl std::fmt::Debug for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Report")
    }
}

impl Isolation {
    /// Workers started from `worker`, calls bounded by `timeout_s` seconds (finite, in
    /// (0, [`MAX_TIMEOUT_S`]]; the error names `fmu_timeout`).
    pub fn new(worker: impl Into<PathBuf>, timeout_s: f64) -> Result<Self> {
        if !(timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= MAX_TIMEOUT_S) {
            return Err(Error::invalid(
                "fmu_timeout",
                timeout_s,
                format!("must be finite and in (0, {MAX_TIMEOUT_S}] s"),
            ));
        }
        Ok(Isolation {
            worker: worker.into(),
            // A socket's read timeout cannot be zero: below 1 us, 1 us.
            timeout: Duration::from_secs_f64(timeout_s).max(Duration::from_micros(1)),
            report: Report::default(),
        })
    }

    /// The same, with failed runs reported to `report`.
    pub fn reporting_to(self, report: Report) -> Self {
        Isolation { report, ..self }
    }
}
