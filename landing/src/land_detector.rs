//! The land detector and the motor cut, in stages in the spirit of PX4's multicopter land
//! detector (ground contact, maybe landed, landed), for a vehicle whose only witnesses are the
//! altitude estimate, the accelerometer and its own thrust command.
//!
//! The physics it rests on: in the air, a thrust below the weight accelerates the vehicle
//! downwards (`az = T/m - g < 0`), which the accelerometer sees at once; on the ground the ground
//! carries the difference and nothing accelerates (`az = 0`). So "asking for less than the
//! weight, not moving, not accelerating" holds only on the ground, and each stage re-checks it:
//!
//! ```text
//! Flying --(armed, |vz_est| < vz_max, |az_f| < az_max, command < low_thrust m g, for t_contact)-->
//! GroundContact: the command ramps from where it was to 0 over t_ramp
//!   --(ramp done)--> MaybeLanded: command 0
//!   --(still |vz_est| < vz_max and |az_f| < az_max for t_maybe)--> Landed: command 0 for good
//! ```
//!
//! Any stage before `Landed` falls back to `Flying` the period the vehicle is seen moving
//! (`|vz_est| >= vz_max` or `|az_f| >= az_max`): in the air the ramp makes it fall, the
//! accelerometer sees the fall within a period or two and the controller's command is restored
//! (a drop of millimetres, measured in the tests). `az_f` is the accelerometer low-passed with
//! time constant `az_tau` (one pole, backward Euler). The detector is armed only in the final
//! descent: the reference below `arm_height` and descending, as PX4 arms its detector in a
//! descent (`_in_descend`) and ArduPilot only while landing.
//!
//! Units: m, m/s, m/s^2, s, N.

use crate::error::{Error, Result};

/// The detector's parameters. Every default has its reason on the field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandDetectorConfig {
    /// On (true) or off: off, the command is the controller's and nothing is declared.
    pub enabled: bool,
    /// Armed only while the altitude reference is below this \[m\] and descending: 0.2 m,
    /// the final descent of a landing (the flare height 0.1 m plus the same again), far below
    /// the paper's 0.5 m hover so that a hover scenario never arms it.
    pub arm_height: f64,
    /// Still: |vz_est| below this [m/s]: 0.1 m/s, two thirds of the final descent speed 0.15 m/s (PX4
    /// asks its `LNDMC_Z_VEL_MAX`, 0.25 m/s, to be below its landing speed for the same reason:
    /// a vehicle still descending is not still).
    pub vz_max: f64,
    /// Not accelerating: |az_f| below this [m/s^2]: 0.5 m/s^2, about six standard deviations
    /// of the low-passed accelerometer noise at rest (0.273 m/s^2 per sample through a 25 ms
    /// pole: 0.08 m/s^2), and a quarter of the 2 m/s^2 with which a vehicle asking for
    /// `low_thrust` of its weight falls.
    pub az_max: f64,
    /// Time constant of the accelerometer's low-pass \[s\]: 0.025 s (5 samples).
    pub az_tau: f64,
    /// Low thrust: the command below this share of the hover thrust: 0.8. The hover thrust is
    /// the reference's feedforward, the learned one ([`DetectorInputs::hover`]); against the
    /// nominal m g, 0.8 is still below the hover thrust of the lightest vehicle the tuner's
    /// scenario set flies (-10 % payload: 0.9 m g), so that no hovering vehicle asks for this
    /// little.
    pub low_thrust: f64,
    /// How long the ground-contact conditions must hold \[s\]: 0.05 s (10 periods), the
    /// shortest with which a command dropped in the air on slow (30 ms) motors is seen falling
    /// before the contact is taken (0.03 s is not: `landing/tests/land_detector.rs`).
    pub t_contact: f64,
    /// How long the command ramps to 0 after ground contact \[s\]: 0.06 s (a sudden cut from
    /// hover would drop a vehicle that is not on the ground before anything sees it; the ramp
    /// lets the accelerometer see the fall first).
    pub t_ramp: f64,
    /// How long the vehicle must stay still at zero command before it is declared landed \[s\]:
    /// 0.05 s, ten samples in which a vehicle in the air would read the free fall's -g. With
    /// `t_contact` and `t_ramp`: 0.16 s from the first low command to the cut (PX4's
    /// `LNDMC_TRIG_TIME` is 1 s for its three stages, for larger vehicles; this tool's target
    /// is the motors off within 0.5 s of touchdown).
    pub t_maybe: f64,
    /// A touchdown's impact: an accelerometer reading above this [m/s^2] while armed (0: not
    /// used): 15 m/s^2, above anything thrust can do in the air (T_max / m - g is 7.9 m/s^2
    /// for the Rolling Spider, 9.8 for one 10 % light) by 13 standard deviations of the
    /// noisiest accelerometer the tuner flies, and below the 20 m/s^2 of a 0.1 m/s touchdown
    /// sampled at 200 Hz. After one, the command is held below the low-thrust threshold, so
    /// that a vehicle that touched down braking does not lift off again; a fall seen by the
    /// accelerometer releases the hold.
    pub impact: f64,
}

