//! The landing profiles: altitude references z(t), with velocity, acceleration and the
//! feedforward thrust m (az + g) that flies them.
//!
//! Each profile descends from `h_start` to `h_end` (h = h_start - h_end is the paper's
//! h_start, eqs 25-27, with the ground raised to h_end), holds `h_start` before `t_start` and
//! `h_end` after landing.

pub mod energy_optimal;
mod final_descent;
mod minimum_energy;
mod minimum_time;
mod paper_eq58;
mod velocity_penalized;

pub use energy_optimal::EnergyOptimal;
pub use final_descent::{FinalDescent, MAX_LAND_SPEED};
pub(crate) use minimum_energy::FalseZero;
pub use minimum_energy::{beta_star, MinimumEnergy};
pub use minimum_time::MinimumTime;
pub(crate) use paper_eq58::Eq58;
pub use paper_eq58::{beta_edge, VelocityPenalizedPaper};
pub use velocity_penalized::{VelocityPenalized, DEFAULT_BETA};

use crate::error::{Error, Result};
use crate::vehicle::Vehicle;
use std::fmt;
use std::str::FromStr;

/// The highest altitude a descent may start from \[m\]: the model keeps the air density constant
/// (eq 16), which is no longer true kilometres up.
pub const MAX_ALTITUDE: f64 = 10_000.0;

/// The smallest height a descent may lose \[m\].
pub const MIN_HEIGHT: f64 = 1e-3;

/// Where and when a descent happens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Descent {
    /// Altitude before the descent \[m\].
    pub h_start: f64,
    /// Altitude after the descent \[m\] (0: a landing on the ground).
    pub h_end: f64,
    /// Start of the descent \[s\]; `h_start` is held before it.
    pub t_start: f64,
}

impl Descent {
    /// A validated descent: all finite, `0 <= h_end`, `h_end + MIN_HEIGHT <= h_start <= MAX_ALTITUDE`,
    /// `t_start >= 0`.
    pub fn new(h_start: f64, h_end: f64, t_start: f64) -> Result<Self> {
        if !(h_end.is_finite() && (0.0..MAX_ALTITUDE).contains(&h_end)) {
            return Err(Error::range(
                "h_end",
                h_end,
                format!("must be finite, >= 0 and < {MAX_ALTITUDE} m"),
            ));
        }
        if !(h_start.is_finite() && h_start <= MAX_ALTITUDE && h_start - h_end >= MIN_HEIGHT) {
            return Err(Error::range(
                "h_start",
                h_start,
                format!(
                    "must be finite, >= h_end + {MIN_HEIGHT} m = {} m and <= {MAX_ALTITUDE} m",
                    h_end + MIN_HEIGHT
                ),
            ));
        }
        if !(t_start.is_finite() && t_start >= 0.0) {
            return Err(Error::range("t_start", t_start, "must be finite and >= 0 s"));
        }
        Ok(Descent {
            h_start,
            h_end,
            t_start,
        })
    }

    /// `self` if [`Descent::new`] accepts its fields (they are public, so a profile re-checks).
    pub fn validated(self) -> Result<Self> {
        Self::new(self.h_start, self.h_end, self.t_start)
    }

    /// A landing from `h` \[m\] to the ground, starting at once.
    pub fn landing(h: f64) -> Result<Self> {
        Self::new(h, 0.0, 0.0)
    }

    /// The height to lose, h = h_start - h_end \[m\].
    pub fn height(&self) -> f64 {
        self.h_start - self.h_end
    }
}

/// Altitude, velocity and acceleration relative to the end of the descent, at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematics {
    /// Height above `h_end` \[m\].
    pub z: f64,
    /// Vertical velocity [m/s].
    pub vz: f64,
    /// Vertical acceleration [m/s^2].
    pub az: f64,
}

