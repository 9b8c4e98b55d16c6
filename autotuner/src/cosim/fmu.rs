//! The FMU backend: the QuadrotorPlant, LandingReference, AltitudeSensing and
//! AltitudeController co-simulation FMUs (FMI 2.0 or 3.0) through the `fmi` crate.
//!
//! - Each archive is imported once ([`FmuSet::load`]: `fmi::import::from_path` extracts it to a
//!   temporary directory, which lives as long as the set). The FMI version is read from the
//!   archive first (`fmi::import::peek_descr_path`).
//! - The variables the loop uses are looked up by name in `modelDescription.xml` and checked for
//!   type, causality and unit (declared on the variable or on its declared type); a missing or
//!   mismatched one is an [`Error::Variable`] naming it. The plant may be any FMU that meets the
//!   plant contract (the doc comment on `PLANT_THRUST_CMD`: required and optional variables,
//!   and what the tuner does without an optional one); the other three must be ours.
//! - Instances are not `Send`, so each worker thread instantiates one plant, one reference, one
//!   sensing chain and one controller the first time it evaluates with a set
//!   ([`with_thread_backend`]) and keeps them in a thread-local pool; every later run on that thread re-uses them through `reset`, then sets
//!   the parameters and enters/exits initialisation. [`FmuSet::instantiations`] counts them.

use crate::error::{Error, Result};
use crate::scenario::{GuidanceMode, Scenario};
use crate::sim::{Backend, BackendInfo, Estimate, FmuInfo, Kinematics, Started};
use crate::starts::{Assignment, Start};
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi3::import::Fmi3Import;
use fmi::schema::traits::FmiModelDescription;
use fmi::schema::MajorVersion;
use fmi::traits::{FmiImport, FmiInstance};
use landing::control::{Gains, Reference};
use landing::guidance::GuidanceInputs;
use landing::{PlantOutput, ProfileKind, SensingOutput};
use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Weak};

/// File name of the plant FMU inside an FMU directory.
pub const PLANT_FILE: &str = "QuadrotorPlant.fmu";
/// File name of the reference FMU inside an FMU directory.
pub const REFERENCE_FILE: &str = "LandingReference.fmu";
/// File name of the sensing FMU inside an FMU directory.
pub const SENSING_FILE: &str = "AltitudeSensing.fmu";
/// File name of the controller FMU inside an FMU directory.
pub const CONTROLLER_FILE: &str = "AltitudeController.fmu";

/// The value type of a variable.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VarKind {
    /// FMI 2.0 Real / FMI 3.0 Float64.
    Real,
    /// FMI 2.0 Integer / FMI 3.0 Int32.
    Integer,
    /// Boolean.
    Boolean,
    /// Enumeration.
    Enumeration,
    /// Anything else (named by its XML element).
    Other(String),
}

/// A model variable as `modelDescription.xml` declares it.
#[derive(Debug, Clone, PartialEq)]
pub struct VarDesc {
    /// Value reference.
    pub vr: u32,
    /// Causality (`parameter`, `calculatedParameter`, `input`, `output`, `local`, ...).
    pub causality: String,
    /// Type.
    pub kind: VarKind,
    /// Unit (own or from the declared type).
    pub unit: Option<String>,
}

/// What `modelDescription.xml` says that the loop needs.
#[derive(Debug, Clone)]
pub struct Description {
    /// `2.0` or `3.0`.
    pub fmi_version: String,
    /// Model name.
    pub model_name: String,
    /// GUID (2.0) or instantiation token (3.0).
    pub guid: String,
    /// Variables by name.
    pub variables: HashMap<String, VarDesc>,
}

/// Parses the parts of a model description the loop needs (FMI 2.0 or 3.0).
pub fn parse_description(xml: &str) -> std::result::Result<Description, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("modelDescription.xml: {e}"))?;
    let root = doc.root_element();
    let fmi_version = root.attribute("fmiVersion").unwrap_or_default().to_string();
    let v3 = fmi_version.starts_with('3');
    let model_name = root.attribute("modelName").unwrap_or_default().to_string();
    let guid = root
        .attribute(if v3 { "instantiationToken" } else { "guid" })
        .unwrap_or_default()
        .to_string();
    // Units of declared types.
    let mut type_units: HashMap<String, String> = HashMap::new();
    for td in root.children().filter(|n| n.has_tag_name("TypeDefinitions")) {
        for t in td.children().filter(|n| n.is_element()) {
            let (name, unit) = if v3 {
                (t.attribute("name"), t.attribute("unit"))
            } else {
                let inner = t.children().find(|n| n.is_element());
                (t.attribute("name"), inner.and_then(|n| n.attribute("unit")))
            };
            if let (Some(n), Some(u)) = (name, unit) {
                type_units.insert(n.to_string(), u.to_string());
            }
        }
    }
    let mut variables = HashMap::new();
    let mv = root
        .children()
        .find(|n| n.has_tag_name("ModelVariables"))
        .ok_or("modelDescription.xml has no ModelVariables")?;
    for v in mv.children().filter(|n| n.is_element()) {
        let (attrs, tag) = if v3 {
            (v, v.tag_name().name().to_string())
        } else {
            if !v.has_tag_name("ScalarVariable") {
                continue;
            }
            match v.children().find(|n| n.is_element()) {
                Some(t) => (t, t.tag_name().name().to_string()),
                None => continue,
            }
        };
        let (Some(name), Some(vr)) = (v.attribute("name"), v.attribute("valueReference")) else {
            continue;
        };
        let Ok(vr) = vr.parse::<u32>() else {
            return Err(format!("variable '{name}' has a bad valueReference '{vr}'"));
        };
        let kind = match tag.as_str() {
            "Real" | "Float64" => VarKind::Real,
            "Integer" | "Int32" => VarKind::Integer,
            "Boolean" => VarKind::Boolean,
            "Enumeration" => VarKind::Enumeration,
            other => VarKind::Other(other.to_string()),
        };
        let unit = attrs
            .attribute("unit")
            .map(str::to_string)
            .or_else(|| attrs.attribute("declaredType").and_then(|t| type_units.get(t).cloned()));
        variables.insert(
            name.to_string(),
            VarDesc {
                vr,
                causality: v.attribute("causality").unwrap_or("local").to_string(),
                kind,
                unit,
            },
        );
    }
    Ok(Description {
        fmi_version,
        model_name,
        guid,
        variables,
    })
}

/// A variable the loop uses: its value reference and type.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Var {
    vr: u32,
    enumeration: bool,
    /// For error messages.
    name: &'static str,
}

/// The expected shape of one variable.
struct Spec {
    name: &'static str,
    causality: &'static str,
    kinds: &'static [VarKind],
    unit: Option<&'static str>,
}

const REAL: &[VarKind] = &[VarKind::Real];
const INT: &[VarKind] = &[VarKind::Integer, VarKind::Enumeration];
const BOOL: &[VarKind] = &[VarKind::Boolean];

const fn spec(
    name: &'static str,
    causality: &'static str,
    kinds: &'static [VarKind],
    unit: Option<&'static str>,
) -> Spec {
    Spec {
        name,
        causality,
        kinds,
        unit,
    }
}

/// Units compare without spaces and `^` (`m/s^2` = `m/s2`).
fn same_unit(a: &str, b: &str) -> bool {
    let norm = |s: &str| {
        s.chars()
            .filter(|c| !c.is_whitespace() && *c != '^')
            .collect::<String>()
    };
    norm(a) == norm(b)
}

/// How a variable's unit is checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Units {
    /// Declared (on the variable or on its declared type) and equal to the spec's: our FMUs.
    Declared,
    /// Equal to the spec's when declared; an undeclared unit is taken to be the spec's (a
    /// user's plant: pythonfmu 0.7 cannot declare units).
    IfDeclared,
}

