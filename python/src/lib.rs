//! `landing_autotuner._core`: the native half of the Python package. It runs the autotuner's
//! commands (the binary's own code, `autotuner::cli`) on a host of its own (`PyHost`) that
//! collects their output and messages for Python, shows progress through a Python callback,
//! turns Ctrl-C into the tuner's stop, finds the FMUs and the plant-worker program inside the
//! wheel, and keeps loaded FMU sets between calls. The Python half
//! (`landing_autotuner/__init__.py`) turns keyword arguments into the command line and the
//! output into Python objects.
//!
//! The work runs on a thread of its own with the GIL released; the calling thread waits in
//! 50 ms slices, and between them calls the progress callback and checks for signals.

use autotuner::cli::{self, Cli, Command, Failure, Host, Progress};
use autotuner::fmu::isolated::{Isolation, Report};
use autotuner::fmu::{FmuPaths, FmuSet, LoadError};
use autotuner::stop::Stop;
use clap::{ArgAction, CommandFactory, Parser};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};
use std::time::{Duration, SystemTime};

create_exception!(
    _core,
    TunerError,
    PyRuntimeError,
    "The tuner's work failed (a command that exits 1 on the command line)."
);
create_exception!(
    _core,
    FmuError,
    TunerError,
    "An FMU failed: it would not load, instantiate or step, or every run of it failed."
);

/// How long the calling thread waits for the work between two looks at signals and progress.
const POLL: Duration = Duration::from_millis(50);

/// How many FMU sets the process keeps loaded between calls.
const KEPT_SETS: usize = 8;

/// An archive as it is on disk: its path, size and modification time (a rebuilt FMU is a new
/// one).
type ArchiveKey = (PathBuf, u64, Option<SystemTime>);

/// A loaded set and the archives it was loaded from.
type KeptSet = ([ArchiveKey; 4], FmuSet);

/// The FMU sets loaded by earlier calls, newest last: loading the four archives (unzipping,
/// loading the binaries, checking the variables) takes about 110 ms, a whole `simulate()` call
/// with a kept set about 3 ms (docs/python.md). Only in-process sets are kept: an isolated
/// plant's workers count their failures per command.
fn loaded_sets() -> &'static Mutex<Vec<KeptSet>> {
    static SETS: OnceLock<Mutex<Vec<KeptSet>>> = OnceLock::new();
    SETS.get_or_init(|| Mutex::new(Vec::new()))
}

/// The key of `paths`, or None when an archive cannot be read (loading then reports it).
fn archive_keys(paths: &FmuPaths) -> Option<[ArchiveKey; 4]> {
    let key = |p: &PathBuf| {
        let m = std::fs::metadata(p).ok()?;
        Some((p.clone(), m.len(), m.modified().ok()))
    };
    Some([
        key(&paths.plant)?,
        key(&paths.reference)?,
        key(&paths.sensing)?,
        key(&paths.controller)?,
    ])
}

/// One change of the progress display: (label, unit, done, total, runs).
type Event = (String, String, u64, u64, u64);

/// Columns of numbers: (name, little-endian f64 bytes).
type Columns<'py> = Vec<(String, Bound<'py, PyBytes>)>;

/// A `simulate` run for Python: columns, metrics JSON, (kp, ki, kd), messages.
type Simulation<'py> = (Columns<'py>, String, (f64, f64, f64), Vec<String>);

/// An option of a command: (long name, kind, help, default).
type OptionSpec = (String, String, String, Option<String>);

/// The host of a command called from Python.
struct PyHost {
    out: Mutex<String>,
    /// Shared with the reports of isolated plants' workers ([`Host::report`]).
    messages: Arc<Mutex<Vec<String>>>,
    /// Whether a progress callback was given.
    show: bool,
    /// The progress events the calling thread has not shown yet, oldest first.
    events: Mutex<Vec<Event>>,
    stop: Stop,
    bundle: PathBuf,
    worker: PathBuf,
}

/// A poisoned lock still holds good text: a panic elsewhere is reported on its own.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Host for PyHost {
    fn print(&self, text: &str) {
        lock(&self.out).push_str(text);
    }

    fn tell(&self, line: &str) {
        lock(&self.messages).push(line.to_string());
    }

    fn progress(&self, label: &str, unit: &str, total: u64) -> Option<Box<dyn Progress + '_>> {
        if !self.show {
            return None;
        }
        lock(&self.events).push((label.to_string(), unit.to_string(), 0, total, 0));
        Some(Box::new(Display {
            host: self,
            label: label.to_string(),
            unit: unit.to_string(),
            total,
        }))
    }

    fn stop(&self) -> Stop {
        self.stop.clone()
    }

    fn bundle(&self, _quiet: bool) -> Result<PathBuf, String> {
        Ok(self.bundle.clone())
    }

    fn worker(&self) -> Result<PathBuf, String> {
        Ok(self.worker.clone())
    }

    fn report(&self) -> Report {
        let messages = Arc::clone(&self.messages);
        Report::to(move |line| lock(&messages).push(line.to_string()))
    }

    fn load_fmus(&self, paths: &FmuPaths, isolation: Option<Isolation>) -> Result<FmuSet, LoadError> {
        let Some(key) = archive_keys(paths).filter(|_| isolation.is_none()) else {
            return FmuSet::load_isolated(paths, isolation);
        };
        if let Some((_, set)) = lock(loaded_sets()).iter().find(|(k, _)| *k == key) {
            return Ok(set.clone());
        }
        let set = FmuSet::load_isolated(paths, None)?;
        let mut sets = lock(loaded_sets());
        if sets.len() == KEPT_SETS {
            sets.remove(0);
        }
        sets.push((key, set.clone()));
        Ok(set)
    }
}

