//! The two C APIs behind one interface: what the fuzzer calls, in each version's own C types
//! and signatures ([`Fmi2`], [`Fmi3`]). Everything else of the fuzzer is shared.
//!
//! # Safety (all `unsafe fn`s of [`Version`])
//! The caller passes what the FMI calling rules require and the FMU cannot check: `c` is a
//! live instance created through `api` in this version (or, for the instantiate function, no
//! instance), every non-NULL array pointer is valid for its count, state pointers are NULL,
//! states of `api`'s FMU or pointers the FMU only compares (freed or made-up ones are
//! never dereferenced by the layer), and `log` outlives the instances it was passed to.

use std::cell::Cell;
use std::ffi::{c_char, c_void};
use std::ptr::{null, null_mut};

use super::call::{Array, Callbacks, Experiment, Flaw, Instantiation, Junk, Ty};
use super::log::{log3, Log};
use crate::api::Functions;
use crate::model::VarType;
use crate::sys::{fmi2::*, fmi3::*};
use crate::xml::FmiVersion;

/// An FMU's function table that counts the calls made through it.
pub(super) struct Api {
    functions: Functions,
    calls: Cell<u64>,
}

impl Api {
    /// Counts calls of `functions`.
    pub fn new(functions: Functions) -> Self {
        Api {
            functions,
            calls: Cell::new(0),
        }
    }

    /// The table, for exactly one call.
    fn f(&self) -> &Functions {
        self.calls.set(self.calls.get() + 1);
        &self.functions
    }

    /// The calls made so far.
    pub fn calls(&self) -> u64 {
        self.calls.get()
    }
}

/// One FMI version's API as the fuzzer calls it (see the module documentation for the
/// safety contract of the `unsafe fn`s).
pub(super) trait Version {
    /// The version.
    const VERSION: FmiVersion;
    /// Whether get and set take nValues besides nValueReferences.
    const N_VALUES: bool;
    /// Whether doStep has output arguments.
    const STEP_OUTPUTS: bool;
    /// Whether instantiate needs a logger.
    const NEEDS_LOGGER: bool;
    /// The number of unsupported ways to instantiate ([`Flaw::Interface`]).
    const INTERFACES: usize;
    /// The number of other functions ([`Version::other`]).
    const OTHERS: usize;
    /// The C boolean.
    type Bool: Copy + Default;
    /// The C type enumerations are accessed as.
    type Enum: Copy + Default;
    /// The byte of serialized states.
    type Byte: Copy + Default;

    /// A boolean byte as the C boolean (FMI 2.0 sign-extends, so 255 is -1).
    fn bool_c(b: u8) -> Self::Bool;
    /// A C boolean read back, as an integer.
    fn bool_raw(b: Self::Bool) -> i64;
    /// An enumeration value as the FMU receives it through [`Version::Enum`].
    fn enum_passed(n: i64) -> i64;
    /// An enumeration value (already [`Version::enum_passed`]) as the C type.
    fn enum_c(n: i64) -> Self::Enum;
    /// A C enumeration value read back.
    fn enum_raw(e: Self::Enum) -> i64;
    /// A byte as the C byte.
    fn byte_c(b: u8) -> Self::Byte;
    /// A C byte as a byte.
    fn byte_raw(b: Self::Byte) -> u8;
    /// Whether the get/set functions for `op` reach variables of type `ty`.
    fn accepts(op: Ty, ty: VarType) -> bool;

