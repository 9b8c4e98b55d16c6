//! The FMI co-simulation state machine as data: the states an instance can be in, one
//! [`Rule`] per exported function saying in which states it may be called (bit masks, as in
//! the Reference FMUs), and the per-variable rule for when a variable may be set.
//!
//! Only the states a co-simulation FMU without event mode, clocks, configuration mode or
//! asynchronous steps can reach exist here. Functions that need any other state (Model
//! Exchange functions, event mode, `fmi2CancelStep`, ...) have the empty mask, so calling them
//! is reported as an illegal call sequence, which is exactly what the standard says it is.

use std::fmt;

use crate::model::{Causality, Initial, Variability, Variable};
use crate::xml::FmiVersion;

/// The state of an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum State {
    /// After instantiate and reset.
    Instantiated = 1,
    /// Between enter- and exitInitializationMode.
    InitializationMode = 2,
    /// After exitInitializationMode (FMI 2.0 `stepComplete`).
    StepMode = 4,
    /// After terminate.
    Terminated = 8,
    /// FMI 2.0 only, after a call returned Error: free, reset, set-FMU-state, inspection and
    /// get-FMU-state. (FMI 3.0 enters Terminated instead.)
    Error = 16,
    /// After a call returned Fatal: only free. (Never entered: the layer does not return
    /// Fatal; kept so that the masks say what the standard says.)
    Fatal = 32,
}

impl State {
    /// All states, in order.
    pub const ALL: [State; 6] = [
        State::Instantiated,
        State::InitializationMode,
        State::StepMode,
        State::Terminated,
        State::Error,
        State::Fatal,
    ];

