//! LandingReference: the altitude reference of one landing profile (Sections 5-7, corrected as
//! in NOTES.md) with its velocity, acceleration and feedforward thrust, behind the FMI layer.
//! The outputs after a step ending at time t are the profile sampled at t.
//!
//! `guidance = open_loop` (the default) is the profile planned once for the vehicle parameters,
//! the paper's reference; the inputs are not read. `guidance = replan` is
//! [`landing::guidance`]: every step replans the profile from the inputs held over it (the
//! estimate `z_est`, `vz_est` and the accelerometer `az_meas` of AltitudeSensing, the
//! `thrust_cmd` of AltitudeController) for the vehicle it learns in flight; the vehicle
//! parameters are then its prior (the nominal vehicle, not one lowered by the thrust margin:
//! `thrust_max` is what the altitude loop may command).
//!
//! `land_speed` > 0 makes it a landing to the ground ([`landing::profiles::FinalDescent`]): the
//! profile ends at its flare height `h_end` and the reference then descends at `land_speed`
//! to the ground and below it, until AltitudeController's land detector cuts the motors.
//! `land_speed = 0` (the default) holds `h_end`, the paper's hover.

use fmi_slave::{
    Causality as C, DefaultExperiment, EnumItem, EnumerationType, Initial, Model, ModelInfo, StateError, StateReader,
    StateWriter, Value, VarType, Variability as V, Variable,
};
use landing::guidance::{default_reserve, Guidance, GuidanceConfig, GuidanceInputs, Outcome};
use landing::profiles::{FinalDescent, MAX_LAND_SPEED};
use landing::{build, Descent, Profile, ProfileKind, ProfileOptions, Sample, Vehicle};
use std::sync::Arc;

/// The `guidance` enumeration (values 1, 2).
pub static GUIDANCE: EnumerationType = EnumerationType {
    name: "LandingGuidance",
    description: "What the reference flies",
    items: &[
        EnumItem {
            name: "open_loop",
            description: "The profile planned once for the vehicle parameters (the paper's reference)",
        },
        EnumItem {
            name: "replan",
            description:
                "Replanned every step from the estimate for the vehicle learned in flight, keeping thrust_reserve",
        },
    ],
};

/// The share of the vehicle's T_max the altitude loop may command when `thrust_max` is 0 (the
/// Parrot support package's totalThrustMaxRelative).
pub const DEFAULT_THRUST_SHARE: f64 = 0.92;

/// The `profile` enumeration, in the order of [`ProfileKind::ALL`] (values 1..=5).
pub static PROFILE: EnumerationType = EnumerationType {
    name: "LandingProfile",
    description: "Which optimal landing profile",
    items: &[
        EnumItem {
            name: "minimum_time",
            description: "Bang-bang: free fall, then full thrust (Section 5, eqs 34-37)",
        },
        EnumItem {
            name: "minimum_energy",
            description: "False-zero profile, soft touchdown (Section 6, corrected)",
        },
        EnumItem {
            name: "velocity_penalized",
            description: "Finite-horizon velocity-penalized optimum (Section 7, corrected)",
        },
        EnumItem {
            name: "velocity_penalized_paper",
            description: "Eq 58 as printed (Table 1's row; not an optimum)",
        },
        EnumItem {
            name: "energy_optimal",
            description: "Minimum rotor energy (power c omega^3), Pontryagin's clipped rotor-speed ramp",
        },
    ],
};

