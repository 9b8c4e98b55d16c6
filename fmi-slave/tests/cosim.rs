//! The exported C API of both versions, called as a host would: life cycle, state-machine
//! misuse, value checks, NULL pointers, FMU state round trips, garbage deserialization,
//! panics, logging, many instances in many threads.

#[path = "../examples/falling_mass/model.rs"]
#[allow(dead_code)]
mod model;

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::{Mutex, OnceLock};

use fmi_slave::sys::fmi2::*;
use fmi_slave::sys::fmi3::*;
use fmi_slave::{instantiation_token, FmiVersion};
use model::*;

fmi_slave::export_fmu!(FallingMass);
use __fmi_slave_exports::*;

// ---------------------------------------------------------------- FMI 2.0 logger capture
// fmi-sys's C handler formats the variadic call and forwards it to the `log` crate, with
// the instance name as target; we collect per instance name.

struct Capture;
static LINES: Mutex<Vec<(String, log::Level, String)>> = Mutex::new(Vec::new());

impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata<'_>) -> bool {
        true
    }
    fn log(&self, r: &log::Record<'_>) {
        LINES
            .lock()
            .unwrap()
            .push((r.target().to_string(), r.level(), r.args().to_string()));
    }
    fn flush(&self) {}
}

fn init_log() {
    static ONCE: OnceLock<()> = OnceLock::new();
    ONCE.get_or_init(|| {
        log::set_logger(&Capture).unwrap();
        log::set_max_level(log::LevelFilter::Trace);
    });
}

fn logs2(name: &str) -> Vec<String> {
    LINES
        .lock()
        .unwrap()
        .iter()
        .filter(|(t, _, _)| t == name)
        .map(|(_, _, m)| m.clone())
        .collect()
}

fn callbacks() -> fmi2CallbackFunctions {
    init_log();
    fmi2CallbackFunctions {
        logger: Some(fmi_slave::sys::fmi2::logger::callback_logger_handler),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: null_mut(),
    }
}

fn cstr(s: &str) -> CString {
    CString::new(s).unwrap()
}

fn guid() -> CString {
    cstr(&instantiation_token::<FallingMass>(FmiVersion::V2))
}

/// fmi2Instantiate with the given `loggingOn`.
fn new2_raw(name: &str, logging_on: bool) -> fmi2Component {
    let cb = callbacks();
    let n = cstr(name);
    // SAFETY: all pointers valid for the call.
    let c = unsafe {
        fmi2Instantiate(
            n.as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid().as_ptr(),
            null(),
            &cb,
            0,
            i32::from(logging_on),
        )
    };
    assert!(!c.is_null(), "{:?}", logs2(name));
    c
}

/// The categories that report non-OK statuses.
const STATUS_CATEGORIES: [&CStr; 3] = [c"logStatusDiscard", c"logStatusError", c"logStatusFatal"];

/// An instance that logs everything (`logging`) or only its Discard/Error/Fatal messages:
/// loggingOn = true, then, as FMI 3.0 2.3.1's example does, all categories off and the
/// status categories on. The log lines of this set-up are dropped.
fn new2(name: &str, logging: bool) -> fmi2Component {
    let c = new2_raw(name, true);
    if !logging {
        let cats = STATUS_CATEGORIES.map(CStr::as_ptr);
        // SAFETY: a live instance; `cats` holds 3 valid strings.
        unsafe {
            assert_eq!(fmi2SetDebugLogging(c, 0, 0, null()), fmi2Status_fmi2OK);
            assert_eq!(fmi2SetDebugLogging(c, 1, 3, cats.as_ptr()), fmi2Status_fmi2OK);
        }
        LINES.lock().unwrap().retain(|(t, _, _)| t != name);
    }
    c
}

/// Instantiated -> StepMode at t = 0.
fn ready2(name: &str) -> fmi2Component {
    let c = new2(name, false);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2Status_fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Status_fmi2OK);
    }
    c
}

fn real2(c: fmi2Component, vr: u32) -> f64 {
    let mut x = f64::NAN;
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    assert_eq!(unsafe { fmi2GetReal(c, &vr, 1, &mut x) }, fmi2Status_fmi2OK);
    x
}

fn last(name: &str) -> String {
    logs2(name).pop().unwrap_or_default()
}

// ---------------------------------------------------------------- FMI 3.0 logger capture

type Log3 = Mutex<Vec<(fmi3Status, String, String)>>;

unsafe extern "C" fn log3(env: *mut c_void, status: fmi3Status, cat: *const c_char, msg: *const c_char) {
    // SAFETY: env is the `Log3` the test passed; strings are NUL-terminated.
    let (log, cat, msg) = unsafe { (&*(env as *const Log3), CStr::from_ptr(cat), CStr::from_ptr(msg)) };
    log.lock().unwrap().push((
        status,
        cat.to_string_lossy().into_owned(),
        msg.to_string_lossy().into_owned(),
    ));
}

/// fmi3InstantiateCoSimulation with the given `loggingOn`.
fn new3_raw(log: &Log3, logging_on: bool) -> fmi3Instance {
    let token = cstr(&instantiation_token::<FallingMass>(FmiVersion::V3));
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    let i = unsafe {
        fmi3InstantiateCoSimulation(
            c"inst3".as_ptr(),
            token.as_ptr(),
            null(),
            false,
            logging_on,
            false,
            false,
            null(),
            0,
            log as *const Log3 as *mut c_void,
            Some(log3),
            None,
        )
    };
    assert!(!i.is_null(), "{:?}", log.lock().unwrap());
    i
}

/// As [`new2`]: everything, or only the non-OK statuses (the set-up's lines dropped).
fn new3(log: &Log3, logging: bool) -> fmi3Instance {
    let i = new3_raw(log, true);
    if !logging {
        let cats = STATUS_CATEGORIES.map(CStr::as_ptr);
        // SAFETY: a live instance; `cats` holds 3 valid strings.
        unsafe {
            assert_eq!(fmi3SetDebugLogging(i, false, 0, null()), fmi3Status_fmi3OK);
            assert_eq!(fmi3SetDebugLogging(i, true, 3, cats.as_ptr()), fmi3Status_fmi3OK);
        }
        log.lock().unwrap().clear();
    }
    i
}

fn ready3(log: &Log3) -> fmi3Instance {
    let i = new3(log, false);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0),
            fmi3Status_fmi3OK
        );
        assert_eq!(fmi3ExitInitializationMode(i), fmi3Status_fmi3OK);
    }
    i
}

fn step3(i: fmi3Instance, t: f64, h: f64) -> fmi3Status {
    let (mut a, mut b, mut c, mut d) = (true, true, true, 0.0);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe { fmi3DoStep(i, t, h, false, &mut a, &mut b, &mut c, &mut d) }
}

fn last3(log: &Log3) -> String {
    log.lock().unwrap().last().map(|e| e.2.clone()).unwrap_or_default()
}

// ---------------------------------------------------------------- tests

#[test]
fn versions_and_platform() {
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(CStr::from_ptr(fmi2GetVersion()), c"2.0");
        assert_eq!(CStr::from_ptr(fmi2GetTypesPlatform()), c"default");
        assert_eq!(CStr::from_ptr(fmi3GetVersion()), c"3.0");
    }
}

#[test]
fn fmi2_life_cycle() {
    let c = new2("life2", false);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        // parameters before initialization, including an enumeration through SetInteger
        let (vrs, vals) = ([VR_MASS, VR_K], [2.0, 0.5]);
        assert_eq!(fmi2SetReal(c, vrs.as_ptr(), 2, vals.as_ptr()), fmi2Status_fmi2OK);
        assert_eq!(fmi2SetInteger(c, &VR_DRAG, 1, &3), fmi2Status_fmi2OK);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 2.0), fmi2Status_fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
        // the calculated parameter is right before exitInitializationMode
        assert_eq!(real2(c, VR_WEIGHT), 2.0 * 9.81);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Status_fmi2OK);
        let mut t = 0.0;
        for _ in 0..100 {
            assert_eq!(fmi2DoStep(c, t, 0.01, 1), fmi2Status_fmi2OK);
            t += 0.01;
        }
        assert_eq!(real2(c, 0), t);
        let mut steps = 0;
        assert_eq!(fmi2GetInteger(c, &VR_STEPS, 1, &mut steps), fmi2Status_fmi2OK);
        assert_eq!(steps, 100);
        let mut drag = 0;
        assert_eq!(fmi2GetInteger(c, &VR_DRAG, 1, &mut drag), fmi2Status_fmi2OK);
        assert_eq!(drag, 3);
        let mut landed = 7;
        assert_eq!(fmi2GetBoolean(c, &VR_LANDED, 1, &mut landed), fmi2Status_fmi2OK);
        assert_eq!(landed, 0);
        assert!(real2(c, VR_H) < 10.0);
        let mut last_t = 0.0;
        assert_eq!(
            fmi2GetRealStatus(c, fmi2StatusKind_fmi2LastSuccessfulTime, &mut last_t),
            fmi2Status_fmi2OK
        );
        assert_eq!(last_t, t);
        let mut term = 1;
        assert_eq!(
            fmi2GetBooleanStatus(c, fmi2StatusKind_fmi2Terminated, &mut term),
            fmi2Status_fmi2OK
        );
        assert_eq!(term, 0);
        let mut st = 0;
        assert_eq!(
            fmi2GetStatus(c, fmi2StatusKind_fmi2DoStepStatus, &mut st),
            fmi2Status_fmi2Discard
        );
        assert_eq!(fmi2Terminate(c), fmi2Status_fmi2OK);
        assert!(real2(c, VR_H) < 10.0);
        // reset: start values again
        assert_eq!(fmi2Reset(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(real2(c, VR_H), 10.0);
        assert_eq!(real2(c, VR_MASS), 1.0);
        fmi2FreeInstance(c);
        fmi2FreeInstance(null_mut());
    }
}

