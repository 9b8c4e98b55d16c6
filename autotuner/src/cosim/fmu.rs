//! The FMU backend: the QuadrotorPlant, LandingReference, AltitudeSensing and
//! AltitudeController co-simulation FMUs (FMI 2.0 or 3.0) through the `fmi` crate.
//!
//! - Each archive is imported once ([`FmuSet::load`]: `fmi::import::from_path` extracts it to a
//!   temporary directory, which lives as long as the set). The FMI version is read from the
//!   archive first (`fmi::import::peek_descr_path`).
//! - The variables the loop uses are looked up by name in `modelDescription.xml` and checked for
//!   type, causality and unit (declared on the variable or on its declared type); a missing or
//!   mismatched one is an [`Error::Variable`] naming it.
//! - Instances are not `Send`, so each worker thread instantiates one plant, one reference, one
//!   sensing chain and one controller the first time it evaluates with a set
//!   ([`with_thread_backend`]) and keeps them in a thread-local pool; every later run on that thread re-uses them through `reset`, then sets
//!   the parameters and enters/exits initialisation. [`FmuSet::instantiations`] counts them.

use crate::error::{Error, Result};
use crate::scenario::{Scenario, SensingMode};
use crate::sim::{Backend, BackendInfo, FmuInfo, ReferenceOutput, Started};
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi3::import::Fmi3Import;
use fmi::schema::traits::FmiModelDescription;
use fmi::schema::MajorVersion;
use fmi::traits::{FmiImport, FmiInstance};
use landing::control::{DerivativeOn, Feedforward, Gains, Reference};
use landing::{PlantOutput, ProfileKind, SensingOutput, SensorConfig};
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

fn lookup(desc: &Description, fmu: &str, s: &Spec) -> Result<Var> {
    let err = |problem: String| Error::Variable {
        fmu: fmu.to_string(),
        name: s.name.to_string(),
        problem,
    };
    let v = desc
        .variables
        .get(s.name)
        .ok_or_else(|| err("missing from modelDescription.xml".into()))?;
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
        match &v.unit {
            Some(have) if same_unit(have, u) => {}
            Some(have) => return Err(err(format!("unit is '{have}', expected '{u}'"))),
            None => return Err(err(format!("has no unit, expected '{u}'"))),
        }
    }
    Ok(Var {
        vr: v.vr,
        enumeration: v.kind == VarKind::Enumeration,
        name: s.name,
    })
}

/// The vehicle parameters both FMUs take.
#[derive(Debug, Clone, Copy)]
struct VehicleVars {
    m: Var,
    g: Var,
    ct: Var,
    cq: Var,
    rho: Var,
    r: Var,
    omega_max: Var,
    omega_min: Var,
    n_rotors: Var,
    eta: Var,
    tau_motor: Var,
}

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

impl VehicleVars {
    fn map(desc: &Description, fmu: &str) -> Result<Self> {
        let v: Vec<Var> = VEHICLE_SPECS
            .iter()
            .map(|s| lookup(desc, fmu, s))
            .collect::<Result<_>>()?;
        Ok(VehicleVars {
            m: v[0],
            g: v[1],
            ct: v[2],
            cq: v[3],
            rho: v[4],
            r: v[5],
            omega_max: v[6],
            omega_min: v[7],
            n_rotors: v[8],
            eta: v[9],
            tau_motor: v[10],
        })
    }
}

#[derive(Debug, Clone, Copy)]
struct PlantVars {
    thrust_cmd: Var,
    /// z, vz, az, thrust, omega, power, energy, touchdown_speed (one get call).
    reals: [u32; 8],
    on_ground: Var,
    z0: Var,
    vz0: Var,
    vehicle: VehicleVars,
}

const PLANT_SPECS: [Spec; 14] = [
    spec("thrust_cmd", "input", REAL, Some("N")),
    spec("z", "output", REAL, Some("m")),
    spec("vz", "output", REAL, Some("m/s")),
    spec("az", "output", REAL, Some("m/s2")),
    spec("thrust", "output", REAL, Some("N")),
    spec("omega", "output", REAL, Some("rad/s")),
    spec("power", "output", REAL, Some("W")),
    spec("energy", "output", REAL, Some("J")),
    spec("touchdown_speed", "output", REAL, Some("m/s")),
    spec("on_ground", "output", BOOL, None),
    spec("z0", "parameter", REAL, Some("m")),
    spec("vz0", "parameter", REAL, Some("m/s")),
    spec("T_max", "calculatedParameter", REAL, Some("N")),
    spec("n_rotors", "parameter", INT, None),
];