/// A progress display of a [`PyHost`]: the calling thread shows it.
struct Display<'a> {
    host: &'a PyHost,
    label: String,
    unit: String,
    total: u64,
}

impl Progress for Display<'_> {
    fn set(&self, done: u64, runs: u64) {
        let event = (self.label.clone(), self.unit.clone(), done, self.total, runs);
        lock(&self.host.events).push(event);
    }

    fn finish(&self) {}
}

/// The command line `argv` (without the program name) parsed as the binary parses it; a bad
/// one is a ValueError with clap's message.
fn parse(argv: &[String]) -> PyResult<Cli> {
    Cli::try_parse_from(std::iter::once("autotuner".to_string()).chain(argv.iter().cloned()))
        .map_err(|e| PyValueError::new_err(e.render().to_string().trim_end().to_string()))
}

/// Runs `work` on `host` on a thread of its own with the GIL released, calling `progress`
/// (label, unit, done, total, runs) as the display changes. A signal (Ctrl-C:
/// KeyboardInterrupt) or an exception of the callback requests the tuner's stop; once the work
/// has stopped, that exception is raised.
fn execute<R: Send>(
    py: Python<'_>,
    host: &PyHost,
    progress: Option<&Py<PyAny>>,
    work: impl FnOnce(&PyHost) -> Result<R, Failure> + Send,
) -> PyResult<R> {
    let mut raised: Option<PyErr> = None;
    let outcome = std::thread::scope(|scope| {
        let (tx, mut rx) = mpsc::channel();
        scope.spawn(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(host)));
            let _ = tx.send(r);
        });
        loop {
            // The receiver is Send, not Sync: it goes into the GIL-free wait and comes back.
            let (got, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
            rx = back;
            if let Some(callback) = progress {
                let events = std::mem::take(&mut *lock(&host.events));
                for event in events {
                    if raised.is_some() {
                        break;
                    }
                    if let Err(e) = callback.call1(py, event) {
                        host.stop.request();
                        raised = Some(e);
                    }
                }
            }
            if raised.is_none() {
                if let Err(e) = py.check_signals() {
                    host.stop.request();
                    raised = Some(e);
                }
            }
            match got {
                Ok(r) => return r,
                Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(Box::new("the work's thread ended without a result") as Box<dyn std::any::Any + Send>)
                }
            }
        }
    });
    if let Some(e) = raised {
        return Err(e);
    }
    match outcome {
        Ok(Ok(r)) => Ok(r),
        Ok(Err(f)) => Err(failure(f)),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            Err(TunerError::new_err(format!(
                "internal error (please report it): {what}"
            )))
        }
    }
}

/// The Python exception of a failure.
fn failure(f: Failure) -> PyErr {
    match f {
        Failure::Usage(m) => PyValueError::new_err(m),
        Failure::Run(m) => TunerError::new_err(m),
        Failure::Fmu(m) => FmuError::new_err(m),
        Failure::Stopped(m) => TunerError::new_err(format!("stopped: {m}")),
    }
}

/// `e` with the command's `messages` (its notes and warnings) as its attribute `messages`.
fn with_messages(py: Python<'_>, e: PyErr, messages: &[String]) -> PyErr {
    // An exception that takes no attributes keeps its own text; the messages are then lost.
    let _ = e.value(py).setattr("messages", messages.to_vec());
    e
}

fn host(bundle: PathBuf, worker: PathBuf, show: bool) -> PyHost {
    PyHost {
        out: Mutex::new(String::new()),
        messages: Arc::new(Mutex::new(Vec::new())),
        show,
        events: Mutex::new(Vec::new()),
        stop: Stop::new(),
        bundle,
        worker,
    }
}