#[test]
fn fmi3_life_cycle_and_types() {
    let log = Log3::default();
    let i = new3(&log, false);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi3SetInt64(i, &VR_DRAG, 1, &2, 1), fmi3Status_fmi3OK);
        assert_eq!(fmi3SetBoolean(i, &VR_ENABLED, 1, &true, 1), fmi3Status_fmi3OK);
        assert_eq!(
            fmi3EnterInitializationMode(i, false, 0.0, 1.0, false, 0.0),
            fmi3Status_fmi3OK
        );
        assert_eq!(fmi3ExitInitializationMode(i), fmi3Status_fmi3OK);
        let mut t = 1.0;
        for _ in 0..10 {
            assert_eq!(step3(i, t, 0.1), fmi3Status_fmi3OK);
            t += 0.1;
        }
        let mut x = [0.0; 2];
        let vrs = [0, VR_H];
        assert_eq!(fmi3GetFloat64(i, vrs.as_ptr(), 2, x.as_mut_ptr(), 2), fmi3Status_fmi3OK);
        assert_eq!(x[0], t);
        let mut steps = 0;
        assert_eq!(fmi3GetInt32(i, &VR_STEPS, 1, &mut steps, 1), fmi3Status_fmi3OK);
        assert_eq!(steps, 10);
        let mut drag = 0i64;
        assert_eq!(fmi3GetInt64(i, &VR_DRAG, 1, &mut drag, 1), fmi3Status_fmi3OK);
        assert_eq!(drag, 2);
        // the enumeration is not an Int32 in FMI 3.0
        assert_eq!(fmi3GetInt32(i, &VR_DRAG, 1, &mut steps, 1), fmi3Status_fmi3Error);
        assert_eq!(last3(&log), "fmi3GetInt32: variable drag (vr 5) is not of type Int32");
        assert_eq!(fmi3Reset(i), fmi3Status_fmi3OK);
        // start values are readable in Instantiated (FMI 3.0's state table)
        let mut h0 = [0.0];
        assert_eq!(fmi3GetFloat64(i, &VR_H, 1, h0.as_mut_ptr(), 1), fmi3Status_fmi3OK);
        assert_eq!(h0[0], 10.0);
        // a boolean byte other than 0/1 (hosts that type fmi3Boolean as unsigned char) is true
        let two: u8 = 2;
        let two_ptr: *const fmi3Boolean = (&raw const two).cast();
        assert_eq!(fmi3SetBoolean(i, &VR_ENABLED, 1, two_ptr, 1), fmi3Status_fmi3OK);
        let mut enabled = false;
        assert_eq!(fmi3GetBoolean(i, &VR_ENABLED, 1, &mut enabled, 1), fmi3Status_fmi3OK);
        assert!(enabled);
        // types the model does not have
        let mut f = 0f32;
        assert_eq!(fmi3GetFloat32(i, &VR_H, 1, &mut f, 1), fmi3Status_fmi3Error);
        assert_eq!(last3(&log), "fmi3GetFloat32: variable h (vr 1) is not of type Float32");
        assert_eq!(fmi3Reset(i), fmi3Status_fmi3OK);
        assert_eq!(fmi3SetUInt8(i, &VR_H, 1, &1, 1), fmi3Status_fmi3Error);
        assert_eq!(last3(&log), "fmi3SetUInt8: variable h (vr 1) is not of type UInt8");
        assert_eq!(fmi3Reset(i), fmi3Status_fmi3OK);
        assert_eq!(fmi3SetClock(i, &99, 1, &true), fmi3Status_fmi3Error);
        assert_eq!(last3(&log), "fmi3SetClock: unknown value reference 99");
        assert_eq!(fmi3Reset(i), fmi3Status_fmi3OK);
        assert_eq!(fmi3SetString(i, null(), 0, null(), 0), fmi3Status_fmi3OK);
        // unsupported features
        assert_eq!(fmi3EnterConfigurationMode(i), fmi3Status_fmi3Error);
        assert!(last3(&log).contains("structural parameters"));
        assert_eq!(fmi3Reset(i), fmi3Status_fmi3OK);
        assert_eq!(fmi3SetTime(i, 0.0), fmi3Status_fmi3Error);
        assert_eq!(last3(&log), "fmi3SetTime: illegal call sequence in state Instantiated");
        fmi3FreeInstance(i);
    }
    let i = ready3(&log);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        let mut d = 0.0;
        assert_eq!(
            fmi3GetDirectionalDerivative(i, &VR_H, 1, &VR_G, 1, &1.0, 1, &mut d, 1),
            fmi3Status_fmi3Error
        );
        assert!(last3(&log).contains("providesDirectionalDerivatives"));
        assert_eq!(fmi3Reset(i), fmi3Status_fmi3OK);
        let mut n = 0;
        assert_eq!(
            fmi3GetNumberOfVariableDependencies(i, VR_H, &mut n),
            fmi3Status_fmi3Error
        );
        assert_eq!(
            fmi3Terminate(i),
            fmi3Status_fmi3Error,
            "Terminate is not allowed after Error"
        );
        fmi3FreeInstance(i);
    }
    assert!(log
        .lock()
        .unwrap()
        .iter()
        .all(|(s, c, _)| *s == fmi3Status_fmi3Error && c == "logStatusError"));
}

#[test]
fn instantiation_errors() {
    let cb = callbacks();
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        let c = fmi2Instantiate(
            c"badguid".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            c"{nope}".as_ptr(),
            null(),
            &cb,
            0,
            1,
        );
        assert!(c.is_null());
        let msg = last("badguid");
        assert!(msg.contains("expected {") && msg.contains("received {nope}"), "{msg}");
        assert!(fmi2Instantiate(
            c"x".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid().as_ptr(),
            null(),
            null(),
            0,
            0
        )
        .is_null());
        let no_logger = fmi2CallbackFunctions { logger: None, ..cb };
        assert!(fmi2Instantiate(
            c"x".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid().as_ptr(),
            null(),
            &no_logger,
            0,
            0
        )
        .is_null());
        assert!(fmi2Instantiate(
            c"me2".as_ptr(),
            fmi2Type_fmi2ModelExchange,
            guid().as_ptr(),
            null(),
            &cb,
            0,
            1
        )
        .is_null());
        assert!(last("me2").contains("CoSimulation only"));
        assert!(fmi2Instantiate(
            c"".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid().as_ptr(),
            null(),
            &cb,
            0,
            1
        )
        .is_null());
        assert!(last("?").contains("missing or empty instance name"));
        assert!(fmi2Instantiate(null(), fmi2Type_fmi2CoSimulation, guid().as_ptr(), null(), &cb, 0, 0).is_null());
    }
    let log = Log3::default();
    let env = &log as *const Log3 as *mut c_void;
    let token = cstr(&instantiation_token::<FallingMass>(FmiVersion::V3));
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        let bad = fmi3InstantiateCoSimulation(
            c"b".as_ptr(),
            c"{x}".as_ptr(),
            null(),
            false,
            true,
            false,
            false,
            null(),
            0,
            env,
            Some(log3),
            None,
        );
        assert!(bad.is_null());
        assert!(last3(&log).contains("wrong instantiationToken: expected {"));
        // the FMI 2.0 GUID is not the FMI 3.0 token
        let g = guid();
        assert!(fmi3InstantiateCoSimulation(
            c"b".as_ptr(),
            g.as_ptr(),
            null(),
            false,
            true,
            false,
            false,
            null(),
            0,
            env,
            Some(log3),
            None
        )
        .is_null());
        assert!(fmi3InstantiateCoSimulation(
            c"b".as_ptr(),
            token.as_ptr(),
            null(),
            false,
            true,
            true,
            false,
            null(),
            0,
            env,
            Some(log3),
            None
        )
        .is_null());
        assert!(last3(&log).contains("eventModeUsed"));
        assert!(
            fmi3InstantiateModelExchange(c"b".as_ptr(), token.as_ptr(), null(), false, true, env, Some(log3)).is_null()
        );
        assert!(last3(&log).contains("ModelExchange: not supported"));
        assert!(fmi3InstantiateScheduledExecution(
            c"b".as_ptr(),
            token.as_ptr(),
            null(),
            false,
            false,
            env,
            Some(log3),
            None,
            None,
            None
        )
        .is_null());
        assert!(fmi3InstantiateCoSimulation(
            c"  ".as_ptr(),
            token.as_ptr(),
            null(),
            false,
            true,
            false,
            false,
            null(),
            0,
            env,
            Some(log3),
            None
        )
        .is_null());
        // no logger, no resource location: fine
        let i = fmi3InstantiateCoSimulation(
            c"quiet".as_ptr(),
            token.as_ptr(),
            null(),
            true,
            true,
            false,
            true,
            null(),
            0,
            null_mut(),
            None,
            None,
        );
        assert!(!i.is_null());
        assert_eq!(step3(i, 0.0, 0.1), fmi3Status_fmi3Error);
        fmi3FreeInstance(i);
    }
}

