//! The loader: each archive imported once ([`Model`]: either FMI version, its description
//! parsed), the four checked against their contracts and probed as one [`FmuSet`].

use super::contract::controller::ControllerVars;
use super::contract::plant::PlantVars;
use super::contract::reference::ReferenceVars;
use super::contract::sensing::SensingVars;
use super::description::{parse_description, Description};
use super::instance::{Inner, Instance};
use super::isolated::{Isolation, Remote};
use crate::error::{Error, Result};
use crate::scenario::Scenario;
use crate::sim::{BackendInfo, FmuInfo};
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi3::import::Fmi3Import;
use fmi::schema::traits::FmiModelDescription;
use fmi::schema::MajorVersion;
use fmi::traits::FmiImport;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// File name of the plant FMU inside an FMU directory.
pub const PLANT_FILE: &str = "QuadrotorPlant.fmu";
/// File name of the reference FMU inside an FMU directory.
pub const REFERENCE_FILE: &str = "LandingReference.fmu";
/// File name of the sensing FMU inside an FMU directory.
pub const SENSING_FILE: &str = "AltitudeSensing.fmu";
/// File name of the controller FMU inside an FMU directory.
pub const CONTROLLER_FILE: &str = "AltitudeController.fmu";

/// An imported archive of either FMI version.
enum Import {
    V2(Fmi2Import),
    V3(Fmi3Import),
}

/// One imported FMU: the extracted archive and its checked description.
pub(super) struct Model {
    pub(super) path: PathBuf,
    import: Import,
    pub(super) desc: Description,
}

impl Model {
    pub(super) fn load(path: &Path) -> Result<Self> {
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

    /// The FMU in messages: model name and archive.
    pub(super) fn label(&self) -> String {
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

    pub(super) fn instantiate(&self, name: &str) -> Result<Instance> {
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

pub(super) struct SetInner {
    pub(super) plant: Model,
    pub(super) reference: Model,
    pub(super) sensing: Model,
    pub(super) controller: Model,
    pub(super) plant_vars: PlantVars,
    pub(super) reference_vars: ReferenceVars,
    pub(super) sensing_vars: SensingVars,
    pub(super) controller_vars: ControllerVars,
    /// What the plant lacks of the contract and what follows ([`PlantVars::map`]).
    plant_notes: Vec<String>,
    pub(super) instantiations: AtomicU64,
    /// Whether the plant runs in worker processes, and how.
    pub(super) isolation: Option<Isolation>,
    /// Runs whose plant worker died or hung.
    pub(super) worker_failures: Arc<AtomicU64>,
}

/// The four imported FMUs with their checked variable maps. Cheap to clone, `Send + Sync`.
#[derive(Clone)]
pub struct FmuSet(pub(super) Arc<SetInner>);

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
    /// refused here rather than by every run. The FMI versions may differ. Every FMU runs in
    /// this process ([`FmuSet::load_isolated`] runs the plant in workers).
    pub fn load(paths: &FmuPaths) -> std::result::Result<Self, LoadError> {
        Self::load_isolated(paths, None)
    }

    /// As [`FmuSet::load`], with the plant in worker processes when `isolation` is given
    /// (`crate::cosim::fmu::isolated`): this process then never loads the plant's binary, and
    /// the probe instantiation starts one worker (so a worker program or a plant that cannot
    /// start is refused here).
    pub fn load_isolated(paths: &FmuPaths, isolation: Option<Isolation>) -> std::result::Result<Self, LoadError> {
        let on = |part| move |error| LoadError { part, error };
        let p = Model::load(&paths.plant).map_err(on(Part::Plant))?;
        let (plant_vars, plant_notes) = PlantVars::map(&p.desc, &p.label()).map_err(on(Part::Plant))?;
        let r = Model::load(&paths.reference).map_err(on(Part::Reference))?;
        let reference_vars = ReferenceVars::map(&r.desc, &r.label()).map_err(on(Part::Reference))?;
        let s = Model::load(&paths.sensing).map_err(on(Part::Sensing))?;
        let sensing_vars = SensingVars::map(&s.desc, &s.label()).map_err(on(Part::Sensing))?;
        let c = Model::load(&paths.controller).map_err(on(Part::Controller))?;
        let controller_vars = ControllerVars::map(&c.desc, &c.label()).map_err(on(Part::Controller))?;
        let worker_failures = Arc::new(AtomicU64::new(0));
        match &isolation {
            Some(iso) => {
                drop(Remote::start(iso, &p.path, p.label(), Arc::clone(&worker_failures)).map_err(on(Part::Plant))?)
            }
            None => drop(p.instantiate("probe").map_err(on(Part::Plant))?),
        }
        for (part, model) in [(Part::Reference, &r), (Part::Sensing, &s), (Part::Controller, &c)] {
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
            isolation,
            worker_failures,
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

    /// How the plant runs in worker processes (`None`: in this process).
    pub fn isolation(&self) -> Option<&Isolation> {
        self.0.isolation.as_ref()
    }

    /// Runs so far whose plant worker died, hung past the timeout or answered garbage (each
    /// scored as failed, and reported on stderr when it happened).
    pub fn worker_failures(&self) -> u64 {
        self.0.worker_failures.load(Ordering::Relaxed)
    }

    /// Instance sets created so far (one per thread that evaluated, plus explicit backends).
    pub fn instantiations(&self) -> u64 {
        self.0.instantiations.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_archive_is_a_clear_error() {
        let e = FmuSet::from_dir(Path::new("/nonexistent/fmu")).unwrap_err().to_string();
        assert!(e.contains("QuadrotorPlant.fmu") && e.contains("no such file"), "{e}");
    }
}
