//! The instance behind an `fmi2Component` / `fmi3Instance`: the model value plus the layer's
//! own state (FMI state, time, logging), the logging sink, and the one dispatcher
//! ([`call`]) every entry point goes through: NULL check, API check, state-machine check,
//! `catch_unwind`, and the transition to the error state on failure (FMI 2.0 Error, FMI 3.0
//! Terminated). The decisions behind the checks are in `CONFORMANCE.md`.

use std::ffi::{c_void, CStr, CString};
use std::fmt;
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::lookup::Lookup;
use crate::model::{Causality, Model, Value, VarType, Variable};
use crate::serialize::{StateError, StateReader, StateWriter};
use crate::state::{Rule, State, StateSet};
use crate::sys::{fmi2, fmi3};
use crate::token::fnv1a_128;
use crate::xml::{instantiation_token, FmiVersion};

/// Log categories (name, description), in bit order. Every message, the Discard/Error
/// messages included, is emitted only when its category is enabled: all are by
/// `loggingOn = true` at instantiation, none by `loggingOn = false` (FMI 3.0 2.3.1: "If
/// `loggingOn = fmi3False`, then any logging is disabled and the logMessage callback function
/// must not be called by the FMU"; FMI 2.0 2.1.5: "`logger` should only be called for log
/// categories that were enabled"); `fmi*SetDebugLogging` switches them.
pub const LOG_CATEGORIES: [(&str, &str); 6] = [
    ("logEvents", "State transitions of the FMI state machine"),
    ("logStatusDiscard", "Calls that returned Discard"),
    ("logStatusError", "Calls that returned Error"),
    ("logStatusFatal", "Calls that returned Fatal"),
    ("logCalls", "Every FMI call with its arguments"),
    (
        "logModel",
        "What the model reports once during a step (status OK), e.g. an impossible landing",
    ),
];
const EVENTS: usize = 0;
const DISCARD: usize = 1;
const ERROR: usize = 2;
// bit 3, logStatusFatal: declared for hosts that name it; the FMU never returns Fatal
const CALLS: usize = 4;
const MODEL: usize = 5;
const ALL_CATEGORIES: u8 = (1 << LOG_CATEGORIES.len()) - 1;

/// The status the layer returns; the numeric values are those of both `fmi2Status` and
/// `fmi3Status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Status {
    /// `fmi2OK` / `fmi3OK`.
    Ok = 0,
    /// `fmi2Discard` / `fmi3Discard`.
    Discard = 2,
    /// `fmi2Error` / `fmi3Error`.
    Error = 3,
    /// `fmi2Fatal` / `fmi3Fatal`.
    Fatal = 4,
}

/// Why a call failed; the message is logged prefixed with the function name.
#[derive(Debug)]
pub enum Failure {
    /// Return Discard, state unchanged.
    Discard(String),
    /// Return Error, instance goes to the Error state.
    Error(String),
}

/// Result of a call body.
pub type Outcome<T = ()> = Result<T, Failure>;

/// Shorthand for an Error failure.
pub fn error(msg: impl Into<String>) -> Failure {
    Failure::Error(msg.into())
}

/// Where log messages go.
pub enum Logger {
    /// No callback (FMI 3.0 allows a NULL logMessage).
    None,
    /// The FMI 2.0 variadic logger. The message text is passed as the format itself, with every
    /// `%` doubled and no variadic argument: a printf-style logger prints the text verbatim,
    /// and a logger that is not variadic (fmpy's ctypes callback) still receives the text.
    Fmi2(
        unsafe extern "C" fn(
            fmi2::fmi2ComponentEnvironment,
            fmi2::fmi2String,
            fmi2::fmi2Status,
            fmi2::fmi2String,
            fmi2::fmi2String,
            ...
        ),
        *mut c_void,
    ),
    /// The FMI 3.0 logMessage callback.
    Fmi3(
        unsafe extern "C" fn(fmi3::fmi3InstanceEnvironment, fmi3::fmi3Status, fmi3::fmi3String, fmi3::fmi3String),
        *mut c_void,
    ),
}

/// A logger plus the instance name it reports.
pub struct Sink {
    logger: Logger,
    name: CString,
}

fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\\0")).unwrap_or_default()
}

impl Sink {
    /// A sink reporting `name`.
    pub fn new(logger: Logger, name: &str) -> Self {
        Sink {
            logger,
            name: c_string(name),
        }
    }

    /// Logs `msg` with status Error under `logStatusError`, if `logging_on` (the instantiate
    /// functions' `loggingOn`: there are no categories yet).
    pub fn log_error_if(&self, logging_on: bool, msg: &str) {
        if logging_on {
            self.emit(Status::Error, ERROR, msg);
        }
    }