    /// The state stored in a serialized FMU state, if `bits` names one that can be saved.
    pub fn from_saved(bits: u8) -> Option<State> {
        [
            State::Instantiated,
            State::InitializationMode,
            State::StepMode,
            State::Terminated,
            State::Error,
        ]
        .into_iter()
        .find(|s| *s as u8 == bits)
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// A set of states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateSet(u8);

impl StateSet {
    /// No state.
    pub const EMPTY: StateSet = StateSet(0);

    /// The set with `s` added.
    pub const fn with(self, s: State) -> StateSet {
        StateSet(self.0 | s as u8)
    }

    /// Whether `s` is in the set.
    #[inline]
    pub const fn contains(self, s: State) -> bool {
        self.0 & s as u8 != 0
    }
}

const fn set(states: &[State]) -> StateSet {
    let mut bits = 0;
    let mut i = 0;
    while i < states.len() {
        bits |= states[i] as u8;
        i += 1;
    }
    StateSet(bits)
}

use State::{Error as ERR, Fatal as FAT, InitializationMode as INI, Instantiated as INS};
use State::{StepMode as STP, Terminated as TRM};

/// No state: the function needs a state this FMU never enters.
pub const NEVER: StateSet = set(&[]);
/// Every state, Fatal included (only freeInstance).
pub const ANY: StateSet = set(&[INS, INI, STP, TRM, ERR, FAT]);
/// Every state but Fatal.
pub const ALIVE: StateSet = set(&[INS, INI, STP, TRM, ERR]);
/// Where variable values can be read in FMI 2.0 (Error: for inspection).
pub const GETTABLE: StateSet = set(&[INI, STP, TRM, ERR]);
/// Where variable values can be read in FMI 3.0: also Instantiated (start values, as in the
/// standard's state table and the Reference FMUs' masks).
pub const GETTABLE3: StateSet = set(&[INS, INI, STP, TRM, ERR]);
/// Where some variable can be set (the variable's own rule is [`may_set`]).
pub const SETTABLE: StateSet = set(&[INS, INI, STP]);
/// Where the FMU state can be saved in FMI 3.0 (after an Error the instance is in
/// Terminated, where it can be saved too).
pub const SAVABLE: StateSet = set(&[INS, INI, STP, TRM]);
/// Where the FMU state can be saved in FMI 2.0: also in Error (the state table's condition
/// 7, "always, but retrieved values are usable for debugging only").
pub const SAVABLE2: StateSet = set(&[INS, INI, STP, TRM, ERR]);

/// Which states a function may be called in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rule {
    /// The C function name, used in log messages.
    pub name: &'static str,
    /// Which API the function belongs to (an instance only accepts its own API).
    pub version: FmiVersion,
    /// States in which the call is legal.
    pub allowed: StateSet,
}

const fn rule(name: &'static str, version: FmiVersion, allowed: StateSet) -> Rule {
    Rule { name, version, allowed }
}

/// Whether `var` may be set in state `state`; `Err` is the reason, ready for the log. The
/// standards' conditions (FMI 2.0 co-simulation state table conditions 1, 3, 6; FMI 3.0
/// 2.3.2-2.3.4 alike), with inputs also settable in Instantiated (their start values):
/// - Instantiated: variability != constant with initial = exact or approx, or an input;
/// - InitializationMode: variability != constant with initial = exact, or an input;
/// - StepMode: an input, or a tunable parameter.
pub fn may_set(var: &Variable, state: State) -> Result<(), String> {
    if settable_in(var, state) {
        return Ok(());
    }
    let input = matches!(var.causality, Causality::Input);
    let initial = settable_initial(var);
    let id = format!("variable {} (vr {}) cannot be set", var.name, var.vr);
    let settable_somewhere = input || matches!(initial, Some(Initial::Exact | Initial::Approx));
    if settable_somewhere {
        Err(format!(
            "{id} in state {state}: causality {}, variability {}{}",
            var.causality.name(),
            var.variability.name(),
            initial.map(|i| format!(", initial {}", i.name())).unwrap_or_default()
        ))
    } else {
        Err(format!("{id}: causality {}", var.causality.name()))
    }
}

/// The `initial` that decides where `var` may be set: its effective one, none for constants.
const fn settable_initial(var: &Variable) -> Option<Initial> {
    match var.variability {
        Variability::Constant => None,
        _ => var.effective_initial(),
    }
}

/// The decision of [`may_set`] without its message: whether `var` may be set in `state`.
/// A `const fn`, so that [`crate::lookup`] can tabulate it per variable at compile time.
pub const fn settable_in(var: &Variable, state: State) -> bool {
    let input = matches!(var.causality, Causality::Input);
    let initial = settable_initial(var);
    match state {
        State::Instantiated => input || matches!(initial, Some(Initial::Exact | Initial::Approx)),
        State::InitializationMode => input || matches!(initial, Some(Initial::Exact)),
        State::StepMode => {
            input || (matches!(var.causality, Causality::Parameter) && matches!(var.variability, Variability::Tunable))
        }
        _ => false,
    }
}

macro_rules! rules {
    ($version:expr; $($id:ident = $name:literal : $mask:expr;)*) => {
        $(
            #[doc = concat!("`", $name, "`")]
            pub const $id: Rule = rule($name, $version, $mask);
        )*
        /// Every rule of this API, for tests and documentation.
        pub const ALL: &[Rule] = &[$($id),*];
    };
}

/// The FMI 2.0 co-simulation functions.
pub mod fmi2 {
    use super::*;
    rules! { FmiVersion::V2;
        SET_DEBUG_LOGGING = "fmi2SetDebugLogging": ALIVE;
        FREE_INSTANCE = "fmi2FreeInstance": ANY;
        SETUP_EXPERIMENT = "fmi2SetupExperiment": set(&[INS]);
        ENTER_INITIALIZATION_MODE = "fmi2EnterInitializationMode": set(&[INS]);
        EXIT_INITIALIZATION_MODE = "fmi2ExitInitializationMode": set(&[INI]);
        TERMINATE = "fmi2Terminate": set(&[STP]);
        RESET = "fmi2Reset": ALIVE;
        GET_REAL = "fmi2GetReal": GETTABLE;
        GET_INTEGER = "fmi2GetInteger": GETTABLE;
        GET_BOOLEAN = "fmi2GetBoolean": GETTABLE;
        GET_STRING = "fmi2GetString": GETTABLE;
        SET_REAL = "fmi2SetReal": SETTABLE;
        SET_INTEGER = "fmi2SetInteger": SETTABLE;
        SET_BOOLEAN = "fmi2SetBoolean": SETTABLE;
        SET_STRING = "fmi2SetString": SETTABLE;
        GET_FMU_STATE = "fmi2GetFMUstate": SAVABLE2;
        SET_FMU_STATE = "fmi2SetFMUstate": ALIVE;
        FREE_FMU_STATE = "fmi2FreeFMUstate": ALIVE;
        SERIALIZED_FMU_STATE_SIZE = "fmi2SerializedFMUstateSize": ALIVE;
        SERIALIZE_FMU_STATE = "fmi2SerializeFMUstate": ALIVE;
        DESERIALIZE_FMU_STATE = "fmi2DeSerializeFMUstate": ALIVE;
        GET_DIRECTIONAL_DERIVATIVE = "fmi2GetDirectionalDerivative": GETTABLE;
        SET_REAL_INPUT_DERIVATIVES = "fmi2SetRealInputDerivatives": SETTABLE;
        GET_REAL_OUTPUT_DERIVATIVES = "fmi2GetRealOutputDerivatives": set(&[STP, TRM, ERR]);
        DO_STEP = "fmi2DoStep": set(&[STP]);
        CANCEL_STEP = "fmi2CancelStep": NEVER;
        GET_STATUS = "fmi2GetStatus": set(&[STP, TRM]);
        GET_REAL_STATUS = "fmi2GetRealStatus": set(&[STP, TRM]);
        GET_INTEGER_STATUS = "fmi2GetIntegerStatus": set(&[STP, TRM]);
        GET_BOOLEAN_STATUS = "fmi2GetBooleanStatus": set(&[STP, TRM]);
        GET_STRING_STATUS = "fmi2GetStringStatus": set(&[STP, TRM]);
    }
}

/// The FMI 3.0 functions (co-simulation; Model Exchange and Scheduled Execution functions
/// need states this FMU never enters).
pub mod fmi3 {
    use super::*;
    rules! { FmiVersion::V3;
        SET_DEBUG_LOGGING = "fmi3SetDebugLogging": ALIVE;
        FREE_INSTANCE = "fmi3FreeInstance": ANY;
        ENTER_INITIALIZATION_MODE = "fmi3EnterInitializationMode": set(&[INS]);
        EXIT_INITIALIZATION_MODE = "fmi3ExitInitializationMode": set(&[INI]);
        ENTER_EVENT_MODE = "fmi3EnterEventMode": NEVER;
        TERMINATE = "fmi3Terminate": set(&[STP]);
        RESET = "fmi3Reset": ALIVE;
        GET_FLOAT32 = "fmi3GetFloat32": GETTABLE3;
        GET_FLOAT64 = "fmi3GetFloat64": GETTABLE3;
        GET_INT8 = "fmi3GetInt8": GETTABLE3;
        GET_UINT8 = "fmi3GetUInt8": GETTABLE3;
        GET_INT16 = "fmi3GetInt16": GETTABLE3;
        GET_UINT16 = "fmi3GetUInt16": GETTABLE3;
        GET_INT32 = "fmi3GetInt32": GETTABLE3;
        GET_UINT32 = "fmi3GetUInt32": GETTABLE3;
        GET_INT64 = "fmi3GetInt64": GETTABLE3;
        GET_UINT64 = "fmi3GetUInt64": GETTABLE3;
        GET_BOOLEAN = "fmi3GetBoolean": GETTABLE3;
        GET_STRING = "fmi3GetString": GETTABLE3;
        GET_BINARY = "fmi3GetBinary": GETTABLE3;
        GET_CLOCK = "fmi3GetClock": GETTABLE3;
        SET_FLOAT32 = "fmi3SetFloat32": SETTABLE;
        SET_FLOAT64 = "fmi3SetFloat64": SETTABLE;
        SET_INT8 = "fmi3SetInt8": SETTABLE;
        SET_UINT8 = "fmi3SetUInt8": SETTABLE;
        SET_INT16 = "fmi3SetInt16": SETTABLE;
        SET_UINT16 = "fmi3SetUInt16": SETTABLE;
        SET_INT32 = "fmi3SetInt32": SETTABLE;
        SET_UINT32 = "fmi3SetUInt32": SETTABLE;
        SET_INT64 = "fmi3SetInt64": SETTABLE;
        SET_UINT64 = "fmi3SetUInt64": SETTABLE;
        SET_BOOLEAN = "fmi3SetBoolean": SETTABLE;
        SET_STRING = "fmi3SetString": SETTABLE;
        SET_BINARY = "fmi3SetBinary": SETTABLE;
        SET_CLOCK = "fmi3SetClock": SETTABLE;
        GET_NUMBER_OF_VARIABLE_DEPENDENCIES = "fmi3GetNumberOfVariableDependencies": ALIVE;
        GET_VARIABLE_DEPENDENCIES = "fmi3GetVariableDependencies": ALIVE;
        GET_FMU_STATE = "fmi3GetFMUState": SAVABLE;
        SET_FMU_STATE = "fmi3SetFMUState": ALIVE;
        FREE_FMU_STATE = "fmi3FreeFMUState": ALIVE;
        SERIALIZED_FMU_STATE_SIZE = "fmi3SerializedFMUStateSize": ALIVE;
        SERIALIZE_FMU_STATE = "fmi3SerializeFMUState": ALIVE;
        DESERIALIZE_FMU_STATE = "fmi3DeserializeFMUState": ALIVE;
        GET_DIRECTIONAL_DERIVATIVE = "fmi3GetDirectionalDerivative": GETTABLE;
        GET_ADJOINT_DERIVATIVE = "fmi3GetAdjointDerivative": GETTABLE;
        ENTER_CONFIGURATION_MODE = "fmi3EnterConfigurationMode": set(&[INS, STP]);
        EXIT_CONFIGURATION_MODE = "fmi3ExitConfigurationMode": NEVER;
        GET_INTERVAL_DECIMAL = "fmi3GetIntervalDecimal": GETTABLE;
        GET_INTERVAL_FRACTION = "fmi3GetIntervalFraction": GETTABLE;
        GET_SHIFT_DECIMAL = "fmi3GetShiftDecimal": GETTABLE;
        GET_SHIFT_FRACTION = "fmi3GetShiftFraction": GETTABLE;
        SET_INTERVAL_DECIMAL = "fmi3SetIntervalDecimal": SETTABLE;
        SET_INTERVAL_FRACTION = "fmi3SetIntervalFraction": SETTABLE;
        SET_SHIFT_DECIMAL = "fmi3SetShiftDecimal": SETTABLE;
        SET_SHIFT_FRACTION = "fmi3SetShiftFraction": SETTABLE;
        EVALUATE_DISCRETE_STATES = "fmi3EvaluateDiscreteStates": NEVER;
        UPDATE_DISCRETE_STATES = "fmi3UpdateDiscreteStates": NEVER;
        ENTER_CONTINUOUS_TIME_MODE = "fmi3EnterContinuousTimeMode": NEVER;
        COMPLETED_INTEGRATOR_STEP = "fmi3CompletedIntegratorStep": NEVER;
        SET_TIME = "fmi3SetTime": NEVER;
        SET_CONTINUOUS_STATES = "fmi3SetContinuousStates": NEVER;
        GET_CONTINUOUS_STATE_DERIVATIVES = "fmi3GetContinuousStateDerivatives": NEVER;
        GET_EVENT_INDICATORS = "fmi3GetEventIndicators": NEVER;
        GET_CONTINUOUS_STATES = "fmi3GetContinuousStates": NEVER;
        GET_NOMINALS_OF_CONTINUOUS_STATES = "fmi3GetNominalsOfContinuousStates": NEVER;
        GET_NUMBER_OF_EVENT_INDICATORS = "fmi3GetNumberOfEventIndicators": NEVER;
        GET_NUMBER_OF_CONTINUOUS_STATES = "fmi3GetNumberOfContinuousStates": NEVER;
        ENTER_STEP_MODE = "fmi3EnterStepMode": NEVER;
        GET_OUTPUT_DERIVATIVES = "fmi3GetOutputDerivatives": set(&[STP, TRM, ERR]);
        DO_STEP = "fmi3DoStep": set(&[STP]);
        ACTIVATE_MODEL_PARTITION = "fmi3ActivateModelPartition": NEVER;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all() -> impl Iterator<Item = &'static Rule> {
        fmi2::ALL.iter().chain(fmi3::ALL)
    }

