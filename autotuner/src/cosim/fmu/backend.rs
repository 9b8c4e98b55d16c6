//! [`FmuBackend`]: one instance of each of the four FMUs, driven as a [`Backend`] run after run
//! (reset, start values, initialisation, then set inputs, step and get outputs each period).

use super::contract::controller::ControllerVars;
use super::contract::plant::{PlantVars, REQUIRED_OUTPUTS};
use super::contract::reference::ReferenceVars;
use super::contract::sensing::SensingVars;
use super::contract::Var;
use super::description::{Description, VarKind};
use super::instance::{Calls, Instance};
use super::isolated::Remote;
use super::loader::FmuSet;
use crate::error::Result;
use crate::scenario::{GuidanceMode, Scenario};
use crate::sim::{Backend, BackendInfo, Estimate, Kinematics, Started};
use crate::starts::{Assignment, Start};
use landing::control::{Gains, Reference};
use landing::guidance::GuidanceInputs;
use landing::{PlantOutput, SensingOutput};
use std::fmt;
use std::sync::atomic::Ordering;

/// One instance of each FMU, re-used run after run.
pub struct FmuBackend {
    /// The imported FMUs (their descriptions name the variables the start values set).
    set: FmuSet,
    /// In this process, or a [`Remote`] in a worker process ([`FmuSet::load_isolated`]).
    plant: Box<dyn Calls>,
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
            .field("plant", &self.plant.label())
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

    /// Instantiates the FMUs of `set` (co-simulation, logging off); an isolated plant in a new
    /// worker process.
    pub fn new(set: &FmuSet) -> Result<Self> {
        let s = &set.0;
        let plant: Box<dyn Calls> = match &s.isolation {
            Some(iso) => Box::new(Remote::start(
                iso,
                &s.plant.path,
                s.plant.label(),
                std::sync::Arc::clone(&s.worker_failures),
            )?),
            None => Box::new(s.plant.instantiate("plant")?),
        };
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
    /// check at load requires what the loop needs, and [`VehicleVars::check`](super::contract::vehicle::VehicleVars::check) refuses a run
    /// that needs a vehicle parameter the plant does not have.
    fn apply(inst: &mut dyn Calls, desc: &Description, list: &[Assignment], inputs: &[&str]) -> Result<()> {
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

    /// The error of a step after which the plant's z, vz or az is NaN or infinite: the plant's,
    /// named with the call, rather than the next FMU's that would be fed the value.
    #[cold]
    fn not_finite(&self, t: f64, h: f64, x: [f64; REQUIRED_OUTPUTS]) -> crate::error::Error {
        let (name, v) = ["z", "vz", "az"]
            .into_iter()
            .zip(x)
            .find(|(_, v)| !v.is_finite())
            .unwrap_or(("z", x[0]));
        crate::error::Error::Fmu {
            fmu: self.plant.label().to_string(),
            message: format!("do step t = {t} s, h = {h} s: the output {name} = {v} is not finite"),
        }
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

impl Backend for FmuBackend {
    fn info(&self) -> BackendInfo {
        self.info.clone()
    }

    fn start(&mut self, s: &Scenario, gains: &Gains, seed: u64) -> Result<Started> {
        let set = &self.set.0;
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
        // A controller without the law the scenario names would fly its own (apply skips what
        // an FMU lacks).
        if s.law != landing::control::LawKind::Pid && !set.controller.desc.variables.contains_key("structure") {
            return Err(crate::error::Error::Variable {
                fmu: self.controller.label.clone(),
                name: "structure".into(),
                problem: format!(
                    "is missing: the scenario flies the {} law, which this controller cannot select",
                    s.law.as_str()
                ),
            });
        }
        self.pv.vehicle.check(self.plant.label(), &s.plant_vehicle())?;
        self.plant.begin_run(&|| describe_run(s, gains, seed));
        // The plant holds the controller's command at t = 0, the hover thrust, over the first step.
        Self::apply(&mut *self.plant, &set.plant.desc, &st.plant, &["thrust_cmd"])?;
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
        if !(x[0].is_finite() && x[1].is_finite() && x[2].is_finite()) {
            return Err(self.not_finite(t, h, x));
        }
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

/// The run a plant worker's calls belong to, for the report of its failure: profile, descent,
/// the plant vehicle's drawn parameters, noise seed and gains.
fn describe_run(s: &Scenario, gains: &Gains, seed: u64) -> String {
    let v = s.plant_vehicle();
    format!(
        "profile {} from {} m to {} m, plant m = {} kg, omega_max = {} rad/s, tau_motor = {} s, \
         noise seed {seed}, gains Kp = {}, Kd = {}, Ki = {}",
        s.profile, s.h_start, s.h_end, v.mass, v.omega_max, v.tau_motor, gains.kp, gains.kd, gains.ki
    )
}