    fn emit(&self, status: Status, category: usize, msg: &str) {
        let category = c_string(LOG_CATEGORIES[category].0);
        match self.logger {
            Logger::None => {}
            Logger::Fmi2(f, env) => {
                let format = c_string(&msg.replace('%', "%%"));
                // SAFETY: the importer passed this callback and environment for exactly this
                // use; all strings are NUL-terminated and outlive the call; the format holds
                // no conversion (every `%` is doubled), so no variadic argument is read.
                unsafe {
                    f(
                        env,
                        self.name.as_ptr(),
                        status as fmi2::fmi2Status,
                        category.as_ptr(),
                        format.as_ptr(),
                    )
                }
            }
            Logger::Fmi3(f, env) => {
                let msg = c_string(msg);
                // SAFETY: as above; the FMI 3.0 callback is not variadic and takes the text.
                unsafe { f(env, status as fmi3::fmi3Status, category.as_ptr(), msg.as_ptr()) }
            }
        }
    }
}

/// A saved FMU state (`fmi2FMUstate` / `fmi3FMUState` point to a boxed one).
#[derive(Clone)]
pub struct Snapshot<M> {
    state: State,
    time: f64,
    initialized: bool,
    model: M,
}

/// The tag in the first word of a live instance of model `M`: an FNV-1a hash of the model
/// identifier, so that an instance of another model of this layer (loaded in the same
/// process) is told apart too. Never equal to [`FREED_TAG`].
struct Tag<M>(std::marker::PhantomData<M>);

impl<M: Model> Tag<M> {
    const LIVE: u64 = {
        let id = M::INFO.model_identifier.as_bytes();
        let mut h: u64 = 0xcbf29ce484222325;
        let mut i = 0;
        while i < id.len() {
            h = (h ^ id[i] as u64).wrapping_mul(0x100000001b3);
            i += 1;
        }
        // never 0 and never the freed tag
        (h | 1) & !2
    };
}

/// Written over the tag by freeInstance, before the memory is released.
const FREED_TAG: u64 = u64::from_le_bytes(*b"FREEDFMI") | 2;

/// One FMU instance. `#[repr(C)]` so that `tag` is the first word: the entry points read it
/// through the raw pointer before they form any reference (see `instance_mut`).
#[repr(C)]
pub struct Instance<M: Model> {
    tag: u64,
    version: FmiVersion,
    sink: Sink,
    categories: u8,
    state: State,
    time: f64,
    stop_time: Option<f64>,
    model: M,
    /// Whether the model went through `exit_initialization` since instantiate or reset: only
    /// then do its parameters form a valid model, and its state is what `Model::save` writes.
    initialized: bool,
    state_tag: u128,
    /// The FMU states this instance handed out and that are not freed yet (boxed
    /// [`Snapshot`]s); freeInstance frees them, and only these pointers are ever
    /// dereferenced by the FMU-state functions.
    states: Vec<*mut Snapshot<M>>,
}

const STATE_MAGIC: &[u8; 8] = b"FMISLAVE";
/// 2: the `initialized` flag, and the variable values of a model that is not.
const STATE_FORMAT: u32 = 2;

/// Tolerance when comparing a communication point with the expected one.
#[inline]
fn time_tolerance(expected: f64, h: f64) -> f64 {
    1e-9 * expected.abs().max(h)
}

/// The variable with value reference `vr` and the states it may be set in ([`Lookup`]).
#[inline]
fn find<M: Model>(vr: u32) -> Outcome<(&'static Variable, StateSet)> {
    Lookup::<M>::find(vr).ok_or_else(|| unknown(vr))
}

#[cold]
fn unknown(vr: u32) -> Failure {
    error(format!("unknown value reference {vr}"))
}

#[cold]
fn not_of_type(v: &Variable, ty: &str) -> Failure {
    error(format!("variable {} (vr {}) is not of type {ty}", v.name, v.vr))
}

#[cold]
fn wrong_type(var: &Variable, value: Value) -> Failure {
    error(format!(
        "model returned {value:?} for variable {} of type {}",
        var.name,
        var.ty.name()
    ))
}

/// Fails for every value reference: the model has no variables of type `ty` (clocks,
/// strings, binaries, the integer types other than Int32 / enumerations, Float32).
pub fn reject_type<M: Model>(vrs: &[u32], ty: &str) -> Outcome {
    match vrs.first() {
        Some(&vr) => Err(not_of_type(find::<M>(vr)?.0, ty)),
        None => Ok(()),
    }
}

/// How one C value type maps onto the variable types (e.g. `fmi2GetInteger` serves Int32 and
/// enumerations, `fmi3GetInt64` only enumerations).
pub trait Access {
    /// The C element type.
    type C: Copy;
    /// Type name used in messages.
    const TYPE: &'static str;
    /// Whether variables of type `ty` are accessed through this C type.
    fn accepts(ty: VarType) -> bool;
    /// Converts a model value (already known to fit an accepted type).
    fn to_c(v: Value) -> Option<Self::C>;
    /// Converts a C value for a variable of (accepted) type `ty`.
    fn from_c(c: Self::C, ty: VarType) -> Result<Value, String>;
}

