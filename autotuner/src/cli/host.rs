//! What the program running a command provides it: where the output and the messages go, how
//! progress is shown, what stops the work, where the FMUs and the plant-worker program are.
//! The `autotuner` binary runs the commands on a [`Terminal`]; the Python package runs the same
//! commands on a host of its own, so both give the same numbers.

use crate::bundle;
use crate::fmu::isolated::{Isolation, Report};
use crate::fmu::{FmuPaths, FmuSet, LoadError};
use crate::stop::Stop;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// The program around a command. `Sync`: progress ticks come from rayon's threads.
pub trait Host: Sync {
    /// Appends `text` to the command's output (stdout of the binary).
    fn print(&self, text: &str);
    /// One message beside the output: a note, a warning, a file written (stderr of the binary).
    fn tell(&self, line: &str);
    /// A display of `total` `unit` of work under `label`, or None to show nothing (the work is
    /// the same either way).
    fn progress(&self, label: &str, unit: &str, total: u64) -> Option<Box<dyn Progress + '_>>;
    /// The stop a tune obeys (asked for once per command that can stop part-way).
    fn stop(&self) -> Stop;
    /// The folder with the `2.0/` and `3.0/` FMU bundles used when no `--fmu-dir` is given.
    fn bundle(&self, quiet: bool) -> Result<PathBuf, String>;
    /// The program whose hidden `plant-worker` subcommand serves isolated plants.
    fn worker(&self) -> Result<PathBuf, String>;
    /// Where an isolated plant's report of a failed run goes as it happens (a line like
    /// [`Host::tell`]'s, from any thread, also after the command; default: stderr).
    fn report(&self) -> Report {
        Report::default()
    }
    /// The FMUs of `paths`, loaded ([`FmuSet::load_isolated`]); a host that runs many commands
    /// may keep them loaded between commands.
    fn load_fmus(&self, paths: &FmuPaths, isolation: Option<Isolation>) -> Result<FmuSet, LoadError> {
        FmuSet::load_isolated(paths, isolation)
    }
}

/// A progress display.
pub trait Progress: Send + Sync {
    /// `done` units of the total are finished, after `runs` closed-loop runs.
    fn set(&self, done: u64, runs: u64);
    /// The work is over.
    fn finish(&self);
}

/// The `autotuner` binary's host: stdout, stderr, an indicatif bar when stderr is a terminal,
/// Ctrl-C as the stop, the source tree's `target/fmu` and this program as the plant worker.
pub struct Terminal;

impl Host for Terminal {
    fn print(&self, text: &str) {
        let mut out = std::io::stdout().lock();
        // A closed pipe (`autotuner ... | head`) ends the output, not the work.
        let _ = out.write_all(text.as_bytes());
        let _ = out.flush();
    }

    fn tell(&self, line: &str) {
        eprintln!("{line}");
    }

    fn progress(&self, label: &str, unit: &str, total: u64) -> Option<Box<dyn Progress + '_>> {
        if !std::io::stderr().is_terminal() {
            return None;
        }
        let style = ProgressStyle::with_template("{prefix} [{wide_bar}] {pos}/{len} {msg} ({elapsed}, ETA {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
        let bar = ProgressBar::new(total).with_style(style).with_prefix(label.to_string());
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        Some(Box::new(Bar {
            bar,
            unit: unit.to_string(),
        }))
    }

    fn stop(&self) -> Stop {
        let stop = Stop::new();
        stop_on_ctrl_c(&stop);
        stop
    }

    fn bundle(&self, quiet: bool) -> Result<PathBuf, String> {
        bundle::ensure(&bundle::default_workspace(), quiet)
    }

    fn worker(&self) -> Result<PathBuf, String> {
        std::env::current_exe().map_err(|e| format!("cannot find this program to start plant workers from: {e}"))
    }
}

/// The terminal's progress bar.
struct Bar {
    bar: ProgressBar,
    unit: String,
}

impl Progress for Bar {
    fn set(&self, done: u64, runs: u64) {
        self.bar.set_position(done);
        self.bar.set_message(format!("{}, {runs} runs", self.unit));
    }

    fn finish(&self) {
        self.bar.finish();
    }
}

/// Makes the first Ctrl-C request `stop` (the tune keeps the profiles it finished and writes
/// them) and a second one quit at once.
fn stop_on_ctrl_c(stop: &Stop) {
    let stop = stop.clone();
    let installed = ctrlc::set_handler(move || {
        if stop.requested() {
            eprintln!("\nstopped again: quitting now, nothing more written");
            std::process::exit(130);
        }
        eprintln!(
            "\nstopping: the profile in progress is dropped, the finished ones are kept and written \
             (Ctrl-C again to quit at once)"
        );
        stop.request();
    });
    if let Err(e) = installed {
        eprintln!("note: Ctrl-C will end the tune without keeping its finished profiles: {e}");
    }
}
