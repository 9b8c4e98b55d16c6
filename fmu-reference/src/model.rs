//! LandingReference: the altitude reference of one landing profile (Sections 5-7, corrected as
//! in NOTES.md) with its velocity, acceleration and feedforward thrust, behind the FMI layer.
//! The outputs after a step ending at time t are the profile sampled at t.

use fmi_slave::{
    Causality as C, DefaultExperiment, EnumItem, EnumerationType, Initial, Model, ModelInfo, StateError, StateReader,
    StateWriter, Value, VarType, Variability as V, Variable,
};
use landing::{build, Descent, Profile, ProfileKind, ProfileOptions, Sample, Vehicle};
use std::sync::Arc;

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
    /// Altitude reference [m].
    pub const Z_REF: u32 = 1;
    /// Velocity reference [m/s].
    pub const VZ_REF: u32 = 2;
    /// Acceleration reference [m/s2].
    pub const AZ_REF: u32 = 3;
    /// Feedforward thrust m (az + g) [N].
    pub const THRUST_FF: u32 = 4;
    /// The descent is over.
    pub const LANDED: u32 = 5;
    /// The profile (enumeration).
    pub const PROFILE: u32 = 20;
    /// Start altitude [m].
    pub const H_START: u32 = 21;
    /// End altitude [m].
    pub const H_END: u32 = 22;
    /// Start of the descent [s].
    pub const T_START: u32 = 23;
    /// Weight beta (0: the profile's default).
    pub const BETA: u32 = 24;
    /// Landing duration [s] (0: the profile's optimum).
    pub const T_LAND: u32 = 25;
    /// Largest touchdown speed [m/s] (energy_optimal only; 0: at rest).
    pub const V_TOUCHDOWN: u32 = 26;
    /// Descent duration [s] (calculated).
    pub const DURATION: u32 = 30;
    /// The beta in use (calculated).
    pub const BETA_USED: u32 = 31;
}

const TABLE: [Variable; 26] = fmu_vehicle::with_vehicle([
    Variable::time(0),
    Variable::output("z_ref", vr::Z_REF, "m", "Altitude reference"),
    Variable::output("vz_ref", vr::VZ_REF, "m/s", "Vertical velocity reference"),
    Variable::output("az_ref", vr::AZ_REF, "m/s2", "Vertical acceleration reference"),
    Variable::output("thrust_ff", vr::THRUST_FF, "N", "Feedforward thrust m (az_ref + g)"),
    Variable::new("landed", vr::LANDED, VarType::Boolean, C::Output, V::Discrete)
        .description("The descent is over (z_ref held at h_end)"),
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

/// The parameters that define a profile.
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
        }
    }
}

impl Params {
    /// The profile the parameters define, or why there is none.
    fn build(&self) -> Result<Arc<dyn Profile>, String> {
        let kind = usize::try_from(self.profile - 1)
            .ok()
            .and_then(|i| ProfileKind::ALL.get(i).copied())
            .ok_or_else(|| {
                format!(
                    "profile = {} is not one of 1..={}",
                    self.profile,
                    ProfileKind::ALL.len()
                )
            })?;
        let descent = Descent::new(self.h_start, self.h_end, self.t_start).map_err(|e| e.to_string())?;
        let options = ProfileOptions {
            beta: (self.beta > 0.0).then_some(self.beta),
            t_land: (self.t_land > 0.0).then_some(self.t_land),
            // 0 is every profile's default; anything else (NaN too) is checked by `build`.
            v_touchdown: (self.v_touchdown != 0.0).then_some(self.v_touchdown),
        };
        build(kind, &self.vehicle, descent, options)
            .map(Arc::from)
            .map_err(|e| format!("{kind}: {e}"))
    }
}

/// The FMU's model: the parameters, the profile they define, the time of the last step's end
/// and the profile sampled there (computed once per step, read by every get).
#[derive(Debug, Clone)]
pub struct LandingReference {
    params: Params,
    profile: Arc<dyn Profile>,
    t: f64,
    now: Sample,
}

impl LandingReference {
    fn new(params: Params, profile: Arc<dyn Profile>, t: f64) -> Self {
        let now = profile.sample(t);
        LandingReference {
            params,
            profile,
            t,
            now,
        }
    }

    fn move_to(&mut self, t: f64) {
        self.t = t;
        self.now = self.profile.sample(t);
    }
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
                      velocity penalized, energy optimal; Parrot Rolling Spider defaults)",
        generation_tool: concat!("fmu-reference ", env!("CARGO_PKG_VERSION"), " (fmi-slave)"),
        default_experiment: DefaultExperiment {
            start_time: 0.0,
            stop_time: 5.0,
            step_size: 0.005,
        },
    };
    const VARIABLES: &'static [Variable] = &TABLE;

    #[inline]
    fn get(&self, vr: u32) -> Value {
        let s = &self.now;
        let p = &self.params;
        let x = match vr {
            vr::Z_REF => s.z,
            vr::VZ_REF => s.vz,
            vr::AZ_REF => s.az,
            vr::THRUST_FF => s.thrust_ff,
            vr::LANDED => return Value::Boolean(s.landed),
            vr::PROFILE => return Value::Enumeration(p.profile),
            vr::H_START => p.h_start,
            vr::H_END => p.h_end,
            vr::T_START => p.t_start,
            vr::BETA => p.beta,
            vr::T_LAND => p.t_land,
            vr::V_TOUCHDOWN => p.v_touchdown,
            vr::DURATION => self.profile.duration(),
            vr::BETA_USED => self.profile.beta().unwrap_or(0.0),
            other => return fmu_vehicle::get(&p.vehicle, other).unwrap_or(Value::Float64(f64::NAN)),
        };
        Value::Float64(x)
    }

    #[inline]
    fn set(&mut self, vr: u32, value: Value) {
        let p = &mut self.params;
        match (vr, value) {
            (vr::PROFILE, Value::Enumeration(i)) => p.profile = i,
            (vr::H_START, Value::Float64(x)) => p.h_start = x,
            (vr::H_END, Value::Float64(x)) => p.h_end = x,
            (vr::T_START, Value::Float64(x)) => p.t_start = x,
            (vr::BETA, Value::Float64(x)) => p.beta = x,
            (vr::T_LAND, Value::Float64(x)) => p.t_land = x,
            (vr::V_TOUCHDOWN, Value::Float64(x)) => p.v_touchdown = x,
            (other, value) => {
                fmu_vehicle::set(&mut p.vehicle, other, value);
            }
        }
    }

    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String> {
        self.profile = self.params.build()?;
        self.move_to(start_time);
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        self.move_to(t + h);
        Ok(())
    }

    fn save(&self, w: &mut StateWriter) {
        let p = &self.params;
        fmu_vehicle::save(&p.vehicle, w);
        w.i32(p.profile);
        for x in [p.h_start, p.h_end, p.t_start, p.beta, p.t_land, p.v_touchdown, self.t] {
            w.f64(x);
        }
    }

    fn load(r: &mut StateReader<'_>) -> Result<Self, StateError> {
        let vehicle = fmu_vehicle::load(r)?;
        let profile = r.i32()?;
        let [h_start, h_end, t_start, beta, t_land, v_touchdown, t] = [(); 7].map(|()| r.f64());
        let params = Params {
            vehicle,
            profile,
            h_start: h_start?,
            h_end: h_end?,
            t_start: t_start?,
            beta: beta?,
            t_land: t_land?,
            v_touchdown: v_touchdown?,
        };
        let profile = params.build().map_err(StateError)?;
        Ok(LandingReference::new(params, profile, t?))
    }
}