    /// Instantiates as `how` says; `loggingOn` and the callbacks from `how`, the logger
    /// reporting to `log`.
    unsafe fn instantiate(
        api: &Api,
        how: &Instantiation,
        name: *const c_char,
        token: *const c_char,
        log: &Log,
    ) -> *mut c_void;
    /// freeInstance.
    unsafe fn free_instance(api: &Api, c: *mut c_void);
    /// setDebugLogging.
    unsafe fn set_debug_logging(api: &Api, c: *mut c_void, on: bool, n: usize, names: *const *const c_char) -> u32;
    /// FMI 2.0: setupExperiment and, if that was OK, enterInitializationMode; FMI 3.0:
    /// enterInitializationMode.
    unsafe fn enter_initialization(api: &Api, c: *mut c_void, e: Experiment) -> u32;
    /// exitInitializationMode.
    unsafe fn exit_initialization(api: &Api, c: *mut c_void) -> u32;
    /// terminate.
    unsafe fn terminate(api: &Api, c: *mut c_void) -> u32;
    /// reset.
    unsafe fn reset(api: &Api, c: *mut c_void) -> u32;
    /// doStep (`null_outputs`: FMI 3.0's output pointers NULL).
    unsafe fn do_step(api: &Api, c: *mut c_void, t: f64, h: f64, null_outputs: bool) -> u32;
    /// Get Float64.
    unsafe fn get_float64(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: *mut f64, n: usize) -> u32;
    /// Get Int32.
    unsafe fn get_int32(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: *mut i32, n: usize) -> u32;
    /// Get enumerations.
    unsafe fn get_enum(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: *mut Self::Enum, n: usize) -> u32;
    /// Get Boolean.
    unsafe fn get_boolean(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: *mut Self::Bool, n: usize) -> u32;
    /// Set Float64.
    unsafe fn set_float64(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: *const f64, n: usize) -> u32;
    /// Set Int32.
    unsafe fn set_int32(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: *const i32, n: usize) -> u32;
    /// Set enumerations.
    unsafe fn set_enum(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: *const Self::Enum, n: usize) -> u32;
    /// Set Boolean.
    unsafe fn set_boolean(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: *const Self::Bool, n: usize)
        -> u32;
    /// getFMUState.
    unsafe fn get_fmu_state(api: &Api, c: *mut c_void, s: *mut *mut c_void) -> u32;
    /// setFMUState.
    unsafe fn set_fmu_state(api: &Api, c: *mut c_void, s: *mut c_void) -> u32;
    /// freeFMUState.
    unsafe fn free_fmu_state(api: &Api, c: *mut c_void, s: *mut *mut c_void) -> u32;
    /// serializedFMUStateSize.
    unsafe fn serialized_size(api: &Api, c: *mut c_void, s: *mut c_void, size: *mut usize) -> u32;
    /// serializeFMUState.
    unsafe fn serialize(api: &Api, c: *mut c_void, s: *mut c_void, b: *mut Self::Byte, n: usize) -> u32;
    /// deserializeFMUState.
    unsafe fn deserialize(api: &Api, c: *mut c_void, b: *const Self::Byte, n: usize, s: *mut *mut c_void) -> u32;
    /// The `which`-th of the functions the fuzzer has no model of (those the FMU does not
    /// provide, status queries, the other version's functions on this instance), with `junk`
    /// for every argument: arrays as long as its count, or NULL.
    unsafe fn other(api: &Api, c: *mut c_void, which: usize, junk: &Junk) -> u32;
}

/// A zeroed scratch array for [`Version::other`]: as long as the junk's value references,
/// NULL if they are.
struct Scratch<T>(Vec<T>, bool);

impl<T: Clone> Scratch<T> {
    fn new(junk: &Junk, fill: T) -> Self {
        Scratch(vec![fill; junk.vrs.items().len()], matches!(junk.vrs, Array::Null(_)))
    }

    fn ptr(&mut self) -> *mut T {
        if self.1 {
            null_mut()
        } else {
            self.0.as_mut_ptr()
        }
    }
}

/// A pointer to one output value: NULL if the junk's value references are.
fn one<T>(junk: &Junk, p: *mut T) -> *mut T {
    if matches!(junk.vrs, Array::Null(_)) {
        null_mut()
    } else {
        p
    }
}

/// The first value reference of the junk (or its kind), for functions that take one.
fn first_vr(junk: &Junk) -> u32 {
    junk.vrs.items().first().copied().unwrap_or(junk.kind as u32)
}

/// Methods that pass their arguments to the C function unchanged.
macro_rules! forward {
    ($($method:ident => $function:ident ($($arg:ident : $ty:ty),*) $(-> $ret:ty)?;)*) => {$(
        unsafe fn $method(api: &Api, $($arg: $ty),*) $(-> $ret)? {
            // SAFETY: see the module documentation.
            unsafe { (api.f().$function)($($arg),*) }
        }
    )*};
}