#[test]
fn illegal_call_sequences_and_error_state() {
    let c = new2("seq2", false);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2Error);
        assert_eq!(last("seq2"), "fmi2DoStep: illegal call sequence in state Instantiated");
        // now in Error: only free/reset/setFMUstate (and inspection)
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2Error);
        assert_eq!(
            last("seq2"),
            "fmi2EnterInitializationMode: illegal call sequence in state Error"
        );
        assert_eq!(fmi2Reset(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2Error);
        assert_eq!(
            last("seq2"),
            "fmi2EnterInitializationMode: illegal call sequence in state InitializationMode"
        );
        assert_eq!(fmi2Reset(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2CancelStep(c), fmi2Status_fmi2Error);
        fmi2FreeInstance(c);
    }
    // an FMI 2.0 instance passed to an FMI 3.0 function
    let c = ready2("mixed");
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi3Terminate(c), fmi3Status_fmi3Error);
        assert_eq!(
            last("mixed"),
            "fmi3Terminate: instance was created through the FMI 2.0 API"
        );
        fmi2FreeInstance(c);
    }
    // NULL instance: Error, nothing to log to
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi2DoStep(null_mut(), 0.0, 0.1, 0), fmi2Status_fmi2Error);
        assert_eq!(
            fmi3DoStep(
                null_mut(),
                0.0,
                0.1,
                false,
                null_mut(),
                null_mut(),
                null_mut(),
                null_mut()
            ),
            fmi3Status_fmi3Error
        );
        assert_eq!(fmi2GetReal(null_mut(), null(), 0, null_mut()), fmi2Status_fmi2Error);
    }
}

#[test]
fn step_time_checks() {
    let c = ready2("time2");
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2OK);
        assert_eq!(
            fmi2DoStep(c, 0.1 + 1e-14, 0.1, 0),
            fmi2Status_fmi2OK,
            "tiny rounding is tolerated"
        );
        assert_eq!(fmi2DoStep(c, 0.5, 0.1, 0), fmi2Status_fmi2Error);
        assert!(last("time2").contains("currentCommunicationPoint 0.5 is not the expected"));
        fmi2Reset(c);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
        for (t, h, msg) in [
            (0.0, 0.0, "communicationStepSize 0 must be finite and > 0"),
            (0.0, -0.1, "communicationStepSize -0.1 must"),
            (0.0, f64::NAN, "communicationStepSize NaN must"),
            (f64::INFINITY, 0.1, "currentCommunicationPoint inf is not finite"),
        ] {
            assert_eq!(fmi2DoStep(c, t, h, 0), fmi2Status_fmi2Error);
            assert!(last("time2").contains(msg), "{}", last("time2"));
            fmi2Reset(c);
            fmi2EnterInitializationMode(c);
            fmi2ExitInitializationMode(c);
        }
        // a model error: Error status with the model's message
        assert_eq!(fmi2SetReal(c, &VR_THRUST, 1, &-1.0), fmi2Status_fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2Error);
        assert_eq!(last("time2"), "fmi2DoStep: negative thrust -1");
        fmi2FreeInstance(c);
    }
}

#[test]
fn set_checks() {
    let c = new2("set2", false);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        let cases: [(u32, f64, &str); 3] = [
            (
                VR_WEIGHT,
                1.0,
                "fmi2SetReal: variable weight (vr 9) cannot be set: causality calculatedParameter",
            ),
            (
                VR_G,
                f64::NAN,
                "fmi2SetReal: variable g (vr 3): value NaN is not finite",
            ),
            (
                0,
                1.0,
                "fmi2SetReal: variable time (vr 0) cannot be set: causality independent",
            ),
        ];
        for (vr, x, msg) in cases {
            assert_eq!(fmi2SetReal(c, &vr, 1, &x), fmi2Status_fmi2Error);
            assert_eq!(last("set2"), msg);
            assert_eq!(fmi2Reset(c), fmi2Status_fmi2OK);
        }
        assert_eq!(fmi2SetReal(c, &77, 1, &1.0), fmi2Status_fmi2Error);
        assert_eq!(last("set2"), "fmi2SetReal: unknown value reference 77");
        fmi2Reset(c);
        assert_eq!(fmi2SetInteger(c, &VR_G, 1, &1), fmi2Status_fmi2Error);
        assert_eq!(last("set2"), "fmi2SetInteger: variable g (vr 3) is not of type Integer");
        fmi2Reset(c);
        assert_eq!(fmi2SetInteger(c, &VR_DRAG, 1, &4), fmi2Status_fmi2Error);
        assert_eq!(
            last("set2"),
            "fmi2SetInteger: variable drag (vr 5): value 4 is not an item of the enumeration DragLaw (1..=3)"
        );
        fmi2Reset(c);
        // a min/max violation is Discard: nothing stored, the instance stays in its state
        assert_eq!(fmi2SetReal(c, &VR_MASS, 1, &0.0), fmi2Status_fmi2Discard);
        assert_eq!(
            last("set2"),
            "fmi2SetReal: variable mass (vr 4): value 0 is outside the range [0.1, 100]"
        );
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK, "still Instantiated");
        assert_eq!(real2(c, VR_MASS), 1.0);
        fmi2Reset(c);
        assert_eq!(fmi2SetString(c, &VR_G, 1, null()), fmi2Status_fmi2Error);
        assert_eq!(last("set2"), "fmi2SetString: variable g (vr 3) is not of type String");
        fmi2Reset(c);
        // all or nothing: the valid first value is not applied when the second fails
        let (vrs, xs) = ([VR_G, VR_WEIGHT], [5.0, 1.0]);
        assert_eq!(fmi2SetReal(c, vrs.as_ptr(), 2, xs.as_ptr()), fmi2Status_fmi2Error);
        fmi2Reset(c);
        fmi2EnterInitializationMode(c);
        assert_eq!(real2(c, VR_G), 9.81);
        fmi2ExitInitializationMode(c);
        // step mode: fixed parameter no, tunable parameter and input yes
        assert_eq!(fmi2SetReal(c, &VR_MASS, 1, &3.0), fmi2Status_fmi2OK);
        assert_eq!(fmi2SetReal(c, &VR_THRUST, 1, &3.0), fmi2Status_fmi2OK);
        assert_eq!(fmi2SetReal(c, &VR_G, 1, &3.0), fmi2Status_fmi2Error);
        assert_eq!(
            last("set2"),
            "fmi2SetReal: variable g (vr 3) cannot be set in state StepMode: causality parameter, variability fixed, initial exact"
        );
        fmi2FreeInstance(c);
    }
}

