//! The master loop: a fixed-step co-simulation of the reference, the controller, the plant and
//! (in the realistic loop) the sensing chain.
//!
//! ```text
//! reference --z_ref, vz_ref, thrust_ff--> controller --thrust_cmd--> plant
//!                                            ^                          |
//!                                            +--z_est, vz_est-- sensing <-- z, vz, az
//! ```
//!
//! Time runs `t_0 = 0, t_{k+1} = t_k + dt` (accumulated, so the communication points passed
//! to an FMU are exactly the previous point plus the step). At each `t_k` the loop holds the
//! outputs of every part at `t_k` (after initialisation: their values at t = 0; afterwards:
//! the outputs of their last step, which ends at `t_k`), and steps every part over
//! `[t_k, t_k + dt]` on inputs held from `t_k`:
//!
//! 1. plant: `thrust_cmd` = the controller's output at `t_k`;
//! 2. sensing: the plant's z, vz, az at `t_k`;
//! 3. controller: the reference at `t_k` and the measurement at `t_k` (realistic: the sensing
//!    chain's estimate; ideal: the plant's exact z, vz, `measurement_delay` periods old); its
//!    output at `t_k + dt` is the PID's command from those inputs;
//! 4. reference.
//!
//! This is a Jacobi exchange, what fmpy's and libcosim's fixed-step masters do, so every host
//! that runs the same FMUs with the same connections runs this loop. It has two delays, both
//! one period (5 ms) and both stated, not accidental:
//!
//! - **sensor delay**: a reading of the plant at `t_k` reaches the controller at `t_{k+1}`
//!   (the support package's one-sample sensor delay; the sensing FMU's `delay` > 1 adds
//!   samples);
//! - **computation delay**: the command the controller computes from its inputs at `t_k` is
//!   applied from `t_{k+1}` (a sampled controller's read-compute-write cycle; until `t_1` the
//!   command is the hover thrust m g).
//!
//! The parts are behind [`Backend`]: [`NativeBackend`] calls `landing` directly,
//! [`crate::fmu::FmuBackend`] drives the QuadrotorPlant, LandingReference, AltitudeSensing and
//! AltitudeController FMUs. Both produce the same numbers because the FMUs run the same code.

use crate::error::{Error, Result};
use crate::scenario::{GuidanceMode, InitialInputs, SensingMode};
use crate::scenario::{Metric, Scenario};
use landing::control::{Controller, Feedforward, Gains, Reference};
use landing::guidance::{Guidance, GuidanceInputs};
use landing::profiles::FinalDescent;
use landing::{PlantOutput, Profile, ProfileKind, Sensing, SensingOutput, Vehicle};
use serde::Serialize;
use std::sync::Arc;

/// The settling band around `h_end` \[m\] (Table 1's 0.01 m).
pub const SETTLING_BAND: f64 = 0.01;

/// What the loop reads of the plant every period: the sensing chain samples z and az, the
/// score and the ideal loop's measurement use z and vz. The other outputs are read only when a
/// trace is recorded, near the ground (z <= [`NEAR_GROUND`]: its touchdowns) and at
/// the end of a run ([`Backend::plant_output`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematics {
    /// Altitude \[m\].
    pub z: f64,
    /// Vertical velocity [m/s].
    pub vz: f64,
    /// Vertical acceleration [m/s^2].
    pub az: f64,
}

impl From<&PlantOutput> for Kinematics {
    fn from(p: &PlantOutput) -> Self {
        Kinematics {
            z: p.z,
            vz: p.vz,
            az: p.az,
        }
    }
}

/// What the controller and the guidance read of the sensing chain every period (the sonar
/// reading is read only for a trace, [`Backend::sensing_output`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// z_est \[m\].
    pub z: f64,
    /// vz_est [m/s].
    pub vz: f64,
    /// The delayed accelerometer reading az_imu [m/s^2] (the guidance's hover-thrust and
    /// ceiling estimators).
    pub az: f64,
}

impl From<&SensingOutput> for Estimate {
    fn from(s: &SensingOutput) -> Self {
        Estimate {
            z: s.z_est,
            vz: s.vz_est,
            az: s.az_imu,
        }
    }
}

/// What a backend reports once initialised for a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Started {
    /// Reference outputs at t = 0.
    pub reference: Reference,
    /// Plant outputs at t = 0.
    pub plant: PlantOutput,
    /// Sensing outputs at t = 0 (realistic loop only).
    pub sensing: Option<SensingOutput>,
    /// The controller's command at t = 0 \[N\] (held over the first period).
    pub thrust_cmd: f64,
    /// The profile's duration \[s\] (the LandingReference's calculated `duration`).
    pub duration: f64,
}

/// Which FMU, for the records.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FmuInfo {
    /// `plant`, `reference`, `sensing` or `controller`.
    pub role: String,
    /// The archive.
    pub path: String,
    /// `2.0` or `3.0`.
    pub fmi_version: String,
    /// The model name.
    pub model_name: String,
    /// The GUID (FMI 2.0) or instantiation token (FMI 3.0).
    pub guid: String,
}

/// What ran the loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BackendInfo {
    /// `native` or `fmu`.
    pub kind: String,
    /// The FMUs, when `kind` is `fmu`.
    pub fmus: Vec<FmuInfo>,
}