fn variable_error(fmu: &str, name: &str, problem: String) -> Error {
    Error::Variable {
        fmu: fmu.to_string(),
        name: name.to_string(),
        problem,
    }
}

fn missing(fmu: &str, name: &str) -> Error {
    variable_error(fmu, name, "missing from modelDescription.xml".into())
}

/// `s` as `desc` declares it, checked for causality, type and unit (`units`); None if `desc`
/// has no variable of that name. A unit taken on trust ([`Units::IfDeclared`]) adds the
/// variable's name to `unitless`.
fn find(
    desc: &Description,
    fmu: &str,
    s: &Spec,
    units: Units,
    unitless: &mut Vec<&'static str>,
) -> Result<Option<Var>> {
    let Some(v) = desc.variables.get(s.name) else {
        return Ok(None);
    };
    let err = |problem: String| variable_error(fmu, s.name, problem);
    if v.causality != s.causality {
        return Err(err(format!(
            "causality is '{}', expected '{}'",
            v.causality, s.causality
        )));
    }
    if !s.kinds.contains(&v.kind) {
        return Err(err(format!("type is {:?}, expected one of {:?}", v.kind, s.kinds)));
    }
    if let Some(u) = s.unit {
        match (&v.unit, units) {
            (Some(have), _) if same_unit(have, u) => {}
            (Some(have), _) => return Err(err(format!("unit is '{have}', expected '{u}'"))),
            (None, Units::Declared) => return Err(err(format!("has no unit, expected '{u}'"))),
            (None, Units::IfDeclared) => unitless.push(s.name),
        }
    }
    Ok(Some(Var {
        vr: v.vr,
        enumeration: v.kind == VarKind::Enumeration,
        name: s.name,
    }))
}

/// `s`, which must be there with its declared unit (our FMUs).
fn lookup(desc: &Description, fmu: &str, s: &Spec) -> Result<Var> {
    find(desc, fmu, s, Units::Declared, &mut Vec::new())?.ok_or_else(|| missing(fmu, s.name))
}

/// [`lookup`] of every spec, in order.
fn lookup_all(desc: &Description, fmu: &str, specs: &[Spec]) -> Result<Vec<Var>> {
    specs.iter().map(|s| lookup(desc, fmu, s)).collect()
}

/// The vehicle parameters, in the order of [`vehicle_values`]: all required of the
/// LandingReference, optional for a plant.
const VEHICLE_SPECS: [Spec; 11] = [
    spec("m", "parameter", REAL, Some("kg")),
    spec("g", "parameter", REAL, Some("m/s2")),
    spec("Ct", "parameter", REAL, None),
    spec("Cq", "parameter", REAL, None),
    spec("rho", "parameter", REAL, Some("kg/m3")),
    spec("r", "parameter", REAL, Some("m")),
    spec("omega_max", "parameter", REAL, Some("rad/s")),
    spec("omega_min", "parameter", REAL, Some("rad/s")),
    spec("n_rotors", "parameter", INT, None),
    spec("eta", "parameter", REAL, None),
    spec("tau_motor", "parameter", REAL, Some("s")),
];

/// A vehicle parameter's value (`n_rotors` is an Integer, the others Real).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Value {
    Real(f64),
    Int(u32),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x}"),
            Value::Int(n) => write!(f, "{n}"),
        }
    }
}

/// The parameters of `v` in the order of [`VEHICLE_SPECS`].
fn vehicle_values(v: &landing::Vehicle) -> [Value; 11] {
    use Value::Real as R;
    [
        R(v.mass),
        R(v.g),
        R(v.ct),
        R(v.cq),
        R(v.rho),
        R(v.r),
        R(v.omega_max),
        R(v.omega_min),
        Value::Int(v.n_rotors),
        R(v.eta),
        R(v.tau_motor),
    ]
}

/// An FMU's vehicle parameters in the order of [`VEHICLE_SPECS`] (None: it has no such
/// parameter).
#[derive(Debug, Clone, Copy)]
struct VehicleVars([Option<Var>; 11]);

impl VehicleVars {
    /// Each parameter as `get` finds it.
    fn map(mut get: impl FnMut(&Spec) -> Result<Option<Var>>) -> Result<Self> {
        let mut vars = [None; 11];
        for (var, s) in vars.iter_mut().zip(&VEHICLE_SPECS) {
            *var = get(s)?;
        }
        Ok(VehicleVars(vars))
    }