    #[test]
    fn names_unique_and_prefixed() {
        let rules: Vec<_> = all().collect();
        for (i, r) in rules.iter().enumerate() {
            assert!(rules[..i].iter().all(|q| q.name != r.name), "{}", r.name);
            let prefix = match r.version {
                FmiVersion::V2 => "fmi2",
                FmiVersion::V3 => "fmi3",
            };
            assert!(r.name.starts_with(prefix), "{}", r.name);
        }
        assert_eq!(fmi2::ALL.len(), 31);
        // every function of the headers but GetVersion/GetTypesPlatform and the instantiates
        assert_eq!(fmi3::ALL.len(), 71);
    }

    #[test]
    fn fatal_allows_only_free() {
        for r in all() {
            assert_eq!(
                r.allowed.contains(State::Fatal),
                r.name.ends_with("FreeInstance"),
                "{}",
                r.name
            );
        }
    }

    #[test]
    fn error_allows_only_recovery_and_inspection() {
        for r in all() {
            if r.allowed.contains(State::Error) {
                let n = &r.name[4..];
                assert!(
                    n == "FreeInstance"
                        || n == "Reset"
                        || n == "SetDebugLogging"
                        || n.starts_with("Get")
                        || n.contains("FMUstate")
                        || n.contains("FMUState"),
                    "{}",
                    r.name
                );
                // FMI 2.0 may save the state in Error (FMI 3.0 is in Terminated instead)
                assert!(!n.starts_with("GetFMUState"));
            }
        }
    }

