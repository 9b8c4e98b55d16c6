//! AltitudeController: the discrete altitude PID of eq 60 ([`landing::control::Pid`]) behind
//! the FMI layer, a **sampled controller with one period of computation delay**.
//!
//! One doStep `[t, t + h]` is one controller period (`h` must equal `sample_time`). It reads
//! the inputs held over the step (the reference and the measurement at `t`), runs the PID once,
//! and the command is the output at `t + h`: the command the plant holds over the next period.
//! So a fixed-step master that exchanges values only at communication points (fmpy, libcosim,
//! the tuner's own loop) gives every host the same loop, and that loop has the delay a real
//! flight computer has between reading its sensors and updating its motors. Until the first
//! step ends the output is the hover thrust `m g` (the drone hovers at the start).

use fmi_slave::{
    Causality as C, DefaultExperiment, EnumItem, EnumerationType, Model, ModelInfo, StateError, StateReader,
    StateWriter, Value, VarType, Variability as V, Variable,
};
use landing::control::{ControllerOptions, DerivativeOn, Feedforward, Gains, Pid, Reference};
use landing::Vehicle;

/// The `derivative` enumeration (values 1, 2).
pub static DERIVATIVE: EnumerationType = EnumerationType {
    name: "DerivativeOn",
    description: "What the derivative term differentiates",
    items: &[
        EnumItem {
            name: "error",
            description: "The error: de = vz_ref - vz (eq 60)",
        },
        EnumItem {
            name: "measurement",
            description: "The measurement: de = -vz (the Simulink model's - D_z vz)",
        },
    ],
};

/// The `feedforward` enumeration (values 1, 2).
pub static FEEDFORWARD: EnumerationType = EnumerationType {
    name: "FeedforwardThrust",
    description: "The thrust added to the PID's output",
    items: &[
        EnumItem {
            name: "hover",
            description: "Hover thrust m g (the Simulink model)",
        },
        EnumItem {
            name: "reference",
            description: "The reference's thrust_ff = m (az_ref + g)",
        },
    ],
};

/// Value references.
pub mod vr {
    /// Altitude reference \[m\] (input).
    pub const Z_REF: u32 = 1;
    /// Velocity reference [m/s] (input).
    pub const VZ_REF: u32 = 2;
    /// Feedforward thrust \[N\] (input).
    pub const THRUST_FF: u32 = 3;
    /// Measured altitude \[m\] (input).
    pub const Z: u32 = 4;
    /// Measured vertical velocity [m/s] (input).
    pub const VZ: u32 = 5;
    /// Thrust command \[N\] (output).
    pub const THRUST_CMD: u32 = 6;
    /// Proportional gain [N/m].
    pub const KP: u32 = 20;
    /// Integral gain [N/(m s)].
    pub const KI: u32 = 21;
    /// Derivative gain [N s/m].
    pub const KD: u32 = 22;
    /// Derivative on error or measurement (enumeration).
    pub const DERIVATIVE: u32 = 23;
    /// Hover or reference feedforward (enumeration).
    pub const FEEDFORWARD: u32 = 24;
    /// Conditional integration while saturated.
    pub const ANTI_WINDUP: u32 = 25;
    /// Upper thrust limit \[N\].
    pub const THRUST_MAX: u32 = 26;
    /// Controller period \[s\].
    pub const SAMPLE_TIME: u32 = 27;
}

const fn gain(name: &'static str, vr: u32, unit: &'static str, description: &'static str) -> Variable {
    Variable::parameter(name, vr, unit, 0.0, 1e4, description)
}

