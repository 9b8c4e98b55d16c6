//! A seeded fuzzer of the exported C API, for any FMU built with [`export_fmu!`](crate::export_fmu),
//! in both FMI versions (feature `fuzz`). A model crate's whole test file is
//!
//! ```ignore
//! //! fmi-slave's C-API fuzzer against this FMU, FMI 2.0 and 3.0.
//! fmi_slave::fuzz_tests!(my_fmu_crate);
//! ```
//!
//! with `fmi-slave = { workspace = true, features = ["fuzz"] }` among its dev-dependencies.
//!
//! Each run calls the FMU's exported functions ([`Exports`]) with random call sequences and
//! arguments drawn from the model's own variable table: its value references and unknown ones,
//! values inside, at and beyond each variable's range, NaN and infinite values, its Int32,
//! enumeration and Boolean variables, its step size; calls in wrong states, NULL arrays with
//! small and huge counts, wrong `nValues`, FMU states of its own, freed, of another instance
//! and made up, serialized states random, truncated, with flipped bits, and with another
//! model's tag; failed instantiations; the functions the FMU does not provide, and the other
//! version's functions on the instance. Windows of 20 to 100 calls alternate between
//! well-formed sequences (legal for the state the run believes the instance is in, so that the
//! model is stepped with valid but unusual parameters) and hostile ones, in mixes. After every
//! call it checks:
//!
//! - the status is OK, Discard or Error (never Fatal, Warning or an unknown value);
//! - an OK status logged no non-OK message, and a non-OK status exactly one, with that
//!   status (FMI 3.0: in that status's category), naming an FMI function, and not reporting a
//!   panic inside the model;
//! - where the arguments alone decide it, the status: NULL arrays with a count, unknown
//!   value references, wrong types, non-finite or out-of-range values, illegal step sizes,
//!   foreign FMU states and garbage bytes refused; the FMU-state functions (legal in every
//!   state) with a live state, and a state this instance serialized, accepted;
//! - every value read with an OK status is finite and within its variable's range, every
//!   Boolean 0 or 1;
//! - an OK set reads back as set, where a get must succeed (step mode; FMI 3.0 also
//!   Instantiated);
//! - freeFMUState sets the pointer to NULL, and getFMUState overwrites a state in place;
//!
//! and at the end of every window it recovers: reset, the status categories, a correct
//! initialisation and a step of the default step size must be OK, and every variable must read
//! back OK. A failure panics with the model, version, seed, call number and the calls before
//! it; a run is a function of its seed.
//!
//! Calls per seed: [`DEFAULT_CALLS`], or the environment variable `FMI_SLAVE_FUZZ_CALLS` (at
//! least [`GUARDED_CALLS`]); three seeds from `FMI_SLAVE_FUZZ_SEED` (default 1) on.

mod call;
mod log;
mod version;

use std::collections::VecDeque;
use std::ffi::{c_char, c_void, CStr, CString};
use std::fmt;
use std::ptr::{null, null_mut};
use std::time::Instant;

use call::{
    draw, Array, Belief, Buffer, Bytes, Call, Callbacks, Categories, Context, Expect, Experiment, Flaw, Instantiation,
    Phase, Rng, Slot, StateRef, Table, Ty, Values, MAX_STATES,
};
use log::{Log, Message};
use version::{Api, Fmi2, Fmi3, Version};

use crate::api::Exports;
use crate::model::{Model, Variable};
use crate::xml::FmiVersion;

/// Calls per seed and version in the test suite.
pub const DEFAULT_CALLS: u64 = 30_000;

/// The fewest calls per seed for which [`run_seeds`] checks that the runs reached every status,
/// steps and restored states (and the fewest [`run`] accepts).
pub const GUARDED_CALLS: u64 = 1000;

/// The fuzzer's tests for a model crate: one per FMI version, against the FMU the crate
/// `$krate` exports (see the [module documentation](crate::fuzz)).
#[macro_export]
macro_rules! fuzz_tests {
    ($krate:ident) => {
        #[test]
        fn fmi2_fuzzed_calls_never_crash_and_always_recover() {
            $crate::fuzz::run::<$krate::__fmi_slave_exports::Fmu>($crate::FmiVersion::V2);
        }

        #[test]
        fn fmi3_fuzzed_calls_never_crash_and_always_recover() {
            $crate::fuzz::run::<$krate::__fmi_slave_exports::Fmu>($crate::FmiVersion::V3);
        }
    };
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// Calls of exported functions.
    pub calls: u64,
    /// Fuzzed calls (one or two C calls each) by status: OK, Discard, Error (an instantiation
    /// counts as OK if it gave an instance).
    pub statuses: [u64; 3],
    /// OK doSteps among them.
    pub steps: u64,
    /// FMU states restored (OK setFMUState).
    pub restored: u64,
    /// Serialized states accepted that were corrupted (flipped bits or a random tail).
    pub corrupted_accepted: u64,
    /// Recoveries (reset, initialisation, a step, every variable read).
    pub recoveries: u64,
    /// Wall time in seconds.
    pub seconds: f64,
    /// The slowest fuzzed call: seconds and the call.
    pub slowest: (f64, String),
}

