//! The fuzzer's calls as data, and how they are drawn from the model's own variable table:
//! its value references (and unknown ones), values inside, at and beyond its ranges, its step
//! size, and the FMU states and serialized states the run holds.
//!
//! A call is drawn either *well-formed* (legal for the state the run believes the instance is
//! in, with valid arguments, so that runs reach deep into the model) or *hostile* (wrong state,
//! NULL arrays with any count, non-finite and out-of-range values, foreign and freed FMU
//! states, garbage bytes). Where the arguments alone decide that the FMU must refuse a call,
//! or must accept it, the draw says so ([`Expect`]).

use std::ffi::CString;

use super::version::Version;
use crate::model::{Causality, Model, Value, VarType, Variable};
use crate::state::{may_set, State};
use crate::xml::{instantiation_token, FmiVersion};

/// A seeded xorshift64* generator: a run is a function of its seed.
pub(super) struct Rng(u64);

impl Rng {
    /// A generator for `seed` (any value, 0 included).
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// The next 64 random bits.
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// One of `xs` (not empty).
    pub fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len())]
    }

    /// `n` random bytes.
    pub fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next() as u8).collect()
    }
}

/// The value type a get or set call moves: the four types the models have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Ty {
    /// `fmi2Real` / `fmi3Float64`.
    Float64,
    /// `fmi2Integer` / `fmi3Int32`.
    Int32,
    /// `fmi2Integer` / `fmi3Int64` (enumerations).
    Enumeration,
    /// `fmi2Boolean` / `fmi3Boolean`.
    Boolean,
}

impl Ty {
    const ALL: [Ty; 4] = [Ty::Float64, Ty::Int32, Ty::Enumeration, Ty::Boolean];

    fn of(ty: VarType) -> Ty {
        match ty {
            VarType::Float64 => Ty::Float64,
            VarType::Int32 => Ty::Int32,
            VarType::Enumeration(_) => Ty::Enumeration,
            VarType::Boolean => Ty::Boolean,
        }
    }
}

/// An array argument and its count: real elements, or NULL with any count.
#[derive(Clone)]
pub(super) enum Array<T> {
    /// A real array; the count is its length.
    Items(Vec<T>),
    /// NULL, with this count.
    Null(usize),
}

/// The first elements only, for failure messages.
impl<T: std::fmt::Debug> std::fmt::Debug for Array<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Array::Items(v) if v.len() > 8 => write!(f, "{:?}.. ({} items)", &v[..8], v.len()),
            Array::Items(v) => write!(f, "{v:?}"),
            Array::Null(n) => write!(f, "NULL ({n} items)"),
        }
    }
}

impl<T> Array<T> {
    /// The count passed with the array.
    pub fn len(&self) -> usize {
        match self {
            Array::Items(v) => v.len(),
            Array::Null(n) => *n,
        }
    }

    /// The pointer passed (NULL for [`Array::Null`]).
    pub fn ptr(&self) -> *const T {
        match self {
            Array::Items(v) => v.as_ptr(),
            Array::Null(_) => std::ptr::null(),
        }
    }

    /// The elements (none for [`Array::Null`]).
    pub fn items(&self) -> &[T] {
        match self {
            Array::Items(v) => v,
            Array::Null(_) => &[],
        }
    }

    fn is_null(&self) -> bool {
        matches!(self, Array::Null(_))
    }
}

/// The values of a set call, in the types the version converts to its C types. As long as
/// the larger of the call's two counts.
#[derive(Debug, Clone)]
pub(super) enum Values {
    /// Float64 values.
    Float64(Vec<f64>),
    /// Int32 values.
    Int32(Vec<i32>),
    /// Enumeration values, as the FMU receives them ([`Version::enum_passed`]).
    Enumeration(Vec<i64>),
    /// Boolean bytes (0 and 1, and other bytes a careless host passes).
    Boolean(Vec<u8>),
}

/// Start and stop time of an experiment.
#[derive(Debug, Clone, Copy)]
pub(super) struct Experiment {
    /// startTime.
    pub start: f64,
    /// stopTime, if defined.
    pub stop: Option<f64>,
}

/// What is wrong with an instantiation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Flaw {
    /// Nothing.
    None,
    /// The other version's token, or one of no model.
    WrongToken(bool),
    /// A NULL token.
    NullToken,
    /// A NULL instance name.
    NullName,
    /// An empty instance name.
    EmptyName,
    /// The version's `k`-th unsupported way to instantiate ([`Version::INTERFACES`]).
    Interface(usize),
}