/// `fmi2Real` / `fmi3Float64`.
pub struct Float64;
impl Access for Float64 {
    type C = f64;
    const TYPE: &'static str = "Float64";
    #[inline]
    fn accepts(ty: VarType) -> bool {
        ty == VarType::Float64
    }
    #[inline]
    fn to_c(v: Value) -> Option<f64> {
        match v {
            Value::Float64(x) => Some(x),
            _ => None,
        }
    }
    #[inline]
    fn from_c(c: f64, _: VarType) -> Result<Value, String> {
        Ok(Value::Float64(c))
    }
}

/// `fmi2Integer`: Int32 and enumeration variables.
pub struct Fmi2Integer;
impl Access for Fmi2Integer {
    type C = fmi2::fmi2Integer;
    const TYPE: &'static str = "Integer";
    #[inline]
    fn accepts(ty: VarType) -> bool {
        matches!(ty, VarType::Int32 | VarType::Enumeration(_))
    }
    #[inline]
    fn to_c(v: Value) -> Option<i32> {
        match v {
            Value::Int32(i) | Value::Enumeration(i) => Some(i),
            _ => None,
        }
    }
    #[inline]
    fn from_c(c: i32, ty: VarType) -> Result<Value, String> {
        Ok(match ty {
            VarType::Enumeration(_) => Value::Enumeration(c),
            _ => Value::Int32(c),
        })
    }
}

/// `fmi2Boolean` (an `int`).
pub struct Fmi2Boolean;
impl Access for Fmi2Boolean {
    type C = fmi2::fmi2Boolean;
    const TYPE: &'static str = "Boolean";
    #[inline]
    fn accepts(ty: VarType) -> bool {
        ty == VarType::Boolean
    }
    #[inline]
    fn to_c(v: Value) -> Option<i32> {
        match v {
            Value::Boolean(b) => Some(i32::from(b)),
            _ => None,
        }
    }
    #[inline]
    fn from_c(c: i32, _: VarType) -> Result<Value, String> {
        Ok(Value::Boolean(c != 0))
    }
}

/// `fmi3Int32`: Int32 variables only.
pub struct Fmi3Int32;
impl Access for Fmi3Int32 {
    type C = i32;
    const TYPE: &'static str = "Int32";
    #[inline]
    fn accepts(ty: VarType) -> bool {
        ty == VarType::Int32
    }
    #[inline]
    fn to_c(v: Value) -> Option<i32> {
        match v {
            Value::Int32(i) => Some(i),
            _ => None,
        }
    }
    #[inline]
    fn from_c(c: i32, _: VarType) -> Result<Value, String> {
        Ok(Value::Int32(c))
    }
}

/// `fmi3Int64`: enumeration variables only (FMI 3.0 accesses enumerations as Int64).
pub struct Fmi3Int64;
impl Access for Fmi3Int64 {
    type C = i64;
    const TYPE: &'static str = "Int64";
    #[inline]
    fn accepts(ty: VarType) -> bool {
        matches!(ty, VarType::Enumeration(_))
    }
    #[inline]
    fn to_c(v: Value) -> Option<i64> {
        match v {
            Value::Enumeration(i) => Some(i64::from(i)),
            _ => None,
        }
    }
    #[inline]
    fn from_c(c: i64, _: VarType) -> Result<Value, String> {
        i32::try_from(c)
            .map(Value::Enumeration)
            .map_err(|_| format!("value {c} is not an item of the enumeration"))
    }
}

/// `fmi3Boolean` (a C `bool`), read and written as its byte: a host that passes a byte other
/// than 0 or 1 (a `bool` typed as `unsigned char`, as some hosts do) reads as true instead of
/// being undefined behaviour.
pub struct Fmi3Boolean;
impl Access for Fmi3Boolean {
    type C = u8;
    const TYPE: &'static str = "Boolean";
    #[inline]
    fn accepts(ty: VarType) -> bool {
        ty == VarType::Boolean
    }
    #[inline]
    fn to_c(v: Value) -> Option<u8> {
        match v {
            Value::Boolean(b) => Some(u8::from(b)),
            _ => None,
        }
    }
    #[inline]
    fn from_c(c: u8, _: VarType) -> Result<Value, String> {
        Ok(Value::Boolean(c != 0))
    }
}

/// Checks a value before it is stored. A non-finite number, or an enumeration value that is no
/// item, is an illegal argument: Error. A violation of a declared `min`/`max` is Discard
/// (nothing is stored, the instance stays as it was): FMI 3.0 (status codes, fmi3Discard) names "handling of
/// min/max violation" as the example for fmi3Discard, and FMI 2.0 (TypeDefinitions, min/max) says "On a fixed or
/// tunable parameter fmi2Status = fmi2Discard is returned" and for an input "the FMU
/// decides"; we answer Discard for both.
#[inline]
fn check_value(var: &Variable, value: Value) -> Outcome {
    let x = match value {
        Value::Float64(x) => x,
        Value::Int32(i) | Value::Enumeration(i) => f64::from(i),
        Value::Boolean(_) => return Ok(()),
    };
    // What the checks below accept, in three comparisons: finite, within min/max, and an item
    // of its enumeration (whose `bounds` lie within 1..=n unless min/max say otherwise, so the
    // item test is made separately).
    let (min, max) = var.bounds();
    let in_bounds = x.is_finite() && min.is_none_or(|lo| x >= lo) && max.is_none_or(|hi| x <= hi);
    let item = match var.ty {
        VarType::Enumeration(e) => x >= 1.0 && x <= e.items.len() as f64,
        _ => true,
    };
    if in_bounds && item {
        Ok(())
    } else {
        refuse_value(var, value)
    }
}