impl Report {
    fn add(&mut self, other: Report) {
        self.calls += other.calls;
        for (a, b) in self.statuses.iter_mut().zip(other.statuses) {
            *a += b;
        }
        self.steps += other.steps;
        self.restored += other.restored;
        self.corrupted_accepted += other.corrupted_accepted;
        self.recoveries += other.recoveries;
        self.seconds += other.seconds;
        if other.slowest.0 > self.slowest.0 {
            self.slowest = other.slowest;
        }
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [ok, discard, error] = self.statuses;
        write!(
            f,
            "{} calls in {:.2} s: {ok} OK, {discard} Discard, {error} Error; {} steps, {} states restored, \
             {} corrupted states accepted, {} recoveries; slowest call {:.2} ms: {}",
            self.calls,
            self.seconds,
            self.steps,
            self.restored,
            self.corrupted_accepted,
            self.recoveries,
            self.slowest.0 * 1e3,
            self.slowest.1
        )
    }
}

fn env_u64(name: &str) -> Option<u64> {
    let value = std::env::var(name).ok()?;
    Some(
        value
            .parse()
            .unwrap_or_else(|_| panic!("{name}={value} is not a count")),
    )
}

/// Fuzzes the FMU `E` in `version` as the test suite does: [`run_seeds`] with three seeds from
/// `FMI_SLAVE_FUZZ_SEED` (default 1) on, each [`DEFAULT_CALLS`] or `FMI_SLAVE_FUZZ_CALLS`
/// calls. Fewer than [`GUARDED_CALLS`] calls per seed are refused (a panic naming the
/// variable): the coverage check of [`run_seeds`] would not apply, and the test would pass
/// whatever the FMU does.
pub fn run<E: Exports>(version: FmiVersion) -> Report {
    let calls = env_u64("FMI_SLAVE_FUZZ_CALLS").unwrap_or(DEFAULT_CALLS);
    assert!(
        calls >= GUARDED_CALLS,
        "FMI_SLAVE_FUZZ_CALLS={calls}: the suite's fuzz runs need at least {GUARDED_CALLS} calls per seed, \
         below which their coverage check does not apply (call run_seeds for a shorter run)"
    );
    let first = env_u64("FMI_SLAVE_FUZZ_SEED").unwrap_or(1);
    run_seeds::<E>(version, first..first + 3, calls)
}

/// Fuzzes the FMU `E` in `version` (see the [module documentation](self)), `calls` calls for
/// each seed. Prints the report to stderr and returns it; panics on the first failed check,
/// and if runs of at least [`GUARDED_CALLS`] calls per seed missed OK, Discard or Error
/// statuses, successful steps or restored states.
pub fn run_seeds<E: Exports>(version: FmiVersion, seeds: std::ops::Range<u64>, calls: u64) -> Report {
    let mut report = Report::default();
    for seed in seeds.clone() {
        report.add(match version {
            FmiVersion::V2 => {
                let _turn = log::fmi2_turn();
                Runner::<Fmi2>::new::<E::Model>(E::FUNCTIONS, seed).run(calls)
            }
            FmiVersion::V3 => Runner::<Fmi3>::new::<E::Model>(E::FUNCTIONS, seed).run(calls),
        });
    }
    let name = E::Model::INFO.model_name;
    eprintln!("fuzz {name} FMI {}, seeds {seeds:?}: {report}", version.as_str());
    if calls >= GUARDED_CALLS {
        let [ok, discard, error] = report.statuses;
        assert!(
            ok > 0 && discard > 0 && error > 0 && report.steps > 0 && report.restored > 0,
            "fuzz {name}: the runs must reach every status, steps and restored states: {report}"
        );
    }
    report
}

/// A value read back.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Read {
    Float(f64),
    Int(i64),
    Bool(i64),
}

