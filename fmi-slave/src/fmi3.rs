//! The FMI 3.0 entry points' bodies, generic over the model. Each has exactly the C
//! signature of its `fmi3Functions.h` counterpart; [`crate::export_fmu!`] exports one
//! `#[no_mangle]` function per body that only forwards.
//!
//! # Safety (all functions)
//! The FMI 3.0 calling rules: pointers are NULL or valid for the counts passed, strings are
//! NUL-terminated, `instance` is NULL or a live instance of this library for model `M`, FMU
//! state pointers are NULL or were created by this library for `M`.

use std::ffi::c_char;

use crate::common::{self, c_str, out_one};
use crate::instance::{
    call, instantiate_guarded, Entry, Float64, Fmi3Boolean, Fmi3Int32, Fmi3Int64, Instance, Logger, Sink, Status,
};
use crate::model::Model;
use crate::state::fmi3 as rules;
use crate::state::State;
use crate::sys::fmi3::*;
use crate::xml::FmiVersion;

fn st(s: Status) -> fmi3Status {
    s as fmi3Status
}

/// `fmi3GetVersion`.
pub fn get_version() -> *const c_char {
    c"3.0".as_ptr()
}

/// `fmi3InstantiateModelExchange`: not supported, NULL (logged if a logger is given).
///
/// # Safety
/// See the module documentation.
pub unsafe fn instantiate_model_exchange<M: Model>(
    instance_name: fmi3String,
    _token: fmi3String,
    _resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> fmi3Instance {
    // SAFETY: forwarded contract.
    unsafe { refuse(instance_name, logging_on, environment, log_message, "ModelExchange") }
}

/// `fmi3InstantiateScheduledExecution`: not supported, NULL (logged if a logger is given).
///
/// # Safety
/// See the module documentation.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_scheduled_execution<M: Model>(
    instance_name: fmi3String,
    _token: fmi3String,
    _resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    _clock_update: fmi3ClockUpdateCallback,
    _lock: fmi3LockPreemptionCallback,
    _unlock: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    // SAFETY: forwarded contract.
    unsafe {
        refuse(
            instance_name,
            logging_on,
            environment,
            log_message,
            "ScheduledExecution",
        )
    }
}

/// Logs (if `logging_on`) that an interface type is not implemented.
///
/// # Safety
/// `instance_name` is NULL or NUL-terminated.
unsafe fn refuse(
    instance_name: fmi3String,
    logging_on: bool,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    kind: &str,
) -> fmi3Instance {
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // SAFETY: NULL or NUL-terminated by contract.
        let name = unsafe { c_str(instance_name) }.map(|n| n.to_string_lossy().into_owned());
        if let Some(f) = log_message {
            Sink::new(Logger::Fmi3(f, environment), name.as_deref().unwrap_or("?")).log_error_if(
                logging_on,
                &format!("fmi3Instantiate{kind}: not supported: this FMU implements CoSimulation only"),
            );
        }
    }));
    std::ptr::null_mut()
}

/// `fmi3InstantiateCoSimulation`. `eventModeUsed` must be false (`hasEventMode="false"`);
/// early return is never used; a NULL logMessage means no logging. The
/// requiredIntermediateVariables must be value references of the model (the FMU never calls
/// intermediateUpdate, `providesIntermediateUpdate="false"`, so they are only checked); NULL
/// with a count above 0, or an unknown value reference, refuses the instantiation.
///
/// # Safety
/// See the module documentation.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<M: Model>(
    instance_name: fmi3String,
    token: fmi3String,
    _resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    event_mode_used: fmi3Boolean,
    _early_return_allowed: fmi3Boolean,
    required_intermediate: *const fmi3ValueReference,
    n_required_intermediate: usize,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    _intermediate_update: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    instantiate_guarded(|| {
        let logger = match log_message {
            Some(f) => Logger::Fmi3(f, environment),
            None => Logger::None,
        };
        let precondition = if event_mode_used {
            Err("eventModeUsed=true, but the FMU has no event mode (hasEventMode=\"false\")".into())
        } else {
            // SAFETY: NULL or valid for `n_required_intermediate` reads (FMI contract).
            unsafe { common::input(required_intermediate, n_required_intermediate, "requiredIntermediateVariables") }
                .map_err(|_| {
                    format!("requiredIntermediateVariables is NULL, but nRequiredIntermediateVariables = {n_required_intermediate}")
                })
                .and_then(|vrs| match vrs.iter().find(|&&vr| M::VARIABLES.iter().all(|v| v.vr != vr)) {
                    Some(vr) => Err(format!("requiredIntermediateVariables: unknown value reference {vr}")),
                    None => Ok(()),
                })
        };
        // SAFETY: the strings are NULL or NUL-terminated (FMI contract).
        let (name, token) = unsafe { (c_str(instance_name), c_str(token)) };
        Instance::<M>::create(
            FmiVersion::V3,
            Sink::new(logger, "?"),
            name,
            token,
            logging_on,
            precondition,
        )
    })
}