impl PlantVars {
    fn map(desc: &Description, fmu: &str) -> Result<Self> {
        let v: Vec<Var> = PLANT_SPECS
            .iter()
            .map(|s| lookup(desc, fmu, s))
            .collect::<Result<_>>()?;
        Ok(PlantVars {
            thrust_cmd: v[0],
            reals: [v[1].vr, v[2].vr, v[3].vr, v[4].vr, v[5].vr, v[6].vr, v[7].vr, v[8].vr],
            on_ground: v[9],
            z0: v[10],
            vz0: v[11],
            vehicle: VehicleVars::map(desc, fmu)?,
        })
    }
}

#[derive(Debug, Clone, Copy)]
struct ReferenceVars {
    profile: Var,
    h_start: Var,
    h_end: Var,
    t_start: Var,
    beta: Var,
    t_land: Var,
    /// z_ref, vz_ref, az_ref, thrust_ff.
    reals: [u32; 4],
    landed: Var,
    duration: Var,
    vehicle: VehicleVars,
}

const REFERENCE_SPECS: [Spec; 12] = [
    spec("profile", "parameter", INT, None),
    spec("h_start", "parameter", REAL, Some("m")),
    spec("h_end", "parameter", REAL, Some("m")),
    spec("t_start", "parameter", REAL, Some("s")),
    spec("beta", "parameter", REAL, None),
    spec("t_land", "parameter", REAL, Some("s")),
    spec("z_ref", "output", REAL, Some("m")),
    spec("vz_ref", "output", REAL, Some("m/s")),
    spec("az_ref", "output", REAL, Some("m/s2")),
    spec("thrust_ff", "output", REAL, Some("N")),
    spec("landed", "output", BOOL, None),
    spec("duration", "calculatedParameter", REAL, Some("s")),
];

impl ReferenceVars {
    fn map(desc: &Description, fmu: &str) -> Result<Self> {
        let v: Vec<Var> = REFERENCE_SPECS
            .iter()
            .map(|s| lookup(desc, fmu, s))
            .collect::<Result<_>>()?;
        Ok(ReferenceVars {
            profile: v[0],
            h_start: v[1],
            h_end: v[2],
            t_start: v[3],
            beta: v[4],
            t_land: v[5],
            reals: [v[6].vr, v[7].vr, v[8].vr, v[9].vr],
            landed: v[10],
            duration: v[11],
            vehicle: VehicleVars::map(desc, fmu)?,
        })
    }
}

#[derive(Debug, Clone, Copy)]
struct SensingVars {
    /// z, vz, az (one set call).
    inputs: [u32; 3],
    /// z_sonar, az_imu, z_est, vz_est (one get call).
    outputs: [u32; 4],
    /// sample_time, sonar_noise, sonar_min, accel_noise, kf_q, kf_r, outlier_max.
    reals: [Var; 7],
    delay: Var,
    seed: Var,
    noise: Var,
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
        let v: Vec<Var> = SENSING_SPECS
            .iter()
            .map(|s| lookup(desc, fmu, s))
            .collect::<Result<_>>()?;
        Ok(SensingVars {
            inputs: [v[0].vr, v[1].vr, v[2].vr],
            outputs: [v[3].vr, v[4].vr, v[5].vr, v[6].vr],
            reals: [v[7], v[8], v[9], v[10], v[11], v[12], v[13]],
            delay: v[14],
            seed: v[15],
            noise: v[16],
        })
    }
}