/// What a call did, besides its status.
#[derive(Default)]
struct Outcome {
    /// The status (an instantiation: OK if it gave an instance, Error if NULL).
    status: u32,
    /// Values read with an OK status.
    reads: Vec<(u32, Read)>,
    /// A new FMU state (getFMUState into a NULL slot, deserializeFMUState).
    state: Option<*mut c_void>,
    /// The bytes of a serialized state.
    bytes: Option<Vec<u8>>,
    /// Something wrong seen while calling.
    wrong: Option<String>,
}

impl Outcome {
    fn status(status: u32) -> Self {
        Outcome {
            status,
            ..Outcome::default()
        }
    }
}

const OK: u32 = 0;
const DISCARD: u32 = 2;
const ERROR: u32 = 3;

/// The status categories, on after every recovery.
const STATUS_CATEGORIES: [&CStr; 3] = [c"logStatusDiscard", c"logStatusError", c"logStatusFatal"];

/// Calls kept for the failure message.
const RECENT: usize = 12;

/// One seeded run against one instance (and a sibling, whose state is the foreign one).
struct Runner<V: Version> {
    api: Api,
    table: Table,
    model_name: &'static str,
    log: Box<Log>,
    rng: Rng,
    seed: u64,
    instance: *mut c_void,
    sibling: *mut c_void,
    sibling_state: *mut c_void,
    /// The instance's live FMU states and what the run believed when each was saved.
    states: Vec<(*mut c_void, Belief)>,
    /// FMU state pointers the run freed (never a live one).
    freed: Vec<*mut c_void>,
    /// Serialized states of the instance.
    saved: Vec<(Vec<u8>, Belief)>,
    belief: Belief,
    hostility: f64,
    window: usize,
    instances: u64,
    fuzzed: u64,
    report: Report,
    recent: VecDeque<(Call, u32)>,
    messages: Vec<Message>,
    version: std::marker::PhantomData<V>,
}

impl<V: Version> Runner<V> {
    fn new<M: Model>(functions: crate::api::Functions, seed: u64) -> Self {
        Runner {
            api: Api::new(functions),
            table: Table::new::<M>(V::VERSION),
            model_name: M::INFO.model_name,
            log: Log::new(V::VERSION),
            rng: Rng::new(seed),
            seed,
            instance: null_mut(),
            sibling: null_mut(),
            sibling_state: null_mut(),
            states: Vec::new(),
            freed: Vec::new(),
            saved: Vec::new(),
            belief: Belief {
                phase: Phase::Instantiated,
                t: M::INFO.default_experiment.start_time,
            },
            hostility: 0.0,
            window: 0,
            instances: 0,
            fuzzed: 0,
            report: Report::default(),
            recent: VecDeque::new(),
            messages: Vec::new(),
            version: std::marker::PhantomData,
        }
    }

    fn run(mut self, calls: u64) -> Report {
        let t0 = Instant::now();
        self.instance = self.instantiate_quietly();
        self.sibling = self.instantiate_quietly();
        let mut state = null_mut();
        // SAFETY: a live instance of this FMU and a valid slot.
        let st = unsafe { V::get_fmu_state(&self.api, self.sibling, &mut state) };
        self.ensure(st == OK, || format!("getFMUState of the sibling instance: status {st}"));
        self.sibling_state = state;
        while self.api.calls() < calls {
            if self.window == 0 {
                self.recover();
                self.window = 20 + self.rng.below(81);
                self.hostility = self.rng.pick(&[0.0, 0.02, 0.1, 0.3, 0.6, 1.0]);
            }
            self.window -= 1;
            let ctx = Context {
                hostile: self.rng.chance(self.hostility),
                belief: self.belief,
                live: self.states.len(),
                stale: self.freed.len(),
                saved: &self.saved,
            };
            let (call, expect) = draw::<V>(&mut self.rng, &self.table, &ctx);
            let started = Instant::now();
            let outcome = self.perform(&call, expect);
            let seconds = started.elapsed().as_secs_f64();
            if seconds > self.report.slowest.0 {
                self.report.slowest = (seconds, format!("{call:?}"));
            }
            self.report.statuses[match outcome.status {
                OK => 0,
                DISCARD => 1,
                _ => 2,
            }] += 1;
            self.fuzzed += 1;
            let status = outcome.status;
            self.learn(&call, outcome);
            self.recent.push_back((call, status));
            if self.recent.len() > RECENT {
                self.recent.pop_front();
            }
        }
        // SAFETY: both are live instances of this FMU; freeInstance frees their states.
        unsafe {
            V::free_instance(&self.api, self.sibling);
            V::free_instance(&self.api, self.instance);
        }
        self.check_log(OK, || "freeInstance".into());
        self.report.calls = self.api.calls();
        self.report.seconds = t0.elapsed().as_secs_f64();
        self.report
    }