/// One sample of a profile in absolute terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Altitude reference z_ref \[m\].
    pub z: f64,
    /// Velocity reference [m/s].
    pub vz: f64,
    /// Acceleration reference [m/s^2].
    pub az: f64,
    /// Feedforward thrust m (az + g) \[N\].
    pub thrust_ff: f64,
    /// The descent is over (t >= t_start + duration).
    pub landed: bool,
}

/// The profile families, with the names the LandingReference FMU's `profile` enumeration uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ProfileKind {
    /// Section 5, eqs 34-37.
    MinimumTime,
    /// Section 6, the corrected false-zero solution.
    MinimumEnergy,
    /// Section 7, the corrected finite-horizon solution.
    VelocityPenalized,
    /// Section 7's eq 58 as printed (reproduces Table 1; not an optimum).
    VelocityPenalizedPaper,
    /// Minimum rotor energy with the plant's power model ([`energy_optimal`]; not in the paper).
    EnergyOptimal,
}

impl ProfileKind {
    /// All kinds, in the order of the FMU enumeration (values 1..=5).
    pub const ALL: [ProfileKind; 5] = [
        ProfileKind::MinimumTime,
        ProfileKind::MinimumEnergy,
        ProfileKind::VelocityPenalized,
        ProfileKind::VelocityPenalizedPaper,
        ProfileKind::EnergyOptimal,
    ];

    /// The three corrected profiles.
    pub const CORRECTED: [ProfileKind; 3] = [
        ProfileKind::MinimumTime,
        ProfileKind::MinimumEnergy,
        ProfileKind::VelocityPenalized,
    ];

    /// The snake-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            ProfileKind::MinimumTime => "minimum_time",
            ProfileKind::MinimumEnergy => "minimum_energy",
            ProfileKind::VelocityPenalized => "velocity_penalized",
            ProfileKind::VelocityPenalizedPaper => "velocity_penalized_paper",
            ProfileKind::EnergyOptimal => "energy_optimal",
        }
    }
}

impl fmt::Display for ProfileKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for ProfileKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let wanted = s.replace('-', "_");
        ProfileKind::ALL
            .into_iter()
            .find(|k| k.as_str() == wanted)
            .ok_or_else(|| {
                let names: Vec<_> = ProfileKind::ALL.iter().map(|k| k.as_str()).collect();
                format!("unknown profile '{s}'; expected one of {}", names.join(", "))
            })
    }
}

/// Options a caller may give; `None` takes the profile's default.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProfileOptions {
    /// The weight beta of the energy term (minimum-energy and velocity-penalized profiles).
    pub beta: Option<f64>,
    /// The landing duration t_f \[s\] (velocity-penalized and energy-optimal profiles).
    pub t_land: Option<f64>,
    /// The largest touchdown speed [m/s] (energy-optimal profile only; default 0: at rest).
    pub v_touchdown: Option<f64>,
}

/// A landing profile: z, vz, az relative to `h_end` over `[0, duration]` after `t_start`.
pub trait Profile: Send + Sync + fmt::Debug {
    /// Which family.
    fn kind(&self) -> ProfileKind;
    /// The descent it flies.
    fn descent(&self) -> &Descent;
    /// The vehicle it was computed for.
    fn vehicle(&self) -> &Vehicle;
    /// Duration of the descent \[s\].
    fn duration(&self) -> f64;
    /// The beta in use, for the profiles that have one.
    fn beta(&self) -> Option<f64>;
    /// Kinematics at `s` seconds into the descent, `0 <= s <= duration`.
    fn relative(&self, s: f64) -> Kinematics;

    /// The profile at absolute time `t` \[s\], holding `h_start` before and `h_end` after.
    fn sample(&self, t: f64) -> Sample {
        let d = self.descent();
        let s = t - d.t_start;
        let end = self.duration();
        let landed = s >= end;
        // Right-continuous: at t_start the descent has begun, so a zero-order hold of the
        // feedforward thrust from t_start uses the descent's first value.
        let k = if s < 0.0 {
            Kinematics {
                z: d.height(),
                ..Kinematics::default()
            }
        } else if landed {
            Kinematics::default()
        } else {
            self.relative(s)
        };
        let v = self.vehicle();
        Sample {
            z: d.h_end + k.z,
            vz: k.vz,
            az: k.az,
            thrust_ff: v.mass * (k.az + v.g),
            landed,
        }
    }
}