/// Value references.
pub mod vr {
    /// Altitude reference \[m\].
    pub const Z_REF: u32 = 1;
    /// Velocity reference [m/s].
    pub const VZ_REF: u32 = 2;
    /// Acceleration reference [m/s2].
    pub const AZ_REF: u32 = 3;
    /// Feedforward thrust m (az + g) \[N\].
    pub const THRUST_FF: u32 = 4;
    /// The descent is over.
    pub const LANDED: u32 = 5;
    /// Estimated altitude \[m\] (input, replan).
    pub const Z_EST: u32 = 6;
    /// Estimated vertical velocity [m/s] (input, replan).
    pub const VZ_EST: u32 = 7;
    /// Measured vertical acceleration [m/s2] (input, replan).
    pub const AZ_MEAS: u32 = 8;
    /// The applied thrust command \[N\] (input, replan).
    pub const THRUST_CMD: u32 = 9;
    /// The learned hover thrust \[N\].
    pub const HOVER_THRUST: u32 = 10;
    /// The learned thrust ceiling \[N\].
    pub const THRUST_CEILING: u32 = 11;
    /// No landing is possible with the estimated thrust (replan).
    pub const INFEASIBLE: u32 = 12;
    /// The profile (enumeration).
    pub const PROFILE: u32 = 20;
    /// Start altitude \[m\].
    pub const H_START: u32 = 21;
    /// End altitude \[m\].
    pub const H_END: u32 = 22;
    /// Start of the descent \[s\].
    pub const T_START: u32 = 23;
    /// Weight beta (0: the profile's default).
    pub const BETA: u32 = 24;
    /// Landing duration \[s\] (0: the profile's optimum).
    pub const T_LAND: u32 = 25;
    /// Largest touchdown speed [m/s] (energy_optimal only; 0: at rest).
    pub const V_TOUCHDOWN: u32 = 26;
    /// Open loop or replan (enumeration).
    pub const GUIDANCE: u32 = 27;
    /// Share of the estimated thrust a replanned profile uses (0: the profile's default).
    pub const THRUST_RESERVE: u32 = 28;
    /// The most the altitude loop may command \[N\] (0: 92 % of T_max).
    pub const THRUST_MAX: u32 = 29;
    /// The estimate's delay \[periods\].
    pub const DELAY: u32 = 32;
    /// Accelerometer noise per sample [m/s2].
    pub const ACCEL_NOISE: u32 = 33;
    /// The slowest motor lag the ceiling learner allows for \[s\].
    pub const TAU_MAX: u32 = 34;
    /// The final descent's speed [m/s] (0: hold h_end).
    pub const LAND_SPEED: u32 = 35;
    /// Descent duration \[s\] (calculated).
    pub const DURATION: u32 = 30;
    /// The beta in use (calculated).
    pub const BETA_USED: u32 = 31;
}