    /// Panics with the run's context unless `ok`.
    fn ensure(&self, ok: bool, what: impl FnOnce() -> String) {
        if ok {
            return;
        }
        let recent: Vec<String> = self
            .recent
            .iter()
            .map(|(call, status)| format!("  {call:?} -> {status}"))
            .collect();
        panic!(
            "fuzz {} FMI {}, seed {}, fuzzed call {} (C call {}): {}\nits messages: {:?}\n\
             the calls before it:\n{}\n(repeat with FMI_SLAVE_FUZZ_SEED={} FMI_SLAVE_FUZZ_CALLS=...)",
            self.model_name,
            V::VERSION.as_str(),
            self.seed,
            self.fuzzed,
            self.api.calls(),
            what(),
            self.messages,
            recent.join("\n"),
            self.seed
        );
    }

    /// A new instance (must succeed) with only the status categories on.
    fn instantiate_quietly(&mut self) -> *mut c_void {
        let name = self.instance_name();
        let how = Instantiation {
            flaw: Flaw::None,
            callbacks: Callbacks::Logger,
            logging_on: true,
        };
        // SAFETY: valid strings, and the run's log, which outlives the instance.
        let c = unsafe { V::instantiate(&self.api, &how, name.as_ptr(), self.table.token.as_ptr(), &self.log) };
        self.ensure(!c.is_null(), || "instantiation failed".into());
        self.quiet(c);
        c
    }

    /// Logging off, then the status categories on: the set-up of every run and recovery.
    fn quiet(&mut self, c: *mut c_void) {
        let names = STATUS_CATEGORIES.map(CStr::as_ptr);
        // SAFETY: a live instance; `names` holds 3 strings.
        let st = unsafe {
            [
                V::set_debug_logging(&self.api, c, false, 0, null()),
                V::set_debug_logging(&self.api, c, true, names.len(), names.as_ptr()),
            ]
        };
        self.ensure(st == [OK, OK], || {
            format!("setDebugLogging for the status categories: {st:?}")
        });
        self.check_log(OK, || "setDebugLogging".into());
    }

    /// A name no instance of the run had.
    fn instance_name(&mut self) -> CString {
        self.instances += 1;
        let name = format!("fuzz {} seed {} #{}", self.model_name, self.seed, self.instances);
        CString::new(name).unwrap_or_default()
    }

    /// Reset, the status categories, initialisation, one step and every variable read: all OK.
    fn recover(&mut self) {
        self.report.recoveries += 1;
        let start = self.table.start_time;
        for call in [
            Call::Reset,
            Call::EnterInitialization(Experiment { start, stop: None }),
            Call::ExitInitialization,
            Call::DoStep {
                t: start,
                h: self.table.step,
                null_outputs: false,
            },
        ] {
            let outcome = self.perform(&call, Expect::Accepted);
            self.learn(&call, outcome);
            if matches!(call, Call::Reset) {
                let c = self.instance;
                self.quiet(c);
            }
        }
        for ty in [Ty::Float64, Ty::Int32, Ty::Enumeration, Ty::Boolean] {
            let vrs: Vec<u32> = call::typed::<V>(&self.table, ty).map(|v| v.vr).collect();
            let n_values = vrs.len();
            let call = Call::Get {
                ty,
                vrs: Array::Items(vrs),
                n_values,
                null_values: false,
            };
            let outcome = self.perform(&call, Expect::Accepted);
            self.learn(&call, outcome);
        }
    }

    /// Calls, checks the status, the log, the expectation and the values read.
    fn perform(&mut self, call: &Call, expect: Expect) -> Outcome {
        let outcome = self.execute(call);
        let status = outcome.status;
        self.ensure(matches!(status, OK | DISCARD | ERROR), || {
            format!("{call:?}: status {status} (only OK, Discard and Error are allowed)")
        });
        if let Call::Instantiate(how) = call {
            self.check_instantiation(how, status);
        } else {
            self.check_log(status, || format!("{call:?}"));
        }
        self.ensure(expect != Expect::Refused || status != OK, || {
            format!("{call:?}: OK, but its arguments must be refused")
        });
        self.ensure(expect != Expect::Accepted || status == OK, || {
            format!("{call:?}: status {status}, but the call must succeed")
        });
        if let Some(wrong) = &outcome.wrong {
            self.ensure(false, || format!("{call:?}: {wrong}"));
        }
        for &(vr, read) in &outcome.reads {
            let var = self.table.find(vr);
            self.ensure(var.is_some_and(|v| valid(v, read)), || {
                format!("{call:?}: read {read:?} for vr {vr}, which is not a valid value of {var:?}")
            });
        }
        outcome
    }

