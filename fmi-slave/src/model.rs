//! The safe side: the [`Model`] trait a model implements and the static variable table it
//! describes itself with.
//!
//! A model is a plain value (`Clone + Default`). `Default` gives the start values; the layer
//! reads the `start` attributes of the model description from `M::default()` through
//! [`Model::get`], so start values exist in exactly one place.

use crate::serialize::{StateError, StateReader, StateWriter};

/// The scalar type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// FMI 2.0 `Real`, FMI 3.0 `Float64`.
    Float64,
    /// FMI 2.0 `Integer`, FMI 3.0 `Int32`.
    Int32,
    /// `Boolean` in both versions.
    Boolean,
    /// An enumeration of the given type, values `1..=items.len()`. Accessed through
    /// `fmi2Get/SetInteger` (FMI 2.0) and `fmi3Get/SetInt64` (FMI 3.0).
    Enumeration(&'static EnumerationType),
}

impl VarType {
    /// The FMI 3.0 element name, also used in messages.
    pub const fn name(self) -> &'static str {
        match self {
            VarType::Float64 => "Float64",
            VarType::Int32 => "Int32",
            VarType::Boolean => "Boolean",
            VarType::Enumeration(_) => "Enumeration",
        }
    }
}

/// A named enumeration type (FMI 2.0 `SimpleType`/`Enumeration`, FMI 3.0 `EnumerationType`).
#[derive(Debug, PartialEq, Eq)]
pub struct EnumerationType {
    /// Type name, unique among the model's enumeration types.
    pub name: &'static str,
    /// Description of the type.
    pub description: &'static str,
    /// The items; item `i` (0-based) has the value `i + 1`.
    pub items: &'static [EnumItem],
}

/// One item of an [`EnumerationType`].
#[derive(Debug, PartialEq, Eq)]
pub struct EnumItem {
    /// Item name.
    pub name: &'static str,
    /// Item description.
    pub description: &'static str,
}

/// FMI causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the environment before initialization (and in step mode if tunable).
    Parameter,
    /// Computed by the model from parameters during initialization.
    CalculatedParameter,
    /// Set by the environment in instantiated, initialization and step mode.
    Input,
    /// Computed by the model.
    Output,
    /// Internal, visible but not settable.
    Local,
    /// The independent variable (time). Exactly one per model; the layer serves its value.
    Independent,
}

impl Causality {
    /// The attribute value in the model description.
    pub const fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }
}

/// FMI variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// Never changes.
    Constant,
    /// Changes only before/at initialization.
    Fixed,
    /// Changes only at events (settable in step mode for parameters).
    Tunable,
    /// Changes only at communication points / events.
    Discrete,
    /// May change continuously (Float64 only).
    Continuous,
}

impl Variability {
    /// The attribute value in the model description.
    pub const fn name(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// FMI `initial` attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    /// Initialized with the start value.
    Exact,
    /// Start value is a guess, the model computes the value during initialization.
    Approx,
    /// Computed during initialization, no start value.
    Calculated,
}

impl Initial {
    /// The attribute value in the model description.
    pub const fn name(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}

/// A value crossing the model boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// For [`VarType::Float64`].
    Float64(f64),
    /// For [`VarType::Int32`].
    Int32(i32),
    /// For [`VarType::Boolean`].
    Boolean(bool),
    /// For [`VarType::Enumeration`]: the item value, `1..=n`.
    Enumeration(i32),
}

impl Value {
    /// Whether this value is of the variant `ty` expects.
    #[inline]
    pub fn fits(self, ty: VarType) -> bool {
        matches!(
            (self, ty),
            (Value::Float64(_), VarType::Float64)
                | (Value::Int32(_), VarType::Int32)
                | (Value::Boolean(_), VarType::Boolean)
                | (Value::Enumeration(_), VarType::Enumeration(_))
        )
    }
}

/// One row of the variable table. Build rows in a `const` with [`Variable::new`] and the
/// builder methods:
///
/// ```
/// use fmi_slave::{Causality, Variability, Variable, VarType};
/// const MASS: Variable = Variable::new("m", 1, VarType::Float64, Causality::Parameter, Variability::Fixed)
///     .unit("kg").min(0.0).description("mass");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    /// Variable name (unique).
    pub name: &'static str,
    /// Value reference (unique).
    pub vr: u32,
    /// Scalar type.
    pub ty: VarType,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Explicit `initial`, or `None` for the standard's default.
    pub initial: Option<Initial>,
    /// Unit name (Float64 only); the layer writes the unit definitions.
    pub unit: Option<&'static str>,
    /// Lower bound (Float64, Int32), checked on set.
    pub min: Option<f64>,
    /// Upper bound (Float64, Int32), checked on set.
    pub max: Option<f64>,
    /// Description.
    pub description: &'static str,
    /// Outputs only: the inputs (value references) the output depends on directly, i.e.
    /// within the same communication point (direct feedthrough). Empty by default: the
    /// output is computed in doStep and depends on no input directly; the model
    /// descriptions then say `dependencies=""`.
    pub dependencies: &'static [u32],
}