/// `fmi3FreeInstance`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn free_instance<M: Model>(instance: fmi3Instance) {
    // SAFETY: forwarded contract.
    unsafe { crate::instance::free::<M>(instance) }
}

/// `fmi3SetDebugLogging`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_debug_logging<M: Model>(
    instance: fmi3Instance,
    logging_on: fmi3Boolean,
    n: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::set_debug_logging::<M>(instance, &rules::SET_DEBUG_LOGGING, logging_on, n, categories) })
}

/// `fmi3EnterInitializationMode`: takes the start time and, if defined, the stop time (doStep
/// past it is an Error); the tolerance is not used.
///
/// # Safety
/// See the module documentation.
pub unsafe fn enter_initialization_mode<M: Model>(
    instance: fmi3Instance,
    tolerance_defined: fmi3Boolean,
    tolerance: fmi3Float64,
    start_time: fmi3Float64,
    stop_time_defined: fmi3Boolean,
    stop_time: fmi3Float64,
) -> fmi3Status {
    let args = format_args!(
        "toleranceDefined={tolerance_defined}, tolerance={tolerance}, startTime={start_time}, \
         stopTimeDefined={stop_time_defined}, stopTime={stop_time}"
    );
    let rule = &rules::ENTER_INITIALIZATION_MODE;
    // SAFETY: forwarded contract.
    st(unsafe {
        call(instance, Entry { rule, args }, |inst: &mut Instance<M>| {
            inst.set_experiment(start_time, stop_time_defined.then_some(stop_time))?;
            inst.enter(State::InitializationMode);
            Ok(())
        })
    })
}

/// `fmi3ExitInitializationMode`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn exit_initialization_mode<M: Model>(instance: fmi3Instance) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::exit_initialization_mode::<M>(instance, &rules::EXIT_INITIALIZATION_MODE) })
}

/// `fmi3EnterConfigurationMode`: the FMU has no structural parameters.
///
/// # Safety
/// See the module documentation.
pub unsafe fn enter_configuration_mode<M: Model>(instance: fmi3Instance) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe {
        common::unsupported::<M>(
            instance,
            &rules::ENTER_CONFIGURATION_MODE,
            "the FMU has no structural parameters",
        )
    })
}

/// `fmi3Terminate`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn terminate<M: Model>(instance: fmi3Instance) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::terminate::<M>(instance, &rules::TERMINATE) })
}

/// `fmi3Reset`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn reset<M: Model>(instance: fmi3Instance) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::reset::<M>(instance, &rules::RESET) })
}

/// Get/Set functions of the types the models have.
macro_rules! typed_access {
    ($($get:ident, $set:ident => $grule:ident, $srule:ident, $access:ty, $c:ty;)*) => {$(
        #[doc = concat!("`", stringify!($grule), "` (see [`crate::state::fmi3`]).")]
        ///
        /// # Safety
        /// See the module documentation.
        pub unsafe fn $get<M: Model>(
            instance: fmi3Instance,
            vr: *const fmi3ValueReference,
            nvr: usize,
            values: *mut $c,
            n_values: usize,
        ) -> fmi3Status {
            // SAFETY: forwarded contract; the accessor's C type has the layout of `$c` (the same
            // type, or for fmi3Boolean its byte).
            st(unsafe { common::get::<M, $access>(instance, &rules::$grule, vr, nvr, values.cast(), n_values) })
        }

        #[doc = concat!("`", stringify!($srule), "` (see [`crate::state::fmi3`]).")]
        ///
        /// # Safety
        /// See the module documentation.
        pub unsafe fn $set<M: Model>(
            instance: fmi3Instance,
            vr: *const fmi3ValueReference,
            nvr: usize,
            values: *const $c,
            n_values: usize,
        ) -> fmi3Status {
            // SAFETY: as for the getter.
            st(unsafe { common::set::<M, $access>(instance, &rules::$srule, vr, nvr, values.cast(), n_values) })
        }
    )*};
}