#[test]
fn null_pointer_checks() {
    let c = ready2("null2");
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    let recover = |c| unsafe {
        fmi2Reset(c);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
    };
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        let mut x = 0.0;
        assert_eq!(fmi2GetReal(c, null(), 1, &mut x), fmi2Status_fmi2Error);
        assert_eq!(last("null2"), "fmi2GetReal: vr[] is NULL");
        recover(c);
        assert_eq!(fmi2GetReal(c, &VR_H, 1, null_mut()), fmi2Status_fmi2Error);
        assert_eq!(last("null2"), "fmi2GetReal: value[] is NULL");
        recover(c);
        assert_eq!(
            fmi2GetReal(c, null(), 0, null_mut()),
            fmi2Status_fmi2OK,
            "nvr = 0 accepts NULL"
        );
        assert_eq!(fmi2SetReal(c, &VR_THRUST, 1, null()), fmi2Status_fmi2Error);
        recover(c);
        assert_eq!(fmi2GetFMUstate(c, null_mut()), fmi2Status_fmi2Error);
        assert_eq!(last("null2"), "fmi2GetFMUstate: FMUstate is NULL");
        recover(c);
        assert_eq!(fmi2SetFMUstate(c, null_mut()), fmi2Status_fmi2Error);
        recover(c);
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(
            fmi2FreeFMUstate(c, &mut s),
            fmi2Status_fmi2OK,
            "freeing a NULL state is a no-op"
        );
        assert_eq!(fmi2GetFMUstate(c, &mut s), fmi2Status_fmi2OK);
        let mut size = 0;
        assert_eq!(fmi2SerializedFMUstateSize(c, s, null_mut()), fmi2Status_fmi2Error);
        recover(c);
        assert_eq!(fmi2SerializedFMUstateSize(c, s, &mut size), fmi2Status_fmi2OK);
        assert_eq!(fmi2SerializeFMUstate(c, s, null_mut(), size), fmi2Status_fmi2Error);
        assert_eq!(last("null2"), "fmi2SerializeFMUstate: serializedState is NULL");
        recover(c);
        let mut buf = vec![0 as fmi2Byte; size];
        assert_eq!(
            fmi2SerializeFMUstate(c, s, buf.as_mut_ptr(), size - 1),
            fmi2Status_fmi2Error
        );
        assert!(last("null2").contains("too small"));
        recover(c);
        assert_eq!(fmi2DeSerializeFMUstate(c, null(), size, &mut s), fmi2Status_fmi2Error);
        recover(c);
        assert_eq!(
            fmi2DeSerializeFMUstate(c, buf.as_ptr(), size, null_mut()),
            fmi2Status_fmi2Error
        );
        recover(c);
        let mut k = 0;
        assert_eq!(
            fmi2GetBooleanStatus(c, fmi2StatusKind_fmi2Terminated, null_mut()),
            fmi2Status_fmi2Error
        );
        recover(c);
        assert_eq!(fmi2GetIntegerStatus(c, 0, &mut k), fmi2Status_fmi2Discard);
        assert_eq!(fmi2FreeFMUstate(c, &mut s), fmi2Status_fmi2OK);
        assert!(s.is_null());
        let cats = [null::<c_char>()];
        assert_eq!(fmi2SetDebugLogging(c, 1, 1, cats.as_ptr()), fmi2Status_fmi2Error);
        fmi2FreeInstance(c);
    }
    let log = Log3::default();
    let i = ready3(&log);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        let (mut a, mut b, mut e) = (false, false, false);
        assert_eq!(
            fmi3DoStep(i, 0.0, 0.1, false, &mut a, &mut b, &mut e, null_mut()),
            fmi3Status_fmi3Error
        );
        assert_eq!(last3(&log), "fmi3DoStep: lastSuccessfulTime is NULL");
        fmi3Reset(i);
        fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0);
        let mut x = [0.0; 2];
        assert_eq!(fmi3GetFloat64(i, &VR_H, 1, x.as_mut_ptr(), 2), fmi3Status_fmi3Error);
        assert!(last3(&log).contains("nValues (2) must equal nValueReferences (1)"));
        fmi3FreeInstance(i);
    }
}

/// Runs `n` FMI 2.0 steps and returns (h, v) bit patterns.
fn run2(c: fmi2Component, t0: f64, n: usize) -> Vec<(u64, u64)> {
    let mut t = t0;
    (0..n)
        .map(|_| {
            // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
            // instances and FMU states of this library, one thread per instance.
            assert_eq!(unsafe { fmi2DoStep(c, t, 0.01, 0) }, fmi2Status_fmi2OK);
            t += 0.01;
            (real2(c, VR_H).to_bits(), real2(c, VR_V).to_bits())
        })
        .collect()
}

#[test]
fn fmu_state_round_trips_are_bit_identical() {
    let c = ready2("state2");
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        fmi2SetReal(c, &VR_THRUST, 1, &4.0);
        run2(c, 0.0, 30);
        let t = real2(c, 0);
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut s), fmi2Status_fmi2OK);
        let reference = run2(c, t, 50);
        // set-state
        assert_eq!(fmi2SetFMUstate(c, s), fmi2Status_fmi2OK);
        assert_eq!(real2(c, 0), t);
        assert_eq!(run2(c, t, 50), reference);
        // serialize, deserialize into a new state, set it
        let mut size = 0;
        assert_eq!(fmi2SerializedFMUstateSize(c, s, &mut size), fmi2Status_fmi2OK);
        let mut buf = vec![0 as fmi2Byte; size];
        assert_eq!(fmi2SerializeFMUstate(c, s, buf.as_mut_ptr(), size), fmi2Status_fmi2OK);
        let mut buf2 = vec![0 as fmi2Byte; size];
        assert_eq!(fmi2SerializeFMUstate(c, s, buf2.as_mut_ptr(), size), fmi2Status_fmi2OK);
        assert_eq!(buf, buf2);
        let mut s2: fmi2FMUstate = null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(c, buf.as_ptr(), size, &mut s2),
            fmi2Status_fmi2OK
        );
        assert_eq!(fmi2SetFMUstate(c, s2), fmi2Status_fmi2OK);
        assert_eq!(run2(c, t, 50), reference);
        // into another instance
        let other = new2("state2b", false);
        let mut s3: fmi2FMUstate = null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(other, buf.as_ptr(), size, &mut s3),
            fmi2Status_fmi2OK
        );
        assert_eq!(fmi2SetFMUstate(other, s3), fmi2Status_fmi2OK);
        assert_eq!(run2(other, t, 50), reference);
        // the state argument of deserialize is output-only: garbage in it is never read
        let mut wild: fmi2FMUstate = 0x10 as fmi2FMUstate;
        assert_eq!(
            fmi2DeSerializeFMUstate(other, buf.as_ptr(), size, &mut wild),
            fmi2Status_fmi2OK
        );
        assert_ne!(wild, 0x10 as fmi2FMUstate);
        assert_eq!(fmi2SetFMUstate(other, wild), fmi2Status_fmi2OK);
        assert_eq!(run2(other, t, 50), reference);
        assert_eq!(fmi2FreeFMUstate(other, &mut wild), fmi2Status_fmi2OK);
        // getFMUstate onto an existing state overwrites it
        assert_eq!(fmi2GetFMUstate(c, &mut s), fmi2Status_fmi2OK);
        assert_eq!(fmi2SetFMUstate(c, s), fmi2Status_fmi2OK);
        // setFMUstate recovers from the Error state
        assert_eq!(fmi2DoStep(c, 99.0, 0.01, 0), fmi2Status_fmi2Error);
        assert_eq!(fmi2SetFMUstate(c, s2), fmi2Status_fmi2OK);
        assert_eq!(run2(c, t, 50), reference);
        for mut p in [s, s2] {
            assert_eq!(fmi2FreeFMUstate(c, &mut p), fmi2Status_fmi2OK);
        }
        fmi2FreeFMUstate(other, &mut s3);
        fmi2FreeInstance(other);
        fmi2FreeInstance(c);
    }
    // FMI 3.0: the same through the 3.0 functions
    let log = Log3::default();
    let i = ready3(&log);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        let mut s: fmi3FMUState = null_mut();
        assert_eq!(step3(i, 0.0, 0.01), fmi3Status_fmi3OK);
        assert_eq!(fmi3GetFMUState(i, &mut s), fmi3Status_fmi3OK);
        let mut size = 0;
        assert_eq!(fmi3SerializedFMUStateSize(i, s, &mut size), fmi3Status_fmi3OK);
        let mut buf = vec![0u8; size];
        assert_eq!(fmi3SerializeFMUState(i, s, buf.as_mut_ptr(), size), fmi3Status_fmi3OK);
        assert_eq!(step3(i, 0.01, 0.01), fmi3Status_fmi3OK);
        let mut h1 = 0.0;
        fmi3GetFloat64(i, &VR_H, 1, &mut h1, 1);
        let mut s2: fmi3FMUState = null_mut();
        assert_eq!(
            fmi3DeserializeFMUState(i, buf.as_ptr(), size, &mut s2),
            fmi3Status_fmi3OK
        );
        assert_eq!(fmi3SetFMUState(i, s2), fmi3Status_fmi3OK);
        assert_eq!(step3(i, 0.01, 0.01), fmi3Status_fmi3OK);
        let mut h2 = 0.0;
        fmi3GetFloat64(i, &VR_H, 1, &mut h2, 1);
        assert_eq!(h1.to_bits(), h2.to_bits());
        fmi3FreeFMUState(i, &mut s);
        fmi3FreeFMUState(i, &mut s2);
        assert!(s.is_null() && s2.is_null());
        fmi3FreeInstance(i);
    }
}

