//! QuadrotorPlant: the vertical dynamics of [`landing::Plant`] (eqs 14-22: thrust in, altitude
//! out, with motor limits, ground contact and rotor energy) behind the FMI layer.

use fmi_slave::{
    Causality as C, DefaultExperiment, Initial, Model, ModelInfo, StateError, StateReader, StateWriter, Value, VarType,
    Variability as V, Variable,
};
use landing::{Plant, PlantOutput, PlantState, Vehicle};

/// Value references.
pub mod vr {
    /// Commanded total thrust \[N\] (input).
    pub const THRUST_CMD: u32 = 1;
    /// Altitude \[m\].
    pub const Z: u32 = 2;
    /// Vertical velocity [m/s].
    pub const VZ: u32 = 3;
    /// Vertical acceleration [m/s2].
    pub const AZ: u32 = 4;
    /// Actual thrust \[N\].
    pub const THRUST: u32 = 5;
    /// Rotor speed [rad/s].
    pub const OMEGA: u32 = 6;
    /// Rotor power \[W\].
    pub const POWER: u32 = 7;
    /// Energy \[J\].
    pub const ENERGY: u32 = 8;
    /// Resting on the ground.
    pub const ON_GROUND: u32 = 9;
    /// Speed at the last touchdown [m/s].
    pub const TOUCHDOWN_SPEED: u32 = 10;
    /// Initial altitude \[m\].
    pub const Z0: u32 = 20;
    /// Initial velocity [m/s].
    pub const VZ0: u32 = 21;
    /// Largest thrust \[N\] (calculated).
    pub const T_MAX: u32 = 30;
}

const TABLE: [Variable; 25] = fmu_vehicle::with_vehicle([
    Variable::time(0),
    Variable::new("thrust_cmd", vr::THRUST_CMD, VarType::Float64, C::Input, V::Continuous)
        .unit("N")
        .description("Commanded total thrust, held over each step and saturated to the rotors' range"),
    Variable::output("z", vr::Z, "m", "Altitude above ground (up positive)"),
    Variable::output("vz", vr::VZ, "m/s", "Vertical velocity"),
    Variable::output(
        "az",
        vr::AZ,
        "m/s2",
        "Vertical acceleration (0 while resting on the ground); in the step that touched down, plus \
         touchdown_speed / step size, the impact as a sampled accelerometer registers it",
    ),
    Variable::output("thrust", vr::THRUST, "N", "Actual total thrust"),
    Variable::output("omega", vr::OMEGA, "rad/s", "Rotor speed"),
    Variable::output("power", vr::POWER, "W", "Rotor power (shaft power / eta)"),
    Variable::output("energy", vr::ENERGY, "J", "Energy drawn by the rotors since the start"),
    Variable::new("on_ground", vr::ON_GROUND, VarType::Boolean, C::Output, V::Discrete)
        .description("Resting on the ground"),
    Variable::new(
        "touchdown_speed",
        vr::TOUCHDOWN_SPEED,
        VarType::Float64,
        C::Output,
        V::Discrete,
    )
    .unit("m/s")
    .description("Speed at the last touchdown (0 before any)"),
    Variable::new("z0", vr::Z0, VarType::Float64, C::Parameter, V::Fixed)
        .unit("m")
        .min(0.0)
        .max(10_000.0)
        .description("Initial altitude"),
    Variable::new("vz0", vr::VZ0, VarType::Float64, C::Parameter, V::Fixed)
        .unit("m/s")
        .min(-100.0)
        .max(100.0)
        .description("Initial vertical velocity"),
    Variable::new("T_max", vr::T_MAX, VarType::Float64, C::CalculatedParameter, V::Fixed)
        .initial(Initial::Calculated)
        .unit("N")
        .description("Largest total thrust n K_a omega_max^2"),
]);

/// The FMU's model: the parameters, the input, the plant and its outputs (computed once per
/// step, read by every get).
#[derive(Debug, Clone)]
pub struct QuadrotorPlant {
    vehicle: Vehicle,
    z0: f64,
    vz0: f64,
    thrust_cmd: f64,
    plant: Plant,
    out: PlantOutput,
}

impl Default for QuadrotorPlant {
    fn default() -> Self {
        let vehicle = Vehicle::rolling_spider();
        let (z0, vz0) = (2.0, 0.0);
        let plant = Plant::new(vehicle, z0, vz0).expect("the Rolling Spider at 2 m is a valid plant");
        QuadrotorPlant {
            vehicle,
            z0,
            vz0,
            thrust_cmd: vehicle.hover_thrust(),
            out: plant.output(),
            plant,
        }
    }
}