    /// The names of the parameters the FMU lacks.
    fn absent(&self) -> Vec<&'static str> {
        VEHICLE_SPECS
            .iter()
            .zip(&self.0)
            .filter(|(_, v)| v.is_none())
            .map(|(s, _)| s.name)
            .collect()
    }

    /// Refuses `v` if it needs a value for a parameter the FMU `fmu` lacks: such a parameter is
    /// taken to hold the nominal Rolling Spider's value, so a run that wants another (a
    /// scenario's heavier plant, sagging battery or motor lag) cannot be flown on this FMU.
    fn check(&self, fmu: &str, v: &landing::Vehicle) -> Result<()> {
        let nominal = vehicle_values(&landing::Vehicle::rolling_spider());
        let wanted = VEHICLE_SPECS.iter().zip(&self.0).zip(vehicle_values(v)).zip(nominal);
        for (((s, var), want), assumed) in wanted {
            if var.is_none() && want != assumed {
                let unit = s.unit.map_or(String::new(), |u| format!(" {u}"));
                return Err(variable_error(
                    fmu,
                    s.name,
                    format!(
                        "the run needs the plant's {} = {want}{unit}, but the plant has no such \
                         parameter (without it, it is taken to be the Rolling Spider's \
                         {assumed}{unit}); give the plant the parameter or keep the scenario at the \
                         nominal value",
                        s.name
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The plant contract: what an FMU must have to be tuned as the plant (ours, QuadrotorPlant,
/// has all of it; docs/guide.md, "Bring your own plant", has the same table). FMI 2.0 or 3.0, any
/// model name. Types: Real = FMI 2.0 Real / FMI 3.0 Float64; Integer = Integer / Int32 (or an
/// enumeration). A unit is checked when the variable (or its declared type) declares one; an
/// undeclared unit is taken to be the contract's, with a note (pythonfmu 0.7 declares none).
/// Variables beyond the contract are left alone.
///
/// | name | causality | type | unit | | without it |
/// |---|---|---|---|---|---|
/// | `thrust_cmd` | input | Real | N | required | - |
/// | `z` | output | Real | m | required | - |
/// | `vz` | output | Real | m/s | required | - |
/// | `az` | output | Real | m/s2 | required | - |
/// | `z0` | parameter | Real | m | required | - |
/// | `thrust` | output | Real | N | optional | the trace's actual thrust is NaN |
/// | `omega` | output | Real | rad/s | optional | NaN (not used by the tuner) |
/// | `power` | output | Real | W | optional | NaN (not used by the tuner) |
/// | `energy` | output | Real | J | optional | rotor energy reported as NaN |
/// | `touchdown_speed` | output | Real | m/s | optional, with `on_ground` | touchdown speed not reported |
/// | `on_ground` | output | Boolean | | optional, with `touchdown_speed` | touchdown speed not reported |
/// | `vz0` | parameter | Real | m/s | optional | the plant must start at rest |
/// | vehicle: `m` kg, `g` m/s2, `Ct`, `Cq`, `rho` kg/m3, `r` m, `omega_max` rad/s, `omega_min` rad/s, `n_rotors` (Integer), `eta`, `tau_motor` s | parameter | Real | | optional, each | taken to be the Rolling Spider's; a run that needs another value is refused |
///
/// Each run sets the vehicle parameters the plant has to the scenario's plant vehicle, `z0` to
/// the start altitude, `vz0` (if present) to 0 and `thrust_cmd` to the hover thrust, then
/// initialises. Each period it sets `thrust_cmd`, steps and reads `z`, `vz`, `az`; the other
/// outputs are read only for a trace, in a period ending near the ground (`z <= 1 mm`, where
/// a touchdown leaves the plant) and at the end of a run
/// ([`crate::sim::Backend::plant_output`]). The robust scenario sets change `m`, `omega_max`
/// and `tau_motor`, and `--tau-motor` changes `tau_motor`: with a plant that lacks one of those
/// they are refused before any run ([`FmuSet::check_scenario`]).
const PLANT_THRUST_CMD: Spec = spec("thrust_cmd", "input", REAL, Some("N"));
/// The start altitude (see [`PLANT_THRUST_CMD`] for the contract).
const PLANT_Z0: Spec = spec("z0", "parameter", REAL, Some("m"));
/// The start velocity (optional).
const PLANT_VZ0: Spec = spec("vz0", "parameter", REAL, Some("m/s"));
/// The real outputs in the order of `PlantOutput`'s fields: the first [`REQUIRED_OUTPUTS`] are
/// required, the others optional ([`WITHOUT_OUTPUT`]).
const PLANT_OUTPUTS: [Spec; 8] = [
    spec("z", "output", REAL, Some("m")),
    spec("vz", "output", REAL, Some("m/s")),
    spec("az", "output", REAL, Some("m/s2")),
    spec("thrust", "output", REAL, Some("N")),
    spec("omega", "output", REAL, Some("rad/s")),
    spec("power", "output", REAL, Some("W")),
    spec("energy", "output", REAL, Some("J")),
    spec("touchdown_speed", "output", REAL, Some("m/s")),
];
/// `z`, `vz`, `az`.
const REQUIRED_OUTPUTS: usize = 3;
/// What the tuner does without each optional output of [`PLANT_OUTPUTS`].
const WITHOUT_OUTPUT: [&str; 5] = [
    "the trace's actual thrust is NaN",
    "omega is NaN (the tuner does not use it)",
    "power is NaN (the tuner does not use it)",
    "the rotor energy is reported as NaN",
    "the touchdown speed is not reported",
];
/// Index of `touchdown_speed` in [`PLANT_OUTPUTS`] (read only together with `on_ground`).
const TOUCHDOWN: usize = 7;
/// Resting on the ground (optional, read only together with `touchdown_speed`).
const PLANT_ON_GROUND: Spec = spec("on_ground", "output", BOOL, None);

/// The contract's variables as one plant has them.
#[derive(Debug, Clone, Copy)]
struct PlantVars {
    thrust_cmd: Var,
    /// Value references of the real outputs the plant has, in the order of [`PLANT_OUTPUTS`]
    /// (`z`, `vz`, `az` first): one get call per step; the first `n_reals` are used.
    reals: [u32; 8],
    /// The [`PLANT_OUTPUTS`] index of each entry of `reals`.
    slots: [usize; 8],
    n_reals: usize,
    /// With `touchdown_speed` in `reals`; None if either is missing.
    on_ground: Option<Var>,
    vehicle: VehicleVars,
}

impl PlantVars {
    /// The contract's variables in a plant's description: the required ones must be there,
    /// every one present must have the contract's causality, type and (when declared) unit.
    /// Also returns notes for the user on what the plant lacks and what follows.
    fn map(desc: &Description, fmu: &str) -> Result<(Self, Vec<String>)> {
        let mut unitless = Vec::new();
        let mut get = |s: &Spec| find(desc, fmu, s, Units::IfDeclared, &mut unitless);
        let thrust_cmd = get(&PLANT_THRUST_CMD)?.ok_or_else(|| missing(fmu, PLANT_THRUST_CMD.name))?;
        let mut outputs = [None; 8];
        for (out, s) in outputs.iter_mut().zip(&PLANT_OUTPUTS) {
            *out = get(s)?;
        }
        if let Some(s) = PLANT_OUTPUTS[..REQUIRED_OUTPUTS]
            .iter()
            .zip(&outputs)
            .find_map(|(s, o)| o.is_none().then_some(s))
        {
            return Err(missing(fmu, s.name));
        }
        get(&PLANT_Z0)?.ok_or_else(|| missing(fmu, PLANT_Z0.name))?;
        let vz0 = get(&PLANT_VZ0)?;
        let mut on_ground = get(&PLANT_ON_GROUND)?;
        let vehicle = VehicleVars::map(&mut get)?;
        let mut notes = Vec::new();
        if on_ground.is_some() != outputs[TOUCHDOWN].is_some() {
            notes.push(
                "'on_ground' and 'touchdown_speed' are read only together: the touchdown speed is not \
                 reported"
                    .to_string(),
            );
            on_ground = None;
            outputs[TOUCHDOWN] = None;
        }
        let mut pv = PlantVars {
            thrust_cmd,
            reals: [0; 8],
            slots: [0; 8],
            n_reals: 0,
            on_ground,
            vehicle,
        };
        for (i, out) in outputs.iter().enumerate() {
            if let Some(v) = out {
                pv.reals[pv.n_reals] = v.vr;
                pv.slots[pv.n_reals] = i;
                pv.n_reals += 1;
            }
        }
        if !unitless.is_empty() {
            notes.push(format!(
                "no unit declared on {}: taken to be the plant contract's (docs/guide.md, \"Bring your own plant\")",
                unitless.join(", ")
            ));
        }
        for ((s, out), without) in PLANT_OUTPUTS[REQUIRED_OUTPUTS..]
            .iter()
            .zip(&outputs[REQUIRED_OUTPUTS..])
            .zip(WITHOUT_OUTPUT)
        {
            if out.is_none() {
                notes.push(format!("no output '{}': {without}", s.name));
            }
        }
        if vz0.is_none() {
            notes.push("no parameter 'vz0': the plant must start at rest".into());
        }
        let absent = pv.vehicle.absent();
        if !absent.is_empty() {
            notes.push(format!(
                "no parameter {}: taken to be the Rolling Spider's; a run that needs another value is refused",
                absent.join(", ")
            ));
        }
        Ok((pv, notes))
    }
}

/// The reference's variables the loop reads and writes itself (its parameters are set by name
/// from [`crate::starts`]).
#[derive(Debug, Clone, Copy)]
struct ReferenceVars {
    /// z_ref, vz_ref, thrust_ff (one get call per period).
    reals: [u32; 3],
    duration: Var,
    /// z_est, vz_est, az_meas, thrust_cmd (one set call per period, replan only).
    inputs: [u32; 4],
}

const REFERENCE_SPECS: [Spec; 19] = [
    spec("profile", "parameter", INT, None),
    spec("h_start", "parameter", REAL, Some("m")),
    spec("h_end", "parameter", REAL, Some("m")),
    spec("t_start", "parameter", REAL, Some("s")),
    spec("beta", "parameter", REAL, None),
    spec("t_land", "parameter", REAL, Some("s")),
    spec("z_ref", "output", REAL, Some("m")),
    spec("vz_ref", "output", REAL, Some("m/s")),
    spec("thrust_ff", "output", REAL, Some("N")),
    spec("duration", "calculatedParameter", REAL, Some("s")),
    spec("guidance", "parameter", INT, None),
    spec("delay", "parameter", INT, None),
    spec("thrust_reserve", "parameter", REAL, None),
    spec("thrust_max", "parameter", REAL, Some("N")),
    spec("accel_noise", "parameter", REAL, Some("m/s2")),
    spec("z_est", "input", REAL, Some("m")),
    spec("vz_est", "input", REAL, Some("m/s")),
    spec("az_meas", "input", REAL, Some("m/s2")),
    spec("thrust_cmd", "input", REAL, Some("N")),
];

impl ReferenceVars {
    fn map(desc: &Description, fmu: &str) -> Result<Self> {
        let v = lookup_all(desc, fmu, &REFERENCE_SPECS)?;
        // The reference must have every vehicle parameter (the plant may lack some).
        VehicleVars::map(|s| lookup(desc, fmu, s).map(Some))?;
        Ok(ReferenceVars {
            reals: [v[6].vr, v[7].vr, v[8].vr],
            duration: v[9],
            inputs: [v[15].vr, v[16].vr, v[17].vr, v[18].vr],
        })
    }
}

#[derive(Debug, Clone, Copy)]
struct SensingVars {
    /// z, vz, az (one set call, before initialisation: the state the filter starts from).
    inputs: [u32; 3],
    /// z, az: the inputs each step samples (one set call per period; `vz` is read only at
    /// initialisation, so the loop does not set it again).
    sampled: [u32; 2],
    /// z_sonar, az_imu, z_est, vz_est (one get call, for a trace).
    outputs: [u32; 4],
    /// z_est, vz_est, az_imu (one get call per period).
    estimate: [u32; 3],
}

const SENSING_SPECS: [Spec; 17] = [
    spec("z", "input", REAL, Some("m")),
    spec("vz", "input", REAL, Some("m/s")),
    spec("az", "input", REAL, Some("m/s2")),
    spec("z_sonar", "output", REAL, Some("m")),
    spec("az_imu", "output", REAL, Some("m/s2")),
    spec("z_est", "output", REAL, Some("m")),
    spec("vz_est", "output", REAL, Some("m/s")),
    spec("sample_time", "parameter", REAL, Some("s")),
    spec("sonar_noise", "parameter", REAL, Some("m")),
    spec("sonar_min", "parameter", REAL, Some("m")),
    spec("accel_noise", "parameter", REAL, Some("m/s2")),
    spec("kf_q", "parameter", REAL, None),
    spec("kf_r", "parameter", REAL, None),
    spec("outlier_max", "parameter", REAL, Some("m")),
    spec("delay", "parameter", INT, None),
    spec("seed", "parameter", INT, None),
    spec("noise", "parameter", BOOL, None),
];

impl SensingVars {
    fn map(desc: &Description, fmu: &str) -> Result<Self> {
        let v = lookup_all(desc, fmu, &SENSING_SPECS)?;
        Ok(SensingVars {
            inputs: [v[0].vr, v[1].vr, v[2].vr],
            sampled: [v[0].vr, v[2].vr],
            outputs: [v[3].vr, v[4].vr, v[5].vr, v[6].vr],
            estimate: [v[5].vr, v[6].vr, v[4].vr],
        })
    }
}

#[derive(Debug, Clone, Copy)]
struct ControllerVars {
    /// z_ref, vz_ref, thrust_ff, z, vz and, when the controller has one, az_meas (one set
    /// call of the first `n_inputs`).
    inputs: [u32; 6],
    n_inputs: usize,
    thrust_cmd: Var,
    /// When the land detector cut the motors (optional, with `az_meas`: without them the
    /// controller has no land detector and a landing is never declared).
    landed_time: Option<Var>,
}

/// The land detector's accelerometer input and its declaration time (optional together).
const CONTROLLER_LAND_DETECTOR: [Spec; 2] = [
    spec("az_meas", "input", REAL, Some("m/s2")),
    spec("landed_time", "output", REAL, Some("s")),
];

const CONTROLLER_SPECS: [Spec; 16] = [
    spec("z_ref", "input", REAL, Some("m")),
    spec("vz_ref", "input", REAL, Some("m/s")),
    spec("thrust_ff", "input", REAL, Some("N")),
    spec("z", "input", REAL, Some("m")),
    spec("vz", "input", REAL, Some("m/s")),
    spec("thrust_cmd", "output", REAL, Some("N")),
    spec("Kp", "parameter", REAL, Some("N/m")),
    spec("Ki", "parameter", REAL, Some("N/(m.s)")),
    spec("Kd", "parameter", REAL, Some("N.s/m")),
    spec("thrust_max", "parameter", REAL, Some("N")),
    spec("sample_time", "parameter", REAL, Some("s")),
    spec("m", "parameter", REAL, Some("kg")),
    spec("g", "parameter", REAL, Some("m/s2")),
    spec("derivative", "parameter", INT, None),
    spec("feedforward", "parameter", INT, None),
    spec("anti_windup", "parameter", BOOL, None),
];

impl ControllerVars {
    fn map(desc: &Description, fmu: &str) -> Result<Self> {
        let v = lookup_all(desc, fmu, &CONTROLLER_SPECS)?;
        let [az, landed] = CONTROLLER_LAND_DETECTOR.map(|s| find(desc, fmu, &s, Units::IfDeclared, &mut Vec::new()));
        let detector = az?.zip(landed?);
        Ok(ControllerVars {
            inputs: [
                v[0].vr,
                v[1].vr,
                v[2].vr,
                v[3].vr,
                v[4].vr,
                detector.map_or(0, |(a, _)| a.vr),
            ],
            n_inputs: if detector.is_some() { 6 } else { 5 },
            thrust_cmd: v[5],
            landed_time: detector.map(|(_, l)| l),
        })
    }
}

/// An imported archive of either FMI version.
enum Import {
    V2(Fmi2Import),
    V3(Fmi3Import),
}

/// One imported FMU: the extracted archive and its checked description.
struct Model {
    path: PathBuf,
    import: Import,
    desc: Description,
}

impl Model {
    fn load(path: &Path) -> Result<Self> {
        let shown = path.display().to_string();
        let fail = |m: String| Error::Fmu {
            fmu: shown.clone(),
            message: m,
        };
        if !path.is_file() {
            return Err(fail("no such file".into()));
        }
        let peek = fmi::import::peek_descr_path(path).map_err(|e| fail(format!("reading the archive: {e}")))?;
        let major = peek
            .major_version()
            .map_err(|e| fail(format!("fmiVersion '{}': {e}", peek.fmi_version)))?;
        let import = match major {
            MajorVersion::FMI2 => Import::V2(fmi::import::from_path(path).map_err(|e| fail(format!("import: {e}")))?),
            MajorVersion::FMI3 => Import::V3(fmi::import::from_path(path).map_err(|e| fail(format!("import: {e}")))?),
            other => return Err(fail(format!("FMI version {other:?} is not supported (2.0 or 3.0)"))),
        };
        let dir = match &import {
            Import::V2(i) => i.archive_path().to_path_buf(),
            Import::V3(i) => i.archive_path().to_path_buf(),
        };
        let xml = std::fs::read_to_string(dir.join("modelDescription.xml"))
            .map_err(|e| fail(format!("modelDescription.xml: {e}")))?;
        let desc = parse_description(&xml).map_err(fail)?;
        let has_cs = match &import {
            Import::V2(i) => i.model_description().co_simulation.is_some(),
            Import::V3(i) => i.model_description().co_simulation.is_some(),
        };
        if !has_cs {
            return Err(fail("has no co-simulation interface".into()));
        }
        Ok(Model {
            path: path.to_path_buf(),
            import,
            desc,
        })
    }

    fn label(&self) -> String {
        format!("{} ({})", self.desc.model_name, self.path.display())
    }

    fn info(&self, role: &str) -> FmuInfo {
        FmuInfo {
            role: role.into(),
            path: self.path.display().to_string(),
            fmi_version: self.desc.fmi_version.clone(),
            model_name: self.desc.model_name.clone(),
            guid: self.desc.guid.clone(),
        }
    }

    fn instantiate(&self, name: &str) -> Result<Instance> {
        let label = self.label();
        let r = match &self.import {
            Import::V2(i) => i.instantiate_cs(name, false, false).map(|x| Inner::V2(Box::new(x))),
            Import::V3(i) => {
                use fmi::fmi3::Fmi3Model;
                i.instantiate_cs(name, false, false, false, false, &[])
                    .map(|x| Inner::V3(Box::new(x)))
            }
        };
        let inner = r.map_err(|e| {
            let e = e.to_string();
            // pythonfmu's binaries leave the Python C API to the host process.
            let hint = if e.contains("undefined symbol: _Py") || e.contains("undefined symbol: Py") {
                " (the FMU runs Python, as pythonfmu's do, and needs libpython loaded into this \
                 process: run with LD_PRELOAD=<the libpythonX.Y.so.1.0 of its Python>; docs/guide.md, \
                 \"Bring your own plant\")"
            } else {
                ""
            };
            Error::Fmu {
                fmu: label.clone(),
                message: format!("instantiate: {e}{hint}"),
            }
        })?;
        Ok(Instance { inner, label })
    }
}

struct SetInner {
    plant: Model,
    reference: Model,
    sensing: Model,
    controller: Model,
    plant_vars: PlantVars,
    reference_vars: ReferenceVars,
    sensing_vars: SensingVars,
    controller_vars: ControllerVars,
    /// What the plant lacks of the contract and what follows ([`PlantVars::map`]).
    plant_notes: Vec<String>,
    instantiations: AtomicU64,
}

/// The four imported FMUs with their checked variable maps. Cheap to clone, `Send + Sync`.
#[derive(Clone)]
pub struct FmuSet(Arc<SetInner>);

impl fmt::Debug for FmuSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FmuSet")
            .field("plant", &self.0.plant.path)
            .field("reference", &self.0.reference.path)
            .field("sensing", &self.0.sensing.path)
            .field("controller", &self.0.controller.path)
            .finish()
    }
}

/// The archives of an [`FmuSet`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FmuPaths {
    /// QuadrotorPlant (or a plant meeting its variable contract).
    pub plant: PathBuf,
    /// LandingReference.
    pub reference: PathBuf,
    /// AltitudeSensing.
    pub sensing: PathBuf,
    /// AltitudeController.
    pub controller: PathBuf,
}

impl FmuPaths {
    /// `dir/QuadrotorPlant.fmu`, `dir/LandingReference.fmu`, `dir/AltitudeSensing.fmu` and
    /// `dir/AltitudeController.fmu` (e.g. `target/fmu/2.0`).
    pub fn in_dir(dir: &Path) -> Self {
        FmuPaths {
            plant: dir.join(PLANT_FILE),
            reference: dir.join(REFERENCE_FILE),
            sensing: dir.join(SENSING_FILE),
            controller: dir.join(CONTROLLER_FILE),
        }
    }
}

/// One of the four archives of an [`FmuSet`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// The plant ([`FmuPaths::plant`]).
    Plant,
    /// The LandingReference.
    Reference,
    /// The AltitudeSensing chain.
    Sensing,
    /// The AltitudeController.
    Controller,
}

/// Why [`FmuSet::load`] refused a set: the error, and the archive it is about.
#[derive(Debug, thiserror::Error)]
#[error("{error}")]
pub struct LoadError {
    /// The archive.
    pub part: Part,
    /// What is wrong with it (the message names the file, and the variable if one is wrong).
    pub error: Error,
}

impl From<LoadError> for Error {
    fn from(e: LoadError) -> Self {
        e.error
    }
}

impl FmuSet {
    /// Imports the four archives, checks their variables (the plant against the plant contract,
    /// docs/guide.md, "Bring your own plant") and instantiates each once, so that a missing or broken binary is
    /// refused here rather than by every run. The FMI versions may differ.
    pub fn load(paths: &FmuPaths) -> std::result::Result<Self, LoadError> {
        let on = |part| move |error| LoadError { part, error };
        let p = Model::load(&paths.plant).map_err(on(Part::Plant))?;
        let (plant_vars, plant_notes) = PlantVars::map(&p.desc, &p.label()).map_err(on(Part::Plant))?;
        let r = Model::load(&paths.reference).map_err(on(Part::Reference))?;
        let reference_vars = ReferenceVars::map(&r.desc, &r.label()).map_err(on(Part::Reference))?;
        let s = Model::load(&paths.sensing).map_err(on(Part::Sensing))?;
        let sensing_vars = SensingVars::map(&s.desc, &s.label()).map_err(on(Part::Sensing))?;
        let c = Model::load(&paths.controller).map_err(on(Part::Controller))?;
        let controller_vars = ControllerVars::map(&c.desc, &c.label()).map_err(on(Part::Controller))?;
        for (part, model) in [
            (Part::Plant, &p),
            (Part::Reference, &r),
            (Part::Sensing, &s),
            (Part::Controller, &c),
        ] {
            model.instantiate("probe").map_err(on(part))?;
        }
        Ok(FmuSet(Arc::new(SetInner {
            plant: p,
            reference: r,
            sensing: s,
            controller: c,
            plant_vars,
            reference_vars,
            sensing_vars,
            controller_vars,
            plant_notes,
            instantiations: AtomicU64::new(0),
        })))
    }

    /// The four FMUs of a bundle folder ([`FmuPaths::in_dir`]).
    pub fn from_dir(dir: &Path) -> std::result::Result<Self, LoadError> {
        Self::load(&FmuPaths::in_dir(dir))
    }

    /// What the plant lacks of the plant contract and what the tuner does without it, one
    /// sentence each (empty for QuadrotorPlant).
    pub fn plant_notes(&self) -> &[String] {
        &self.0.plant_notes
    }

    /// Refuses a scenario that this set's plant cannot be set up for: one whose plant vehicle
    /// differs from the Rolling Spider in a parameter the plant does not have (the error names
    /// it). Runs on the set check this too; [`crate::objective::Evaluator`] checks every run up
    /// front.
    pub fn check_scenario(&self, s: &Scenario) -> Result<()> {
        self.0
            .plant_vars
            .vehicle
            .check(&self.0.plant.label(), &s.plant_vehicle())
    }

    /// Whether the FMU of `part` declares a variable `name`.
    pub fn declares(&self, part: Part, name: &str) -> bool {
        let model = match part {
            Part::Plant => &self.0.plant,
            Part::Reference => &self.0.reference,
            Part::Sensing => &self.0.sensing,
            Part::Controller => &self.0.controller,
        };
        model.desc.variables.contains_key(name)
    }

    /// The FMUs, for the records.
    pub fn info(&self) -> Vec<FmuInfo> {
        vec![
            self.0.plant.info("plant"),
            self.0.reference.info("reference"),
            self.0.sensing.info("sensing"),
            self.0.controller.info("controller"),
        ]
    }

    /// As a [`BackendInfo`].
    pub fn backend_info(&self) -> BackendInfo {
        BackendInfo {
            kind: "fmu".into(),
            fmus: self.info(),
        }
    }

    /// Instance sets created so far (one per thread that evaluated, plus explicit backends).
    pub fn instantiations(&self) -> u64 {
        self.0.instantiations.load(Ordering::Relaxed)
    }
}

enum Inner {
    V2(Box<fmi::fmi2::instance::InstanceCS>),
    V3(Box<fmi::fmi3::instance::InstanceCS>),
}

/// One FMU instance of either version, with errors that name it.
struct Instance {
    inner: Inner,
    label: String,
}

impl Instance {
    #[cold]
    fn fail(&self, call: &str, e: impl fmt::Display) -> Error {
        Error::Fmu {
            fmu: self.label.clone(),
            message: format!("{call}: {e}"),
        }
    }

    #[inline]
    fn set_real(&mut self, var: Var, value: f64) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.set_real(&[var.vr], &[value]).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_float64(&[var.vr], &[value]).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set {} (vr {}) = {value}", var.name, var.vr), e))
    }

    fn set_int(&mut self, var: Var, value: i32) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.set_integer(&[var.vr], &[value]).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) if var.enumeration => i
                .set_int64(&[var.vr], &[i64::from(value)])
                .map(drop)
                .map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_int32(&[var.vr], &[value]).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set {} (vr {}) = {value}", var.name, var.vr), e))
    }

    fn set_bool(&mut self, var: Var, value: bool) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i
                .set_boolean(&[var.vr], &[i32::from(value)])
                .map(drop)
                .map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_boolean(&[var.vr], &[value]).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set {} (vr {}) = {value}", var.name, var.vr), e))
    }

    #[inline]
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.set_real(vrs, values).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_float64(vrs, values).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set value references {vrs:?}"), e))
    }

    #[inline]
    fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.get_real(vrs, out).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => i.get_float64(vrs, out).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("get value references {vrs:?}"), e))
    }

    fn get_bool(&mut self, var: Var) -> Result<bool> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => {
                let mut b = [0];
                i.get_boolean(&[var.vr], &mut b)
                    .map(|_| b[0] != 0)
                    .map_err(|e| e.to_string())
            }
            Inner::V3(i) => {
                let mut b = [false];
                i.get_boolean(&[var.vr], &mut b)
                    .map(|_| b[0])
                    .map_err(|e| e.to_string())
            }
        };
        r.map_err(|e| self.fail(&format!("get {} (vr {})", var.name, var.vr), e))
    }

    fn reset(&mut self) -> Result<()> {
        let r = match &mut self.inner {
            Inner::V2(i) => FmiInstance::reset(&mut **i).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => FmiInstance::reset(&mut **i).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail("reset", e))
    }

    fn initialize(&mut self, stop: Option<f64>) -> Result<()> {
        let r = match &mut self.inner {
            Inner::V2(i) => FmiInstance::enter_initialization_mode(&mut **i, None, 0.0, stop)
                .map(drop)
                .map_err(|e| e.to_string()),
            Inner::V3(i) => FmiInstance::enter_initialization_mode(&mut **i, None, 0.0, stop)
                .map(drop)
                .map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail("enter initialization mode", e))?;
        let r = match &mut self.inner {
            Inner::V2(i) => FmiInstance::exit_initialization_mode(&mut **i)
                .map(drop)
                .map_err(|e| e.to_string()),
            Inner::V3(i) => FmiInstance::exit_initialization_mode(&mut **i)
                .map(drop)
                .map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail("exit initialization mode", e))
    }

    #[inline]
    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        let r = match &mut self.inner {
            Inner::V2(i) => {
                use fmi::fmi2::instance::CoSimulation as _;
                i.do_step(t, h, true).map(drop).map_err(|e| e.to_string())
            }
            Inner::V3(i) => {
                use fmi::fmi3::CoSimulation as _;
                let (mut event, mut terminate, mut early) = (false, false, false);
                let mut last = t;
                match i.do_step(t, h, true, &mut event, &mut terminate, &mut early, &mut last) {
                    Ok(_) if terminate => Err(format!("the FMU asked to terminate at t = {last} s")),
                    Ok(_) if early => Err(format!("early return at t = {last} s (not requested)")),
                    Ok(_) => Ok(()),
                    Err(e) => Err(e.to_string()),
                }
            }
        };
        r.map_err(|e| self.fail(&format!("do step t = {t} s, h = {h} s"), e))
    }
}