/// xorshift64*: deterministic pseudo-random bytes.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545F4914F6CDD1D)
    }
}

#[test]
fn deserializing_garbage_never_panics() {
    let log = Log3::default();
    let i = ready3(&log);
    let mut rng = Rng(0x1234_5678_9abc_def1);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        let mut s: fmi3FMUState = null_mut();
        fmi3GetFMUState(i, &mut s);
        let mut size = 0;
        fmi3SerializedFMUStateSize(i, s, &mut size);
        let mut valid = vec![0u8; size];
        fmi3SerializeFMUState(i, s, valid.as_mut_ptr(), size);
        let mut out: fmi3FMUState = null_mut();
        for n in 0..2000 {
            let len = (rng.next() % (2 * size as u64 + 1)) as usize;
            let bytes: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
            assert_eq!(
                fmi3DeserializeFMUState(i, bytes.as_ptr(), len, &mut out),
                fmi3Status_fmi3Error,
                "{n}"
            );
        }
        // every truncation fails; single-byte corruptions fail or give a valid state
        for len in 0..size {
            assert_eq!(
                fmi3DeserializeFMUState(i, valid.as_ptr(), len, &mut out),
                fmi3Status_fmi3Error
            );
        }
        for pos in 0..size {
            let mut b = valid.clone();
            b[pos] ^= 1 << (rng.next() % 8);
            let st = fmi3DeserializeFMUState(i, b.as_ptr(), size, &mut out);
            assert!(st == fmi3Status_fmi3Error || st == fmi3Status_fmi3OK, "{pos}: {st}");
        }
        assert!(log.lock().unwrap().iter().all(|e| e.0 != fmi3Status_fmi3Fatal));
        assert!(log.lock().unwrap().iter().any(|e| e.2.contains("bad magic")));
        fmi3FreeFMUState(i, &mut out);
        fmi3FreeFMUState(i, &mut s);
        fmi3FreeInstance(i);
    }
}

#[test]
fn panic_becomes_error() {
    let c = ready2("panic2");
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi2SetReal(c, &VR_THRUST, 1, &666.0), fmi2Status_fmi2OK);
        // contained in this instance: Error (Fatal would forbid every further call)
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2Error);
        assert_eq!(last("panic2"), "fmi2DoStep: panic: the devil's thrust");
        let mut x = 0.0;
        assert_eq!(fmi2GetReal(c, &VR_H, 1, &mut x), fmi2Status_fmi2OK, "inspection");
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2Error);
        assert_eq!(last("panic2"), "fmi2DoStep: illegal call sequence in state Error");
        // reset recovers
        assert_eq!(fmi2Reset(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2OK);
        fmi2FreeInstance(c);
    }
    let log = Log3::default();
    let i = ready3(&log);
    // SAFETY: as above.
    unsafe {
        assert_eq!(fmi3SetFloat64(i, &VR_THRUST, 1, &666.0, 1), fmi3Status_fmi3OK);
        assert_eq!(step3(i, 0.0, 0.1), fmi3Status_fmi3Error);
        assert_eq!(last3(&log), "fmi3DoStep: panic: the devil's thrust");
        assert_eq!(fmi3Reset(i), fmi3Status_fmi3OK);
        fmi3FreeInstance(i);
    }
    assert!(log.lock().unwrap().iter().all(|e| e.0 == fmi3Status_fmi3Error));
}

#[test]
fn debug_logging_categories() {
    let c = new2("dbg2", true);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
        let logs = logs2("dbg2");
        assert!(logs.contains(&"fmi2EnterInitializationMode()".to_string()), "{logs:?}");
        assert!(
            logs.contains(&"Instantiated -> InitializationMode".to_string()),
            "{logs:?}"
        );
        let cats = [c"logEvents".as_ptr()];
        assert_eq!(fmi2SetDebugLogging(c, 1, 1, cats.as_ptr()), fmi2Status_fmi2OK);
        let before = logs2("dbg2").len();
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(
            logs2("dbg2")[before..],
            ["InitializationMode -> StepMode".to_string()][..]
        );
        let bad = [c"logEverything".as_ptr()];
        assert_eq!(fmi2SetDebugLogging(c, 1, 1, bad.as_ptr()), fmi2Status_fmi2Error);
        // only logEvents is on (FMI 2.0: "only debug messages according to the categories
        // argument"): the transition is logged, the Error message is not
        assert_eq!(last("dbg2"), "StepMode -> Error");
        assert_eq!(fmi2SetDebugLogging(c, 1, 0, null()), fmi2Status_fmi2OK);
        assert_eq!(fmi2SetDebugLogging(c, 1, 1, bad.as_ptr()), fmi2Status_fmi2Error);
        assert_eq!(
            last("dbg2"),
            "fmi2SetDebugLogging: unknown log category \"logEverything\""
        );
        assert_eq!(fmi2Reset(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2SetDebugLogging(c, 0, 0, null()), fmi2Status_fmi2OK);
        let before = logs2("dbg2").len();
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(logs2("dbg2").len(), before, "logging off: nothing logged");
        fmi2FreeInstance(c);
    }
    // logCalls shows the arguments
    let log = Log3::default();
    let i = new3(&log, true);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0);
        fmi3ExitInitializationMode(i);
        step3(i, 0.0, 0.5);
        fmi3FreeInstance(i);
    }
    let l = log.lock().unwrap();
    assert!(l.iter().any(|e| e.1 == "logCalls"
        && e.2 == "fmi3DoStep(currentCommunicationPoint=0, communicationStepSize=0.5, noSetFMUStatePriorToCurrentPoint=false)"));
    assert!(l
        .iter()
        .any(|e| e.1 == "logEvents" && e.2 == "InitializationMode -> StepMode"));
}

#[test]
fn many_instances_in_many_threads_agree() {
    fn simulate(name: &str) -> Vec<(u64, u64)> {
        let c = new2(name, false);
        // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
        // instances and FMU states of this library, one thread per instance.
        unsafe {
            assert_eq!(fmi2SetInteger(c, &VR_DRAG, 1, &2), fmi2Status_fmi2OK);
            assert_eq!(fmi2SetReal(c, &VR_THRUST, 1, &3.0), fmi2Status_fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
            assert_eq!(fmi2ExitInitializationMode(c), fmi2Status_fmi2OK);
        }
        let r = run2(c, 0.0, 300);
        // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
        // instances and FMU states of this library, one thread per instance.
        unsafe { fmi2FreeInstance(c) };
        r
    }
    let reference = simulate("thread-ref");
    let handles: Vec<_> = (0..4)
        .map(|t| std::thread::spawn(move || (0..5).map(|k| simulate(&format!("thread-{t}-{k}"))).collect::<Vec<_>>()))
        .collect();
    for h in handles {
        for r in h.join().unwrap() {
            assert_eq!(r, reference);
        }
    }
}

// ---------------------------------------------------------------- conformance findings

#[test]
fn logging_off_means_no_callback_at_all() {
    // FMI 3.0 2.3.1: with loggingOn = false "the logMessage callback function must not be
    // called by the FMU"; FMI 2.0 2.1.5: "logger should only be called for log categories
    // that were enabled".
    let c = new2_raw("quiet2", false);
    let cb = callbacks();
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2Error);
        assert_eq!(fmi2SetReal(c, &VR_MASS, 1, &0.0), fmi2Status_fmi2Error, "in Error");
        assert!(logs2("quiet2").is_empty(), "{:?}", logs2("quiet2"));
        // a failed instantiation with loggingOn = false is silent too
        let bad = fmi2Instantiate(
            c"quietbad".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            c"{x}".as_ptr(),
            null(),
            &cb,
            0,
            0,
        );
        assert!(bad.is_null());
        assert!(logs2("quietbad").is_empty());
        // switched on later: errors are reported; the Error category off: not any more
        assert_eq!(fmi2SetDebugLogging(c, 1, 0, null()), fmi2Status_fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2Error);
        assert_eq!(last("quiet2"), "fmi2DoStep: illegal call sequence in state Error");
        let events = [c"logEvents".as_ptr()];
        assert_eq!(fmi2SetDebugLogging(c, 1, 1, events.as_ptr()), fmi2Status_fmi2OK);
        let before = logs2("quiet2").len();
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2Error);
        assert_eq!(logs2("quiet2").len(), before, "logStatusError is off");
        fmi2FreeInstance(c);
    }
    let log = Log3::default();
    let i = new3_raw(&log, false);
    // SAFETY: as above.
    unsafe {
        assert_eq!(step3(i, 0.0, 0.1), fmi3Status_fmi3Error);
        assert_eq!(fmi3SetFloat64(i, &VR_MASS, 1, &0.0, 1), fmi3Status_fmi3Error);
        assert!(log.lock().unwrap().is_empty(), "{:?}", log.lock().unwrap());
        fmi3FreeInstance(i);
        let token = cstr(&instantiation_token::<FallingMass>(FmiVersion::V3));
        let env = &log as *const Log3 as *mut c_void;
        let me = fmi3InstantiateModelExchange(c"me".as_ptr(), token.as_ptr(), null(), false, false, env, Some(log3));
        assert!(me.is_null());
        let bad = fmi3InstantiateCoSimulation(
            c"b".as_ptr(),
            c"{x}".as_ptr(),
            null(),
            false,
            false,
            false,
            false,
            null(),
            0,
            env,
            Some(log3),
            None,
        );
        assert!(bad.is_null());
        assert!(log.lock().unwrap().is_empty(), "{:?}", log.lock().unwrap());
    }
}