/// The callbacks an instantiation passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Callbacks {
    /// A logger.
    Logger,
    /// No logger (FMI 2.0: a callback struct without one).
    NoLogger,
    /// FMI 2.0: no callback struct at all; FMI 3.0: as [`Callbacks::NoLogger`].
    Null,
}

/// An extra instantiation (the instance is freed at once).
#[derive(Debug, Clone, Copy)]
pub(super) struct Instantiation {
    /// What is wrong with it.
    pub flaw: Flaw,
    /// The callbacks.
    pub callbacks: Callbacks,
    /// `loggingOn`.
    pub logging_on: bool,
}

/// What a setDebugLogging call switches on (`loggingOn = true`). The fuzzer never switches
/// a status category off (but in the runner's set-up, right before switching them on again),
/// so that every non-OK status must be logged.
#[derive(Debug, Clone, Copy)]
pub(super) enum Categories {
    /// The status categories and, by bit, logEvents and logCalls.
    Status(u8),
    /// `nCategories = 0`: all.
    All,
    /// A name the FMU does not have.
    Unknown,
    /// A NULL array with this count.
    NullArray(usize),
    /// The status categories and a NULL name.
    NullName,
}

/// An FMU state pointer the fuzzer passes.
#[derive(Debug, Clone, Copy)]
pub(super) enum StateRef {
    /// One of the instance's live states (index into the run's list).
    Live(usize),
    /// NULL.
    Null,
    /// A state the run freed before (index into its list of freed pointers; compared by the
    /// FMU, never dereferenced).
    Stale(usize),
    /// A live state of another instance of the same FMU.
    Sibling,
    /// An address that is no state at all.
    Wild(usize),
}

/// The `FMUstate*` argument of getFMUState.
#[derive(Debug, Clone, Copy)]
pub(super) enum Slot {
    /// Points to NULL: a new state.
    Fresh,
    /// Points to an existing state, to be overwritten.
    Overwrite(StateRef),
    /// Is NULL.
    Null,
}

/// The buffer a serializeFMUState call passes.
#[derive(Debug, Clone, Copy)]
pub(super) enum Buffer {
    /// As large as serializedFMUStateSize said.
    Exact,
    /// One byte too small.
    TooSmall,
    /// NULL, with this size.
    Null(usize),
}

/// Where the bytes of a deserializeFMUState call come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Bytes {
    /// A state this instance serialized: must be accepted.
    Intact,
    /// Random bytes.
    Random,
    /// A real state, cut short.
    Truncated,
    /// A real state with bits flipped, or everything after some byte replaced at random: may
    /// be accepted (then it must behave), need not.
    Flipped,
    /// A real state with another model's tag: what a state saved by another FMU of this layer
    /// looks like to this one.
    OtherModel,
    /// A NULL buffer.
    Null,
}

/// One call of the C API (a few make two: see the runner).
#[derive(Debug, Clone)]
pub(super) enum Call {
    /// Another instantiation.
    Instantiate(Instantiation),
    /// setDebugLogging.
    SetDebugLogging(Categories),
    /// FMI 2.0: setupExperiment, then enterInitializationMode; FMI 3.0: enterInitializationMode.
    EnterInitialization(Experiment),
    /// exitInitializationMode.
    ExitInitialization,
    /// terminate.
    Terminate,
    /// reset.
    Reset,
    /// doStep; FMI 3.0: `null_outputs` passes NULL for its output pointers.
    DoStep { t: f64, h: f64, null_outputs: bool },
    /// A get; FMI 3.0 passes `n_values`, and `null_values` passes NULL for the values.
    Get {
        ty: Ty,
        vrs: Array<u32>,
        n_values: usize,
        null_values: bool,
    },
    /// A set; FMI 3.0 passes `n_values`, and `null_values` passes NULL for the values.
    Set {
        vrs: Array<u32>,
        values: Values,
        n_values: usize,
        null_values: bool,
    },
    /// getFMUState.
    GetState(Slot),
    /// setFMUState.
    SetState(StateRef),
    /// freeFMUState.
    FreeState(StateRef),
    /// serializedFMUStateSize, with a NULL size pointer if `null_size`.
    SerializedSize { state: StateRef, null_size: bool },
    /// serializedFMUStateSize, then serializeFMUState.
    Serialize { state: StateRef, buffer: Buffer },
    /// deserializeFMUState of `bytes`, made `from` the run's `origin`-th serialized state
    /// (if any).
    Deserialize {
        bytes: Array<u8>,
        from: Bytes,
        origin: Option<usize>,
    },
    /// The version's `which`-th other function ([`Version::other`]), with these arguments.
    Other { which: usize, junk: Junk },
}

