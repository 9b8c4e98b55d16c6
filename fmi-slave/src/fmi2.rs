//! The FMI 2.0 co-simulation entry points' bodies, generic over the model. Each has exactly
//! the C signature of its `fmi2Functions.h` counterpart; [`crate::export_fmu!`] exports one
//! `#[no_mangle]` function per body that only forwards.
//!
//! # Safety (all functions)
//! The FMI 2.0 calling rules: pointers are NULL or valid for the counts passed, strings are
//! NUL-terminated, `c` is NULL or a live component of this library for model `M`, FMU state
//! pointers are NULL or were created by this library for `M`.

use std::ffi::c_char;

use crate::common::{self, c_str, out_one};
use crate::instance::{
    call, instantiate_guarded, Entry, Failure, Float64, Fmi2Boolean, Fmi2Integer, Instance, Logger, Sink, Status,
};
use crate::model::Model;
use crate::state::fmi2 as rules;
use crate::sys::fmi2::*;
use crate::xml::FmiVersion;

fn st(s: Status) -> fmi2Status {
    s as fmi2Status
}

fn bool2(b: fmi2Boolean) -> bool {
    b != 0
}

/// `fmi2GetTypesPlatform`.
pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: CoSimulation only; NULL `functions` or logger gives NULL.
///
/// # Safety
/// See the module documentation.
pub unsafe fn instantiate<M: Model>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    _resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    instantiate_guarded(|| {
        // SAFETY: `functions` is NULL or points to the importer's callback struct.
        let functions = unsafe { functions.as_ref() }?;
        let logger = functions.logger?;
        let sink = Sink::new(Logger::Fmi2(logger, functions.componentEnvironment), "?");
        let precondition = if fmu_type == fmi2Type_fmi2CoSimulation {
            Ok(())
        } else {
            Err(format!(
                "fmuType {fmu_type} is not supported: this FMU implements CoSimulation only"
            ))
        };
        // SAFETY: the strings are NULL or NUL-terminated (FMI contract).
        let (name, token) = unsafe { (c_str(instance_name), c_str(guid)) };
        Instance::<M>::create(FmiVersion::V2, sink, name, token, bool2(logging_on), precondition)
    })
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn free_instance<M: Model>(c: fmi2Component) {
    // SAFETY: forwarded contract.
    unsafe { crate::instance::free::<M>(c) }
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_debug_logging<M: Model>(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::set_debug_logging::<M>(c, &rules::SET_DEBUG_LOGGING, bool2(logging_on), n, categories) })
}

/// `fmi2SetupExperiment`: takes the start time and, if defined, the stop time (doStep past it
/// is an Error); the tolerance is not used.
///
/// # Safety
/// See the module documentation.
pub unsafe fn setup_experiment<M: Model>(
    c: fmi2Component,
    tolerance_defined: fmi2Boolean,
    tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    let args = format_args!(
        "toleranceDefined={tolerance_defined}, tolerance={tolerance}, startTime={start_time}, \
         stopTimeDefined={stop_time_defined}, stopTime={stop_time}"
    );
    let rule = &rules::SETUP_EXPERIMENT;
    // SAFETY: forwarded contract.
    st(unsafe {
        call(c, Entry { rule, args }, |inst: &mut Instance<M>| {
            inst.set_experiment(start_time, bool2(stop_time_defined).then_some(stop_time))
        })
    })
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn enter_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe {
        common::simple(c, &rules::ENTER_INITIALIZATION_MODE, |inst: &mut Instance<M>| {
            inst.enter(crate::state::State::InitializationMode);
            Ok(())
        })
    })
}

/// `fmi2ExitInitializationMode`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn exit_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::exit_initialization_mode::<M>(c, &rules::EXIT_INITIALIZATION_MODE) })
}

/// `fmi2Terminate`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::terminate::<M>(c, &rules::TERMINATE) })
}

/// `fmi2Reset`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::reset::<M>(c, &rules::RESET) })
}

/// `fmi2GetReal`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::get::<M, Float64>(c, &rules::GET_REAL, vr, nvr, value, nvr) })
}

/// `fmi2GetInteger` (Int32 and enumeration variables).
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::get::<M, Fmi2Integer>(c, &rules::GET_INTEGER, vr, nvr, value, nvr) })
}

/// `fmi2GetBoolean`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::get::<M, Fmi2Boolean>(c, &rules::GET_BOOLEAN, vr, nvr, value, nvr) })
}

/// `fmi2GetString`: the models have no String variables.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::no_such_type::<M>(c, &rules::GET_STRING, vr, nvr, "String") })
}

/// `fmi2SetReal`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::set::<M, Float64>(c, &rules::SET_REAL, vr, nvr, value, nvr) })
}

/// `fmi2SetInteger` (Int32 and enumeration variables).
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::set::<M, Fmi2Integer>(c, &rules::SET_INTEGER, vr, nvr, value, nvr) })
}

/// `fmi2SetBoolean`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::set::<M, Fmi2Boolean>(c, &rules::SET_BOOLEAN, vr, nvr, value, nvr) })
}