#[derive(Debug, Clone, Copy)]
struct ControllerVars {
    /// z_ref, vz_ref, thrust_ff, z, vz (one set call).
    inputs: [u32; 5],
    thrust_cmd: Var,
    /// Kp, Ki, Kd, thrust_max, sample_time, m, g.
    reals: [Var; 7],
    derivative: Var,
    feedforward: Var,
    anti_windup: Var,
}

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
        let v: Vec<Var> = CONTROLLER_SPECS
            .iter()
            .map(|s| lookup(desc, fmu, s))
            .collect::<Result<_>>()?;
        Ok(ControllerVars {
            inputs: [v[0].vr, v[1].vr, v[2].vr, v[3].vr, v[4].vr],
            thrust_cmd: v[5],
            reals: [v[6], v[7], v[8], v[9], v[10], v[11], v[12]],
            derivative: v[13],
            feedforward: v[14],
            anti_windup: v[15],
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
        let inner = r.map_err(|e| Error::Fmu {
            fmu: label.clone(),
            message: format!("instantiate: {e}"),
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

impl FmuSet {
    /// Imports the four archives and checks their variables.
    pub fn load(paths: &FmuPaths) -> Result<Self> {
        let FmuPaths {
            plant,
            reference,
            sensing,
            controller,
        } = paths;
        let p = Model::load(plant)?;
        let plant_vars = PlantVars::map(&p.desc, &p.label())?;
        let r = Model::load(reference)?;
        let reference_vars = ReferenceVars::map(&r.desc, &r.label())?;
        let s = Model::load(sensing)?;
        let sensing_vars = SensingVars::map(&s.desc, &s.label())?;
        let c = Model::load(controller)?;
        let controller_vars = ControllerVars::map(&c.desc, &c.label())?;
        Ok(FmuSet(Arc::new(SetInner {
            plant: p,
            reference: r,
            sensing: s,
            controller: c,
            plant_vars,
            reference_vars,
            sensing_vars,
            controller_vars,
            instantiations: AtomicU64::new(0),
        })))
    }

    /// The four FMUs of a bundle folder ([`FmuPaths::in_dir`]).
    pub fn from_dir(dir: &Path) -> Result<Self> {
        Self::load(&FmuPaths::in_dir(dir))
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
    fn fail(&self, call: &str, e: impl fmt::Display) -> Error {
        Error::Fmu {
            fmu: self.label.clone(),
            message: format!("{call}: {e}"),
        }
    }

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

    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        use fmi::fmi2::instance::Common as _;
        use fmi::fmi3::GetSet as _;
        let r = match &mut self.inner {
            Inner::V2(i) => i.set_real(vrs, values).map(drop).map_err(|e| e.to_string()),
            Inner::V3(i) => i.set_float64(vrs, values).map(drop).map_err(|e| e.to_string()),
        };
        r.map_err(|e| self.fail(&format!("set value references {vrs:?}"), e))
    }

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
    /// Instantiates the FMUs of `set` (co-simulation, logging off).
    pub fn new(set: &FmuSet) -> Result<Self> {
        let s = &set.0;
        let plant = s.plant.instantiate("plant")?;
        let reference = s.reference.instantiate("reference")?;
        let sensing = s.sensing.instantiate("sensing")?;
        let controller = s.controller.instantiate("controller")?;
        s.instantiations.fetch_add(1, Ordering::Relaxed);
        Ok(FmuBackend {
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
        })
    }

    fn set_sensor(&mut self, c: &SensorConfig) -> Result<()> {
        let sv = self.sv;
        let reals = [
            c.sample_time,
            c.sonar_noise,
            c.sonar_min,
            c.accel_noise,
            c.process_noise,
            c.measurement_noise,
            c.outlier_max,
        ];
        for (var, x) in sv.reals.into_iter().zip(reals) {
            self.sensing.set_real(var, x)?;
        }
        let int = |name: &'static str, n: u64| {
            i32::try_from(n).map_err(|_| Error::invalid(name, n, "must fit in a 32-bit signed integer"))
        };
        self.sensing.set_int(sv.delay, int("sensor delay", c.delay as u64)?)?;
        self.sensing.set_int(sv.seed, int("noise seed", c.seed)?)?;
        self.sensing.set_bool(sv.noise, c.noise)
    }

    fn set_controller(&mut self, s: &Scenario, gains: &Gains) -> Result<()> {
        let cv = self.cv;
        let v = &s.vehicle;
        let reals = [gains.kp, gains.ki, gains.kd, s.thrust_limit(), s.dt, v.mass, v.g];
        for (var, x) in cv.reals.into_iter().zip(reals) {
            self.controller.set_real(var, x)?;
        }
        let o = &s.controller;
        let derivative = match o.derivative {
            DerivativeOn::Error => 1,
            DerivativeOn::Measurement => 2,
        };
        let feedforward = match o.feedforward {
            Feedforward::Hover => 1,
            Feedforward::Reference => 2,
        };
        self.controller.set_int(cv.derivative, derivative)?;
        self.controller.set_int(cv.feedforward, feedforward)?;
        self.controller.set_bool(cv.anti_windup, o.anti_windup)
    }

    fn read_sensing(&mut self) -> Result<SensingOutput> {
        let mut x = [0.0; 4];
        self.sensing.get_reals(&self.sv.outputs, &mut x)?;
        Ok(SensingOutput {
            z_sonar: x[0],
            az_imu: x[1],
            z_est: x[2],
            vz_est: x[3],
        })
    }

    fn set_vehicle(inst: &mut Instance, vv: &VehicleVars, v: &landing::Vehicle) -> Result<()> {
        inst.set_real(vv.m, v.mass)?;
        inst.set_real(vv.g, v.g)?;
        inst.set_real(vv.ct, v.ct)?;
        inst.set_real(vv.cq, v.cq)?;
        inst.set_real(vv.rho, v.rho)?;
        inst.set_real(vv.r, v.r)?;
        inst.set_real(vv.omega_max, v.omega_max)?;
        inst.set_real(vv.omega_min, v.omega_min)?;
        let n = i32::try_from(v.n_rotors)
            .map_err(|_| Error::invalid("n_rotors", v.n_rotors, "must fit in a 32-bit integer"))?;
        inst.set_int(vv.n_rotors, n)?;
        inst.set_real(vv.eta, v.eta)?;
        inst.set_real(vv.tau_motor, v.tau_motor)
    }

    fn read_plant(&mut self) -> Result<PlantOutput> {
        let mut x = [0.0; 8];
        self.plant.get_reals(&self.pv.reals, &mut x)?;
        let on_ground = self.plant.get_bool(self.pv.on_ground)?;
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

    fn read_reference(&mut self) -> Result<ReferenceOutput> {
        let mut x = [0.0; 4];
        self.reference.get_reals(&self.rv.reals, &mut x)?;
        let landed = self.reference.get_bool(self.rv.landed)?;
        Ok(ReferenceOutput {
            z: x[0],
            vz: x[1],
            az: x[2],
            thrust_ff: x[3],
            landed,
        })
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
        let (pv, rv) = (self.pv, self.rv);
        Self::set_vehicle(&mut self.plant, &pv.vehicle, &s.plant_vehicle())?;
        self.plant.set_real(pv.z0, s.h_start)?;
        self.plant.set_real(pv.vz0, 0.0)?;
        self.plant.set_real(pv.thrust_cmd, s.vehicle.hover_thrust())?;
        Self::set_vehicle(&mut self.reference, &rv.vehicle, &s.reference_vehicle())?;
        self.reference.set_int(rv.profile, profile_enum(s.profile))?;
        self.reference.set_real(rv.h_start, s.h_start)?;
        self.reference.set_real(rv.h_end, s.h_end)?;
        self.reference.set_real(rv.t_start, s.t_start)?;
        // 0 selects the profile's default beta and the optimal t_land.
        self.reference.set_real(rv.beta, s.beta.unwrap_or(0.0))?;
        self.reference.set_real(rv.t_land, s.t_land.unwrap_or(0.0))?;
        self.set_controller(s, gains)?;
        self.plant.initialize(None)?;
        self.reference.initialize(None)?;
        self.controller.initialize(None)?;
        let mut d = [0.0];
        self.reference.get_reals(&[rv.duration.vr], &mut d)?;
        let plant = self.read_plant()?;
        let sensing = match s.sensing {
            SensingMode::Realistic => {
                self.set_sensor(&s.sensor_for(seed))?;
                self.sensing
                    .set_reals(&self.sv.inputs, &[plant.z, plant.vz, plant.az])?;
                self.sensing_used = true;
                self.sensing.initialize(None)?;
                Some(self.read_sensing()?)
            }
            SensingMode::Ideal => None,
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

    fn step_reference(&mut self, t: f64, h: f64) -> Result<ReferenceOutput> {
        self.reference.do_step(t, h)?;
        self.read_reference()
    }

    fn step_plant(&mut self, t: f64, h: f64, thrust_cmd: f64) -> Result<PlantOutput> {
        let u = self.pv.thrust_cmd;
        self.plant.set_real(u, thrust_cmd)?;
        self.plant.do_step(t, h)?;
        self.read_plant()
    }

    fn step_sensing(&mut self, t: f64, h: f64, p: &PlantOutput) -> Result<SensingOutput> {
        self.sensing.set_reals(&self.sv.inputs, &[p.z, p.vz, p.az])?;
        self.sensing.do_step(t, h)?;
        self.read_sensing()
    }

    fn step_controller(&mut self, t: f64, h: f64, r: &Reference, z: f64, vz: f64) -> Result<f64> {
        self.controller
            .set_reals(&self.cv.inputs, &[r.z, r.vz, r.thrust_ff, z, vz])?;
        self.controller.do_step(t, h)?;
        let mut u = [0.0];
        self.controller.get_reals(&[self.cv.thrust_cmd.vr], &mut u)?;
        Ok(u[0])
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

    #[test]
    fn missing_archive_is_a_clear_error() {
        let e = FmuSet::from_dir(Path::new("/nonexistent/fmu")).unwrap_err().to_string();
        assert!(e.contains("QuadrotorPlant.fmu") && e.contains("no such file"), "{e}");
    }
}