    /// The messages since the last check: none of them non-OK if `status` is OK, else exactly
    /// one, with `status`, naming the function, and no panic.
    fn check_log(&mut self, status: u32, what: impl Fn() -> String) {
        self.messages.clear();
        self.log.drain(&mut self.messages);
        let bad: Vec<&Message> = self.messages.iter().filter(|m| m.status != OK).collect();
        let expected = usize::from(status != OK);
        self.ensure(bad.len() == expected, || {
            format!(
                "{}: status {status}, but {} non-OK messages: {bad:?}",
                what(),
                bad.len()
            )
        });
        for m in bad {
            self.ensure(well_formed(m, status), || {
                format!("{}: status {status}, message {m:?}", what())
            });
        }
    }

    /// An instantiation gives an instance exactly when nothing is wrong with it, and a refused
    /// one logs one message when it has a logger and `loggingOn`.
    fn check_instantiation(&mut self, how: &Instantiation, status: u32) {
        let usable = how.callbacks == Callbacks::Logger || !V::NEEDS_LOGGER;
        let expected = if how.flaw == Flaw::None && usable { OK } else { ERROR };
        self.ensure(status == expected, || {
            format!("{how:?}: status {status} (OK: an instance, Error: NULL), expected {expected}")
        });
        let logs = expected == ERROR && how.logging_on && how.callbacks == Callbacks::Logger;
        self.check_log(if logs { ERROR } else { OK }, || format!("{how:?}"));
    }

    /// The FMU state pointer `r` stands for.
    fn resolve(&self, r: StateRef) -> *mut c_void {
        match r {
            StateRef::Live(i) => self.states[i].0,
            StateRef::Null => null_mut(),
            StateRef::Stale(i) => self.freed[i],
            StateRef::Sibling => self.sibling_state,
            StateRef::Wild(address) => address as *mut c_void,
        }
    }