/// The co-simulated parts of the loop.
pub trait Backend {
    /// What this is, for the records.
    fn info(&self) -> BackendInfo;
    /// Initialises (or re-initialises) the parts for `scenario`: plant
    /// ([`Scenario::plant_vehicle`]) at `h_start` at rest,
    /// reference for its profile (planned for [`Scenario::reference_vehicle`]), the controller
    /// ([`Scenario::pid`] with `gains`), and in the realistic loop the sensing chain with noise
    /// seed `seed`, started from the plant's initial outputs; returns their outputs at t = 0.
    fn start(&mut self, scenario: &Scenario, gains: &Gains, seed: u64) -> Result<Started>;
    /// Steps the reference over `[t, t + h]` holding the guidance's inputs at `t` (what the
    /// controller measured, the accelerometer, the command applied; an open-loop reference
    /// ignores them); its outputs at `t + h` (z_ref, vz_ref, thrust_ff).
    fn step_reference(&mut self, t: f64, h: f64, input: &GuidanceInputs) -> Result<Reference>;
    /// Steps the plant over `[t, t + h]` holding `thrust_cmd` \[N\]; its z, vz, az at `t + h`.
    fn step_plant(&mut self, t: f64, h: f64, thrust_cmd: f64) -> Result<Kinematics>;
    /// Every output of the plant now (after `start` or the last step).
    fn plant_output(&mut self) -> Result<PlantOutput>;
    /// Steps the sensing chain over `[t, t + h]` holding the plant's altitude `z` \[m\] and
    /// acceleration `az` [m/s^2] at `t`; its estimate at `t + h` (realistic loop only).
    fn step_sensing(&mut self, t: f64, h: f64, z: f64, az: f64) -> Result<Estimate>;
    /// Every output of the sensing chain now (realistic loop only).
    fn sensing_output(&mut self) -> Result<SensingOutput>;
    /// Steps the controller over `[t, t + h]` holding the reference `r`, the measured
    /// altitude `z` \[m\] and velocity `vz` [m/s] and the accelerometer `az` [m/s^2] (the land
    /// detector's) at `t`; its command at `t + h` \[N\].
    fn step_controller(&mut self, t: f64, h: f64, r: &Reference, z: f64, vz: f64, az: f64) -> Result<f64>;
    /// When the controller's land detector declared the landing and cut the motors \[s\] (None:
    /// not landed, or a controller without a land detector). Read only once the command is 0.
    fn controller_landed(&mut self) -> Result<Option<f64>>;
}

/// The profile-defining part of a scenario (the native backend rebuilds its profile only when
/// this changes).
#[derive(Debug, Clone, PartialEq)]
struct ProfileKey {
    vehicle: Vehicle,
    kind: ProfileKind,
    beta: Option<f64>,
    t_land: Option<f64>,
    h_start: f64,
    /// Where the profile ends (a landing's flare height).
    profile_end: f64,
    t_start: f64,
}

impl ProfileKey {
    fn of(s: &Scenario) -> Self {
        ProfileKey {
            vehicle: s.reference_vehicle(),
            kind: s.profile,
            beta: s.beta,
            t_land: s.t_land,
            h_start: s.h_start,
            profile_end: s.profile_end(),
            t_start: s.t_start,
        }
    }
}

/// Whether two scenarios fly the same reference (the native backend shares one profile).
pub fn same_reference(a: &Scenario, b: &Scenario) -> bool {
    ProfileKey::of(a) == ProfileKey::of(b)
}

/// The baseline backend: `landing::Plant`, a `landing` profile or `landing::guidance` (with
/// its final descent), `landing::Sensing` and `landing::control::Controller`.
#[derive(Debug, Default)]
pub struct NativeBackend {
    profile: Option<(ProfileKey, Arc<dyn Profile>)>,
    /// The guidance of a replanning run (None: the open-loop profile).
    guidance: Option<Guidance>,
    final_descent: Option<FinalDescent>,
    /// The reference vehicle's hover thrust \[N\] (the open-loop final descent's feedforward).
    hover: f64,
    plant: Option<landing::Plant>,
    sensing: Option<Sensing>,
    controller: Option<Controller>,
    t: f64,
}

impl NativeBackend {
    /// A backend that builds its profile at the first `start`.
    pub fn new() -> Self {
        Self::default()
    }

    /// A backend reusing an already built profile for `scenario` (must be the scenario's).
    pub fn with_profile(scenario: &Scenario, profile: Arc<dyn Profile>) -> Self {
        NativeBackend {
            profile: Some((ProfileKey::of(scenario), profile)),
            guidance: None,
            final_descent: None,
            hover: 0.0,
            plant: None,
            sensing: None,
            controller: None,
            t: 0.0,
        }
    }

    fn profile(&self) -> Result<&Arc<dyn Profile>> {
        self.profile.as_ref().map(|(_, p)| p).ok_or_else(|| not_started(self.t))
    }
}

impl Backend for NativeBackend {
    fn info(&self) -> BackendInfo {
        BackendInfo {
            kind: "native".into(),
            fmus: Vec::new(),
        }
    }

    fn start(&mut self, scenario: &Scenario, gains: &Gains, seed: u64) -> Result<Started> {
        let key = ProfileKey::of(scenario);
        if self.profile.as_ref().is_none_or(|(k, _)| *k != key) {
            self.profile = Some((key, Arc::from(scenario.build_profile()?)));
        }
        self.guidance = match scenario.guidance {
            GuidanceMode::OpenLoop => None,
            GuidanceMode::Replan => Some(Guidance::new(scenario.guidance_config()?)?),
        };
        let plant = landing::Plant::new(scenario.plant_vehicle(), scenario.h_start, 0.0)?;
        let out = plant.output();
        self.plant = Some(plant);
        self.sensing = match scenario.sensing {
            SensingMode::Realistic => Some(Sensing::new(scenario.sensor_for(seed), out.z, out.vz, out.az)?),
            SensingMode::Ideal => None,
        };
        self.controller = Some(scenario.controller(gains, out.az)?);
        self.t = 0.0;
        let mut final_descent = FinalDescent::new(scenario.reference_land_speed(), scenario.profile_end())?;
        let (sample, duration) = match &self.guidance {
            Some(g) => (g.output().sample, g.planned_duration()),
            None => {
                let profile = self.profile()?;
                (profile.sample(0.0), profile.duration())
            }
        };
        self.hover = scenario.reference_parameters().hover_thrust();
        let reference = Reference::from(final_descent.apply(0.0, sample, None, self.hover));
        self.final_descent = Some(final_descent);
        Ok(Started {
            reference,
            plant: out,
            sensing: self.sensing.as_ref().map(Sensing::output),
            thrust_cmd: scenario.vehicle.hover_thrust(),
            duration,
        })
    }