/// The failure `check_value` answers for a value it does not accept (Ok if there is none).
#[cold]
fn refuse_value(var: &Variable, value: Value) -> Outcome {
    let x = match value {
        Value::Float64(x) => x,
        Value::Int32(i) | Value::Enumeration(i) => f64::from(i),
        Value::Boolean(_) => return Ok(()),
    };
    let id = || format!("variable {} (vr {})", var.name, var.vr);
    if !x.is_finite() {
        return Err(error(format!("{}: value {x} is not finite", id())));
    }
    if let VarType::Enumeration(e) = var.ty {
        if x < 1.0 || x > e.items.len() as f64 {
            return Err(error(format!(
                "{}: value {x} is not an item of the enumeration {} (1..={})",
                id(),
                e.name,
                e.items.len()
            )));
        }
    }
    let (min, max) = var.bounds();
    if min.is_some_and(|lo| x < lo) || max.is_some_and(|hi| x > hi) {
        return Err(Failure::Discard(format!(
            "{}: value {x} is outside the range [{}, {}]",
            id(),
            min.unwrap_or(f64::NEG_INFINITY),
            max.unwrap_or(f64::INFINITY)
        )));
    }
    Ok(())
}

impl<M: Model> Instance<M> {
    /// Builds an instance after checking name, table and token; on failure logs through
    /// `sink` and returns `None`.
    pub fn create(
        version: FmiVersion,
        sink: Sink,
        name: Option<&CStr>,
        token: Option<&CStr>,
        logging_on: bool,
        precondition: Result<(), String>,
    ) -> Option<Box<Self>> {
        let prefix = match version {
            FmiVersion::V2 => "fmi2Instantiate",
            FmiVersion::V3 => "fmi3InstantiateCoSimulation",
        };
        let name = name.map(CStr::to_string_lossy).unwrap_or_default();
        if name.trim().is_empty() {
            sink.log_error_if(logging_on, &format!("{prefix}: missing or empty instance name"));
            return None;
        }
        let sink = Sink {
            name: c_string(&name),
            ..sink
        };
        let fail = |msg: String| {
            sink.log_error_if(logging_on, &format!("{prefix}: {msg}"));
            None
        };
        if let Err(msg) = precondition {
            return fail(msg);
        }
        if let Err(msg) = crate::model::check_table::<M>() {
            return fail(format!("invalid variable table: {msg}"));
        }
        let expected = instantiation_token::<M>(version);
        let received = token.map(CStr::to_string_lossy).unwrap_or_default();
        if received != expected {
            return fail(format!(
                "wrong {}: expected {expected}, received {received}",
                match version {
                    FmiVersion::V2 => "GUID",
                    FmiVersion::V3 => "instantiationToken",
                }
            ));
        }
        Some(Box::new(Instance {
            tag: Tag::<M>::LIVE,
            version,
            sink,
            categories: if logging_on { ALL_CATEGORIES } else { 0 },
            state: State::Instantiated,
            time: M::INFO.default_experiment.start_time,
            stop_time: None,
            model: M::default(),
            initialized: false,
            state_tag: fnv1a_128(instantiation_token::<M>(FmiVersion::V3).as_bytes()),
            states: Vec::new(),
        }))
    }

    #[inline]
    fn enabled(&self, category: usize) -> bool {
        self.categories & (1 << category) != 0
    }

    /// The state a call that returns Error leaves the instance in: FMI 2.0's Error state;
    /// in FMI 3.0 Terminated (FMI 3.0 2.3.1: "If any function called in super state FMU
    /// State Settable returns fmi3Error, the FMU enters state Terminated").
    fn error_state(&self) -> State {
        match self.version {
            FmiVersion::V2 => State::Error,
            FmiVersion::V3 => State::Terminated,
        }
    }

    fn log_if(&self, category: usize, msg: impl FnOnce() -> String) {
        if self.enabled(category) {
            self.sink.emit(Status::Ok, category, &msg());
        }
    }

