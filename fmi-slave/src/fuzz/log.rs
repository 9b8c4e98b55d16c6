//! The log messages of a fuzz run's instances, from both versions' callbacks.
//!
//! FMI 3.0 hands the instance environment to `logMessage`: the messages go straight into the
//! run's [`Log`]. FMI 2.0's logger is variadic, which stable Rust cannot define, so the
//! instances get fmi-sys's C handler, which formats the message and passes it to the process's
//! [`log`] logger without the environment; the fuzzer installs [`Capture`] as that logger. So
//! that its messages belong to one run, FMI 2.0 runs in one process take turns
//! ([`fmi2_turn`]).

use std::cell::RefCell;
use std::ffi::{c_char, c_void, CStr};
use std::sync::{Mutex, MutexGuard, OnceLock, PoisonError};

use crate::sys::fmi2::{fmi2CallbackFunctions, logger::callback_logger_handler};
use crate::sys::fmi3::fmi3Status;
use crate::xml::FmiVersion;

/// One logged message.
#[derive(Debug, Clone)]
pub(super) struct Message {
    /// The status it reports (FMI 2.0: recovered from the `log` level fmi-sys maps it to).
    pub status: u32,
    /// The category (FMI 3.0; fmi-sys does not pass it on for FMI 2.0).
    pub category: Option<String>,
    /// The text.
    pub text: String,
}

/// The messages of one run, and the callbacks that deliver them. Boxed by [`Log::new`]: the
/// callbacks carry its address.
pub(super) struct Log {
    version: FmiVersion,
    fmi3: RefCell<Vec<Message>>,
    /// FMI 2.0 callbacks with fmi-sys's logger.
    pub fmi2: fmi2CallbackFunctions,
    /// FMI 2.0 callbacks without a logger.
    pub fmi2_silent: fmi2CallbackFunctions,
}

impl Log {
    /// An empty log for a run in `version`. Installs [`Capture`] as the process's logger on
    /// first use.
    pub fn new(version: FmiVersion) -> Box<Self> {
        static INSTALLED: OnceLock<bool> = OnceLock::new();
        let installed = *INSTALLED.get_or_init(|| {
            log::set_max_level(log::LevelFilter::Trace);
            log::set_logger(&Capture).is_ok()
        });
        assert!(
            installed,
            "the fuzzer's FMI 2.0 log capture must be the process's `log` logger, and another one is installed"
        );
        let callbacks = fmi2CallbackFunctions {
            logger: Some(callback_logger_handler),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        };
        Box::new(Log {
            version,
            fmi3: RefCell::new(Vec::new()),
            fmi2: callbacks,
            fmi2_silent: fmi2CallbackFunctions {
                logger: None,
                ..callbacks
            },
        })
    }

    /// The environment pointer for FMI 3.0's `logMessage`.
    pub fn env(&self) -> *mut c_void {
        (self as *const Log).cast_mut().cast()
    }

    /// Moves the messages logged since the last call into `out`.
    pub fn drain(&self, out: &mut Vec<Message>) {
        match self.version {
            FmiVersion::V2 => out.append(&mut fmi2_messages()),
            FmiVersion::V3 => out.append(&mut self.fmi3.borrow_mut()),
        }
    }
}

/// FMI 3.0 `logMessage`: appends to the [`Log`] the environment points to. Never unwinds.
///
/// # Safety
/// `env` is a live [`Log`] used by this thread only; the strings are NULL or NUL-terminated.
pub(super) unsafe extern "C" fn log3(
    env: *mut c_void,
    status: fmi3Status,
    category: *const c_char,
    text: *const c_char,
) {
    // SAFETY: the fuzzer passes its boxed `Log` as the environment and keeps it alive until
    // every instance is freed; strings as the contract says.
    let (log, category, text) = unsafe { (&*env.cast::<Log>(), string(category), string(text)) };
    if let Ok(mut messages) = log.fmi3.try_borrow_mut() {
        messages.push(Message {
            status,
            category: Some(category),
            text,
        });
    }
}

/// A C string as text ("" for NULL).
///
/// # Safety
/// `p` is NULL or NUL-terminated.
unsafe fn string(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: NUL-terminated by the contract.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

static FMI2: Mutex<Vec<Message>> = Mutex::new(Vec::new());

fn fmi2_messages() -> MutexGuard<'static, Vec<Message>> {
    FMI2.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Holds the turn of one FMI 2.0 run (see the module documentation).
pub(super) fn fmi2_turn() -> MutexGuard<'static, ()> {
    static TURN: Mutex<()> = Mutex::new(());
    let turn = TURN.lock().unwrap_or_else(PoisonError::into_inner);
    fmi2_messages().clear();
    turn
}

/// The process's `log` logger while fuzzing: collects what fmi-sys's FMI 2.0 handler forwards.
struct Capture;

impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata<'_>) -> bool {
        true
    }

    fn log(&self, record: &log::Record<'_>) {
        // fmi-sys's levels: OK Info, Warning Warn, Discard Trace, Error and Fatal Error.
        let status = match record.level() {
            log::Level::Warn => 1,
            log::Level::Trace => 2,
            log::Level::Error => 3,
            log::Level::Info | log::Level::Debug => 0,
        };
        fmi2_messages().push(Message {
            status,
            category: None,
            text: record.args().to_string(),
        });
    }

    fn flush(&self) {}
}