    fn step_reference(&mut self, t: f64, h: f64, input: &GuidanceInputs) -> Result<Reference> {
        self.t = t + h;
        let (sample, anchor, hover) = match self.guidance.as_mut() {
            Some(g) => {
                let o = g.step(t, h, input)?;
                (o.sample, Some(input.z_est), o.hover_thrust)
            }
            None => {
                let p = self.profile()?;
                (p.sample(t + h), None, self.hover)
            }
        };
        let f = self.final_descent.as_mut().ok_or_else(|| not_started(t))?;
        Ok(f.apply(t + h, sample, anchor, hover).into())
    }

    fn step_plant(&mut self, t: f64, h: f64, thrust_cmd: f64) -> Result<Kinematics> {
        let plant = self.plant.as_mut().ok_or_else(|| not_started(t))?;
        plant.advance(thrust_cmd, h)?;
        Ok(Kinematics::from(&plant.output()))
    }

    fn plant_output(&mut self) -> Result<PlantOutput> {
        let t = self.t;
        self.plant
            .as_ref()
            .map(landing::Plant::output)
            .ok_or_else(|| not_started(t))
    }

    fn step_sensing(&mut self, t: f64, _h: f64, z: f64, az: f64) -> Result<Estimate> {
        let sensing = self.sensing.as_mut().ok_or_else(|| no_sensing(t))?;
        Ok(Estimate::from(&sensing.step(z, az)?))
    }

    fn sensing_output(&mut self) -> Result<SensingOutput> {
        let t = self.t;
        self.sensing.as_ref().map(Sensing::output).ok_or_else(|| no_sensing(t))
    }

    fn step_controller(&mut self, t: f64, h: f64, r: &Reference, z: f64, vz: f64, az: f64) -> Result<f64> {
        let c = self.controller.as_mut().ok_or_else(|| not_started(t))?;
        Ok(c.update(t + h, r, z, vz, az))
    }

    fn controller_landed(&mut self) -> Result<Option<f64>> {
        let t = self.t;
        let c = self.controller.as_ref().ok_or_else(|| not_started(t))?;
        Ok(c.detector.landed_at())
    }
}

#[cold]
fn not_started(t: f64) -> Error {
    Error::Simulation {
        t,
        reason: "native backend stepped before start".into(),
    }
}

#[cold]
fn no_sensing(t: f64) -> Error {
    Error::Simulation {
        t,
        reason: "native backend: no sensing chain in this loop".into(),
    }
}

/// The recorded signals of a run, one entry per communication point `t_k` (k = 0..=N): the
/// outputs every part holds at `t_k`. `thrust_cmd` at `t_k` is the controller's output then,
/// the command the plant holds over `[t_k, t_k + dt]` (computed from the reference and the
/// measurement at `t_{k-1}`); `z_meas`, `vz_meas` are what the controller reads at `t_k`.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Trace {
    /// Time \[s\].
    pub t: Vec<f64>,
    /// Reference altitude \[m\].
    pub z_ref: Vec<f64>,
    /// Altitude \[m\].
    pub z: Vec<f64>,
    /// Reference velocity [m/s].
    pub vz_ref: Vec<f64>,
    /// Velocity [m/s].
    pub vz: Vec<f64>,
    /// The altitude the controller saw \[m\] (realistic: the estimate z_est; ideal: the plant's).
    pub z_meas: Vec<f64>,
    /// The velocity the controller saw [m/s].
    pub vz_meas: Vec<f64>,
    /// The delayed sonar reading \[m\] (realistic loop; NaN in the ideal loop).
    pub z_sonar: Vec<f64>,
    /// Commanded thrust \[N\].
    pub thrust_cmd: Vec<f64>,
    /// Actual thrust \[N\].
    pub thrust: Vec<f64>,
    /// Rotor energy since t = 0 \[J\].
    pub energy: Vec<f64>,
}

impl Trace {
    /// An empty trace with room for `n` points in every signal (recording does not allocate).
    fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        Trace {
            t: v(),
            z_ref: v(),
            z: v(),
            vz_ref: v(),
            vz: v(),
            z_meas: v(),
            vz_meas: v(),
            z_sonar: v(),
            thrust_cmd: v(),
            thrust: v(),
            energy: v(),
        }
    }

    fn push(&mut self, t: f64, r: &Reference, p: &PlantOutput, m: &Measured, z_sonar: f64, u: f64) {
        self.t.push(t);
        self.z_ref.push(r.z);
        self.z.push(p.z);
        self.vz_ref.push(r.vz);
        self.vz.push(p.vz);
        self.z_meas.push(m.z);
        self.vz_meas.push(m.vz);
        self.z_sonar.push(z_sonar);
        self.thrust_cmd.push(u);
        self.thrust.push(p.thrust);
        self.energy.push(p.energy);
    }

    /// Every signal with its CSV column name (units in the name's suffix), in the CSV's order.
    pub fn columns(&self) -> [(&'static str, &[f64]); 11] {
        [
            ("t_s", &self.t),
            ("z_ref_m", &self.z_ref),
            ("z_m", &self.z),
            ("vz_ref_m_s", &self.vz_ref),
            ("vz_m_s", &self.vz),
            ("z_meas_m", &self.z_meas),
            ("vz_meas_m_s", &self.vz_meas),
            ("z_sonar_m", &self.z_sonar),
            ("thrust_cmd_n", &self.thrust_cmd),
            ("thrust_n", &self.thrust),
            ("energy_j", &self.energy),
        ]
    }

    /// CSV with a header line.
    pub fn to_csv(&self) -> String {
        use std::fmt::Write as _;
        let columns = self.columns();
        let names: Vec<&str> = columns.iter().map(|(name, _)| *name).collect();
        let mut s = names.join(",");
        s.push('\n');
        for i in 0..self.t.len() {
            for (j, (_, values)) in columns.iter().enumerate() {
                let sep = if j + 1 == columns.len() { '\n' } else { ',' };
                let _ = write!(s, "{}{sep}", values[i]);
            }
        }
        s
    }
}

/// Trapezoidal integrals of an error signal e(t) given at increasing times.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ErrorIntegrals {
    /// Integral of e^2 [m^2 s].
    pub ise: f64,
    /// Integral of |e| [m s].
    pub iae: f64,
    /// Integral of (t - t0)+ |e| [m s^2].
    pub itae: f64,
    t0: f64,
    last: Option<(f64, f64)>,
}