/// FMI 2.0's get and set functions, which have no nValues (the values are as many as the value
/// references).
macro_rules! without_n_values {
    ($($method:ident => $function:ident ($values:ty);)*) => {$(
        unsafe fn $method(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: $values, _: usize) -> u32 {
            // SAFETY: see the module documentation.
            unsafe { (api.f().$function)(c, vr, nvr, x) }
        }
    )*};
}

/// FMI 2.0.
pub(super) struct Fmi2;

impl Version for Fmi2 {
    const VERSION: FmiVersion = FmiVersion::V2;
    const N_VALUES: bool = false;
    const STEP_OUTPUTS: bool = false;
    const NEEDS_LOGGER: bool = true;
    const INTERFACES: usize = 2;
    const OTHERS: usize = 15;
    type Bool = fmi2Boolean;
    type Enum = fmi2Integer;
    type Byte = fmi2Byte;

    fn bool_c(b: u8) -> fmi2Boolean {
        fmi2Boolean::from(b as i8)
    }
    fn bool_raw(b: fmi2Boolean) -> i64 {
        i64::from(b)
    }
    fn enum_passed(n: i64) -> i64 {
        i64::from(n as i32)
    }
    fn enum_c(n: i64) -> fmi2Integer {
        n as fmi2Integer
    }
    fn enum_raw(e: fmi2Integer) -> i64 {
        i64::from(e)
    }
    fn byte_c(b: u8) -> fmi2Byte {
        b as fmi2Byte
    }
    fn byte_raw(b: fmi2Byte) -> u8 {
        b as u8
    }
    fn accepts(op: Ty, ty: VarType) -> bool {
        match op {
            Ty::Float64 => ty == VarType::Float64,
            Ty::Int32 | Ty::Enumeration => matches!(ty, VarType::Int32 | VarType::Enumeration(_)),
            Ty::Boolean => ty == VarType::Boolean,
        }
    }

    unsafe fn instantiate(
        api: &Api,
        how: &Instantiation,
        name: *const c_char,
        token: *const c_char,
        log: &Log,
    ) -> *mut c_void {
        let functions: *const fmi2CallbackFunctions = match how.callbacks {
            Callbacks::Logger => &log.fmi2,
            Callbacks::NoLogger => &log.fmi2_silent,
            Callbacks::Null => null(),
        };
        let fmu_type = match how.flaw {
            Flaw::Interface(0) => fmi2Type_fmi2ModelExchange,
            Flaw::Interface(_) => 7,
            _ => fmi2Type_fmi2CoSimulation,
        };
        // SAFETY: see the module documentation.
        unsafe { (api.f().fmi2Instantiate)(name, fmu_type, token, null(), functions, 0, i32::from(how.logging_on)) }
    }

    unsafe fn set_debug_logging(api: &Api, c: *mut c_void, on: bool, n: usize, names: *const *const c_char) -> u32 {
        // SAFETY: see the module documentation.
        unsafe { (api.f().fmi2SetDebugLogging)(c, i32::from(on), n, names) }
    }

    unsafe fn enter_initialization(api: &Api, c: *mut c_void, e: Experiment) -> u32 {
        let (defined, stop) = (i32::from(e.stop.is_some()), e.stop.unwrap_or(0.0));
        // SAFETY: see the module documentation.
        unsafe {
            let status = (api.f().fmi2SetupExperiment)(c, 0, 0.0, e.start, defined, stop);
            if status != fmi2Status_fmi2OK {
                return status;
            }
            (api.f().fmi2EnterInitializationMode)(c)
        }
    }

    unsafe fn do_step(api: &Api, c: *mut c_void, t: f64, h: f64, _null_outputs: bool) -> u32 {
        // SAFETY: see the module documentation.
        unsafe { (api.f().fmi2DoStep)(c, t, h, 1) }
    }

    without_n_values! {
        get_float64 => fmi2GetReal(*mut f64);
        get_int32 => fmi2GetInteger(*mut i32);
        get_enum => fmi2GetInteger(*mut i32);
        get_boolean => fmi2GetBoolean(*mut i32);
        set_float64 => fmi2SetReal(*const f64);
        set_int32 => fmi2SetInteger(*const i32);
        set_enum => fmi2SetInteger(*const i32);
        set_boolean => fmi2SetBoolean(*const i32);
    }

