//! The hover-thrust estimator: what the vehicle weighs, learned in flight.
//!
//! A one-state Kalman filter on the hover thrust theta \[N\], the structure of PX4's
//! `mc_hover_thrust_estimator` (`ZeroOrderHoverThrustEkf`, PX4 v1.14; facts from its source and
//! parameter file, our own code). The state is constant up to process noise; the measurement is
//! the vertical acceleration, which the thrust T applied with the hover thrust theta predicts:
//!
//! ```text
//! predict:  P += (q dt)^2
//! measure:  a = g (T / theta - 1),   H = da/dtheta = -g T / theta^2
//! update:   S = H P H + R;  if y^2 <= gate^2 S  (y = a_measured - a):
//!               K = P H / S,  theta += K y,  P = (1 - K H) P
//! ```
//!
//! Ours differs in two ways, both stated: theta is in newtons (PX4: normalised thrust, so its
//! defaults are scaled by the vehicle's T_max), and the measurement noise R is the
//! accelerometer's known variance per sample, not PX4's estimate of it from the residuals
//! (our sensing chain states its noise; `accel_noise`).
//!
//! Assumptions: the applied thrust is the command (below the rotors' ceiling, no lag that
//! matters: the guidance fuses only while it hovers, where the command changes slowly), and the
//! accelerometer measures the vertical kinematic acceleration (the sensing chain's model).
//! Time constant: with the Rolling Spider's accelerometer (0.273 m/s^2 per 5 ms sample) and
//! H = -g/theta at hover, after n samples the estimate's standard deviation is about
//! 0.273 theta / (g sqrt n): 2.8 % of the hover thrust after one sample, 1 % after 8 (40 ms),
//! 0.2 % after the 200 of a one-second hover.

use crate::error::{Error, Result};

/// PX4's `HTE_HT_NOISE` (0.0036 normalised thrust per second) [1/s].
pub const PX4_PROCESS_NOISE: f64 = 0.0036;
/// PX4's `HTE_HT_ERR_INIT` (0.1 normalised thrust).
pub const PX4_INITIAL_SIGMA: f64 = 0.1;
/// PX4's `HTE_ACC_GATE` (3 standard deviations).
pub const PX4_GATE: f64 = 3.0;
/// PX4's `HTE_THR_RANGE` (0.2 normalised thrust either side of MPC_THR_HOVER).
pub const PX4_RANGE: f64 = 0.2;
/// PX4's `HTE_VZ_THR`: above this vertical speed [m/s] PX4 trusts the measurement less (we
/// do not fuse at all).
pub const PX4_VZ_THRESHOLD: f64 = 2.0;

/// The estimator's tuning, in newtons; [`HoverConfig::px4`] gives PX4's defaults for a vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverConfig {
    /// The prior: the hover thrust assumed before any measurement \[N\] (the nominal m g).
    pub prior: f64,
    /// 1-sigma uncertainty of the prior \[N\].
    pub sigma0: f64,
    /// Process noise [N/s].
    pub process_noise: f64,
    /// Accelerometer noise per sample [m/s^2]: R = accel_noise^2.
    pub accel_noise: f64,
    /// Innovation gate [standard deviations].
    pub gate: f64,
    /// The estimate is kept within prior +- range \[N\].
    pub range: f64,
}

impl HoverConfig {
    /// PX4's defaults for a vehicle of nominal hover thrust `prior` and largest thrust
    /// `thrust_max` \[N\] (PX4 normalises by it), with accelerometer noise `accel_noise`.
    pub fn px4(prior: f64, thrust_max: f64, accel_noise: f64) -> Self {
        HoverConfig {
            prior,
            sigma0: PX4_INITIAL_SIGMA * thrust_max,
            process_noise: PX4_PROCESS_NOISE * thrust_max,
            accel_noise,
            gate: PX4_GATE,
            range: PX4_RANGE * thrust_max,
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &'static str, x: f64, unit: &str| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(Error::range(name, x, format!("must be finite and > 0 {unit}")))
            }
        };
        positive("hover_prior", self.prior, "N")?;
        positive("hover_sigma0", self.sigma0, "N")?;
        positive("accel_noise", self.accel_noise, "m/s^2")?;
        positive("hover_gate", self.gate, "standard deviations")?;
        positive("hover_range", self.range, "N")?;
        if !(self.process_noise.is_finite() && self.process_noise >= 0.0) {
            return Err(Error::range(
                "hover_process_noise",
                self.process_noise,
                "must be finite and >= 0 N/s",
            ));
        }
        if self.range >= self.prior {
            return Err(Error::range(
                "hover_range",
                self.range,
                format!(
                    "must be below the prior {} N (the estimate must stay positive)",
                    self.prior
                ),
            ));
        }
        Ok(())
    }
}

/// What one fusion did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fusion {
    /// The measurement was used.
    Used,
    /// The innovation failed the gate.
    Rejected,
    /// The update went outside the range and was clamped to it.
    Clamped,
}

/// The estimate and its variance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverThrust {
    /// The hover thrust estimate theta \[N\].
    pub theta: f64,
    /// Its variance P [N^2].
    pub variance: f64,
}

impl HoverThrust {
    /// The prior of `config`.
    pub fn new(config: &HoverConfig) -> Self {
        HoverThrust {
            theta: config.prior,
            variance: config.sigma0 * config.sigma0,
        }
    }

    /// One sample period `dt` \[s\]: the process noise, then the measurement `accel` [m/s^2] of
    /// the thrust `thrust` \[N\] applied (None: no measurement fused this period).
    pub fn step(&mut self, config: &HoverConfig, g: f64, dt: f64, measured: Option<(f64, f64)>) -> Option<Fusion> {
        let q = config.process_noise * dt;
        self.variance += q * q;
        let (accel, thrust) = measured?;
        let theta = self.theta;
        let predicted = g * (thrust / theta - 1.0);
        let h = -g * thrust / (theta * theta);
        let r = config.accel_noise * config.accel_noise;
        let s = h * self.variance * h + r;
        let y = accel - predicted;
        if y * y > config.gate * config.gate * s {
            return Some(Fusion::Rejected);
        }
        let k = self.variance * h / s;
        let updated = theta + k * y;
        self.variance *= 1.0 - k * h;
        let (lo, hi) = (config.prior - config.range, config.prior + config.range);
        if (lo..=hi).contains(&updated) {
            self.theta = updated;
            Some(Fusion::Used)
        } else {
            self.theta = updated.clamp(lo, hi);
            Some(Fusion::Clamped)
        }
    }
}