impl ErrorIntegrals {
    /// Integrals with ITAE's time measured from `t0` \[s\] (zero weight before it).
    pub fn new(t0: f64) -> Self {
        ErrorIntegrals { t0, ..Self::default() }
    }

    /// Adds the sample e(t); the trapezoid from the previous sample.
    pub fn push(&mut self, t: f64, e: f64) {
        if let Some((tp, ep)) = self.last {
            let h = t - tp;
            let w = |s: f64| (s - self.t0).max(0.0);
            self.ise += 0.5 * h * (ep * ep + e * e);
            self.iae += 0.5 * h * (ep.abs() + e.abs());
            self.itae += 0.5 * h * (w(tp) * ep.abs() + w(t) * e.abs());
        }
        self.last = Some((t, e));
    }
}

/// What a run achieved. Times are measured from the start of the descent `t_start`. (The
/// default is an empty run: zeros, nothing reached, no touchdown.)
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Metrics {
    /// Integral of (z_ref - z)^2 over the run [m^2 s].
    pub ise: f64,
    /// Integral of |z_ref - z| [m s].
    pub iae: f64,
    /// Integral of (t - t_start)+ |z_ref - z| [m s^2].
    pub itae: f64,
    /// Largest |z_ref - z| \[m\].
    pub peak_error: f64,
    /// Largest depth below the final altitude, max(h_end - z, 0) \[m\] (Section 4: none allowed).
    pub undershoot: f64,
    /// Time after `t_start` from which |z - h_end| <= 0.01 m for the rest of the run \[s\]
    /// (None: not settled by the end).
    pub settling_time: Option<f64>,
    /// Time after `t_start` at which z - h_end first drops below 0.01 m \[s\] (Table 1's
    /// criterion; None: never).
    pub landing_time: Option<f64>,
    /// The hardest touchdown's speed [m/s] (meaningful with h_end = 0; None: never touched
    /// down).
    pub touchdown_speed: Option<f64>,
    /// Rotor energy over the whole run \[J\].
    pub energy: f64,
    /// Rotor energy of the descent \[J\]: from `t_start` to the landing (`landing_time`; None:
    /// never landed).
    pub descent_energy: Option<f64>,
    /// Feedback effort: the sum over periods of (thrust_cmd - feedforward)^2 dt [N^2 s].
    pub effort: f64,
    /// Thrust chatter: the RMS of the feedback part's change from one period to the next \[N\]:
    /// `rms((u_k - ff_k) - (u_{k-1} - ff_{k-1}))` with `u_{-1} - ff_{-1} = 0`, the jitter the
    /// measurement noise puts on the command (the feedforward's own steps are not chatter).
    pub chatter: f64,
    /// Time the command sat on the controller's limits, 0 or thrust_margin x T_max \[s\].
    pub saturation_time: f64,
    /// Length of the run \[s\].
    pub horizon: f64,
    /// Number of controller periods.
    pub steps: usize,
    /// The first touchdown, after `t_start` \[s\] (None: never touched down).
    pub touchdown_time: Option<f64>,
    /// When the land detector cut the motors, after `t_start` \[s\] (None: never).
    pub cut_time: Option<f64>,
    /// The plant's altitude when the motors were cut \[m\] (above [`FALSE_LANDING`]: a motor
    /// cut in the air).
    pub cut_height: Option<f64>,
    /// From the first touchdown to the motor cut \[s\] (None: no touchdown or no cut).
    pub cut_delay: Option<f64>,
    /// Rotor energy from `t_start` to the motor cut \[J\].
    pub energy_to_cut: Option<f64>,
    /// The altitude the controller saw at the first touchdown \[m\]: the estimator's error
    /// there (the plant is at 0).
    pub touchdown_error: Option<f64>,
    /// The highest the plant rose after its first touchdown \[m\] (None: no touchdown).
    pub rebound: Option<f64>,
    /// Left the ground again after a touchdown, rising above 1 cm (`rebound` > 0.01 m).
    pub lifted_off: bool,
}

/// A motor cut above this altitude is a false landing \[m\]: 2 cm.
pub const FALSE_LANDING: f64 = 0.02;

impl Metrics {
    /// The metrics of several runs (noise seeds, scenarios) as one: the mean of the integrals,
    /// energy, effort, chatter and energy to the cut; the worst peak error, undershoot,
    /// saturation time, settling and landing time, touchdown speed, cut time, height and delay
    /// and touchdown error (a value is None if any run lacks it); lifted off if any did. None
    /// for no runs.
    pub fn aggregate(runs: &[Metrics]) -> Option<Metrics> {
        let first = *runs.first()?;
        let n = runs.len() as f64;
        let mean = |f: fn(&Metrics) -> f64| runs.iter().map(f).sum::<f64>() / n;
        let worst = |f: fn(&Metrics) -> f64| runs.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        let worst_opt = |f: fn(&Metrics) -> Option<f64>| {
            runs.iter()
                .map(f)
                .try_fold(f64::NEG_INFINITY, |acc, x| x.map(|x| acc.max(x)))
        };
        Some(Metrics {
            ise: mean(|m| m.ise),
            iae: mean(|m| m.iae),
            itae: mean(|m| m.itae),
            peak_error: worst(|m| m.peak_error),
            undershoot: worst(|m| m.undershoot),
            settling_time: worst_opt(|m| m.settling_time),
            landing_time: worst_opt(|m| m.landing_time),
            touchdown_speed: worst_opt(|m| m.touchdown_speed),
            energy: mean(|m| m.energy),
            descent_energy: runs
                .iter()
                .map(|m| m.descent_energy)
                .sum::<Option<f64>>()
                .map(|e| e / n),
            effort: mean(|m| m.effort),
            chatter: mean(|m| m.chatter),
            saturation_time: worst(|m| m.saturation_time),
            horizon: first.horizon,
            steps: first.steps,
            touchdown_time: worst_opt(|m| m.touchdown_time),
            cut_time: worst_opt(|m| m.cut_time),
            cut_height: worst_opt(|m| m.cut_height),
            cut_delay: worst_opt(|m| m.cut_delay),
            energy_to_cut: runs.iter().map(|m| m.energy_to_cut).sum::<Option<f64>>().map(|e| e / n),
            touchdown_error: worst_opt(|m| m.touchdown_error.map(f64::abs)),
            rebound: worst_opt(|m| m.rebound),
            lifted_off: runs.iter().any(|m| m.lifted_off),
        })
    }