    forward! {
        free_instance => fmi2FreeInstance(c: *mut c_void);
        exit_initialization => fmi2ExitInitializationMode(c: *mut c_void) -> u32;
        terminate => fmi2Terminate(c: *mut c_void) -> u32;
        reset => fmi2Reset(c: *mut c_void) -> u32;
        get_fmu_state => fmi2GetFMUstate(c: *mut c_void, s: *mut *mut c_void) -> u32;
        set_fmu_state => fmi2SetFMUstate(c: *mut c_void, s: *mut c_void) -> u32;
        free_fmu_state => fmi2FreeFMUstate(c: *mut c_void, s: *mut *mut c_void) -> u32;
        serialized_size => fmi2SerializedFMUstateSize(c: *mut c_void, s: *mut c_void, size: *mut usize) -> u32;
        serialize => fmi2SerializeFMUstate(c: *mut c_void, s: *mut c_void, b: *mut fmi2Byte, n: usize) -> u32;
        deserialize => fmi2DeSerializeFMUstate(c: *mut c_void, b: *const fmi2Byte, n: usize, s: *mut *mut c_void)
            -> u32;
    }

    unsafe fn other(api: &Api, c: *mut c_void, which: usize, junk: &Junk) -> u32 {
        let (vr, n) = (junk.vrs.ptr(), junk.vrs.len());
        let mut reals = Scratch::new(junk, junk.x);
        let mut more = Scratch::new(junk, junk.x);
        let mut orders = Scratch::new(junk, junk.kind);
        let mut strings = Scratch::new(junk, c"fuzz".as_ptr());
        let kind = junk.kind as fmi2StatusKind;
        let (mut status, mut real, mut int, mut string) = (0, 0.0, 0, null());
        let (mut b0, mut b1, mut b2) = (false, false, false);
        // SAFETY: see the module documentation; every array is as long as its count, or NULL.
        unsafe {
            match which {
                0 => (api.f().fmi2GetString)(c, vr, n, strings.ptr()),
                1 => (api.f().fmi2SetString)(c, vr, n, strings.ptr()),
                2 => (api.f().fmi2GetDirectionalDerivative)(c, vr, n, vr, n, reals.ptr(), more.ptr()),
                3 => (api.f().fmi2SetRealInputDerivatives)(c, vr, n, orders.ptr(), reals.ptr()),
                4 => (api.f().fmi2GetRealOutputDerivatives)(c, vr, n, orders.ptr(), reals.ptr()),
                5 => (api.f().fmi2CancelStep)(c),
                6 => (api.f().fmi2GetStatus)(c, kind, one(junk, &mut status)),
                7 => (api.f().fmi2GetRealStatus)(c, kind, one(junk, &mut real)),
                8 => (api.f().fmi2GetIntegerStatus)(c, kind, one(junk, &mut int)),
                9 => (api.f().fmi2GetBooleanStatus)(c, kind, one(junk, &mut int)),
                10 => (api.f().fmi2GetStringStatus)(c, kind, one(junk, &mut string)),
                11 => (api.f().fmi2SetupExperiment)(c, 1, junk.x, junk.x, 1, junk.x),
                12 => (api.f().fmi3Reset)(c),
                13 => (api.f().fmi3DoStep)(c, junk.x, junk.x, false, &mut b0, &mut b1, &mut b2, &mut real),
                _ => (api.f().fmi3GetFloat64)(c, vr, n, reals.ptr(), n),
            }
        }
    }
}

/// FMI 3.0.
pub(super) struct Fmi3;

impl Version for Fmi3 {
    const VERSION: FmiVersion = FmiVersion::V3;
    const N_VALUES: bool = true;
    const STEP_OUTPUTS: bool = true;
    const NEEDS_LOGGER: bool = false;
    const INTERFACES: usize = 5;
    const OTHERS: usize = 53;
    /// fmi3Boolean is a C `bool`; the fuzzer passes bytes, 2 and 255 included (the FMU reads
    /// the byte), and the pointers are cast.
    type Bool = u8;
    type Enum = fmi3Int64;
    type Byte = fmi3Byte;