#[test]
fn fmi3_set_debug_logging_switches_only_the_named_categories() {
    let log = Log3::default();
    let i = new3_raw(&log, true);
    let count = |cat: &str| log.lock().unwrap().iter().filter(|e| e.1 == cat).count();
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        // logCalls off: logEvents stays on
        let calls = [c"logCalls".as_ptr()];
        assert_eq!(fmi3SetDebugLogging(i, false, 1, calls.as_ptr()), fmi3Status_fmi3OK);
        let (c0, e0) = (count("logCalls"), count("logEvents"));
        assert_eq!(
            fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0),
            fmi3Status_fmi3OK
        );
        assert_eq!(count("logCalls"), c0);
        assert_eq!(count("logEvents"), e0 + 1);
        // logCalls on again (this call itself is not logged: it was off), nothing else changes
        assert_eq!(fmi3SetDebugLogging(i, true, 1, calls.as_ptr()), fmi3Status_fmi3OK);
        assert_eq!(fmi3ExitInitializationMode(i), fmi3Status_fmi3OK);
        assert_eq!(count("logCalls"), c0 + 1);
        assert_eq!(count("logEvents"), e0 + 2);
        // the Error category off: an error is not reported, the transition still is
        let errors = [c"logStatusError".as_ptr()];
        assert_eq!(fmi3SetDebugLogging(i, false, 1, errors.as_ptr()), fmi3Status_fmi3OK);
        assert_eq!(step3(i, 5.0, 0.1), fmi3Status_fmi3Error);
        assert_eq!(count("logStatusError"), 0);
        assert_eq!(last3(&log), "StepMode -> Terminated");
        // an unknown name changes nothing
        let bad = [c"logCalls".as_ptr(), c"nope".as_ptr()];
        assert_eq!(fmi3SetDebugLogging(i, false, 2, bad.as_ptr()), fmi3Status_fmi3Error);
        let c1 = count("logCalls");
        assert_eq!(fmi3Reset(i), fmi3Status_fmi3OK);
        assert_eq!(count("logCalls"), c1 + 1);
        fmi3FreeInstance(i);
    }
}

#[test]
fn stop_time_is_enforced_when_defined() {
    let c = new2("stop2", false);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 0.3), fmi2Status_fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Status_fmi2OK);
        // 30 steps of 0.01 accumulate rounding (0.30000000000000016): still accepted
        let mut t = 0.0;
        for _ in 0..30 {
            assert_eq!(fmi2DoStep(c, t, 0.01, 0), fmi2Status_fmi2OK, "t = {t}");
            t += 0.01;
        }
        assert!(t > 0.3);
        assert_eq!(fmi2DoStep(c, t, 0.01, 0), fmi2Status_fmi2Error);
        assert!(last("stop2").contains("after stopTime 0.3"), "{}", last("stop2"));
        // reset forgets the stop time
        assert_eq!(fmi2Reset(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.1), fmi2Status_fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 0), fmi2Status_fmi2OK, "stopTimeDefined = false");
        assert_eq!(fmi2Reset(c), fmi2Status_fmi2OK);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 1.0, 1, 0.5), fmi2Status_fmi2Error);
        assert!(last("stop2").contains("stopTime 0.5 must be finite and not before startTime 1"));
        fmi2FreeInstance(c);
    }
    let log = Log3::default();
    let i = new3(&log, false);
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(i, false, 0.0, 1.0, true, 1.2),
            fmi3Status_fmi3OK
        );
        assert_eq!(fmi3ExitInitializationMode(i), fmi3Status_fmi3OK);
        assert_eq!(step3(i, 1.0, 0.1), fmi3Status_fmi3OK);
        assert_eq!(step3(i, 1.1, 0.15), fmi3Status_fmi3Error);
        assert!(last3(&log).contains("would end after stopTime 1.2"), "{}", last3(&log));
        fmi3FreeInstance(i);
    }
}

#[test]
fn variables_with_initial_exact_can_be_set_before_initialization_ends() {
    // FMI 2.0 co-simulation state table, conditions 1 and 3; FMI 3.0 alike: h and v are
    // outputs with initial = "exact".
    let c = new2("exact2", false);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(
            fmi2SetReal(c, &VR_H, 1, &5.0),
            fmi2Status_fmi2OK,
            "{:?}",
            logs2("exact2")
        );
        assert_eq!(fmi2EnterInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!(real2(c, VR_H), 5.0);
        assert_eq!(fmi2SetReal(c, &VR_V, 1, &1.0), fmi2Status_fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Status_fmi2OK);
        assert_eq!((real2(c, VR_H), real2(c, VR_V)), (5.0, 1.0));
        assert_eq!(fmi2SetReal(c, &VR_H, 1, &1.0), fmi2Status_fmi2Error);
        assert_eq!(
            last("exact2"),
            "fmi2SetReal: variable h (vr 1) cannot be set in state StepMode: causality output, variability continuous, initial exact"
        );
        fmi2FreeInstance(c);
    }
    let log = Log3::default();
    let i = new3(&log, false);
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            fmi3SetFloat64(i, &VR_H, 1, &3.0, 1),
            fmi3Status_fmi3OK,
            "{:?}",
            log.lock().unwrap()
        );
        let mut h = 0.0;
        assert_eq!(fmi3GetFloat64(i, &VR_H, 1, &mut h, 1), fmi3Status_fmi3OK);
        assert_eq!(h, 3.0);
        // a calculated output still cannot be set
        assert_eq!(fmi3SetInt32(i, &VR_STEPS, 1, &1, 1), fmi3Status_fmi3Error);
        assert_eq!(
            last3(&log),
            "fmi3SetInt32: variable steps (vr 7) cannot be set: causality output"
        );
        fmi3FreeInstance(i);
    }
}

#[test]
fn fmu_state_can_be_saved_after_an_error() {
    let c = ready2("errsave2");
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2OK);
        assert_eq!(fmi2DoStep(c, 7.0, 0.1, 0), fmi2Status_fmi2Error);
        // FMI 2.0 state table: fmi2GetFMUstate in the error column (condition 7)
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut s), fmi2Status_fmi2OK, "{}", last("errsave2"));
        let mut size = 0;
        assert_eq!(fmi2SerializedFMUstateSize(c, s, &mut size), fmi2Status_fmi2OK);
        let mut buf = vec![0 as fmi2Byte; size];
        assert_eq!(fmi2SerializeFMUstate(c, s, buf.as_mut_ptr(), size), fmi2Status_fmi2OK);
        let mut s2: fmi2FMUstate = null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(c, buf.as_ptr(), size, &mut s2),
            fmi2Status_fmi2OK,
            "{}",
            last("errsave2")
        );
        assert_eq!(fmi2Reset(c), fmi2Status_fmi2OK);
        // restoring it restores the Error state it was taken in
        assert_eq!(fmi2SetFMUstate(c, s), fmi2Status_fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.1, 0.1, 0), fmi2Status_fmi2Error);
        assert_eq!(last("errsave2"), "fmi2DoStep: illegal call sequence in state Error");
        fmi2FreeFMUstate(c, &mut s);
        fmi2FreeFMUstate(c, &mut s2);
        fmi2FreeInstance(c);
    }
    let log = Log3::default();
    let i = ready3(&log);
    // SAFETY: as above.
    unsafe {
        assert_eq!(step3(i, 7.0, 0.1), fmi3Status_fmi3Error);
        // FMI 3.0 2.3.1: after Error the FMU is in Terminated, where the state can be saved
        let mut s: fmi3FMUState = null_mut();
        assert_eq!(fmi3GetFMUState(i, &mut s), fmi3Status_fmi3OK, "{}", last3(&log));
        assert_eq!(step3(i, 0.0, 0.1), fmi3Status_fmi3Error);
        assert_eq!(last3(&log), "fmi3DoStep: illegal call sequence in state Terminated");
        assert_eq!(fmi3FreeFMUState(i, &mut s), fmi3Status_fmi3OK);
        fmi3FreeInstance(i);
    }
}