const TABLE: [Variable; 17] = [
    Variable::time(0),
    Variable::input("z_ref", vr::Z_REF, "m", "Altitude reference (from LandingReference)"),
    Variable::input(
        "vz_ref",
        vr::VZ_REF,
        "m/s",
        "Vertical velocity reference (from LandingReference)",
    ),
    Variable::input(
        "thrust_ff",
        vr::THRUST_FF,
        "N",
        "Feedforward thrust m (az_ref + g) (from LandingReference; used with feedforward = reference)",
    ),
    Variable::input(
        "z",
        vr::Z,
        "m",
        "Measured altitude (z_est from AltitudeSensing, or z from QuadrotorPlant)",
    ),
    Variable::input(
        "vz",
        vr::VZ,
        "m/s",
        "Measured vertical velocity (vz_est from AltitudeSensing, or vz from QuadrotorPlant)",
    ),
    Variable::discrete_output(
        "thrust_cmd",
        vr::THRUST_CMD,
        "N",
        "Total thrust command in [0, thrust_max], computed from the inputs held over the last step \
         (m g until the first step ends)",
    ),
    gain("Kp", vr::KP, "N/m", "Proportional gain (eq 60)"),
    gain("Ki", vr::KI, "N/(m.s)", "Integral gain (eq 60; the paper's K_I = 0.01)"),
    gain("Kd", vr::KD, "N.s/m", "Derivative gain (eq 60)"),
    Variable::new(
        "derivative",
        vr::DERIVATIVE,
        VarType::Enumeration(&DERIVATIVE),
        C::Parameter,
        V::Fixed,
    )
    .description("What the derivative term differentiates"),
    Variable::new(
        "feedforward",
        vr::FEEDFORWARD,
        VarType::Enumeration(&FEEDFORWARD),
        C::Parameter,
        V::Fixed,
    )
    .description("The feedforward thrust"),
    Variable::new("anti_windup", vr::ANTI_WINDUP, VarType::Boolean, C::Parameter, V::Fixed)
        .description("Conditional integration: no integration while saturated further into the limit"),
    Variable::parameter(
        "thrust_max",
        vr::THRUST_MAX,
        "N",
        1e-9,
        1e4,
        "Upper thrust limit, > m g (Rolling Spider: T_max = n K_a omega_max^2; the lower limit is 0)",
    ),
    Variable::parameter(
        "sample_time",
        vr::SAMPLE_TIME,
        "s",
        1e-6,
        1.0,
        "Controller period; every step must be this long (Parrot: 0.005 s)",
    ),
    fmu_vehicle::VARIABLES[0],
    fmu_vehicle::VARIABLES[1],
];

/// The controller's settings: everything but the integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Settings {
    gains: Gains,
    options: ControllerOptions,
    /// Mass \[kg\] and gravity [m/s2]: the hover thrust m g.
    mass: f64,
    g: f64,
    thrust_max: f64,
    sample_time: f64,
}

impl Settings {
    fn pid(&self) -> Result<Pid, String> {
        Pid::new(
            self.gains,
            self.options,
            self.sample_time,
            self.mass * self.g,
            self.thrust_max,
        )
        .map_err(|e| e.to_string())
    }
}

/// The FMU's model: the settings, the inputs, the PID once initialised and its last command.
#[derive(Debug, Clone)]
pub struct AltitudeController {
    settings: Settings,
    /// z_ref \[m\], vz_ref [m/s], thrust_ff \[N\], z \[m\], vz [m/s].
    input: [f64; 5],
    pid: Pid,
    thrust_cmd: f64,
}

impl Default for AltitudeController {
    fn default() -> Self {
        let v = Vehicle::rolling_spider();
        let settings = Settings {
            gains: Gains::pd(0.8, 0.3),
            options: ControllerOptions::default(),
            mass: v.mass,
            g: v.g,
            thrust_max: v.thrust_max(),
            sample_time: 0.005,
        };
        let hover = v.hover_thrust();
        AltitudeController {
            input: [2.0, 0.0, hover, 2.0, 0.0],
            pid: settings.pid().expect("the Simulink defaults make a valid controller"),
            thrust_cmd: hover,
            settings,
        }
    }
}

fn enum_value(n: i32) -> Value {
    Value::Enumeration(n)
}

impl Model for AltitudeController {
    const INFO: ModelInfo = ModelInfo {
        model_name: "AltitudeController",
        model_identifier: "AltitudeController",
        description: "Altitude PID of eq 60 for a Parrot Rolling Spider (Simulink defaults P_z = 0.8, D_z = 0.3): \
                      reference and measurement in, thrust command out one controller period later",
        generation_tool: concat!("fmu-controller ", env!("CARGO_PKG_VERSION"), " (fmi-slave)"),
        default_experiment: DefaultExperiment {
            start_time: 0.0,
            stop_time: 5.0,
            step_size: 0.005,
        },
    };
    const VARIABLES: &'static [Variable] = &TABLE;

    #[inline]
    fn get(&self, vr: u32) -> Value {
        let s = &self.settings;
        let x = match vr {
            vr::Z_REF..=vr::VZ => self.input[(vr - vr::Z_REF) as usize],
            vr::THRUST_CMD => self.thrust_cmd,
            vr::KP => s.gains.kp,
            vr::KI => s.gains.ki,
            vr::KD => s.gains.kd,
            vr::DERIVATIVE => {
                return enum_value(match s.options.derivative {
                    DerivativeOn::Error => 1,
                    DerivativeOn::Measurement => 2,
                })
            }
            vr::FEEDFORWARD => {
                return enum_value(match s.options.feedforward {
                    Feedforward::Hover => 1,
                    Feedforward::Reference => 2,
                })
            }
            vr::ANTI_WINDUP => return Value::Boolean(s.options.anti_windup),
            vr::THRUST_MAX => s.thrust_max,
            vr::SAMPLE_TIME => s.sample_time,
            fmu_vehicle::vr::M => s.mass,
            fmu_vehicle::vr::G => s.g,
            _ => f64::NAN,
        };
        Value::Float64(x)
    }

