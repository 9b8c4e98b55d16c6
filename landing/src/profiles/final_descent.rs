//! The final descent of a landing to the ground: the profile brakes towards rest at its flare
//! height `h_end` above the ground; once it is below `2 h_end` and slower than `land_speed`
//! (or over), the reference descends at a constant `land_speed` from where it is, to the
//! ground and on below it, until the land detector cuts the motors (ArduPilot's last metres at
//! `LAND_SPEED`, PX4's at `MPC_LAND_SPEED`). Switching as the profile's braking passes
//! `land_speed` keeps the velocity reference continuous: a step from rest at the flare to
//! `land_speed` kicks the loop, and the kick adds half the step to the touchdown speed
//! (measured with Table 2's minimum-energy gains: 0.3 m/s for a 0.2 m/s descent).
//!
//! Why a flare and a constant speed instead of a profile to z = 0: the estimate is a few
//! centimetres off near the ground, where the sonar no longer reads, and a profile that brakes
//! to rest exactly at z_est = 0 meets the real ground at its braking speed a few centimetres
//! early (minimum time brakes at nearly 10 m/s^2: 0.8 m/s with 3 cm to go), or hovers a few
//! centimetres above it. A constant speed touches down at that speed wherever the ground is.

use super::Sample;
use crate::error::{Error, Result};

/// The fastest final descent accepted [m/s]: the plant's ground contact stops the vehicle
/// dead (no gear, no bounce), which is a model of a landing only for speeds a landing gear
/// takes; 1 m/s is above PX4's and ArduPilot's default landing speeds (0.7 and 0.5 m/s).
pub const MAX_LAND_SPEED: f64 = 1.0;

/// The final descent's state: its speed and when it began.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalDescent {
    land_speed: f64,
    /// The profile's end \[m\]: the final descent begins below twice this.
    h_end: f64,
    /// The time the profile was first seen over \[s\], and its altitude then \[m\].
    since: Option<(f64, f64)>,
}

impl FinalDescent {
    /// A final descent at `land_speed` [m/s] in [0, MAX_LAND_SPEED] (0: none, the reference
    /// holds h_end, the paper's hover) after a profile ending at `h_end` \[m\] (finite, >= 0).
    pub fn new(land_speed: f64, h_end: f64) -> Result<Self> {
        if !(h_end.is_finite() && h_end >= 0.0) {
            return Err(Error::range("h_end", h_end, "must be finite and >= 0 m"));
        }
        if !(land_speed.is_finite() && (0.0..=MAX_LAND_SPEED).contains(&land_speed)) {
            return Err(Error::range(
                "land_speed",
                land_speed,
                format!("must be in [0, {MAX_LAND_SPEED}] m/s (0: hold h_end)"),
            ));
        }
        Ok(FinalDescent {
            land_speed,
            h_end,
            since: None,
        })
    }

    /// A final descent that began at `since` = (time \[s\], altitude \[m\]) (a saved state).
    pub fn resumed(land_speed: f64, h_end: f64, since: Option<(f64, f64)>) -> Result<Self> {
        let mut f = Self::new(land_speed, h_end)?;
        if let Some((t, z)) = since {
            if !(t.is_finite() && z.is_finite()) {
                return Err(Error::range("final descent start", t, "must be finite"));
            }
        }
        f.since = since;
        Ok(f)
    }

    /// Its speed [m/s].
    pub fn land_speed(&self) -> f64 {
        self.land_speed
    }

    /// When it began: (time \[s\], altitude \[m\]); None before the profile is over.
    pub fn since(&self) -> Option<(f64, f64)> {
        self.since
    }

    /// The reference at `t` \[s\] given the profile's (or the guidance's) sample `s` then: `s`
    /// until it is over (`s.landed`) or brakes below `2 h_end` slower than `land_speed`, then
    /// descending at `land_speed` (z_ref below 0 once past the ground: the land detector, not
    /// the reference, ends the landing). The line starts at `anchor` \[m\] when given (the
    /// replanning guidance: the estimated altitude, where the vehicle is, so that a vehicle
    /// lagging its profile does not dive to catch up with the line) or at `s.z`. Its
    /// feedforward is `hover` \[N\], the thrust of a constant speed (the profile's own would
    /// go on braking to rest at the flare).
    #[inline]
    pub fn apply(&mut self, t: f64, s: Sample, anchor: Option<f64>, hover: f64) -> Sample {
        let braked = s.vz < 0.0 && s.vz > -self.land_speed && s.z <= 2.0 * self.h_end;
        if self.land_speed == 0.0 || (self.since.is_none() && !s.landed && !braked) {
            return s;
        }
        let (t0, z0) = *self.since.get_or_insert((t, anchor.unwrap_or(s.z)));
        Sample {
            z: z0 - self.land_speed * (t - t0),
            vz: -self.land_speed,
            az: 0.0,
            thrust_ff: hover,
            landed: s.landed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn over(z: f64, landed: bool) -> Sample {
        Sample {
            z,
            vz: 0.0,
            az: 0.0,
            thrust_ff: 0.667,
            landed,
        }
    }

    #[test]
    fn descends_at_its_speed_from_where_the_profile_ended() {
        let mut f = FinalDescent::new(0.2, 0.1).unwrap();
        assert_eq!(f.apply(1.0, over(0.5, false), None, 0.667), over(0.5, false));
        let s = f.apply(2.0, over(0.1, true), None, 0.667);
        assert_eq!((s.z, s.vz, s.thrust_ff), (0.1, -0.2, 0.667));
        // Later samples of the held profile: a straight line through (2, 0.1) of slope -0.2.
        for t in [2.5, 3.0, 4.0] {
            let s = f.apply(t, over(0.1, true), None, 0.667);
            assert!((s.z - (0.1 - 0.2 * (t - 2.0))).abs() < 1e-15, "{t}: {s:?}");
        }
        assert_eq!(f.since(), Some((2.0, 0.1)));
        let mut g = FinalDescent::resumed(0.2, 0.1, f.since()).unwrap();
        assert_eq!(
            g.apply(5.0, over(0.1, true), None, 0.667),
            f.apply(5.0, over(0.1, true), None, 0.667)
        );
    }

    #[test]
    fn begins_where_the_braking_profile_passes_the_land_speed() {
        let mut f = FinalDescent::new(0.2, 0.1).unwrap();
        let braking = |z: f64, vz: f64| Sample { vz, ..over(z, false) };
        // Faster than the land speed, or slower but above 2 h_end, or climbing: the profile.
        for s in [braking(0.15, -0.5), braking(0.25, -0.1), braking(0.15, 0.1)] {
            assert_eq!(f.apply(1.0, s, None, 0.667), s);
        }
        let s = f.apply(1.1, braking(0.12, -0.15), None, 0.667);
        assert_eq!((s.z, s.vz), (0.12, -0.2));
        // From then on the line, whatever the profile does.
        let s = f.apply(1.6, braking(0.1, 0.0), None, 0.667);
        assert!((s.z - 0.02).abs() < 1e-15 && s.vz == -0.2, "{s:?}");
    }

    #[test]
    fn zero_speed_holds_and_bad_speeds_are_named() {
        let mut f = FinalDescent::new(0.0, 0.1).unwrap();
        assert_eq!(f.apply(9.0, over(0.5, true), None, 0.667), over(0.5, true));
        for bad in [-0.1, 1.5, f64::NAN] {
            let e = FinalDescent::new(bad, 0.1).unwrap_err().to_string();
            assert!(e.contains("land_speed"), "{e}");
        }
        assert!(FinalDescent::new(0.2, -1.0).unwrap_err().to_string().contains("h_end"));
    }
}