    /// Moves to `state`, logging the transition under `logEvents`.
    pub fn enter(&mut self, state: State) {
        if state != self.state {
            self.log_if(EVENTS, || format!("{} -> {state}", self.state));
            self.state = state;
        }
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The current time (the expected next communication point in step mode).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The experiment (setupExperiment / enterInitializationMode): the start time, and the
    /// stop time if the host defined one (FMI 2.0 2.1.6, FMI 3.0 2.3.2: past it "the FMU has
    /// to return" Error, see [`Instance::do_step`]).
    pub fn set_experiment(&mut self, start: f64, stop: Option<f64>) -> Outcome {
        if !start.is_finite() {
            return Err(error(format!("startTime {start} is not finite")));
        }
        if let Some(stop) = stop {
            if !(stop.is_finite() && stop >= start) {
                return Err(error(format!(
                    "stopTime {stop} must be finite and not before startTime {start}"
                )));
            }
        }
        self.time = start;
        self.stop_time = stop;
        Ok(())
    }

    /// fmi*SetDebugLogging. Unknown names are an error (and change nothing). With
    /// `nCategories = 0` `on` applies to every category, in both versions. With categories:
    /// - FMI 3.0 switches only the named ones (2.3.1: "debug logging is enabled for the log
    ///   categories specified in categories ... disabled for the log categories specified"),
    ///   as the Reference FMUs do;
    /// - FMI 2.0 enables exactly the named ones when on ("If loggingOn=fmi2True and
    ///   nCategories > 0, then only debug messages according to the categories argument shall
    ///   be output"), and off disables all ("otherwise it is switched off").
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&CStr]) -> Outcome {
        let mut bits = 0u8;
        for c in categories {
            let name = c.to_string_lossy();
            let i = LOG_CATEGORIES
                .iter()
                .position(|(n, _)| *n == name)
                .ok_or_else(|| error(format!("unknown log category \"{name}\"")))?;
            bits |= 1 << i;
        }
        if categories.is_empty() {
            bits = ALL_CATEGORIES;
        }
        self.categories = match (self.version, on) {
            (FmiVersion::V3, true) => self.categories | bits,
            (FmiVersion::V3, false) => self.categories & !bits,
            (FmiVersion::V2, true) => bits,
            (FmiVersion::V2, false) => 0,
        };
        Ok(())
    }

    /// Reset: start values, Instantiated, no stop time.
    pub fn reset(&mut self) {
        self.model = M::default();
        self.initialized = false;
        self.time = M::INFO.default_experiment.start_time;
        self.stop_time = None;
        self.enter(State::Instantiated);
    }

    /// exitInitializationMode: lets the model compute calculated values, then step mode.
    pub fn exit_initialization(&mut self) -> Outcome {
        self.model.exit_initialization(self.time).map_err(error)?;
        self.initialized = true;
        self.enter(State::StepMode);
        Ok(())
    }

    /// Reads variables. In initialization mode the model's calculated values are computed
    /// on a scratch copy, so initial unknowns are right before exitInitializationMode. In
    /// Instantiated (FMI 3.0 only) the same is tried, and when the parameters do not (yet)
    /// make a valid model the stored values are returned: start values are always readable.
    #[inline]
    pub fn get<A: Access>(&self, vrs: &[u32], out: &mut [A::C]) -> Outcome {
        let scratch;
        let model = match self.state {
            State::InitializationMode | State::Instantiated if !vrs.is_empty() => {
                let mut m = self.model.clone();
                match m.exit_initialization(self.time) {
                    Ok(()) => {
                        scratch = m;
                        &scratch
                    }
                    Err(_) if self.state == State::Instantiated => &self.model,
                    Err(e) => return Err(error(e)),
                }
            }
            _ => &self.model,
        };
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let (var, _) = find::<M>(vr)?;
            if !A::accepts(var.ty) {
                return Err(not_of_type(var, A::TYPE));
            }
            let value = if var.causality == Causality::Independent {
                Value::Float64(self.time)
            } else {
                model.get(vr)
            };
            *slot = A::to_c(value)
                .filter(|_| value.fits(var.ty))
                .ok_or_else(|| wrong_type(var, value))?;
        }
        Ok(())
    }

    /// Writes variables after checking every one of them (all or nothing).
    #[inline]
    pub fn set<A: Access>(&mut self, vrs: &[u32], values: &[A::C]) -> Outcome {
        // Two passes instead of a staging buffer, so that the per-step path does not
        // allocate: check every value, then store them all (the second pass cannot fail).
        for (&vr, &c) in vrs.iter().zip(values) {
            let (var, settable) = find::<M>(vr)?;
            if !A::accepts(var.ty) {
                return Err(not_of_type(var, A::TYPE));
            }
            if !settable.contains(self.state) {
                // The reason, from the rule the table was made of.
                crate::state::may_set(var, self.state).map_err(error)?;
            }
            let value = A::from_c(c, var.ty).map_err(|m| error(format!("variable {} (vr {vr}): {m}", var.name)))?;
            check_value(var, value)?;
        }
        for (&vr, &c) in vrs.iter().zip(values) {
            let (var, _) = find::<M>(vr)?;
            let value = A::from_c(c, var.ty).map_err(error)?;
            self.model.set(vr, value);
        }
        Ok(())
    }

    /// doStep: checks the communication point and step size, steps, advances time.
    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome {
        if !t.is_finite() {
            return Err(error(format!("currentCommunicationPoint {t} is not finite")));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(error(format!("communicationStepSize {h} must be finite and > 0")));
        }
        if !(t + h).is_finite() {
            return Err(error(format!("the step from {t} by {h} ends past the largest time")));
        }
        if (t - self.time).abs() > time_tolerance(self.time, h) {
            return Err(error(format!(
                "currentCommunicationPoint {t} is not the expected {} (end of the last step)",
                self.time
            )));
        }
        if let Some(stop) = self.stop_time {
            if t + h > stop + time_tolerance(stop, h) {
                return Err(error(format!(
                    "the step from {t} to {} would end after stopTime {stop} (stopTimeDefined)",
                    t + h
                )));
            }
        }
        self.model.do_step(t, h).map_err(error)?;
        self.time = t + h;
        while let Some(msg) = self.model.take_message() {
            self.log_if(MODEL, || msg);
        }
        Ok(())
    }

    /// A copy of the model and the layer state.
    pub fn snapshot(&self) -> Snapshot<M> {
        Snapshot {
            state: self.state,
            time: self.time,
            initialized: self.initialized,
            model: self.model.clone(),
        }
    }

    /// Boxes `snap` as a new FMU state owned by this instance (freed by freeFMUState or at
    /// the latest by freeInstance).
    pub fn new_fmu_state(&mut self, snap: Snapshot<M>) -> *mut c_void {
        let p = Box::into_raw(Box::new(snap));
        self.states.push(p);
        p.cast()
    }

    /// `p` as one of this instance's live FMU states. Only pointers found in the list are
    /// ever dereferenced, so a state freed before, a state of another instance, or garbage is
    /// refused without being touched.
    pub fn checked_fmu_state(&self, p: *mut c_void) -> Outcome<*mut Snapshot<M>> {
        if p.is_null() {
            return Err(error("FMUstate is NULL"));
        }
        let p = p.cast::<Snapshot<M>>();
        if self.states.contains(&p) {
            Ok(p)
        } else {
            Err(error(format!(
                "FMUstate {p:?} was not created by this instance, or was already freed"
            )))
        }
    }

    /// Frees one of this instance's FMU states (NULL is ignored).
    pub fn free_fmu_state(&mut self, p: *mut c_void) -> Outcome {
        if p.is_null() {
            return Ok(());
        }
        let p = self.checked_fmu_state(p)?;
        self.states.retain(|&q| q != p);
        // SAFETY: `p` was in `states`, so it came from `Box::into_raw` in `new_fmu_state` and
        // is not freed; it is out of the list now, so it is freed exactly once.
        drop(unsafe { Box::from_raw(p) });
        Ok(())
    }

    /// Restores a snapshot (also the way out of the Error state).
    pub fn restore(&mut self, s: &Snapshot<M>) {
        self.model = s.model.clone();
        self.time = s.time;
        self.initialized = s.initialized;
        self.enter(s.state);
    }

    /// Serializes a snapshot: magic, format, model tag, state, time, whether the model is
    /// initialized, model bytes. An initialized model writes itself ([`Model::save`]); one that
    /// is not (saved before exitInitializationMode, or after it failed) is only its start values
    /// and what the host set, so the values of the variables settable in Instantiated are
    /// written instead: the model's own `load` may rightly refuse parameters that do not make
    /// a model yet, and they must come back as they were.
    pub fn serialize(&self, s: &Snapshot<M>) -> Vec<u8> {
        let mut model = StateWriter::new();
        if s.initialized {
            s.model.save(&mut model);
        } else {
            for var in settable_before_initialization::<M>() {
                match s.model.get(var.vr) {
                    Value::Float64(x) => model.f64(x),
                    Value::Int32(n) | Value::Enumeration(n) => model.i32(n),
                    Value::Boolean(b) => model.bool(b),
                }
            }
        }
        let model = model.into_bytes();
        let mut w = StateWriter::new();
        w.bytes(STATE_MAGIC);
        w.u32(STATE_FORMAT);
        w.u64((self.state_tag >> 64) as u64);
        w.u64(self.state_tag as u64);
        w.u32(u32::from(s.state as u8));
        w.f64(s.time);
        w.bool(s.initialized);
        w.u64(model.len() as u64);
        w.bytes(&model);
        w.into_bytes()
    }

    /// Parses bytes written by [`Instance::serialize`]; every field is validated, and so is
    /// every variable of the model they make: each value must be one a set could have stored
    /// (finite, in range; see `check_value`), whatever the bytes said.
    pub fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot<M>, StateError> {
        let bad = |m: &str| StateError(format!("serialized state: {m}"));
        let mut r = StateReader::new(bytes);
        if r.take(STATE_MAGIC.len())? != STATE_MAGIC {
            return Err(bad("not an fmi-slave state (bad magic)"));
        }
        if r.u32()? != STATE_FORMAT {
            return Err(bad("unsupported format version"));
        }
        let tag = (u128::from(r.u64()?) << 64) | u128::from(r.u64()?);
        if tag != self.state_tag {
            return Err(bad("saved by a different model or model version"));
        }
        let state = u8::try_from(r.u32()?)
            .ok()
            .and_then(State::from_saved)
            .ok_or_else(|| bad("invalid FMI state"))?;
        let time = r.f64()?;
        let initialized = r.bool()?;
        // Step mode follows a successful initialization, the states before it precede one.
        let consistent = match state {
            State::Instantiated | State::InitializationMode => !initialized,
            State::StepMode => initialized,
            _ => true,
        };
        if !consistent {
            return Err(bad("the FMI state and the model's initialization disagree"));
        }
        let len = r.u64()?;
        if usize::try_from(len).ok() != Some(r.remaining()) {
            return Err(bad("model data length does not match"));
        }
        let model_bytes = r.take(r.remaining())?;
        let mut mr = StateReader::new(model_bytes);
        let checked = |var: &Variable, value: Value| match check_value(var, value) {
            Ok(()) if value.fits(var.ty) => Ok(value),
            Ok(()) => Err(bad(&format!(
                "variable {} (vr {}): {value:?} is not a {}",
                var.name,
                var.vr,
                var.ty.name()
            ))),
            Err(Failure::Discard(m) | Failure::Error(m)) => Err(bad(&m)),
        };
        let model = if initialized {
            let model = M::load(&mut mr)?;
            for var in M::VARIABLES.iter().filter(|v| v.causality != Causality::Independent) {
                checked(var, model.get(var.vr))?;
            }
            model
        } else {
            let mut model = M::default();
            for var in settable_before_initialization::<M>() {
                let value = match var.ty {
                    VarType::Float64 => Value::Float64(mr.f64()?),
                    VarType::Int32 => Value::Int32(mr.i32()?),
                    VarType::Enumeration(_) => Value::Enumeration(mr.i32()?),
                    VarType::Boolean => Value::Boolean(mr.bool()?),
                };
                model.set(var.vr, checked(var, value)?);
            }
            model
        };
        mr.finish()?;
        Ok(Snapshot {
            state,
            time,
            initialized,
            model,
        })
    }
}