const TABLE: [Variable; 40] = fmu_vehicle::with_vehicle([
    Variable::time(0),
    Variable::output("z_ref", vr::Z_REF, "m", "Altitude reference"),
    Variable::output("vz_ref", vr::VZ_REF, "m/s", "Vertical velocity reference"),
    Variable::output("az_ref", vr::AZ_REF, "m/s2", "Vertical acceleration reference"),
    Variable::output("thrust_ff", vr::THRUST_FF, "N", "Feedforward thrust m (az_ref + g)"),
    Variable::new("landed", vr::LANDED, VarType::Boolean, C::Output, V::Discrete)
        .description("The descent is over (z_ref held at h_end, or descending at land_speed from it)"),
    Variable::input(
        "z_est",
        vr::Z_EST,
        "m",
        "Estimated altitude (AltitudeSensing's z_est; replan)",
    ),
    Variable::input(
        "vz_est",
        vr::VZ_EST,
        "m/s",
        "Estimated vertical velocity (AltitudeSensing's vz_est; replan)",
    ),
    Variable::input(
        "az_meas",
        vr::AZ_MEAS,
        "m/s2",
        "Measured vertical acceleration, delayed like the estimate (AltitudeSensing's az_imu; replan)",
    ),
    Variable::input(
        "thrust_cmd",
        vr::THRUST_CMD,
        "N",
        "The thrust command applied now (AltitudeController's thrust_cmd; replan)",
    ),
    Variable::discrete_output(
        "hover_thrust",
        vr::HOVER_THRUST,
        "N",
        "The hover thrust learned in flight (replan; open_loop: m g)",
    ),
    Variable::discrete_output(
        "thrust_ceiling",
        vr::THRUST_CEILING,
        "N",
        "The thrust ceiling learned in flight (replan; open_loop: thrust_max)",
    ),
    Variable::new("infeasible", vr::INFEASIBLE, VarType::Boolean, C::Output, V::Discrete)
        .description("No landing is possible with the estimated thrust: braking at thrust_max (replan)"),
    Variable::new(
        "profile",
        vr::PROFILE,
        VarType::Enumeration(&PROFILE),
        C::Parameter,
        V::Fixed,
    )
    .description("Which landing profile"),
    Variable::parameter(
        "h_start",
        vr::H_START,
        "m",
        0.0,
        10_000.0,
        "Altitude before the descent",
    ),
    Variable::parameter(
        "h_end",
        vr::H_END,
        "m",
        0.0,
        10_000.0,
        "Altitude after the descent (0: landing on the ground)",
    ),
    Variable::parameter(
        "t_start",
        vr::T_START,
        "s",
        0.0,
        1e6,
        "Start of the descent; h_start is held before it",
    ),
    Variable::parameter(
        "beta",
        vr::BETA,
        "1",
        0.0,
        1.0,
        "Weight of the energy term (0: the profile's default)",
    ),
    Variable::parameter(
        "t_land",
        vr::T_LAND,
        "s",
        0.0,
        86_400.0,
        "Landing duration, velocity_penalized and energy_optimal (0: the optimum)",
    ),
    Variable::parameter(
        "v_touchdown",
        vr::V_TOUCHDOWN,
        "m/s",
        0.0,
        100.0,
        "Largest touchdown speed, energy_optimal only (0: touch down at rest)",
    ),
    Variable::parameter(
        "land_speed",
        vr::LAND_SPEED,
        "m/s",
        0.0,
        MAX_LAND_SPEED,
        "After the descent, descend at this speed from h_end to the ground and below until the motors are cut \
         (a landing; 0: hold h_end, the paper's hover)",
    ),
    Variable::new(
        "guidance",
        vr::GUIDANCE,
        VarType::Enumeration(&GUIDANCE),
        C::Parameter,
        V::Fixed,
    )
    .description("What the reference flies"),
    Variable::parameter(
        "thrust_reserve",
        vr::THRUST_RESERVE,
        "1",
        0.0,
        1.0,
        "Share of the estimated thrust a replanned profile uses, the rest is the feedback's (0: the profile's default)",
    ),
    Variable::parameter(
        "thrust_max",
        vr::THRUST_MAX,
        "N",
        0.0,
        1e6,
        "The most the altitude loop may command (replan; 0: 92 % of T_max, totalThrustMaxRelative)",
    ),
    Variable::new("delay", vr::DELAY, VarType::Int32, C::Parameter, V::Fixed)
        .min(0.0)
        .max(1000.0)
        .description("Periods the estimate and the accelerometer lag the plant (AltitudeSensing's delay; replan)"),
    Variable::parameter(
        "accel_noise",
        vr::ACCEL_NOISE,
        "m/s2",
        1e-3,
        100.0,
        "Accelerometer noise per sample, the hover-thrust filter's R = accel_noise^2 (replan)",
    ),
    Variable::parameter(
        "tau_max",
        vr::TAU_MAX,
        "s",
        0.0,
        1.0,
        "The slowest motor lag the thrust-ceiling learner allows for (replan)",
    ),
    Variable::new(
        "duration",
        vr::DURATION,
        VarType::Float64,
        C::CalculatedParameter,
        V::Fixed,
    )
    .initial(Initial::Calculated)
    .unit("s")
    .description("Duration of the descent"),
    Variable::new(
        "beta_used",
        vr::BETA_USED,
        VarType::Float64,
        C::CalculatedParameter,
        V::Fixed,
    )
    .initial(Initial::Calculated)
    .description("The beta in use (0 for minimum_time)"),
]);

/// The parameters that define a profile and its guidance.
#[derive(Debug, Clone, PartialEq)]
struct Params {
    vehicle: Vehicle,
    /// Enumeration value 1..=5.
    profile: i32,
    h_start: f64,
    h_end: f64,
    t_start: f64,
    beta: f64,
    t_land: f64,
    v_touchdown: f64,
    /// Enumeration value 1 (open loop), 2 (replan).
    guidance: i32,
    thrust_reserve: f64,
    thrust_max: f64,
    delay: i32,
    accel_noise: f64,
    tau_max: f64,
    land_speed: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            vehicle: Vehicle::rolling_spider(),
            profile: 1,
            h_start: 2.0,
            h_end: 0.0,
            t_start: 0.0,
            beta: 0.0,
            t_land: 0.0,
            v_touchdown: 0.0,
            guidance: 1,
            thrust_reserve: 0.0,
            thrust_max: 0.0,
            delay: 1,
            accel_noise: 0.273,
            tau_max: 0.03,
            land_speed: 0.0,
        }
    }
}

impl Params {
    fn kind(&self) -> Result<ProfileKind, String> {
        usize::try_from(self.profile - 1)
            .ok()
            .and_then(|i| ProfileKind::ALL.get(i).copied())
            .ok_or_else(|| {
                format!(
                    "profile = {} is not one of 1..={}",
                    self.profile,
                    ProfileKind::ALL.len()
                )
            })
    }