/// One instance of each FMU, re-used run after run.
pub struct FmuBackend {
    /// The imported FMUs (their descriptions name the variables the start values set).
    set: FmuSet,
    plant: Instance,
    reference: Instance,
    sensing: Instance,
    controller: Instance,
    pv: PlantVars,
    rv: ReferenceVars,
    sv: SensingVars,
    cv: ControllerVars,
    info: BackendInfo,
    used: bool,
    /// The sensing instance was initialised by the last start (it needs a reset first).
    sensing_used: bool,
    /// The reference replans from its inputs in this run (they are set every period).
    guided: bool,
}

impl fmt::Debug for FmuBackend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FmuBackend")
            .field("plant", &self.plant.label)
            .field("reference", &self.reference.label)
            .field("sensing", &self.sensing.label)
            .field("controller", &self.controller.label)
            .finish()
    }
}

impl FmuBackend {
    /// One get of no variables from the plant (fmi2GetReal / fmi3GetFloat64 with nvr = 0):
    /// the fixed cost of a C call through the `fmi` crate and the export layer's instance and
    /// state checks, with no value to move (`autotuner bench`).
    pub fn empty_call(&mut self) -> Result<()> {
        self.plant.get_reals(&[], &mut [])
    }

    /// Instantiates the FMUs of `set` (co-simulation, logging off).
    pub fn new(set: &FmuSet) -> Result<Self> {
        let s = &set.0;
        let plant = s.plant.instantiate("plant")?;
        let reference = s.reference.instantiate("reference")?;
        let sensing = s.sensing.instantiate("sensing")?;
        let controller = s.controller.instantiate("controller")?;
        s.instantiations.fetch_add(1, Ordering::Relaxed);
        Ok(FmuBackend {
            set: set.clone(),
            plant,
            reference,
            sensing,
            controller,
            pv: s.plant_vars,
            rv: s.reference_vars,
            sv: s.sensing_vars,
            cv: s.controller_vars,
            info: set.backend_info(),
            used: false,
            sensing_used: false,
            guided: false,
        })
    }

