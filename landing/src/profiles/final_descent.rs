//! The final descent of a landing to the ground: once the profile is over (at its flare height
//! `h_end` above the ground, at rest), the reference descends at a constant `land_speed` to the
//! ground and on below it, until the land detector cuts the motors (ArduPilot's last metres at
//! `LAND_SPEED`, PX4's at `MPC_LAND_SPEED`).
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
    /// The time the profile was first seen over \[s\], and its altitude then \[m\].
    since: Option<(f64, f64)>,
}

impl FinalDescent {
    /// A final descent at `land_speed` [m/s] in [0, MAX_LAND_SPEED] (0: none, the reference
    /// holds h_end, the paper's hover).
    pub fn new(land_speed: f64) -> Result<Self> {
        if !(land_speed.is_finite() && (0.0..=MAX_LAND_SPEED).contains(&land_speed)) {
            return Err(Error::range(
                "land_speed",
                land_speed,
                format!("must be in [0, {MAX_LAND_SPEED}] m/s (0: hold h_end)"),
            ));
        }
        Ok(FinalDescent {
            land_speed,
            since: None,
        })
    }

    /// A final descent that began at `since` = (time \[s\], altitude \[m\]) (a saved state).
    pub fn resumed(land_speed: f64, since: Option<(f64, f64)>) -> Result<Self> {
        let mut f = Self::new(land_speed)?;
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
    /// until the profile is over (`s.landed`), then descending at `land_speed` from where the
    /// profile ended (z_ref below 0 once past the ground: the land detector, not the
    /// reference, ends the landing).
    #[inline]
    pub fn apply(&mut self, t: f64, s: Sample) -> Sample {
        if self.land_speed == 0.0 || !s.landed {
            return s;
        }
        let (t0, z0) = *self.since.get_or_insert((t, s.z));
        Sample {
            z: z0 - self.land_speed * (t - t0),
            vz: -self.land_speed,
            az: 0.0,
            ..s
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
        let mut f = FinalDescent::new(0.2).unwrap();
        assert_eq!(f.apply(1.0, over(0.5, false)), over(0.5, false));
        let s = f.apply(2.0, over(0.1, true));
        assert_eq!((s.z, s.vz, s.thrust_ff), (0.1, -0.2, 0.667));
        // Later samples of the held profile: a straight line through (2, 0.1) of slope -0.2.
        for t in [2.5, 3.0, 4.0] {
            let s = f.apply(t, over(0.1, true));
            assert!((s.z - (0.1 - 0.2 * (t - 2.0))).abs() < 1e-15, "{t}: {s:?}");
        }
        assert_eq!(f.since(), Some((2.0, 0.1)));
        let mut g = FinalDescent::resumed(0.2, f.since()).unwrap();
        assert_eq!(g.apply(5.0, over(0.1, true)), f.apply(5.0, over(0.1, true)));
    }

    #[test]
    fn zero_speed_holds_and_bad_speeds_are_named() {
        let mut f = FinalDescent::new(0.0).unwrap();
        assert_eq!(f.apply(9.0, over(0.5, true)), over(0.5, true));
        for bad in [-0.1, 1.5, f64::NAN] {
            let e = FinalDescent::new(bad).unwrap_err().to_string();
            assert!(e.contains("land_speed"), "{e}");
        }
    }
}