impl Variable {
    /// A row with no initial, unit, bounds or description.
    pub const fn new(name: &'static str, vr: u32, ty: VarType, causality: Causality, variability: Variability) -> Self {
        Variable {
            name,
            vr,
            ty,
            causality,
            variability,
            initial: None,
            unit: None,
            min: None,
            max: None,
            description: "",
            dependencies: &[],
        }
    }

    /// The independent variable `time` (Float64, unit `s`, continuous).
    pub const fn time(vr: u32) -> Self {
        Variable::new(
            "time",
            vr,
            VarType::Float64,
            Causality::Independent,
            Variability::Continuous,
        )
        .unit("s")
        .description("Simulation time")
    }

    /// A continuous Float64 output with a unit: the commonest row of a co-simulation table.
    pub const fn output(name: &'static str, vr: u32, unit: &'static str, description: &'static str) -> Self {
        Variable::new(name, vr, VarType::Float64, Causality::Output, Variability::Continuous)
            .unit(unit)
            .description(description)
    }

    /// A discrete Float64 output with a unit (it changes only at communication points).
    pub const fn discrete_output(name: &'static str, vr: u32, unit: &'static str, description: &'static str) -> Self {
        Variable::new(name, vr, VarType::Float64, Causality::Output, Variability::Discrete)
            .unit(unit)
            .description(description)
    }

    /// A continuous Float64 input with a unit (its start value comes from the model's default).
    pub const fn input(name: &'static str, vr: u32, unit: &'static str, description: &'static str) -> Self {
        Variable::new(name, vr, VarType::Float64, Causality::Input, Variability::Continuous)
            .unit(unit)
            .description(description)
    }

    /// A fixed Float64 parameter with a unit and the range `[min, max]` the layer enforces.
    pub const fn parameter(
        name: &'static str,
        vr: u32,
        unit: &'static str,
        min: f64,
        max: f64,
        description: &'static str,
    ) -> Self {
        Variable::new(name, vr, VarType::Float64, Causality::Parameter, Variability::Fixed)
            .unit(unit)
            .min(min)
            .max(max)
            .description(description)
    }

    /// Sets `initial`.
    pub const fn initial(mut self, initial: Initial) -> Self {
        self.initial = Some(initial);
        self
    }

    /// Sets the unit.
    pub const fn unit(mut self, unit: &'static str) -> Self {
        self.unit = Some(unit);
        self
    }

    /// Sets the lower bound.
    pub const fn min(mut self, min: f64) -> Self {
        self.min = Some(min);
        self
    }

    /// Sets the upper bound.
    pub const fn max(mut self, max: f64) -> Self {
        self.max = Some(max);
        self
    }

    /// Sets the description.
    pub const fn description(mut self, description: &'static str) -> Self {
        self.description = description;
        self
    }

    /// Declares direct feedthrough of an output: the inputs `vrs` whose current value the
    /// output depends on (it is recomputed when they are set, not only in doStep).
    pub const fn depends_on(mut self, vrs: &'static [u32]) -> Self {
        self.dependencies = vrs;
        self
    }

    /// The effective `initial` (explicit or the standard's default); `None` for inputs and
    /// the independent variable, which have no `initial`.
    pub const fn effective_initial(&self) -> Option<Initial> {
        match (self.causality, self.variability, self.initial) {
            (Causality::Input | Causality::Independent, _, _) => None,
            (_, _, Some(explicit)) => Some(explicit),
            (_, Variability::Constant, None) | (Causality::Parameter, _, None) => Some(Initial::Exact),
            _ => Some(Initial::Calculated),
        }
    }

    /// Whether the model description carries a `start` attribute for this variable.
    pub fn has_start(&self) -> bool {
        self.causality == Causality::Input || matches!(self.effective_initial(), Some(Initial::Exact | Initial::Approx))
    }