    fn read_sensing(&mut self) -> Result<SensingOutput> {
        let mut x = [0.0; 4];
        self.sensing.get_reals(&self.sv.outputs, &mut x)?;
        Ok(SensingOutput {
            z_sonar: x[0],
            az_imu: x[1],
            z_est: x[2],
            vz_est: x[3],
            // Not read from the FMU (the loop and its traces use only the four above).
            z_baro: f64::NAN,
            baro_bias: f64::NAN,
            sonar_used: false,
            baro_used: false,
        })
    }

    /// Sets the start values of `list` (by name, [`crate::starts`]) that are set before
    /// initialisation: every parameter the FMU declares, and the inputs named in `inputs`. The
    /// other inputs get the connected outputs (the sensing chain's right after the plant's
    /// initialisation, the rest every period). A name the FMU lacks is skipped: the contract
    /// check at load requires what the loop needs, and [`VehicleVars::check`] refuses a run
    /// that needs a vehicle parameter the plant does not have.
    fn apply(inst: &mut Instance, desc: &Description, list: &[Assignment], inputs: &[&str]) -> Result<()> {
        for &(name, value) in list {
            let Some(d) = desc.variables.get(name) else { continue };
            if d.causality == "input" && !inputs.contains(&name) {
                continue;
            }
            let var = Var {
                vr: d.vr,
                enumeration: d.kind == VarKind::Enumeration,
                name,
            };
            match value {
                Start::Real(x) => inst.set_real(var, x)?,
                Start::Integer(n) => inst.set_int(var, n)?,
                Start::Boolean(b) => inst.set_bool(var, b)?,
            }
        }
        Ok(())
    }