    fn bool_c(b: u8) -> u8 {
        b
    }
    fn bool_raw(b: u8) -> i64 {
        i64::from(b)
    }
    fn enum_passed(n: i64) -> i64 {
        n
    }
    fn enum_c(n: i64) -> fmi3Int64 {
        n
    }
    fn enum_raw(e: fmi3Int64) -> i64 {
        e
    }
    fn byte_c(b: u8) -> u8 {
        b
    }
    fn byte_raw(b: u8) -> u8 {
        b
    }
    fn accepts(op: Ty, ty: VarType) -> bool {
        match op {
            Ty::Float64 => ty == VarType::Float64,
            Ty::Int32 => ty == VarType::Int32,
            Ty::Enumeration => matches!(ty, VarType::Enumeration(_)),
            Ty::Boolean => ty == VarType::Boolean,
        }
    }

    unsafe fn instantiate(
        api: &Api,
        how: &Instantiation,
        name: *const c_char,
        token: *const c_char,
        log: &Log,
    ) -> *mut c_void {
        let logger: fmi3LogMessageCallback = match how.callbacks {
            Callbacks::Logger => Some(log3),
            Callbacks::NoLogger | Callbacks::Null => None,
        };
        let env = log.env();
        let unknown = [u32::MAX - 7];
        let (event_mode, required, n_required) = match how.flaw {
            Flaw::Interface(0) => (true, null(), 0),
            Flaw::Interface(1) => (false, unknown.as_ptr(), 1),
            Flaw::Interface(2) => (false, null(), usize::MAX),
            _ => (false, null(), 0),
        };
        // SAFETY: see the module documentation.
        unsafe {
            match how.flaw {
                Flaw::Interface(3) => {
                    (api.f().fmi3InstantiateModelExchange)(name, token, null(), false, how.logging_on, env, logger)
                }
                Flaw::Interface(4) => (api.f().fmi3InstantiateScheduledExecution)(
                    name,
                    token,
                    null(),
                    false,
                    how.logging_on,
                    env,
                    logger,
                    None,
                    None,
                    None,
                ),
                _ => (api.f().fmi3InstantiateCoSimulation)(
                    name,
                    token,
                    null(),
                    false,
                    how.logging_on,
                    event_mode,
                    false,
                    required,
                    n_required,
                    env,
                    logger,
                    None,
                ),
            }
        }
    }

    unsafe fn enter_initialization(api: &Api, c: *mut c_void, e: Experiment) -> u32 {
        // SAFETY: see the module documentation.
        unsafe {
            (api.f().fmi3EnterInitializationMode)(c, false, 0.0, e.start, e.stop.is_some(), e.stop.unwrap_or(0.0))
        }
    }

    unsafe fn do_step(api: &Api, c: *mut c_void, t: f64, h: f64, null_outputs: bool) -> u32 {
        let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
        let out = |p: *mut bool| if null_outputs { null_mut() } else { p };
        // SAFETY: see the module documentation; the outputs are NULL or locals.
        unsafe {
            (api.f().fmi3DoStep)(
                c,
                t,
                h,
                false,
                out(&mut event),
                out(&mut terminate),
                out(&mut early),
                if null_outputs { null_mut() } else { &mut last },
            )
        }
    }

    unsafe fn get_boolean(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: *mut u8, n: usize) -> u32 {
        // SAFETY: see the module documentation; the FMU writes the booleans as bytes 0 and 1.
        unsafe { (api.f().fmi3GetBoolean)(c, vr, nvr, x.cast(), n) }
    }

    unsafe fn set_boolean(api: &Api, c: *mut c_void, vr: *const u32, nvr: usize, x: *const u8, n: usize) -> u32 {
        // SAFETY: see the module documentation; the FMU reads the booleans as bytes.
        unsafe { (api.f().fmi3SetBoolean)(c, vr, nvr, x.cast(), n) }
    }