    /// The value of `metric`.
    pub fn value(&self, metric: Metric) -> f64 {
        match metric {
            Metric::Ise => self.ise,
            Metric::Iae => self.iae,
            Metric::Itae => self.itae,
        }
    }
}

/// A run's metrics, and its trace when asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The metrics.
    pub metrics: Metrics,
    /// The signals (when recorded).
    pub trace: Option<Trace>,
}

/// Streaming computation of [`Metrics`].
struct Scorer {
    integrals: ErrorIntegrals,
    peak: f64,
    undershoot: f64,
    h_end: f64,
    t_start: f64,
    /// First sample time after the last one outside the settling band.
    settle_from: Option<f64>,
    landing: Option<f64>,
}

impl Scorer {
    fn new(s: &Scenario) -> Self {
        Scorer {
            integrals: ErrorIntegrals::new(s.t_start),
            peak: 0.0,
            undershoot: 0.0,
            h_end: s.h_end,
            t_start: s.t_start,
            settle_from: None,
            landing: None,
        }
    }

    /// The sample at `t`: the reference altitude `z_ref` and the plant's `z` \[m\]. True when
    /// this sample is the landing (the first below h_end + 1 cm after t_start).
    fn push(&mut self, t: f64, z_ref: f64, z: f64) -> bool {
        // A landing's final descent continues below the ground: the reference there is the ground.
        let e = z_ref.max(0.0) - z;
        self.integrals.push(t, e);
        self.peak = self.peak.max(e.abs());
        self.undershoot = self.undershoot.max(self.h_end - z);
        let outside = (z - self.h_end).abs() > SETTLING_BAND;
        if outside {
            self.settle_from = None;
        } else if self.settle_from.is_none() {
            self.settle_from = Some(t);
        }
        if self.landing.is_none() && t >= self.t_start && z - self.h_end < SETTLING_BAND {
            self.landing = Some(t - self.t_start);
            return true;
        }
        false
    }

    fn finish(
        self,
        last: &PlantOutput,
        horizon: f64,
        steps: usize,
        effort: f64,
        chatter: f64,
        saturated: f64,
    ) -> Metrics {
        let any_nan = |v: f64| if v.is_finite() { v } else { f64::NAN };
        Metrics {
            ise: any_nan(self.integrals.ise),
            iae: any_nan(self.integrals.iae),
            itae: any_nan(self.integrals.itae),
            peak_error: self.peak,
            undershoot: self.undershoot.max(0.0),
            settling_time: self.settle_from.map(|t| (t - self.t_start).max(0.0)),
            landing_time: self.landing,
            energy: last.energy,
            effort,
            chatter,
            saturation_time: saturated,
            horizon,
            steps,
            // The descent's energy and the touchdown's figures are the loop's to fill in.
            ..Metrics::default()
        }
    }
}

/// Below this altitude \[m\] the loop reads every plant output each period (1 mm): a touchdown
/// leaves the plant there at the end of its step, resting or, when its thrust exceeds its
/// weight, lifted off again by micrometres.
pub const NEAR_GROUND: f64 = 1e-3;

/// What a run's touchdowns and motor cut were (filled while it runs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Touchdown {
    /// The first sample after a touchdown \[s\], and the altitude the controller saw then \[m\].
    first: Option<(f64, f64)>,
    /// The hardest touchdown's speed so far [m/s].
    hardest: Option<f64>,
    /// The highest altitude since the first touchdown \[m\].
    rebound: f64,
    /// The cut's time \[s\], the plant's altitude \[m\] and energy \[J\] then.
    cut: Option<(f64, f64, f64)>,
}

impl Touchdown {
    /// The sample at `t`: the plant's outputs if read (`full`), its altitude `z` \[m\] and the
    /// altitude the controller saw \[m\].
    fn push(&mut self, t: f64, full: Option<&PlantOutput>, z: f64, seen_z: f64) {
        if let Some(f) = full.filter(|f| f.touchdown_speed > 0.0) {
            self.first.get_or_insert((t, seen_z));
            self.hardest = Some(self.hardest.unwrap_or(0.0).max(f.touchdown_speed));
        }
        if self.first.is_some() {
            self.rebound = self.rebound.max(z);
        }
    }

    fn finish(&self, m: &mut Metrics, t_start: f64, energy_at_start: Option<f64>) {
        m.touchdown_speed = self.hardest;
        m.touchdown_error = self.first.map(|(_, e)| e);
        m.rebound = self.first.map(|_| self.rebound);
        m.lifted_off = self.rebound > SETTLING_BAND;
        m.touchdown_time = self.first.map(|(t, _)| t - t_start);
        if let Some((t, z, e)) = self.cut {
            m.cut_time = Some(t - t_start);
            m.cut_height = Some(z);
            m.cut_delay = self.first.map(|(td, _)| t - td).filter(|d| *d >= 0.0);
            m.energy_to_cut = energy_at_start.map(|e0| e - e0);
        }
    }
}

/// What the controller measures at one instant: the sensing chain's estimate (realistic
/// loop) or the plant's exact, possibly delayed, state (ideal loop).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Measured {
    z: f64,
    vz: f64,
}

/// Runs the closed loop of `scenario` with `gains` on `backend` with the first noise seed;
/// records the trace when `record` is set. Errors (a refused step, a non-finite command) carry
/// the time.
pub fn simulate<B: Backend + ?Sized>(backend: &mut B, scenario: &Scenario, gains: &Gains, record: bool) -> Result<Run> {
    simulate_seed(backend, scenario, gains, scenario.sensor.seed, record)
}