/// Arguments for the functions the FMU refuses or that this fuzzer has no model of.
#[derive(Debug, Clone)]
pub(super) struct Junk {
    /// Value references (the count of every array argument).
    pub vrs: Array<u32>,
    /// A real argument.
    pub x: f64,
    /// An integer argument (status kinds, orders).
    pub kind: i32,
}

/// What the arguments alone require of the status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Expect {
    /// Nothing.
    Any,
    /// Not OK.
    Refused,
    /// OK.
    Accepted,
}

/// For the FMU-state functions, which are legal in every state the instance can be in: a
/// live state of the instance (and valid pointers with it) must be accepted, anything else
/// refused.
fn accepted_if(accepted: bool) -> Expect {
    if accepted {
        Expect::Accepted
    } else {
        Expect::Refused
    }
}

fn refused_if(refused: bool) -> Expect {
    if refused {
        Expect::Refused
    } else {
        Expect::Any
    }
}

/// What the run believes the instance's state is, from the statuses it got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Phase {
    /// After instantiate and reset.
    Instantiated,
    /// In initialization mode.
    Initialization,
    /// In step mode.
    Step,
    /// After terminate.
    Terminated,
    /// After an Error (FMI 2.0 Error, FMI 3.0 Terminated).
    Failed,
    /// Restored from a state of unknown origin.
    Unknown,
}

impl Phase {
    /// The layer's state for the phases where variables may be set.
    fn settable(self) -> Option<State> {
        match self {
            Phase::Instantiated => Some(State::Instantiated),
            Phase::Initialization => Some(State::InitializationMode),
            Phase::Step => Some(State::StepMode),
            _ => None,
        }
    }
}

/// The run's belief about the instance: its phase and the next communication point.
#[derive(Debug, Clone, Copy)]
pub(super) struct Belief {
    /// The phase.
    pub phase: Phase,
    /// The expected currentCommunicationPoint (NaN if unknown).
    pub t: f64,
}

/// What of the run a draw may use.
pub(super) struct Context<'a> {
    /// Hostile or well-formed.
    pub hostile: bool,
    /// The run's belief.
    pub belief: Belief,
    /// Live FMU states.
    pub live: usize,
    /// Freed FMU state pointers kept.
    pub stale: usize,
    /// States the instance serialized.
    pub saved: &'a [(Vec<u8>, Belief)],
}

/// The model's variable table as the fuzzer uses it.
pub(super) struct Table {
    /// The variables.
    pub vars: &'static [Variable],
    /// Start values (`M::default()`, as f64; the independent variable: the start time).
    start: Vec<f64>,
    /// Value references the model does not have: the gaps, past the end, the extremes.
    pub unknown: Vec<u32>,
    /// The default experiment's step size.
    pub step: f64,
    /// The default experiment's start time.
    pub start_time: f64,
    /// The instantiation token of this version.
    pub token: CString,
    /// The other version's token.
    pub other_token: CString,
}

impl Table {
    /// The table of `M` for `version`.
    pub fn new<M: Model>(version: FmiVersion) -> Self {
        let vars = M::VARIABLES;
        let model = M::default();
        let de = M::INFO.default_experiment;
        let start = vars
            .iter()
            .map(|v| {
                if v.causality == Causality::Independent {
                    return de.start_time;
                }
                match model.get(v.vr) {
                    Value::Float64(x) => x,
                    Value::Int32(n) | Value::Enumeration(n) => f64::from(n),
                    Value::Boolean(b) => f64::from(u8::from(b)),
                }
            })
            .collect();
        let known = |vr: u32| vars.iter().any(|v| v.vr == vr);
        let max = vars.iter().map(|v| v.vr).max().unwrap_or(0);
        let mut unknown: Vec<u32> = [(0..max).find(|&vr| !known(vr)), Some(max.saturating_add(1))]
            .into_iter()
            .flatten()
            .chain([4242, u32::MAX - 1, u32::MAX])
            .filter(|&vr| !known(vr))
            .collect();
        unknown.dedup();
        let other = match version {
            FmiVersion::V2 => FmiVersion::V3,
            FmiVersion::V3 => FmiVersion::V2,
        };
        let token = |v| CString::new(instantiation_token::<M>(v)).unwrap_or_default();
        Table {
            vars,
            start,
            unknown,
            step: de.step_size,
            start_time: de.start_time,
            token: token(version),
            other_token: token(other),
        }
    }