    forward! {
        free_instance => fmi3FreeInstance(c: *mut c_void);
        set_debug_logging => fmi3SetDebugLogging(c: *mut c_void, on: bool, n: usize, names: *const *const c_char)
            -> u32;
        exit_initialization => fmi3ExitInitializationMode(c: *mut c_void) -> u32;
        terminate => fmi3Terminate(c: *mut c_void) -> u32;
        reset => fmi3Reset(c: *mut c_void) -> u32;
        get_float64 => fmi3GetFloat64(c: *mut c_void, vr: *const u32, nvr: usize, x: *mut f64, n: usize) -> u32;
        get_int32 => fmi3GetInt32(c: *mut c_void, vr: *const u32, nvr: usize, x: *mut i32, n: usize) -> u32;
        get_enum => fmi3GetInt64(c: *mut c_void, vr: *const u32, nvr: usize, x: *mut i64, n: usize) -> u32;
        set_float64 => fmi3SetFloat64(c: *mut c_void, vr: *const u32, nvr: usize, x: *const f64, n: usize) -> u32;
        set_int32 => fmi3SetInt32(c: *mut c_void, vr: *const u32, nvr: usize, x: *const i32, n: usize) -> u32;
        set_enum => fmi3SetInt64(c: *mut c_void, vr: *const u32, nvr: usize, x: *const i64, n: usize) -> u32;
        get_fmu_state => fmi3GetFMUState(c: *mut c_void, s: *mut *mut c_void) -> u32;
        set_fmu_state => fmi3SetFMUState(c: *mut c_void, s: *mut c_void) -> u32;
        free_fmu_state => fmi3FreeFMUState(c: *mut c_void, s: *mut *mut c_void) -> u32;
        serialized_size => fmi3SerializedFMUStateSize(c: *mut c_void, s: *mut c_void, size: *mut usize) -> u32;
        serialize => fmi3SerializeFMUState(c: *mut c_void, s: *mut c_void, b: *mut u8, n: usize) -> u32;
        deserialize => fmi3DeserializeFMUState(c: *mut c_void, b: *const u8, n: usize, s: *mut *mut c_void) -> u32;
    }