/// The variables that make an uninitialized model (see [`Instance::serialize`]): those the
/// host may set in Instantiated, in table order.
fn settable_before_initialization<M: Model>() -> impl Iterator<Item = &'static Variable> {
    M::VARIABLES
        .iter()
        .filter(|v| crate::state::may_set(v, State::Instantiated).is_ok())
}

/// Everything [`call`] needs to know about the entry point.
pub struct Entry<'a> {
    /// The function's state-machine rule.
    pub rule: &'a Rule,
    /// Its arguments, formatted only when `logCalls` is on.
    pub args: fmt::Arguments<'a>,
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic payload".into())
}

/// The instance behind `ptr`, if `ptr` looks like a live instance of model `M`: not NULL,
/// aligned, and its first word is `M`'s live tag. Nothing else is read before the tag
/// matched, so a foreign pointer (another model, a different kind of object, a stale FMU
/// state passed as an instance) is refused without touching anything but its first word.
///
/// Limits, unavoidable for a C library: reading the first word of a pointer that is not ours
/// at all, or of an instance already freed, is itself undefined behaviour (valgrind reports
/// it as an invalid read; the tag only turns a likely corruption into an Error answer). After
/// freeInstance the tag is overwritten before the memory is released, so a use after free is
/// caught as long as the allocator has not handed the memory to a new instance; if it has, the
/// pointer *is* that new instance. A process-wide registry of live instances would close
/// that gap only for the first case and costs a global lock on every call, so the layer keeps
/// no global state and uses the tag.
///
/// # Safety
/// `ptr` is NULL or points to at least one readable, aligned `u64` (true for every pointer the
/// host got from our instantiate functions and has not freed).
unsafe fn instance_mut<'a, M: Model>(ptr: *mut c_void) -> Option<&'a mut Instance<M>> {
    if ptr.is_null() || !ptr.cast::<Instance<M>>().is_aligned() {
        return None;
    }
    // SAFETY: non-NULL and aligned; readable by the caller's contract. `tag` is the first
    // field of the `#[repr(C)]` struct, so this reads exactly the tag of a real instance.
    let tag = unsafe { ptr.cast::<u64>().read_volatile() };
    if tag != Tag::<M>::LIVE {
        return None;
    }
    // SAFETY: the tag says this is a live `Instance<M>` created by `Box::into_raw` in
    // [`instantiate_guarded`]; the host uses it from one thread at a time (FMI rule), so no
    // other reference to it is alive during this call.
    Some(unsafe { &mut *ptr.cast::<Instance<M>>() })
}