    /// The variable `vr`, if the model has it.
    pub fn find(&self, vr: u32) -> Option<&'static Variable> {
        self.vars.iter().find(|v| v.vr == vr)
    }

    fn start_of(&self, var: &Variable) -> f64 {
        self.vars
            .iter()
            .position(|v| v.vr == var.vr)
            .map_or(0.0, |i| self.start[i])
    }

    /// A value reference: mostly a variable's, sometimes an unknown one.
    fn any_vr(&self, rng: &mut Rng) -> u32 {
        if rng.chance(0.15) || self.vars.is_empty() {
            rng.pick(&self.unknown)
        } else {
            rng.pick(self.vars).vr
        }
    }
}

/// Huge counts, passed with NULL arrays only (with a real array the count is its length).
const HUGE: [usize; 4] = [1 << 20, 1 << 40, usize::MAX / 2, usize::MAX];

/// A count for a NULL array: small or huge.
fn null_count(rng: &mut Rng) -> usize {
    if rng.chance(0.5) {
        1 + rng.below(3)
    } else {
        rng.pick(&HUGE)
    }
}

/// The next float above (`up`) or below `x`.
fn adjacent(x: f64, up: bool) -> f64 {
    if x == 0.0 {
        return if up { f64::from_bits(1) } else { -f64::from_bits(1) };
    }
    let bits = x.to_bits();
    f64::from_bits(if (x > 0.0) == up { bits + 1 } else { bits - 1 })
}

/// Values that are legal for an unbounded Float64 and hard on a model.
const EXTREME: [f64; 8] = [
    1e300,
    -1e300,
    f64::MAX,
    -f64::MAX,
    f64::MIN_POSITIVE,
    5e-324,
    -0.0,
    1e-300,
];

/// A Float64 value for `var`: inside its range (its start value, near it, at a bound, anywhere,
/// extreme but legal), or (`hostile`) at or beyond its edges, extreme or not finite.
fn float(rng: &mut Rng, var: &Variable, start: f64, hostile: bool) -> f64 {
    let (lo, hi) = var.bounds();
    let clamp = |x: f64| x.max(lo.unwrap_or(f64::NEG_INFINITY)).min(hi.unwrap_or(f64::INFINITY));
    if !hostile {
        return match rng.below(7) {
            0 | 1 => start,
            6 => clamp(rng.pick(&EXTREME)),
            2 => clamp(start + 0.1 * (start.abs() + 1.0) * (2.0 * rng.unit() - 1.0)),
            3 => rng.pick(&[lo, hi]).unwrap_or(start),
            4 => match (lo, hi) {
                (Some(lo), Some(hi)) => clamp(lo + (hi - lo) * rng.unit()),
                _ => start * (1.0 + 10.0 * rng.unit()),
            },
            _ => {
                let magnitude = 10f64.powf(12.0 * rng.unit() - 6.0);
                clamp(if rng.chance(0.5) { magnitude } else { -magnitude })
            }
        };
    }
    match rng.below(4) {
        0 => rng.pick(&[f64::NAN, f64::INFINITY, f64::NEG_INFINITY]),
        1 => rng.pick(&EXTREME),
        _ => {
            let outside = [
                lo.map(|lo| adjacent(lo, false)),
                lo.map(|lo| lo - lo.abs() - 1.0),
                hi.map(|hi| adjacent(hi, true)),
                hi.map(|hi| hi + hi.abs() + 1.0),
            ];
            rng.pick(&outside).unwrap_or_else(|| rng.pick(&EXTREME))
        }
    }
}