    #[test]
    fn life_cycle_masks() {
        for (rule, only) in [
            (fmi2::DO_STEP, State::StepMode),
            (fmi3::DO_STEP, State::StepMode),
            (fmi2::ENTER_INITIALIZATION_MODE, State::Instantiated),
            (fmi3::ENTER_INITIALIZATION_MODE, State::Instantiated),
            (fmi2::EXIT_INITIALIZATION_MODE, State::InitializationMode),
            (fmi3::EXIT_INITIALIZATION_MODE, State::InitializationMode),
            (fmi2::TERMINATE, State::StepMode),
            (fmi3::TERMINATE, State::StepMode),
        ] {
            for s in State::ALL {
                assert_eq!(rule.allowed.contains(s), s == only, "{} {s}", rule.name);
            }
        }
        assert!(State::ALL.iter().all(|&s| !fmi2::CANCEL_STEP.allowed.contains(s)));
        assert!(!fmi2::GET_REAL.allowed.contains(State::Instantiated));
        assert!(fmi3::SET_FLOAT64.allowed.contains(State::Instantiated));
    }

    #[test]
    fn variable_set_rules() {
        use crate::model::VarType;
        let v = |c, var| Variable::new("x", 1, VarType::Float64, c, var);
        let fixed = v(Causality::Parameter, Variability::Fixed);
        let tunable = v(Causality::Parameter, Variability::Tunable);
        let input = v(Causality::Input, Variability::Continuous);
        let output = v(Causality::Output, Variability::Continuous);
        for s in [State::Instantiated, State::InitializationMode] {
            assert!(may_set(&fixed, s).is_ok());
        }
        assert!(may_set(&fixed, State::StepMode)
            .unwrap_err()
            .contains("in state StepMode"));
        assert!(may_set(&tunable, State::StepMode).is_ok());
        assert!(may_set(&input, State::StepMode).is_ok());
        assert!(may_set(&input, State::Terminated).is_err());
        assert_eq!(
            may_set(&output, State::Instantiated).unwrap_err(),
            "variable x (vr 1) cannot be set: causality output"
        );
        // a non-constant variable with initial = exact: Instantiated and initialization
        // only; approx: Instantiated only
        let exact = output.initial(Initial::Exact);
        let approx = v(Causality::Local, Variability::Continuous).initial(Initial::Approx);
        assert!(may_set(&exact, State::Instantiated).is_ok());
        assert!(may_set(&exact, State::InitializationMode).is_ok());
        assert!(may_set(&exact, State::StepMode).unwrap_err().contains("initial exact"));
        assert!(may_set(&approx, State::Instantiated).is_ok());
        assert!(may_set(&approx, State::InitializationMode).is_err());
        let constant = v(Causality::Output, Variability::Constant).initial(Initial::Exact);
        assert!(may_set(&constant, State::Instantiated).is_err());
        for s in State::ALL {
            assert_eq!(State::from_saved(s as u8).is_some(), SAVABLE2.contains(s));
        }
    }
}
