//! Landing guidance that lands the vehicle it actually flies.
//!
//! The profiles of [`crate::profiles`] are open-loop plans for the nominal vehicle that spend
//! its whole usable thrust: a heavier drone or a sagging battery cannot brake that hard, and
//! no feedback gain creates thrust that is not there. This guidance closes the loop one level
//! up, as powered-descent guidance does: every controller period it replans the selected
//! profile from the estimated state (z_est, vz_est) to the same end condition (h_end; the
//! energy-optimal touchdown speed; a fixed end time where the profile has one), for the
//! vehicle it has learned in flight, planning with a share `thrust_reserve` of the thrust it
//! estimates so that the feedback keeps authority:
//!
//! - **what it weighs**: the hover thrust, a one-state Kalman filter in the spirit of PX4's
//!   hover-thrust estimator ([`hover`]), fused from the accelerometer and the thrust command
//!   while the vehicle hovers before the descent;
//! - **what it can lift**: the thrust ceiling, lowered when the command asks for more than
//!   the rotors deliver ([`ceiling`]);
//! - **the plan**: each profile from a moving start, in closed form or by a few Newton steps
//!   ([`plan`]); past the plan's braking curve, constant braking to rest at h_end with up to
//!   the whole estimated thrust; past that one, no landing is possible: maximum braking and a
//!   flag.
//!
//! # Timing
//! One [`Guidance::step`] is one controller period over `[t, t + h]`, on inputs held from `t`
//! (a co-simulation exchange), with outputs at `t + h`, as LandingReference's open-loop
//! profile. The estimate at `t` describes the plant `delay` periods earlier (the sensing
//! chain's delay), so each plan is anchored there: the plan from the estimate's state at
//! `t - delay h`, sampled at `t + h`. The accelerometer reading at `t` describes the plant at
//! `t - delay h`, whose acceleration the command held over the period before produced: that
//! command (`delay + 1` periods old) is what the estimators pair it with. The controller's
//! command from the reference at `t + h` acts over `[t + 2h, t + 3h]`, so the feedforward
//! thrust is the plan's `lead` = 1.5 periods later than its altitude (the reference's z_ref,
//! vz_ref stay those of `t + h`, as the open-loop profile's, so that tracking is scored alike).
//!
//! # Seamless
//! From the state the current plan predicts, the replanned profile is the current plan
//! (`landing/tests/guidance.rs`), so on a vehicle that flies its plan exactly the guided landing
//! is the open-loop profile planned for the same vehicle and reserve.

mod capability;
pub mod ceiling;
pub mod hover;
pub mod plan;
mod state;

pub use capability::Capability;
pub use ceiling::{CeilingConfig, ThrustCeiling};
pub use hover::{Fusion, HoverConfig, HoverThrust};
pub use plan::{Outcome, Plan, Shape};

use crate::error::{Error, Result};
use crate::profiles::{Descent, ProfileKind, ProfileOptions, Sample};
use crate::vehicle::Vehicle;
use std::collections::VecDeque;

/// The share of the estimated thrust a plan of `kind` uses by default (the rest is the
/// feedback's), chosen by measurement: the largest reserve, in steps of 0.05, with which the
/// tuned gains land every validation run of the tuner's scenario set (payload +-10 %, battery
/// sag to -15 % rotor speed, motor lag to 30 ms, noisier sensors) within 2 cm of h_end (docs/guidance.md,
/// "Landing guidance", and `autotuner evaluate --validate --reserve-sweep`). The profiles that
/// brake at their thrust limit need the most: a sagging battery is invisible until the
/// command asks for more than it gives, which for them is too late to replan.
pub fn default_reserve(kind: ProfileKind) -> f64 {
    match kind {
        ProfileKind::MinimumTime => 0.65,
        ProfileKind::EnergyOptimal => 0.7,
        ProfileKind::MinimumEnergy | ProfileKind::VelocityPenalized | ProfileKind::VelocityPenalizedPaper => 0.85,
    }
}

/// Within this height above h_end \[m\] (and slower than 10 times it per second) the descent
/// is over: 5 mm, below the sonar's noise.
pub const ARRIVED: f64 = 0.005;

/// The largest sensor delay the guidance compensates \[periods\].
pub const MAX_DELAY: usize = 1000;