/// An Int32 or enumeration value for `var` (enumeration items are `1..=n`): inside, at, or
/// (`hostile`) beyond its range, 64-bit values included (FMI 3.0 passes enumerations as Int64).
fn integer(rng: &mut Rng, var: &Variable, start: f64, hostile: bool) -> i64 {
    let (lo, hi) = var.bounds();
    let lo = lo.map_or(i64::from(i32::MIN), |x| x as i64);
    let hi = hi.map_or(i64::from(i32::MAX), |x| x as i64);
    if !hostile {
        return match rng.below(4) {
            0 => start as i64,
            1 => rng.pick(&[lo, hi]),
            _ => lo + (rng.next() % (hi - lo + 1) as u64) as i64,
        };
    }
    rng.pick(&[
        lo - 1,
        hi + 1,
        i64::from(i32::MIN),
        i64::from(i32::MAX),
        0,
        -1,
        i64::MIN,
        i64::MAX,
        (1 << 32) + 1,
    ])
}

/// Whether the FMU must refuse `value` for `var`: a non-finite number, or one outside the
/// variable's range (enumerations: `1..=n`, and the value must fit 32 bits).
fn out_of_range(var: &Variable, value: Scalar) -> bool {
    let x = match value {
        Scalar::Float(x) => x,
        Scalar::Int(n) => {
            if i32::try_from(n).is_err() {
                return true;
            }
            n as f64
        }
        Scalar::Bool(_) => return false,
    };
    let (lo, hi) = var.bounds();
    !x.is_finite() || lo.is_some_and(|lo| x < lo) || hi.is_some_and(|hi| x > hi)
}

/// A value as the FMU receives it.
#[derive(Clone, Copy)]
enum Scalar {
    Float(f64),
    Int(i64),
    Bool(u8),
}

impl Scalar {
    fn float(self) -> f64 {
        match self {
            Scalar::Float(x) => x,
            _ => 0.0,
        }
    }

    fn int(self) -> i64 {
        match self {
            Scalar::Int(n) => n,
            Scalar::Bool(b) => i64::from(b),
            Scalar::Float(_) => 0,
        }
    }
}

/// Draws the next call.
pub(super) fn draw<V: Version>(rng: &mut Rng, table: &Table, ctx: &Context<'_>) -> (Call, Expect) {
    match rng.below(100) {
        0..=19 => step::<V>(rng, table, ctx),
        20..=37 => set::<V>(rng, table, ctx),
        38..=51 => get::<V>(rng, table, ctx),
        52..=59 => life_cycle::<V>(rng, table, ctx),
        60..=64 => get_state(rng, ctx),
        65..=69 => {
            let state = state_ref(rng, ctx);
            (Call::SetState(state), accepted_if(matches!(state, StateRef::Live(_))))
        }
        70..=72 => {
            let state = state_ref(rng, ctx);
            let accepted = matches!(state, StateRef::Live(_) | StateRef::Null);
            (Call::FreeState(state), accepted_if(accepted))
        }
        73..=74 => {
            let state = state_ref(rng, ctx);
            let null_size = ctx.hostile && rng.chance(0.2);
            let accepted = !null_size && matches!(state, StateRef::Live(_));
            (Call::SerializedSize { state, null_size }, accepted_if(accepted))
        }
        75..=78 => serialize(rng, ctx),
        79..=84 => deserialize(rng, ctx),
        85..=87 => debug_logging(rng, ctx),
        88..=89 => instantiate::<V>(rng, ctx),
        _ if ctx.hostile => other::<V>(rng, table),
        _ => get::<V>(rng, table, ctx),
    }
}

fn step<V: Version>(rng: &mut Rng, table: &Table, ctx: &Context<'_>) -> (Call, Expect) {
    let (t, h) = (ctx.belief.t, table.step);
    let (t, h) = if ctx.hostile {
        (
            rng.pick(&[t, t, t + h * 1e-12, t + 1.0, -1.0, f64::NAN, f64::INFINITY]),
            rng.pick(&[h, h, 0.0, -h, f64::NAN, f64::INFINITY, 1e300, 5e-324, h * 1e6]),
        )
    } else {
        (t, rng.pick(&[h, h, h, h, h, h, h, h, 2.0 * h, 0.5 * h]))
    };
    let null_outputs = V::STEP_OUTPUTS && ctx.hostile && rng.chance(0.1);
    let refused = !(t.is_finite() && h.is_finite() && h > 0.0 && (t + h).is_finite()) || null_outputs;
    (Call::DoStep { t, h, null_outputs }, refused_if(refused))
}

/// The variables `V`'s accessor for `ty` reaches.
pub(super) fn typed<V: Version>(table: &Table, ty: Ty) -> impl Iterator<Item = &'static Variable> {
    table.vars.iter().filter(move |v| V::accepts(ty, v.ty))
}