/// The dispatcher: checks the instance pointer (see `instance_mut`), the API, the state
/// machine, runs `body` inside `catch_unwind`, logs failures and moves to the error state.
/// A pointer that is not a live instance of `M` gives Error with nothing logged (there is no
/// trustworthy logger to report through).
///
/// A panic in the body is caught and answered with Error (logged under `logStatusError`),
/// not Fatal: it is confined to this instance (its model value is replaced by reset or
/// set-FMU-state, the only ways on from the error state), while Fatal would forbid the host
/// every further call to every instance (FMI 3.0, fmi3Fatal: "The importer must not call any
/// other function for any instance of the FMU").
///
/// # Safety
/// `ptr` is NULL, an instance created by this library's instantiate function for the same
/// model type `M`, not freed, and not used concurrently by another thread — or, as a
/// misuse the tag catches, some other pointer to at least one readable `u64`.
#[inline]
pub unsafe fn call<M: Model>(
    ptr: *mut c_void,
    entry: Entry<'_>,
    body: impl FnOnce(&mut Instance<M>) -> Outcome,
) -> Status {
    // SAFETY: forwarded contract.
    let Some(inst) = (unsafe { instance_mut::<M>(ptr) }) else {
        return Status::Error;
    };
    let rule = entry.rule;
    // Only a failure is moved out of the unwinding frame, and the closure returns a bool: an
    // `Outcome` returned (or assigned) through `catch_unwind` is copied at its whole width,
    // most of it not written on success, and that read stalled on the stores of the previous
    // call (the largest single cost of a call that does little, measured with perf).
    let mut failure = None;
    let caught = catch_unwind(AssertUnwindSafe(|| {
        if inst.enabled(CALLS) {
            inst.log_call(rule, entry.args);
        }
        let outcome = if inst.version != rule.version {
            Err(wrong_api(inst.version))
        } else if !rule.allowed.contains(inst.state) {
            Err(illegal_sequence(inst.state))
        } else {
            body(inst)
        };
        match outcome {
            Ok(()) => true,
            Err(f) => {
                failure = Some(f);
                false
            }
        }
    }));
    match caught {
        Ok(true) => Status::Ok,
        caught => inst.fail(rule, caught.map(|_| failure.map_or(Ok(()), Err))),
    }
}