/// The guidance's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct GuidanceConfig {
    /// The profile it replans.
    pub profile: ProfileKind,
    /// Where and when the descent happens.
    pub descent: Descent,
    /// beta, t_land, v_touchdown, as for the open-loop profile.
    pub options: ProfileOptions,
    /// The vehicle assumed before anything is learned: the prior of the mass, and the rotor
    /// model (thrust per omega^2, power, omega_min) the plans use.
    pub vehicle: Vehicle,
    /// The share of the estimated thrust a plan may use, in (0, 1].
    pub thrust_reserve: f64,
    /// Controller period \[s\].
    pub sample_time: f64,
    /// The sensing chain's delay \[periods\]: the estimate at t describes the plant at
    /// t - delay x sample_time (0: exact, current measurements).
    pub delay: usize,
    /// How far ahead of the reference's time the feedforward thrust is sampled \[periods\]: 1.5,
    /// the controller's computation delay (its command acts from the next period on) and half
    /// the zero-order hold of the period it is held over.
    pub lead: f64,
    /// The hover-thrust estimator.
    pub hover: HoverConfig,
    /// The thrust-ceiling learner (its `thrust_max`: the most the loop may command \[N\]).
    pub ceiling: CeilingConfig,
}

impl GuidanceConfig {
    /// The defaults for `profile` over `descent` on `vehicle`, with a loop that may command
    /// `thrust_max` \[N\] and an accelerometer of noise `accel_noise` [m/s^2] per 5 ms sample:
    /// [`default_reserve`], a one-period delay, PX4's hover-estimator defaults and
    /// [`CeilingConfig::new`].
    pub fn new(
        profile: ProfileKind,
        descent: Descent,
        options: ProfileOptions,
        vehicle: Vehicle,
        thrust_max: f64,
        accel_noise: f64,
    ) -> Self {
        GuidanceConfig {
            profile,
            descent,
            options,
            vehicle,
            thrust_reserve: default_reserve(profile),
            sample_time: 0.005,
            delay: 1,
            lead: 1.5,
            hover: HoverConfig::px4(vehicle.hover_thrust(), vehicle.thrust_max(), accel_noise),
            ceiling: CeilingConfig::new(thrust_max, accel_noise, vehicle.thrust_at_omega(1.0)),
        }
    }

    /// Checks every field; the error names the first bad one and its allowed range.
    pub fn validate(&self) -> Result<()> {
        self.vehicle.validate()?;
        self.descent.validated()?;
        if !(self.thrust_reserve.is_finite() && self.thrust_reserve > 0.0 && self.thrust_reserve <= 1.0) {
            return Err(Error::range("thrust_reserve", self.thrust_reserve, "must be in (0, 1]"));
        }
        if !(self.sample_time.is_finite() && self.sample_time > 0.0 && self.sample_time <= 1.0) {
            return Err(Error::range("sample_time", self.sample_time, "must be in (0, 1] s"));
        }
        if self.delay > MAX_DELAY {
            return Err(Error::range(
                "delay",
                self.delay as f64,
                format!("must be in [0, {MAX_DELAY}] periods"),
            ));
        }
        if !(self.lead.is_finite() && (0.0..=100.0).contains(&self.lead)) {
            return Err(Error::range("lead", self.lead, "must be in [0, 100] periods"));
        }
        self.hover.validate()?;
        self.ceiling.validate()?;
        let hover = self.hover.prior + self.hover.range;
        if self.ceiling.thrust_max <= hover {
            return Err(Error::range(
                "thrust_max",
                self.ceiling.thrust_max,
                format!("must exceed the largest hover thrust the estimator allows, {hover:.6} N"),
            ));
        }
        if self.vehicle.thrust_min() >= self.hover.prior - self.hover.range {
            return Err(Error::range(
                "omega_min",
                self.vehicle.omega_min,
                "leaves no thrust below the smallest hover thrust the estimator allows",
            ));
        }
        // The open-loop profile of the nominal vehicle must exist (the same options).
        plan::shape_for(
            self.profile,
            &self.options,
            &self.vehicle,
            self.descent.height(),
            self.descent.t_start,
        )?;
        Ok(())
    }
}

/// What the guidance reads every period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceInputs {
    /// Estimated altitude z_est \[m\].
    pub z_est: f64,
    /// Estimated vertical velocity vz_est [m/s].
    pub vz_est: f64,
    /// Measured vertical acceleration (the accelerometer, delayed like the estimate) [m/s^2].
    pub az_meas: f64,
    /// The thrust command the controller applies now \[N\].
    pub thrust_cmd: f64,
}