/// Value references for a get or set: well-formed ones of variables `ok` accepts, hostile
/// ones of any variable or none.
fn vrs_for(rng: &mut Rng, table: &Table, hostile: bool, ok: impl Fn(&Variable) -> bool) -> (Ty, Array<u32>) {
    let candidates: Vec<&Variable> = table.vars.iter().filter(|v| ok(v)).collect();
    if hostile && rng.chance(0.1) {
        return (rng.pick(&Ty::ALL), Array::Null(null_count(rng)));
    }
    let lead = match candidates.len() {
        0 => &table.vars[rng.below(table.vars.len())],
        n => candidates[rng.below(n)],
    };
    let ty = if hostile && rng.chance(0.2) {
        rng.pick(&Ty::ALL)
    } else {
        Ty::of(lead.ty)
    };
    let n = rng.pick(&[0, 1, 1, 1, 1, 2, 3, 5]);
    let vrs = (0..n)
        .map(|i| match i {
            0 => lead.vr,
            _ if hostile => table.any_vr(rng),
            _ => {
                let same: Vec<_> = candidates.iter().filter(|v| Ty::of(v.ty) == ty).collect();
                same.get(rng.below(same.len().max(1))).map_or(lead.vr, |v| v.vr)
            }
        })
        .collect();
    (ty, Array::Items(vrs))
}

/// nValues for `nvr` value references: the same, or (FMI 3.0, hostile) one off.
fn n_values<V: Version>(rng: &mut Rng, nvr: usize, hostile: bool) -> usize {
    if V::N_VALUES && hostile && rng.chance(0.1) {
        // Wrapping: `nvr` may be a huge count (a NULL array claiming usize::MAX items).
        rng.pick(&[nvr.wrapping_add(1), nvr.saturating_sub(1)])
    } else {
        nvr
    }
}

fn get<V: Version>(rng: &mut Rng, table: &Table, ctx: &Context<'_>) -> (Call, Expect) {
    let hostile = ctx.hostile;
    let (ty, vrs) = vrs_for(rng, table, hostile, |_| true);
    let n_values = n_values::<V>(rng, vrs.len(), hostile);
    let null_values = hostile && rng.chance(0.05);
    let refused = vrs.len() > 0 && (vrs.is_null() || null_values)
        || n_values != vrs.len()
        || vrs
            .items()
            .iter()
            .any(|&vr| table.find(vr).is_none_or(|v| !V::accepts(ty, v.ty)));
    let call = Call::Get {
        ty,
        vrs,
        n_values,
        null_values,
    };
    (call, refused_if(refused))
}

fn set<V: Version>(rng: &mut Rng, table: &Table, ctx: &Context<'_>) -> (Call, Expect) {
    let hostile = ctx.hostile;
    let settable = ctx.belief.phase.settable();
    let (ty, vrs) = vrs_for(rng, table, hostile, |v| settable.is_some_and(|s| may_set(v, s).is_ok()));
    let n_values = n_values::<V>(rng, vrs.len(), hostile);
    let null_values = vrs.is_null() || hostile && rng.chance(0.05);
    let mut refused = n_values != vrs.len() || null_values && vrs.len() > 0;
    // Value i goes to vrs[i]; values past the value references (a wrong nValues) to nothing.
    let len = if vrs.is_null() { 0 } else { vrs.len().max(n_values) };
    let scalars: Vec<Scalar> = (0..len)
        .map(|i| {
            let var = vrs
                .items()
                .get(i)
                .map(|&vr| table.find(vr).filter(|v| V::accepts(ty, v.ty)));
            let wild = hostile && rng.chance(0.5);
            let value = match (ty, var.flatten()) {
                (Ty::Boolean, _) => Scalar::Bool(rng.pick(&[0, 1, 1, 0, 2, 255])),
                (Ty::Float64, Some(v)) => Scalar::Float(float(rng, v, table.start_of(v), wild)),
                (Ty::Float64, None) => Scalar::Float(rng.pick(&EXTREME)),
                (Ty::Int32, v) => Scalar::Int(i64::from(
                    v.map_or(rng.next() as i32, |v| integer(rng, v, table.start_of(v), wild) as i32),
                )),
                (Ty::Enumeration, v) => Scalar::Int(V::enum_passed(
                    v.map_or(rng.next() as i64, |v| integer(rng, v, table.start_of(v), wild)),
                )),
            };
            if let Some(var) = var {
                refused |= var.is_none_or(|v| out_of_range(v, value));
            }
            value
        })
        .collect();
    let values = match ty {
        Ty::Float64 => Values::Float64(scalars.iter().map(|s| s.float()).collect()),
        Ty::Int32 => Values::Int32(scalars.iter().map(|s| s.int() as i32).collect()),
        Ty::Enumeration => Values::Enumeration(scalars.iter().map(|s| s.int()).collect()),
        Ty::Boolean => Values::Boolean(scalars.iter().map(|s| s.int() as u8).collect()),
    };
    let call = Call::Set {
        vrs,
        values,
        n_values,
        null_values,
    };
    (call, refused_if(refused))
}