impl Default for LandDetectorConfig {
    fn default() -> Self {
        LandDetectorConfig {
            enabled: true,
            arm_height: 0.2,
            vz_max: 0.1,
            az_max: 0.5,
            az_tau: 0.025,
            low_thrust: 0.8,
            t_contact: 0.05,
            t_ramp: 0.06,
            t_maybe: 0.05,
            impact: 15.0,
        }
    }
}

/// The longest hold time accepted \[s\].
pub const MAX_HOLD: f64 = 60.0;

fn check(name: &'static str, x: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if x.is_finite() && x >= lo && x <= hi {
        Ok(())
    } else {
        Err(Error::range(name, x, format!("must be in [{lo}, {hi}] {unit}")))
    }
}

impl LandDetectorConfig {
    /// Checks every field; the error names the first bad one and its allowed range.
    pub fn validate(&self) -> Result<()> {
        check("arm_height", self.arm_height, 0.0, 100.0, "m")?;
        check("vz_max", self.vz_max, 0.0, 10.0, "m/s")?;
        check("az_max", self.az_max, 0.0, 100.0, "m/s^2")?;
        check("az_tau", self.az_tau, 0.0, 10.0, "s")?;
        check("low_thrust", self.low_thrust, 0.0, 1.0, "(share of m g)")?;
        check("t_contact", self.t_contact, 0.0, MAX_HOLD, "s")?;
        check("t_ramp", self.t_ramp, 0.0, MAX_HOLD, "s")?;
        check("t_maybe", self.t_maybe, 0.0, MAX_HOLD, "s")?;
        check("impact", self.impact, 0.0, 1e3, "m/s^2 (0: not used)")
    }

    /// The shortest time from the first low command to the cut \[s\]: a run shorter than
    /// this after its final descent begins cannot land.
    pub fn trigger_time(&self) -> f64 {
        self.t_contact + self.t_ramp + self.t_maybe
    }
}

/// Where the detector is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stage {
    /// In the air (or not yet sure of anything).
    Flying,
    /// Ground contact held: the command ramps down from `from` \[N\]; `since` \[s\] into the ramp.
    GroundContact {
        /// The command when the ramp began \[N\].
        from: f64,
        /// Time into the ramp \[s\].
        since: f64,
    },
    /// At zero command and still for `since` \[s\].
    MaybeLanded {
        /// Time still at zero command \[s\].
        since: f64,
    },
    /// Landed at time `at` \[s\]: the motors are cut.
    Landed {
        /// When it was declared \[s\].
        at: f64,
    },
}

/// What the detector reads every period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorInputs {
    /// The altitude reference z_ref \[m\].
    pub z_ref: f64,
    /// The velocity reference vz_ref [m/s].
    pub vz_ref: f64,
    /// The estimated vertical velocity vz_est [m/s].
    pub vz_est: f64,
    /// The accelerometer's vertical reading [m/s^2].
    pub az_meas: f64,
    /// The hover thrust the low-thrust test compares with \[N\]: the reference's feedforward,
    /// which in a landing's final descent is the hover thrust the guidance learned in flight
    /// (PX4's land detector uses its hover-thrust estimate the same way); not finite or <= 0:
    /// the detector's own m g.
    pub hover: f64,
}