    fn options(&self) -> ProfileOptions {
        ProfileOptions {
            beta: (self.beta > 0.0).then_some(self.beta),
            t_land: (self.t_land > 0.0).then_some(self.t_land),
            // 0 is every profile's default; anything else (NaN too) is checked by `build`.
            v_touchdown: (self.v_touchdown != 0.0).then_some(self.v_touchdown),
        }
    }

    /// The profile the parameters define, or why there is none.
    fn build(&self) -> Result<Arc<dyn Profile>, String> {
        let kind = self.kind()?;
        let descent = Descent::new(self.h_start, self.h_end, self.t_start).map_err(|e| e.to_string())?;
        build(kind, &self.vehicle, descent, self.options())
            .map(Arc::from)
            .map_err(|e| format!("{kind}: {e}"))
    }

    /// The guidance the parameters define (replan), or why there is none; None for open loop.
    fn guidance(&self, sample_time: f64) -> Result<Option<GuidanceConfig>, String> {
        if self.guidance != 2 {
            return Ok(None);
        }
        let kind = self.kind()?;
        let descent = Descent::new(self.h_start, self.h_end, self.t_start).map_err(|e| e.to_string())?;
        let thrust_max = if self.thrust_max > 0.0 {
            self.thrust_max
        } else {
            DEFAULT_THRUST_SHARE * self.vehicle.thrust_max()
        };
        let mut c = GuidanceConfig::new(
            kind,
            descent,
            self.options(),
            self.vehicle,
            thrust_max,
            self.accel_noise,
        );
        c.thrust_reserve = if self.thrust_reserve > 0.0 {
            self.thrust_reserve
        } else {
            default_reserve(kind)
        };
        c.sample_time = sample_time;
        c.delay = usize::try_from(self.delay).map_err(|_| format!("delay = {} must be >= 0", self.delay))?;
        c.ceiling.tau_max = self.tau_max;
        c.validate().map_err(|e| format!("guidance: {e}"))?;
        Ok(Some(c))
    }
}

/// The inputs of the replanning guidance, with their start values (hovering at the default
/// h_start with the Rolling Spider's hover thrust).
fn default_inputs() -> GuidanceInputs {
    GuidanceInputs {
        z_est: 2.0,
        vz_est: 0.0,
        az_meas: 0.0,
        thrust_cmd: Vehicle::rolling_spider().hover_thrust(),
    }
}

/// The FMU's model: the parameters, the profile they define, the guidance (replan), the time
/// of the last step's end and the reference there (computed once per step, read by every get).
#[derive(Debug, Clone)]
pub struct LandingReference {
    params: Params,
    inputs: GuidanceInputs,
    profile: Arc<dyn Profile>,
    guidance: Option<Guidance>,
    final_descent: FinalDescent,
    t: f64,
    now: Sample,
    /// What the guidance reported in the last step, for the host's log.
    messages: Vec<String>,
}

impl LandingReference {
    fn new(params: Params, profile: Arc<dyn Profile>, t: f64) -> Self {
        let now = profile.sample(t);
        LandingReference {
            params,
            inputs: default_inputs(),
            profile,
            guidance: None,
            final_descent: FinalDescent::new(0.0, 0.0).expect("0 is a valid land speed"),
            t,
            now,
            messages: Vec::new(),
        }
    }

    fn move_to(&mut self, t: f64) {
        self.t = t;
        let (s, anchor, hover) = match &self.guidance {
            Some(g) => {
                let o = g.output();
                (o.sample, Some(self.inputs.z_est), o.hover_thrust)
            }
            None => (self.profile.sample(t), None, self.params.vehicle.hover_thrust()),
        };
        self.now = self.final_descent.apply(t, s, anchor, hover);
    }

    /// The sample time the guidance assumes: the default experiment's step (the loop's period).
    const SAMPLE_TIME: f64 = 0.005;
}

impl Default for LandingReference {
    fn default() -> Self {
        let params = Params::default();
        let profile = params.build().expect("the default parameters define a profile");
        LandingReference::new(params, profile, 0.0)
    }
}