    /// Makes the call. Every pointer passed is NULL or valid for the count passed with it
    /// (NULL arrays carry the huge counts), the instance is live, and the FMU states are
    /// NULL, live ones, or pointers the FMU only compares.
    fn execute(&mut self, call: &Call) -> Outcome {
        let name = match call {
            Call::Instantiate(_) => self.instance_name(),
            _ => CString::default(),
        };
        let (api, c) = (&self.api, self.instance);
        // SAFETY: the function's documentation; arrays are built next to each call.
        unsafe {
            match call {
                Call::Instantiate(how) => {
                    let name = match how.flaw {
                        Flaw::NullName => null(),
                        Flaw::EmptyName => c"".as_ptr(),
                        _ => name.as_ptr(),
                    };
                    let token = match how.flaw {
                        Flaw::NullToken => null(),
                        Flaw::WrongToken(true) => self.table.other_token.as_ptr(),
                        Flaw::WrongToken(false) => c"{00000000-0000-0000-0000-000000000000}".as_ptr(),
                        _ => self.table.token.as_ptr(),
                    };
                    let other = V::instantiate(&self.api, how, name, token, &self.log);
                    if other.is_null() {
                        return Outcome::status(ERROR);
                    }
                    V::free_instance(&self.api, other);
                    Outcome::status(OK)
                }
                Call::SetDebugLogging(categories) => {
                    let [discard, error, fatal] = STATUS_CATEGORIES.map(CStr::as_ptr);
                    let mut names: Vec<*const c_char> = vec![discard, error, fatal];
                    let (on, n, p) = match *categories {
                        Categories::Status(extra) => {
                            if extra & 1 != 0 {
                                names.push(c"logEvents".as_ptr());
                            }
                            if extra & 2 != 0 {
                                names.push(c"logCalls".as_ptr());
                            }
                            (true, names.len(), names.as_ptr())
                        }
                        Categories::All => (true, 0, null()),
                        Categories::Unknown => {
                            names.push(c"logEverything".as_ptr());
                            (true, names.len(), names.as_ptr())
                        }
                        Categories::NullArray(n) => (true, n, null()),
                        Categories::NullName => {
                            names.push(null());
                            (true, names.len(), names.as_ptr())
                        }
                    };
                    Outcome::status(V::set_debug_logging(api, c, on, n, p))
                }
                Call::EnterInitialization(e) => Outcome::status(V::enter_initialization(api, c, *e)),
                Call::ExitInitialization => Outcome::status(V::exit_initialization(api, c)),
                Call::Terminate => Outcome::status(V::terminate(api, c)),
                Call::Reset => Outcome::status(V::reset(api, c)),
                Call::DoStep { t, h, null_outputs } => Outcome::status(V::do_step(api, c, *t, *h, *null_outputs)),
                Call::Get {
                    ty,
                    vrs,
                    n_values,
                    null_values,
                } => {
                    let (status, reads) = self.get(*ty, vrs, *n_values, *null_values);
                    Outcome {
                        status,
                        reads,
                        ..Outcome::default()
                    }
                }
                Call::Set {
                    vrs,
                    values,
                    n_values,
                    null_values,
                } => {
                    let (vr, nvr, n) = (vrs.ptr(), vrs.len(), *n_values);
                    let null_values = *null_values;
                    let (ty, status, expected): (Ty, u32, Vec<Read>) = match values {
                        Values::Float64(x) => (
                            Ty::Float64,
                            V::set_float64(api, c, vr, nvr, in_ptr(x, null_values), n),
                            x.iter().map(|&x| Read::Float(x)).collect(),
                        ),
                        Values::Int32(x) => (
                            Ty::Int32,
                            V::set_int32(api, c, vr, nvr, in_ptr(x, null_values), n),
                            x.iter().map(|&x| Read::Int(i64::from(x))).collect(),
                        ),
                        Values::Enumeration(x) => {
                            let x: Vec<V::Enum> = x.iter().map(|&e| V::enum_c(e)).collect();
                            (
                                Ty::Enumeration,
                                V::set_enum(api, c, vr, nvr, in_ptr(&x, null_values), n),
                                x.iter().map(|&e| Read::Int(V::enum_raw(e))).collect(),
                            )
                        }
                        Values::Boolean(x) => {
                            let x: Vec<V::Bool> = x.iter().map(|&b| V::bool_c(b)).collect();
                            (
                                Ty::Boolean,
                                V::set_boolean(api, c, vr, nvr, in_ptr(&x, null_values), n),
                                x.iter().map(|&b| Read::Bool(i64::from(V::bool_raw(b) != 0))).collect(),
                            )
                        }
                    };
                    let mut outcome = Outcome::status(status);
                    if status == OK && self.readable() {
                        outcome.wrong = self.read_back(ty, vrs, &expected);
                    }
                    outcome
                }
                Call::GetState(slot) => match *slot {
                    Slot::Fresh => {
                        let mut s = null_mut();
                        let status = V::get_fmu_state(api, c, &mut s);
                        Outcome {
                            status,
                            state: (status == OK).then_some(s),
                            ..Outcome::default()
                        }
                    }
                    Slot::Overwrite(r) => {
                        let before = self.resolve(r);
                        let mut s = before;
                        let mut outcome = Outcome::status(V::get_fmu_state(api, c, &mut s));
                        if s != before {
                            outcome.wrong = Some(format!("the FMUstate pointer changed from {before:?} to {s:?}"));
                        }
                        outcome
                    }
                    Slot::Null => Outcome::status(V::get_fmu_state(api, c, null_mut())),
                },
                Call::SetState(r) => Outcome::status(V::set_fmu_state(api, c, self.resolve(*r))),
                Call::FreeState(r) => {
                    let mut s = self.resolve(*r);
                    let mut outcome = Outcome::status(V::free_fmu_state(api, c, &mut s));
                    if outcome.status == OK && !s.is_null() {
                        outcome.wrong = Some(format!("freeFMUState left the pointer at {s:?}"));
                    }
                    outcome
                }
                Call::SerializedSize { state, null_size } => {
                    let mut size = 0;
                    let p = if *null_size { null_mut() } else { &mut size };
                    Outcome::status(V::serialized_size(api, c, self.resolve(*state), p))
                }
                Call::Serialize { state, buffer } => {
                    let s = self.resolve(*state);
                    let exact = match *buffer {
                        Buffer::Null(n) => return Outcome::status(V::serialize(api, c, s, null_mut(), n)),
                        Buffer::Exact => true,
                        Buffer::TooSmall => false,
                    };
                    let mut size = 0;
                    let status = V::serialized_size(api, c, s, &mut size);
                    if status != OK {
                        return Outcome::status(status);
                    }
                    let n = if exact { size } else { size.saturating_sub(1) };
                    let mut b = vec![V::Byte::default(); n];
                    let status = V::serialize(api, c, s, b.as_mut_ptr(), n);
                    Outcome {
                        status,
                        bytes: (status == OK).then(|| b.into_iter().map(V::byte_raw).collect()),
                        ..Outcome::default()
                    }
                }
                Call::Deserialize { bytes, .. } => {
                    let b: Vec<V::Byte> = bytes.items().iter().map(|&b| V::byte_c(b)).collect();
                    let p = if bytes.ptr().is_null() { null() } else { b.as_ptr() };
                    // Output only: whatever the slot holds before must not be read.
                    let mut s = 0x1000 as *mut c_void;
                    let status = V::deserialize(api, c, p, bytes.len(), &mut s);
                    Outcome {
                        status,
                        state: (status == OK).then_some(s),
                        ..Outcome::default()
                    }
                }
                Call::Other { which, junk } => Outcome::status(V::other(api, c, *which, junk)),
            }
        }
    }