    unsafe fn other(api: &Api, c: *mut c_void, which: usize, junk: &Junk) -> u32 {
        let (vr, n) = (junk.vrs.ptr(), junk.vrs.len());
        let f = || api.f();
        let mut reals = Scratch::new(junk, junk.x);
        let mut more = Scratch::new(junk, junk.x);
        let mut words = Scratch::new(junk, 0u64);
        let mut words2 = Scratch::new(junk, 0u64);
        let mut small = Scratch::new(junk, 0u32);
        let mut sizes = Scratch::new(junk, 0usize);
        let mut sizes2 = Scratch::new(junk, 0usize);
        let mut bytes = Scratch::new(junk, 0u8);
        let mut strings = Scratch::new(junk, c"fuzz".as_ptr());
        let mut binaries = Scratch::new(junk, c"".as_ptr().cast::<u8>());
        let mut orders = Scratch::new(junk, junk.kind);
        let (mut count, mut flags, mut real) = (0usize, [false; 5], 0.0);
        let (mut b0, mut b1, b2) = (false, false, false);
        let [f0, f1, f2, f3, f4] = &mut flags;
        let vr0 = first_vr(junk);
        // SAFETY: see the module documentation; every array is as long as its count, or NULL;
        // the boolean arrays are byte arrays of zeros (false).
        unsafe {
            match which {
                0 => (f().fmi3GetFloat32)(c, vr, n, Scratch::new(junk, 0f32).ptr(), n),
                1 => (f().fmi3SetFloat32)(c, vr, n, Scratch::new(junk, 0f32).ptr(), n),
                2 => (f().fmi3GetInt8)(c, vr, n, Scratch::new(junk, 0i8).ptr(), n),
                3 => (f().fmi3SetInt8)(c, vr, n, Scratch::new(junk, 0i8).ptr(), n),
                4 => (f().fmi3GetUInt8)(c, vr, n, bytes.ptr(), n),
                5 => (f().fmi3SetUInt8)(c, vr, n, bytes.ptr(), n),
                6 => (f().fmi3GetInt16)(c, vr, n, Scratch::new(junk, 0i16).ptr(), n),
                7 => (f().fmi3SetInt16)(c, vr, n, Scratch::new(junk, 0i16).ptr(), n),
                8 => (f().fmi3GetUInt16)(c, vr, n, Scratch::new(junk, 0u16).ptr(), n),
                9 => (f().fmi3SetUInt16)(c, vr, n, Scratch::new(junk, 0u16).ptr(), n),
                10 => (f().fmi3GetUInt32)(c, vr, n, small.ptr(), n),
                11 => (f().fmi3SetUInt32)(c, vr, n, small.ptr(), n),
                12 => (f().fmi3GetUInt64)(c, vr, n, words.ptr(), n),
                13 => (f().fmi3SetUInt64)(c, vr, n, words.ptr(), n),
                14 => (f().fmi3GetString)(c, vr, n, strings.ptr(), n),
                15 => (f().fmi3SetString)(c, vr, n, strings.ptr(), n),
                16 => (f().fmi3GetBinary)(c, vr, n, sizes.ptr(), binaries.ptr(), n),
                17 => (f().fmi3SetBinary)(c, vr, n, sizes.ptr(), binaries.ptr(), n),
                18 => (f().fmi3GetClock)(c, vr, n, bytes.ptr().cast()),
                19 => (f().fmi3SetClock)(c, vr, n, bytes.ptr().cast()),
                20 => (f().fmi3GetIntervalDecimal)(c, vr, n, reals.ptr(), small.ptr()),
                21 => (f().fmi3GetIntervalFraction)(c, vr, n, words.ptr(), words2.ptr(), small.ptr()),
                22 => (f().fmi3GetShiftDecimal)(c, vr, n, reals.ptr()),
                23 => (f().fmi3GetShiftFraction)(c, vr, n, words.ptr(), words2.ptr()),
                24 => (f().fmi3SetIntervalDecimal)(c, vr, n, reals.ptr()),
                25 => (f().fmi3SetIntervalFraction)(c, vr, n, words.ptr(), words2.ptr()),
                26 => (f().fmi3SetShiftDecimal)(c, vr, n, reals.ptr()),
                27 => (f().fmi3SetShiftFraction)(c, vr, n, words.ptr(), words2.ptr()),
                28 => (f().fmi3GetNumberOfVariableDependencies)(c, vr0, &mut count),
                29 => (f().fmi3GetVariableDependencies)(
                    c,
                    vr0,
                    sizes.ptr(),
                    small.ptr(),
                    sizes2.ptr(),
                    Scratch::new(junk, 0u32).ptr(),
                    n,
                ),
                30 => (f().fmi3GetDirectionalDerivative)(c, vr, n, vr, n, reals.ptr(), n, more.ptr(), n),
                31 => (f().fmi3GetAdjointDerivative)(c, vr, n, vr, n, reals.ptr(), n, more.ptr(), n),
                32 => (f().fmi3EnterConfigurationMode)(c),
                33 => (f().fmi3ExitConfigurationMode)(c),
                34 => (f().fmi3EnterEventMode)(c),
                35 => (f().fmi3EvaluateDiscreteStates)(c),
                36 => (f().fmi3UpdateDiscreteStates)(c, f0, f1, f2, f3, f4, &mut real),
                37 => (f().fmi3EnterContinuousTimeMode)(c),
                38 => (f().fmi3CompletedIntegratorStep)(c, true, &mut b0, &mut b1),
                39 => (f().fmi3SetTime)(c, junk.x),
                40 => (f().fmi3SetContinuousStates)(c, reals.ptr(), n),
                41 => (f().fmi3GetContinuousStateDerivatives)(c, reals.ptr(), n),
                42 => (f().fmi3GetEventIndicators)(c, reals.ptr(), n),
                43 => (f().fmi3GetContinuousStates)(c, reals.ptr(), n),
                44 => (f().fmi3GetNominalsOfContinuousStates)(c, reals.ptr(), n),
                45 => (f().fmi3GetNumberOfEventIndicators)(c, &mut count),
                46 => (f().fmi3GetNumberOfContinuousStates)(c, &mut count),
                47 => (f().fmi3EnterStepMode)(c),
                48 => (f().fmi3GetOutputDerivatives)(c, vr, n, orders.ptr(), reals.ptr(), n),
                49 => (f().fmi3ActivateModelPartition)(c, vr0, junk.x),
                50 => (f().fmi2Reset)(c),
                51 => (f().fmi2DoStep)(c, junk.x, junk.x, i32::from(b2)),
                _ => (f().fmi2GetReal)(c, vr, n, reals.ptr()),
            }
        }
    }
}