/// Where the landing is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Hovering at h_start before the descent.
    Before,
    /// Descending.
    Descent,
    /// Down at h_end.
    Landed,
}

/// What the guidance reports after a period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceOutput {
    /// The reference (absolute altitude), its feedforward thrust m_est (az + g) and `landed`.
    pub sample: Sample,
    /// Where the landing is.
    pub phase: Phase,
    /// How the last replanning went (None outside the descent).
    pub outcome: Option<Outcome>,
    /// The learned hover thrust \[N\].
    pub hover_thrust: f64,
    /// The learned thrust ceiling \[N\].
    pub thrust_ceiling: f64,
    /// The time the current plan lands \[s\] (absolute; NaN outside the descent).
    pub plan_end: f64,
    /// Periods in which no landing was possible with the estimated thrust.
    pub infeasible_periods: u64,
    /// Periods in which the profile's solver found no plan (and braking was flown).
    pub fallback_periods: u64,
}

/// What the host should log once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Notice {
    /// No landing is possible with the estimated thrust from this state: maximum braking.
    Infeasible {
        /// Time \[s\].
        t: f64,
        /// Estimated height above h_end \[m\].
        z: f64,
        /// Estimated vertical velocity [m/s].
        vz: f64,
        /// The estimated ceiling \[N\].
        ceiling: f64,
    },
    /// The hover-thrust estimate left its physical bounds and was clamped.
    HoverClamped {
        /// Time \[s\].
        t: f64,
        /// The clamped estimate \[N\].
        theta: f64,
    },
    /// The ceiling was first lowered.
    CeilingLowered {
        /// Time \[s\].
        t: f64,
        /// The new ceiling \[N\].
        ceiling: f64,
    },
}

impl std::fmt::Display for Notice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Notice::Infeasible { t, z, vz, ceiling } => write!(
                f,
                "t = {t:.3} s: no landing is possible from {z:.4} m above h_end at {vz:.4} m/s with the estimated \
                 thrust ceiling {ceiling:.4} N; braking at the most the loop may command (reported once)"
            ),
            Notice::HoverClamped { t, theta } => write!(
                f,
                "t = {t:.3} s: the hover-thrust estimate left its bounds and is held at {theta:.5} N (reported once)"
            ),
            Notice::CeilingLowered { t, ceiling } => write!(
                f,
                "t = {t:.3} s: the rotors deliver less than commanded; thrust ceiling lowered to {ceiling:.5} N \
                 (reported once)"
            ),
        }
    }
}

/// The guidance: estimators, the plan of the current period, and what it reports.
#[derive(Debug, Clone)]
pub struct Guidance {
    config: GuidanceConfig,
    hover: HoverThrust,
    ceiling: ThrustCeiling,
    /// The last `delay + 1` thrust commands, oldest first.
    commands: VecDeque<f64>,
    phase: Phase,
    shape: Option<Shape>,
    /// The plan and its anchor time \[s\].
    plan: Option<(Plan, f64)>,
    out: GuidanceOutput,
    /// Which notices have been raised (infeasible, hover clamped, ceiling lowered).
    raised: [bool; 3],
    notices: Vec<Notice>,
}

impl Guidance {
    /// The guidance before the descent, holding `h_start` with the prior hover thrust.
    pub fn new(config: GuidanceConfig) -> Result<Self> {
        config.validate()?;
        let hover = HoverThrust::new(&config.hover);
        let ceiling = ThrustCeiling::new(&config.ceiling, config.hover.prior);
        let commands = std::iter::repeat_n(config.hover.prior, config.delay + 1).collect();
        let mut g = Guidance {
            out: GuidanceOutput {
                sample: Sample {
                    z: config.descent.h_start,
                    vz: 0.0,
                    az: 0.0,
                    thrust_ff: hover.theta,
                    landed: false,
                },
                phase: Phase::Before,
                outcome: None,
                hover_thrust: hover.theta,
                thrust_ceiling: ceiling.ceiling,
                plan_end: f64::NAN,
                infeasible_periods: 0,
                fallback_periods: 0,
            },
            config,
            hover,
            ceiling,
            commands,
            phase: Phase::Before,
            shape: None,
            plan: None,
            raised: [false; 3],
            notices: Vec::new(),
        };
        g.out = g.hold(g.config.descent.h_start, Phase::Before);
        Ok(g)
    }