/// The detector's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandDetector {
    config: LandDetectorConfig,
    /// The hover thrust m g \[N\] the low-thrust test compares with.
    hover: f64,
    /// Controller period \[s\].
    dt: f64,
    stage: Stage,
    /// How long the ground-contact conditions have held \[s\].
    contact_for: f64,
    /// The low-passed accelerometer [m/s^2].
    az_f: f64,
    /// A touchdown's impact was read (and no fall since).
    touched: bool,
}

/// Everything that changes while the detector runs (for FMU states).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorState {
    /// The stage.
    pub stage: Stage,
    /// How long the ground-contact conditions have held \[s\].
    pub contact_for: f64,
    /// The low-passed accelerometer [m/s^2].
    pub az_f: f64,
    /// A touchdown's impact was read (and no fall since).
    pub touched: bool,
}

impl LandDetector {
    /// A detector for a vehicle of hover thrust `hover` = m g \[N\] run every `dt` \[s\], flying,
    /// its accelerometer filter at `az0` [m/s^2].
    pub fn new(config: LandDetectorConfig, hover: f64, dt: f64, az0: f64) -> Result<Self> {
        config.validate()?;
        if !(hover.is_finite() && hover > 0.0) {
            return Err(Error::range("hover_thrust", hover, "must be finite and > 0 N"));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::range("dt", dt, "must be finite and > 0 s"));
        }
        if !az0.is_finite() {
            return Err(Error::range("az0", az0, "must be finite m/s^2"));
        }
        Ok(LandDetector {
            config,
            hover,
            dt,
            stage: Stage::Flying,
            contact_for: 0.0,
            az_f: az0,
            touched: false,
        })
    }

    /// The parameters.
    pub fn config(&self) -> &LandDetectorConfig {
        &self.config
    }

    /// The stage now.
    #[inline]
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// Landed (the motors are cut).
    #[inline]
    pub fn landed(&self) -> bool {
        matches!(self.stage, Stage::Landed { .. })
    }

    /// When it landed \[s\] (None: not landed).
    pub fn landed_at(&self) -> Option<f64> {
        match self.stage {
            Stage::Landed { at } => Some(at),
            _ => None,
        }
    }

    /// One controller period ending at `t_end` \[s\]: reads `inputs` and the controller's command
    /// `u` \[N\] of this period, and returns the command to apply \[N\] (`u`, less while ramping
    /// down, 0 once the ramp is over).
    #[inline]
    pub fn update(&mut self, t_end: f64, inputs: &DetectorInputs, u: f64) -> f64 {
        let c = &self.config;
        if !c.enabled {
            return u;
        }
        let alpha = self.dt / (c.az_tau + self.dt);
        self.az_f += alpha * (inputs.az_meas - self.az_f);
        let still = inputs.vz_est.abs() < c.vz_max && self.az_f.abs() < c.az_max;
        let armed = inputs.z_ref < c.arm_height && inputs.vz_ref < 0.0;
        let hover = if inputs.hover.is_finite() && inputs.hover > 0.0 {
            inputs.hover
        } else {
            self.hover
        };
        if armed && c.impact > 0.0 && inputs.az_meas > c.impact {
            self.touched = true;
        }
        if self.az_f < -c.az_max {
            self.touched = false;
        }
        // After an impact, below the low-thrust threshold: on the ground it holds the vehicle
        // there (and starts the ground contact); in the air it would show as a fall.
        let u = if self.touched {
            u.min(0.95 * c.low_thrust * hover)
        } else {
            u
        };
        self.stage = match self.stage {
            Stage::Landed { at } => Stage::Landed { at },
            _ if !still => {
                self.contact_for = 0.0;
                Stage::Flying
            }
            Stage::Flying => {
                if armed && u < c.low_thrust * hover {
                    self.contact_for += self.dt;
                } else {
                    self.contact_for = 0.0;
                }
                if self.contact_for >= c.t_contact - 1e-9 * self.dt {
                    Stage::GroundContact { from: u, since: 0.0 }
                } else {
                    Stage::Flying
                }
            }
            Stage::GroundContact { from, since } => {
                let since = since + self.dt;
                if since >= c.t_ramp - 1e-9 * self.dt {
                    Stage::MaybeLanded { since: 0.0 }
                } else {
                    Stage::GroundContact { from, since }
                }
            }
            Stage::MaybeLanded { since } => {
                let since = since + self.dt;
                if since >= c.t_maybe - 1e-9 * self.dt {
                    Stage::Landed { at: t_end }
                } else {
                    Stage::MaybeLanded { since }
                }
            }
        };
        match self.stage {
            Stage::Flying => u,
            Stage::GroundContact { from, since } => {
                let left = if c.t_ramp > 0.0 { 1.0 - since / c.t_ramp } else { 0.0 };
                u.min(from * left).max(0.0)
            }
            Stage::MaybeLanded { .. } | Stage::Landed { .. } => 0.0,
        }
    }

    /// Everything that changes while it runs.
    pub fn state(&self) -> DetectorState {
        DetectorState {
            stage: self.stage,
            contact_for: self.contact_for,
            az_f: self.az_f,
            touched: self.touched,
        }
    }

    /// The detector of `config` in `state`; refuses non-finite or negative numbers.
    pub fn from_state(config: LandDetectorConfig, hover: f64, dt: f64, state: DetectorState) -> Result<Self> {
        let mut d = Self::new(config, hover, dt, state.az_f)?;
        let numbers = match state.stage {
            Stage::Flying => vec![],
            Stage::GroundContact { from, since } => vec![from, since],
            Stage::MaybeLanded { since } => vec![since],
            Stage::Landed { at } => vec![at],
        };
        for x in numbers.into_iter().chain([state.contact_for]) {
            if !(x.is_finite() && x >= 0.0) {
                return Err(Error::range(
                    "land detector state",
                    x,
                    "every number must be finite and >= 0",
                ));
            }
        }
        d.stage = state.stage;
        d.contact_for = state.contact_for;
        d.touched = state.touched;
        Ok(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HOVER: f64 = 0.068 * 9.81;

    fn inputs(vz_est: f64, az_meas: f64) -> DetectorInputs {
        DetectorInputs {
            z_ref: 0.0,
            vz_ref: -0.2,
            vz_est,
            az_meas,
            hover: f64::NAN,
        }
    }

    #[test]
    fn on_the_ground_the_stages_follow_their_hold_times() {
        let c = LandDetectorConfig::default();
        let mut d = LandDetector::new(c, HOVER, 0.005, 0.0).unwrap();
        let u = 0.5 * HOVER;
        let mut t = 0.0;
        let mut first = [None; 3];
        while !d.landed() {
            t += 0.005;
            let cmd = d.update(t, &inputs(0.0, 0.0), u);
            let i = match d.stage() {
                Stage::Flying => {
                    assert_eq!(cmd, u);
                    continue;
                }
                Stage::GroundContact { .. } => 0,
                Stage::MaybeLanded { .. } => 1,
                Stage::Landed { .. } => 2,
            };
            first[i].get_or_insert(t);
            assert!(cmd <= u && cmd >= 0.0);
            if i > 0 {
                assert_eq!(cmd, 0.0);
            }
            assert!(t < 1.0);
        }
        let [contact, maybe, landed] = first.map(|x| x.unwrap());
        assert!((contact - c.t_contact).abs() < 1e-9, "{contact}");
        assert!((maybe - contact - c.t_ramp).abs() < 1e-9, "{maybe}");
        assert!((landed - maybe - c.t_maybe).abs() < 1e-9, "{landed}");
        assert_eq!(d.landed_at(), Some(landed));
        // Landed stays landed, whatever it reads.
        assert_eq!(d.update(t + 0.005, &inputs(5.0, -9.0), HOVER), 0.0);
        assert!(d.landed());
    }

    #[test]
    fn movement_or_a_high_command_or_a_disarmed_reference_never_starts_it() {
        let c = LandDetectorConfig::default();
        for (i, u, z_ref, vz_ref) in [
            (inputs(-0.15, 0.0), 0.5 * HOVER, 0.0, -0.2), // descending
            (inputs(0.0, -2.0), 0.5 * HOVER, 0.0, -0.2),  // accelerating down
            (inputs(0.0, 0.0), 0.85 * HOVER, 0.0, -0.2),  // asking for almost its weight
            (inputs(0.0, 0.0), 0.5 * HOVER, 0.5, -0.2),   // reference above arm_height
            (inputs(0.0, 0.0), 0.5 * HOVER, 0.0, 0.0),    // reference not descending
        ] {
            let mut d = LandDetector::new(c, HOVER, 0.005, 0.0).unwrap();
            let i = DetectorInputs { z_ref, vz_ref, ..i };
            for k in 0..1000 {
                assert_eq!(d.update(k as f64 * 0.005, &i, u), u);
                assert_eq!(d.stage(), Stage::Flying, "{i:?}, u = {u}");
            }
        }
    }

    #[test]
    fn a_fall_during_the_ramp_restores_the_command() {
        let c = LandDetectorConfig::default();
        let mut d = LandDetector::new(c, HOVER, 0.005, 0.0).unwrap();
        let u = 0.7 * HOVER;
        let mut t = 0.0;
        while !matches!(d.stage(), Stage::GroundContact { .. }) {
            t += 0.005;
            d.update(t, &inputs(0.0, 0.0), u);
        }
        // The accelerometer now reads a fall: the first filtered reading past az_max ends it.
        let mut k = 0;
        loop {
            t += 0.005;
            k += 1;
            let cmd = d.update(t, &inputs(0.0, -3.0), u);
            if d.stage() == Stage::Flying {
                assert_eq!(cmd, u);
                break;
            }
            assert!(k < 5, "still ramping after {k} periods of falling");
        }
    }

    #[test]
    fn an_impact_holds_the_command_below_low_thrust_until_a_fall() {
        let c = LandDetectorConfig::default();
        let mut d = LandDetector::new(c, HOVER, 0.005, 0.0).unwrap();
        let cap = 0.95 * c.low_thrust * HOVER;
        // Below the impact threshold, or not armed: no hold.
        assert_eq!(d.update(0.005, &inputs(-0.15, c.impact - 1.0), HOVER), HOVER);
        let disarmed = DetectorInputs {
            z_ref: 1.0,
            ..inputs(-0.15, 30.0)
        };
        assert_eq!(d.update(0.01, &disarmed, HOVER), HOVER);
        // The impact of a 0.15 m/s touchdown (30 m/s^2 in one sample): held from then on.
        assert_eq!(d.update(0.015, &inputs(-0.15, 30.0), HOVER), cap);
        assert_eq!(d.update(0.02, &inputs(0.0, 0.0), 1.2 * HOVER), cap);
        assert!(d.state().touched);
        // A fall (the filtered accelerometer past -az_max) releases it.
        let mut t = 0.02;
        while d.state().touched {
            t += 0.005;
            d.update(t, &inputs(0.0, -9.0), HOVER);
            assert!(t < 0.2);
        }
        assert_eq!(d.update(t + 0.005, &inputs(-0.3, -9.0), HOVER), HOVER);
        // 0 turns it off.
        let off = LandDetectorConfig { impact: 0.0, ..c };
        let mut d = LandDetector::new(off, HOVER, 0.005, 0.0).unwrap();
        assert_eq!(d.update(0.005, &inputs(-0.15, 30.0), HOVER), HOVER);
    }

    #[test]
    fn states_round_trip_and_bad_settings_are_named() {
        let c = LandDetectorConfig::default();
        let mut d = LandDetector::new(c, HOVER, 0.005, 0.0).unwrap();
        for k in 0..15 {
            d.update(k as f64 * 0.005, &inputs(0.0, 0.01 * k as f64), 0.5 * HOVER);
        }
        let mut e = LandDetector::from_state(c, HOVER, 0.005, d.state()).unwrap();
        for k in 15..100 {
            let i = inputs(0.0, 0.0);
            assert_eq!(d.update(k as f64 * 0.005, &i, 0.4), e.update(k as f64 * 0.005, &i, 0.4));
        }
        assert_eq!(d, e);
        for (name, bad) in [
            ("vz_max", LandDetectorConfig { vz_max: -1.0, ..c }),
            ("low_thrust", LandDetectorConfig { low_thrust: 1.5, ..c }),
            ("t_maybe", LandDetectorConfig { t_maybe: f64::NAN, ..c }),
            ("t_contact", LandDetectorConfig { t_contact: 1e9, ..c }),
        ] {
            let err = LandDetector::new(bad, HOVER, 0.005, 0.0).unwrap_err().to_string();
            assert!(err.contains(name), "{err}");
        }
        let bad = DetectorState {
            stage: Stage::Landed { at: f64::NAN },
            ..d.state()
        };
        assert!(LandDetector::from_state(c, HOVER, 0.005, bad).is_err());
    }
}