fn life_cycle<V: Version>(rng: &mut Rng, table: &Table, ctx: &Context<'_>) -> (Call, Expect) {
    let enter = |rng: &mut Rng, hostile: bool| {
        let start = if hostile {
            rng.pick(&[table.start_time, -1.0, 1e300, f64::NAN, f64::INFINITY])
        } else {
            rng.pick(&[table.start_time, table.start_time, 0.0, 1.0, 1000.0])
        };
        let stop = match rng.below(if hostile { 5 } else { 3 }) {
            0 => Some(start + table.step * (1 + rng.below(8)) as f64),
            1 | 2 => None,
            3 => Some(start - 1.0),
            _ => Some(rng.pick(&[f64::NAN, f64::INFINITY])),
        };
        let refused = !start.is_finite() || stop.is_some_and(|s| !(s.is_finite() && s >= start));
        (
            Call::EnterInitialization(Experiment { start, stop }),
            refused_if(refused),
        )
    };
    if ctx.hostile {
        return match rng.below(4) {
            0 => enter(rng, true),
            1 => (Call::ExitInitialization, Expect::Any),
            2 => (Call::Terminate, Expect::Any),
            _ => (Call::Reset, Expect::Any),
        };
    }
    match ctx.belief.phase {
        Phase::Instantiated => enter(rng, false),
        Phase::Initialization => (Call::ExitInitialization, Expect::Any),
        Phase::Step if rng.chance(0.1) => (Call::Terminate, Expect::Any),
        Phase::Step => step::<V>(rng, table, ctx),
        _ => (Call::Reset, Expect::Any),
    }
}

/// A state pointer: a live one when well-formed (if there is one), anything when hostile.
fn state_ref(rng: &mut Rng, ctx: &Context<'_>) -> StateRef {
    if !ctx.hostile && ctx.live > 0 {
        return StateRef::Live(rng.below(ctx.live));
    }
    match rng.below(6) {
        0 | 1 if ctx.live > 0 => StateRef::Live(rng.below(ctx.live)),
        2 if ctx.stale > 0 => StateRef::Stale(rng.below(ctx.stale)),
        3 => StateRef::Sibling,
        4 => StateRef::Wild(rng.pick(&[8, 0x1000, 0x1001, usize::MAX & !7])),
        _ => StateRef::Null,
    }
}

/// The most FMU states a run holds: beyond, getFMUState overwrites one.
pub(super) const MAX_STATES: usize = 16;

fn get_state(rng: &mut Rng, ctx: &Context<'_>) -> (Call, Expect) {
    if ctx.live >= MAX_STATES {
        let i = rng.below(ctx.live);
        return (Call::GetState(Slot::Overwrite(StateRef::Live(i))), Expect::Accepted);
    }
    if !ctx.hostile || rng.chance(0.5) {
        return (Call::GetState(Slot::Fresh), Expect::Accepted);
    }
    match state_ref(rng, ctx) {
        StateRef::Null => (Call::GetState(Slot::Null), Expect::Refused),
        r @ StateRef::Live(_) => (Call::GetState(Slot::Overwrite(r)), Expect::Accepted),
        r => (Call::GetState(Slot::Overwrite(r)), Expect::Refused),
    }
}

fn serialize(rng: &mut Rng, ctx: &Context<'_>) -> (Call, Expect) {
    let state = state_ref(rng, ctx);
    let buffer = match rng.below(if ctx.hostile { 4 } else { 1 }) {
        0 | 1 => Buffer::Exact,
        2 => Buffer::TooSmall,
        _ => Buffer::Null(null_count(rng)),
    };
    let accepted = matches!(state, StateRef::Live(_)) && matches!(buffer, Buffer::Exact);
    (Call::Serialize { state, buffer }, accepted_if(accepted))
}