/// [`simulate`] with the sensing chain's noise seeded with `seed`.
///
/// Generic over the backend (`dyn Backend` works too) so that each backend's loop is compiled
/// with its calls inlined: returned through a `dyn` call, every period's outputs made a round
/// trip through memory that stalled the loads after it (store forwarding, measured with perf).
pub fn simulate_seed<B: Backend + ?Sized>(
    backend: &mut B,
    scenario: &Scenario,
    gains: &Gains,
    seed: u64,
    record: bool,
) -> Result<Run> {
    let dt = scenario.dt;
    let started = backend.start(scenario, gains, seed)?;
    let realistic = scenario.sensing == SensingMode::Realistic;
    let mut estimate = match (realistic, started.sensing) {
        (true, Some(s)) => Some(Estimate::from(&s)),
        (true, None) => {
            return Err(Error::Simulation {
                t: 0.0,
                reason: "the realistic loop needs a sensing chain; the backend has none".into(),
            })
        }
        (false, _) => None,
    };
    let steps = step_count(scenario, started.duration);
    let hover = scenario.vehicle.hover_thrust();
    let u_max = scenario.thrust_limit();
    let mut scorer = Scorer::new(scenario);
    let mut trace = record.then(|| Trace::with_capacity(steps + 1));
    let (mut r, mut u) = (started.reference, started.thrust_cmd);
    let mut p = Kinematics::from(&started.plant);
    // The plant's every output at t, where read: at t = 0, then in every period when recording
    // and whenever the plant is at ground level (only there can it rest on the ground).
    let mut full = Some(started.plant);
    // The sonar reading at t (recorded only; NaN in the ideal loop).
    let mut z_sonar = started.sensing.filter(|_| realistic).map_or(f64::NAN, |s| s.z_sonar);
    // Ideal loop: (z, vz, az) `measurement_delay` periods old, the initial state until then.
    let delay = if realistic { 0 } else { scenario.measurement_delay };
    let mut history: std::collections::VecDeque<(f64, f64, f64)> =
        std::iter::repeat_n((p.z, p.vz, p.az), delay).collect();
    let zero_first = scenario.initial_inputs == InitialInputs::Zero;
    let mut t = 0.0;
    // The feedback part of the command held now (u - its feedforward); the first command is
    // the hover thrust, all feedforward.
    let mut feedback = 0.0;
    let (mut effort, mut chatter, mut saturated) = (0.0, 0.0, 0.0);
    let mut previous_feedback = 0.0;
    // The rotor energy at the start of the descent and when it first reaches h_end (the
    // descent's energy), read from the plant at those two instants.
    let (mut energy_at_start, mut energy_at_landing) = (None, None);
    let mut touchdown = Touchdown::default();
    // Only a landing arms the controller's land detector: elsewhere a zero command is a
    // saturation, not a cut, and is not asked about.
    let watch_cut = scenario.is_landing();
    for k in 0..steps {
        let (seen, az_seen) = match estimate {
            Some(e) => (Measured { z: e.z, vz: e.vz }, e.az),
            None => {
                history.push_back((p.z, p.vz, p.az));
                let (z, vz, az) = history.pop_front().unwrap_or((p.z, p.vz, p.az));
                (Measured { z, vz }, az)
            }
        };
        effort += feedback * feedback * dt;
        chatter += (feedback - previous_feedback) * (feedback - previous_feedback);
        previous_feedback = feedback;
        if u <= 0.0 || u >= u_max {
            saturated += dt;
        }
        let landed_now = scorer.push(t, r.z, p.z);
        touchdown.push(t, full.as_ref(), p.z, seen.z);
        if energy_at_start.is_none() && t >= scenario.t_start {
            energy_at_start = Some(energy_now(backend, &full).map_err(|e| at(t, e))?);
        }
        if landed_now {
            energy_at_landing = Some(energy_now(backend, &full).map_err(|e| at(t, e))?);
        }
        if let (Some(tr), Some(f)) = (trace.as_mut(), full.as_ref()) {
            tr.push(t, &r, f, &seen, z_sonar, u);
        }
        // The inputs held over [t, t + dt]: the outputs at t (zero over a zero first step).
        let (held_u, held_p, held_r, held_m, held_az) = if zero_first && k == 0 {
            (
                0.0,
                Kinematics::default(),
                Reference::default(),
                Measured::default(),
                0.0,
            )
        } else {
            (u, p, r, seen, az_seen)
        };
        p = backend.step_plant(t, dt, held_u).map_err(|e| at(t, e))?;
        if let Some(e) = estimate.as_mut() {
            *e = backend.step_sensing(t, dt, held_p.z, held_p.az).map_err(|e| at(t, e))?;
        }
        u = backend
            .step_controller(t, dt, &held_r, held_m.z, held_m.vz, held_az)
            .map_err(|e| at(t, e))?;
        if !u.is_finite() {
            return Err(non_finite_command(t, u, &seen));
        }
        if watch_cut && u == 0.0 && touchdown.cut.is_none() {
            if let Some(cut_at) = backend.controller_landed().map_err(|e| at(t, e))? {
                let now = backend.plant_output().map_err(|e| at(t, e))?;
                touchdown.cut = Some((cut_at, now.z, now.energy));
            }
        }
        feedback = u - match scenario.controller.feedforward {
            Feedforward::Hover => hover,
            Feedforward::Reference => held_r.thrust_ff,
        };
        let guidance_input = GuidanceInputs {
            z_est: held_m.z,
            vz_est: held_m.vz,
            az_meas: held_az,
            thrust_cmd: held_u,
        };
        r = backend.step_reference(t, dt, &guidance_input).map_err(|e| at(t, e))?;
        t += dt;
        full = if record || p.z <= NEAR_GROUND {
            Some(backend.plant_output().map_err(|e| at(t, e))?)
        } else {
            None
        };
        if record && realistic {
            z_sonar = backend.sensing_output().map_err(|e| at(t, e))?.z_sonar;
        }
    }
    let landed_now = scorer.push(t, r.z, p.z);
    let last = match full {
        Some(f) => f,
        None => backend.plant_output().map_err(|e| at(t, e))?,
    };
    touchdown.push(t, Some(&last), p.z, estimate.map_or(p.z, |e| e.z));
    if landed_now {
        energy_at_landing = Some(last.energy);
    }
    let descent_energy = energy_at_start.zip(energy_at_landing).map(|(a, b)| b - a);
    if let Some(tr) = trace.as_mut() {
        let newest = estimate.map_or(Measured { z: p.z, vz: p.vz }, |e| Measured { z: e.z, vz: e.vz });
        tr.push(t, &r, &last, &newest, z_sonar, u);
    }
    let chatter = (chatter / steps as f64).sqrt();
    let mut metrics = scorer.finish(&last, t, steps, effort, chatter, saturated);
    metrics.descent_energy = descent_energy;
    touchdown.finish(&mut metrics, scenario.t_start, energy_at_start);
    Ok(Run { metrics, trace })
}