    /// getX of `vrs` for `ty`: the status, and the values read if it was OK. Real arrays for
    /// real value references, NULL with their counts otherwise.
    fn get(&self, ty: Ty, vrs: &Array<u32>, n_values: usize, null_values: bool) -> (u32, Vec<(u32, Read)>) {
        let (api, c) = (&self.api, self.instance);
        let (vr, nvr, n) = (vrs.ptr(), vrs.len(), n_values);
        let len = if vr.is_null() || null_values { 0 } else { nvr.max(n) };
        // SAFETY: a live instance; the arrays are NULL or as long as the larger count.
        let (status, reads): (u32, Vec<Read>) = unsafe {
            match ty {
                Ty::Float64 => {
                    let mut x = vec![f64::NAN; len];
                    let st = V::get_float64(api, c, vr, nvr, out_ptr(&mut x), n);
                    (st, x.into_iter().map(Read::Float).collect())
                }
                Ty::Int32 => {
                    let mut x = vec![0; len];
                    let st = V::get_int32(api, c, vr, nvr, out_ptr(&mut x), n);
                    (st, x.into_iter().map(|v| Read::Int(i64::from(v))).collect())
                }
                Ty::Enumeration => {
                    let mut x = vec![V::Enum::default(); len];
                    let st = V::get_enum(api, c, vr, nvr, out_ptr(&mut x), n);
                    (st, x.into_iter().map(|v| Read::Int(V::enum_raw(v))).collect())
                }
                Ty::Boolean => {
                    let mut x = vec![V::Bool::default(); len];
                    let st = V::get_boolean(api, c, vr, nvr, out_ptr(&mut x), n);
                    (st, x.into_iter().map(|v| Read::Bool(V::bool_raw(v))).collect())
                }
            }
        };
        if status != OK {
            return (status, Vec::new());
        }
        (status, vrs.items().iter().copied().zip(reads).collect())
    }

    /// Whether a get now must succeed and return what was set: in step mode, and in FMI 3.0
    /// also in Instantiated (in initialization mode a get computes the model, which may fail).
    fn readable(&self) -> bool {
        match self.belief.phase {
            Phase::Step => true,
            Phase::Instantiated => V::VERSION == FmiVersion::V3,
            _ => false,
        }
    }

    /// Reads `vrs` back after an OK set of `expected` (the last value set for each value
    /// reference counts): what is wrong, if anything.
    fn read_back(&self, ty: Ty, vrs: &Array<u32>, expected: &[Read]) -> Option<String> {
        let (status, reads) = self.get(ty, vrs, vrs.len(), false);
        if status != OK {
            return Some(format!("reading the values back: status {status}"));
        }
        let items = vrs.items();
        reads.iter().enumerate().find_map(|(i, &(vr, read))| {
            let last = items.iter().rposition(|&v| v == vr).unwrap_or(i);
            let want = expected[last];
            (read != want).then(|| format!("vr {vr} reads back {read:?} after setting {want:?}"))
        })
    }

