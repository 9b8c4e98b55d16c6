//! The thrust ceiling, learned when the command asks for more than the rotors give.
//!
//! A sagging battery lowers the rotors' largest speed. At hover nothing shows it: the hover
//! thrust is still delivered. It shows when the command asks for more than the rotors can
//! give: the measured acceleration falls short of what the command would produce. The
//! delivered thrust follows from the accelerometer and the learned hover thrust theta,
//! `T_delivered = theta (a + g) / g`.
//!
//! Slow motors also deliver less than a rising command for a while, and that is not a ceiling.
//! So the delivered thrust is compared with the command passed through the slowest motor lag
//! the guidance allows for (`tau_max`): motors that are faster deliver at least that, and only
//! a command that exceeds what the rotors can give leaves a persistent shortfall. Both signals
//! are low-passed over `filter` seconds; a shortfall beyond `gate` standard deviations of the
//! filtered accelerometer noise, held for `hold` seconds, lowers the ceiling to the filtered
//! delivered thrust. Delivered thrust above the ceiling raises it again (up to the most the
//! loop may command), so a false alarm heals as soon as the thrust is there.

use crate::error::{Error, Result};

/// The tuning of the ceiling learner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CeilingConfig {
    /// The most the altitude loop may command \[N\]: the ceiling before anything is learned,
    /// and its upper bound.
    pub thrust_max: f64,
    /// The slowest motor time constant allowed for \[s\] (0.03 s: the slowest motors of the
    /// robust scenario set).
    pub tau_max: f64,
    /// Low-pass time constant of both signals \[s\] (0.02 s: four periods, which takes the
    /// accelerometer's noise from 0.0186 N to about 0.0066 N for the Rolling Spider).
    pub filter: f64,
    /// Shortfall threshold [standard deviations of the filtered delivered thrust] (5: at 3,
    /// noise alone lowered the ceiling in about one landing in twenty of the realistic loop).
    pub gate: f64,
    /// How long the shortfall must last \[s\] (0.03 s, six periods).
    pub hold: f64,
    /// Only a command this many times the hover thrust or more can reveal a ceiling (1.1: a
    /// vehicle that hovers has at least that).
    pub min_ratio: f64,
    /// Accelerometer noise per sample [m/s^2].
    pub accel_noise: f64,
    /// Total thrust per rotor speed squared, n K_a [N s^2/rad^2] (eq 14).
    pub thrust_per_omega2: f64,
}

impl CeilingConfig {
    /// The defaults listed on the fields for a loop that may command `thrust_max` \[N\], with
    /// accelerometer noise `accel_noise` [m/s^2], on rotors of `thrust_per_omega2`.
    pub fn new(thrust_max: f64, accel_noise: f64, thrust_per_omega2: f64) -> Self {
        CeilingConfig {
            thrust_max,
            tau_max: 0.03,
            filter: 0.02,
            gate: 5.0,
            hold: 0.03,
            min_ratio: 1.1,
            accel_noise,
            thrust_per_omega2,
        }
    }

    fn omega(&self, thrust: f64) -> f64 {
        (thrust.max(0.0) / self.thrust_per_omega2).sqrt()
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &'static str, x: f64, zero_ok: bool, unit: &str| {
            if x.is_finite() && (x > 0.0 || (zero_ok && x == 0.0)) {
                Ok(())
            } else {
                let op = if zero_ok { ">=" } else { ">" };
                Err(Error::range(name, x, format!("must be finite and {op} 0 {unit}")))
            }
        };
        check("thrust_max", self.thrust_max, false, "N")?;
        check("tau_max", self.tau_max, true, "s")?;
        check("ceiling_filter", self.filter, false, "s")?;
        check("ceiling_gate", self.gate, false, "standard deviations")?;
        check("ceiling_hold", self.hold, true, "s")?;
        check("ceiling_min_ratio", self.min_ratio, false, "")?;
        check("accel_noise", self.accel_noise, false, "m/s^2")?;
        check("thrust_per_omega2", self.thrust_per_omega2, false, "N s^2/rad^2")
    }
}

/// The learner's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustCeiling {
    /// The estimated ceiling \[N\].
    pub ceiling: f64,
    /// The commanded rotor speed through the slowest allowed motor lag [rad/s].
    pub lagged: f64,
    /// The least thrust a motor within the allowed lag delivers, low-passed \[N\].
    pub expected: f64,
    /// The delivered thrust, low-passed \[N\].
    pub delivered: f64,
    /// How long the shortfall has lasted \[s\].
    pub short_for: f64,
    /// The command is on the ceiling: the ceiling follows the delivered thrust.
    pub saturated: bool,
}

/// Delivered thrust this many standard deviations above the ceiling raises it.
const RAISE_GATE: f64 = 2.0;

impl ThrustCeiling {
    /// Nothing learned: the ceiling is what the loop may command; the filters start at the
    /// hover thrust `hover` \[N\] (the vehicle starts hovering).
    pub fn new(config: &CeilingConfig, hover: f64) -> Self {
        ThrustCeiling {
            ceiling: config.thrust_max,
            lagged: config.omega(hover),
            expected: hover,
            delivered: hover,
            short_for: 0.0,
            saturated: false,
        }
    }

    /// One period `dt` \[s\] with the command `thrust` \[N\] that produced the measured
    /// acceleration `accel` [m/s^2], the learned hover thrust `theta` \[N\] and gravity `g`;
    /// `learn`: whether the ceiling may change (the filters always run). Returns true when the
    /// ceiling was lowered.
    pub fn step(
        &mut self,
        config: &CeilingConfig,
        dt: f64,
        (thrust, accel): (f64, f64),
        theta: f64,
        g: f64,
        learn: bool,
    ) -> bool {
        let lag = if config.tau_max > 0.0 {
            -(-dt / config.tau_max).exp_m1()
        } else {
            1.0
        };
        let omega = config.omega(thrust);
        self.lagged += lag * (omega - self.lagged);
        // The least any motor with a lag up to tau_max delivers: the slowest one's rise, and
        // on a falling command the command itself (a fast motor follows it down at once).
        let w_least = self.lagged.min(omega);
        let least = config.thrust_per_omega2 * w_least * w_least;
        let w = -(-dt / config.filter).exp_m1();
        self.expected += w * (least - self.expected);
        let delivered = theta * (accel + g) / g;
        self.delivered += w * (delivered - self.delivered);
        if !learn {
            self.short_for = 0.0;
            self.saturated = false;
            return false;
        }
        // The filtered noise: per sample theta sigma_a / g, through a one-pole filter of weight w.
        let sigma = theta * config.accel_noise / g * (w / (2.0 - w)).sqrt();
        let floor = theta * config.min_ratio;
        let shortfall = self.expected - self.delivered;
        let asking = thrust >= config.min_ratio * theta;
        if self.saturated {
            // On the ceiling: it is what is delivered, as long as the command asks for more.
            if shortfall > sigma && asking {
                self.ceiling = self.delivered.clamp(floor, config.thrust_max);
                return false;
            }
            self.saturated = false;
        }
        if self.delivered > self.ceiling + RAISE_GATE * sigma {
            self.ceiling = self.delivered.min(config.thrust_max);
        }
        if asking && shortfall > config.gate * sigma && self.delivered < self.ceiling {
            self.short_for += dt;
            if self.short_for >= config.hold {
                self.saturated = true;
                let lowered = self.delivered.max(floor);
                if lowered < self.ceiling {
                    self.ceiling = lowered;
                    return true;
                }
            }
        } else {
            self.short_for = 0.0;
        }
        false
    }
}