/// `fmi2SetString`: the models have no String variables.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *const fmi2String,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::no_such_type::<M>(c, &rules::SET_STRING, vr, nvr, "String") })
}

/// `fmi2GetFMUstate`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::get_fmu_state::<M>(c, &rules::GET_FMU_STATE, state) })
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::set_fmu_state::<M>(c, &rules::SET_FMU_STATE, state) })
}

/// `fmi2FreeFMUstate`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::free_fmu_state::<M>(c, &rules::FREE_FMU_STATE, state) })
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::serialized_size::<M>(c, &rules::SERIALIZED_FMU_STATE_SIZE, state, size) })
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    buffer: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe {
        common::serialize::<M, fmi2Byte>(c, &rules::SERIALIZE_FMU_STATE, state, buffer, size, |b| b as fmi2Byte)
    })
}

/// `fmi2DeSerializeFMUstate`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    buffer: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe {
        common::deserialize::<M, fmi2Byte>(c, &rules::DESERIALIZE_FMU_STATE, buffer, size, state, |b| b as u8)
    })
}

/// `fmi2GetDirectionalDerivative`: not provided.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_directional_derivative<M: Model>(
    c: fmi2Component,
    _unknowns: *const fmi2ValueReference,
    _n_unknowns: usize,
    _knowns: *const fmi2ValueReference,
    _n_knowns: usize,
    _dv_known: *const fmi2Real,
    _dv_unknown: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe {
        common::unsupported::<M>(
            c,
            &rules::GET_DIRECTIONAL_DERIVATIVE,
            "providesDirectionalDerivative=\"false\"",
        )
    })
}

/// `fmi2SetRealInputDerivatives`: not provided.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_real_input_derivatives<M: Model>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::unsupported::<M>(c, &rules::SET_REAL_INPUT_DERIVATIVES, "canInterpolateInputs=\"false\"") })
}

/// `fmi2GetRealOutputDerivatives`: not provided.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_real_output_derivatives<M: Model>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::unsupported::<M>(c, &rules::GET_REAL_OUTPUT_DERIVATIVES, "maxOutputDerivativeOrder=\"0\"") })
}

/// `fmi2DoStep`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn do_step<M: Model>(c: fmi2Component, t: fmi2Real, h: fmi2Real, no_set_prior: fmi2Boolean) -> fmi2Status {
    let args = format_args!(
        "currentCommunicationPoint={t}, communicationStepSize={h}, \
         noSetFMUStatePriorToCurrentPoint={no_set_prior}"
    );
    let rule = &rules::DO_STEP;
    // SAFETY: forwarded contract.
    st(unsafe { call(c, Entry { rule, args }, |inst: &mut Instance<M>| inst.do_step(t, h)) })
}

/// `fmi2CancelStep`: only legal while an asynchronous step is pending, which never happens.
///
/// # Safety
/// See the module documentation.
pub unsafe fn cancel_step<M: Model>(c: fmi2Component) -> fmi2Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::simple(c, &rules::CANCEL_STEP, |_: &mut Instance<M>| Ok(())) })
}

/// The status queries: steps are never asynchronous, so only `fmi2LastSuccessfulTime`
/// (Real) and `fmi2Terminated` (Boolean, always false) are answered; the rest is Discard.
///
/// # Safety
/// See the module documentation.
unsafe fn status_query<M: Model, T>(
    c: fmi2Component,
    rule: &crate::state::Rule,
    kind: fmi2StatusKind,
    value: *mut T,
    answer: impl FnOnce(&Instance<M>, fmi2StatusKind) -> Option<T>,
) -> fmi2Status {
    let args = format_args!("s={kind}");
    // SAFETY: forwarded contract.
    st(unsafe {
        call(c, Entry { rule, args }, |inst: &mut Instance<M>| {
            let slot = out_one(value, "value")?;
            *slot =
                answer(inst, kind).ok_or_else(|| Failure::Discard(format!("status kind {kind} is not provided")))?;
            Ok(())
        })
    })
}

/// `fmi2GetStatus`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_status<M: Model>(c: fmi2Component, kind: fmi2StatusKind, value: *mut fmi2Status) -> fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { status_query::<M, _>(c, &rules::GET_STATUS, kind, value, |_, _| None) }
}

/// `fmi2GetRealStatus`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_real_status<M: Model>(c: fmi2Component, kind: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        status_query::<M, _>(c, &rules::GET_REAL_STATUS, kind, value, |inst, k| {
            (k == fmi2StatusKind_fmi2LastSuccessfulTime).then(|| inst.time())
        })
    }
}

/// `fmi2GetIntegerStatus`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_integer_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { status_query::<M, _>(c, &rules::GET_INTEGER_STATUS, kind, value, |_, _| None) }
}

/// `fmi2GetBooleanStatus`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_boolean_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        status_query::<M, _>(c, &rules::GET_BOOLEAN_STATUS, kind, value, |_, k| {
            (k == fmi2StatusKind_fmi2Terminated).then_some(0)
        })
    }
}

/// `fmi2GetStringStatus`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_string_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { status_query::<M, _>(c, &rules::GET_STRING_STATUS, kind, value, |_, _| None) }
}