    /// Updates the run's belief and its states from what a call did.
    fn learn(&mut self, call: &Call, outcome: Outcome) {
        let status = outcome.status;
        if let Some(s) = outcome.state {
            self.freed.retain(|&p| p != s);
            let belief = match call {
                Call::Deserialize {
                    from: Bytes::Intact,
                    origin: Some(i),
                    ..
                } => self.saved[*i].1,
                Call::Deserialize { .. } => Belief {
                    phase: Phase::Unknown,
                    t: f64::NAN,
                },
                _ => self.belief,
            };
            if matches!(
                call,
                Call::Deserialize {
                    from: Bytes::Flipped,
                    ..
                }
            ) {
                self.report.corrupted_accepted += 1;
            }
            self.states.push((s, belief));
            if self.states.len() > MAX_STATES {
                // The oldest goes (deserialized states can push the count past the limit).
                let (p, _) = self.states.remove(0);
                let mut slot = p;
                // SAFETY: a live state of the instance, and a valid slot.
                let st = unsafe { V::free_fmu_state(&self.api, self.instance, &mut slot) };
                self.ensure(st == OK, || format!("freeFMUState of a live state: {st}"));
                self.forget(p);
            }
        }
        if let Some(bytes) = outcome.bytes {
            if let Call::Serialize { state, .. } = call {
                let belief = self.belief_of(*state);
                if self.saved.len() < 8 {
                    self.saved.push((bytes, belief));
                } else {
                    let i = self.rng.below(self.saved.len());
                    self.saved[i] = (bytes, belief);
                }
            }
        }
        if matches!(call, Call::Instantiate(_)) {
            return;
        }
        if status == ERROR {
            self.belief.phase = Phase::Failed;
            return;
        }
        if status != OK {
            return;
        }
        match call {
            Call::EnterInitialization(e) => {
                self.belief = Belief {
                    phase: Phase::Initialization,
                    t: e.start,
                }
            }
            Call::ExitInitialization => self.belief.phase = Phase::Step,
            Call::Terminate => self.belief.phase = Phase::Terminated,
            Call::Reset => {
                self.belief = Belief {
                    phase: Phase::Instantiated,
                    t: self.table.start_time,
                }
            }
            Call::DoStep { t, h, .. } => {
                self.belief.t = t + h;
                self.report.steps += 1;
            }
            Call::GetState(Slot::Overwrite(r)) => {
                let p = self.resolve(*r);
                if let Some(entry) = self.states.iter_mut().find(|(q, _)| *q == p) {
                    entry.1 = self.belief;
                }
            }
            Call::SetState(r) => {
                self.belief = self.belief_of(*r);
                self.report.restored += 1;
            }
            Call::FreeState(r) => {
                let p = self.resolve(*r);
                if let Some(i) = self.states.iter().position(|(q, _)| *q == p) {
                    self.states.remove(i);
                    self.forget(p);
                }
            }
            _ => {}
        }
    }

    /// Keeps the pointer of a freed state (the last 8).
    fn forget(&mut self, p: *mut c_void) {
        self.freed.push(p);
        if self.freed.len() > 8 {
            self.freed.remove(0);
        }
    }

    /// What the run believed when the state `r` was saved.
    fn belief_of(&self, r: StateRef) -> Belief {
        let p = self.resolve(r);
        self.states.iter().find(|(q, _)| *q == p).map_or(
            Belief {
                phase: Phase::Unknown,
                t: f64::NAN,
            },
            |(_, b)| *b,
        )
    }
}

/// An output array: NULL if empty (then its count belongs to a NULL input array or it is 0).
fn out_ptr<T>(v: &mut [T]) -> *mut T {
    if v.is_empty() {
        null_mut()
    } else {
        v.as_mut_ptr()
    }
}

/// An input array, or NULL.
fn in_ptr<T>(v: &[T], null: bool) -> *const T {
    if null {
        std::ptr::null()
    } else {
        v.as_ptr()
    }
}

/// Whether a message reporting `status` is as it must be: that status, (FMI 3.0) in its
/// category, beginning with the name of an FMI function, and not about a panic.
fn well_formed(m: &Message, status: u32) -> bool {
    let category = match status {
        DISCARD => "logStatusDiscard",
        _ => "logStatusError",
    };
    let (function, text) = m.text.split_once(": ").unwrap_or(("", &m.text));
    m.status == status
        && m.category.as_deref().is_none_or(|c| c == category)
        && (function.starts_with("fmi2") || function.starts_with("fmi3"))
        && function.chars().all(|c| c.is_ascii_alphanumeric())
        && !text.starts_with("panic")
}

/// Whether `read` is a value variable `var` can hold: finite, within its range, a Boolean 0 or 1.
fn valid(var: &Variable, read: Read) -> bool {
    let x = match read {
        Read::Float(x) => x,
        Read::Int(n) => n as f64,
        Read::Bool(b) => return b == 0 || b == 1,
    };
    let (lo, hi) = var.bounds();
    x.is_finite() && lo.is_none_or(|lo| x >= lo) && hi.is_none_or(|hi| x <= hi)
}