typed_access! {
    get_float64, set_float64 => GET_FLOAT64, SET_FLOAT64, Float64, fmi3Float64;
    get_int32, set_int32 => GET_INT32, SET_INT32, Fmi3Int32, fmi3Int32;
    get_int64, set_int64 => GET_INT64, SET_INT64, Fmi3Int64, fmi3Int64;
    get_boolean, set_boolean => GET_BOOLEAN, SET_BOOLEAN, Fmi3Boolean, fmi3Boolean;
}

/// Get/Set functions (scalar signature) of types the models never have.
macro_rules! absent_access {
    ($($name:ident => $rule:ident, $ty:literal, $ptr:ty;)*) => {$(
        #[doc = concat!("`", stringify!($rule), "`: the model has no ", $ty, " variables.")]
        ///
        /// # Safety
        /// See the module documentation.
        pub unsafe fn $name<M: Model>(
            instance: fmi3Instance,
            vr: *const fmi3ValueReference,
            nvr: usize,
            _values: $ptr,
            _n_values: usize,
        ) -> fmi3Status {
            // SAFETY: forwarded contract.
            st(unsafe { common::no_such_type::<M>(instance, &rules::$rule, vr, nvr, $ty) })
        }
    )*};
}

absent_access! {
    get_float32 => GET_FLOAT32, "Float32", *mut fmi3Float32;
    set_float32 => SET_FLOAT32, "Float32", *const fmi3Float32;
    get_int8 => GET_INT8, "Int8", *mut fmi3Int8;
    set_int8 => SET_INT8, "Int8", *const fmi3Int8;
    get_uint8 => GET_UINT8, "UInt8", *mut fmi3UInt8;
    set_uint8 => SET_UINT8, "UInt8", *const fmi3UInt8;
    get_int16 => GET_INT16, "Int16", *mut fmi3Int16;
    set_int16 => SET_INT16, "Int16", *const fmi3Int16;
    get_uint16 => GET_UINT16, "UInt16", *mut fmi3UInt16;
    set_uint16 => SET_UINT16, "UInt16", *const fmi3UInt16;
    get_uint32 => GET_UINT32, "UInt32", *mut fmi3UInt32;
    set_uint32 => SET_UINT32, "UInt32", *const fmi3UInt32;
    get_uint64 => GET_UINT64, "UInt64", *mut fmi3UInt64;
    set_uint64 => SET_UINT64, "UInt64", *const fmi3UInt64;
    get_string => GET_STRING, "String", *mut fmi3String;
    set_string => SET_STRING, "String", *const fmi3String;
}

/// Clock-related functions (no extra count argument): the model has no clocks.
macro_rules! clock_access {
    ($($name:ident => $rule:ident ($($arg:ident : $ty:ty),*);)*) => {$(
        #[doc = concat!("`", stringify!($rule), "`: the model has no clocks.")]
        ///
        /// # Safety
        /// See the module documentation.
        pub unsafe fn $name<M: Model>(
            instance: fmi3Instance,
            vr: *const fmi3ValueReference,
            nvr: usize,
            $($arg: $ty),*
        ) -> fmi3Status {
            $(let _ = $arg;)*
            // SAFETY: forwarded contract.
            st(unsafe { common::no_such_type::<M>(instance, &rules::$rule, vr, nvr, "Clock") })
        }
    )*};
}

clock_access! {
    get_clock => GET_CLOCK (values: *mut fmi3Clock);
    set_clock => SET_CLOCK (values: *const fmi3Clock);
    get_interval_decimal => GET_INTERVAL_DECIMAL (intervals: *mut fmi3Float64, qualifiers: *mut fmi3IntervalQualifier);
    get_interval_fraction => GET_INTERVAL_FRACTION (counters: *mut fmi3UInt64, resolutions: *mut fmi3UInt64, qualifiers: *mut fmi3IntervalQualifier);
    get_shift_decimal => GET_SHIFT_DECIMAL (shifts: *mut fmi3Float64);
    get_shift_fraction => GET_SHIFT_FRACTION (counters: *mut fmi3UInt64, resolutions: *mut fmi3UInt64);
    set_interval_decimal => SET_INTERVAL_DECIMAL (intervals: *const fmi3Float64);
    set_interval_fraction => SET_INTERVAL_FRACTION (counters: *const fmi3UInt64, resolutions: *const fmi3UInt64);
    set_shift_decimal => SET_SHIFT_DECIMAL (shifts: *const fmi3Float64);
    set_shift_fraction => SET_SHIFT_FRACTION (counters: *const fmi3UInt64, resolutions: *const fmi3UInt64);
}

/// `fmi3GetBinary`: the model has no Binary variables.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_binary<M: Model>(
    instance: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    _sizes: *mut usize,
    _values: *mut fmi3Binary,
    _n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::no_such_type::<M>(instance, &rules::GET_BINARY, vr, nvr, "Binary") })
}