    /// The plant's outputs in one get call (and one for `on_ground`); the optional ones it
    /// lacks are NaN (`on_ground`: false).
    fn read_plant(&mut self) -> Result<PlantOutput> {
        let n = self.pv.n_reals;
        let mut got = [0.0; 8];
        self.plant.get_reals(&self.pv.reals[..n], &mut got[..n])?;
        let mut x = [f64::NAN; 8];
        for (&slot, &v) in self.pv.slots[..n].iter().zip(&got) {
            x[slot] = v;
        }
        let on_ground = match self.pv.on_ground {
            Some(v) => self.plant.get_bool(v)?,
            None => false,
        };
        Ok(PlantOutput {
            z: x[0],
            vz: x[1],
            az: x[2],
            thrust: x[3],
            omega: x[4],
            power: x[5],
            energy: x[6],
            on_ground,
            touchdown_speed: x[7],
        })
    }

    fn read_reference(&mut self) -> Result<Reference> {
        let mut x = [0.0; 3];
        self.reference.get_reals(&self.rv.reals, &mut x)?;
        Ok(Reference {
            z: x[0],
            vz: x[1],
            thrust_ff: x[2],
        })
    }
}

/// The LandingReference's `guidance` enumeration value (1 open loop, 2 replan).
pub fn guidance_enum(g: GuidanceMode) -> i32 {
    match g {
        GuidanceMode::OpenLoop => 1,
        GuidanceMode::Replan => 2,
    }
}