    /// The bounds that `set` enforces: explicit min/max, and `1..=n` for enumerations.
    #[inline]
    pub fn bounds(&self) -> (Option<f64>, Option<f64>) {
        match self.ty {
            VarType::Enumeration(e) => (
                Some(self.min.unwrap_or(1.0)),
                Some(self.max.unwrap_or(e.items.len() as f64)),
            ),
            _ => (self.min, self.max),
        }
    }
}

/// The `DefaultExperiment` element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultExperiment {
    /// Start time in s.
    pub start_time: f64,
    /// Stop time in s.
    pub stop_time: f64,
    /// Communication step size in s.
    pub step_size: f64,
}

/// Model-level information for the model description.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelInfo {
    /// `modelName`.
    pub model_name: &'static str,
    /// `modelIdentifier`: the shared library's base name (`lib` prefix excluded on Linux).
    pub model_identifier: &'static str,
    /// `description`.
    pub description: &'static str,
    /// `generationTool`.
    pub generation_tool: &'static str,
    /// `DefaultExperiment`.
    pub default_experiment: DefaultExperiment,
}

/// A co-simulation model. The layer does all FMI checking (value reference exists, type
/// matches, value finite and within bounds, the call is legal in the current state for the
/// variable's causality/variability) before it calls [`Model::set`]; the model only stores
/// and returns values.
pub trait Model: Clone + Default + Send + 'static {
    /// Model-level information.
    const INFO: ModelInfo;
    /// The variable table, including exactly one [`Causality::Independent`] variable
    /// (use [`Variable::time`]). Checked by [`crate::check_table`].
    const VARIABLES: &'static [Variable];

    /// Returns the value of the variable `vr` (never the independent variable, whose value
    /// the layer keeps). Must return the variant matching the variable's type.
    fn get(&self, vr: u32) -> Value;

    /// Stores `value` (already checked) into variable `vr`: parameters, inputs, and before
    /// the end of initialization any non-constant variable with `initial = exact` or
    /// `approx` (the standards let the host set those in Instantiated, and those with
    /// `exact` in initialization mode too).
    fn set(&mut self, vr: u32, value: Value);

    /// Called by exitInitializationMode: validate parameters, compute calculated parameters
    /// and initial outputs at `start_time` (the experiment's start, where the first doStep
    /// begins). Also used on a scratch copy to answer gets in initialization mode.
    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String>;

    /// Advances the model from `t` to `t + h`.
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String>;

    /// A message the model has for the host after a step (an event it reports once, not an
    /// error: the step succeeded). The layer takes them after every successful doStep and
    /// logs them with status OK under `logModel`. None by default.
    fn take_message(&mut self) -> Option<String> {
        None
    }

    /// Writes the complete model state.
    fn save(&self, w: &mut StateWriter);

    /// Reads a state written by [`Model::save`]. Must return `Err` (never panic) on garbage;
    /// [`StateReader`] does the bounds checks.
    fn load(r: &mut StateReader<'_>) -> Result<Self, StateError>;
}

/// Legal (causality, variability, effective initial) combinations of FMI 2.0/3.0 (the
/// standard's table; `None` = no `initial` attribute).
fn combination_allowed(c: Causality, v: Variability, i: Option<Initial>) -> bool {
    use Causality as C;
    use Initial as I;
    use Variability as V;
    match (c, v) {
        (C::Parameter, V::Fixed | V::Tunable) => i == Some(I::Exact),
        (C::CalculatedParameter, V::Fixed | V::Tunable) => {
            matches!(i, Some(I::Calculated | I::Approx))
        }
        (C::Input, V::Discrete | V::Continuous) => i.is_none(),
        (C::Output | C::Local, V::Constant) => i == Some(I::Exact),
        (C::Output, V::Discrete | V::Continuous) => i.is_some(),
        (C::Local, V::Fixed | V::Tunable) => matches!(i, Some(I::Calculated | I::Approx)),
        (C::Local, V::Discrete | V::Continuous) => i.is_some(),
        (C::Independent, V::Continuous) => i.is_none(),
        _ => false,
    }
}