/// Where the model tag sits in a serialized state: after the 8-byte magic and the 4-byte format.
const TAG_AT: usize = 12;

fn deserialize(rng: &mut Rng, ctx: &Context<'_>) -> (Call, Expect) {
    let origin = match ctx.saved.len() {
        0 => None,
        n => Some(rng.below(n)),
    };
    let real = origin.map(|i| &ctx.saved[i].0);
    let from = match (ctx.hostile, real) {
        (false, Some(_)) => Bytes::Intact,
        (_, None) => rng.pick(&[Bytes::Random, Bytes::Null]),
        (true, Some(_)) => rng.pick(&[
            Bytes::Intact,
            Bytes::Random,
            Bytes::Truncated,
            Bytes::Flipped,
            Bytes::Flipped,
            Bytes::Flipped,
            Bytes::OtherModel,
            Bytes::Null,
        ]),
    };
    let real = real.cloned().unwrap_or_default();
    let bytes = match from {
        Bytes::Intact => Array::Items(real),
        Bytes::Random => {
            let n = rng.below(2 * real.len().max(150) + 1);
            Array::Items(rng.bytes(n))
        }
        Bytes::Truncated => Array::Items(real[..rng.below(real.len())].to_vec()),
        Bytes::Flipped => {
            let mut b = real;
            if rng.chance(0.7) {
                for _ in 0..rng.pick(&[1, 1, 2, 3, 8]) {
                    let i = rng.below(b.len());
                    b[i] ^= 1 << rng.below(8);
                }
            } else {
                let from = rng.below(b.len());
                let tail = rng.bytes(b.len() - from);
                b[from..].copy_from_slice(&tail);
            }
            Array::Items(b)
        }
        Bytes::OtherModel => {
            let mut b = real;
            let tag = rng.bytes(16);
            b[TAG_AT..TAG_AT + 16].copy_from_slice(&tag);
            Array::Items(b)
        }
        Bytes::Null => Array::Null(null_count(rng)),
    };
    let expect = match from {
        Bytes::Intact => Expect::Accepted,
        Bytes::Flipped => Expect::Any,
        _ => Expect::Refused,
    };
    (Call::Deserialize { bytes, from, origin }, expect)
}

fn debug_logging(rng: &mut Rng, ctx: &Context<'_>) -> (Call, Expect) {
    if !ctx.hostile || rng.chance(0.5) {
        let categories = if rng.chance(0.2) {
            Categories::All
        } else {
            Categories::Status(rng.below(4) as u8)
        };
        return (Call::SetDebugLogging(categories), Expect::Any);
    }
    let categories = match rng.below(3) {
        0 => Categories::Unknown,
        1 => Categories::NullArray(null_count(rng)),
        _ => Categories::NullName,
    };
    (Call::SetDebugLogging(categories), Expect::Refused)
}

fn instantiate<V: Version>(rng: &mut Rng, ctx: &Context<'_>) -> (Call, Expect) {
    let flaw = if !ctx.hostile {
        Flaw::None
    } else {
        match rng.below(7) {
            0 => Flaw::None,
            1 => Flaw::WrongToken(rng.chance(0.5)),
            2 => Flaw::NullToken,
            3 => Flaw::NullName,
            4 => Flaw::EmptyName,
            _ => Flaw::Interface(rng.below(V::INTERFACES)),
        }
    };
    let callbacks = match rng.below(if ctx.hostile { 6 } else { 1 }) {
        0..=3 => Callbacks::Logger,
        4 => Callbacks::NoLogger,
        _ => Callbacks::Null,
    };
    let how = Instantiation {
        flaw,
        callbacks,
        logging_on: !ctx.hostile || rng.chance(0.8),
    };
    (Call::Instantiate(how), Expect::Any)
}

fn other<V: Version>(rng: &mut Rng, table: &Table) -> (Call, Expect) {
    let vrs = if rng.chance(0.2) {
        Array::Null(null_count(rng))
    } else {
        Array::Items((0..rng.below(3)).map(|_| table.any_vr(rng)).collect())
    };
    let junk = Junk {
        vrs,
        x: rng.pick(&[0.0, 1.0, -1.0, f64::NAN, f64::INFINITY, 1e300]),
        kind: rng.pick(&[0, 1, 2, 3, 4, -1, 99]),
    };
    let which = rng.below(V::OTHERS);
    (Call::Other { which, junk }, Expect::Any)
}