#[cold]
fn wrong_api(version: FmiVersion) -> Failure {
    error(format!("instance was created through the FMI {} API", version.as_str()))
}

#[cold]
fn illegal_sequence(state: State) -> Failure {
    error(format!("illegal call sequence in state {state}"))
}

impl<M: Model> Instance<M> {
    /// Logs a call under `logCalls` (out of line: the per-step path only tests the bit).
    #[cold]
    #[inline(never)]
    fn log_call(&self, rule: &Rule, args: fmt::Arguments<'_>) {
        self.log_if(CALLS, || format!("{}({})", rule.name, args));
    }

    /// The end of a call of [`call`] that did not succeed: its status, the move to the error
    /// state on Error, and the log message under the status's category.
    #[cold]
    #[inline(never)]
    fn fail(&mut self, rule: &Rule, result: std::thread::Result<Outcome>) -> Status {
        let (status, category, msg) = match result {
            Ok(Ok(())) => return Status::Ok,
            Ok(Err(Failure::Discard(msg))) => (Status::Discard, DISCARD, msg),
            Ok(Err(Failure::Error(msg))) => (Status::Error, ERROR, msg),
            Err(payload) => (
                Status::Error,
                ERROR,
                format!("panic: {}", panic_message(payload.as_ref())),
            ),
        };
        if status == Status::Error && self.state != State::Fatal {
            let to = self.error_state();
            self.enter(to);
        }
        if self.enabled(category) {
            // The logger itself must not unwind into the host either.
            let _ = catch_unwind(AssertUnwindSafe(|| {
                self.sink.emit(status, category, &format!("{}: {msg}", rule.name))
            }));
        }
        status
    }
}

/// freeInstance: frees the FMU states the instance still holds, clears the tag and drops the
/// instance. NULL, and a pointer that is not a live instance of `M` (see `instance_mut`),
/// are ignored. A panic while dropping is swallowed.
///
/// # Safety
/// As for [`call`]; `ptr` must not be used afterwards.
pub unsafe fn free<M: Model>(ptr: *mut c_void) {
    // SAFETY: forwarded contract.
    let Some(inst) = (unsafe { instance_mut::<M>(ptr) }) else {
        return;
    };
    inst.tag = FREED_TAG;
    // SAFETY: the tag said `ptr` came from `Box::into_raw` of an `Instance<M>`, and the caller
    // relinquishes it now; `inst` is not used after this.
    let inst = unsafe { Box::from_raw(ptr.cast::<Instance<M>>()) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(inst)));
}

impl<M: Model> Drop for Instance<M> {
    /// Frees the FMU states still held: freeInstance "frees all the allocated memory ...
    /// that have been allocated by the functions of the FMU interface" (FMI 2.0 2.1.5).
    fn drop(&mut self) {
        for p in self.states.drain(..) {
            // SAFETY: every pointer in `states` came from `Box::into_raw` in
            // [`Instance::new_fmu_state`] and was removed from the list when freed.
            drop(unsafe { Box::from_raw(p) });
        }
    }
}

/// Runs an instantiate body under `catch_unwind`; a panic gives NULL.
pub fn instantiate_guarded<M: Model>(f: impl FnOnce() -> Option<Box<Instance<M>>>) -> *mut c_void {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Some(inst)) => Box::into_raw(inst).cast(),
        _ => std::ptr::null_mut(),
    }
}