/// The LandingReference's `profile` enumeration value (1..=5, the order of `ProfileKind::ALL`).
pub fn profile_enum(kind: ProfileKind) -> i32 {
    match kind {
        ProfileKind::MinimumTime => 1,
        ProfileKind::MinimumEnergy => 2,
        ProfileKind::VelocityPenalized => 3,
        ProfileKind::VelocityPenalizedPaper => 4,
        ProfileKind::EnergyOptimal => 5,
    }
}

impl Backend for FmuBackend {
    fn info(&self) -> BackendInfo {
        self.info.clone()
    }

    fn start(&mut self, s: &Scenario, gains: &Gains, seed: u64) -> Result<Started> {
        if self.used {
            self.plant.reset()?;
            self.reference.reset()?;
            self.controller.reset()?;
        }
        if self.sensing_used {
            self.sensing.reset()?;
            self.sensing_used = false;
        }
        self.used = true;
        let st = crate::starts::starts(s, gains, seed)?;
        self.pv.vehicle.check(&self.plant.label, &s.plant_vehicle())?;
        let set = &self.set.0;
        // The plant holds the controller's command at t = 0, the hover thrust, over the first step.
        Self::apply(&mut self.plant, &set.plant.desc, &st.plant, &["thrust_cmd"])?;
        Self::apply(&mut self.reference, &set.reference.desc, &st.reference, &[])?;
        // The land detector's accelerometer filter starts from the plant's acceleration at t = 0.
        Self::apply(&mut self.controller, &set.controller.desc, &st.controller, &["az_meas"])?;
        self.guided = s.guidance == GuidanceMode::Replan;
        self.plant.initialize(None)?;
        self.reference.initialize(None)?;
        self.controller.initialize(None)?;
        let mut d = [0.0];
        self.reference.get_reals(&[self.rv.duration.vr], &mut d)?;
        let plant = self.read_plant()?;
        let sensing = match &st.sensing {
            Some(list) => {
                Self::apply(&mut self.sensing, &self.set.0.sensing.desc, list, &[])?;
                self.sensing
                    .set_reals(&self.sv.inputs, &[plant.z, plant.vz, plant.az])?;
                self.sensing_used = true;
                self.sensing.initialize(None)?;
                Some(self.read_sensing()?)
            }
            None => None,
        };
        let mut u = [0.0];
        self.controller.get_reals(&[self.cv.thrust_cmd.vr], &mut u)?;
        Ok(Started {
            reference: self.read_reference()?,
            plant,
            sensing,
            thrust_cmd: u[0],
            duration: d[0],
        })
    }

    fn step_reference(&mut self, t: f64, h: f64, input: &GuidanceInputs) -> Result<Reference> {
        if self.guided {
            let x = [input.z_est, input.vz_est, input.az_meas, input.thrust_cmd];
            self.reference.set_reals(&self.rv.inputs, &x)?;
        }
        self.reference.do_step(t, h)?;
        self.read_reference()
    }

    fn step_plant(&mut self, t: f64, h: f64, thrust_cmd: f64) -> Result<Kinematics> {
        self.plant.set_real(self.pv.thrust_cmd, thrust_cmd)?;
        self.plant.do_step(t, h)?;
        let mut x = [0.0; REQUIRED_OUTPUTS];
        self.plant.get_reals(&self.pv.reals[..REQUIRED_OUTPUTS], &mut x)?;
        Ok(Kinematics {
            z: x[0],
            vz: x[1],
            az: x[2],
        })
    }

    fn plant_output(&mut self) -> Result<PlantOutput> {
        self.read_plant()
    }

    fn step_sensing(&mut self, t: f64, h: f64, z: f64, az: f64) -> Result<Estimate> {
        self.sensing.set_reals(&self.sv.sampled, &[z, az])?;
        self.sensing.do_step(t, h)?;
        let mut x = [0.0; 3];
        self.sensing.get_reals(&self.sv.estimate, &mut x)?;
        Ok(Estimate {
            z: x[0],
            vz: x[1],
            az: x[2],
        })
    }

    fn sensing_output(&mut self) -> Result<SensingOutput> {
        self.read_sensing()
    }

    fn step_controller(&mut self, t: f64, h: f64, r: &Reference, z: f64, vz: f64, az: f64) -> Result<f64> {
        let n = self.cv.n_inputs;
        self.controller
            .set_reals(&self.cv.inputs[..n], &[r.z, r.vz, r.thrust_ff, z, vz, az][..n])?;
        self.controller.do_step(t, h)?;
        let mut u = [0.0];
        self.controller.get_reals(&[self.cv.thrust_cmd.vr], &mut u)?;
        Ok(u[0])
    }

    fn controller_landed(&mut self) -> Result<Option<f64>> {
        let Some(v) = self.cv.landed_time else {
            return Ok(None);
        };
        let mut at = [0.0];
        self.controller.get_reals(&[v.vr], &mut at)?;
        // -1 until the landing is declared.
        Ok((at[0] >= 0.0).then_some(at[0]))
    }
}

struct PoolEntry {
    set: Weak<SetInner>,
    backend: FmuBackend,
}