#[test]
fn fmi3_min_max_violation_is_discard() {
    let log = Log3::default();
    let i = new3(&log, false);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        let (vrs, xs) = ([VR_G, VR_MASS], [5.0, 1000.0]);
        assert_eq!(
            fmi3SetFloat64(i, vrs.as_ptr(), 2, xs.as_ptr(), 2),
            fmi3Status_fmi3Discard
        );
        assert_eq!(
            log.lock().unwrap().last().map(|e| (e.0, e.1.clone())),
            Some((fmi3Status_fmi3Discard, "logStatusDiscard".to_string()))
        );
        assert!(last3(&log).contains("mass (vr 4): value 1000 is outside the range [0.1, 100]"));
        // nothing stored, still Instantiated
        let mut g = 0.0;
        assert_eq!(fmi3GetFloat64(i, &VR_G, 1, &mut g, 1), fmi3Status_fmi3OK);
        assert_eq!(g, 9.81);
        assert_eq!(
            fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0),
            fmi3Status_fmi3OK
        );
        // non-finite stays an Error
        assert_eq!(fmi3SetFloat64(i, &VR_G, 1, &f64::NAN, 1), fmi3Status_fmi3Error);
        fmi3FreeInstance(i);
    }
}

fn instantiate3_required(log: &Log3, vrs: *const u32, n: usize) -> fmi3Instance {
    let token = cstr(&instantiation_token::<FallingMass>(FmiVersion::V3));
    // SAFETY: valid strings; `vrs` as the test intends (NULL or `n` values).
    unsafe {
        fmi3InstantiateCoSimulation(
            c"req".as_ptr(),
            token.as_ptr(),
            null(),
            false,
            true,
            false,
            false,
            vrs,
            n,
            log as *const Log3 as *mut c_void,
            Some(log3),
            None,
        )
    }
}

#[test]
fn required_intermediate_variables_are_checked() {
    let log = Log3::default();
    let ok = [VR_H, VR_THRUST];
    let i = instantiate3_required(&log, ok.as_ptr(), 2);
    assert!(!i.is_null(), "{:?}", log.lock().unwrap());
    // SAFETY: a live instance.
    unsafe { fmi3FreeInstance(i) };
    let bad = [VR_H, 99];
    assert!(instantiate3_required(&log, bad.as_ptr(), 2).is_null());
    assert_eq!(
        last3(&log),
        "fmi3InstantiateCoSimulation: requiredIntermediateVariables: unknown value reference 99"
    );
    assert!(instantiate3_required(&log, null(), 1).is_null());
    assert_eq!(
        last3(&log),
        "fmi3InstantiateCoSimulation: requiredIntermediateVariables is NULL, but nRequiredIntermediateVariables = 1"
    );
    let i = instantiate3_required(&log, null(), 0);
    assert!(!i.is_null());
    // SAFETY: a live instance.
    unsafe { fmi3FreeInstance(i) };
}

static RAW: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// A logger that is not variadic, as fmpy's ctypes callback: it sees the message argument.
unsafe extern "C" fn raw_logger(
    _env: fmi2ComponentEnvironment,
    _name: fmi2String,
    _status: fmi2Status,
    _category: fmi2String,
    message: fmi2String,
) {
    // SAFETY: NUL-terminated by the FMU.
    let m = unsafe { CStr::from_ptr(message) };
    RAW.lock().unwrap().push(m.to_string_lossy().into_owned());
}

#[test]
fn fmi2_logger_gets_the_text_as_the_message() {
    type Fixed = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String);
    type Variadic = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    // SAFETY: what a ctypes host does: a fixed-argument function where a variadic one is
    // expected. On the C ABIs the FMUs are built for, a call with only the fixed arguments
    // passes them as for the fixed function.
    let logger = unsafe { std::mem::transmute::<Fixed, Variadic>(raw_logger) };
    let cb = fmi2CallbackFunctions {
        logger: Some(logger),
        ..callbacks()
    };
    // SAFETY: the test calls the FMU as a host must.
    unsafe {
        let c = fmi2Instantiate(
            c"raw".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid().as_ptr(),
            null(),
            &cb,
            0,
            1,
        );
        assert!(!c.is_null());
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), fmi2Status_fmi2Error);
        let bad = [c"100%s".as_ptr()];
        assert_eq!(fmi2SetDebugLogging(c, 1, 1, bad.as_ptr()), fmi2Status_fmi2Error);
        fmi2FreeInstance(c);
    }
    let raw = RAW.lock().unwrap();
    assert!(
        raw.contains(&"fmi2DoStep: illegal call sequence in state Instantiated".to_string()),
        "{raw:?}"
    );
    // '%' is doubled, so that a printf-style logger prints it as it is
    assert!(
        raw.contains(&"fmi2SetDebugLogging: unknown log category \"100%%s\"".to_string()),
        "{raw:?}"
    );
    // and the printf-style logger (fmi-sys's handler) does
    let c = new2("pct2", false);
    // SAFETY: as above.
    unsafe {
        let bad = [c"100%s".as_ptr()];
        assert_eq!(fmi2SetDebugLogging(c, 1, 1, bad.as_ptr()), fmi2Status_fmi2Error);
        fmi2FreeInstance(c);
    }
    assert_eq!(last("pct2"), "fmi2SetDebugLogging: unknown log category \"100%s\"");
}

#[test]
fn fmu_states_belong_to_their_instance() {
    let a = ready2("own-a");
    let b = ready2("own-b");
    // SAFETY: the test calls the FMU as a host must, except where it deliberately passes a
    // state of another instance or a freed one: the FMU refuses those without touching them.
    unsafe {
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(fmi2GetFMUstate(a, &mut s), fmi2Status_fmi2OK);
        assert_eq!(fmi2SetFMUstate(b, s), fmi2Status_fmi2Error);
        assert!(last("own-b").contains("was not created by this instance, or was already freed"));
        fmi2Reset(b);
        let mut copy = s;
        assert_eq!(fmi2FreeFMUstate(a, &mut s), fmi2Status_fmi2OK);
        assert!(s.is_null());
        // a second free of the same pointer is refused, not a double free
        assert_eq!(fmi2FreeFMUstate(a, &mut copy), fmi2Status_fmi2Error);
        assert!(last("own-a").contains("already freed"));
        assert_eq!(fmi2Reset(a), fmi2Status_fmi2OK);
        // NULL pointer arguments are ignored (FMI: "If a null pointer is provided, the call
        // is ignored"), and the instance stays usable
        assert_eq!(fmi2FreeFMUstate(a, null_mut()), fmi2Status_fmi2OK);
        let mut none: fmi2FMUstate = null_mut();
        assert_eq!(fmi2FreeFMUstate(a, &mut none), fmi2Status_fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(a), fmi2Status_fmi2OK);
        // states still held are freed by freeInstance (valgrind: no leak)
        let mut kept: fmi2FMUstate = null_mut();
        assert_eq!(fmi2GetFMUstate(a, &mut kept), fmi2Status_fmi2OK);
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
    let log = Log3::default();
    let i = ready3(&log);
    // SAFETY: as above.
    unsafe {
        assert_eq!(fmi3FreeFMUState(i, null_mut()), fmi3Status_fmi3OK);
        let mut s: fmi3FMUState = null_mut();
        assert_eq!(fmi3GetFMUState(i, &mut s), fmi3Status_fmi3OK);
        let mut s2: fmi3FMUState = null_mut();
        assert_eq!(fmi3GetFMUState(i, &mut s2), fmi3Status_fmi3OK);
        fmi3FreeInstance(i);
    }
}

#[test]
fn foreign_instance_pointers_are_refused() {
    // SAFETY: deliberate misuse with pointers to readable memory: the FMU reads the first word
    // only, finds no instance tag, and answers Error without touching anything else.
    unsafe {
        let mut zeros = [0u64; 64];
        let p = zeros.as_mut_ptr().cast::<c_void>();
        assert_eq!(fmi2DoStep(p, 0.0, 0.1, 0), fmi2Status_fmi2Error);
        assert_eq!(fmi2Reset(p), fmi2Status_fmi2Error);
        assert_eq!(step3(p, 0.0, 0.1), fmi3Status_fmi3Error);
        fmi2FreeInstance(p);
        fmi3FreeInstance(p);
        assert!(zeros.iter().all(|&w| w == 0), "nothing written");
        // misaligned: not even read
        let odd = zeros.as_mut_ptr().cast::<u8>().add(1).cast::<c_void>();
        assert_eq!(fmi2Terminate(odd), fmi2Status_fmi2Error);
        // an FMU state is not an instance
        let c = ready2("tag2");
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut s), fmi2Status_fmi2OK);
        assert_eq!(fmi2DoStep(s, 0.0, 0.1, 0), fmi2Status_fmi2Error);
        fmi2FreeInstance(s);
        assert_eq!(
            fmi2DoStep(c, 0.0, 0.1, 0),
            fmi2Status_fmi2OK,
            "the real instance is untouched"
        );
        fmi2FreeInstance(c);
    }
}