/// The plant's rotor energy now: from `full` if its outputs were read this period, otherwise
/// read.
fn energy_now<B: Backend + ?Sized>(backend: &mut B, full: &Option<PlantOutput>) -> Result<f64> {
    Ok(match full {
        Some(f) => f.energy,
        None => backend.plant_output()?.energy,
    })
}

#[cold]
fn non_finite_command(t: f64, u: f64, seen: &Measured) -> Error {
    Error::Simulation {
        t,
        reason: format!(
            "non-finite thrust command {u} (measured z = {}, vz = {})",
            seen.z, seen.vz
        ),
    }
}

/// The number of controller periods of a run of `s` over a profile lasting `duration` \[s\]:
/// the horizon in steps of `dt`, rounded up (at least 1).
pub fn step_count(s: &Scenario, duration: f64) -> usize {
    ((s.horizon_for(duration) / s.dt) * (1.0 - 1e-12)).ceil().max(1.0) as usize
}

/// Adds the time to errors that lack one.
fn at(t: f64, e: Error) -> Error {
    match e {
        Error::Simulation { .. } | Error::Fmu { .. } | Error::Variable { .. } => e,
        other => Error::Simulation {
            t,
            reason: other.to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use landing::control::ControllerOptions;
    use landing::land_detector::LandDetectorConfig;

    #[test]
    fn integrals_of_a_known_signal() {
        // e = sin t on [0, pi]: ISE = pi/2, IAE = 2, ITAE (t0 = 0) = pi.
        let n = 20_000;
        let mut q = ErrorIntegrals::new(0.0);
        for k in 0..=n {
            let t = std::f64::consts::PI * k as f64 / n as f64;
            q.push(t, t.sin());
        }
        let pi = std::f64::consts::PI;
        assert!((q.ise - pi / 2.0).abs() < 1e-7, "{}", q.ise);
        assert!((q.iae - 2.0).abs() < 1e-7, "{}", q.iae);
        assert!((q.itae - pi).abs() < 1e-7, "{}", q.itae);
        // ITAE with t0 = pi/2: integral of (t - pi/2) sin t over [pi/2, pi] = pi/2 - 1.
        let mut q = ErrorIntegrals::new(pi / 2.0);
        for k in 0..=n {
            let t = pi * k as f64 / n as f64;
            q.push(t, -t.sin());
        }
        assert!((q.itae - (pi / 2.0 - 1.0)).abs() < 1e-7, "{}", q.itae);
    }

    /// Peak |z - z_ref| over the descent with Kp = Ki = Kd = 0 and the reference's feedforward.
    fn open_loop_descent_error(kind: ProfileKind, dt: f64) -> (f64, Run, Scenario) {
        let mut s = Scenario::ideal(kind);
        s.dt = dt;
        s.controller = ControllerOptions {
            feedforward: Feedforward::Reference,
            ..ControllerOptions::default()
        };
        let zero = Gains {
            kp: 0.0,
            ki: 0.0,
            kd: 0.0,
        };
        let run = simulate(&mut NativeBackend::new(), &s, &zero, true).expect("run");
        let end = s.t_start + s.build_profile().expect("profile").duration();
        let tr = run.trace.as_ref().expect("trace");
        let peak = (0..tr.t.len())
            .filter(|&i| tr.t[i] <= end)
            .map(|i| (tr.z[i] - tr.z_ref[i]).abs())
            .fold(0.0, f64::max);
        (peak, run, s)
    }

    #[test]
    fn feedforward_only_tracks_the_profile() {
        // Kp = Ki = Kd = 0 with the reference's feedforward m (az + g): the plant is the same
        // model as the profile, so it flies the profile open-loop. The only error is the
        // sample-and-hold of the thrust and the controller's computation delay: each
        // profile's thrust jumps at t_start and reaches the plant up to two periods late, so
        // the error is first order in dt. Check the size at 5 ms and the order below it
        // (at 5 ms minimum time's late brake is partly clipped at T_max).
        for kind in ProfileKind::CORRECTED {
            let (coarse, _, _) = open_loop_descent_error(kind, 0.005);
            let (fine, _, _) = open_loop_descent_error(kind, 0.0005);
            let (finer, _, _) = open_loop_descent_error(kind, 0.00005);
            assert!(coarse < 0.05, "{kind}: {coarse}");
            assert!(fine < 0.005, "{kind}: {fine}");
            let ratio = finer / fine;
            assert!(
                (0.09..0.11).contains(&ratio),
                "{kind}: first order in dt expected, ratio {ratio}"
            );
        }
    }

    #[test]
    fn measurement_delay_feeds_old_measurements() {
        // P only, with the controller's one-period computation delay: thrust_cmd(t_0) = m g and
        // thrust_cmd(t_k) = m g + Kp (z_ref(t_{k-1}) - z(t_{k-1-d})), z(t_j) = z(0) for j < 0.
        for d in [0usize, 1, 3] {
            let mut s = Scenario::ideal(ProfileKind::MinimumEnergy);
            s.measurement_delay = d;
            let g = Gains {
                kp: 2.0,
                ki: 0.0,
                kd: 0.0,
            };
            let run = simulate(&mut NativeBackend::new(), &s, &g, true).expect("run");
            let tr = run.trace.expect("trace");
            let hover = s.vehicle.hover_thrust();
            assert_eq!(tr.thrust_cmd[0], hover);
            for k in 1..=run.metrics.steps {
                let z_seen = tr.z[(k - 1).saturating_sub(d)];
                let want = (hover + 2.0 * (tr.z_ref[k - 1] - z_seen)).clamp(0.0, s.vehicle.thrust_max());
                assert_eq!(tr.thrust_cmd[k], want, "delay {d}, step {k}");
            }
        }
    }

    #[test]
    fn master_loop_matches_a_direct_computation() {
        // The same open loop by hand: landing::Plant fed m g over the first period, then the
        // profile's thrust_ff one period old (the controller's computation delay).
        let (_, run, s) = open_loop_descent_error(ProfileKind::MinimumEnergy, 0.005);
        let tr = run.trace.expect("trace");
        let profile = s.build_profile().expect("profile");
        let mut plant = landing::Plant::new(s.vehicle, s.h_start, 0.0).expect("plant");
        let mut u = s.vehicle.hover_thrust();
        let mut t = 0.0;
        for k in 0..run.metrics.steps {
            assert_eq!(tr.z[k], plant.state().z, "z at step {k}");
            assert_eq!(tr.thrust_cmd[k], u, "command at step {k}");
            plant.step(u, s.dt).expect("step");
            u = profile.sample(t).thrust_ff.clamp(0.0, s.vehicle.thrust_max());
            t += s.dt;
        }
        assert_eq!(*tr.z.last().expect("last"), plant.state().z);
        assert_eq!(run.metrics.energy, plant.state().energy);
    }

    #[test]
    fn paper_gains_track_within_centimetres() {
        let s = Scenario::ideal(ProfileKind::MinimumEnergy);
        let run = simulate(&mut NativeBackend::new(), &s, &Gains::pd(6.467, 0.376), false).expect("run");
        let m = run.metrics;
        assert!(m.peak_error < 0.2 && m.peak_error > 1e-4, "{m:?}");
        assert!(m.settling_time.is_some(), "{m:?}");
        let lt = m.landing_time.expect("reaches h_end + 1 cm");
        assert!(lt > 1.0 && lt < 4.0, "{m:?}");
        assert!(m.energy > 3.0 * 4.0, "about 3 W for more than 4 s: {m:?}");
        assert!(m.touchdown_speed.is_none());
        assert!(run.trace.is_none());
    }

    #[test]
    fn landing_to_ground_reports_touchdown() {
        let mut s = Scenario::ideal(ProfileKind::MinimumTime);
        s.h_end = 0.0;
        let m = simulate(&mut NativeBackend::new(), &s, &Gains::pd(3.695, 0.645), false)
            .expect("run")
            .metrics;
        let v = m.touchdown_speed.expect("touches down");
        assert!((0.0..3.0).contains(&v), "{m:?}");
    }

    #[test]
    fn a_landing_touches_down_and_is_cut_and_one_without_a_detector_says_it_was_not() {
        let landing = Scenario {
            h_end: 0.0,
            ..Scenario::paper(ProfileKind::MinimumEnergy)
        };
        let gains = Gains::pd(6.467, 0.376);
        let run = simulate(&mut NativeBackend::new(), &landing, &gains, true).expect("run");
        let m = run.metrics;
        let (td, cut) = (m.touchdown_time.expect("touched down"), m.cut_time.expect("cut"));
        assert!(m.cut_height == Some(0.0) && !m.lifted_off, "{m:?}");
        assert!((m.cut_delay.expect("delay") - (cut - td)).abs() < 1e-12 && cut > td);
        assert!(m.touchdown_speed.is_some_and(|v| v > 0.05 && v < 0.5), "{m:?}");
        // The trace: the command is 0 from the cut on, the plant at rest on the ground.
        let tr = run.trace.expect("trace");
        for i in (0..tr.t.len()).filter(|&i| tr.t[i] > landing.t_start + cut + 1e-9) {
            assert_eq!((tr.thrust_cmd[i], tr.z[i]), (0.0, 0.0), "t = {}", tr.t[i]);
        }
        // The energy to the cut is the plant's energy then, less the energy at t_start.
        let at = |t: f64| tr.t.iter().position(|&x| (x - t).abs() < 1e-9).expect("a sample there");
        let e = tr.energy[at(landing.t_start + cut)] - tr.energy[at(landing.t_start)];
        assert!((m.energy_to_cut.expect("energy") - e).abs() < 1e-9, "{m:?} vs {e}");
        // Without a land detector nothing is cut: the metrics say so, the touchdown is kept.
        let uncut = Scenario {
            land_detector: LandDetectorConfig {
                enabled: false,
                ..LandDetectorConfig::default()
            },
            ..landing.clone()
        };
        let m = simulate(&mut NativeBackend::new(), &uncut, &gains, false)
            .expect("run")
            .metrics;
        assert!(
            m.touchdown_speed.is_some() && m.cut_time.is_none() && m.energy_to_cut.is_none(),
            "{m:?}"
        );
        // The hover scenario never arms it.
        let hover = Scenario::paper(ProfileKind::MinimumEnergy);
        let m = simulate(&mut NativeBackend::new(), &hover, &gains, false)
            .expect("run")
            .metrics;
        assert!(m.cut_time.is_none() && m.touchdown_speed.is_none(), "{m:?}");
    }

    #[test]
    fn zero_gains_with_hover_feedforward_never_descend() {
        let s = Scenario::ideal(ProfileKind::MinimumTime);
        let run = simulate(
            &mut NativeBackend::new(),
            &s,
            &Gains {
                kp: 0.0,
                ki: 0.0,
                kd: 0.0,
            },
            true,
        )
        .expect("run");
        // Hover thrust holds 2 m: the error is z_ref - 2 exactly.
        let tr = run.trace.expect("trace");
        let worst = tr.z.iter().map(|z| (z - 2.0).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "{worst}");
        let ise: f64 = {
            let mut q = ErrorIntegrals::new(s.t_start);
            for (t, zr) in tr.t.iter().zip(&tr.z_ref) {
                q.push(*t, zr - 2.0);
            }
            q.ise
        };
        assert!((run.metrics.ise - ise).abs() < 1e-9 * ise);
        assert!((run.metrics.peak_error - 1.5).abs() < 1e-9);
        assert_eq!(run.metrics.settling_time, None);
        assert_eq!(run.metrics.effort, 0.0, "the command is exactly m g");
    }
}