/// Builds the profile of `kind`; options that do not apply to it are an error.
pub fn build(
    kind: ProfileKind,
    vehicle: &Vehicle,
    descent: Descent,
    options: ProfileOptions,
) -> Result<Box<dyn Profile>> {
    let no_t_land = |name: &str| match options.t_land {
        Some(t) => Err(Error::range(
            "t_land",
            t,
            format!("applies only to velocity_penalized and energy_optimal; {name} sets its own duration"),
        )),
        None => Ok(()),
    };
    if let (Some(v), false) = (options.v_touchdown, kind == ProfileKind::EnergyOptimal) {
        return Err(Error::range(
            "v_touchdown",
            v,
            format!("applies only to energy_optimal; {kind} plans its own touchdown"),
        ));
    }
    Ok(match kind {
        ProfileKind::MinimumTime => {
            if let Some(b) = options.beta {
                return Err(Error::range("beta", b, "does not apply to minimum_time"));
            }
            no_t_land("minimum_time")?;
            Box::new(MinimumTime::new(vehicle, descent)?)
        }
        ProfileKind::MinimumEnergy => {
            no_t_land("minimum_energy")?;
            Box::new(MinimumEnergy::new(vehicle, descent, options.beta)?)
        }
        ProfileKind::VelocityPenalized => {
            Box::new(VelocityPenalized::new(vehicle, descent, options.beta, options.t_land)?)
        }
        ProfileKind::VelocityPenalizedPaper => {
            no_t_land("velocity_penalized_paper")?;
            Box::new(VelocityPenalizedPaper::new(vehicle, descent, options.beta)?)
        }
        ProfileKind::EnergyOptimal => {
            if let Some(b) = options.beta {
                return Err(Error::range("beta", b, "does not apply to energy_optimal"));
            }
            Box::new(EnergyOptimal::new(
                vehicle,
                descent,
                options.t_land,
                options.v_touchdown,
            )?)
        }
    })
}

/// The thrust acceleration a profile may use: [T_min/m, T_max/m] as accelerations of the
/// vehicle, i.e. az in [accel_min - g, accel_max - g].
pub(crate) fn check_accel_bounds(vehicle: &Vehicle, what: &str, az_min: f64, az_max: f64) -> Result<()> {
    let lo = vehicle.accel_min() - vehicle.g;
    let hi = vehicle.accel_max() - vehicle.g;
    let tol = 1e-12 * vehicle.g;
    if az_min < lo - tol {
        return Err(Error::Infeasible(format!(
            "{what} needs thrust {:.6} N below the rotors' minimum {:.6} N (negative thrust when omega_min = 0)",
            vehicle.mass * (az_min + vehicle.g),
            vehicle.thrust_min()
        )));
    }
    if az_max > hi + tol {
        return Err(Error::Infeasible(format!(
            "{what} needs thrust {:.6} N above T_max = {:.6} N",
            vehicle.mass * (az_max + vehicle.g),
            vehicle.thrust_max()
        )));
    }
    Ok(())
}

/// The longest descent a profile may take \[s\] (a day): beyond it the parameters are absurd.
pub const MAX_DURATION: f64 = 86_400.0;

/// `Ok(duration)` if it is finite, positive and at most [`MAX_DURATION`].
pub(crate) fn check_duration(what: &str, duration: f64) -> Result<f64> {
    if duration.is_finite() && duration > 0.0 && duration <= MAX_DURATION {
        Ok(duration)
    } else {
        Err(Error::Infeasible(format!(
            "{what} would last {duration:e} s; its parameters must give a duration in (0, {MAX_DURATION}] s"
        )))
    }
}