// ---------------------------------------------------------------- found by the C-API fuzzer

/// The bytes of FMU state `s` of FMI 3.0 instance `i`.
///
/// # Safety
/// `i` is a live instance and `s` one of its states.
unsafe fn serialized3(i: fmi3Instance, s: fmi3FMUState) -> Vec<u8> {
    let mut size = 0;
    // SAFETY: forwarded contract; the buffer is `size` bytes long.
    unsafe {
        assert_eq!(fmi3SerializedFMUStateSize(i, s, &mut size), fmi3Status_fmi3OK);
        let mut bytes = vec![0u8; size];
        assert_eq!(fmi3SerializeFMUState(i, s, bytes.as_mut_ptr(), size), fmi3Status_fmi3OK);
        bytes
    }
}

/// Parameters that are each in range but do not make a model (drag law 2 needs k > 0, which
/// `exit_initialization` and the model's `load` check): a state saved before initialization,
/// or after initialization failed, comes back from its bytes as it was, and the error stays
/// where it belongs, at exitInitializationMode.
#[test]
fn uninitialized_states_round_trip_through_their_bytes() {
    let log = Log3::default();
    let i = new3(&log, false);
    // SAFETY: the test calls the FMU as a host must: valid pointers and counts, live
    // instances and FMU states of this library, one thread per instance.
    unsafe {
        assert_eq!(fmi3SetInt64(i, &VR_DRAG, 1, &2, 1), fmi3Status_fmi3OK);
        assert_eq!(fmi3SetFloat64(i, &VR_K, 1, &0.0, 1), fmi3Status_fmi3OK);
        let mut before: fmi3FMUState = null_mut();
        assert_eq!(fmi3GetFMUState(i, &mut before), fmi3Status_fmi3OK);
        assert_eq!(
            fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0),
            fmi3Status_fmi3OK
        );
        assert_eq!(fmi3ExitInitializationMode(i), fmi3Status_fmi3Error);
        assert_eq!(last3(&log), "fmi3ExitInitializationMode: drag law needs k > 0");
        let mut failed: fmi3FMUState = null_mut();
        assert_eq!(fmi3GetFMUState(i, &mut failed), fmi3Status_fmi3OK);
        for s in [before, failed] {
            let bytes = serialized3(i, s);
            let mut back: fmi3FMUState = null_mut();
            assert_eq!(
                fmi3DeserializeFMUState(i, bytes.as_ptr(), bytes.len(), &mut back),
                fmi3Status_fmi3OK,
                "{}",
                last3(&log)
            );
            assert_eq!(serialized3(i, back), bytes);
            assert_eq!(fmi3SetFMUState(i, back), fmi3Status_fmi3OK);
            let mut drag = 0i64;
            assert_eq!(fmi3GetInt64(i, &VR_DRAG, 1, &mut drag, 1), fmi3Status_fmi3OK);
            assert_eq!(drag, 2);
            assert_eq!(fmi3FreeFMUState(i, &mut back), fmi3Status_fmi3OK);
        }
        // restored before initialization: initialization fails again, as it should
        assert_eq!(fmi3SetFMUState(i, before), fmi3Status_fmi3OK);
        assert_eq!(
            fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0),
            fmi3Status_fmi3OK
        );
        assert_eq!(fmi3ExitInitializationMode(i), fmi3Status_fmi3Error);
        fmi3FreeInstance(i);
    }
}

/// A serialized state whose bytes were altered to hold a value no set could have stored (a
/// parameter out of its range) is refused, although the model's own `load` does not check it;
/// so is one whose FMI state says it was saved before initialization while its model was
/// initialized.
#[test]
fn a_loaded_state_holds_only_values_a_set_could_store() {
    let log = Log3::default();
    let i = new3(&log, false);
    // SAFETY: as above.
    unsafe {
        assert_eq!(fmi3SetFloat64(i, &VR_MASS, 1, &2.5, 1), fmi3Status_fmi3OK);
        assert_eq!(
            fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0),
            fmi3Status_fmi3OK
        );
        assert_eq!(fmi3ExitInitializationMode(i), fmi3Status_fmi3OK);
        let mut s: fmi3FMUState = null_mut();
        assert_eq!(fmi3GetFMUState(i, &mut s), fmi3Status_fmi3OK);
        let mut bytes = serialized3(i, s);
        let at = bytes
            .windows(8)
            .position(|w| w == 2.5f64.to_le_bytes())
            .expect("the mass in the state");
        bytes[at..at + 8].copy_from_slice(&1e6f64.to_le_bytes());
        let mut back: fmi3FMUState = null_mut();
        assert_eq!(
            fmi3DeserializeFMUState(i, bytes.as_ptr(), bytes.len(), &mut back),
            fmi3Status_fmi3Error
        );
        assert_eq!(
            last3(&log),
            "fmi3DeserializeFMUState: serialized state: variable mass (vr 4): value 1000000 is outside the range [0.1, 100]"
        );
        assert_eq!(fmi3Reset(i), fmi3Status_fmi3OK);
        // the FMI state (after magic, format and model tag) from StepMode (4) to Instantiated (1)
        let mut bytes = serialized3(i, s);
        assert_eq!(bytes[28..32], 4u32.to_le_bytes());
        bytes[28..32].copy_from_slice(&1u32.to_le_bytes());
        assert_eq!(
            fmi3DeserializeFMUState(i, bytes.as_ptr(), bytes.len(), &mut back),
            fmi3Status_fmi3Error
        );
        assert_eq!(
            last3(&log),
            "fmi3DeserializeFMUState: serialized state: the FMI state and the model's initialization disagree"
        );
        fmi3FreeInstance(i);
    }
}

/// A step whose end is past the largest float is refused, so time never becomes infinite; and
/// the example model fails a step that would overflow, keeping its state.
#[test]
fn steps_that_overflow_are_errors() {
    let log = Log3::default();
    let i = new3(&log, false);
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(i, false, 0.0, 1e308, false, 0.0),
            fmi3Status_fmi3OK
        );
        assert_eq!(fmi3ExitInitializationMode(i), fmi3Status_fmi3OK);
        assert_eq!(step3(i, 1e308, 1e308), fmi3Status_fmi3Error);
        assert!(last3(&log).ends_with("ends past the largest time"), "{}", last3(&log));
        fmi3FreeInstance(i);
    }
    let i = new3(&log, false);
    // SAFETY: as above.
    unsafe {
        assert_eq!(fmi3SetFloat64(i, &VR_MASS, 1, &0.1, 1), fmi3Status_fmi3OK);
        assert_eq!(
            fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0),
            fmi3Status_fmi3OK
        );
        assert_eq!(fmi3ExitInitializationMode(i), fmi3Status_fmi3OK);
        assert_eq!(fmi3SetFloat64(i, &VR_THRUST, 1, &f64::MAX, 1), fmi3Status_fmi3OK);
        assert_eq!(step3(i, 0.0, 0.01), fmi3Status_fmi3Error);
        assert!(
            last3(&log).starts_with("fmi3DoStep: the step overflows"),
            "{}",
            last3(&log)
        );
        let mut hv = [0.0; 2];
        let vrs = [VR_H, VR_V];
        assert_eq!(
            fmi3GetFloat64(i, vrs.as_ptr(), 2, hv.as_mut_ptr(), 2),
            fmi3Status_fmi3OK
        );
        assert_eq!(hv, [10.0, 0.0]);
        fmi3FreeInstance(i);
    }
}