/// Runs the command line `argv` (without the program name) as `autotuner` would, with the FMU
/// bundle folder `bundle` (holding `2.0/` and `3.0/`) and the plant-worker program `worker`.
/// Returns what the command printed and its messages.
#[pyfunction]
#[pyo3(signature = (argv, bundle, worker, progress = None))]
fn run(
    py: Python<'_>,
    argv: Vec<String>,
    bundle: PathBuf,
    worker: PathBuf,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, Vec<String>)> {
    let cli = parse(&argv)?;
    if matches!(cli.command, Command::PlantWorker(_)) {
        return Err(PyValueError::new_err(
            "plant-worker serves a tuner from its own process: it cannot run inside Python",
        ));
    }
    let h = host(bundle, worker, progress.is_some());
    let done = execute(py, &h, progress.as_ref(), |h| cli::run(cli, h));
    let messages = std::mem::take(&mut *lock(&h.messages));
    done.map_err(|e| with_messages(py, e, &messages))?;
    let out = std::mem::take(&mut *lock(&h.out));
    Ok((out, messages))
}

/// A closed-loop run of `simulate` (argv as for [`run`], starting with `simulate`; the files of
/// its `--csv`, `--svg` and `--png` are written as the command writes them): the trace's columns (name, little-endian
/// f64 bytes), the metrics as JSON, the gains (kp, ki, kd) and the messages.
#[pyfunction]
fn simulate<'py>(py: Python<'py>, argv: Vec<String>, bundle: PathBuf, worker: PathBuf) -> PyResult<Simulation<'py>> {
    let Command::Simulate(a) = parse(&argv)?.command else {
        return Err(PyValueError::new_err(
            "simulate: the command line must start with `simulate`",
        ));
    };
    let h = host(bundle, worker, false);
    let s = execute(py, &h, None, |h| {
        let s = cli::commands::simulated(&a, h)?;
        cli::commands::write_simulation(&a, &s)?;
        Ok(s)
    })
    .map_err(|e| with_messages(py, e, &lock(&h.messages)))?;
    let metrics = serde_json::to_string(&s.metrics).map_err(|e| TunerError::new_err(format!("JSON: {e}")))?;
    let columns = s
        .trace
        .columns()
        .iter()
        .map(|(name, values)| (name.to_string(), PyBytes::new(py, &f64_bytes(values))))
        .collect();
    let messages = std::mem::take(&mut *lock(&h.messages));
    Ok((columns, metrics, (s.gains.kp, s.gains.ki, s.gains.kd), messages))
}

/// `values` as little-endian f64 bytes (numpy's `<f8`).
fn f64_bytes(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The columns of a CSV table of numbers as the commands print it (a header line, then rows
/// of numbers): (name, little-endian f64 bytes) per column. A cell that is no number is a
/// ValueError naming its line and column.
#[pyfunction]
fn csv_columns<'py>(py: Python<'py>, text: &str) -> PyResult<Columns<'py>> {
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let mut columns: Vec<Vec<u8>> = vec![Vec::new(); names.len()];
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.is_empty()) {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != names.len() {
            return Err(PyValueError::new_err(format!(
                "line {}: {} cells, the header has {}",
                i + 2,
                cells.len(),
                names.len()
            )));
        }
        for (j, cell) in cells.iter().enumerate() {
            let v: f64 = cell.parse().map_err(|_| {
                PyValueError::new_err(format!("line {}, column {}: '{cell}' is no number", i + 2, names[j]))
            })?;
            columns[j].extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(names
        .iter()
        .zip(columns)
        .map(|(n, c)| (n.to_string(), PyBytes::new(py, &c)))
        .collect())
}

/// The options of subcommand `command` as (long name, kind, help, default): kind `flag` (takes
/// no value), `value` (one value) or `multiple` (repeatable); default as the command line
/// shows it, or None. Hidden options are left out.
#[pyfunction]
fn arguments(command: &str) -> PyResult<Vec<OptionSpec>> {
    let cli = Cli::command();
    let sub = cli
        .get_subcommands()
        .find(|c| c.get_name() == command && !c.is_hide_set())
        .ok_or_else(|| PyValueError::new_err(format!("no command '{command}'")))?;
    Ok(sub
        .get_arguments()
        .filter(|a| !a.is_hide_set())
        .filter_map(|a| {
            let kind = match a.get_action() {
                ArgAction::SetTrue | ArgAction::SetFalse => "flag",
                ArgAction::Append => "multiple",
                ArgAction::Set => "value",
                _ => return None,
            };
            let help = a
                .get_long_help()
                .or(a.get_help())
                .map(|h| h.to_string())
                .unwrap_or_default();
            let default = match a.get_default_values() {
                [] => None,
                values => Some(values.iter().map(|v| v.to_string_lossy()).collect::<Vec<_>>().join(",")),
            };
            a.get_long().map(|l| (l.to_string(), kind.to_string(), help, default))
        })
        .collect())
}

/// The native module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("TunerError", m.py().get_type::<TunerError>())?;
    m.add("FmuError", m.py().get_type::<FmuError>())?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(csv_columns, m)?)?;
    m.add_function(wrap_pyfunction!(arguments, m)?)?;
    Ok(())
}