/// `fmi3SetBinary`: the model has no Binary variables.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_binary<M: Model>(
    instance: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    _sizes: *const usize,
    _values: *const fmi3Binary,
    _n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::no_such_type::<M>(instance, &rules::SET_BINARY, vr, nvr, "Binary") })
}

const NO_DEPENDENCIES: &str =
    "providesPerElementDependencies=\"false\": the dependencies are those of the model description";

/// `fmi3GetNumberOfVariableDependencies`: not provided (the model description has the dependencies).
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_number_of_variable_dependencies<M: Model>(
    instance: fmi3Instance,
    _vr: fmi3ValueReference,
    _n: *mut usize,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::unsupported::<M>(instance, &rules::GET_NUMBER_OF_VARIABLE_DEPENDENCIES, NO_DEPENDENCIES) })
}

/// `fmi3GetVariableDependencies`: not provided (the model description has the dependencies).
///
/// # Safety
/// See the module documentation.
#[allow(clippy::too_many_arguments)]
pub unsafe fn get_variable_dependencies<M: Model>(
    instance: fmi3Instance,
    _dependent: fmi3ValueReference,
    _element_indices_of_dependent: *mut usize,
    _independents: *mut fmi3ValueReference,
    _element_indices_of_independents: *mut usize,
    _kinds: *mut fmi3DependencyKind,
    _n: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::unsupported::<M>(instance, &rules::GET_VARIABLE_DEPENDENCIES, NO_DEPENDENCIES) })
}

/// `fmi3GetFMUState`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_fmu_state<M: Model>(instance: fmi3Instance, state: *mut fmi3FMUState) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::get_fmu_state::<M>(instance, &rules::GET_FMU_STATE, state) })
}

/// `fmi3SetFMUState`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn set_fmu_state<M: Model>(instance: fmi3Instance, state: fmi3FMUState) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::set_fmu_state::<M>(instance, &rules::SET_FMU_STATE, state) })
}

/// `fmi3FreeFMUState`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn free_fmu_state<M: Model>(instance: fmi3Instance, state: *mut fmi3FMUState) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::free_fmu_state::<M>(instance, &rules::FREE_FMU_STATE, state) })
}

/// `fmi3SerializedFMUStateSize`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    instance: fmi3Instance,
    state: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::serialized_size::<M>(instance, &rules::SERIALIZED_FMU_STATE_SIZE, state, size) })
}

/// `fmi3SerializeFMUState`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn serialize_fmu_state<M: Model>(
    instance: fmi3Instance,
    state: fmi3FMUState,
    buffer: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe { common::serialize::<M, fmi3Byte>(instance, &rules::SERIALIZE_FMU_STATE, state, buffer, size, |b| b) })
}

/// `fmi3DeserializeFMUState`.
///
/// # Safety
/// See the module documentation.
pub unsafe fn deserialize_fmu_state<M: Model>(
    instance: fmi3Instance,
    buffer: *const fmi3Byte,
    size: usize,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe {
        common::deserialize::<M, fmi3Byte>(instance, &rules::DESERIALIZE_FMU_STATE, buffer, size, state, |b| b)
    })
}

/// Directional and adjoint derivatives share a signature.
macro_rules! derivatives {
    ($($name:ident => $rule:ident, $why:literal;)*) => {$(
        #[doc = concat!("`", stringify!($rule), "`: not provided (", $why, ").")]
        ///
        /// # Safety
        /// See the module documentation.
        #[allow(clippy::too_many_arguments)]
        pub unsafe fn $name<M: Model>(
            instance: fmi3Instance,
            _unknowns: *const fmi3ValueReference,
            _n_unknowns: usize,
            _knowns: *const fmi3ValueReference,
            _n_knowns: usize,
            _seed: *const fmi3Float64,
            _n_seed: usize,
            _sensitivity: *mut fmi3Float64,
            _n_sensitivity: usize,
        ) -> fmi3Status {
            // SAFETY: forwarded contract.
            st(unsafe { common::unsupported::<M>(instance, &rules::$rule, $why) })
        }
    )*};
}

derivatives! {
    get_directional_derivative => GET_DIRECTIONAL_DERIVATIVE, "providesDirectionalDerivatives=\"false\"";
    get_adjoint_derivative => GET_ADJOINT_DERIVATIVE, "providesAdjointDerivatives=\"false\"";
}