thread_local! {
    static POOL: RefCell<Vec<PoolEntry>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's instances for `set`, instantiating it on first use. A
/// backend whose run failed inside an FMU is dropped (the next run instantiates afresh);
/// entries of sets that no longer exist are dropped on the next call.
pub fn with_thread_backend<R>(set: &FmuSet, f: impl FnOnce(&mut FmuBackend) -> Result<R>) -> Result<R> {
    let key = Arc::as_ptr(&set.0);
    let taken = POOL.with(|p| {
        let mut p = p.borrow_mut();
        p.retain(|e| e.set.strong_count() > 0);
        p.iter()
            .position(|e| Weak::as_ptr(&e.set) == key)
            .map(|i| p.swap_remove(i).backend)
    });
    let mut backend = match taken {
        Some(b) => b,
        None => FmuBackend::new(set)?,
    };
    let r = f(&mut backend);
    if !matches!(r, Err(Error::Fmu { .. })) {
        POOL.with(|p| {
            p.borrow_mut().push(PoolEntry {
                set: Arc::downgrade(&set.0),
                backend,
            })
        });
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    const V2: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="QuadrotorPlant" guid="{abc}">
  <TypeDefinitions><SimpleType name="Length"><Real quantity="Length" unit="m"/></SimpleType></TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="z" valueReference="1" causality="output"><Real declaredType="Length"/></ScalarVariable>
    <ScalarVariable name="thrust_cmd" valueReference="2" causality="input"><Real unit="N" start="0"/></ScalarVariable>
    <ScalarVariable name="n_rotors" valueReference="3" causality="parameter" variability="fixed"><Integer start="4"/></ScalarVariable>
    <ScalarVariable name="on_ground" valueReference="4" causality="output"><Boolean/></ScalarVariable>
    <ScalarVariable name="x" valueReference="5"><Real/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;

    const V3: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="3.0" modelName="LandingReference" instantiationToken="{tok}">
  <TypeDefinitions><Float64Type name="Velocity" unit="m/s"/></TypeDefinitions>
  <ModelVariables>
    <Float64 name="vz_ref" valueReference="7" causality="output" declaredType="Velocity"/>
    <Float64 name="az_ref" valueReference="8" causality="output" unit="m/s^2"/>
    <Enumeration name="profile" valueReference="9" causality="parameter" declaredType="Profiles" start="1"/>
    <Float32 name="f" valueReference="10" causality="output"/>
  </ModelVariables>
</fmiModelDescription>"#;

    #[test]
    fn parses_fmi2_descriptions() {
        let d = parse_description(V2).expect("parses");
        assert_eq!((d.fmi_version.as_str(), d.guid.as_str()), ("2.0", "{abc}"));
        let z = &d.variables["z"];
        assert_eq!(
            (z.vr, z.causality.as_str(), z.unit.as_deref()),
            (1, "output", Some("m"))
        );
        assert_eq!(d.variables["n_rotors"].kind, VarKind::Integer);
        assert_eq!(d.variables["on_ground"].kind, VarKind::Boolean);
        assert_eq!(d.variables["x"].causality, "local");
        let ok = lookup(&d, "P", &spec("thrust_cmd", "input", REAL, Some("N"))).expect("matches");
        assert_eq!(ok.vr, 2);
    }

    #[test]
    fn parses_fmi3_descriptions() {
        let d = parse_description(V3).expect("parses");
        assert_eq!((d.fmi_version.as_str(), d.guid.as_str()), ("3.0", "{tok}"));
        assert_eq!(d.variables["vz_ref"].unit.as_deref(), Some("m/s"));
        assert!(lookup(&d, "R", &spec("az_ref", "output", REAL, Some("m/s2"))).is_ok());
        let p = lookup(&d, "R", &spec("profile", "parameter", INT, None)).expect("enum");
        assert!(p.enumeration);
        assert_eq!(d.variables["f"].kind, VarKind::Other("Float32".into()));
    }

    #[test]
    fn mismatches_name_the_variable() {
        let d = parse_description(V2).expect("parses");
        let e = lookup(&d, "P", &spec("vz", "output", REAL, Some("m/s")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'vz'") && e.contains("missing"), "{e}");
        let e = lookup(&d, "P", &spec("z", "input", REAL, Some("m")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'z'") && e.contains("causality"), "{e}");
        let e = lookup(&d, "P", &spec("z", "output", REAL, Some("ft")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("unit is 'm'"), "{e}");
        let e = lookup(&d, "P", &spec("on_ground", "output", REAL, None))
            .unwrap_err()
            .to_string();
        assert!(e.contains("type"), "{e}");
        let e = lookup(&d, "P", &spec("x", "local", REAL, Some("m")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no unit"), "{e}");
    }

    /// A plant description with `vars` (name, causality, XML type element).
    fn plant_xml(vars: &[(&str, &str, &str)]) -> String {
        let body: String = vars
            .iter()
            .enumerate()
            .map(|(i, (name, causality, ty))| {
                format!(
                    r#"<ScalarVariable name="{name}" valueReference="{i}" causality="{causality}">{ty}</ScalarVariable>"#
                )
            })
            .collect();
        format!(
            r#"<fmiModelDescription fmiVersion="2.0" modelName="Own" guid="g"><ModelVariables>{body}</ModelVariables></fmiModelDescription>"#
        )
    }

    /// The contract's required variables; `z` without a unit (as pythonfmu writes them).
    const MINIMAL: [(&str, &str, &str); 5] = [
        ("thrust_cmd", "input", r#"<Real unit="N"/>"#),
        ("z", "output", "<Real/>"),
        ("vz", "output", r#"<Real unit="m/s"/>"#),
        ("az", "output", r#"<Real unit="m/s2"/>"#),
        ("z0", "parameter", r#"<Real unit="m"/>"#),
    ];

    #[test]
    fn plant_contract_needs_only_the_required_variables() {
        let mut vars = MINIMAL.to_vec();
        vars.push(("energy", "output", r#"<Real unit="J"/>"#));
        vars.push(("m", "parameter", r#"<Real unit="kg"/>"#));
        vars.push(("on_ground", "output", "<Boolean/>"));
        let d = parse_description(&plant_xml(&vars)).expect("parses");
        let (pv, notes) = PlantVars::map(&d, "Own").expect("meets the contract");
        // z, vz, az and energy in one call, energy into PlantOutput's energy slot.
        assert_eq!(&pv.reals[..pv.n_reals], &[1, 2, 3, 5]);
        assert_eq!(&pv.slots[..pv.n_reals], &[0, 1, 2, 6]);
        assert_eq!(pv.on_ground, None, "on_ground alone is not read");
        assert_eq!(pv.vehicle.absent().len(), 10);
        let all = notes.join("\n");
        for words in [
            "no unit declared on z:",
            "no output 'thrust'",
            "only together",
            "no parameter 'vz0'",
            "no parameter g, Ct",
        ] {
            assert!(all.contains(words), "{words:?} not in:\n{all}");
        }
        assert!(!all.contains("'energy'"), "{all}");
    }

    #[test]
    fn plant_contract_refusals_name_the_variable() {
        for (i, (name, _, _)) in MINIMAL.iter().enumerate() {
            let mut vars = MINIMAL.to_vec();
            vars.remove(i);
            let d = parse_description(&plant_xml(&vars)).expect("parses");
            let e = PlantVars::map(&d, "Own").unwrap_err().to_string();
            assert!(e.contains(&format!("'{name}'")) && e.contains("missing"), "{e}");
        }
        // Optional variables are checked when present: unit, causality, type.
        for (var, words) in [
            (("energy", "output", r#"<Real unit="kWh"/>"#), "unit is 'kWh'"),
            (("vz0", "input", r#"<Real unit="m/s"/>"#), "causality"),
            (("n_rotors", "parameter", "<Real/>"), "type"),
        ] {
            let mut vars = MINIMAL.to_vec();
            vars.push(var);
            let d = parse_description(&plant_xml(&vars)).expect("parses");
            let e = PlantVars::map(&d, "Own").unwrap_err().to_string();
            assert!(e.contains(&format!("'{}'", var.0)) && e.contains(words), "{e}");
        }
    }

    #[test]
    fn a_run_needing_a_parameter_the_plant_lacks_is_refused() {
        let mut vars = MINIMAL.to_vec();
        vars.push(("m", "parameter", r#"<Real unit="kg"/>"#));
        let d = parse_description(&plant_xml(&vars)).expect("parses");
        let (pv, _) = PlantVars::map(&d, "Own").expect("meets the contract");
        let nominal = landing::Vehicle::rolling_spider();
        pv.vehicle
            .check("Own", &nominal)
            .expect("the nominal vehicle needs nothing");
        let heavier = landing::Vehicle { mass: 0.075, ..nominal };
        pv.vehicle.check("Own", &heavier).expect("m is a parameter");
        let lagging = landing::Vehicle {
            tau_motor: 0.02,
            ..nominal
        };
        let e = pv.vehicle.check("Own", &lagging).unwrap_err().to_string();
        assert!(
            e.contains("'tau_motor'") && e.contains("tau_motor = 0.02 s") && e.contains("Rolling Spider's 0 s"),
            "{e}"
        );
    }

    #[test]
    fn missing_archive_is_a_clear_error() {
        let e = FmuSet::from_dir(Path::new("/nonexistent/fmu")).unwrap_err().to_string();
        assert!(e.contains("QuadrotorPlant.fmu") && e.contains("no such file"), "{e}");
    }
}