    #[inline]
    fn set(&mut self, vr: u32, value: Value) {
        let s = &mut self.settings;
        match (vr, value) {
            (vr::Z_REF..=vr::VZ, Value::Float64(x)) => self.input[(vr - vr::Z_REF) as usize] = x,
            (vr::KP, Value::Float64(x)) => s.gains.kp = x,
            (vr::KI, Value::Float64(x)) => s.gains.ki = x,
            (vr::KD, Value::Float64(x)) => s.gains.kd = x,
            // The layer has checked the enumeration's range (1..=2).
            (vr::DERIVATIVE, Value::Enumeration(n)) => {
                s.options.derivative = if n == 2 {
                    DerivativeOn::Measurement
                } else {
                    DerivativeOn::Error
                }
            }
            (vr::FEEDFORWARD, Value::Enumeration(n)) => {
                s.options.feedforward = if n == 2 {
                    Feedforward::Reference
                } else {
                    Feedforward::Hover
                }
            }
            (vr::ANTI_WINDUP, Value::Boolean(b)) => s.options.anti_windup = b,
            (vr::THRUST_MAX, Value::Float64(x)) => s.thrust_max = x,
            (vr::SAMPLE_TIME, Value::Float64(x)) => s.sample_time = x,
            (fmu_vehicle::vr::M, Value::Float64(x)) => s.mass = x,
            (fmu_vehicle::vr::G, Value::Float64(x)) => s.g = x,
            _ => {}
        }
    }

    fn exit_initialization(&mut self, _start_time: f64) -> Result<(), String> {
        self.pid = self.settings.pid()?;
        self.thrust_cmd = self.settings.mass * self.settings.g;
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), String> {
        let ts = self.settings.sample_time;
        if (h - ts).abs() > 1e-9 * ts {
            return Err(format!(
                "step size h = {h} s differs from sample_time = {ts} s: the controller runs once per step"
            ));
        }
        let [z_ref, vz_ref, thrust_ff, z, vz] = self.input;
        let u = self.pid.update(
            &Reference {
                z: z_ref,
                vz: vz_ref,
                thrust_ff,
            },
            z,
            vz,
        );
        if !u.is_finite() {
            return Err(format!(
                "the thrust command is not finite ({u}) for z_ref = {z_ref}, vz_ref = {vz_ref}, \
                 thrust_ff = {thrust_ff}, z = {z}, vz = {vz}"
            ));
        }
        self.thrust_cmd = u;
        Ok(())
    }

    fn save(&self, w: &mut StateWriter) {
        let s = &self.settings;
        for x in [s.gains.kp, s.gains.ki, s.gains.kd] {
            w.f64(x);
        }
        w.bool(s.options.derivative == DerivativeOn::Measurement);
        w.bool(s.options.feedforward == Feedforward::Reference);
        w.bool(s.options.anti_windup);
        for x in [s.mass, s.g, s.thrust_max, s.sample_time] {
            w.f64(x);
        }
        for x in self.input {
            w.f64(x);
        }
        w.f64(self.pid.integral());
        w.f64(self.thrust_cmd);
    }

    fn load(r: &mut StateReader<'_>) -> Result<Self, StateError> {
        let [kp, ki, kd] = [(); 3].map(|()| r.f64());
        let gains = Gains {
            kp: kp?,
            ki: ki?,
            kd: kd?,
        };
        let options = ControllerOptions {
            derivative: if r.bool()? {
                DerivativeOn::Measurement
            } else {
                DerivativeOn::Error
            },
            feedforward: if r.bool()? {
                Feedforward::Reference
            } else {
                Feedforward::Hover
            },
            anti_windup: r.bool()?,
        };
        let [mass, g, thrust_max, sample_time] = [(); 4].map(|()| r.f64());
        let settings = Settings {
            gains,
            options,
            mass: mass?,
            g: g?,
            thrust_max: thrust_max?,
            sample_time: sample_time?,
        };
        let [z_ref, vz_ref, thrust_ff, z, vz] = [(); 5].map(|()| r.f64());
        let input = [z_ref?, vz_ref?, thrust_ff?, z?, vz?];
        let mut pid = settings.pid().map_err(StateError)?;
        pid.restore(r.f64()?).map_err(|e| StateError(e.to_string()))?;
        let thrust_cmd = r.f64()?;
        if !(0.0..=settings.thrust_max).contains(&thrust_cmd) {
            return Err(StateError(format!(
                "thrust_cmd {thrust_cmd} N is outside [0, {}] N",
                settings.thrust_max
            )));
        }
        Ok(AltitudeController {
            settings,
            input,
            pid,
            thrust_cmd,
        })
    }
}