/// Functions that need a state this FMU never enters (event mode, configuration mode,
/// Model Exchange, Scheduled Execution): the state check reports an illegal call sequence.
macro_rules! unreachable_state {
    ($($name:ident => $rule:ident ($($arg:ident : $ty:ty),*);)*) => {$(
        #[doc = concat!("`", stringify!($rule), "`: never legal in this FMU's states.")]
        ///
        /// # Safety
        /// See the module documentation.
        pub unsafe fn $name<M: Model>(instance: fmi3Instance, $($arg: $ty),*) -> fmi3Status {
            $(let _ = $arg;)*
            // SAFETY: forwarded contract.
            st(unsafe { common::simple(instance, &rules::$rule, |_: &mut Instance<M>| Ok(())) })
        }
    )*};
}

unreachable_state! {
    enter_event_mode => ENTER_EVENT_MODE ();
    exit_configuration_mode => EXIT_CONFIGURATION_MODE ();
    evaluate_discrete_states => EVALUATE_DISCRETE_STATES ();
    update_discrete_states => UPDATE_DISCRETE_STATES (discrete_states_need_update: *mut fmi3Boolean, terminate_simulation: *mut fmi3Boolean, nominals_changed: *mut fmi3Boolean, values_changed: *mut fmi3Boolean, next_event_time_defined: *mut fmi3Boolean, next_event_time: *mut fmi3Float64);
    enter_continuous_time_mode => ENTER_CONTINUOUS_TIME_MODE ();
    enter_step_mode => ENTER_STEP_MODE ();
    completed_integrator_step => COMPLETED_INTEGRATOR_STEP (no_set_prior: fmi3Boolean, enter_event_mode: *mut fmi3Boolean, terminate_simulation: *mut fmi3Boolean);
    set_time => SET_TIME (time: fmi3Float64);
    set_continuous_states => SET_CONTINUOUS_STATES (x: *const fmi3Float64, nx: usize);
    get_continuous_state_derivatives => GET_CONTINUOUS_STATE_DERIVATIVES (dx: *mut fmi3Float64, nx: usize);
    get_event_indicators => GET_EVENT_INDICATORS (z: *mut fmi3Float64, nz: usize);
    get_continuous_states => GET_CONTINUOUS_STATES (x: *mut fmi3Float64, nx: usize);
    get_nominals_of_continuous_states => GET_NOMINALS_OF_CONTINUOUS_STATES (nominals: *mut fmi3Float64, nx: usize);
    get_number_of_event_indicators => GET_NUMBER_OF_EVENT_INDICATORS (nz: *mut usize);
    get_number_of_continuous_states => GET_NUMBER_OF_CONTINUOUS_STATES (nx: *mut usize);
    activate_model_partition => ACTIVATE_MODEL_PARTITION (clock: fmi3ValueReference, activation_time: fmi3Float64);
}

/// `fmi3GetOutputDerivatives`: not provided (`maxOutputDerivativeOrder="0"`).
///
/// # Safety
/// See the module documentation.
pub unsafe fn get_output_derivatives<M: Model>(
    instance: fmi3Instance,
    _vr: *const fmi3ValueReference,
    _nvr: usize,
    _orders: *const fmi3Int32,
    _values: *mut fmi3Float64,
    _n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    st(unsafe {
        common::unsupported::<M>(
            instance,
            &rules::GET_OUTPUT_DERIVATIVES,
            "maxOutputDerivativeOrder=\"0\"",
        )
    })
}

/// `fmi3DoStep`: never requests event handling, termination or early return.
///
/// # Safety
/// See the module documentation.
#[allow(clippy::too_many_arguments)]
pub unsafe fn do_step<M: Model>(
    instance: fmi3Instance,
    t: fmi3Float64,
    h: fmi3Float64,
    no_set_prior: fmi3Boolean,
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut fmi3Float64,
) -> fmi3Status {
    let args = format_args!(
        "currentCommunicationPoint={t}, communicationStepSize={h}, \
         noSetFMUStatePriorToCurrentPoint={no_set_prior}"
    );
    let rule = &rules::DO_STEP;
    // SAFETY: forwarded contract; the four outputs are NULL or valid for one write.
    st(unsafe {
        call(instance, Entry { rule, args }, |inst: &mut Instance<M>| {
            let event = out_one(event_handling_needed, "eventHandlingNeeded")?;
            let terminate = out_one(terminate_simulation, "terminateSimulation")?;
            let early = out_one(early_return, "earlyReturn")?;
            let last = out_one(last_successful_time, "lastSuccessfulTime")?;
            let result = inst.do_step(t, h);
            *event = false;
            *terminate = false;
            *early = false;
            *last = inst.time();
            result
        })
    })
}