/// Checks `M`'s variable table and model info against the rules of the standard (and of
/// `fmpy validate`): unique names and value references, exactly one independent Float64
/// variable, legal causality/variability/initial combinations, non-Float64 variables not
/// continuous, units only on Float64, finite ordered bounds, start values from
/// `M::default()` present exactly where required, of the right type, finite and in range,
/// enumerations non-empty with unique names. Returns all problems, one per line.
pub fn check_table<M: Model>() -> Result<(), String> {
    let vars = M::VARIABLES;
    let start = M::default();
    let mut problems = Vec::new();
    for (i, v) in vars.iter().enumerate() {
        let id = format!("variable {} (vr {})", v.name, v.vr);
        if v.name.is_empty() || v.name.chars().any(char::is_control) {
            problems.push(format!("{id}: empty name or control character"));
        }
        for w in &vars[..i] {
            if w.name == v.name {
                problems.push(format!("{id}: duplicate name"));
            }
            if w.vr == v.vr {
                problems.push(format!("{id}: value reference also used by {}", w.name));
            }
        }
        if !combination_allowed(v.causality, v.variability, v.effective_initial()) {
            problems.push(format!(
                "{id}: causality {} with variability {} and initial {:?} is not allowed",
                v.causality.name(),
                v.variability.name(),
                v.effective_initial().map(Initial::name)
            ));
        }
        if v.ty != VarType::Float64 && v.variability == Variability::Continuous {
            problems.push(format!("{id}: only Float64 variables can be continuous"));
        }
        if v.ty != VarType::Float64 && v.unit.is_some() {
            problems.push(format!("{id}: only Float64 variables can have a unit"));
        }
        if v.ty == VarType::Boolean && (v.min.is_some() || v.max.is_some()) {
            problems.push(format!("{id}: Boolean variables have no min/max"));
        }
        for b in [v.min, v.max].into_iter().flatten() {
            if !b.is_finite() || (v.ty != VarType::Float64 && b.fract() != 0.0) {
                problems.push(format!("{id}: bound {b} is not a finite value of its type"));
            }
        }
        let (min, max) = v.bounds();
        if let (Some(lo), Some(hi)) = (min, max) {
            if lo > hi {
                problems.push(format!("{id}: min {lo} > max {hi}"));
            }
        }
        if let VarType::Enumeration(e) = v.ty {
            if e.items.is_empty() {
                problems.push(format!("{id}: enumeration {} has no items", e.name));
            }
            for (j, item) in e.items.iter().enumerate() {
                if e.items[..j].iter().any(|x| x.name == item.name) {
                    problems.push(format!("enumeration {}: duplicate item {}", e.name, item.name));
                }
            }
            for w in &vars[..i] {
                if let VarType::Enumeration(f) = w.ty {
                    if f.name == e.name && f != e {
                        problems.push(format!("two different enumeration types named {}", e.name));
                    }
                }
            }
        }
        if !v.dependencies.is_empty() && v.causality != Causality::Output {
            problems.push(format!("{id}: only outputs declare dependencies"));
        }
        for (j, &d) in v.dependencies.iter().enumerate() {
            if v.dependencies[..j].contains(&d) {
                problems.push(format!("{id}: dependency on vr {d} listed twice"));
            }
            if !vars.iter().any(|w| w.vr == d && w.causality == Causality::Input) {
                problems.push(format!("{id}: dependency vr {d} is not an input of the model"));
            }
        }
        if v.causality == Causality::Independent {
            if v.ty != VarType::Float64 {
                problems.push(format!("{id}: the independent variable must be Float64"));
            }
            continue;
        }
        if v.has_start() {
            let value = start.get(v.vr);
            let finite = match value {
                Value::Float64(x) => x.is_finite(),
                _ => true,
            };
            let number = match value {
                Value::Float64(x) => Some(x),
                Value::Int32(n) | Value::Enumeration(n) => Some(f64::from(n)),
                Value::Boolean(_) => None,
            };
            let in_range = number.is_none_or(|x| min.is_none_or(|lo| x >= lo) && max.is_none_or(|hi| x <= hi));
            if !value.fits(v.ty) || !finite || !in_range {
                problems.push(format!(
                    "{id}: start value {value:?} from Default is not a finite, in-range {}",
                    v.ty.name()
                ));
            }
        }
    }
    if vars.len() > crate::lookup::MAX_VARIABLES {
        problems.push(format!(
            "{} variables: at most {} are supported",
            vars.len(),
            crate::lookup::MAX_VARIABLES
        ));
    }
    let independent = vars.iter().filter(|v| v.causality == Causality::Independent).count();
    if independent != 1 {
        problems.push(format!(
            "exactly one independent variable is required, found {independent}"
        ));
    }
    let info = M::INFO;
    let de = info.default_experiment;
    if info.model_identifier.is_empty()
        || !info
            .model_identifier
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_')
    {
        problems.push("modelIdentifier must be a non-empty C identifier".to_string());
    }
    if !(de.start_time.is_finite()
        && de.stop_time.is_finite()
        && de.step_size.is_finite()
        && de.step_size > 0.0
        && de.stop_time > de.start_time)
    {
        problems.push("default experiment must have finite start < stop and step > 0".into());
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("\n"))
    }
}