impl Model for LandingReference {
    const INFO: ModelInfo = ModelInfo {
        model_name: "LandingReference",
        model_identifier: "LandingReference",
        description: "Optimal landing altitude profiles for a quadrotor (minimum time, minimum energy, \
                      velocity penalized, energy optimal; Parrot Rolling Spider defaults), open loop or \
                      replanned every step from the estimate",
        generation_tool: concat!("fmu-reference ", env!("CARGO_PKG_VERSION"), " (fmi-slave)"),
        default_experiment: DefaultExperiment {
            start_time: 0.0,
            stop_time: 5.0,
            step_size: LandingReference::SAMPLE_TIME,
        },
    };
    const VARIABLES: &'static [Variable] = &TABLE;

    #[inline]
    fn get(&self, vr: u32) -> Value {
        let s = &self.now;
        let p = &self.params;
        let out = self.guidance.as_ref().map(Guidance::output);
        let x = match vr {
            vr::Z_REF => s.z,
            vr::VZ_REF => s.vz,
            vr::AZ_REF => s.az,
            vr::THRUST_FF => s.thrust_ff,
            vr::LANDED => return Value::Boolean(s.landed),
            vr::Z_EST => self.inputs.z_est,
            vr::VZ_EST => self.inputs.vz_est,
            vr::AZ_MEAS => self.inputs.az_meas,
            vr::THRUST_CMD => self.inputs.thrust_cmd,
            vr::HOVER_THRUST => out.map_or(p.vehicle.hover_thrust(), |o| o.hover_thrust),
            vr::THRUST_CEILING => out.map_or(p.vehicle.thrust_max(), |o| o.thrust_ceiling),
            vr::INFEASIBLE => return Value::Boolean(out.is_some_and(|o| o.outcome == Some(Outcome::Infeasible))),
            vr::PROFILE => return Value::Enumeration(p.profile),
            vr::GUIDANCE => return Value::Enumeration(p.guidance),
            vr::H_START => p.h_start,
            vr::H_END => p.h_end,
            vr::T_START => p.t_start,
            vr::BETA => p.beta,
            vr::T_LAND => p.t_land,
            vr::V_TOUCHDOWN => p.v_touchdown,
            vr::THRUST_RESERVE => p.thrust_reserve,
            vr::THRUST_MAX => p.thrust_max,
            vr::DELAY => return Value::Int32(p.delay),
            vr::ACCEL_NOISE => p.accel_noise,
            vr::TAU_MAX => p.tau_max,
            vr::LAND_SPEED => p.land_speed,
            vr::DURATION => match &self.guidance {
                Some(g) => g.planned_duration(),
                None => self.profile.duration(),
            },
            vr::BETA_USED => self.profile.beta().unwrap_or(0.0),
            other => return fmu_vehicle::get(&p.vehicle, other).unwrap_or(Value::Float64(f64::NAN)),
        };
        Value::Float64(x)
    }

    #[inline]
    fn set(&mut self, vr: u32, value: Value) {
        let p = &mut self.params;
        let i = &mut self.inputs;
        match (vr, value) {
            (vr::Z_EST, Value::Float64(x)) => i.z_est = x,
            (vr::VZ_EST, Value::Float64(x)) => i.vz_est = x,
            (vr::AZ_MEAS, Value::Float64(x)) => i.az_meas = x,
            (vr::THRUST_CMD, Value::Float64(x)) => i.thrust_cmd = x,
            (vr::PROFILE, Value::Enumeration(i)) => p.profile = i,
            (vr::GUIDANCE, Value::Enumeration(i)) => p.guidance = i,
            (vr::H_START, Value::Float64(x)) => p.h_start = x,
            (vr::H_END, Value::Float64(x)) => p.h_end = x,
            (vr::T_START, Value::Float64(x)) => p.t_start = x,
            (vr::BETA, Value::Float64(x)) => p.beta = x,
            (vr::T_LAND, Value::Float64(x)) => p.t_land = x,
            (vr::V_TOUCHDOWN, Value::Float64(x)) => p.v_touchdown = x,
            (vr::THRUST_RESERVE, Value::Float64(x)) => p.thrust_reserve = x,
            (vr::THRUST_MAX, Value::Float64(x)) => p.thrust_max = x,
            (vr::DELAY, Value::Int32(n)) => p.delay = n,
            (vr::ACCEL_NOISE, Value::Float64(x)) => p.accel_noise = x,
            (vr::TAU_MAX, Value::Float64(x)) => p.tau_max = x,
            (vr::LAND_SPEED, Value::Float64(x)) => p.land_speed = x,
            (other, value) => {
                fmu_vehicle::set(&mut p.vehicle, other, value);
            }
        }
    }

    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String> {
        self.profile = self.params.build()?;
        self.guidance = match self.params.guidance(Self::SAMPLE_TIME)? {
            Some(c) => Some(Guidance::new(c).map_err(|e| format!("guidance: {e}"))?),
            None => None,
        };
        self.final_descent = FinalDescent::new(self.params.land_speed, self.params.h_end).map_err(|e| e.to_string())?;
        self.move_to(start_time);
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        if let Some(g) = self.guidance.as_mut() {
            g.step(t, h, &self.inputs).map_err(|e| format!("guidance: {e}"))?;
            self.messages.extend(g.take_notices().iter().map(ToString::to_string));
        }
        self.move_to(t + h);
        Ok(())
    }

