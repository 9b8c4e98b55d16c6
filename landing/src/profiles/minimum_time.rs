//! Minimum-time landing (Section 5, eqs 28-37): bang-bang, free fall then full thrust.

use super::{Descent, Kinematics, Profile, ProfileKind};
use crate::error::Result;
use crate::vehicle::Vehicle;

/// Falls with the least thrust until t_s, then brakes with T_max to land at rest at t_f.
///
/// With omega_min = 0 the falling acceleration is g and t_s, t_f are eqs 34-36; with a nonzero
/// omega_min it is g - T_min/m and the same derivation gives
/// `t_s = sqrt(2 h a2 / (a1 (a1 + a2)))`, `t_f = t_s (a1 + a2) / a2`
/// (a1 = g - T_min/m, a2 = T_max/m - g).
#[derive(Debug, Clone)]
pub struct MinimumTime {
    vehicle: Vehicle,
    descent: Descent,
    /// Falling deceleration a1 [m/s^2].
    a1: f64,
    /// Braking acceleration a2 [m/s^2].
    a2: f64,
    t_s: f64,
    t_f: f64,
}

impl MinimumTime {
    /// The minimum-time profile of `descent` for `vehicle`.
    pub fn new(vehicle: &Vehicle, descent: Descent) -> Result<Self> {
        let vehicle = vehicle.validated()?;
        let descent = descent.validated()?;
        let a1 = vehicle.g - vehicle.accel_min();
        let a2 = vehicle.accel_max() - vehicle.g;
        let h = descent.height();
        let t_s = (2.0 * h * a2 / (a1 * (a1 + a2))).sqrt();
        let t_f = t_s * (a1 + a2) / a2;
        Ok(MinimumTime {
            vehicle,
            descent,
            a1,
            a2,
            t_s,
            t_f,
        })
    }

    /// Switching time t_s \[s\] after the start of the descent (eq 34).
    pub fn switch_time(&self) -> f64 {
        self.t_s
    }
}

impl Profile for MinimumTime {
    fn kind(&self) -> ProfileKind {
        ProfileKind::MinimumTime
    }
    fn descent(&self) -> &Descent {
        &self.descent
    }
    fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }
    fn duration(&self) -> f64 {
        self.t_f
    }
    fn beta(&self) -> Option<f64> {
        None
    }
    /// Eq 37; the braking arc is written from the end, z = a2 (t_f - t)^2 / 2, which is the
    /// same parabola and exact at touchdown.
    fn relative(&self, s: f64) -> Kinematics {
        if s < self.t_s {
            Kinematics {
                z: self.descent.height() - 0.5 * self.a1 * s * s,
                vz: -self.a1 * s,
                az: -self.a1,
            }
        } else {
            let r = (self.t_f - s).max(0.0);
            Kinematics {
                z: 0.5 * self.a2 * r * r,
                vz: -self.a2 * r,
                az: self.a2,
            }
        }
    }
}