impl Model for QuadrotorPlant {
    const INFO: ModelInfo = ModelInfo {
        model_name: "QuadrotorPlant",
        model_identifier: "QuadrotorPlant",
        description: "Vertical dynamics of a quadrotor (Parrot Rolling Spider defaults): thrust in, altitude out, \
                      with rotor limits, ground contact and rotor energy",
        generation_tool: concat!("fmu-plant ", env!("CARGO_PKG_VERSION"), " (fmi-slave)"),
        default_experiment: DefaultExperiment {
            start_time: 0.0,
            stop_time: 5.0,
            step_size: 0.005,
        },
    };
    const VARIABLES: &'static [Variable] = &TABLE;

    #[inline]
    fn get(&self, vr: u32) -> Value {
        let out = &self.out;
        let x = match vr {
            vr::THRUST_CMD => self.thrust_cmd,
            vr::Z => out.z,
            vr::VZ => out.vz,
            vr::AZ => out.az,
            vr::THRUST => out.thrust,
            vr::OMEGA => out.omega,
            vr::POWER => out.power,
            vr::ENERGY => out.energy,
            vr::ON_GROUND => return Value::Boolean(out.on_ground),
            vr::TOUCHDOWN_SPEED => out.touchdown_speed,
            vr::Z0 => self.z0,
            vr::VZ0 => self.vz0,
            vr::T_MAX => self.vehicle.thrust_max(),
            other => return fmu_vehicle::get(&self.vehicle, other).unwrap_or(Value::Float64(f64::NAN)),
        };
        Value::Float64(x)
    }

    #[inline]
    fn set(&mut self, vr: u32, value: Value) {
        let Value::Float64(x) = value else {
            fmu_vehicle::set(&mut self.vehicle, vr, value);
            return;
        };
        match vr {
            vr::THRUST_CMD => self.thrust_cmd = x,
            vr::Z0 => self.z0 = x,
            vr::VZ0 => self.vz0 = x,
            other => {
                fmu_vehicle::set(&mut self.vehicle, other, value);
            }
        }
    }

    fn exit_initialization(&mut self, _start_time: f64) -> Result<(), String> {
        self.plant = Plant::new(self.vehicle, self.z0, self.vz0).map_err(|e| e.to_string())?;
        self.out = self.plant.output();
        Ok(())
    }

    /// Steps the plant; a step whose outputs would not be finite (any finite `h` is legal, a
    /// huge one overflows) fails and leaves the model as it was (`landing::Plant::step`), so
    /// that no infinity is ever read or saved.
    #[inline]
    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), String> {
        self.plant.advance(self.thrust_cmd, h).map_err(|e| e.to_string())?;
        self.out = self.plant.output();
        Ok(())
    }

    fn save(&self, w: &mut StateWriter) {
        fmu_vehicle::save(&self.vehicle, w);
        let s = self.plant.state();
        for x in [
            self.z0,
            self.vz0,
            self.thrust_cmd,
            s.t,
            s.z,
            s.vz,
            s.omega,
            s.energy,
            s.touchdown_speed,
            s.impact,
        ] {
            w.f64(x);
        }
        w.bool(s.on_ground);
        w.bool(s.touchdown_time.is_some());
        w.f64(s.touchdown_time.unwrap_or(0.0));
    }

    fn load(r: &mut StateReader<'_>) -> Result<Self, StateError> {
        let vehicle = fmu_vehicle::load(r)?;
        let [z0, vz0, thrust_cmd, t, z, vz, omega, energy, touchdown_speed, impact] = [(); 10].map(|()| r.f64());
        let state = PlantState {
            t: t?,
            z: z?,
            vz: vz?,
            omega: omega?,
            energy: energy?,
            touchdown_speed: touchdown_speed?,
            impact: impact?,
            on_ground: r.bool()?,
            touchdown_time: {
                let some = r.bool()?;
                let t = r.f64()?;
                some.then_some(t)
            },
        };
        let plant = Plant::from_state(vehicle, state).map_err(|e| StateError(e.to_string()))?;
        Ok(QuadrotorPlant {
            vehicle,
            z0: z0?,
            vz0: vz0?,
            thrust_cmd: thrust_cmd?,
            out: plant.output(),
            plant,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by the C-API fuzzer: a legal but huge step (any finite h > 0 is legal) made the
    /// altitude and the energy infinite, and the model kept them, so that they were read and
    /// its saved state no longer loaded.
    #[test]
    fn a_step_that_overflows_fails_and_keeps_the_state() {
        let mut m = QuadrotorPlant::default();
        m.set(vr::THRUST_CMD, Value::Float64(f64::MAX));
        m.exit_initialization(0.0).unwrap();
        let before = m.clone();
        let err = m.do_step(0.0, 1e300).unwrap_err();
        assert!(err.contains("overflows"), "{err}");
        for v in QuadrotorPlant::VARIABLES
            .iter()
            .filter(|v| v.causality != C::Independent)
        {
            assert_eq!(m.get(v.vr), before.get(v.vr), "{}", v.name);
        }
        m.do_step(0.0, 0.005).unwrap();
        assert!(m.get(vr::Z) != before.get(vr::Z));
    }
}