    fn take_message(&mut self) -> Option<String> {
        self.messages.pop()
    }

    fn save(&self, w: &mut StateWriter) {
        let p = &self.params;
        fmu_vehicle::save(&p.vehicle, w);
        w.i32(p.profile);
        for x in [p.h_start, p.h_end, p.t_start, p.beta, p.t_land, p.v_touchdown, self.t] {
            w.f64(x);
        }
        w.i32(p.guidance);
        w.i32(p.delay);
        for x in [p.thrust_reserve, p.thrust_max, p.accel_noise, p.tau_max, p.land_speed] {
            w.f64(x);
        }
        let since = self.final_descent.since();
        w.bool(since.is_some());
        let (t0, z0) = since.unwrap_or((0.0, 0.0));
        w.f64(t0);
        w.f64(z0);
        let i = &self.inputs;
        for x in [i.z_est, i.vz_est, i.az_meas, i.thrust_cmd] {
            w.f64(x);
        }
        let numbers = self.guidance.as_ref().map(Guidance::to_numbers).unwrap_or_default();
        w.u64(numbers.len() as u64);
        for x in numbers {
            // NaN where the guidance has no value (its plan's end outside the descent).
            w.f64(x);
        }
    }

    fn load(r: &mut StateReader<'_>) -> Result<Self, StateError> {
        let vehicle = fmu_vehicle::load(r)?;
        let profile = r.i32()?;
        let [h_start, h_end, t_start, beta, t_land, v_touchdown, t] = [(); 7].map(|()| r.f64());
        let guidance = r.i32()?;
        let delay = r.i32()?;
        let [thrust_reserve, thrust_max, accel_noise, tau_max, land_speed] = [(); 5].map(|()| r.f64());
        let descending = r.bool()?;
        let since = (r.f64()?, r.f64()?);
        let params = Params {
            vehicle,
            profile,
            h_start: h_start?,
            h_end: h_end?,
            t_start: t_start?,
            beta: beta?,
            t_land: t_land?,
            v_touchdown: v_touchdown?,
            guidance,
            thrust_reserve: thrust_reserve?,
            thrust_max: thrust_max?,
            delay,
            accel_noise: accel_noise?,
            tau_max: tau_max?,
            land_speed: land_speed?,
        };
        let [z_est, vz_est, az_meas, thrust_cmd] = [(); 4].map(|()| r.f64());
        let inputs = GuidanceInputs {
            z_est: z_est?,
            vz_est: vz_est?,
            az_meas: az_meas?,
            thrust_cmd: thrust_cmd?,
        };
        let n = r.u64()?;
        if n > r.remaining() as u64 / 8 {
            return Err(StateError(format!("a guidance state of {n} numbers does not fit")));
        }
        let numbers = (0..n).map(|_| r.f64_raw()).collect::<Result<Vec<_>, _>>()?;
        let profile = params.build().map_err(StateError)?;
        let mut model = LandingReference::new(params, profile, t?);
        model.inputs = inputs;
        model.final_descent =
            FinalDescent::resumed(model.params.land_speed, model.params.h_end, descending.then_some(since))
                .map_err(|e| StateError(e.to_string()))?;
        model.guidance = match (model.params.guidance(Self::SAMPLE_TIME).map_err(StateError)?, n) {
            (None, 0) => None,
            (Some(c), _) => Some(Guidance::from_numbers(c, &numbers).map_err(|e| StateError(e.to_string()))?),
            (None, _) => return Err(StateError("an open-loop reference with a guidance state".into())),
        };
        let t = model.t;
        model.move_to(t);
        Ok(model)
    }
}