    /// The parameters.
    pub fn config(&self) -> &GuidanceConfig {
        &self.config
    }

    /// The outputs now.
    pub fn output(&self) -> GuidanceOutput {
        self.out
    }

    /// The notices raised since the last call (each kind at most once per landing).
    pub fn take_notices(&mut self) -> Vec<Notice> {
        std::mem::take(&mut self.notices)
    }

    /// The duration \[s\] of the landing planned for the vehicle assumed before anything is
    /// learned, from rest at h_start: what a vehicle that flies its plan exactly takes until
    /// the guidance holds h_end (the plan's touchdown, or its arrival within [`ARRIVED`] of
    /// h_end where it creeps in slowly: eq 58 reaches the ground only long after).
    pub fn planned_duration(&self) -> f64 {
        let c = &self.config;
        let cap = self.capability();
        let h = c.descent.height();
        let vehicle = cap.plan_vehicle(&c.vehicle);
        let mut shape =
            plan::shape_for(c.profile, &c.options, &vehicle, h, c.descent.t_start).unwrap_or(Shape::MinimumTime);
        let (plan, _) = plan::replan(&mut shape, &c.vehicle, &cap, (c.descent.t_start, h, 0.0), None);
        // A plan from rest descends monotonically: the first time within ARRIVED, by bisection.
        let (mut lo, mut hi) = (0.0, plan.duration());
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if plan.at(mid).z < ARRIVED {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        if plan.at(hi).vz.abs() < ARRIVED / 0.1 {
            hi
        } else {
            plan.duration()
        }
    }

    /// The vehicle as estimated now.
    pub fn capability(&self) -> Capability {
        let theta = self.hover.theta;
        let full = self.ceiling.ceiling.max(theta * self.config.ceiling.min_ratio);
        let c = &self.config;
        Capability {
            mass: theta / c.vehicle.g,
            g: c.vehicle.g,
            thrust_min: c.vehicle.thrust_min(),
            // At least a little above hover, so that a plan can always brake.
            thrust_plan: (c.thrust_reserve * full).max(theta + 0.05 * (full - theta)),
            thrust_full: full,
        }
    }

    /// One controller period over `[t, t + h]` on the inputs held from `t`; the outputs at
    /// `t + h`. Non-finite inputs and a bad step are refused (the state is unchanged).
    pub fn step(&mut self, t: f64, h: f64, input: &GuidanceInputs) -> Result<GuidanceOutput> {
        for (name, x) in [
            ("z_est", input.z_est),
            ("vz_est", input.vz_est),
            ("az_meas", input.az_meas),
            ("thrust_cmd", input.thrust_cmd),
        ] {
            if !x.is_finite() {
                return Err(Error::range(name, x, "must be finite"));
            }
        }
        if !(t.is_finite() && h.is_finite() && h > 0.0) {
            return Err(Error::range(
                "h",
                h,
                "the step must be finite and > 0 s, at a finite time",
            ));
        }
        let c = self.config.clone();
        let g = c.vehicle.g;
        // The command that produced this accelerometer reading.
        self.commands.push_back(input.thrust_cmd);
        let aligned = self.commands.pop_front().unwrap_or(input.thrust_cmd);
        let reading = (aligned, input.az_meas);
        let hovering = self.phase != Phase::Descent;
        let steady = hovering
            && input.vz_est.abs() < hover::PX4_VZ_THRESHOLD
            && aligned > c.vehicle.thrust_min()
            && aligned < 0.98 * self.ceiling.ceiling;
        let fused = self
            .hover
            .step(&c.hover, g, h, steady.then_some((input.az_meas, aligned)));
        if fused == Some(Fusion::Clamped) {
            self.raise(
                1,
                Notice::HoverClamped {
                    t,
                    theta: self.hover.theta,
                },
            );
        }
        if self.ceiling.step(
            &c.ceiling,
            h,
            reading,
            self.hover.theta,
            g,
            self.phase == Phase::Descent,
        ) {
            self.raise(
                2,
                Notice::CeilingLowered {
                    t,
                    ceiling: self.ceiling.ceiling,
                },
            );
        }
        let t_next = t + h;
        if self.phase == Phase::Before && t_next >= c.descent.t_start {
            self.phase = Phase::Descent;
            let vehicle = self.capability().plan_vehicle(&c.vehicle);
            self.shape = Some(
                plan::shape_for(c.profile, &c.options, &vehicle, c.descent.height(), c.descent.t_start)
                    .unwrap_or(Shape::MinimumTime),
            );
        }
        self.out = match self.phase {
            Phase::Before => self.hold(c.descent.h_start, Phase::Before),
            Phase::Landed => self.hold(c.descent.h_end, Phase::Landed),
            Phase::Descent => self.descend(t, h, input),
        };
        Ok(self.out)
    }

    /// One descending period: replan from the estimate, sample at t + h.
    fn descend(&mut self, t: f64, h: f64, input: &GuidanceInputs) -> GuidanceOutput {
        let c = self.config.clone();
        let t_next = t + h;
        let anchor = (t - c.delay as f64 * h).max(c.descent.t_start);
        let z = input.z_est - c.descent.h_end;
        if z <= 0.0 {
            return self.land();
        }
        let cap = self.capability();
        let previous = self.plan.as_ref().map(|(p, a)| (p, anchor - a));
        let Some(mut shape) = self.shape else {
            return self.land();
        };
        let (plan, outcome) = plan::replan(&mut shape, &c.vehicle, &cap, (anchor, z, input.vz_est), previous);
        self.shape = Some(shape);
        let mut out = self.out;
        match outcome {
            Outcome::Infeasible => {
                out.infeasible_periods += 1;
                self.raise(
                    0,
                    Notice::Infeasible {
                        t,
                        z,
                        vz: input.vz_est,
                        ceiling: cap.thrust_full,
                    },
                );
            }
            Outcome::Fallback => out.fallback_periods += 1,
            Outcome::Planned | Outcome::Braking => {}
        }
        let s = t_next - anchor;
        let end = anchor + plan.duration();
        // Down when the plan is over, or once within ARRIVED of h_end and slower than ARRIVED
        // per second (feedback settles the last millimetres exponentially, and the plan from
        // such a state would shrink with it without ending).
        let arrived = z < ARRIVED && input.vz_est.abs() < ARRIVED / 0.1;
        if s >= plan.duration() || arrived {
            self.plan = None;
            let mut landed = self.land();
            landed.infeasible_periods = out.infeasible_periods;
            landed.fallback_periods = out.fallback_periods;
            return landed;
        }
        let k = plan.at(s);
        let h_end = c.descent.h_end;
        let thrust_max = c.ceiling.thrust_max;
        out.sample = if outcome == Outcome::Infeasible {
            // Maximum braking: ask for everything; the reference is where braking with the
            // estimated thrust takes the vehicle, so that the feedback adds to the braking
            // instead of pulling towards h_end.
            Sample {
                z: h_end + k.z,
                vz: k.vz,
                az: k.az,
                thrust_ff: thrust_max,
                landed: false,
            }
        } else {
            // The command from this reference acts `lead` periods later.
            let ahead = plan.at(s + c.lead * h);
            Sample {
                z: h_end + k.z,
                vz: k.vz,
                az: k.az,
                thrust_ff: cap.thrust_for(ahead.az).clamp(0.0, thrust_max),
                landed: false,
            }
        };
        out.phase = Phase::Descent;
        out.outcome = Some(outcome);
        out.hover_thrust = self.hover.theta;
        out.thrust_ceiling = cap.thrust_full;
        out.plan_end = end;
        self.plan = Some((plan, anchor));
        out
    }

    /// Down: hold h_end from now on.
    fn land(&mut self) -> GuidanceOutput {
        self.phase = Phase::Landed;
        self.plan = None;
        self.hold(self.config.descent.h_end, Phase::Landed)
    }

    /// Holding altitude `z` \[m\] with the learned hover thrust.
    fn hold(&self, z: f64, phase: Phase) -> GuidanceOutput {
        GuidanceOutput {
            sample: Sample {
                z,
                vz: 0.0,
                az: 0.0,
                thrust_ff: self.hover.theta,
                landed: phase == Phase::Landed,
            },
            phase,
            outcome: None,
            hover_thrust: self.hover.theta,
            thrust_ceiling: self.ceiling.ceiling,
            plan_end: f64::NAN,
            ..self.out
        }
    }

    fn raise(&mut self, which: usize, notice: Notice) {
        if !self.raised[which] {
            self.raised[which] = true;
            self.notices.push(notice);
        }
    }
}
